"""The ``motionsphere calibrate`` command: fit the hinge calibration of a session and write it."""

from __future__ import annotations

from pathlib import Path

import click

from ._common import PATH


def register(app: click.Group) -> None:
    """Add this module's commands to ``app``."""

    @app.command("calibrate")
    @click.argument(
        "paths", nargs=-1, required=True, type=PATH, metavar="PATH...",
        help="Motion files, or folders whose motion files are the session.",
    )  # fmt: skip
    @click.option("--out", "-o", type=PATH, help="Write the calibration here (JSON).")
    @click.option(
        "--soft-tissue/--no-soft-tissue",
        default=None,
        help="Fit the upper arms' and thighs' soft-tissue turn (default: for sensed data).",
    )
    @click.option("--overwrite/--no-overwrite", default=False, help="Replace OUT if it exists.")
    def calibrate_command(
        paths: tuple[Path, ...], out: Path | None, soft_tissue: bool | None, overwrite: bool
    ) -> None:
        """Fit the elbows' and knees' hinge calibration of a session of recordings and print it.

        The recordings (every motion file of a folder, or the files given) are pooled: each limb's
        hinge plane is fitted robustly over all of them, each recording is also fitted alone, and
        a recording whose own hinge differs from the session's stands out. Pass the file written
        with -o to info, convert, validate, repair or sphere as --calibration FILE.
        """
        import warnings

        from .. import load
        from ..errors import MotionValueError
        from ..kinematics.calibration import calibrate, session_members

        files: list[Path] = []
        for p in paths:
            files += session_members(p) if p.is_dir() else [p]
        if not files:
            raise MotionValueError(f"no motion files in {', '.join(str(p) for p in paths)}")
        names = [f.stem for f in files]
        if len(set(names)) != len(names):
            names = [str(f) for f in files]  # two folders with the same file names
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the readers' notes (an assumed frame rate...)
            motions = {n: load(f) for n, f in zip(names, files, strict=True)}
        label = str(paths[0]) if len(paths) == 1 else ", ".join(str(p) for p in paths)
        cal = calibrate(motions, session=label, soft_tissue=soft_tissue)
        click.echo("\n".join(cal.describe()))
        if out is not None:
            click.echo(f"wrote {cal.save(out, overwrite=overwrite)}")

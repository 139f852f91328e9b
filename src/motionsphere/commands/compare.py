"""The ``motionsphere compare`` command: candidates against a reference, as the paper's Tables 2 and 3."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ._common import PATH, parse_options, refuse_existing


def register(app: click.Group) -> None:
    """Add this module's commands to ``app``."""

    @app.command("compare")
    @click.argument("reference", type=PATH, help="The ground-truth motion file.")
    @click.argument(
        "candidates", nargs=-1, required=True, type=PATH, metavar="CANDIDATE...",
        help="One or more motion files to judge (scenarios).",
    )  # fmt: skip
    @click.option("--align", default="none", help="Timing: none, resample or dtw.")
    @click.option("--spatial", default="none", help="Placement: none, start or best (root and heading).")
    @click.option("--space", default="global", help="Rotations compared: global or local (parent-relative).")
    @click.option("--features", default="local", help="DTW features: local, global or positions.")
    @click.option("--band", type=float, default=0.1, help="DTW band, a fraction of the longer motion (0, 1].")
    @click.option("--segments", help="Comma-separated segments (default all).")
    @click.option("--rows", default="auto", help="Table rows: auto, groups (the paper's) or segments.")
    @click.option("--statistic", default="mean", help="Table cells: mean, rms, max, p50, p95.")
    @click.option("--json", "as_json", is_flag=True, help="Print the reports as JSON.")
    @click.option("--out", "-o", type=PATH, help="Write a report: .html, .md, .csv, .json, .png or .pdf.")
    @click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")
    @click.option("--humanoid", is_flag=True, help="Map onto the humanoid even when the skeletons agree.")
    @click.option("--mapping", help="Segment map when mapping onto the humanoid.")
    @click.option("--option", "-O", multiple=True, metavar="KEY=VALUE", help="Reader option (repeatable).")
    def compare_command(
        reference: Path,
        candidates: tuple[Path, ...],
        align: str,
        spatial: str,
        space: str,
        features: str,
        band: float,
        segments: str | None,
        rows: str,
        statistic: str,
        as_json: bool,
        out: Path | None,
        overwrite: bool,
        humanoid: bool,
        mapping: str | None,
        option: tuple[str, ...],
    ) -> None:
        """Compare motions with a reference: per-segment angular deviation and joint position error.

        Motions on different skeletons (or with --humanoid) are mapped onto the humanoid, and then
        the tables have the paper's rows (Pelvis, Chest, Right Arm...). Exit code 0; bad files or
        options print one line and exit with 2.
        """
        from .. import load
        from ..errors import MotionValueError
        from ..evaluate.compare import compare
        from ..report import comparison_tables, console_table, write_report

        if rows not in ("auto", "groups", "segments"):
            raise MotionValueError(f"unknown --rows {rows!r}; valid: auto, groups, segments")
        refuse_existing(out, overwrite)  # before the work, and before the table is printed
        opts = parse_options(option)
        ref = load(reference, **opts)
        reports = [
            compare(
                ref,
                load(c, **opts),
                segments=segments,
                align=align,
                spatial=spatial,
                space=space,
                features=features,
                band=band,
                mapping=mapping,
                to_humanoid=True if humanoid or mapping else None,
                labels=(reference.name, c.name),
            )
            for c in candidates
        ]
        groups = None if rows == "auto" else rows == "groups"
        tables = comparison_tables(reports, statistic=statistic, groups=groups)
        if as_json:
            doc = {
                "reference": str(reference),
                "tables": [t.to_dict() for t in tables],
                "comparisons": [r.to_dict() for r in reports],
            }
            click.echo(json.dumps(doc, indent=2))
        else:
            from rich.console import Console

            console_table(
                reports, console=Console(width=120, soft_wrap=True), statistic=statistic, groups=groups
            )
        if out is not None:
            path = write_report(reports, out, overwrite=overwrite)
            click.echo(f"wrote {path}", err=as_json)

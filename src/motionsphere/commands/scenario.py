"""The ``motionsphere scenario`` command group: run or check a scenario file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ._common import PATH, naming, parse_options, refuse_existing

scenario_file = click.argument("file", type=PATH, help="A scenario file (YAML).")
data_root_option = click.option(
    "--data-root", type=PATH, help="Folder relative motion paths are also looked for in."
)
library_option = click.option(
    "--library",
    "-L",
    type=PATH,
    help="Library for library:<id> motions (default: the user's library, when there is one).",
)
overrides_option = click.option(
    "--set",
    "-s",
    "set_",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override by dotted path (repeatable), e.g. -s steps.2.speed=fast.",
)


def _overrides(items: tuple[str, ...]) -> dict[str, Any]:
    return parse_options(items, "override")


def _library(path: Path | None) -> Any:
    """The library named on the command line, else the user's default one if it exists, else None."""
    from ..library import Library, default_library_path

    if path is None:
        path = default_library_path()
        if not path.exists():
            return None
    return Library(path, create=False)


def _param_line(p: dict[str, Any]) -> str:
    """`` = default  kind [unit] in [low, high] (choices): doc`` for one parameter of a listing."""
    head = "" if p["required"] else f" = {json.dumps(p.get('default'))}"
    unit = f" [{p['unit']}]" if "unit" in p else ""
    span = ""
    if "range" in p:
        lo, hi = (
            f"{v:g}" if v is not None else edge for v, edge in zip(p["range"], ("-inf", "inf"), strict=True)
        )
        span = f" in [{lo}, {hi}]"
    choices = f" ({', '.join(json.dumps(c) for c in p['choices'])})" if "choices" in p else ""
    return f"{head}  {p['kind']}{unit}{span}{choices}: {p['doc']}"


def register(app: click.Group) -> None:
    """Add ``scenario run``, ``scenario ops`` and ``scenario check`` to ``app``."""

    @app.group("scenario", help="Run or check scenario files (YAML).")
    def group() -> None:
        """The ``scenario`` command group."""

    @group.command("run")
    @scenario_file
    @click.option("--out", "-o", type=PATH, help="Write the motion here (any writable format).")
    @data_root_option
    @click.option("--report", type=PATH, help="Also write the JSON report here.")
    @click.option(
        "--out-dir", type=PATH, help="Without -o: folder for the scenario's outputs (default: here)."
    )
    @click.option("--overwrite", is_flag=True, help="Replace existing output files.")
    @click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
    @overrides_option
    @library_option
    @click.option(
        "--unconstrained/--no-unconstrained",
        default=True,
        help="Also run the steps without the props and report whether that run crosses each bar.",
    )
    def run(
        file: Path,
        out: Path | None,
        data_root: Path | None,
        report: Path | None,
        out_dir: Path | None,
        overwrite: bool,
        as_json: bool,
        set_: tuple[str, ...],
        library: Path | None,
        unconstrained: bool,
    ) -> None:
        """Run a scenario; write the motion (and report). Exit code 1 when a check fails (the
        Motion-Sphere validation included), unless the scenario waives it with a reason."""
        from ..scenario import Output, run_scenario

        for path in (out, report):
            refuse_existing(path, overwrite)
        lib = _library(library)
        with naming(file):
            result = run_scenario(
                file,
                data_root=data_root,
                library=lib,
                overrides=_overrides(set_),
                unconstrained=unconstrained,
            )
        if out is not None or report is not None:
            items = [Output(str(out), "motion")] if out is not None else []
            items += [Output(str(report), "report")] if report is not None else []
            written = result.save(*items, overwrite=overwrite)
        else:
            written = result.save(out_dir=out_dir, overwrite=overwrite)
        click.echo(json.dumps(result.to_dict(), indent=2) if as_json else str(result))
        for p in written:
            click.echo(f"wrote {p}", err=as_json)
        if not result.ok:
            raise click.exceptions.Exit(1)

    @group.command("ops")
    @click.option("--json", "as_json", is_flag=True, help="Print the declarations as JSON.")
    def ops(as_json: bool) -> None:
        """List the operations a step (or an editing session) can use, with their parameters."""
        from ..edit.operations import OPERATIONS

        described = [op.describe() for op in OPERATIONS.values()]
        if as_json:
            click.echo(json.dumps(described, indent=2))
            return
        for d in described:
            click.echo(f"{d['name']} ({d['family']}; touches {d['touches']}): {d['doc']}")
            for name, p in d["params"].items():
                click.echo(f"  {name}{_param_line(p)}")

    @group.command("check")
    @scenario_file
    @data_root_option
    @overrides_option
    @library_option
    def check(file: Path, data_root: Path | None, set_: tuple[str, ...], library: Path | None) -> None:
        """Validate a scenario file without running it; also checks that its motions can be found."""
        from ..edit.session import MotionSources
        from ..errors import MotionValueError
        from ..scenario import load_scenario

        sc = load_scenario(file, overrides=_overrides(set_))
        base = sc.source.parent if sc.source is not None else None
        src = MotionSources(base_dir=base, data_root=data_root)
        refs = [m.ref for m in sc.motions.values()] + ([] if sc.motion in sc.motions else [sc.motion])
        lib = _library(library) if any(r.startswith("library:") for r in refs) else None
        for ref in refs:
            if ref.startswith("library:"):
                if lib is None:
                    raise MotionValueError(f"{file}: motion {ref!r} needs a library: give --library PATH")
                lib.entry(ref[len("library:") :])  # an unknown id is an error naming close ones
                continue
            if not any(p.is_file() for p in src.candidates(ref)):
                tried = ", ".join(str(p) for p in src.candidates(ref))
                raise MotionValueError(f"{file}: motion {ref!r} not found (tried {tried})")
        click.echo(f"{file}: ok — scenario {sc.name!r}, {len(sc.steps)} steps, {len(sc.props)} props")

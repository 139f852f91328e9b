"""The ``motionsphere variations`` command: many motions from one scenario and a sweep."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ._common import PATH, naming


@click.command("variations")
@click.argument(
    "scenario", type=PATH, metavar="SWEEP",
    help="A sweep file that names its scenario, or the scenario (with --sweep).",
)  # fmt: skip
@click.option("-n", "--count", "n", type=int, help="Number of variations (a grid defaults to all).")
@click.option("-o", "--out", type=PATH, default="variations", help="Folder for the motions and the index.")
@click.option("--sweep", type=PATH, help="The sweep file (which parameters vary, how).")
@click.option("--scheduler", help="Dask scheduler address (tcp://host:8786); default: a local pool.")
@click.option("--workers", type=int, default=2, help="Processes of the local pool.")
@click.option("--serial", is_flag=True, help="Run in this process (no pool).")
@click.option("--seed", type=int, help="Replace the sweep's seed.")
@click.option("--data-root", type=PATH, help="Where relative motion paths are read.")
@click.option("--library", "-L", type=PATH, help="Library for library:<id> motions.")
@click.option("--format", default="bvh", help="Motion file format or ending (bvh, openia, glb...).")
@click.option("--batch-size", type=int, help="Variations per task.")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
def variations(
    scenario: Path,
    n: int | None,
    out: Path,
    sweep: Path | None,
    scheduler: str | None,
    workers: int,
    serial: bool,
    seed: int | None,
    data_root: Path | None,
    library: Path | None,
    format: str,
    batch_size: int | None,
    as_json: bool,
) -> None:
    """Run a scenario once per variation of a sweep; write N motions plus index.csv/.parquet.

    Running again into the same folder resumes: finished variations are skipped. Exit code 1 when
    some variations failed.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from ..errors import MotionValueError
    from ..scenario.variations import generate_variations

    if serial and scheduler:
        raise MotionValueError("give --serial or --scheduler, not both")
    lib = library
    if lib is None and _mentions_library(scenario, sweep):
        from ..library import default_library_path

        lib = default_library_path()
    columns = (TextColumn("variations"), BarColumn(), MofNCompleteColumn(), TextColumn("eta"),
               TimeRemainingColumn())  # fmt: skip
    with naming(scenario), Progress(*columns, disable=as_json, transient=True) as bar:
        task = bar.add_task("", total=None)
        report = generate_variations(
            scenario, sweep, n, out, format=format, executor="serial" if serial else None,
            scheduler=scheduler, workers=workers, seed=seed, data_root=data_root, library=lib,
            batch_size=batch_size, progress=lambda done, total: bar.update(task, completed=done, total=total),
        )  # fmt: skip
    click.echo(json.dumps(report.to_dict(), indent=2) if as_json else str(report))
    if report.failed:
        raise click.exceptions.Exit(1)


def _mentions_library(*files: Path | None) -> bool:
    """Whether a scenario or sweep file refers to ``library:`` motions (then the default library is used)."""
    for f in files:
        try:
            if f is not None and "library:" in f.read_text("utf-8"):
                return True
        except (OSError, UnicodeDecodeError):
            pass
    return False


def register(app: click.Group) -> None:
    """Add the ``variations`` command to ``app``."""
    app.add_command(variations)

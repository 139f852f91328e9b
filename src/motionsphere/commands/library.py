"""The ``motionsphere library`` commands: init, add, list, show, tag, export, remove, check.

Every command takes ``--library PATH``; without it the library is ``$MOTIONSPHERE_LIBRARY`` or
the user's data folder (``$XDG_DATA_HOME/motionsphere/library.sqlite``).
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from ._common import PATH, CommandGroup

library_app = CommandGroup(
    "library", help="The unit-motion library: a SQLite file of motions, tags and provenance."
)

library_option = click.option(
    "--library",
    "-L",
    type=PATH,
    help="Library file (default: $MOTIONSPHERE_LIBRARY or ~/.local/share/motionsphere/library.sqlite).",
)
json_option = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")


def _open(path: Path | None, *, create: bool = False):
    from ..library import Library

    return Library(path, create=create)


@library_app.command("init")
@library_option
def init(library: Path | None) -> None:
    """Create the library file (and its folder); an existing library is left as it is."""
    from ..library import SCHEMA_VERSION

    with _open(library, create=True) as lib:
        click.echo(f"library {lib.path} (schema {SCHEMA_VERSION}): {len(lib)} motions")


@library_app.command("add")
@click.argument(
    "paths", nargs=-1, required=True, type=PATH, metavar="PATH...",
    help="Motion files and folders (imported recursively).",
)  # fmt: skip
@click.option("--tag", "-t", multiple=True, metavar="KEY=VALUE", help="A tag for every motion.")
@click.option("--id", help="The id of a single file (default: its stem).")
@click.option(
    "--prefix", default="", show_default=False, help="Put this before each file stem to make the ids."
)
@click.option("--infer/--no-infer", default=True, help="Tag from the file names (body part, action...).")
@click.option("--duplicates", default="skip", help="A motion stored already (same content): skip or error.")
@click.option("--per-file", is_flag=True, help="Commit each file (a crash keeps those done).")
@library_option
@json_option
def add(
    paths: tuple[Path, ...],
    tag: tuple[str, ...],
    id: str | None,
    prefix: str,
    infer: bool,
    duplicates: str,
    per_file: bool,
    library: Path | None,
    as_json: bool,
) -> None:
    """Import motion files or folders; the whole import is one transaction unless --per-file."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ..errors import MotionValueError
    from ..library import parse_tags

    if duplicates not in ("skip", "error"):
        raise MotionValueError(f"--duplicates must be skip or error, got {duplicates!r}")
    tags = parse_tags(tag or (), where="--tag")
    with _open(library, create=True) as lib:
        columns = (TextColumn("importing"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("{task.description}"))  # fmt: skip
        with Progress(*columns, transient=True, disable=as_json) as bar:
            task = bar.add_task("", total=None)

            def progress(done: int, total: int, path: Path) -> None:
                bar.update(task, completed=done, total=total, description=path.name)

            report = lib.add(paths, tags=tags, infer=infer, id=id, prefix=prefix, on_duplicate=duplicates,
                             atomic=not per_file, progress=progress)  # fmt: skip
        if as_json:
            click.echo(json.dumps(report.to_dict(), indent=2))
        else:
            click.echo(f"{lib.path}: {report}")


@library_app.command("list")
@click.argument(
    "filters", nargs=-1, metavar="[KEY=VALUE]...", help="Tag filters; all must match (VALUE * = any)."
)
@library_option
@json_option
def list_(filters: tuple[str, ...], library: Path | None, as_json: bool) -> None:
    """List the motions (optionally those whose tags match)."""
    from ..library import parse_tags

    with _open(library) as lib:
        entries = lib.find(parse_tags(filters or (), where="filter"))
    if as_json:
        click.echo(json.dumps([e.to_dict() for e in entries], indent=2))
        return
    if not entries:
        click.echo("no motions" + (" match" if filters else ""))
        return
    width = max(len(e.id) for e in entries)
    for e in entries:
        click.echo(f"{e.id:<{width}}  {e.kind:<8}  {e.num_frames:>5} fr {e.fps:>5g} Hz  {e.tag_text()}")
    click.echo(f"{len(entries)} motion{'s' if len(entries) != 1 else ''}")


motion_id = click.argument("id", help="The motion's id.")


@library_app.command("show")
@motion_id
@library_option
@json_option
def show(id: str, library: Path | None, as_json: bool) -> None:
    """Describe one motion and its provenance chain (parents and the exact steps)."""
    with _open(library) as lib:
        entry = lib.entry(id)
        chain = lib.provenance(id)
        kids = lib.children(id)
    if as_json:
        click.echo(json.dumps({**entry.to_dict(), "provenance": chain.to_dict()["chain"], "children": kids},
                              indent=2))  # fmt: skip
        return
    lines = [str(entry), "provenance", *("  " + line for line in str(chain).splitlines())]
    for r in chain.records:
        if r.parents:
            lines.append(f"steps of {r.id} ({r.tool}):")
            steps = r.steps if isinstance(r.steps, list) else [r.steps]
            lines += [f"  {i + 1}. {json.dumps(s, separators=(',', ':'))}" for i, s in enumerate(steps)]
    if kids:
        lines.append("derived   " + ", ".join(kids))
    click.echo("\n".join(lines))


@library_app.command("tag")
@motion_id
@click.argument("tags", nargs=-1, metavar="[KEY=VALUE]...", help="Tags to add or change.")
@click.option("--remove", "-r", multiple=True, help="A tag key to delete.")
@library_option
def tag(id: str, tags: tuple[str, ...], remove: tuple[str, ...], library: Path | None) -> None:
    """Add, change or delete tags of a motion."""
    from ..library import parse_tags

    with _open(library) as lib:
        entry = lib.tag(id, parse_tags(tags or ()), remove or ())
    click.echo(f"{entry.id}: {entry.tag_text() or '(no tags)'}")


@library_app.command("export")
@motion_id
@click.argument("out", type=PATH, help="File to write; its ending picks the format.")
@click.option("--format", help="Format name, if the ending is ambiguous.")
@click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")
@library_option
def export(id: str, out: Path, format: str | None, overwrite: bool, library: Path | None) -> None:
    """Write a stored motion to a file of any writable format."""
    with _open(library) as lib:
        path = lib.export(id, out, format=format, overwrite=overwrite)
    click.echo(f"wrote {path}")


@library_app.command("remove")
@motion_id
@click.option("--force", is_flag=True, help="Remove it even if other motions were derived from it.")
@library_option
def remove(id: str, force: bool, library: Path | None) -> None:
    """Delete a motion (refused while derived motions depend on it, unless --force)."""
    with _open(library) as lib:
        lib.remove(id, force=force)
    click.echo(f"removed {id}")


@library_app.command("check")
@library_option
def check(library: Path | None) -> None:
    """Check the file: SQLite integrity, links, and that every motion decodes to its hash (exit 1 if not)."""
    with _open(library) as lib:
        problems = lib.check()
        n = len(lib)
    if problems:
        click.echo("\n".join(problems))
        raise click.exceptions.Exit(1)
    click.echo(f"ok: {n} motions")


def register(app: click.Group) -> None:
    """Add the ``library`` command group to ``app``."""
    app.add_command(library_app)

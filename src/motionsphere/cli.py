"""The ``motionsphere`` command: a thin shell over the public API.

User errors (bad files, bad options, bad arguments) print one line naming the file and line, or
the flag, and exit with code 2; no traceback. Help is plain text (units such as ``[deg]`` stay as
they are written).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Collection
from pathlib import Path
from typing import Any

import click

from .commands._common import (
    PATH,
    CommandGroup,
    between,
    hint_for,
    in_flags,
    naming,
    parse_options,
    refuse_existing,
)
from .errors import MotionError


@click.group(
    "motionsphere",
    cls=CommandGroup,
    help="Author, edit and validate human motion data (BVH, OpenIA text, ...).",
    context_settings={"show_default": True},
)
def app() -> None:
    """The ``motionsphere`` command: its subcommands are added below and by ``commands/``."""


mapping_option = click.option(
    "--mapping", help="Segment map for --humanoid: a built-in name (cmu, mixamo...), topology, or YAML."
)
calibration_option = click.option(
    "--calibration",
    default="auto",
    help="Hinge calibration when mapping onto the humanoid: auto (sensed files: their folder's "
    "session; others: their own fit), session, recording, none, a calibration file "
    "(motionsphere calibrate) or a folder.",
)
reader_options = click.option(
    "--option",
    "-O",
    multiple=True,
    metavar="KEY=VALUE",
    help="Reader option (repeatable), e.g. -O units=cm -O fps=100.",
)
overwrite_option = click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")


def _units_line(md: Any) -> list[str]:
    """``units`` and ``root`` lines of ``info``: which unit, and the evidence that chose it."""
    ev = md.get("units_evidence")
    if not isinstance(ev, dict):
        return []
    unit, by, stature = md.get("units"), ev.get("chosen_by"), ev.get("stature_m")
    text = f"units     {unit} ({md.get('scale', 0):.6g} m per unit), "
    if by == "given":
        text += "as given"
    elif by == "none":
        text += "assumed: the body has no size"
    else:
        text += f"inferred from the {by}" + (f": stature {stature:.2f} m" if stature else "")
    out = [text]
    root = md.get("root_offset")
    if isinstance(root, dict) and root.get("chosen_by") != "default":
        how = "added to" if root.get("mode") == "add" else "replaced by"
        out.append(f"root      OFFSET {how} the position channels ({root.get('chosen_by')})")
    return out


def _tree(summary: dict[str, Any]) -> list[str]:
    depth: dict[str, int] = {}
    lines = []
    for j in summary["joints"]:
        d = 0 if j["parent"] is None else depth[j["parent"]] + 1
        depth[j["name"]] = d
        lines.append("  " * (d + 1) + j["name"] + (" (root)" if j["parent"] is None else ""))
    return lines


@app.command("info")
@click.argument("file", type=PATH, help="A motion file.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
@click.option("--format", help="Format name, if the ending is ambiguous.")
@reader_options
@calibration_option
def info(file: Path, as_json: bool, format: str | None, option: tuple[str, ...], calibration: str) -> None:
    """Describe a motion file: format, joints, frames, rate, duration, bounds, warnings; for a file
    of several clips (glTF, FBX), which one was read and the others; and the hinge calibration
    mapping it onto the humanoid applies."""
    from . import load
    from .errors import MotionValueError

    options = parse_options(option)
    if format is not None:
        if "format" in options:
            raise MotionValueError("give --format or -O format=..., not both")
        options["format"] = format
    motion = load(file, **options)
    s = motion.summary()
    s["file"] = str(file)
    s["warnings"] = [in_flags(w, ("--format", "--option")) for w in s["warnings"]]
    for key in ("units", "scale", "units_evidence", "root_offset", "frames_header"):
        if key in motion.metadata:
            s[key] = motion.metadata[key]
    clips = list(motion.metadata.get("clips") or ())
    if clips:
        s["clip"], s["clips"] = motion.metadata.get("clip"), clips
    s["hinge_calibration"], cal_lines = _calibration_of(motion, calibration)
    if as_json:
        click.echo(json.dumps(s, indent=2))
        return
    lo, hi = s["bounding_box_m"]["min"], s["bounding_box_m"]["max"]
    out = [
        f"file      {file}",
        f"format    {s['format']}",
        f"frames    {s['frames']} at {s['fps']:g} Hz ({s['duration_s']:.3f} s)",
        f"joints    {len(s['joints'])} (+{s['end_sites']} end sites)",
        *_tree(s),
        "bounds    min ({:.3f}, {:.3f}, {:.3f}) m  max ({:.3f}, {:.3f}, {:.3f}) m".format(*lo, *hi),
        *_units_line(motion.metadata),
    ]
    if len(clips) > 1:
        others = [c for c in clips if c != s["clip"]]
        out.insert(2, f"clip      {s['clip']} ({clips.index(s['clip']) + 1} of {len(clips)}; "
                      f"choose another with -O clip=NAME: {', '.join(others)})")  # fmt: skip
    out.append("warnings  " + ("none" if not s["warnings"] else ""))
    out += [f"  - {w}" for w in s["warnings"]]
    out += cal_lines
    click.echo("\n".join(out))


def _calibration_of(motion: Any, calibration: str) -> tuple[Any, list[str]]:
    """The hinge calibration mapping ``motion`` onto the humanoid applies (metadata, lines)."""
    from . import to_humanoid
    from .errors import MotionError
    from .kinematics.calibration import describe_metadata

    try:
        mapped = to_humanoid(motion, calibration=calibration)
    except MotionError as e:
        return None, [f"hinge calibration: not mapped onto the humanoid ({e})"]
    meta = mapped.metadata.get("hinge_calibration")
    return meta, describe_metadata(meta)


@app.command("convert")
@click.argument("source", type=PATH, metavar="IN", help="File to read.")
@click.argument("target", type=PATH, metavar="OUT", help="File to write; its ending picks the format.")
@click.option("--humanoid", is_flag=True, help="Map onto the 14-segment humanoid first.")
@mapping_option
@click.option(
    "--calibration", help="Map onto the humanoid with this hinge calibration (see validate --help)."
)
@overwrite_option
@reader_options
def convert(
    source: Path,
    target: Path,
    humanoid: bool,
    mapping: str | None,
    calibration: str | None,
    overwrite: bool,
    option: tuple[str, ...],
) -> None:
    """Convert a motion file to another format (optionally mapped onto the humanoid)."""
    from . import load, save, to_humanoid
    from .errors import FileExists, FormatError
    from .io import formats

    if source.resolve() == target.resolve():
        raise FileExists(f"{target} is the source file; write to another path")
    if target.is_dir():
        raise FormatError(
            f"is a folder; give the file to write, e.g. {target / source.stem}.bvh (its ending picks "
            "the format)",
            path=target,
        )
    endings = sorted({e for f in formats() if f.dumps is not None for e in f.extensions})
    if target.suffix.lower() not in endings:
        raise FormatError(
            f"no format writes files ending in {target.suffix or '(none)'!r}; endings that can be written: "
            f"{', '.join(endings)}",
            path=target,
        )
    refuse_existing(target, overwrite)
    motion = load(source, **parse_options(option))
    if humanoid or mapping or calibration is not None:
        motion = to_humanoid(motion, mapping, calibration="auto" if calibration is None else calibration)
    path = save(motion, target, overwrite=overwrite)
    click.echo(f"wrote {path} ({motion.num_frames} frames, {motion.num_joints} joints, {motion.fps:g} Hz)")


def _humanoid_motion(
    file: Path, option: tuple[str, ...], mapping: str | None = None, calibration: str = "auto"
):
    from . import load, to_humanoid

    return to_humanoid(load(file, **parse_options(option)), mapping, calibration=calibration)


MAPPED_FILE = "A motion file (mapped onto the humanoid first)."


@app.command("validate")
@click.argument("file", type=PATH, help=MAPPED_FILE)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.option(
    "--tolerance",
    type=float,
    callback=between(0, 180, "deg", open_high=True),
    help="Allowed excursion outside a joint's area [deg]; default 5 (IMU) or 2 (mocap).",
)
@click.option(
    "--min-run",
    type=click.IntRange(min=1),
    help="Ignore violations shorter than this many frames (default 3).",
)
@click.option(
    "--mode", default="anatomy", help="Areas: anatomy (the body's range), limits (the editing model), legacy."
)
@mapping_option
@calibration_option
@reader_options
def validate(
    file: Path,
    as_json: bool,
    tolerance: float | None,
    min_run: int | None,
    mode: str,
    mapping: str | None,
    calibration: str,
    option: tuple[str, ...],
) -> None:
    """Validate a motion on the Motion-Sphere and by position; exit code 1 when it violates."""
    from .sphere import validate as run

    motion = _humanoid_motion(file, option, mapping, calibration)
    with naming(file):
        report = run(motion, tolerance_deg=tolerance, min_run=min_run, mode=mode)
    click.echo(json.dumps(report.to_dict(), indent=2) if as_json else str(report))
    if not report.ok:
        raise click.exceptions.Exit(1)


@app.command("repair")
@click.argument("file", type=PATH, help=MAPPED_FILE)
@click.option("--out", "-o", type=PATH, required=True, help="File to write the repaired motion to.")
@click.option(
    "--tolerance",
    type=float,
    default=0.0,
    callback=between(0, 180, "deg", open_high=True),
    help="Excursion left alone [deg].",
)
@click.option(
    "--falloff",
    type=click.IntRange(min=0),
    default=8,
    help="Frames over which each correction fades in and out.",
)
@overwrite_option
@calibration_option
@reader_options
def repair(
    file: Path,
    out: Path,
    tolerance: float,
    falloff: int,
    overwrite: bool,
    calibration: str,
    option: tuple[str, ...],
) -> None:
    """Bring every frame back inside its joint areas with the smallest smooth change."""
    from . import save
    from .sphere import repair as run

    refuse_existing(out, overwrite)
    motion = _humanoid_motion(file, option, calibration=calibration)
    with naming(file):
        fixed, report = run(motion, tolerance_deg=tolerance, falloff_frames=falloff)
    path = save(fixed, out, overwrite=overwrite)
    click.echo(f"{report}\nwrote {path}")
    if not report.ok:
        raise click.exceptions.Exit(1)


@app.command("sphere")
@click.argument("file", type=PATH, help=MAPPED_FILE)
@click.option("--out", "-o", type=PATH, required=True, help="Picture to write: .png, .pdf, .svg or .html.")
@click.option("--bone", help="One bone, e.g. r_upper_arm.")
@click.option("--limb", help="right_arm, left_arm, right_leg, left_leg, trunk.")
@click.option("--body", is_flag=True, help="The full-body sheet (the default).")
@click.option("--compare", type=PATH, help="A second motion overlaid in grey.")
@click.option("--legacy", is_flag=True, help="The authors' fixed forearm/shank areas.")
@click.option(
    "--tolerance",
    type=float,
    callback=between(0, 90, "deg", open_high=True),
    help="Excursion not marked as a violation [deg]; default as validate's.",
)
@overwrite_option
@mapping_option
@calibration_option
@reader_options
def sphere(
    file: Path,
    out: Path,
    bone: str | None,
    limb: str | None,
    body: bool,
    compare: Path | None,
    legacy: bool,
    tolerance: float | None,
    overwrite: bool,
    mapping: str | None,
    calibration: str,
    option: tuple[str, ...],
) -> None:
    """Draw the Motion-Sphere of a bone, a limb or the whole body (PNG/PDF/SVG, or interactive HTML)."""
    given = [flag for flag, on in (("--bone", bone), ("--limb", limb), ("--body", body)) if on]
    if len(given) > 1:
        raise click.BadParameter(f"give one of --bone, --limb or --body, not {' and '.join(given)}")
    refuse_existing(out, overwrite)
    motion = _humanoid_motion(file, option, mapping, calibration)
    other = None if compare is None else _humanoid_motion(compare, option, mapping, calibration)
    common = {"compare": other, "mode": "legacy" if legacy else "anatomy", "tolerance_deg": tolerance,
              "overwrite": overwrite}  # fmt: skip
    if out.suffix.lower() in (".html", ".htm"):
        from .sphere.render_html import render_html

        path = render_html(motion, out, bone=bone, limb=limb, body=not (bone or limb), **common)
    else:
        from .sphere import render

        if bone:
            path = render.render_bone(motion, bone, out, **common)
        elif limb:
            path = render.render_limb(motion, limb, out, **common)
        else:
            path = render.render_body(motion, out, **common)
    click.echo(f"wrote {path}")


@app.command("contacts")
@click.argument("file", type=PATH, help=MAPPED_FILE)
@click.option(
    "--props", type=PATH, help="JSON list of props (sphere, bar, box, ground), see docs/scenarios.md."
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.option(
    "--contact-tol",
    type=click.FloatRange(min=0.0),
    default=0.005,
    help="Distance that counts as touching [m].",
)
@reader_options
def contacts(
    file: Path, props: Path | None, as_json: bool, contact_tol: float, option: tuple[str, ...]
) -> None:
    """Self-contacts, prop contacts and ground penetration per frame."""
    from .constraints import check_contacts

    items = [] if props is None else _read_props(props)
    motion = _humanoid_motion(file, option)
    with naming(file):
        report = check_contacts(motion, items, contact_tol=contact_tol)
    click.echo(json.dumps(report.to_dict(), indent=2) if as_json else str(report))


def _json_kind(value: Any) -> str:
    """What a JSON value is, in JSON's words."""
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    return "a number"


def _read_props(path: Path) -> list[Any]:
    """The props of a JSON file (a list of objects with a "kind"); errors name the file."""
    from .constraints import prop_from_dict
    from .errors import FormatError, MotionError

    try:
        data = json.loads(path.read_text("utf-8"))
    except json.JSONDecodeError as e:
        raise FormatError(f"not valid JSON: {e.msg}", path=path, line=e.lineno) from None
    except UnicodeDecodeError:
        raise FormatError("not a UTF-8 text file", path=path) from None
    example = '[{"kind": "sphere", "id": "target", "center": [0.5, -0.2, 1.3], "radius": 0.1}]'
    if not isinstance(data, list):
        raise FormatError(
            f"a props file holds a list of props, such as {example}; got {_json_kind(data)}", path=path
        )
    items = []
    for i, d in enumerate(data):
        if not isinstance(d, dict):
            raise FormatError(
                f'{_json_kind(d)}, not an object with a "kind"', path=path, field=f"prop {i + 1}"
            )
        try:
            items.append(prop_from_dict(d))
        except MotionError as e:
            raise FormatError(str(e), path=path, field=f"prop {i + 1}") from None
    return items


@app.command("demo")
@click.option(
    "--out", type=PATH, default="motionsphere-demo", help="Folder to write into (created if needed)."
)
@click.option("--variant", default="male", help="Body: male, female or skeletal.")
@click.option("--height", type=float, default=1.75, help="Stature [m].")
@click.option(
    "--fps", type=float, default=60.0, callback=between(0, 1000, "Hz", open_low=True), help="Frame rate [Hz]."
)
def demo(out: Path, variant: str, height: float, fps: float) -> None:
    """Author a boxing hook on the humanoid from key poses and write it as BVH and OpenIA text.

    The files hook.bvh and hook.txt in OUT are the demo's own and are replaced on each run.
    """
    from . import humanoid as build
    from . import save
    from .demo import boxing_hook
    from .errors import FileExists

    if out.exists() and not out.is_dir():
        raise FileExists(f"{out} is a file; --out names the folder to write into (made if needed)")

    model = build(variant, height)
    motion = boxing_hook(model, fps=fps)
    written = [save(motion, out / "hook.bvh", overwrite=True), save(motion, out / "hook.txt", overwrite=True)]
    s = motion.summary()
    click.echo(
        f"authored a right boxing hook on the {model!r}: {motion.num_frames} frames at {fps:g} Hz "
        f"({s['duration_s']:.2f} s), {len(s['joints'])} segments"
    )
    for p in written:
        click.echo(f"  wrote {p}")
    click.echo(f"next: motionsphere info {written[0]}")


def _register_command_groups() -> None:
    import importlib

    from .commands import MODULES

    for name in MODULES:
        importlib.import_module(f".commands.{name}", __package__).register(app)


_register_command_groups()


def _subcommand(command: click.Command, args: list[str]) -> click.Command:
    """The (sub)command that ``args`` run, as far as they name one."""
    for a in args:
        sub = command.commands.get(a) if isinstance(command, click.Group) else None
        if sub is None:
            break
        command = sub
    return command


def _flags_of(command: click.Command) -> set[str]:
    return {o for p in command.params for o in p.opts}


def _error_line(e: BaseException, flags: Collection[str] = ()) -> str:
    """One line for a user error: motionsphere's own message (its hint as one of ``flags``, the
    command's options), or a file the system refused."""
    if isinstance(e, MotionError):
        text = e.render(hint_for(flags))
    elif isinstance(e, OSError) and e.strerror:
        where = "" if e.filename is None else f"{e.filename}: "
        text = f"{where}{e.strerror}" + ("" if e.filename2 is None else f" (-> {e.filename2})")
    else:
        text = str(e)
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app; every user error is one line on stderr and exit code 2.

    Usage errors (click's checks of arguments and flags) end with where the help is; motionsphere's
    own errors (bad files, bad options) are told in the words of the command line. Anything else
    is a bug and keeps its traceback.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        code = app.main(args=args, prog_name="motionsphere", standalone_mode=False)
    except click.exceptions.NoArgsIsHelpError as e:  # a bare group: its help is the answer
        click.echo(e.format_message())
        return 0
    except click.ClickException as e:
        ctx = getattr(e, "ctx", None)
        see = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        click.echo(f"motionsphere: error: {' '.join(e.format_message().split())}{see}", err=True)
        return 2
    except click.Abort:
        click.echo("motionsphere: aborted", err=True)
        return 1
    except (MotionError, OSError) as e:  # a bad file or option; a folder that cannot be made
        flags = _flags_of(_subcommand(app, args))
        message = in_flags(_error_line(e, flags), flags)
        click.echo(f"motionsphere: error: {message}", err=True)
        return 2
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())

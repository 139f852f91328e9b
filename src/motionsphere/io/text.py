"""Per-segment positions and quaternions as text (the paper's output format): CSV and TSV.

One row per frame, columns chosen by name in a header row, and ``#`` comment lines before it that
let the reader rebuild the skeleton and the Motion exactly::

    # motionsphere text v1
    # fps: 60.0
    # space: global
    # parents: pelvis=;chest=pelvis;r_upper_arm=chest;...
    # offsets: pelvis=0.0 0.0 0.93;chest=0.0 0.0 0.1;...
    # end_sites: r_hand=0.0 0.0 -0.18;...
    # humanoid: variant=male;height=1.75
    frame,time_s,pelvis.px,pelvis.py,pelvis.pz,pelvis.qw,pelvis.qx,pelvis.qy,pelvis.qz,chest.px,...
    0,0.0,0.0,0.0,0.93,1.0,0.0,0.0,0.0,...

Positions are metres (Z up), quaternions (w, x, y, z). ``space="global"`` (the default) writes world
positions and orientations of every segment; ``space="local"`` writes each joint's translation from
its parent (the root: its world position) and its rotation relative to the parent. Numbers are
written with ``repr`` (the shortest text that reads back to the same float64), so local files
round-trip bit for bit and global ones to 1e-12 (the products that turn global into local).

The reader takes the columns by header name (any order; unknown columns are ignored with a
warning). A file without ``# parents:`` (e.g. hand-made) is read as one root per segment, each
placed by its own columns, so its global poses are still exact. Every problem is a
:class:`~motionsphere.errors.FormatError` naming the line and the column.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..bounds import FPS_RANGE
from ..errors import FormatError, MotionValueError
from ..motion import Motion
from ..rotations import quat_apply, quat_conjugate, quat_multiply
from ..skeleton import Skeleton
from .registry import Format, read_bytes

__all__ = ["FORMAT", "FORMATS", "FORMAT_TSV", "MAGIC", "dumps_text", "load_text", "parse_text"]

MAGIC = "# motionsphere text v1"
_FIELDS = ("px", "py", "pz", "qw", "qx", "qy", "qz")
_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z", re.ASCII)
_NOT_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)\Z", re.IGNORECASE)
_BAD_NAME = re.compile(r"[,;=\t\n\r\"#]")
_UNIT_TOL = 1e-3


# --- writing ----------------------------------------------------------------------------------------


def dumps_text(motion: Motion, *, space: str = "global", delimiter: str = ",") -> str:
    """Render a motion as position + quaternion text.

    Parameters
    ----------
    motion : Motion
    space : {"global", "local"}
        World positions [m] and orientations of every segment, or translations and rotations
        relative to the parent.
    delimiter : {",", "\\t"}
        CSV or TSV.

    Returns
    -------
    str
        The comment lines, the header row and one row per frame (LF line ends).
    """
    if not isinstance(motion, Motion):
        raise MotionValueError(f"dumps_text takes a Motion, got {type(motion).__name__}")
    if space not in ("global", "local"):
        raise MotionValueError(f"space must be 'global' or 'local', got {space!r}")
    if delimiter not in (",", "\t"):
        raise MotionValueError(f"delimiter must be ',' or a tab, got {delimiter!r}")
    sk = motion.skeleton
    for name in sk.names:
        if _BAD_NAME.search(name) or name != name.strip() or name in ("frame", "time_s"):
            raise FormatError(f"joint name {name!r} cannot be a text column (it holds , ; = \" # or a tab, "
                              "has spaces at an end, or is frame/time_s)", field=name)  # fmt: skip
    if space == "global":
        pos, rot = motion.global_positions, motion.global_rotations
    else:
        pos, rot = motion.local_translations, motion.local_rotations
    names = sk.names

    def vec(v) -> str:
        return " ".join(repr(float(x)) for x in v)

    parents = ";".join(f"{n}={'' if p < 0 else names[p]}" for n, p in zip(names, sk.parents, strict=True))
    offsets = ";".join(f"{n}={vec(o)}" for n, o in zip(names, sk.offsets, strict=True))
    ends = ";".join(f"{names[p]}={vec(o)}" for p, o in zip(sk.end_site_parents, sk.end_site_offsets,
                                                           strict=True))  # fmt: skip
    lines = [MAGIC, f"# fps: {motion.fps!r}", f"# space: {space}", f"# parents: {parents}",
             f"# offsets: {offsets}", f"# end_sites: {ends}"]  # fmt: skip
    hum = motion.metadata.get("humanoid")
    if isinstance(hum, dict) and {"variant", "height"} <= set(hum):
        lines.append(f"# humanoid: variant={hum['variant']};height={float(hum['height'])!r}")
    lines.append(delimiter.join(["frame", "time_s"] + [f"{n}.{f}" for n in names for f in _FIELDS]))
    n = motion.num_frames
    table = np.concatenate((motion.times[:, None], np.concatenate((pos, rot), axis=2).reshape(n, -1)), axis=1)
    body = str(table.tolist())[2:-2].replace("], [", "\n").replace(", ", delimiter)  # repr of every float
    rows = "\n".join(f"{i}{delimiter}{row}" for i, row in enumerate(body.split("\n")))
    return "\n".join(lines) + "\n" + rows + "\n"


# --- reading ----------------------------------------------------------------------------------------


def load_text(path: str | Path, *, fps: float | None = None) -> Motion:
    """Read a position + quaternion text file (CSV or TSV, told apart by its header row).

    Parameters
    ----------
    path : str or Path
    fps : float, optional
        Frame rate [Hz] overriding the file's ``# fps:`` (needed when a file has neither it nor a
        ``time_s`` column).

    Returns
    -------
    Motion
        The skeleton of the ``# parents/offsets/end_sites`` lines and the poses of the columns;
        ``metadata`` has ``format``, ``source``, ``space``, ``humanoid`` (when written) and
        ``warnings``.
    """
    path = Path(path)
    return parse_text(read_bytes(path), path=path, fps=fps)


def parse_text(text: str | bytes, *, path: str | Path | None = None, fps: float | None = None) -> Motion:
    """Parse the contents of a text file (see :func:`load_text`); ``path`` names it in messages."""
    if isinstance(text, bytes | bytearray):
        if b"\0" in text:
            raise FormatError("binary data (NUL byte), not a text file", path=path,
                              line=text.count(b"\n", 0, text.index(b"\0")) + 1)  # fmt: skip
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as e:
            raise FormatError("bytes that are not UTF-8 text; binary data?", path=path,
                              line=bytes(text).count(b"\n", 0, e.start) + 1) from None  # fmt: skip
    if not isinstance(text, str):
        raise MotionValueError(f"parse_text takes str or bytes, got {type(text).__name__}")
    if fps is not None and (isinstance(fps, bool) or not isinstance(fps, int | float)
                            or not 0 < fps < math.inf):  # fmt: skip
        raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")
    text = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    warns: list[str] = []
    info: dict[str, tuple[str, int]] = {}
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        s = lines[k].strip()
        if s.startswith("# motionsphere text"):
            if s != MAGIC:
                raise FormatError(f"unsupported version {s[2:]!r} (this reader reads {MAGIC[2:]!r})",
                                  path=path, line=k + 1)  # fmt: skip
            info["magic"] = (s, k + 1)
        elif ":" in s:
            key, _, value = s.lstrip("#").partition(":")
            info.setdefault(key.strip().lower(), (value.strip(), k + 1))
        k += 1
    if k == len(lines):
        raise FormatError("no header row (frame, time_s, <segment>.px ...)", path=path,
                          line=max(1, len(text.rstrip("\n").split("\n"))))  # fmt: skip
    if "magic" not in info:
        warns.append(f"no {MAGIC!r} line: read as a plain table of positions and quaternions")
    header_line = k + 1
    delim = "\t" if "\t" in lines[k] else ","
    columns = [c.strip().strip('"').strip() for c in lines[k].split(delim)]
    values = _table(text[sum(len(ln) + 1 for ln in lines[: k + 1]) :], header_line, columns, delim, path)
    return _build(values, columns, info, header_line, fps, path, warns)


def _table(body: str, header_line: int, columns: list[str], delim: str, path) -> NDArray:
    """The numbers (F, C) below the header: numpy's parser first, then a careful pass naming what is
    wrong (line and column)."""
    if not body.strip():
        raise FormatError("no data rows below the header", path=path, line=header_line)
    rows = body.split("\n")
    width = len(columns)
    if '"' not in body and "#" not in body and "_" not in body and body.isascii():
        try:
            values = np.loadtxt(rows, delimiter=delim, comments=None, dtype=np.float64, ndmin=2)
        except ValueError:
            values = None
        if values is not None and values.shape[1] == width and np.isfinite(values).all():
            return values
    out = []
    for i, row in enumerate(rows, start=header_line + 1):
        s = row.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip().strip('"').strip() for c in row.split(delim)]
        if len(cells) != width:
            raise FormatError(f"{len(cells)} values, but the header names {width} columns", path=path, line=i)
        for c, name in zip(cells, columns, strict=True):
            if not _NUM.match(c) or not math.isfinite(float(c)):
                what = "not finite" if _NUM.match(c) or _NOT_FINITE.match(c) else "not a number"
                raise FormatError(f"{what}: {c[:40]!r}", path=path, line=i, field=name)
        out.append([float(c) for c in cells])
    if not out:
        raise FormatError("no data rows below the header", path=path, line=header_line)
    return np.array(out)


def _entries(value: str, line: int, key: str, path) -> list[tuple[str, str]]:
    out = []
    for item in value.split(";"):
        if not item.strip():
            continue
        name, eq, rest = item.partition("=")
        if not eq or not name.strip():
            raise FormatError(f"expected name=value entries separated by ';', got {item.strip()[:40]!r}",
                              path=path, line=line, field=key)  # fmt: skip
        out.append((name.strip(), rest.strip()))
    return out


def _vector(text: str, line: int, key: str, path) -> list[float]:
    parts = text.split()
    if len(parts) != 3 or not all(_NUM.match(p) and math.isfinite(float(p)) for p in parts):
        raise FormatError(f"expected 3 finite numbers, got {text[:40]!r}", path=path, line=line, field=key)
    return [float(p) for p in parts]


def _build(values, columns, info, header_line, fps, path, warns) -> Motion:
    where = {c: i for i, c in enumerate(columns)}
    if len(where) != len(columns):
        dup = next(c for i, c in enumerate(columns) if c in columns[:i])
        raise FormatError("column named twice", path=path, line=header_line, field=dup)
    if "parents" in info:
        value, line = info["parents"]
        entries = _entries(value, line, "parents", path)
        names = [n for n, _ in entries]
        if len(set(names)) != len(names) or not names:
            raise FormatError("each joint must be listed once", path=path, line=line, field="parents")
        index = {n: i for i, n in enumerate(names)}
        for n, p in entries:
            if p and p not in index:
                raise FormatError(f"parent {p!r} of {n!r} is not a joint", path=path, line=line,
                                  field="parents")  # fmt: skip
        parents = np.array([index[p] if p else -1 for _, p in entries])
        bad = [n for j, n in enumerate(names) if parents[j] >= j]
        if bad or parents[0] != -1:
            raise FormatError(f"joints must come after their parents ({(bad or names)[0]!r})", path=path,
                              line=line, field="parents")  # fmt: skip
    else:
        names = list(dict.fromkeys(c.rsplit(".", 1)[0] for c in columns if c.rsplit(".", 1)[-1] in _FIELDS))
        parents = np.full(len(names), -1)
        if not names:
            raise FormatError("no <segment>.px ... columns", path=path, line=header_line)
        warns.append("no '# parents:' line: every segment is read as its own root")
    missing = [f"{n}.{f}" for n in names for f in _FIELDS if f"{n}.{f}" not in where]
    if missing:
        raise FormatError(f"missing column(s) {', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''}",
                          path=path, line=header_line, field=missing[0])  # fmt: skip
    used = {f"{n}.{f}" for n in names for f in _FIELDS} | {"frame", "time_s"}
    extra = [c for c in columns if c not in used]
    if extra:
        warns.append(f"columns ignored: {', '.join(extra[:10])}")
    cols = np.array([[where[f"{n}.{f}"] for f in _FIELDS] for n in names])
    data = values[:, cols]  # (F, J, 7)
    pos, rot = data[..., :3], data[..., 3:]
    with np.errstate(over="ignore"):  # a huge component: its norm is inf, refused just below
        norm = np.linalg.norm(rot, axis=-1)
    off = np.abs(norm - 1.0) > _UNIT_TOL
    if off.any():
        f, k = (int(v) for v in np.argwhere(off)[0])
        raise FormatError(f"quaternion of norm {norm[f, k]:.6g}, not a rotation", path=path,
                          line=header_line + 1 + f, field=f"{names[k]}.qw..qz")  # fmt: skip

    space, line = info.get("space", ("global", header_line))
    if space not in ("global", "local"):
        raise FormatError(f"space must be global or local, got {space[:20]!r}", path=path, line=line,
                          field="space")  # fmt: skip
    if "space" not in info:
        warns.append("no '# space:' line: read as global positions and orientations")
    if space == "global":
        g_rot = rot
        local = rot.copy()
        nonroot = parents >= 0
        p = parents[nonroot]
        local[:, nonroot] = quat_multiply(quat_conjugate(rot[:, p]), rot[:, nonroot])
        trans = pos.copy()
        trans[:, nonroot] = quat_apply(quat_conjugate(g_rot[:, p]), pos[:, nonroot] - pos[:, p])
    else:
        local, trans = rot, pos
    if "offsets" in info:
        value, line = info["offsets"]
        listed = _entries(value, line, "offsets", path)
        given = {n: _vector(v, line, "offsets", path) for n, v in listed}
        if len(given) != len(listed):
            raise FormatError("a joint's offset is given twice", path=path, line=line, field="offsets")
        if set(given) != set(names):
            raise FormatError("offsets must list every joint once", path=path, line=line, field="offsets")
        offsets = np.array([given[n] for n in names])
    else:
        offsets = trans[0].copy()
        if "parents" in info:
            warns.append("no '# offsets:' line: the first frame's translations are the rest offsets")
    end_p, end_o = [], []
    if "end_sites" in info:
        value, line = info["end_sites"]
        for n, v in _entries(value, line, "end_sites", path):
            if n not in names:
                raise FormatError(f"end site of unknown joint {n!r}", path=path, line=line, field="end_sites")
            end_p.append(names.index(n))
            end_o.append(_vector(v, line, "end_sites", path))
    sk = Skeleton(tuple(names), parents, offsets, np.array(end_p, np.int64), np.array(end_o).reshape(-1, 3))
    tol = 0.0 if space == "local" else 1e-9
    moved = np.abs(trans - offsets).max(axis=(0, 2)) > tol
    moved[0] = False
    joint_tr = None
    if moved.any():
        joint_tr = np.broadcast_to(offsets, trans.shape).copy()
        joint_tr[:, moved] = trans[:, moved]
    rate = _rate(values, where, info, fps, path, warns, header_line)
    meta = {"format": "text", "source": None if path is None else str(path), "space": space,
            "warnings": warns}  # fmt: skip
    if "humanoid" in info:
        value, line = info["humanoid"]
        h = dict(_entries(value, line, "humanoid", path))
        try:
            meta["humanoid"] = {"variant": h["variant"], "height": float(h["height"])}
        except (KeyError, ValueError):
            raise FormatError("expected variant=...;height=...", path=path, line=line,
                              field="humanoid") from None  # fmt: skip
    try:
        return Motion(sk, rate, trans[:, 0], local, joint_tr, metadata=meta)
    except MotionValueError as e:
        raise FormatError(str(e), path=path, line=header_line) from None


def _rate(values, where, info, fps, path, warns, header_line) -> float:
    times = values[:, where["time_s"]] if "time_s" in where else None
    if "frame" in where:
        frames = values[:, where["frame"]]
        if not np.array_equal(frames, np.round(frames)):
            f = int(np.argmax(frames != np.round(frames)))
            raise FormatError("frame numbers must be whole", path=path, line=header_line + 1 + f,
                              field="frame")  # fmt: skip
        if len(frames) > 1 and not (np.diff(frames) == 1).all():
            warns.append("frame numbers do not count up by one; rows are read as consecutive frames")
    if fps is None and "fps" in info:
        value, line = info["fps"]
        if not _NUM.match(value) or not FPS_RANGE[0] <= float(value) <= FPS_RANGE[1]:
            raise FormatError(f"fps must be a number of {FPS_RANGE[0]:g} to {FPS_RANGE[1]:g} Hz, got "
                              f"{value[:40]!r}", path=path, line=line, field="fps")  # fmt: skip
        fps = float(value)
    if fps is None:
        if times is None or len(times) < 2 or not (np.diff(times) > 0).all():
            raise FormatError("no '# fps:' line and no increasing time_s column: pass fps=...", path=path,
                              line=header_line)  # fmt: skip
        with np.errstate(over="ignore", divide="ignore"):
            fps = 1.0 / float(np.median(np.diff(times)))
        if not FPS_RANGE[0] <= fps <= FPS_RANGE[1]:
            lo, hi = FPS_RANGE
            raise FormatError(f"the time_s column gives {fps:g} Hz, outside {lo:g} to {hi:g} Hz",
                              path=path, line=header_line, field="time_s")  # fmt: skip
        warns.append(f"fps: no '# fps:' line; {fps:.6g} Hz from the time_s column")
    elif times is not None and len(times) > 1:
        expect = (np.arange(len(times)) / fps) + times[0]
        if np.abs(times - expect).max() > 1e-6 * max(1.0, float(np.abs(times).max())):
            warns.append("time_s does not match the frame rate; the frame rate is used")
    return float(fps)


def _sniff(head: bytes) -> bool:
    return head.lstrip(b"\xef\xbb\xbf").lstrip().startswith(MAGIC.encode())


def _dumps_tsv(motion: Motion, *, space: str = "global") -> str:
    return dumps_text(motion, space=space, delimiter="\t")


def _dumps_csv(motion: Motion, *, space: str = "global") -> str:
    return dumps_text(motion, space=space, delimiter=",")


FORMAT = Format(
    name="text",
    extensions=(".csv",),
    load=load_text,
    dumps=_dumps_csv,
    sniff=_sniff,
    description="per-segment positions [m] and quaternions (w, x, y, z) as CSV (global or local)",
)
FORMAT_TSV = Format(
    name="text-tsv",
    extensions=(".tsv",),
    load=load_text,
    dumps=_dumps_tsv,
    sniff=_sniff,
    description="per-segment positions [m] and quaternions (w, x, y, z) as TSV (global or local)",
)
#: Both flavours; the registry takes ``FORMAT`` (and ``FORMATS`` where it supports several).
FORMATS = (FORMAT, FORMAT_TSV)

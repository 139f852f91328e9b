"""ASF/AMC (Acclaim; the CMU motion-capture database): skeleton from ``.asf``, motion from ``.amc``.

Conventions (FORMATS.md "ASF/AMC basics"; checked against CMU's BVH of trial 01_01, whose global
rotations they reproduce to 3e-4°, the rounding of its 4 decimals):

* a bone's axis frame ``C`` applies the ``axis`` angles in the stated order about fixed axes
  (``axis ax ay az XYZ``: ``C = Rz(az)·Ry(ay)·Rx(ax)``, scipy's lower-case ``"xyz"``);
* its AMC values are the ``dof`` angles, applied in the listed order the same way (``dof rx ry rz``:
  ``M = Rz·Ry·Rx``); the root's are the rotation channels of ``:root order``, its translation
  ``TX TY TZ`` (replacing the ASF ``position``);
* relative to its parent, in the world-aligned rest frame motionsphere uses (rest rotations are the
  identity), the bone turns by ``L = C·M·C⁻¹`` and reaches from its start to ``direction·length``.

The skeleton has a joint per bone at the bone's start (``root`` first, then the bones depth first in
``:hierarchy`` order) and an end site at the tip of each bone without children. Lengths are in
``:units length`` (CMU's 0.45: inches = value / 0.45), turned to metres; the Y-up file is turned to
the Z-up world by ``Rx(+90°)`` as for BVH. AMC stores no frame rate: ``fps`` (default 120 Hz, CMU's,
with a warning). ASF ``limits`` bound the dof angles, i.e. ``M``, not ``L``: :func:`asf_limits`
gives them as JointLimits on :func:`asf_dof_rotations`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FormatError, MotionValueError, OptionHint
from ..motion import Motion
from ..rotations import quat_apply, quat_conjugate, quat_multiply
from ..skeleton import Skeleton
from .asf import _NUM, AsfBone, AsfFile, _dfs, parse_asf
from .bvh import UNITS
from .registry import Format, read_bytes

if TYPE_CHECKING:
    from ..kinematics.limits import JointLimits

__all__ = ["FORMAT", "AsfBone", "AsfFile", "asf_dof_rotations", "asf_limits", "asf_local_rotations",
           "load_asfamc", "parse_amc", "parse_asf"]  # fmt: skip

#: CMU's capture rate, assumed when ``fps`` is not given (AMC files store none).
DEFAULT_FPS = 120.0
_FRAME_LINE = re.compile(r"^[ \t]*[0-9]+[ \t]*$", re.MULTILINE)
_UP_TO_Z = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])  # Rx(+90°): file y -> world z


# --- the skeleton ---------------------------------------------------------------------------------


def _to_rad(asf: AsfFile) -> float:
    return math.pi / 180.0 if asf.angle_unit == "deg" else 1.0


def _euler_quat(angles: ArrayLike, order: str) -> NDArray:
    """``R_last ⋯ R_first`` (..., 4) of angles [rad] (..., k) about the fixed axes ``order`` ("xz").

    scipy's ``Rotation.from_euler(order.lower(), angles)``, computed as the product of the elementary
    turns: scipy takes 1 µs a rotation, this 15 times less (``tests/test_asfamc.py`` checks both agree).
    """
    a = np.asarray(angles, dtype=np.float64)
    c, s = np.cos(0.5 * a), np.sin(0.5 * a)
    q = None
    for k, axis in enumerate(order.lower()):
        e = np.zeros(a.shape[:-1] + (4,))
        e[..., 0], e[..., 1 + "xyz".index(axis)] = c[..., k], s[..., k]
        q = e if q is None else quat_multiply(e, q)
    return q


@dataclass(frozen=True)
class _Layout:
    skeleton: Skeleton
    axes: NDArray  # (J, 4): each joint's C in the world
    dof: tuple[str, ...]  # per joint, scipy's extrinsic order of its rotation values ("" for none)
    scale: float  # metres per file unit
    frame: NDArray  # (4,) file -> world


def _layout(asf: AsfFile, up: str, units: str | float) -> _Layout:
    if units == "auto":
        scale = UNITS["inch"] / asf.length_scale
    elif isinstance(units, str) and units in UNITS:
        scale = UNITS[units]
    elif isinstance(units, int | float) and not isinstance(units, bool) and 0 < units < math.inf:
        scale = float(units)
    else:
        raise MotionValueError(f"units must be 'auto', {', '.join(map(repr, UNITS))} or metres per unit "
                               f"(> 0); got {units!r}")  # fmt: skip
    if not isinstance(up, str) or up.lower() not in ("y", "z"):
        raise MotionValueError(f"up must be 'y' or 'z', got {up!r}")
    c = _UP_TO_Z if up.lower() == "y" else np.array([1.0, 0.0, 0.0, 0.0])
    order = _dfs(asf.hierarchy)
    index = {n: i for i, n in enumerate(order)}
    bone = {b.name: b for b in asf.bones}
    parent = {k: p for p, kids in asf.hierarchy.items() for k in kids}
    vec = {n: np.multiply(b.direction, b.length) for n, b in bone.items()} | {"root": np.zeros(3)}
    offsets = np.array([asf.root_position] + [vec[parent[n]] for n in order[1:]], dtype=float)
    leaves = [index[n] for n in order[1:] if not asf.hierarchy.get(n)]
    ends = np.array([vec[order[j]] for j in leaves]).reshape(-1, 3)
    angles = np.array([asf.root_orientation] + [bone[n].axis for n in order[1:]]) * _to_rad(asf)
    orders = [asf.root_axis] + [bone[n].axis_order for n in order[1:]]
    axes = np.empty((len(order), 4))
    for o in set(orders):  # one scipy call per order
        rows = [k for k, x in enumerate(orders) if x == o]
        axes[rows] = _euler_quat(angles[rows], o)
    dof = ("".join(t[1].lower() for t in asf.root_order if t[0] == "R"),)
    dof += tuple("".join(d[1] for d in bone[n].dof) for n in order[1:])
    parents = np.array([-1] + [index[parent[n]] for n in order[1:]])
    sk = Skeleton(tuple(order), parents, quat_apply(c, offsets) * scale, np.array(leaves, np.int64),
                  quat_apply(c, ends) * scale)  # fmt: skip
    return _Layout(sk, quat_multiply(c, axes), dof, scale, c)


# --- AMC ------------------------------------------------------------------------------------------


def _parse_amc(text: str, path, asf: AsfFile, lay: _Layout) -> tuple[NDArray, bool, list[str]]:
    """The AMC values (F, columns), columns per joint in skeleton order; degrees?; warnings."""
    sk = lay.skeleton
    counts = [len(asf.root_order)] + [len(d) for d in lay.dof[1:]]
    degrees, warns = asf.angle_unit == "deg", []
    first = _FRAME_LINE.search(text)
    head_lines = text.count("\n", 0, first.start()) if first else text.count("\n") + 1
    for i, raw in enumerate(text[: first.start() if first else len(text)].split("\n"), start=1):
        s = raw.strip()
        key = s.split()[0].upper() if s else ""
        if key in (":DEGREES", ":RADIANS"):
            degrees = key == ":DEGREES"
        elif s and s[0] == ":" and key != ":FULLY-SPECIFIED":
            warns.append(f"line {i}: unknown AMC header {key} ignored")
        elif s and s[0] not in ":#":
            raise FormatError(f"expected a frame number, found {s[:40]!r}", path=path, line=i)
    if first is None:
        raise FormatError("no frames (an AMC file lists a frame number, then one line per bone)",
                          path=path, line=max(1, text.rstrip().count("\n") + 1))  # fmt: skip
    body = text[first.start() :]
    fast = _fast_amc(body, sk.names, counts)
    if fast is not None:
        return fast, degrees, warns
    return _slow_amc(body, head_lines + 1, path, sk.names, counts, warns), degrees, warns


def _fast_amc(body: str, names: tuple[str, ...], counts: list[int]) -> NDArray | None:
    """Every frame lists the bones of the first frame in its order: one split, strided checks.

    None when the file is anything else (the slow path then reads it, or says what is wrong).
    """
    second = _FRAME_LINE.search(body, 1)
    first = body[: second.start() if second else len(body)].split("\n")[1:]
    seq = [ln.split()[0] for ln in first if ln.strip()]
    index = {n: i for i, n in enumerate(names)}
    js = [index.get(n, -1) for n in seq]
    needed = {j for j, c in enumerate(counts) if c}
    if (
        "#" in body
        or ":" in body
        or not body.isascii()
        or -1 in js
        or len(set(js)) != len(js)
        or not (needed <= set(js))
    ):
        return None
    toks = body.split()
    period = 1 + sum(1 + counts[j] for j in js)
    n_frames, extra = divmod(len(toks), period)
    if extra or not toks[0].isdigit() or body.count("_") != n_frames * sum(n.count("_") for n in seq):
        return None
    if toks[0::period] != [str(k) for k in range(int(toks[0]), int(toks[0]) + n_frames)]:
        return None
    cols: dict[int, list[list[str]]] = {}
    pos = 1
    for n, j in zip(seq, js, strict=True):
        if toks[pos::period].count(n) != n_frames:
            return None
        cols[j] = [toks[pos + 1 + k :: period] for k in range(counts[j])]
        pos += 1 + counts[j]
    flat = [c for j in sorted(needed) for c in cols[j]]
    try:
        vals = np.fromiter(map(float, chain.from_iterable(flat)), np.float64, len(flat) * n_frames)
    except ValueError:
        return None
    vals = vals.reshape(-1, n_frames)
    return np.ascontiguousarray(vals.T) if np.isfinite(vals).all() else None


def _slow_amc(body, line0, path, names, counts, warns) -> NDArray:
    """Any order of bones, with a FormatError naming the line of anything wrong."""
    index = {n: i for i, n in enumerate(names)}
    start = np.concatenate(([0], np.cumsum(counts)[:-1]))
    frames, frame_lines, rows = [], [], []  # rows: (frame, joint, line, values)
    for i, raw in enumerate(body.split("\n"), start=line0):
        s = raw.strip()
        if not s or s[0] == "#":
            continue
        parts = s.split()
        if s[0] == ":":
            raise FormatError(f"header line {parts[0]} after the first frame", path=path, line=i)
        if len(parts) == 1 and parts[0].isascii() and parts[0].isdigit():
            if frames and int(parts[0]) != frames[-1] + 1:
                if int(parts[0]) <= frames[-1]:
                    raise FormatError(f"frame {parts[0]} after frame {frames[-1]}: frame numbers must count "
                                      "up", path=path, line=i)  # fmt: skip
                warns.append(f"line {i}: frames {frames[-1] + 1}..{int(parts[0]) - 1} are missing; the "
                             "frames are read as consecutive")  # fmt: skip
            frames.append(int(parts[0]))
            frame_lines.append(i)
            continue
        j = index.get(parts[0])
        if j is None:
            raise FormatError(f"unknown bone {parts[0][:40]!r} (not in the ASF)", path=path, line=i)
        if len(parts) - 1 != counts[j]:
            raise FormatError(f"expected {counts[j]} values, got {len(parts) - 1}", path=path, line=i,
                              field=parts[0])  # fmt: skip
        for tok in parts[1:]:
            if not (_NUM.match(tok) and math.isfinite(float(tok))):
                raise FormatError(f"not a finite number: {tok[:40]!r}", path=path, line=i, field=parts[0])
        rows.append((len(frames) - 1, j, [float(t) for t in parts[1:]]))
    seen = np.zeros((len(frames), len(names)), np.int64)
    values = np.zeros((len(frames), int(sum(counts))))
    for f, j, v in rows:
        seen[f, j] += 1
        values[f, start[j] : start[j] + counts[j]] = v
    need = np.flatnonzero(np.array(counts) > 0)
    bad = np.argwhere(seen[:, need] != 1)
    if len(bad):
        f, j = int(bad[0, 0]), int(need[bad[0, 1]])
        what = "is missing from" if seen[f, j] == 0 else "appears twice in"
        raise FormatError(f"bone {names[j]!r} {what} frame {frames[f]}", path=path, line=frame_lines[f],
                          field=names[j])  # fmt: skip
    return values


def _motion(values: NDArray, degrees: bool, asf: AsfFile, lay: _Layout) -> tuple[NDArray, NDArray]:
    """Root positions (F, 3) [m] and local rotations (F, J, 4) of AMC values."""
    n = len(values)
    sk = lay.skeleton
    ang = np.radians(values) if degrees else values
    pos = np.tile(np.asarray(asf.root_position, float), (n, 1))
    rot_cols = []
    for k, t in enumerate(asf.root_order):
        if t[0] == "T":
            pos[:, "XYZ".index(t[1])] = values[:, k]
        else:
            rot_cols.append(k)
    local = np.zeros((n, sk.num_joints, 4))
    local[..., 0] = 1.0
    col = len(asf.root_order)
    groups: dict[str, tuple[list[int], list[NDArray]]] = {}
    if rot_cols:
        groups[lay.dof[0]] = ([0], [ang[:, rot_cols]])
    for j in range(1, sk.num_joints):
        k = len(lay.dof[j])
        if k:
            js, cols = groups.setdefault(lay.dof[j], ([], []))
            js.append(j)
            cols.append(ang[:, col : col + k])
            col += k
    for order, (js, cols) in groups.items():
        m = _euler_quat(np.stack(cols, axis=1), order)  # (F, n, 4)
        c = lay.axes[js]
        local[:, js] = quat_multiply(c, quat_multiply(m, quat_conjugate(c)))
    return quat_apply(lay.frame, pos) * lay.scale, local


# --- loading ---------------------------------------------------------------------------------------


def _read(path: Path) -> str:
    """The text of an ASF or AMC file (UTF-8, else Latin-1); a file with a NUL byte is refused."""
    raw = read_bytes(path)
    if b"\0" in raw:
        raise FormatError("binary data (NUL byte), not a text file", path=path,
                          line=raw.count(b"\n", 0, raw.index(b"\0")) + 1)  # fmt: skip
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text


def _find_asf(amc: Path) -> Path:
    """The ASF skeleton of an AMC file, from the ``.asf`` files beside it.

    The only one; else the one whose name (without ending, case-blind) is the longest prefix of the
    AMC's (CMU: ``01_01.amc`` → ``01.asf``; ``charleston1.amc`` → ``charleston.asf``, not
    ``lambada.asf``). Refused when none is, or when two are equally long prefixes.
    """
    found = sorted(p for p in amc.parent.iterdir() if p.suffix.lower() == ".asf" and p.is_file())
    hint = OptionHint("asf", "skeleton.asf", "to choose")
    if not found:
        raise FormatError("an AMC file needs its ASF skeleton: none beside it", path=amc, hint=hint)
    if len(found) == 1:
        return found[0]
    stem = amc.stem.casefold()
    prefixes = [p for p in found if stem.startswith(p.stem.casefold())]
    longest = max((len(p.stem) for p in prefixes), default=0)
    best = [p for p in prefixes if len(p.stem) == longest]
    if len(best) == 1:
        return best[0]
    why = (f"{' and '.join(p.name for p in best)} both prefix its name" if best else
           "none of whose names prefixes its own")  # fmt: skip
    raise FormatError(f"several ASF files beside it ({', '.join(p.name for p in found)}), {why}", path=amc,
                      hint=hint)  # fmt: skip


def load_asfamc(
    path: str | Path,
    *,
    asf: str | Path | None = None,
    fps: float | None = None,
    up: str = "y",
    units: str | float = "auto",
) -> Motion:
    """Read an AMC motion with its ASF skeleton, or an ASF skeleton alone (one rest-pose frame).

    Parameters
    ----------
    path : str or Path
        An ``.amc`` file, or an ``.asf`` file (a one-frame Motion in the rest pose).
    asf : str or Path, optional
        The skeleton of an AMC file. Default: the only ``.asf`` in the AMC's folder, or the one
        whose name is the longest prefix of the AMC's (CMU: ``01_01.amc`` → ``01.asf``;
        ``charleston1.amc`` → ``charleston.asf``); otherwise a FormatError asks for it.
    fps : float, optional
        Frame rate [Hz]. AMC files store none: default 120 Hz (CMU's), with a warning.
    up : {"y", "z"}
        The file's up axis; Y-up (CMU) is turned to the Z-up world by ``Rx(+90°)``.
    units : "auto", "m", "cm", "mm", "inch", "cmu" or float
        Length unit; ``"auto"`` reads ``:units length`` as CMU does (inches = value / length).

    Returns
    -------
    Motion
        Local rotations (F, J, 4) wxyz in the world-aligned rest frames (``L = C·M·C⁻¹``), root
        positions (F, 3) [m]. ``metadata``: ``format``, ``source``, ``asf``, ``up``, ``units``,
        ``scale`` [m per unit], ``asf_dof`` (scipy order per joint), ``asf_axes_wxyz`` (each joint's
        ``C`` in the world), ``asf_limits`` (raw, per bone: dof, limits, unit) and ``warnings``.
    """
    path = Path(path)
    skeleton_only = path.suffix.lower() == ".asf"
    if skeleton_only and asf is not None:
        raise MotionValueError("asf= is for AMC files; this is an ASF file already")
    asf_path = path if skeleton_only else Path(asf) if asf is not None else _find_asf(path)
    if not asf_path.is_file():
        raise FormatError("no such ASF file", path=asf_path)
    parsed = parse_asf(_read(asf_path), path=asf_path)
    amc = None if skeleton_only else _read(path)
    return parse_amc(amc, parsed, fps=fps, up=up, units=units, path=None if skeleton_only else path)


def parse_amc(
    text: str | None,
    asf: AsfFile,
    *,
    fps: float | None = None,
    up: str = "y",
    units: str | float = "auto",
    path: str | Path | None = None,
) -> Motion:
    """A Motion from AMC text on a parsed ASF (``text=None``: the rest pose, one frame).

    Options as :func:`load_asfamc`; ``path`` only names the AMC file in messages and metadata.
    """
    if fps is not None and (isinstance(fps, bool) or not isinstance(fps, int | float)
                            or not 0 < fps < math.inf):  # fmt: skip
        raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")
    lay = _layout(asf, up, units)
    warns = list(asf.warnings)
    if text is None:
        values = np.zeros((1, len(asf.root_order) + sum(map(len, lay.dof[1:]))))
        degrees = True
        for k, t in enumerate(asf.root_order):
            if t[0] == "T":
                values[0, k] = asf.root_position["XYZ".index(t[1])]
    else:
        text = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
        values, degrees, more = _parse_amc(text, path, asf, lay)
        warns += more
        if fps is None:
            warns.append(f"fps: AMC files store no frame rate; assumed {DEFAULT_FPS:g} Hz (CMU's); "
                         "pass fps=... to set it")  # fmt: skip
    root, local = _motion(values, degrees, asf, lay)
    meta = {
        "format": "asfamc",
        "source": str(path if path is not None else asf.path),
        "asf": asf.path,
        "up": up.lower(),
        "units": units,
        "scale": lay.scale,
        "asf_dof": dict(zip(lay.skeleton.names, lay.dof, strict=True)),
        "asf_axes_wxyz": {n: lay.axes[i].tolist() for i, n in enumerate(lay.skeleton.names)},
        "asf_limits": {
            b.name: {"dof": list(b.dof), "limits": [list(r) for r in b.limits], "unit": asf.angle_unit}
            for b in asf.bones
        },  # fmt: skip
        "warnings": warns,
    }
    return Motion(lay.skeleton, float(fps or DEFAULT_FPS), root, local, metadata=meta)


# --- limits ----------------------------------------------------------------------------------------


def _frames_of(motion: Motion) -> NDArray:
    axes = motion.metadata.get("asf_axes_wxyz")
    if not isinstance(axes, Mapping) or set(axes) != set(motion.skeleton.names):
        raise MotionValueError("this motion was not read from ASF/AMC (its metadata has no bone axes)")
    return np.array([axes[n] for n in motion.skeleton.names], dtype=np.float64)


def asf_dof_rotations(motion: Motion) -> NDArray:
    """The ASF dof rotations ``M = C⁻¹·L·C`` (F, J, 4) of a motion read from ASF/AMC.

    These are what ASF ``limits`` constrain (see :func:`asf_limits`).
    """
    c = _frames_of(motion)
    return quat_multiply(quat_conjugate(c), quat_multiply(motion.local_rotations, c))


def asf_local_rotations(motion: Motion, dof_rotations: ArrayLike) -> NDArray:
    """Local rotations ``L = C·M·C⁻¹`` (F, J, 4) from dof rotations (F, J, 4), e.g. projected ones."""
    c = _frames_of(motion)
    return quat_multiply(c, quat_multiply(np.asarray(dof_rotations, dtype=np.float64), quat_conjugate(c)))


def asf_limits(source: str | Path | Motion | AsfFile) -> JointLimits:
    """The ASF ``dof``/``limits`` as joint limits on the dof rotations ``M`` (not on ``L``).

    Parameters
    ----------
    source : path of an .asf file, AsfFile, or a Motion read from ASF/AMC

    Returns
    -------
    JointLimits
        Per joint of the skeleton :func:`load_asfamc` builds: the root free, a bone without dof
        locked, the others Euler limits about the x, y, z axes of the bone's axis frame ``C`` in
        the ASF's dof order (ranges [rad]; ``±inf`` leaves an angle free). Apply them to
        :func:`asf_dof_rotations` (``limits.violations(asf_dof_rotations(motion))``), and bring
        projected rotations back with :func:`asf_local_rotations`. Bone axes (for the
        Motion-Sphere's allowed directions) are the bone directions in ``C`` too.
    """
    from ..kinematics.limits import JointLimit, JointLimits  # not needed to read files: imported here

    if isinstance(source, Motion):
        sk, axes = source.skeleton, _frames_of(source)
        dof, raw = source.metadata.get("asf_dof", {}), source.metadata.get("asf_limits", {})
        lim = {}
        for name, r in raw.items():
            s = math.pi / 180.0 if r["unit"] == "deg" else 1.0
            lim[name] = [(lo * s, hi * s) for lo, hi in r["limits"]]
    elif isinstance(source, AsfFile | str | Path):
        parsed = source if isinstance(source, AsfFile) else parse_asf(_read(Path(source)), path=source)
        lay = _layout(parsed, "y", "auto")
        sk, axes = lay.skeleton, lay.axes
        dof = dict(zip(sk.names, lay.dof, strict=True))
        rad = _to_rad(parsed)
        lim = {b.name: [(lo * rad, hi * rad) for lo, hi in b.limits] for b in parsed.bones}
    else:
        raise MotionValueError(f"asf_limits takes an ASF path, an AsfFile or a Motion read from ASF/AMC, "
                               f"got {type(source).__name__}")  # fmt: skip
    # the skeleton seen from each joint's C frame: child offsets in the parent's C
    inv = quat_conjugate(axes)
    offsets = np.array(sk.offsets)
    nonroot = sk.parents >= 0
    offsets[nonroot] = quat_apply(inv[sk.parents[nonroot]], offsets[nonroot])
    ends = quat_apply(inv[sk.end_site_parents], sk.end_site_offsets) if len(sk.end_site_parents) else None
    in_c = Skeleton(sk.names, sk.parents, offsets, sk.end_site_parents,
                    sk.end_site_offsets if ends is None else ends)  # fmt: skip
    ranges = {}
    for name, order in dof.items():
        if name != sk.names[0] and order:
            eye = np.eye(3)[["xyz".index(a) for a in order[::-1]]]
            ranges[name] = (eye, np.array(lim[name][::-1], dtype=float).reshape(-1, 2))
    out = JointLimits.from_euler_ranges(in_c, ranges)
    tips = dict(zip(in_c.parents[::-1].tolist(), in_c.offsets[::-1], strict=True))  # first child wins
    tips.update(dict(zip(in_c.end_site_parents.tolist(), in_c.end_site_offsets, strict=True)))
    for j, name in enumerate(sk.names[1:], start=1):
        if not dof.get(name):
            tip = tips.get(j)
            locked = JointLimit.locked(tip if tip is not None and tip @ tip > 1e-24 else None)
            out = out.with_limit(name, locked)
    return out


FORMAT = Format(
    name="asfamc",
    extensions=(".amc", ".asf"),
    load=load_asfamc,
    description="Acclaim ASF skeleton + AMC motion (CMU mocap database; reader only)",
)

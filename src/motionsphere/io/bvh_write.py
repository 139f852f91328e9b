"""Writing BVH files (:func:`dumps_bvh`; see :mod:`.bvh`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError, MotionValueError
from ..motion import Motion
from ..rotations import euler_from_quat, quat_angle
from ..skeleton import Skeleton
from .bvh_build import _axis_map, _euler_quat_deg, _fps
from .bvh_common import _AXES, _CHANNEL_KIND, _CHANNELS, UNITS, _check_units, _check_up, _parse_channels

# --- writing ------------------------------------------------------------------------------------------


def dumps_bvh(
    motion: Motion,
    *,
    up: str | None = None,
    units: str | float | None = None,
    rotation_order: str | None = None,
    precision: int = 6,
) -> str:
    """Render a motion as BVH text (LF line ends).

    Parameters
    ----------
    motion : Motion
    up : {"y", "z"}, optional
        Up axis of the file; default ``metadata["up"]`` (a BVH source), else ``"y"``.
    units : {"m", "cm", "mm", "inch", "cmu"} or float, optional
        Length unit of the file (or metres per unit); default ``metadata["units"]``, else ``"cm"``.
    rotation_order : str, optional
        Euler order for every joint, e.g. ``"ZXY"`` (intrinsic, as the channels are listed). By
        default the channel layout of the source file is kept when its joint names still match;
        otherwise ``"ZYX"``.
    precision : int
        Decimals of the angles [deg] and of lengths in cm; coarser units get the extra decimals that
        keep the same resolution in metres.

    Returns
    -------
    str
        The file's text. Joints are written depth first (roots in order); joints other than roots get
        position channels only where their translation differs from the offset.
    """
    up, scale, rotation_order = _write_options(motion, up, units, rotation_order, precision)
    sk = motion.skeleton
    n_frames = motion.num_frames
    for name in sk.names:
        if name != name.strip() or name.endswith("{") or "\n" in name or "\r" in name:
            raise FormatError(
                f"joint name {name!r} cannot be written to BVH (it would not read back)", field=name
            )
    axes = _FileAxes.of(up, scale)
    offsets_file = axes.vec(sk.offsets)
    plans, angles = _channel_plans(motion, rotation_order, axes, offsets_file)

    # columns of the MOTION block, in depth-first write order
    dfs = _dfs_order(sk.parents)
    columns: list[NDArray] = []
    is_length: list[bool] = []
    for j in dfs:
        t = _translation_file(motion, j, axes, offsets_file)
        r = 0
        for is_pos, axis in plans[j]:
            columns.append(t[:, axis] if is_pos else angles[j][:, r])
            is_length.append(is_pos)
            r += not is_pos

    extra = max(0, math.ceil(math.log10(scale / UNITS["cm"]) - 1e-9))
    len_dec = min(precision + extra, 15)
    lines = ["HIERARCHY"]
    _write_hierarchy(lines, sk, dfs, plans, offsets_file, axes.vec(sk.end_site_offsets), len_dec)
    lines.append("MOTION")
    lines.append(f"Frames: {n_frames}")
    lines.append(f"Frame Time: {_frame_time_text(motion)}")
    head = "\n".join(lines) + "\n"
    if not columns:
        return head + "\n" * n_frames
    decimals = np.where(is_length, len_dec, precision)
    return head + _motion_rows(np.stack(columns, axis=1), decimals)


def _write_options(
    motion: Motion, up: str | None, units: str | float | None, rotation_order: str | None, precision: int
) -> tuple[str, float, str | None]:
    """(up axis, metres per file unit, rotation order or None) of a write, checked; defaults from the
    source file's ``metadata`` (``up``, ``units``) where it has them."""
    if not isinstance(motion, Motion):
        raise MotionValueError(f"dumps_bvh takes a Motion, got {type(motion).__name__}")
    md = motion.metadata
    up = _check_up(up if up is not None else md.get("up", "y"))
    if units is None:
        units = md.get("units", "cm")
        try:
            _check_units(units, allow_auto=False)
        except MotionValueError:
            units = "cm"
    _check_units(units, allow_auto=False)
    scale = UNITS[units] if isinstance(units, str) else float(units)
    if isinstance(precision, bool) or not isinstance(precision, int | np.integer) or not 0 <= precision <= 15:
        raise MotionValueError(f"precision must be an integer from 0 to 15, got {precision!r}")
    if rotation_order is not None:
        ro = str(rotation_order).upper()
        if sorted(ro) != ["X", "Y", "Z"]:
            raise MotionValueError(
                f"rotation_order must be a permutation of 'XYZ', e.g. 'ZXY'; got {rotation_order!r}"
            )
        rotation_order = ro
    return up, scale, rotation_order


@dataclass(frozen=True)
class _FileAxes:
    """The world (Z up, metres) -> file (``up``, file units) map of vectors: a signed permutation.

    ``file[a] = factor[a] * world[to_file[a]]``.
    """

    to_file: NDArray  # (3,) int: the world axis of each file axis
    factor: NDArray  # (3,) its sign / metres per file unit
    scale: float  # metres per file unit

    @classmethod
    def of(cls, up: str, scale: float) -> _FileAxes:
        # world[i] = sign[i] * file[src[i]]  <=>  file[src[i]] = sign[i] * world[i]
        src, sign = _axis_map(up)
        to_file = np.empty(3, np.intp)
        to_file[src] = np.arange(3)
        return cls(to_file, sign[to_file] / scale, scale)

    def vec(self, world: NDArray) -> NDArray:
        """(..., 3) world vectors [m] in the file's axes and units."""
        return world[..., self.to_file] * self.factor


def _translation_file(motion: Motion, j: int, axes: _FileAxes, offsets_file: NDArray) -> NDArray:
    """(F, 3) translation of joint ``j`` from its parent, in the file's axes and units."""
    if j == 0:
        return axes.vec(motion.root_positions)
    if motion.joint_translations is not None:
        return axes.vec(motion.joint_translations[:, j])
    return np.broadcast_to(offsets_file[j], (motion.num_frames, 3))


def _channel_plans(
    motion: Motion, rotation_order: str | None, axes: _FileAxes, offsets_file: NDArray
) -> tuple[list[list[tuple[bool, int]]], dict[int, NDArray]]:
    """Per joint its channels (is_pos, axis) and their Euler angles (F, k) [deg], in channel order.

    The layout (:func:`_layouts`) is widened where it cannot hold the motion: position channels where
    the translation moves off the offset, all three rotation axes where a partial set cannot describe
    the rotation to 1e-9 rad. Joints with the same three-axis order are converted together.
    """
    n_frames = motion.num_frames
    # rotations in the file's axes: q_file = (w, C⁻¹ v)
    q_file = np.empty_like(motion.local_rotations)
    q_file[..., 0] = motion.local_rotations[..., 0]
    q_file[..., 1:] = axes.vec(motion.local_rotations[..., 1:]) * axes.scale
    length_tol = 1e-9 / axes.scale  # [file units]
    plans: list[list[tuple[bool, int]]] = []
    angles: dict[int, NDArray] = {}  # joint -> (F, k) [deg], in its channel order
    groups: dict[str, list[int]] = {}  # 3-axis order -> joints, converted together
    for j, chans in enumerate(_layouts(motion, rotation_order)):
        pos_axes = {axis for is_pos, axis in chans if is_pos}
        t = _translation_file(motion, j, axes, offsets_file)
        moved = np.abs(t - offsets_file[j]).max(axis=0) > length_tol
        if any(moved[a] and a not in pos_axes for a in range(3)):
            chans = [(True, 0), (True, 1), (True, 2), *(c for c in chans if not c[0])]
        order = "".join(_AXES[axis] for is_pos, axis in chans if not is_pos)
        if len(order) < 3:
            # a partial set (or none) must still describe the rotation exactly
            full = order + "".join(a for a in "ZYX" if a not in order)
            e = euler_from_quat(q_file[:, j], full)[:, : len(order)]
            if order:
                w, v = _euler_quat_deg(
                    [np.degrees(e[:, m]) for m in range(len(order))], [_AXES.index(a) for a in order]
                )
                back = np.stack([w] + [np.zeros(n_frames) if x is None else x for x in v], axis=-1)
            else:
                back = np.broadcast_to([1.0, 0.0, 0.0, 0.0], (n_frames, 4))
            if quat_angle(back, q_file[:, j]).max() <= 1e-9:
                angles[j] = np.degrees(e)
            else:
                chans = [c for c in chans if c[0]] + [(False, _AXES.index(a)) for a in full]
                order = full
        if len(order) == 3:
            groups.setdefault(order, []).append(j)
        plans.append(chans)
    for order, js in groups.items():
        e = np.degrees(euler_from_quat(q_file[:, js], order))  # (F, n, 3)
        for k, j in enumerate(js):
            angles[j] = e[:, k]
    return plans, angles


def _motion_rows(values: NDArray, decimals: NDArray) -> str:
    """The MOTION block's rows of ``values`` (F, C), column c with ``decimals[c]`` decimals."""
    values = np.where(np.abs(values) < 0.5 * 10.0 ** (-decimals), 0.0, values)  # no "-0.000000"
    row = " ".join(f"%.{d}f" for d in decimals)
    out = []
    step = max(1, 200_000 // values.shape[1])
    for f0 in range(0, values.shape[0], step):
        chunk = values[f0 : f0 + step]
        out.append("\n".join([row] * len(chunk)) % tuple(chunk.ravel().tolist()))
        out.append("\n")
    return "".join(out)


def _layouts(motion: Motion, rotation_order: str | None) -> list[list[tuple[bool, int]]]:
    """Channel layout (is_pos, axis) per joint: the source file's, else the default one."""
    sk = motion.skeleton
    md_channels = motion.metadata.get("channels")
    if rotation_order is None and isinstance(md_channels, Mapping) and set(md_channels) == set(sk.names):
        try:
            out = []
            for name in sk.names:
                chans = _parse_channels(
                    ["CHANNELS", str(len(md_channels[name])), *md_channels[name]], name, None, None
                )
                out.append([_CHANNEL_KIND[c.lower()] for c in chans])
            return out
        except (FormatError, TypeError, AttributeError):
            pass
    order = rotation_order or "ZYX"
    rot = [(False, _AXES.index(a)) for a in order]
    return [([(True, 0), (True, 1), (True, 2)] if p < 0 else []) + rot for p in sk.parents]


def _dfs_order(parents: NDArray) -> list[int]:
    children: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(j)
    order: list[int] = []
    stack = [int(r) for r in np.flatnonzero(parents < 0)[::-1]]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


def _write_hierarchy(lines, sk: Skeleton, dfs, plans, offsets_file, end_offsets_file, dec: int) -> None:
    depth = np.zeros(sk.num_joints, dtype=int)
    for j, p in enumerate(sk.parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    ends: list[list[int]] = [[] for _ in range(sk.num_joints)]
    for e, p in enumerate(sk.end_site_parents):
        ends[p].append(e)
    fmt = f"%.{dec}f %.{dec}f %.{dec}f"
    open_stack: list[int] = []
    for j in dfs:
        p = sk.parents[j]
        while open_stack and open_stack[-1] != p:
            lines.append("\t" * depth[open_stack.pop()] + "}")
        ind = "\t" * depth[j]
        lines.append(f"{ind}{'ROOT' if p < 0 else 'JOINT'} {sk.names[j]}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET " + fmt % tuple(_clean(offsets_file[j], dec)))
        names = [_CHANNELS[(0 if is_pos else 3) + axis] for is_pos, axis in plans[j]]
        lines.append(f"{ind}\tCHANNELS {len(names)}" + "".join(" " + n for n in names))
        for e in ends[j]:
            lines.append(f"{ind}\tEnd Site")
            lines.append(f"{ind}\t{{")
            lines.append(f"{ind}\t\tOFFSET " + fmt % tuple(_clean(end_offsets_file[e], dec)))
            lines.append(f"{ind}\t}}")
        open_stack.append(j)
    while open_stack:
        lines.append("\t" * depth[open_stack.pop()] + "}")


def _clean(v: NDArray, dec: int) -> list[float]:
    return [0.0 if abs(x) < 0.5 * 10.0**-dec else float(x) for x in v]


def _frame_time_text(motion: Motion) -> str:
    """The source's Frame Time when it still gives this fps, else 1/fps with 10 significant digits."""
    ft = motion.metadata.get("frame_time")
    if isinstance(ft, int | float) and not isinstance(ft, bool) and math.isfinite(ft) and ft > 0:
        if _fps(float(ft)) == motion.fps:
            return repr(float(ft))
    ft = 1.0 / motion.fps
    text = f"{ft:.10g}"
    return text if _fps(float(text)) == motion.fps else repr(ft)

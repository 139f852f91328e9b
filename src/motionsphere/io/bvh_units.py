"""BVH units and the root OFFSET, worked out from the moving body (see :mod:`.bvh`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..forward import forward_kinematics
from ..rotations import quat_apply
from .bvh_common import ADULT_STATURE_M, BODY_LENGTH_PER_STATURE, TYPICAL_HEIGHT, UNITS

# --- units and the root OFFSET, from the moving body ------------------------------------------------


@dataclass(frozen=True)
class _Body:
    """What the unit and the root-OFFSET reading are judged on, in file units (world axes, Z up).

    ``length``: the body's length, median over up to :data:`_SAMPLE_FRAMES` frames spread over the clip
    of the largest distance between two of its tips (end sites, leaf joints) — head to foot standing
    or lying, arm span in a T-pose, so crouching or lying frames change it little. ``lowest``: the
    lowest point's height in each of those frames, the root's channels replacing its OFFSET.
    ``rest_height``: the rest pose's height. ``tips``: how many tips the skeleton has (a body has
    four limbs and a head). NaN where there is nothing to measure.
    """

    length: float
    lowest: NDArray
    rest_height: float
    tips: int
    frames: int

    @classmethod
    def measure(cls, parents, offsets, end_parents, end_offsets, rotations, roots, translations) -> _Body:
        n_frames = rotations.shape[0]
        pick = _distinct(np.linspace(0, n_frames - 1, min(n_frames, _SAMPLE_FRAMES)).round().astype(np.int64))
        leaf = np.ones(len(parents), bool)
        leaf[parents[parents >= 0]] = False
        leaf[end_parents] = False  # the end site is the tip
        tips = np.flatnonzero(leaf)
        rest = np.zeros((len(parents), 3))
        for i, p in enumerate(parents):
            rest[i] = offsets[i] if p < 0 else rest[p] + offsets[i]
        rest_pts = np.concatenate([rest, rest[end_parents] + end_offsets])
        with np.errstate(all="ignore"):  # absurd values measure as NaN
            moved = None if translations is None else translations[pick]
            g_rot, g_pos = forward_kinematics(parents, rotations[pick], offsets, roots[pick], moved)
            ends = g_pos[:, end_parents] + quat_apply(g_rot[:, end_parents], end_offsets)
            pts = np.concatenate([g_pos, ends], axis=1)  # (S, J + E, 3)
            length = _median(_span(np.concatenate([g_pos[:, tips], ends], axis=1)))
            rest_height = float(np.ptp(rest_pts[:, 2]))
            lowest = pts[..., 2].min(axis=1)
        return cls(
            length=length if math.isfinite(length) and length > 0 else math.nan,
            lowest=lowest,
            rest_height=rest_height if math.isfinite(rest_height) and rest_height > 0 else math.nan,
            tips=len(tips) + len(end_parents),
            frames=len(pick),
        )

    def to_dict(self) -> dict[str, Any]:
        """The measures for metadata (JSON: None where there is nothing to measure)."""
        return {"body_length": _finite(self.length), "rest_height": _finite(self.rest_height),
                "frames_measured": self.frames}  # fmt: skip

    @property
    def is_body(self) -> bool:
        """Four limbs and a head (five tips or more): a body whose stature can be judged."""
        return self.tips >= 5


# np.median and np.unique import numpy.ma (~10 ms, a third of reading a small file) on their first call,
# for their masked-array checks; reading a file needs neither check.


def _median(values: NDArray) -> float:
    """``float(np.median(values))`` of a non-empty float array, bit for bit (the same partition, the
    same mean of the middle values; NaN if any value is)."""
    a = np.asarray(values, dtype=np.float64).ravel()
    half = a.size // 2
    middle = [half] if a.size % 2 else [half - 1, half]
    part = np.partition(a, [*middle, -1])
    if np.isnan(part[-1]):
        return math.nan
    return float(np.mean(part[middle[0] : half + 1]))


def _distinct(ascending: NDArray[np.int64]) -> NDArray[np.int64]:
    """``np.unique`` of integers in ascending order: each value once."""
    keep = np.ones(ascending.size, dtype=bool)
    keep[1:] = ascending[1:] != ascending[:-1]
    return ascending[keep]


def _span(points: NDArray) -> NDArray:
    """Largest distance between two points (S, P, 3) of each frame (S,), in blocks of frames."""
    out = np.zeros(points.shape[0])
    step = max(1, 2_000_000 // max(1, points.shape[1] ** 2))
    for f0 in range(0, points.shape[0], step):
        p = points[f0 : f0 + step]
        p = p - p.mean(axis=1, keepdims=True)
        sq = (p * p).sum(-1)
        d2 = sq[:, :, None] + sq[:, None, :] - 2.0 * (p @ p.transpose(0, 2, 1))
        if d2.size:
            out[f0 : f0 + step] = np.sqrt(np.maximum(d2.max(axis=(1, 2)), 0.0))
    return out


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


#: Frames measured for the unit and the root OFFSET: enough for a median, few enough to cost nothing.
_SAMPLE_FRAMES = 64
_UNIT_CHOICES = ", ".join(map(repr, UNITS)) + " or metres per unit"


def _resolve_units(units, body: _Body) -> tuple[float, Any, dict[str, Any], str | None]:
    """(metres per unit, unit as metadata records it, the evidence, warning or None)."""
    evidence = body.to_dict()
    if not isinstance(units, str) or units != "auto":
        scale = float(units) if not isinstance(units, str) else UNITS[units]
        unit = units if isinstance(units, str) else float(units)
        return scale, unit, {**evidence, "chosen_by": "given"}, None
    name, by, stature, fits = _infer_unit(body)
    scale = UNITS[name]
    evidence |= {"chosen_by": by, "stature_m": _finite(stature * scale)}
    if by == "none":
        return scale, name, evidence, (
            f"units: the body has no size, so the unit cannot be inferred; assumed {name!r} (pass "
            f"units={_UNIT_CHOICES} to choose; CLI: -O units=...)"
        )
    if by == "animated frames":
        measured = (f"the moving body is {body.length:.4g} units long (tip to tip, median of {body.frames} "
                    "frames)")  # fmt: skip
    else:
        measured = f"the rest pose is {body.rest_height:.4g} units tall"
    lo, hi = ADULT_STATURE_M
    why = f"a stature of {stature * scale:.3g} m" + ("" if fits else
          f", the nearest to {TYPICAL_HEIGHT:g} m (no unit gives {lo:g}-{hi:g} m)")  # fmt: skip
    return scale, name, evidence, (
        f"units: inferred {name!r} ({scale:.6g} m per unit) from the {by}: {measured}, {why}; pass "
        f"units={_UNIT_CHOICES} to override (CLI: -O units=...)"
    )


def _infer_unit(body: _Body) -> tuple[str, str, float, bool]:
    """(unit name, the evidence that chose it, the stature it gives [file units], in the adult range?).

    The stature is estimated from the moving body's length, else from the rest pose's height, both
    divided by :data:`BODY_LENGTH_PER_STATURE`; the first that one unit puts in the adult range
    :data:`ADULT_STATURE_M` chooses it, else the unit nearest to :data:`TYPICAL_HEIGHT`. A skeleton that
    is not a body (an arm, a prop) is judged on its rest pose's height alone, as it stands.
    """
    if body.is_body:
        measures = [("animated frames", body.length / BODY_LENGTH_PER_STATURE),
                    ("rest pose", body.rest_height / BODY_LENGTH_PER_STATURE)]  # fmt: skip
    else:
        measures = [("rest pose", body.rest_height)]
    measures = [(by, size) for by, size in measures if math.isfinite(size)]
    lo, hi = ADULT_STATURE_M
    for by, size in measures:
        fits = [u for u in UNITS if lo <= size * UNITS[u] <= hi]
        if len(fits) == 1:
            return fits[0], by, size, True
    for by, size in measures:
        return min(UNITS, key=lambda u: abs(math.log(size * UNITS[u] / TYPICAL_HEIGHT))), by, size, False
    return "cm", "none", math.nan, False


def _resolve_root_offset(
    option: str, body: _Body, shift: NDArray, scale: float
) -> tuple[bool, dict[str, Any], str | None]:
    """(add the root OFFSET to its position channels?, what metadata records, warning or None).

    ``shift`` is what adding moves the root [file units, world axes]. ``"auto"`` adds when the clip's
    lowest point (median over the measured frames) is under the ground by about the OFFSET's height
    (within a quarter of it) and adding brings it to within a quarter of that height of the ground,
    the OFFSET being a hip height (at least 20 % of the body's length).
    """
    if option != "auto" or not shift.any():
        mode = "add" if option == "add" else "replace"
        return option == "add", {"mode": mode, "chosen_by": "given" if option != "auto" else "default"}, None
    up = float(shift[2])
    low = _median(body.lowest) if body.lowest.size else math.nan
    info: dict[str, Any] = {"mode": "replace", "chosen_by": "auto", "lowest_replace_m": _finite(low * scale),
                            "lowest_add_m": _finite((low + up) * scale)}  # fmt: skip
    if not (math.isfinite(low) and math.isfinite(body.length)) or abs(up) < 0.2 * body.length:
        return False, info, None
    if abs(low + up) <= 0.25 * abs(up) and abs(low) >= 0.75 * abs(up):
        info["mode"] = "add"
        return True, info, (
            f"root_offset: with its position channels replacing the root OFFSET, the body would be "
            f"{-low * scale:.3g} m under the ground (median lowest point); the OFFSET ({up * scale:.3g} m "
            f"high) was added to them, which puts it {(low + up) * scale:.3g} m from the ground; pass "
            "root_offset='replace' to read the channels alone (CLI: -O root_offset=replace)"
        )
    if low < -0.25 * body.length and abs(low + up) < abs(low):
        return False, info, (
            f"root_offset: the body is {-low * scale:.3g} m under the ground (median lowest point), and the "
            f"root OFFSET is {up * scale:.3g} m high; pass root_offset='add' if the position channels are "
            "displacements from the OFFSET (CLI: -O root_offset=add)"
        )
    return False, info, None

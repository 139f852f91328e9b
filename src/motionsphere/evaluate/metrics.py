"""Position-quality metrics of a motion (KINEMATICS.md §5): pure functions of a Motion.

Each returns a JSON-ready dict whose keys carry their units (``_m``, ``_mps``, ``_mps3``). The
capsule metrics need a motion on the humanoid (``motionsphere.to_humanoid`` first); bone lengths
and jerk take any skeleton.
The body's surface is the humanoid's collision capsules (``Humanoid.capsules``: a segment
``start–end`` in the segment's own frame and a radius), so the lowest point of a capsule is
``min(z_start, z_end) − radius``, exactly. The ground is the plane ``z = ground`` (default 0).

``ground_penetration``
    Depth ``max(0, ground − lowest point)`` per frame: its maximum and mean (over all frames),
    the fraction of frames with any penetration (PhysDiff's "Penetrate"). Depths up to 1e-9 m
    are round-off (the humanoid's feet rest exactly on the ground at rest) and count as 0.
``floating``
    Frames whose lowest point is more than ``height`` (5 cm) above the ground, kept only in runs
    lasting at least ``min_duration`` (0.25 s, i.e. ``ceil(0.25·fps)`` frames), so that steps and
    short hops do not count (PhysDiff's "Float", with a duration so that it is a defect), and
    only when the body does not move as in free fall (a jump's flight is not floating).
``foot_skating``
    The heel and toe bottoms of each foot capsule. A point is in contact on the step ``t → t+1``
    when its height is ``<= contact_height`` (5 cm) at both frames. Horizontal speed
    ``|Δxy|·fps`` [m/s] (so the thresholds do not depend on the frame rate). Reported: the mean
    horizontal speed in contact, the skate ratio (fraction of contact steps faster than
    ``speed_threshold``, 0.5 m/s ≈ 2.5 cm per frame at 20 fps, ≈ 0.8 cm at 60 fps), and the
    weighted skate ``mean(v·clip(2 − 2^(h/H), 0, 1))`` over all steps (Kovar et al. 2002; the
    GMD/EDGE ``calc_foot_skating_ratio`` style).
``bone_length_variation``
    ``max over bones of std(L)/mean(L)`` of the joint-to-joint distances (≈ 1e-16 for an FK rig).
``self_penetration``, ``prop_penetration``
    Summaries of a :class:`motionsphere.constraints.ContactReport` (depths beyond the allowance
    matrix, depths into props) against a depth threshold (5 mm).
``jerk``
    Mean (and max) of ``|d³x/dt³|`` over joints and frames [m/s³], third finite differences times
    ``fps³``. Very sensitive to noise: a clean walk is of order 100 m/s³.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionValueError, SkeletonMismatch
from ..humanoid import Humanoid
from ..kinematics.surface import capsule_bottoms as _capsule_bottoms
from ..kinematics.surface import lowest_points as _lowest_points
from ..kinematics.surface import runs_of
from ..motion import Motion
from ..rotations import quat_apply

__all__ = [
    "FEET",
    "bone_length_variation",
    "capsule_bottoms",
    "capsule_endpoints",
    "floating",
    "foot_skating",
    "ground_penetration",
    "jerk",
    "lowest_points",
    "prop_penetration",
    "runs_of",
    "self_penetration",
]

Array = NDArray[np.float64]

#: Depths below this [m] are round-off (a capsule resting on the ground), not penetration.
ROUND_OFF_M = 1e-9
#: Free-fall acceleration [m/s²], for telling a jump from floating.
GRAVITY = 9.81
#: The foot segments whose heel and toe are checked for skating.
FEET: tuple[str, ...] = ("r_foot", "l_foot")


def _positive(value: Any, what: str, *, zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MotionValueError(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not zero):
        raise MotionValueError(f"{what} must be a finite number > {'=' if zero else ''} 0, got {value!r}")
    return v


def _model(motion: Motion, model: Humanoid | None) -> tuple[Motion, Humanoid]:
    """The motion and its humanoid; MotionValueError for other skeletons (this module imports only
    the core and ``edit.fk``, so that ``sphere.validate`` can use it without an import cycle)."""
    from ..humanoid import humanoid_of

    if not isinstance(motion, Motion):
        raise MotionValueError(f"expected a Motion, got {type(motion).__name__}")
    try:
        return motion, humanoid_of(motion, model)
    except SkeletonMismatch:
        raise MotionValueError(
            "position metrics need a motion on the humanoid (its capsules); map it first with "
            "motionsphere.to_humanoid(motion)"
        ) from None


def capsule_endpoints(
    motion: Motion, model: Humanoid | None = None, segments: tuple[str, ...] | None = None
) -> tuple[Array, Array, tuple[str, ...]]:
    """World endpoints of the segments' capsules.

    Parameters
    ----------
    motion : Motion
    model : Humanoid, optional
    segments : tuple of str, optional
        Default every segment.

    Returns
    -------
    ends : ndarray, shape (F, S, 2, 3)
        ``start`` and ``end`` of each capsule per frame [m].
    radii : ndarray, shape (S,)
        [m]
    segments : tuple of str, length S
    """
    motion, model = _model(motion, model)
    names = model.skeleton.names
    idx = list(range(len(names))) if segments is None else [names.index(s) for s in segments]
    caps = [model.capsules[i] for i in idx]
    g_rot = np.asarray(motion.global_rotations)[:, idx]
    g_pos = np.asarray(motion.global_positions)[:, idx]
    ends = np.empty(g_pos.shape[:2] + (2, 3))
    for k, attr in enumerate(("start", "end")):
        local = np.array([getattr(c, attr) for c in caps], dtype=np.float64)  # (S, 3)
        ends[:, :, k] = g_pos + quat_apply(g_rot, local)
    return ends, np.array([c.radius for c in caps]), tuple(c.segment for c in caps)


def capsule_bottoms(motion: Motion, model: Humanoid | None = None) -> Array:
    """Height [m] of the bottom of each capsule end (``z − radius``), shape (F, S, 2); see
    :func:`motionsphere.kinematics.surface.capsule_bottoms`, here with the motion's humanoid by default."""
    motion, model = _model(motion, model)
    return _capsule_bottoms(motion, model)


def lowest_points(motion: Motion, model: Humanoid | None = None) -> tuple[Array, NDArray[np.int64]]:
    """Height [m] of the body's lowest surface point per frame (F,), and the capsule it is on (F,)."""
    motion, model = _model(motion, model)
    return _lowest_points(motion, model)


def ground_penetration(
    motion: Motion, model: Humanoid | None = None, *, ground: float = 0.0, lowest: tuple | None = None
) -> dict[str, Any]:
    """Penetration of the body's capsules below the ground plane ``z = ground`` [m].

    ``lowest``: the result of :func:`lowest_points` for this motion, to share it between checks.
    """
    motion, model = _model(motion, model)
    low, k = lowest_points(motion, model) if lowest is None else lowest
    depth = np.maximum(float(ground) - low, 0.0)
    depth = np.where(depth > ROUND_OFF_M, depth, 0.0)  # a foot resting on the ground is not in it
    hit = depth > 0.0
    worst = int(np.argmax(depth))
    names = model.skeleton.names
    return {
        "max_depth_m": float(depth.max()),
        "mean_depth_m": float(depth.mean()),
        "fraction_frames": float(hit.mean()),
        "frames": int(hit.sum()),
        "first": int(np.argmax(hit)) if hit.any() else None,
        "last": int(len(hit) - 1 - np.argmax(hit[::-1])) if hit.any() else None,
        "worst_frame": worst if hit.any() else None,
        "worst_segment": names[int(k[worst])] if hit.any() else None,
    }


def floating(
    motion: Motion,
    model: Humanoid | None = None,
    *,
    height: float = 0.05,
    min_duration: float = 0.25,
    ground: float = 0.0,
    lowest: tuple | None = None,
    ballistic_rms: float = 0.05,
    max_flight: float = 1.2,
) -> dict[str, Any]:
    """Runs of frames with the whole body more than ``height`` [m] above the ground for at least
    ``min_duration`` [s] (``ceil(min_duration·fps)`` frames, at least 1) that are not flights.

    A **flight** (a jump) is a run whose root height follows free fall, a parabola of curvature
    ``-g/2`` (g = 9.81 m/s²) to within ``ballistic_rms`` [m] RMS and a tenth of the rise free fall
    makes over the run (``g·T²/8``; least squares over its start height and vertical speed),
    lasting at most ``max_flight`` [s]: a body off the ground that moves as gravity moves it (CMU
    01_01's jumps: 1-6 mm RMS for 12-20 cm of rise). Flights are listed (``flights``), not counted
    as floating.

    ``lowest``: the result of :func:`lowest_points` for this motion, to share it between checks.
    """
    motion, model = _model(motion, model)
    h = _positive(height, "floating height [m]", zero=True)
    dur = _positive(min_duration, "floating min_duration [s]", zero=True)
    n = max(1, math.ceil(dur * motion.fps - 1e-9))
    low, _ = lowest_points(motion, model) if lowest is None else lowest
    above = low - float(ground)
    mask, runs = runs_of(above > h, n)
    z = np.asarray(motion.root_positions)[:, 2]
    flights, floating_runs = [], []
    for a, b in runs:
        t = np.arange(b - a) / motion.fps
        free = z[a:b] + 0.5 * GRAVITY * t * t  # = z0 + v0·t for a body in free fall
        fit = np.polyval(np.polyfit(t, free, 1), t) if b - a >= 2 else free
        rms = float(np.sqrt(np.mean((free - fit) ** 2)))
        duration = (b - a) / motion.fps
        apex = GRAVITY * duration * duration / 8.0  # how high free fall rises over the run
        if rms <= min(ballistic_rms, 0.1 * apex) and duration <= max_flight:
            flights.append([a, b])
            mask[a:b] = False
        else:
            floating_runs.append([a, b])
    return {
        "height_m": h,
        "min_frames": n,
        "fraction_frames": float(mask.mean()),
        "frames": int(mask.sum()),
        "runs": floating_runs,
        "flights": flights,
        "max_height_m": float(above[mask].max()) if mask.any() else 0.0,
        "min_clearance_m": float(above.min()),
    }


def foot_skating(
    motion: Motion,
    model: Humanoid | None = None,
    *,
    contact_height: float = 0.05,
    speed_threshold: float = 0.5,
    ground: float = 0.0,
) -> dict[str, Any]:
    """Foot sliding while in contact with the ground (see the module docstring)."""
    motion, model = _model(motion, model)
    H = _positive(contact_height, "contact_height [m]")
    vthr = _positive(speed_threshold, "speed_threshold [m/s]", zero=True)
    feet = tuple(s for s in FEET if s in model.skeleton.names)
    out: dict[str, Any] = {"contact_height_m": H, "speed_threshold_mps": vthr, "feet": {}}
    if motion.num_frames < 2 or not feet:
        out.update(mean_contact_speed_mps=0.0, skate_ratio=0.0, weighted_skate_mps=0.0, contact_steps=0)
        return out
    pts, radii, _ = capsule_endpoints(motion, model, feet)  # (F, 2 feet, 2 ends, 3): heel, toe
    pts[..., 2] -= radii[None, :, None] + float(ground)  # bottom of the capsule above ground
    h = pts[..., 2]
    dx, dy = (pts[1:, ..., c] - pts[:-1, ..., c] for c in (0, 1))
    v = np.sqrt(dx * dx + dy * dy) * motion.fps  # (F-1, nf, 2) [m/s]: the norm of (dx, dy), its bits
    contact = (h[:-1] <= H) & (h[1:] <= H)
    hm = 0.5 * (h[:-1] + h[1:])
    weight = np.clip(2.0 - np.power(2.0, np.clip(hm, 0.0, None) / H), 0.0, 1.0)

    def summary(c: NDArray[np.bool_], vv: Array, w: Array) -> dict[str, Any]:
        nc = int(c.sum())
        return {
            "mean_contact_speed_mps": float(vv[c].mean()) if nc else 0.0,
            "skate_ratio": float((vv[c] > vthr).mean()) if nc else 0.0,
            "weighted_skate_mps": float((vv * w).mean()),
            "contact_steps": nc,
        }

    out.update(summary(contact, v, weight))
    for k, s in enumerate(feet):
        out["feet"][s] = summary(contact[:, k], v[:, k], weight[:, k])
    return out


def bone_length_variation(motion: Motion) -> dict[str, Any]:
    """``max std(L)/mean(L)`` over the bones (joint to parent joint) of any skeleton."""
    sk = motion.skeleton
    pos = motion.global_positions
    child = np.flatnonzero(sk.parents >= 0)
    d = pos[:, child] - pos[:, sk.parents[child]]
    lengths = np.sqrt(np.einsum("...i,...i->...", d, d))  # (F, B)
    mean = lengths.mean(axis=0)
    keep = mean > 1e-9
    if not keep.any():
        return {"max_relative_std": 0.0, "bone": None, "bones": 0}
    rel = lengths[:, keep].std(axis=0) / mean[keep]
    k = int(np.argmax(rel))
    bone = sk.names[int(child[keep][k])]
    return {"max_relative_std": float(rel[k]), "bone": bone, "bones": int(keep.sum())}


def jerk(motion: Motion) -> dict[str, Any]:
    """Mean and max ``|d³x/dt³|`` of the joint positions [m/s³] (0 for fewer than 4 frames)."""
    pos = motion.global_positions
    if pos.shape[0] < 4:
        return {"mean_mps3": 0.0, "max_mps3": 0.0, "frames": int(pos.shape[0])}
    d = pos[3:] - pos[:-3] + 3.0 * (pos[1:-2] - pos[2:-1])  # third difference
    d3 = np.sqrt(np.einsum("...i,...i->...", d, d)) * motion.fps**3
    return {"mean_mps3": float(d3.mean()), "max_mps3": float(d3.max()), "frames": int(pos.shape[0])}


# --- contacts (from motionsphere.constraints.check_contacts) -------------------------------------------


def self_penetration(report: Any, threshold: float = 0.005) -> dict[str, Any]:
    """Self-penetration beyond the allowance matrix from a ``ContactReport``: pairs deeper than
    ``threshold`` [m] (first/last frame, max depth), the deepest overlap and the fraction of frames
    with one; ``"ok"`` when no pair is deeper than the threshold."""
    pairs = []
    for a, b, frames, dmax in report.penetrating_pairs(threshold):
        pairs.append({"a": a, "b": b, "frames": int(len(frames)), "first": int(frames[0]),
                      "last": int(frames[-1]), "max_depth_m": float(dmax)})  # fmt: skip
    deepest, fraction = _deepest_self(report, threshold)
    return {"ok": not pairs, "max_depth_m": deepest, "fraction_frames": fraction, "threshold_m": threshold,
            "pairs": pairs}  # fmt: skip


def _deepest_self(report: Any, threshold: float) -> tuple[float, float]:
    """The deepest self-penetration [m] and the fraction of frames deeper than ``threshold``: the
    max and the threshold of the per-frame maxima of ``report.self_depth`` (F, P), read from the
    measured pair-frames alone (``self_depth_cells``) when some depth is positive and none NaN (then
    the max is that depth and a frame is deeper than a threshold >= 0 where one of its cells is)."""
    cells = getattr(report, "self_depth_cells", None)
    n = report.num_frames
    if cells is not None and threshold >= 0.0:
        f, _, d = cells
        if (d > 0.0).any() and not np.isnan(d).any():
            deep = np.zeros(n, dtype=bool)
            deep[f[d > threshold]] = True
            return float(d.max()), float(deep.mean())
    depth = np.asarray(report.self_depth)
    per_frame = depth.max(axis=1) if depth.size else np.zeros(depth.shape[0])
    if not per_frame.size:
        return 0.0, 0.0
    return float(per_frame.max()), float((per_frame > threshold).mean())


def prop_penetration(report: Any, threshold: float = 0.005) -> dict[str, Any]:
    """Penetration of segments into props from a ``ContactReport``: per prop the max depth [m],
    the frames deeper than ``threshold`` and the segments; ``"ok"`` when none is deeper."""
    out: dict[str, Any] = {"threshold_m": threshold, "props": {}}
    worst, frac = 0.0, np.zeros(report.num_frames, dtype=bool)
    for pid, depth in report.prop_depth.items():
        d = np.asarray(depth)
        per_frame = d.max(axis=1) if d.size else np.zeros(d.shape[0])
        hit = per_frame > threshold
        frac |= hit
        worst = max(worst, float(per_frame.max()) if per_frame.size else 0.0)
        segs = [report.segments[k] for k in np.flatnonzero((d > threshold).any(axis=0))] if d.size else []
        out["props"][str(pid)] = {
            "max_depth_m": float(per_frame.max()) if per_frame.size else 0.0,
            "frames": int(hit.sum()),
            "segments": segs,
        }
    out["max_depth_m"] = worst
    out["fraction_frames"] = float(frac.mean()) if frac.size else 0.0
    out["ok"] = worst <= threshold
    return out

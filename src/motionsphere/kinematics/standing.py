"""The standing reference of rigs mapped from another skeleton: the end segments' neutral and the floor.

Where the body stands still (both feet on the floor and still, the pelvis upright, for 0.2 s:
:func:`standing_mask`) the feet's and head's local rotation, and where an arm hangs
(:func:`hanging_mask`) its hand's, becomes their neutral (``G ← G ⊗ L0⁻¹``: a rig's rest pose is
not anatomical — CMU's feet read 25° dorsiflexed and 20° inverted standing, its hands' frames 35°
(subject 01) and 55° (subject 131) off the forearm's, alike in every take of a subject). The head
keeps only the swing of ``L0``, a hand only its twist; the root is shifted down by the feet's median
height over the floor there (up when they stood below it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..rotations import quat_apply, quat_conjugate, quat_multiply
from .calibration_value import ENDS, HANGING_ARMS, MAX_FLOOR_M, Calibration
from .hinge_fit import Array, angle_deg
from .limb_turns import locals_from_globals, turn_limbs

if TYPE_CHECKING:
    from ..humanoid import Humanoid
    from ..motion import Motion

__all__ = ["MAX_NEUTRAL_DEG", "STANDING", "apply_neutral", "hanging_mask", "standing_mask",
           "standing_reference"]  # fmt: skip

#: A standing reference further from the rig's rest than this [deg] is not applied (not neutral).
MAX_NEUTRAL_DEG = 60.0
#: Standing: both feet within this of the floor [m] and slower than this [m/s], the pelvis within
#: this of upright [deg], for at least this long [s]. A hand's neutral is taken where its arm hangs
#: instead (upper arm and forearm within ``hanging_deg`` of straight down, the pelvis upright, for
#: ``min_s``), whatever the feet do: an arm hangs at rest while the feet shuffle.
STANDING = MappingProxyType(
    {"height_m": 0.04, "speed_mps": 0.15, "pelvis_deg": 15.0, "min_s": 0.2, "hanging_deg": 30.0}
)


def standing_mask(motion: Motion, model: Humanoid) -> NDArray[np.bool_]:
    """Frames (F,) where the body stands still: both feet on the floor (within
    ``STANDING["height_m"]`` of their lowest height over the motion) and still, the pelvis upright,
    for at least ``STANDING["min_s"]``."""
    from .surface import capsule_bottoms, runs_of

    sk = model.skeleton
    n = motion.num_frames
    if n < 3 or not all(s in sk.names for s in ("r_foot", "l_foot")):
        return np.zeros(n, dtype=bool)
    g = np.asarray(motion.global_rotations)
    pos = np.asarray(motion.global_positions)
    bottoms = capsule_bottoms(motion, model)  # (F, S, 2)
    ok = np.ones(n, dtype=bool)
    floor = np.percentile(bottoms[:, [sk.index("r_foot"), sk.index("l_foot")]].min(axis=-1), 5)
    for foot in ("r_foot", "l_foot"):
        j = sk.index(foot)
        ok &= bottoms[:, j].min(axis=-1) <= floor + STANDING["height_m"]
        v = np.linalg.norm(np.gradient(pos[:, j, :2], axis=0), axis=-1) * motion.fps
        ok &= v <= STANDING["speed_mps"]
    up = quat_apply(g[:, 0], np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3)))
    ok &= up[:, 2] >= math.cos(math.radians(STANDING["pelvis_deg"]))
    mask, _ = runs_of(ok, max(3, math.ceil(STANDING["min_s"] * motion.fps)))
    return mask


def hanging_mask(motion: Motion, model: Humanoid, hand: str) -> NDArray[np.bool_]:
    """Frames (F,) where a hand's arm hangs at rest: its upper arm and forearm within
    ``STANDING["hanging_deg"]`` of straight down and the pelvis upright, for ``STANDING["min_s"]``."""
    from .surface import runs_of

    sk = model.skeleton
    n = motion.num_frames
    if hand not in HANGING_ARMS or not all(s in sk.names for s in HANGING_ARMS[hand]) or n < 3:
        return np.zeros(n, dtype=bool)
    g = np.asarray(motion.global_rotations)
    ok = np.ones(n, dtype=bool)
    for seg in HANGING_ARMS[hand]:
        b = np.asarray(model.joint(seg).bone_axis, dtype=np.float64)
        ok &= quat_apply(g[:, sk.index(seg)], np.broadcast_to(b, (n, 3)))[:, 2] <= -math.cos(
            math.radians(STANDING["hanging_deg"])
        )
    up = quat_apply(g[:, 0], np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3)))
    ok &= up[:, 2] >= math.cos(math.radians(STANDING["pelvis_deg"]))
    mask, _ = runs_of(ok, max(3, math.ceil(STANDING["min_s"] * motion.fps)))
    return mask


def standing_reference(
    members: Sequence[tuple[str, Motion, Humanoid, bool]], turns: Mapping[str, float]
) -> tuple[dict[str, tuple[float, ...]], float | None, int, int]:
    """The neutral of each end segment and the floor offset from the members' standing frames (the
    hands': where their arms hang), on the end segments' local rotations after the hinge turns (which
    keep their global orientation and turn their parents): ``(neutral, floor_m, standing frames,
    hanging frames)``; no floor offset when no frame stands."""
    from .surface import capsule_bottoms

    locals_: dict[str, list[Array]] = {s: [] for s in ENDS}
    bottoms, total, hanging = [], 0, 0
    models = [m[2] for m in members]
    for _, motion, model, _ in members:
        sk = model.skeleton
        mask = standing_mask(motion, model)
        total += int(mask.sum())
        g = np.array(motion.global_rotations, dtype=np.float64)
        turn_limbs(g, motion, model, Calibration(turns_deg=turns))
        local = locals_from_globals(g, sk)
        for seg in ENDS:
            if seg not in sk.names:
                continue
            use = hanging_mask(motion, model, seg) if seg in HANGING_ARMS else mask
            if seg in HANGING_ARMS:
                hanging = max(hanging, int(use.sum()))
            if use.any():
                locals_[seg].append(local[use, sk.index(seg)])
    neutral = {}
    for seg, parts in locals_.items():
        if not parts:
            continue
        q = np.concatenate(parts)
        q = q * np.where(q @ q[0] < 0, -1.0, 1.0)[:, None]
        mean = q.mean(axis=0)
        mean /= np.linalg.norm(mean)
        if seg == "head" or seg in HANGING_ARMS:
            # where a standing person looks is not the rig's: the head keeps only the swing; a hand's
            # direction is measured (the wrist-to-fingers markers, CMU 131: its fingertip 15 cm from
            # the head's centre in a call pose, 3 cm with the swing taken off): only its frame's twist
            from ..rotations import swing_twist

            axis = np.asarray(models[0].joint(seg).bone_axis, dtype=np.float64)
            mean = swing_twist(mean, axis)[0 if seg == "head" else 1]
        if angle_deg(mean) <= MAX_NEUTRAL_DEG:
            neutral[seg] = tuple(float(x) for x in mean)
    if total == 0:
        return neutral, None, 0, hanging
    for _, motion, model, _ in members:
        mask = standing_mask(motion, model)
        if mask.any():
            fixed, _ = apply_neutral(motion, model, neutral)
            sk = model.skeleton
            feet = [sk.index("r_foot"), sk.index("l_foot")]
            bottoms.append(capsule_bottoms(fixed, model)[mask][:, feet].min(axis=(1, 2)))
    floor = float(np.median(np.concatenate(bottoms)))
    return neutral, (floor if abs(floor) <= MAX_FLOOR_M else None), total, hanging


def apply_neutral(
    motion: Motion, model: Humanoid, neutral: Mapping[str, Any]
) -> tuple[Motion, dict[str, float]]:
    """``G ← G ⊗ L0⁻¹`` for the end segments (they have no children, so only their own local
    rotations change: ``L ← L ⊗ L0⁻¹``)."""
    sk = model.skeleton
    loc = np.array(motion.local_rotations)
    done = {}
    for seg, q in neutral.items():
        if seg in sk.names:
            j = sk.index(seg)
            loc[:, j] = quat_multiply(loc[:, j], quat_conjugate(np.asarray(q, dtype=np.float64))[None])
            done[seg] = angle_deg(q)
    return (motion.replace(local_rotations=loc) if done else motion), done

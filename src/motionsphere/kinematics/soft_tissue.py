"""The soft-tissue turn of sensed limbs: the part of the humerus' (femur's) own rotation a skin-mounted
upper-arm (thigh) sensor misses, which grows with the limb's bend.

A turn ``δ`` of the upper bone alone about its axis, ``G_upper ← G_upper ⊗ R(b, δ)``, with
``δ = c1·β + c2·β²`` of the limb's bend ``β(t)``; the coefficients are a robust fit (Tukey
reweighting) of the lower bone's azimuth about ``b`` from the hinge meridian over a session's frames
bent more than :data:`SOFT_TISSUE_MIN_BEND_DEG`, clipped to ``±bound_deg`` when applied.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..rotations import quat_from_axis_angle, quat_multiply
from .hinge_fit import LIMBS, MIN_FRAMES, Array, hinge_frame, lower_directions, tukey

if TYPE_CHECKING:
    from ..humanoid import Humanoid
    from ..motion import Motion

__all__ = ["SOFT_TISSUE_MIN_BEND_DEG", "SOFT_TISSUE_MIN_SPAN_DEG", "bend_azimuth", "soft_tissue_fit",
           "soft_tissue_turns"]  # fmt: skip

#: Frames bent less than this [deg] give no azimuth for the soft-tissue correction.
SOFT_TISSUE_MIN_BEND_DEG = 20.0
#: The bends of a soft-tissue fit must span this much [deg] (2nd to 98th percentile): the sensed
#: elbows span 20-95° (the guard), the knees of the unit motions 20-50°, too little to fit.
SOFT_TISSUE_MIN_SPAN_DEG = 40.0


def bend_azimuth(global_rotations: Array, model: Humanoid, limb: str) -> tuple[Array, Array]:
    """Per frame, the limb's bend β and the lower bone's azimuth about its rest axis from the hinge
    meridian (right-handed about the axis) [rad], (F,) each."""
    b, h, _ = hinge_frame(model, limb)
    d = lower_directions(global_rotations, model, limb)
    meridian = np.cross(h, b)  # where R(h, θ)·b goes for small θ > 0
    side = np.cross(b, meridian)
    bend = np.arctan2(np.linalg.norm(np.cross(d, b), axis=-1), d @ b)
    return bend, np.arctan2(d @ side, d @ meridian)


def soft_tissue_fit(
    members: Sequence[tuple[str, Motion, Humanoid, bool]],
    turns: Mapping[str, float],
    *,
    limbs: Iterable[str] = tuple(LIMBS),
    iterations: int = 30,
) -> dict[str, tuple[float, float]]:
    """The soft-tissue coefficients ``(c1, c2)`` of ``limbs`` over the members (after the hinge
    turns): a Tukey-reweighted least-squares fit of the azimuth as ``c1·β + c2·β²`` over the frames
    bent more than :data:`SOFT_TISSUE_MIN_BEND_DEG`; limbs with fewer than 10 such frames, or whose
    bends span less than :data:`SOFT_TISSUE_MIN_SPAN_DEG`, get none.
    (``calibrate`` fits it for the limbs whose hinge plane it could fit.)"""
    out = {}
    for limb in limbs:
        upper, hinge, _ = LIMBS[limb]
        bends, azs = [], []
        for _, motion, model, _ in members:
            if upper not in model.skeleton.names:
                continue
            g = np.array(motion.global_rotations)
            phi = turns.get(limb)
            if phi:
                b = np.asarray(model.joint(hinge).bone_axis, dtype=np.float64)
                t = quat_from_axis_angle(b, math.radians(phi))
                for seg in (upper, hinge):
                    g[:, model.skeleton.index(seg)] = quat_multiply(g[:, model.skeleton.index(seg)], t)
            bend, az = bend_azimuth(g, model, limb)
            keep = bend > math.radians(SOFT_TISSUE_MIN_BEND_DEG)
            bends.append(bend[keep])
            azs.append(az[keep])
        if not bends or sum(len(x) for x in bends) < MIN_FRAMES:
            continue
        beta, az = np.concatenate(bends), np.concatenate(azs)
        if np.degrees(np.percentile(beta, 98) - np.percentile(beta, 2)) < SOFT_TISSUE_MIN_SPAN_DEG:
            continue  # the azimuth's growth with the bend cannot be told over a narrow range
        x = np.stack((beta, beta * beta), axis=1)
        w = np.ones(len(az))
        c = np.zeros(2)
        for _ in range(iterations):
            sw = np.sqrt(w)
            c_new = np.linalg.lstsq(x * sw[:, None], az * sw, rcond=None)[0]
            w = tukey(az - x @ c_new)
            done = np.allclose(c_new, c, atol=1e-10)
            c = c_new
            if done or not w.any():
                break
        out[limb] = (float(c[0]), float(c[1]))
    return out


def soft_tissue_turns(
    global_rotations: Array, model: Humanoid, limb: str, coefficients: tuple[float, float], bound_deg: float
) -> Array:
    """The soft-tissue turn δ(t) [rad] (F,) of a limb's upper bone: ``c1·β + c2·β²`` of each frame's
    bend ``β``, clipped to ``±bound_deg``."""
    bend, _ = bend_azimuth(global_rotations, model, limb)
    c1, c2 = coefficients
    bound = math.radians(bound_deg)
    return np.clip(c1 * bend + c2 * bend * bend, -bound, bound)

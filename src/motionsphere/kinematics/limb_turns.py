"""Turning limbs about their own bones: the hinge and soft-tissue turns of a calibration, and, for rigs
mapped from another skeleton, the rotations a rig keeps in the wrong segment moved to the body's
(the hand's pronation to the forearm, the foot's rotation about the shank to the knee).

None of these moves a joint: each turns a bone about its own axis (the hand and foot keep their
global orientation).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..rotations import quat_conjugate, quat_from_axis_angle, quat_multiply, twist_angle
from .hinge_fit import LIMBS, Array
from .soft_tissue import soft_tissue_turns

if TYPE_CHECKING:
    from ..humanoid import Humanoid
    from ..motion import Motion
    from .calibration_value import Calibration

__all__ = [
    "SENSED_FORMATS",
    "is_rig",
    "is_sensed",
    "locals_from_globals",
    "mapped_segments",
    "on_humanoid_rig",
    "pronation_to_forearm",
    "tibial_rotation_to_shank",
    "turn_limbs",
]

#: Formats holding orientations sensed by IMUs (soft tissue between sensor and bone).
SENSED_FORMATS: tuple[str, ...] = ("openia", "xsens_mt", "mvnx")


def is_sensed(motion: Motion) -> bool:
    """Whether a motion holds IMU-sensed orientations (its format, or ``metadata["data_source"]``)."""
    meta = motion.metadata
    kind = meta.get("data_source")
    if kind is not None:
        return str(kind) == "imu"
    return meta.get("format") in SENSED_FORMATS


def on_humanoid_rig(motion: Motion) -> bool:
    """Whether a motion comes from the humanoid's own skeleton (authored, or a file the humanoid was
    written to), whose rest pose is the humanoid's: it needs no standing reference."""
    from ..humanoid import SEGMENTS

    joints = (motion.metadata.get("retargeted_from") or {}).get("source_joints")
    names = set(joints if joints is not None else motion.skeleton.names)
    return set(SEGMENTS) <= names <= set(SEGMENTS) | {"head"}


def locals_from_globals(g: Array, sk: Any) -> Array:
    """Local rotations (F, J, 4) from global ones."""
    local = g.copy()
    nonroot = sk.parents >= 0
    local[:, nonroot] = quat_multiply(quat_conjugate(g[:, sk.parents[nonroot]]), g[:, nonroot])
    return local


def mapped_segments(motion: Motion) -> frozenset[str] | None:
    """The humanoid segments the source drives (``metadata["retargeted_from"]["mapping"]``); None
    for a motion made on the humanoid (all of them)."""
    mapping = (motion.metadata.get("retargeted_from") or {}).get("mapping")
    return None if mapping is None else frozenset(mapping)


def is_rig(motion: Motion) -> bool:
    """Mapped onto the humanoid from another skeleton (not sensed, not the humanoid's own)."""
    return mapped_segments(motion) is not None and not is_sensed(motion) and not on_humanoid_rig(motion)


def turn_limbs(g: Array, motion: Motion, model: Humanoid, calibration: Calibration) -> dict[str, Any]:
    """The hinge and soft-tissue turns, on global rotations (F, J, 4) in place; what was applied.

    The upper and lower bone turn by the hinge turn about the lower bone; an end segment the source
    drives (a rig's hand or foot) keeps its global orientation — its frame is the source's, not the
    elbow's — while one the source lacks (sensed data have no hands) stays rigid on its parent.
    """
    sk = model.skeleton
    mapped = mapped_segments(motion)
    out: dict[str, Any] = {}
    for limb, (upper, hinge, end) in LIMBS.items():
        if upper not in sk.names:
            continue
        b = np.asarray(model.joint(hinge).bone_axis, dtype=np.float64)
        entry: dict[str, Any] = {}
        phi = calibration.turns_deg.get(limb)
        if phi is not None and phi != 0.0:
            t = quat_from_axis_angle(b, math.radians(phi))
            rigid = end in sk.names and mapped is not None and end not in mapped
            for seg in (upper, hinge, end) if rigid else (upper, hinge):
                i = sk.index(seg)
                g[:, i] = quat_multiply(g[:, i], t)
            entry["turn_deg"] = float(phi)
        if limb in calibration.soft_tissue:
            delta = soft_tissue_turns(g, model, limb, calibration.soft_tissue[limb], calibration.bound_deg)
            if delta.size:
                i = sk.index(upper)
                g[:, i] = quat_multiply(g[:, i], quat_from_axis_angle(b, delta))
                mag = np.degrees(np.abs(delta))
                entry["soft_tissue_p95_deg"] = float(np.percentile(mag, 95))
                entry["soft_tissue_max_deg"] = float(mag.max())
        if entry:
            out[limb] = entry
    return out


def pronation_to_forearm(
    motion: Motion, model: Humanoid, hands: Iterable[str] | None = None
) -> tuple[Motion, dict[str, dict[str, float]]]:
    """Each hand's twist about the forearm moved into the forearm: ``L_hand = T ⊗ S`` (``T`` the
    twist about the bone, ``S`` the wrist's swing), ``G_forearm ← G_forearm ⊗ T``,
    ``L_hand ← S``. The hand keeps its global orientation; the forearm turns about its own bone.

    A rig that puts the forearm's pronation at its wrist (CMU: the ASF ``wrist`` bone turns about
    the forearm, the ``hand`` below it flexes and deviates in the turned frame) then reads as the
    body does: pronation in the forearm (its anatomical twist), the wrist's flexion and deviation in
    the hand's swing, measured in the hand's own frame, not in one turned by the pronation.

    Returns the motion and, per arm whose hand is in ``hands`` (default both), the twist moved:
    ``{"pronation_p95_deg", "pronation_max_deg"}``.
    """
    sk = model.skeleton

    def turn(g: Array, forearm: int, hand: int) -> tuple[Array, Array]:
        b = np.asarray(model.joint(sk.names[hand]).bone_axis, dtype=np.float64)
        return b, twist_angle(quat_multiply(quat_conjugate(g[:, forearm]), g[:, hand]), b)

    return _turn_middles(motion, model, ("r_arm", "l_arm"), hands, "pronation", turn)


def tibial_rotation_to_shank(
    motion: Motion, model: Humanoid, feet: Iterable[str] | None = None
) -> tuple[Motion, dict[str, dict[str, float]]]:
    """Each foot's rotation about the shank's axis moved into the shank, as far as the knee's
    anatomical tibial rotation allows: ``L_foot = R(b, ψ) ⊗ L'`` (``b`` the shank's bone axis),
    ``G_shank ← G_shank ⊗ R(b, d)``, ``L_foot ← R(b, -d) ⊗ L_foot``, with ``d`` the part of ``ψ``
    that keeps the knee's twist in its range. The foot keeps its global orientation; the shank turns
    about its own bone.

    Tibial rotation (knee) and the foot's toe-in/out (ankle) both turn about the shank's axis; a rig
    whose knee is a hinge (CMU: the tibia turns about one axis) puts both in its ankle, where the
    foot's range alone (±30°) would judge them. Given to the knee first, the leg's rotation about the
    shank is judged against both joints' ranges together, and the foot's swing keeps its
    dorsiflexion (the cone's ellipse then judges plantarflexion with the toe-in/out the knee cannot
    take). Per leg whose foot is in ``feet`` (default both): ``{"tibial_p95_deg",
    "tibial_max_deg"}``, the rotation moved [deg].
    """
    sk = model.skeleton

    def turn(g: Array, shank: int, foot: int) -> tuple[Array, Array] | None:
        knee = model.anatomical_joint(sk.names[shank])
        if "rotation" not in knee.dof:
            return None
        k = knee.dof.index("rotation")
        axis = np.asarray(knee.axes[k], dtype=np.float64)
        lo, hi = (float(x) for x in knee.limits[k])
        b = np.asarray(model.joint(sk.names[shank]).bone_axis, dtype=np.float64)
        sign = 1.0 if float(axis @ b) > 0 else -1.0  # the knee's rotation axis is ±b
        psi = twist_angle(quat_multiply(quat_conjugate(g[:, shank]), g[:, foot]), b)  # the foot's, about b
        p = sk.parents[shank]
        tau = twist_angle(quat_multiply(quat_conjugate(g[:, p]), g[:, shank]), b)  # the knee's, about b
        bounds = np.sort(np.array([lo, hi]) * sign)
        d = np.clip(psi, bounds[0] - tau, bounds[1] - tau)
        return b, np.where((tau >= bounds[0]) & (tau <= bounds[1]), d, 0.0)  # a knee outside: as it is

    return _turn_middles(motion, model, ("r_leg", "l_leg"), feet, "tibial", turn)


def _turn_middles(
    motion: Motion,
    model: Humanoid,
    limbs: tuple[str, ...],
    ends: Iterable[str] | None,
    label: str,
    turn: Callable[[Array, int, int], tuple[Array, Array] | None],
) -> tuple[Motion, dict[str, dict[str, float]]]:
    """Each limb's middle segment (forearm, shank) turned about its own bone, for the limbs whose end
    segment is in ``ends`` (default all): ``turn(g, middle, end)`` (``g`` the global rotations (F, J,
    4), ``middle`` and ``end`` segment indices) gives the axis ``b`` (3,) and the angles [rad] (F,)
    of the turn, or None to leave the limb alone. Returns the motion and, per limb turned,
    ``{label_p95_deg, label_max_deg}`` of the turn [deg]."""
    sk = model.skeleton
    g = None
    done: dict[str, dict[str, float]] = {}
    for limb in limbs:
        _, middle, end = LIMBS[limb]
        if end not in sk.names or middle not in sk.names or (ends is not None and end not in ends):
            continue
        m = sk.index(middle)
        if g is None:
            g = np.array(motion.global_rotations, dtype=np.float64)
        found = turn(g, m, sk.index(end))
        if found is None:
            continue
        b, angle = found
        g[:, m] = quat_multiply(g[:, m], quat_from_axis_angle(b, angle))
        mag = np.degrees(np.abs(angle))
        done[limb] = {f"{label}_p95_deg": float(np.percentile(mag, 95)), f"{label}_max_deg": float(mag.max())}
    if not done:
        return motion, done
    return motion.replace(local_rotations=locals_from_globals(g, sk)), done

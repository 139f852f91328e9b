"""Mapping any skeleton onto the humanoid, preserving each segment's global orientation.

For every humanoid segment a source joint is named (a *segment map*). Each segment gets a rest
alignment ``A`` that takes the humanoid's rest frame of the segment to the source's (both built
from the bone direction and the body's forward direction at rest), and then, per frame,

    G_humanoid(t) = G_source(t) ⊗ A

so the humanoid's bone points where the source's bone points and its forward side faces where
the source's faces. Source joints the humanoid lacks (CMU ``LowerBack``, ``Spine``, the
clavicles) are not dropped: their rotations are part of the mapped joints' global orientations.
Humanoid segments the source lacks (OpenIA has no hands or feet) stay rigid on their parent.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidJointName, MotionValueError
from ..humanoid import SEGMENTS, Humanoid, humanoid
from ..motion import Motion
from ..rotations import quat_conjugate, quat_from_matrix, quat_multiply
from ..skeleton import Skeleton

__all__ = ["SEGMENT_MAPS", "detect_mapping", "to_humanoid"]

_IDENTITY_MAP = {s: s for s in SEGMENTS + ("head",)}

#: Built-in segment maps (humanoid segment -> source joint), tried in this order.
SEGMENT_MAPS: dict[str, dict[str, str]] = {
    "humanoid": _IDENTITY_MAP,
    # CMU database, cgspeed BVH conversion (01_01.bvh): Spine1 is the upper thorax
    "cmu": {
        "pelvis": "Hips",
        "chest": "Spine1",
        "head": "Head",
        "r_upper_arm": "RightArm",
        "r_lower_arm": "RightForeArm",
        "r_hand": "RightHand",
        "l_upper_arm": "LeftArm",
        "l_lower_arm": "LeftForeArm",
        "l_hand": "LeftHand",
        "r_upper_leg": "RightUpLeg",
        "r_lower_leg": "RightLeg",
        "r_foot": "RightFoot",
        "l_upper_leg": "LeftUpLeg",
        "l_lower_leg": "LeftLeg",
        "l_foot": "LeftFoot",
    },
    # CMU database, ASF-style names (131_01.bvh, and the ASF/AMC skeletons)
    "cmu_asf": {
        "pelvis": "Hips",
        "chest": "Chest2",
        "head": "Head",
        "r_upper_arm": "RightShoulder",
        "r_lower_arm": "RightElbow",
        "r_hand": "RightWrist",
        "l_upper_arm": "LeftShoulder",
        "l_lower_arm": "LeftElbow",
        "l_hand": "LeftWrist",
        "r_upper_leg": "RightHip",
        "r_lower_leg": "RightKnee",
        "r_foot": "RightAnkle",
        "l_upper_leg": "LeftHip",
        "l_lower_leg": "LeftKnee",
        "l_foot": "LeftAnkle",
    },
}

#: Segments every map must name; the rest (hands, feet, head) are optional.
_REQUIRED = ("pelvis", "chest", "r_upper_arm", "r_lower_arm", "l_upper_arm", "l_lower_arm",
             "r_upper_leg", "r_lower_leg", "l_upper_leg", "l_lower_leg")  # fmt: skip
_PARENT = {
    "chest": "pelvis",
    "head": "chest",
    "r_upper_arm": "chest",
    "r_lower_arm": "r_upper_arm",
    "r_hand": "r_lower_arm",
    "l_upper_arm": "chest",
    "l_lower_arm": "l_upper_arm",
    "l_hand": "l_lower_arm",
    "r_upper_leg": "pelvis",
    "r_lower_leg": "r_upper_leg",
    "r_foot": "r_lower_leg",
    "l_upper_leg": "pelvis",
    "l_lower_leg": "l_upper_leg",
    "l_foot": "l_lower_leg",
}


def detect_mapping(skeleton: Skeleton) -> dict[str, str]:
    """The first built-in segment map whose required joints the skeleton has (optional ones kept
    only where present)."""
    for m in SEGMENT_MAPS.values():
        if all(m[s] in skeleton for s in _REQUIRED):
            return {s: j for s, j in m.items() if j in skeleton}
    raise MotionValueError(
        "no built-in segment map fits this skeleton (tried "
        f"{', '.join(SEGMENT_MAPS)}); pass mapping={{humanoid segment: joint name}} for at least "
        f"{', '.join(_REQUIRED)}. Its joints: {', '.join(skeleton.names)}"
    )


def _check_mapping(mapping: Mapping[str, str], skeleton: Skeleton) -> dict[str, str]:
    out = {}
    for seg, joint in mapping.items():
        if seg not in _IDENTITY_MAP:
            raise InvalidJointName(seg, SEGMENTS + ("head",), "humanoid segment")
        skeleton.index(joint)
        out[seg] = joint
    missing = [s for s in _REQUIRED if s not in out]
    if missing:
        raise MotionValueError(f"the segment map must name {', '.join(missing)}")
    return out


def _subtree_tip(skeleton: Skeleton, joint: int, rest: NDArray, tips: NDArray) -> NDArray | None:
    """The rest point of ``joint``'s subtree (joints and end sites) farthest from it."""
    below = skeleton.descendants(joint)
    pts = [rest[below], tips[np.isin(skeleton.end_site_parents, np.append(below, joint))]]
    pts = np.concatenate(pts)
    if len(pts) == 0:
        return None
    d = np.linalg.norm(pts - rest[joint], axis=1)
    return pts[int(np.argmax(d))] if d.max() > 1e-9 else None


def _rest_frames(skeleton: Skeleton, mapping: Mapping[str, str]) -> dict[str, NDArray]:
    """A rotation matrix per mapped segment: columns (forward ⟂ bone, bone × forward, bone)."""
    rest = skeleton.rest_positions()
    tips = skeleton.rest_end_site_positions()
    at = {s: rest[skeleton.index(j)] for s, j in mapping.items()}
    mid_hips = 0.5 * (at["r_upper_leg"] + at["l_upper_leg"])
    up = at["chest"] - mid_hips
    left = at["l_upper_leg"] - at["r_upper_leg"]
    forward = np.cross(left, up)
    if np.linalg.norm(forward) < 1e-9 or np.linalg.norm(up) < 1e-9:
        raise MotionValueError("cannot tell the body's forward direction from the rest pose (hips or chest)")
    forward /= np.linalg.norm(forward)
    up /= np.linalg.norm(up)

    frames = {}
    for seg in mapping:
        if seg == "pelvis":
            bone = up
        elif seg == "chest":
            bone = 0.5 * (at["r_upper_arm"] + at["l_upper_arm"]) - at["chest"]
        else:
            child = {"r_upper_arm": "r_lower_arm", "r_lower_arm": "r_hand", "l_upper_arm": "l_lower_arm",
                     "l_lower_arm": "l_hand", "r_upper_leg": "r_lower_leg", "r_lower_leg": "r_foot",
                     "l_upper_leg": "l_lower_leg", "l_lower_leg": "l_foot"}.get(seg)  # fmt: skip
            j = skeleton.index(mapping[seg])
            own_tips = tips[skeleton.end_site_parents == j]
            if child in mapping:  # the next segment's joint: elbow, wrist, knee, ankle
                bone = at[child] - at[seg]
            elif len(own_tips):  # the bone's own tip (OpenIA's wrists and ankles)
                bone = own_tips[0] - at[seg]
            else:  # a hand or foot: its farthest point (fingertips, toes)
                tip = _subtree_tip(skeleton, j, rest, tips)
                bone = (tip - at[seg]) if tip is not None else at[seg] - at[_PARENT[seg]]
        bone = bone / np.linalg.norm(bone)
        second = forward if abs(bone @ forward) < 0.9 else up
        x = second - (second @ bone) * bone
        x /= np.linalg.norm(x)
        frames[seg] = np.stack((x, np.cross(bone, x), bone), axis=1)
    return frames


def to_humanoid(
    motion: Motion,
    mapping: Mapping[str, str] | None = None,
    *,
    model: Humanoid | None = None,
    variant: str = "male",
    height: float | None = None,
) -> Motion:
    """Map a motion onto the humanoid, preserving each mapped segment's global orientation.

    Parameters
    ----------
    motion : Motion
        Any skeleton a built-in map fits (the humanoid's own, the OpenIA 10 bones, CMU BVH in both
        naming styles) or one described by ``mapping``.
    mapping : mapping of str to str, optional
        Humanoid segment -> source joint name; it must name the trunk, arms and legs (hands, feet
        and head are optional). Default: :func:`detect_mapping`.
    model : Humanoid, optional
        The target humanoid. Default: ``humanoid(variant, height)`` with a head when the source
        has one, and ``height`` estimated from the source's rest pose when not given.
    variant : str
        Body variant when ``model`` is not given.
    height : float, optional
        Stature [m] when ``model`` is not given.

    Returns
    -------
    Motion
        On the humanoid's skeleton. The root (pelvis, between the hips) follows the source's
        mid-hip point, scaled by the ratio of leg lengths so that stride and ground contact keep
        their proportions.
    """
    src = motion.skeleton
    mapping = detect_mapping(src) if mapping is None else _check_mapping(mapping, src)
    if model is None:
        if height is None:
            height = _source_height(motion, mapping, variant)
        model = humanoid(variant, height, head="head" in mapping)
    dst = model.skeleton
    mapping = {s: j for s, j in mapping.items() if s in dst}

    a_src = _rest_frames(src, mapping)
    a_dst = _rest_frames(dst, {s: s for s in dst.names})  # every humanoid landmark exists
    g_src = motion.global_rotations
    n = motion.num_frames
    g = np.empty((n, dst.num_joints, 4))
    for i, seg in enumerate(dst.names):
        if seg in mapping:
            align = quat_from_matrix(a_src[seg] @ a_dst[seg].T)
            g[:, i] = quat_multiply(g_src[:, src.index(mapping[seg])], align)
        else:  # rigid on its parent (parents come first)
            g[:, i] = g[:, dst.parents[i]]
    local = g.copy()
    nonroot = dst.parents >= 0
    local[:, nonroot] = quat_multiply(quat_conjugate(g[:, dst.parents[nonroot]]), g[:, nonroot])

    p_src = motion.global_positions
    hips = [src.index(mapping["r_upper_leg"]), src.index(mapping["l_upper_leg"])]
    mid_hips = p_src[:, hips].mean(axis=1)
    scale = _leg_length(dst, _IDENTITY_MAP) / _leg_length(src, mapping)
    meta = {
        "humanoid": {"variant": model.variant, "height": model.height},
        "retargeted_from": {
            "mapping": dict(mapping),
            "source_joints": list(src.names),
            "root_scale": scale,
        },  # fmt: skip
        "source": motion.metadata.get("source"),
        "format": motion.metadata.get("format"),
        "warnings": list(motion.warnings),
    }
    return Motion(dst, motion.fps, mid_hips * scale, local, metadata=meta)


def _source_height(motion: Motion, mapping: Mapping[str, str], variant: str) -> float:
    """Stature [m] recorded by the reader or a humanoid, else the rest pose's vertical extent."""
    meta = motion.metadata
    recorded = (meta.get("humanoid") or {}).get("height") or meta.get("height")
    if recorded:
        return float(recorded)
    # leg length (thigh + shank) is a steadier measure of stature than the top of
    # a head end site; the humanoid's proportions turn it into a height
    per_metre = _leg_length(humanoid(variant, 1.0).skeleton, _IDENTITY_MAP)
    return float(np.clip(_leg_length(motion.skeleton, mapping) / per_metre, 0.5, 2.5))


def _leg_length(skeleton: Skeleton, mapping: Mapping[str, str]) -> float:
    """Thigh plus shank length at rest (hip to knee to ankle joint centres) [m].

    Bone lengths, not the vertical drop: many rest poses (CMU's) stand with the legs apart.
    """
    rest = skeleton.rest_positions()
    hip, knee = rest[skeleton.index(mapping["r_upper_leg"])], rest[skeleton.index(mapping["r_lower_leg"])]
    if "r_foot" in mapping:
        ankle = rest[skeleton.index(mapping["r_foot"])]
    else:
        j = skeleton.index(mapping["r_lower_leg"])
        tips = skeleton.rest_end_site_positions()[skeleton.end_site_parents == j]
        ankle = tips[0] if len(tips) else knee + (knee - hip)
    return float(np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee)) or 1.0

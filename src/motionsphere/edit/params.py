"""The parameters of the operations: what each one is, in what unit, in what range or among what choices.

A :class:`Param` says what a control needs to offer a parameter (its kind, unit, range, choices) and
what a server-side check has to check; :data:`PARAMS` holds the meaning of every parameter name the
operations of :data:`~motionsphere.edit.operations.OPERATIONS` take (a name means one thing in all of
them, except where an operation declares its own meaning, as ``rekey``'s ``root``).

``limits`` means one thing everywhere (:mod:`motionsphere.kinematics.limit_modes`): ``"humanoid"``
(the model's joint limits, the default of pose edits), ``"dof"`` (the DoF ranges only), or ``None``
(no limits). A session records only these three (a :class:`~motionsphere.JointLimits` value is not
JSON data).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ..errors import MotionValueError
from ..kinematics.ik import EFFECTORS
from .keyframes import EASINGS, INTERMEDIATE, ROOT_INTERPOLATIONS, ROTATION_INTERPOLATIONS
from .layers import FALLOFFS, SCOPES
from .ops import ALIGNMENTS, GROUPS, LIMBS, MIRROR_PLANES, SPEEDS

__all__ = ["BLEND_JOINTS", "KINDS", "PARAMS", "REKEY_ROOT", "Param"]

#: The kinds of parameter, and what a value of each is.
KINDS: Mapping[str, str] = MappingProxyType(
    {
        "joint": "a joint name of the humanoid",
        "joints": "joint or limb names (a list), or for blend a mapping name -> weight in [0, 1]",
        "dof": "a DoF name of the joint (flexion, abduction, rotation...)",
        "dof_values": "a mapping DoF name -> angle",
        "number": "a finite number",
        "integer": "a whole number",
        "flag": "true or false",
        "choice": "one of the choices",
        "preset": "a number, or one of the named presets (the choices)",
        "frame": "a frame index",
        "frames": "frames: an index, a list of indices, {start, stop} or null (all)",
        "frame_list": "a list of frame indices",
        "vector3": "a point or displacement [x, y, z]",
        "points": "one point [x, y, z] or one per selected frame",
        "pose": "local rotations of every joint, J x 4 quaternions (w, x, y, z)",
        "motion": "a motion reference: a path, library:<id>, a motion name or 'self'",
        "props": "props as dicts (spheres, bars, boxes, the ground)",
        "limits": "'humanoid', 'dof' or null (no limits)",
        "pairs": "left/right joint pairs (a mapping or a list of pairs)",
        "json": "JSON data of the form the operation documents",
    }
)


@dataclass(frozen=True)
class Param:
    """What one parameter is.

    Parameters
    ----------
    kind : str
        A key of :data:`KINDS`.
    doc : str
        One line for a tooltip or a listing.
    unit : str, optional
        The unit of its numbers: ``"m"``, ``"rad"`` (``"deg"`` with ``degrees``), ``"frames"``,
        ``"Hz"``, ``"x"`` (a ratio).
    low, high : float, optional
        The closed range of its numbers (``None``: unbounded on that side).
    choices : tuple of str or None
        The values a ``choice`` takes (``None`` among them when the default is "none").
    names : tuple of str
        The names a structured parameter takes besides its other values (the segment groups of a
        ``joints`` mask, the named counts of ``intermediate``): what a control offers as choices.
    """

    kind: str
    doc: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str | None, ...] = ()
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown parameter kind {self.kind!r}; valid: {', '.join(KINDS)}")
        if (self.kind in ("choice", "preset")) != bool(self.choices):
            raise ValueError("a 'choice' or 'preset' parameter, and only those, has choices")

    def check(self, value: Any, where: str) -> Any:
        """``value`` if it is a valid scalar of this parameter; MotionValueError naming ``where``.

        Checks what a value of the kind can be checked for without the motion: a choice among the
        choices, a number finite and in range, a flag a bool. Structured kinds (frames, poses,
        props...) are checked by the operation itself, against the motion.
        """
        if self.kind == "choice" or (self.kind == "preset" and isinstance(value, str)):
            if value not in self.choices:
                shown = ", ".join("null" if c is None else str(c) for c in self.choices)
                raise MotionValueError(f"{where} must be one of {shown}; got {value!r}")
        elif self.kind == "flag":
            if not isinstance(value, bool):
                raise MotionValueError(f"{where} must be true or false; got {value!r}")
        elif self.kind in ("number", "integer", "frame", "preset") and value is not None:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise MotionValueError(f"{where} must be a number; got {value!r}")
            if self.kind in ("integer", "frame") and value != int(value):
                raise MotionValueError(f"{where} must be a whole number; got {value!r}")
            if not math.isfinite(value):
                raise MotionValueError(f"{where} must be finite; got {value!r}")
            if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
                lo = "-inf" if self.low is None else f"{self.low:g}"
                hi = "inf" if self.high is None else f"{self.high:g}"
                raise MotionValueError(
                    f"{where} must be in [{lo}, {hi}] {self.unit}".rstrip() + f"; got {value!r}"
                )
        return value


def _choice(doc: str, choices: Any) -> Param:
    return Param("choice", doc, choices=tuple(choices))


#: The meaning of every parameter name of the operations (read-only).
PARAMS: Mapping[str, Param] = MappingProxyType(
    {
        "joint": Param("joint", "the joint to edit"),
        "dof": Param("dof", "the degree of freedom to turn about"),
        "angle": Param("number", "the turn (added to the DoF)", unit="rad"),
        "values": Param("dof_values", "the DoF values to set", unit="rad"),
        "degrees": Param("flag", "angles are in degrees"),
        "frames": Param("frames", "the frames to edit (null: all)"),
        "frame": Param("frame", "the frame the edit is made at", unit="frames", low=0),
        "scope": _choice("the frames the change is spread over", SCOPES),
        "keys": Param("frame_list", "the key frames bounding an 'interval' scope"),
        "window": Param("frame_list", "[first, last] frames of a 'range' scope"),
        "falloff": _choice("how the change fades toward the scope's ends", FALLOFFS),
        "limits": _choice("the joint limits the result is kept inside", ("humanoid", "dof", None)),
        "props": Param("props", "the props the edit stops at (it runs under the constraints)"),
        "delta": Param("vector3", "the pelvis translation", unit="m"),
        "rotations": Param("pose", "the pose at the frame"),
        "root_position": Param("vector3", "the pelvis position at the frame", unit="m"),
        "root": Param("flag", "the pelvis position is spread too"),
        "effector": _choice("the hand or foot to move", EFFECTORS),
        "targets": Param("points", "the effector's targets", unit="m"),
        "target": Param("vector3", "the effector's target at the frame", unit="m"),
        "pole": Param("points", "where the elbow or knee points", unit="m"),
        "keep_end_orientation": Param("flag", "the hand or foot keeps its world orientation"),
        "soft": Param("json", "soft IK: true (ratio 0.97) or a ratio in (0, 1]"),
        "weight": Param("number", "how much of the change is made", unit="x", low=0, high=1),
        "tol": Param("number", "the distance under which a target counts as reached", unit="m", low=0),
        "layer": Param("json", "a displacement layer (Layer.to_dict())"),
        "key_frames": Param("frame_list", "the frames whose poses are kept"),
        "intermediate": Param(
            "json",
            "frames between keys: a count, fast/medium/slow, or one per interval",
            names=tuple(INTERMEDIATE),
        ),
        "rotation": _choice("rotation interpolation between keys", ROTATION_INTERPOLATIONS),
        "easing": _choice("timing between keys", EASINGS),
        "start": Param("frame", "the first frame", unit="frames"),
        "stop": Param("frame", "the frame after the last one (null: the end)", unit="frames"),
        "at": Param("frame", "the frame the chunk goes before", unit="frames", low=0),
        "chunk": Param("motion", "the motion whose frames are inserted"),
        "other": Param("motion", "the other motion"),
        "blend_frames": Param("integer", "frames blended at the seam", unit="frames", low=0),
        "align": _choice("how the second motion is placed at the seam", ALIGNMENTS),
        "times": Param("integer", "how many more times the pose or chunk plays", low=0),
        "pingpong": Param("flag", "every other repetition plays backwards"),
        "num_frames": Param("integer", "the new frame count", unit="frames", low=1),
        "speed": Param(
            "preset",
            "the speed factor (2: twice as fast) or a named speed",
            unit="x",
            low=0,
            choices=tuple(SPEEDS),
        ),
        "fps": Param("number", "the new frame rate", unit="Hz", low=0),
        "plane": _choice("the mirror plane", MIRROR_PLANES),
        "pairs": Param("pairs", "the left/right pairs (default: by name)"),
        "limb": _choice("the limb whose motion is copied, mirrored, onto the opposite one", LIMBS),
        "shift": Param("integer", "frames the copy is shifted by", unit="frames"),
        "joints": Param("joints", "the joints (or limbs) concerned (null: all)"),
        "match_length": Param("flag", "resample the other motion to this one's length first"),
        "falloff_frames": Param("integer", "frames the repair fades out over", unit="frames", low=0),
        "step": Param("json", 'the step to run in fixed-foot mode ({"op": name, "params": {...}})'),
    }
)

#: ``rekey``'s ``root``: how the pelvis is interpolated between keys (not ``displace``'s flag).
REKEY_ROOT = _choice("pelvis interpolation between keys", ROOT_INTERPOLATIONS)

#: ``blend``'s ``joints``: a mask of joints, limbs or segment groups (:data:`~.ops.GROUPS`), each
#: with a weight or not.
BLEND_JOINTS = Param(
    "joints",
    "the joints, limbs or segment groups blended (a list, or a mapping name -> weight; null: all)",
    names=tuple(GROUPS),
)

"""motionsphere: author, edit and validate human motion data.

Quaternions are (w, x, y, z); the world is right-handed, Z up, in metres and seconds; the
humanoid's rest pose faces +X. See ``motionsphere.rotations`` for the conventions in full.
"""

from .errors import (
    FileExists,
    FormatError,
    InvalidJointName,
    MotionError,
    MotionValueError,
    QuaternionError,
    SkeletonError,
    SkeletonMismatch,
)
from .humanoid import SEGMENTS, Humanoid, JointSpec, humanoid
from .io import load, save
from .motion import Motion
from .skeleton import Skeleton

__version__ = "0.1.0"

#: Names imported on first use (editing, constraints, the Motion-Sphere...), so that reading a file
#: does not load the whole toolkit and its scipy modules.
_LAZY = {
    "Bar": ".constraints",
    "Box": ".constraints",
    "ContactReport": ".constraints",
    "Ground": ".constraints",
    "Sphere": ".constraints",
    "StopReport": ".constraints",
    "check_contacts": ".constraints",
    "constrained": ".constraints",
    "detect_plants": ".constraints",
    "lock_plants": ".constraints",
    "prop_from_dict": ".constraints",
    "EditSession": ".edit",
    "build_motion": ".edit",
    "displace": ".edit",
    "edit_with_layer": ".edit",
    "rotate_joint": ".edit",
    "set_dofs": ".edit",
    "fixed_feet": ".kinematics.ik",
    "pin": ".kinematics.ik",
    "reach": ".kinematics.ik",
    "JointLimit": ".kinematics.limits",
    "JointLimits": ".kinematics.limits",
    "to_humanoid": ".kinematics.retarget",
    "RepairReport": ".sphere",
    "ValidationReport": ".sphere",
    "repair": ".sphere",
    "trajectories": ".sphere",
    "validate": ".sphere",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'motionsphere' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "SEGMENTS",
    "Bar",
    "Box",
    "ContactReport",
    "EditSession",
    "FileExists",
    "FormatError",
    "Ground",
    "Humanoid",
    "InvalidJointName",
    "JointLimit",
    "JointLimits",
    "JointSpec",
    "Motion",
    "MotionError",
    "MotionValueError",
    "QuaternionError",
    "RepairReport",
    "Skeleton",
    "SkeletonError",
    "SkeletonMismatch",
    "Sphere",
    "StopReport",
    "ValidationReport",
    "build_motion",
    "check_contacts",
    "constrained",
    "detect_plants",
    "displace",
    "edit_with_layer",
    "fixed_feet",
    "humanoid",
    "load",
    "lock_plants",
    "pin",
    "prop_from_dict",
    "reach",
    "repair",
    "rotate_joint",
    "save",
    "set_dofs",
    "to_humanoid",
    "trajectories",
    "validate",
]

"""motionsphere: author, edit and validate human motion data.

Quaternions are (w, x, y, z); the world is right-handed, Z up, in metres and seconds; the
humanoid's rest pose faces +X. See ``motionsphere.rotations`` for the conventions in full.
"""

from .edit import EditSession, build_motion, displace, edit_with_layer, rotate_joint, set_dofs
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
from .kinematics.ik import fixed_feet, pin, reach
from .kinematics.limits import JointLimit, JointLimits
from .kinematics.retarget import to_humanoid
from .motion import Motion
from .skeleton import Skeleton
from .sphere import RepairReport, ValidationReport, repair, trajectories, validate

__version__ = "0.1.0"

__all__ = [
    "SEGMENTS",
    "EditSession",
    "FileExists",
    "FormatError",
    "Humanoid",
    "InvalidJointName",
    "JointLimit",
    "JointLimits",
    "JointSpec",
    "RepairReport",
    "ValidationReport",
    "Motion",
    "MotionError",
    "MotionValueError",
    "QuaternionError",
    "Skeleton",
    "SkeletonError",
    "SkeletonMismatch",
    "build_motion",
    "displace",
    "edit_with_layer",
    "fixed_feet",
    "humanoid",
    "load",
    "pin",
    "reach",
    "repair",
    "rotate_joint",
    "save",
    "set_dofs",
    "to_humanoid",
    "trajectories",
    "validate",
]

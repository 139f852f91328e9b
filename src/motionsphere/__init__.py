"""motionsphere: author, edit and validate human motion data.

Quaternions are (w, x, y, z); the world is right-handed, Z up, in metres and seconds; the
humanoid's rest pose faces +X. See ``motionsphere.rotations`` for the conventions in full.
"""

from .constraints import (
    Bar,
    Box,
    ContactReport,
    Ground,
    Sphere,
    StopReport,
    check_contacts,
    constrained,
    detect_plants,
    lock_plants,
    prop_from_dict,
)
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

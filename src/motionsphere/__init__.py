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
from .kinematics.retarget import to_humanoid
from .motion import Motion
from .skeleton import Skeleton

__version__ = "0.1.0"

__all__ = [
    "SEGMENTS",
    "FileExists",
    "FormatError",
    "Humanoid",
    "InvalidJointName",
    "JointSpec",
    "Motion",
    "MotionError",
    "MotionValueError",
    "QuaternionError",
    "Skeleton",
    "SkeletonError",
    "SkeletonMismatch",
    "humanoid",
    "load",
    "save",
    "to_humanoid",
]

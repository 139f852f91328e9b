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
    NotOnHumanoid,
    QuaternionError,
    SkeletonError,
    SkeletonMismatch,
)
from .humanoid import SEGMENTS, Humanoid, JointSpec, humanoid
from .kinematics.calibration_port import CalibrationFiles as _CalibrationFiles
from .kinematics.calibration_port import install_calibration_files as _install_calibration_files
from .motion import Motion
from .skeleton import Skeleton

__version__ = "0.1.0"

#: Names imported on first use (the file formats, editing, constraints, the Motion-Sphere...), so that
#: ``import motionsphere`` costs little more than numpy and reading a file does not load the whole
#: toolkit and its scipy modules.
_LAZY = {
    "load": ".io",
    "save": ".io",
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
    "ReachInfo": ".edit",
    "build_motion": ".edit",
    "displace": ".edit",
    "edit_with_layer": ".edit",
    "rotate_joint": ".edit",
    "set_dofs": ".edit",
    "blend": ".edit.ops",
    "duplicate": ".edit.ops",
    "insert_frames": ".edit.ops",
    "join": ".edit.ops",
    "mirror": ".edit.ops",
    "mirror_limb": ".edit.ops",
    "remove_frames": ".edit.ops",
    "resample": ".edit.ops",
    "reverse": ".edit.ops",
    "trim": ".edit.ops",
    "ComparisonReport": ".evaluate.compare",
    "compare": ".evaluate.compare",
    "fixed_feet": ".edit.constrained",
    "pin": ".edit.constrained",
    "reach": ".edit.constrained",
    "JointLimit": ".kinematics.limits",
    "JointLimits": ".kinematics.limits",
    "to_humanoid": ".kinematics.retarget",
    "Library": ".library",
    "Scenario": ".scenario",
    "ScenarioResult": ".scenario",
    "load_scenario": ".scenario",
    "run_scenario": ".scenario",
    "generate_variations": ".scenario.variations",
    "RepairReport": ".sphere",
    "ValidationReport": ".sphere",
    "repair": ".sphere",
    "trajectories": ".sphere",
    "validate": ".sphere",
}


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    if name == "io":  # ``motionsphere.io.formats()``...: the subpackage, imported on first use
        return importlib.import_module(".io", __name__)
    raise AttributeError(f"module 'motionsphere' has no attribute {name!r}")


def _calibration_file_function(name: str):
    """``motionsphere.io.calibration_files.<name>``, imported on its first call (importing it installs
    the io layer's own functions in place of these)."""

    def call(*args, **kwargs):
        from .io import calibration_files

        return getattr(calibration_files, name)(*args, **kwargs)

    return call


# the calibration (kinematics, below io) reads session folders and calibration files through a seam
# the io layer fills; until io is imported, these import it on first use
_install_calibration_files(
    _CalibrationFiles(
        members=_calibration_file_function("session_members"),
        session=_calibration_file_function("session_calibration"),
        load=_calibration_file_function("load_calibration"),
        save=_calibration_file_function("save_calibration"),
    )
)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "SEGMENTS",
    "Bar",
    "Box",
    "ComparisonReport",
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
    "Library",
    "Motion",
    "MotionError",
    "MotionValueError",
    "NotOnHumanoid",
    "QuaternionError",
    "ReachInfo",
    "RepairReport",
    "Scenario",
    "ScenarioResult",
    "Skeleton",
    "SkeletonError",
    "SkeletonMismatch",
    "Sphere",
    "StopReport",
    "ValidationReport",
    "blend",
    "build_motion",
    "check_contacts",
    "compare",
    "constrained",
    "detect_plants",
    "displace",
    "duplicate",
    "edit_with_layer",
    "fixed_feet",
    "generate_variations",
    "humanoid",
    "insert_frames",
    "join",
    "load",
    "load_scenario",
    "lock_plants",
    "mirror",
    "mirror_limb",
    "pin",
    "prop_from_dict",
    "reach",
    "remove_frames",
    "repair",
    "resample",
    "reverse",
    "rotate_joint",
    "run_scenario",
    "save",
    "set_dofs",
    "to_humanoid",
    "trajectories",
    "trim",
    "validate",
]

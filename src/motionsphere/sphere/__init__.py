"""The Motion-Sphere: bone trajectories, kinematically constrained areas, computed validation, repair.

* :mod:`.trajectory` — :func:`trajectories`, :class:`BoneTrajectory`, :data:`LIMBS`: each bone's
  direction (swing point) and twist over time, in its parent's frame.
* :mod:`.regions` — :class:`Region`, :func:`regions_for`: the KCA (allowed area) of each bone, from
  the same joint-limit objects the editor enforces (or the authors' legacy lunes); KUA = its
  complement.
* :mod:`.grid` — :func:`cell_of`: MGRS-like cell labels (a reconstruction of the authors' lost
  texture).
* :mod:`.validate` — :func:`validate`, :class:`ValidationReport`: violations per bone and frame,
  plus position checks.
* :mod:`.repair` — :func:`repair`, :class:`RepairReport`: the smallest smooth change that brings a
  motion back inside.

Renderers (``render*.py``) draw these values; this package's ``__init__`` does not import them, so
that validation needs no plotting library.
"""

from .grid import cell_bounds, cell_of
from .regions import MODES, Region, regions_for
from .repair import RepairReport, repair
from .trajectory import LIMBS, BoneTrajectory, trajectories
from .validate import CHECKS, THRESHOLDS, BoneReport, ValidationReport, validate

__all__ = [
    "CHECKS",
    "LIMBS",
    "MODES",
    "THRESHOLDS",
    "BoneReport",
    "BoneTrajectory",
    "Region",
    "RepairReport",
    "ValidationReport",
    "cell_bounds",
    "cell_of",
    "regions_for",
    "repair",
    "trajectories",
    "validate",
]

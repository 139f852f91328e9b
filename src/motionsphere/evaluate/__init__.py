"""Evaluation of motions: position-quality metrics (KINEMATICS.md §5).

* :mod:`.metrics` — ground penetration, floating, foot skating, bone-length constancy, jerk: pure
  functions of a Motion (and the humanoid's capsules), returning JSON-ready dicts.
"""

from .metrics import bone_length_variation, floating, foot_skating, ground_penetration, jerk, lowest_points

__all__ = ["bone_length_variation", "floating", "foot_skating", "ground_penetration", "jerk", "lowest_points"]

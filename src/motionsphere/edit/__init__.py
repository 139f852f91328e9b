"""Editing: keyframes and SLERP (operations, displacement layers and the edit session come later)."""

from .keyframes import interpolate_keyframes, motion_from_keyframes

__all__ = ["interpolate_keyframes", "motion_from_keyframes"]

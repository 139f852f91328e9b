"""Kinematics: forward kinematics (and, later, IK, joint limits and retargeting)."""

from .fk import forward_kinematics

__all__ = ["forward_kinematics"]

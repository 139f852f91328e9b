"""Posing: FK on a joint's DoF, IK on a hand or foot, the chest and the pelvis.

:class:`PosePart` is the part of :class:`~.EditorState` behind the Pose tab and the gizmos; each
gesture is one layered operation of the registry over the edit scope (``set_dofs_layer``,
``reach_layer``, ``displace``), previewed while it is dragged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...constraints.props import Sphere
from ...edit.fk import joint_dofs
from ...errors import MotionValueError
from ...motion import Motion
from ...rotations import euler_from_quat, quat_conjugate, quat_multiply

__all__ = ["PosePart", "ReachResult", "effector_of", "heading"]


@dataclass(frozen=True)
class ReachResult:
    """What an IK drag did: ``reached`` and how far the hand or foot stopped from its target [m]."""

    effector: str
    reached: bool
    distance: float
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    why: str = ""  # what stopped it: a prop and segment, a joint's limits, the limb's length


def effector_of(segment: str) -> str | None:
    """The IK handle that moves ``segment``: a hand or foot for the limb's segments, ``"chest"``
    or ``"pelvis"`` for the trunk; ``None`` for a segment no IK handle moves (the head)."""
    side = segment[:2]
    if segment.endswith(("upper_arm", "lower_arm", "hand")) and side in ("r_", "l_"):
        return f"{side}hand"
    if segment.endswith(("upper_leg", "lower_leg", "foot")) and side in ("r_", "l_"):
        return f"{side}foot"
    if segment in ("chest", "pelvis"):
        return segment
    return None


def heading(motion: Motion, frame: int) -> NDArray[np.float64]:
    """The body's forward direction on the ground at ``frame``: the humanoid's front (+X at
    rest) turned by the pelvis, flattened, unit (+X if the pelvis points straight up or down)."""
    from ...rotations import quat_apply

    q = np.asarray(motion.global_rotations[frame, 0], dtype=float)
    f = quat_apply(q, np.array([1.0, 0.0, 0.0]))
    f[2] = 0.0
    n = float(np.linalg.norm(f))
    return f / n if n > 1e-6 else np.array([1.0, 0.0, 0.0])


class PosePart:
    """FK and IK gestures on the current frame, spread over the edit scope."""

    # --- FK -----------------------------------------------------------------------------------------------

    def dof_values(self, joint: str | None = None) -> dict[str, float]:
        """The selected (or given) joint's DoF values at the current frame [deg]."""
        j = joint or self.selected
        v = joint_dofs(self.motion, j, frames=[self.frame], degrees=True, model=self.model)
        return {k: float(a[0]) for k, a in v.items()}

    def dof_limits(self, joint: str | None = None) -> dict[str, tuple[float, float]]:
        """The joint's DoF ranges [deg] (the pelvis: ±180)."""
        spec = self.model.joint(joint or self.selected)
        if spec.free:
            return {"roll": (-180.0, 180.0), "pitch": (-90.0, 90.0), "yaw": (-180.0, 180.0)}
        return {
            d: (float(np.degrees(lo)), float(np.degrees(hi)))
            for d, (lo, hi) in zip(spec.dof, spec.limits, strict=True)
        }

    def set_dofs(self, values_deg: Mapping[str, float], *, joint: str | None = None, preview: bool = False):
        """Set DoF values [deg] of the selected joint at the current frame, spread over the scope.

        The joint limits stop it; ``last_info`` (an ``EditInfo``) tells where. In fixed-foot mode a
        pelvis edit keeps the feet where they were, on every frame of the scope (a ``fixed_feet``
        step).
        """
        j = joint or self.selected
        with self.lock:
            params = {"joint": j, "values": dict(values_deg), "degrees": True, **self.scope_params()}
            return self._run(*self._feet("set_dofs_layer", params, self.model.joint(j).free), preview)

    def rotate_to(self, world_wxyz: ArrayLike, *, joint: str | None = None, preview: bool = False):
        """Turn the joint so that its segment takes the world orientation ``world_wxyz`` (a gizmo),
        as far as its DoF and limits allow."""
        j = joint or self.selected
        with self.lock:
            base = self.session.motion
            idx = base.skeleton.index(j)
            parent = base.skeleton.parents[idx]
            g = np.asarray(world_wxyz, dtype=np.float64)
            if parent >= 0:
                local = quat_multiply(quat_conjugate(base.global_rotations[self.frame, parent]), g)
            else:
                local = g
            spec = self.model.joints[idx]
            if spec.free:
                rpy = np.degrees(euler_from_quat(local[None], "xyz")[0])  # extrinsic, as set_dofs
                values = dict(zip(("roll", "pitch", "yaw"), (float(x) for x in rpy), strict=True))
            else:
                values = dict(zip(spec.dof, (float(x) for x in np.degrees(spec.values(local))), strict=True))
            if not values:
                self.message = f"{j} has no degrees of freedom (locked)"
                return self.motion
            return self.set_dofs(values, joint=j, preview=preview)

    # --- IK -----------------------------------------------------------------------------------------------

    def reach(self, effector: str, target: ArrayLike, *, preview: bool = False) -> ReachResult:
        """Drag a hand or foot to ``target`` [m] at the current frame (two-bone IK), spread over the scope.

        Unreachable targets give the closest valid pose; the result says so. With props and
        ``props_stop``, the limb stops at contact.
        """
        t = np.asarray(target, dtype=np.float64)
        if t.shape != (3,) or not np.isfinite(t).all():
            raise MotionValueError(f"target must be a finite (x, y, z) position [m], got {target!r}")
        with self.lock:
            params: dict[str, Any] = {"effector": effector, "target": t.tolist(), **self.scope_params()}
            blocking = [p for p in self.props if not isinstance(p, Sphere)] if self.props_stop else []
            if blocking:
                params["props"] = [p.to_dict() for p in blocking]
            motion = self._run("reach_layer", params, preview)
            j = motion.skeleton.index(effector)
            dist = float(np.linalg.norm(motion.global_positions[self.frame, j] - t))
            reached = dist < 1e-3
            info = self.last_info
            why = info.why(0) if hasattr(info, "why") and not reached else ""
            self.last_reach = ReachResult(effector, reached, dist, tuple(float(x) for x in t), why)  # type: ignore[arg-type]
            return self.last_reach

    def move_pelvis(
        self, position: ArrayLike, wxyz: ArrayLike | None = None, *, preview: bool = False
    ) -> Motion:
        """Move (and turn) the pelvis at the current frame; fixed-foot mode keeps the feet planted.

        Recorded as one ``displace`` step (the edited pose spread over the scope), in fixed-foot mode
        run by ``fixed_feet``: the feet stay where they were on every frame the pelvis moved.
        """
        p = np.asarray(position, dtype=np.float64)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise MotionValueError(f"pelvis position must be a finite (x, y, z) [m], got {position!r}")
        with self.lock:
            one = self.session.motion[self.frame]
            rot = np.array(one.local_rotations)
            if wxyz is not None:
                q = np.asarray(wxyz, dtype=np.float64)
                rot[0, 0] = q / np.linalg.norm(q)
            edited = one.replace(root_positions=p[None], local_rotations=rot)  # checked as a pose
            params = {
                "rotations": np.asarray(edited.local_rotations[0]).tolist(),
                "root_position": np.asarray(edited.root_positions[0]).tolist(),
                **self.scope_params(),
            }
            return self._run(*self._feet("displace", params, True), preview)

    def _feet(self, op: str, params: dict[str, Any], moves_feet: bool) -> tuple[str, dict[str, Any]]:
        """``(op, params)``, or in fixed-foot mode for an edit that ``moves_feet`` (the pelvis) the
        registry's ``fixed_feet`` step running it: afterwards both feet are pinned where they were."""
        if moves_feet and self.foot_mode == "fixed":
            return "fixed_feet", {"step": {"op": op, "params": params}}
        return op, params

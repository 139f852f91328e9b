"""Motion inside the body's range that the 18-DoF editing model cannot make ("unmodelled DoF"): the
editing limits' own violation of each frame, where the anatomical validation passes it."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..humanoid import Humanoid
from ..kinematics.limits import INSIDE_TOL
from ..kinematics.surface import runs_of
from .regions import cone_inside
from .trajectory import bone_axes
from .validation_report import BoneReport, UnmodelledDoF

__all__ = ["editing_violations", "unmodelled_dof"]


def unmodelled_dof(
    beyond_all: NDArray[np.float64],
    r: NDArray[np.float64],
    model: Humanoid,
    bones: Mapping[str, BoneReport],
    tolerance: float,
    min_run: int,
) -> dict[str, UnmodelledDoF]:
    """Frames inside the anatomical range but outside the editing model's limits, per bone: the
    editing limits' own violation ``beyond_all`` (F, J) [rad] (:func:`editing_violations`) beyond the
    tolerance [rad], in runs of ``min_run``, on frames the bone's report does not flag already;
    ``r`` the joints' local rotations (F, J, 4)."""
    names = model.skeleton.names
    out = {}
    for j in np.flatnonzero((beyond_all > tolerance + INSIDE_TOL).any(axis=0)):
        name = names[j]
        beyond = beyond_all[:, j]
        mask = beyond > tolerance + INSIDE_TOL
        rep = bones[name]
        if rep.frames.size:
            mask[rep.frames] = False
        if rep.twist_frames.size:
            mask[rep.twist_frames] = False
        if rep.jump_frames.size:
            mask[rep.jump_frames] = False
        mask, runs = runs_of(mask, min_run)
        if not runs:
            continue
        frames = np.flatnonzero(mask)
        out[name] = UnmodelledDoF(
            bone=name,
            dof=_dof_used(model, name, r[frames[:: max(1, frames.size // 256)], j]),
            frames=frames,
            runs=runs,
            max_deg=float(np.degrees(beyond[frames].max())),
        )
    return out


def editing_violations(
    r: NDArray[np.float64],
    p: NDArray[np.float64],
    tw: NDArray[np.float64],
    taxis: NDArray[np.float64],
    model: Humanoid,
) -> NDArray[np.float64]:
    """``JointLimits.violations`` (F, J) of the editing limits, the geodesic angle [rad] to the
    nearest rotation the editor allows, computed cheaply where a rotation is plainly inside: locked
    joints in closed form, cones only where the swing leaves its ellipse (screened for all cones at
    once) or the twist its range (from the anatomy's twists ``tw`` about ``taxis``, ± the same axis)."""
    from ..kinematics.limit_modes import resolve_limits

    limits = resolve_limits("humanoid", model)
    names = model.skeleton.names
    out = np.zeros(r.shape[:2])
    _, edit_axis = bone_axes(model)
    sign = np.sign(np.sum(edit_axis * taxis, axis=1))
    cones = [j for j, b in enumerate(names) if limits[b].kind == "cone"]
    if cones:
        inside = cone_inside(p[:, cones], [limits[names[j]] for j in cones])
        lo = np.array([limits[names[j]].twist_range[0] for j in cones])
        hi = np.array([limits[names[j]].twist_range[1] for j in cones])
        t = tw[:, cones] * sign[cones]
        inside &= ((t >= lo) & (t <= hi)) | (np.abs(t) <= INSIDE_TOL)
    locked = [j for j, b in enumerate(names) if limits[b].kind == "locked"]
    if locked:
        q = r[:, locked]
        angle = 2.0 * np.arctan2(np.sqrt(q[..., 1] ** 2 + q[..., 2] ** 2 + q[..., 3] ** 2), np.abs(q[..., 0]))
        out[:, locked] = np.where(angle <= INSIDE_TOL, 0.0, angle)
    for j, b in enumerate(names):
        lim = limits[b]
        if lim.kind in ("free", "locked"):
            continue
        if lim.kind == "cone":
            bad = np.flatnonzero(~inside[:, cones.index(j)])
            if bad.size:
                out[bad, j] = lim.violation(r[bad, j])
        else:
            out[:, j] = lim.violation(r[:, j])
    return out


def _dof_used(model: Humanoid, bone: str, q: NDArray[np.float64]) -> tuple[str, ...]:
    """The anatomical DoF of a joint whose values leave the editing model's ranges (or which the
    editing model lacks) somewhere in rotations ``q`` (N, 4; a sample of the frames is enough)."""
    anatomy, editing = model.anatomical_joint(bone), model.joint(bone)
    values = anatomy.values(q)
    used = []
    for i, dof in enumerate(anatomy.dof):
        lo, hi = editing.limits[editing.dof.index(dof)] if dof in editing.dof else (0.0, 0.0)
        v = values[:, i]
        if ((v < lo - 1e-6) | (v > hi + 1e-6)).any():
            used.append(dof)
    return tuple(used)

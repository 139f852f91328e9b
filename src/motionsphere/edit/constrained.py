"""Constrained editing: the edits of :mod:`motionsphere.edit` that stop where the body would enter a
prop, another segment or the ground ("restricting further movement such that no two body segments
cross over", paper §III.A, Fig. 4).

Each edit is written as a function of a per-frame fraction ``s`` of the edit and handed to the
generic search :func:`motionsphere.constraints.constrained`, which knows contacts only; each also
gives the same edit on stacked (frame, fraction) rows (``edit_rows``), so every stage of the search
is one edit call and one contact call. :func:`reach`, :func:`pin` and :func:`fixed_feet` are the
public ``motionsphere.reach``/``pin``/``fixed_feet``: the IK of :mod:`motionsphere.kinematics.ik`,
under the constraints when given ``props``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constraints.body import Allowance
from ..constraints.contacts import prop_gaps
from ..constraints.plants import blend_motions
from ..constraints.props import Ground
from ..constraints.stops import StopReport, constrained
from ..errors import InvalidJointName, MotionValueError
from ..humanoid import Humanoid, humanoid_of
from ..kinematics import ik
from ..kinematics.limit_modes import Limits, resolve_limits
from ..motion import Motion
from ..rotations import quat_exp, quat_multiply
from .fk import frame_indices, limit_change, rotate_joint
from .layers import Layer, edited_pose

__all__ = [
    "as_props",
    "displace_constrained",
    "fixed_feet",
    "pin",
    "pin_constrained",
    "reach",
    "reach_constrained",
    "rotate_joint_constrained",
]

Array = NDArray[np.float64]


def as_props(props: Any) -> tuple[Any, ...]:
    """``props`` as a tuple (one prop, or its dict, becomes a 1-tuple); validated by constraints/."""
    if props is None:
        return ()
    if hasattr(props, "kind") or isinstance(props, Mapping):
        return (props,)
    try:
        return tuple(props)
    except TypeError:
        raise MotionValueError(f"props must be a sequence of props, got {type(props).__name__}") from None


def reach(
    motion: Motion,
    effector: str,
    targets: ArrayLike,
    *,
    props: Iterable[Any] = (),
    **options: Any,
) -> tuple[Motion, NDArray[np.bool_]]:
    """:func:`motionsphere.kinematics.ik.reach`, under the constraints when given ``props``.

    props : iterable of Sphere, Bar, Box, Ground, optional
        External props (``motionsphere.constraints``). When given, the reach runs under the
        constraints (:func:`reach_constrained`): the effector travels the straight line toward its
        target and stops where a segment first touches a prop, another segment (beyond the
        allowance matrix) or the ground. A reach into a target sphere ends with the hand on the
        sphere's surface; ``reached`` is then "unhindered, or stopped in contact with a prop that
        contains the target".

    Every other parameter, and what it returns, as in :func:`motionsphere.kinematics.ik.reach`.
    """
    props = as_props(props)
    if not props:
        return ik.reach(motion, effector, targets, **options)
    out, hit, _ = reach_constrained(motion, effector, targets, props=props, **options)
    return out, hit


def pin(
    edited: Motion,
    reference: Motion | None,
    effectors: Sequence[str] = ("r_foot", "l_foot"),
    *,
    props: Iterable[Any] = (),
    **options: Any,
) -> tuple[Motion, NDArray[np.bool_]]:
    """:func:`motionsphere.kinematics.ik.pin`, under the constraints when given ``props``.

    props : iterable of Sphere, Bar, Box, Ground, optional
        When given, the pin runs under the constraints (:func:`pin_constrained`, needs
        ``reference``): the change from ``reference`` to ``edited`` is applied only as far as no foot
        goes below the ground, no segment enters a prop and no two segments cross — a pelvis drop
        in fixed-foot mode stops where a foot would be pushed under the ground.

    Every other parameter, and what it returns, as in :func:`motionsphere.kinematics.ik.pin`.
    """
    props = as_props(props)
    if not props:
        return ik.pin(edited, reference, effectors, **options)
    out, hit, _ = pin_constrained(edited, reference, effectors, props=props, **options)
    return out, hit


def fixed_feet(edited: Motion, reference: Motion, **options: Any) -> tuple[Motion, NDArray[np.bool_]]:
    """Fixed-foot mode: :func:`pin` both feet of ``edited`` where they are in ``reference``.

    Pass ``props=[Ground()]`` (``motionsphere.constraints.Ground``) to keep the feet on the ground:
    the change from ``reference`` to ``edited`` (a pelvis drop...) then stops where a foot would be
    pushed below it. Returns the motion and ``reached`` of shape (n, 2) (columns ``r_foot``,
    ``l_foot``).
    """
    return pin(edited, reference, ("r_foot", "l_foot"), **options)


def rotate_joint_constrained(
    motion: Motion,
    joint: str | int,
    dof: str,
    angle: ArrayLike,
    *,
    frames: Any = None,
    limits: Limits = "humanoid",
    degrees: bool = False,
    model: Humanoid | None = None,
    props: Iterable[Any] = (),
    self_collision: bool = True,
    ground: bool = True,
    tol: float = 1e-4,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
) -> tuple[Motion, StopReport]:
    """:func:`motionsphere.edit.rotate_joint` under the constraints: the turn stops at contact.

    The edit at fraction ``s`` turns the joint by ``s · angle`` (per frame). Parameters as in
    ``rotate_joint`` and :func:`constrained`.
    """
    idx = frame_indices(motion, frames)
    try:
        a = np.broadcast_to(np.asarray(angle, dtype=np.float64), (len(idx),))
    except (TypeError, ValueError):
        raise MotionValueError(
            f"angle must be a number or one per selected frame ({len(idx)}), got {angle!r}"
        ) from None

    def edit(m: Motion, s: Array) -> Motion:
        return rotate_joint(
            m, joint, dof, s[idx] * a, frames=idx, limits=limits, degrees=degrees, model=model
        )

    def on_rows(part: Motion, r: NDArray[np.int64], k: NDArray[np.int64], s: Array) -> Motion:
        return rotate_joint(part, joint, dof, s * a[k], frames=r, limits=limits, degrees=degrees, model=model)

    rows = _on_selected_rows(motion, idx, on_rows)
    kw = {"self_collision": self_collision, "ground": ground, "tol": tol, "allowance": allowance}
    return constrained(edit, motion, props=props, model=model, edit_rows=rows, **kw)


#: ``on_rows(part, r, k, s)``: the edit on the rows ``r`` (n,) of ``part`` that are selected frames,
#: ``k`` (n,) their places in the selection and ``s`` (n,) their fractions; it returns ``part`` edited.
_OnRows = Callable[[Motion, NDArray[np.int64], NDArray[np.int64], Array], Motion]


def _on_selected_rows(
    motion: Motion, idx: NDArray[np.int64], on_rows: _OnRows
) -> Callable[[NDArray[np.int64], Array], Motion]:
    """An edit on stacked rows (``edit_rows`` of :func:`constrained`): the rows ``motion[frames]``,
    edited by ``on_rows`` where their frame is among the selected ``idx``, as they are elsewhere."""
    pos = np.full(motion.num_frames, -1, dtype=np.int64)  # each frame's place in idx, -1 if not in it
    pos[idx] = np.arange(len(idx))

    def rows(frames: NDArray[np.int64], s: Array) -> Motion:
        part, k = motion[frames], pos[frames]
        r = np.flatnonzero(k >= 0)
        return on_rows(part, r, k[r], s[r]) if r.size else part

    return rows


def _inside(prop: Any, points: Array) -> NDArray[np.bool_]:
    """Points (n, 3) inside or on a (non-ground) prop: the reach's target props."""
    gap = prop_gaps(prop, points[:, None], points[:, None], np.zeros(1))
    return gap[:, 0] <= 0.0


def reach_constrained(
    motion: Motion,
    effector: str,
    targets: ArrayLike,
    *,
    frames: Any = None,
    props: Iterable[Any] = (),
    model: Humanoid | None = None,
    self_collision: bool = True,
    ground: bool = True,
    stop_tol: float = 1e-4,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
    contact_tol: float = 0.005,
    **options: Any,
) -> tuple[Motion, NDArray[np.bool_], StopReport]:
    """:func:`motionsphere.reach` under the constraints: the effector's path stops at contact.

    The edit at fraction ``s`` reaches toward ``lerp(current, target, s)`` (per frame), so the hand
    or foot travels the straight line to its target and stops where a segment first touches a prop,
    another segment or the ground.

    Parameters
    ----------
    motion, effector, targets, frames, model
        As in :func:`motionsphere.reach`.
    props, self_collision, ground, allowance, contact_tol
        As in :func:`constrained`.
    stop_tol : float
        Precision of the stop as a fraction of the edit (``tol`` of :func:`constrained`).
    **options
        Passed to :func:`motionsphere.reach` (``pole``, ``limits``, ``weight``, ``tol`` [m]...).

    Returns
    -------
    motion : Motion
    reached : ndarray of bool, shape (n,)
        Per selected frame: the IK reached the target unhindered, or the edit stopped *in contact
        with a target prop* — a prop that contains the target point (a reach into a sphere ends on
        its surface: reached means "in contact"). A stop on any other prop (a bar in the way), on
        the body or on the ground is not reached.
    report : StopReport
        The stops and the contacts of the result.
    """
    ik.check_humanoid(motion)
    if effector not in ik.EFFECTORS:
        raise InvalidJointName(str(effector), tuple(ik.EFFECTORS), "effector")
    idx = ik.selected_frames(frames, motion.num_frames)
    tgt = np.broadcast_to(ik.as_points(targets, len(idx), "targets"), (len(idx), 3))
    end = motion.skeleton.index(ik.EFFECTORS[effector][2])
    cur = motion.global_positions[idx, end]
    options.pop("props", None)

    def targets_at(s: Array) -> Array:
        return cur + s[idx, None] * (tgt - cur)

    solved: list[tuple[Array, NDArray[np.bool_]]] = []  # (fractions, reached) of whole-motion edits

    def edit(m: Motion, s: Array) -> Motion:
        out, hit = ik.reach(m, effector, targets_at(s), frames=idx, model=model, **options)
        if m is motion:
            solved.append((s.copy(), hit))
        return out

    pole = options.get("pole")
    poles = None if pole is None else np.broadcast_to(ik.as_points(pole, len(idx), "pole"), (len(idx), 3))

    full = np.zeros(len(idx), dtype=bool)  # the reached flags of the full edit (s = 1), per selected frame
    full_known = np.zeros(len(idx), dtype=bool)

    def on_rows(part: Motion, r: NDArray[np.int64], k: NDArray[np.int64], s: Array) -> Motion:
        opts = options if poles is None else {**options, "pole": poles[k]}
        goal = cur[k] + s[:, None] * (tgt[k] - cur[k])
        out, hit = ik.reach(part, effector, goal, frames=r, model=model, **opts)
        one = s == 1.0
        full[k[one]], full_known[k[one]] = hit[one], True
        return out

    out, rep = constrained(
        edit,
        motion,
        props=props,
        model=model,
        self_collision=self_collision,
        ground=ground,
        tol=stop_tol,
        allowance=allowance,
        contact_tol=contact_tol,
        edit_rows=_on_selected_rows(motion, idx, on_rows),
    )
    reached = next((hit for s, hit in solved if np.array_equal(s, rep.fraction)), None)
    if reached is None and full_known[~rep.stopped[idx]].all():
        reached = full  # where it did not stop, the edit is the full one; elsewhere in_contact decides
    if reached is None:
        _, reached = ik.reach(motion, effector, targets_at(rep.fraction), frames=idx, model=model, **options)
    w = float(options.get("weight", 1.0))
    goal = cur + w * (tgt - cur)
    in_contact = np.zeros(len(idx), dtype=bool)
    if rep.stopped[idx].any():
        for p in rep.contacts.props:
            if not isinstance(p, Ground):
                in_contact |= _inside(p, goal) & rep.contacts.touching[p.id][idx]
    return out, np.where(rep.stopped[idx], in_contact, reached), rep


def displace_constrained(
    motion: Motion,
    frame: int,
    edited: Any,
    *,
    root_position: ArrayLike | None = None,
    scope: str = "frame",
    keys: Iterable[int] | None = None,
    window: tuple[int, int] | None = None,
    falloff: str = "smooth",
    root: bool = True,
    joints: Iterable[str | int] | None = None,
    limits: Limits = None,
    model: Humanoid | None = None,
    props: Iterable[Any] = (),
    self_collision: bool = True,
    ground: bool = True,
    tol: float = 1e-4,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
    keep_frame: bool = False,
) -> tuple[Motion, StopReport]:
    """:func:`motionsphere.displace` under the constraints.

    The displacement layer's weight at each frame is multiplied by that frame's fraction ``s``:
    every frame of the window keeps as much of the change as the constraints admit. As in
    :func:`motionsphere.displace`, only the joints the edit is about (``joints``, default those
    ``edited`` changes) change, and ``limits`` keep their change within the limits
    (:func:`motionsphere.edit.fk.limit_change`): at ``s = 0`` the motion is the input, bit for bit.

    ``keep_frame``: ``edited`` is already admissible at ``frame`` (a constrained edit made it, e.g.
    a reach stopped on its way by a prop), so that frame takes it exactly and only the other frames
    of the window are searched; the layer's own path to it is not checked there.
    """
    layer = Layer.from_edit(
        motion,
        frame,
        edited,
        root_position=root_position,
        scope=scope,
        keys=keys,
        window=window,
        falloff=falloff,
        root=root,
        joints=joints,
    )
    idx, w = layer.weights(motion.num_frames)
    joints = np.flatnonzero(np.any(layer.rotation_deltas != 0.0, axis=1))
    hm = humanoid_of(motion, model)
    resolved = resolve_limits(limits, hm)
    if keep_frame:
        q_kept, p_kept = edited_pose(motion, layer.frame, edited, root_position)
        q_kept = q_kept[joints]
        if not root:
            p_kept = motion.root_positions[layer.frame]

    def layered(m: Motion, rows: NDArray[np.int64], frames: NDArray[np.int64], ws: Array) -> Motion:
        """``m`` with the layer at weights ``ws`` (r,) added on its rows ``rows`` (r,), which are the
        motion's frames ``frames`` (r,)."""
        keep = ws != 0.0  # frames at weight 0 stay bit for bit
        rows, frames, ws = rows[keep], frames[keep], ws[keep]
        if not rows.size:
            return m
        rot = np.array(m.local_rotations)
        old = rot[rows][:, joints]
        new = quat_multiply(old, quat_exp(ws[:, None, None] * layer.rotation_deltas[joints][None]))
        for k, j in enumerate(joints):
            new[:, k] = limit_change(resolved, hm.joints[j], old[:, k], new[:, k])
        pos = np.array(m.root_positions)
        pos[rows] += ws[:, None] * layer.root_delta
        if keep_frame:
            at_frame = frames == layer.frame
            new[at_frame] = q_kept
            pos[rows[at_frame]] = p_kept
        rot[rows[:, None], joints[None, :]] = new
        return m.replace(local_rotations=rot, root_positions=pos)

    def edit(m: Motion, s: Array) -> Motion:
        return layered(m, idx, idx, w * s[idx])

    def on_rows(part: Motion, r: NDArray[np.int64], k: NDArray[np.int64], s: Array) -> Motion:
        return layered(part, r, idx[k], w[k] * s)

    rows = _on_selected_rows(motion, idx, on_rows)
    kw = {"self_collision": self_collision, "ground": ground, "tol": tol, "allowance": allowance}
    return constrained(edit, motion, props=props, model=model, edit_rows=rows, **kw)


def pin_constrained(
    edited: Motion,
    reference: Motion,
    effectors: Any = ("r_foot", "l_foot"),
    *,
    props: Iterable[Any] = (),
    model: Humanoid | None = None,
    self_collision: bool = True,
    ground: bool = True,
    stop_tol: float = 1e-4,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
    contact_tol: float = 0.005,
    **options: Any,
) -> tuple[Motion, NDArray[np.bool_], StopReport]:
    """:func:`motionsphere.pin` (fixed-foot mode) under the constraints.

    The edit at fraction ``s`` is ``pin(blend(reference, edited, s), reference)``: the change from
    ``reference`` to ``edited`` (a pelvis drop, a chest bend) is applied by the fraction ``s`` (SLERP
    of the local rotations, lerp of the root), then the effectors are pinned. So a pelvis drop in
    fixed-foot mode stops where a foot would go below the ground (or a segment would penetrate).

    ``stop_tol`` is the precision of the stop (a fraction of the edit); ``**options`` go to
    :func:`motionsphere.pin` (``frames``, ``positions``, ``limits``, ``tol`` [m]...); the rest are as
    in :func:`constrained`. Returns ``(motion, reached (n, len(effectors)), StopReport)``.
    """
    if not isinstance(reference, Motion):
        raise MotionValueError("pin with props needs the reference motion (the pose before the edit)")
    if not isinstance(edited, Motion) or edited.num_frames != reference.num_frames:
        raise MotionValueError("pin needs the edited motion and the reference with the same frames")
    options.pop("props", None)

    def pinned(s: Array) -> tuple[Motion, NDArray[np.bool_]]:
        return ik.pin(blend_motions(reference, edited, s), reference, effectors, model=model, **options)

    out, rep = constrained(
        lambda m, s: pinned(s)[0],
        reference,
        props=props,
        model=model,
        self_collision=self_collision,
        ground=ground,
        tol=stop_tol,
        allowance=allowance,
        contact_tol=contact_tol,
    )
    return out, pinned(rep.fraction)[1], rep

"""Constraint-aware edits: an edit that would make segments cross, enter a prop or go under the ground
stops at the last admissible amount ("restricting further movement such that no two body segments
cross over", paper §III.A, Fig. 4).

An edit is a function ``edit_fn(motion, s) -> Motion`` of a per-frame fraction ``s`` (an (F,)
array in [0, 1]): ``s = 0`` is the motion before the edit, ``s = 1`` the full edit, and frame ``f`` of
the result is the edit at fraction ``s[f]`` (rotate a joint by ``s·angle``, reach toward
``lerp(current, target, s)``, add ``s`` times a displacement layer...). :func:`constrained` searches
``s`` per frame, all frames at once:

1. *sweep*: ``s`` is sampled on a uniform grid fine enough that no capsule point moves further
   between two samples than the thinnest checked contact (so nothing can tunnel through a bar or a
   limb between samples; the grid is sized from a pilot sweep of the capsule ends, at most
   ``max_samples`` steps); the first violating sample of each frame brackets its stop;
2. *bisection* of each bracket, vectorised over frames, to ``tol`` in ``s``.

A constraint is *violated* when a penetration gets deeper than it was at ``s = 0`` (so motions that
already penetrate — real mocap does, see :func:`~.contacts.check_contacts` — can still be edited, but
never made worse): self-penetration beyond the :class:`~.body.Allowance`, a segment inside a prop,
a segment below the ground.

Each edit returns the motion at the admissible fractions and a :class:`StopReport` naming, per
stopped frame, the constraint that stopped it, with the contacts of the result.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidJointName, MotionValueError
from ..humanoid import Humanoid
from ..motion import Motion
from .body import Allowance
from .contacts import CollisionScene, ContactReport, check_contacts, frame_runs, prop_gaps
from .props import Ground

__all__ = [
    "StopReport",
    "constrained",
    "displace_constrained",
    "reach_constrained",
    "rotate_joint_constrained",
]

Array = NDArray[np.float64]
EditFn = Callable[[Motion, Array], Motion]

_DEPTH_SLACK = 1e-9  # [m] a penetration may deepen by rounding without counting as a violation
_PILOT = 8  # samples of the pilot sweep


@dataclass(frozen=True, eq=False)
class StopReport:
    """Where a constrained edit stopped.

    Attributes
    ----------
    fraction : ndarray, shape (F,)
        The admissible fraction of the edit applied at each frame (1 = the full edit).
    stopped : ndarray of bool, shape (F,)
        Frames where a constraint cut the edit short.
    reasons : tuple of (str or None), length F
        The constraint that stopped each frame: ``"self-collision a × b"``, ``"prop 'id' × segment"``
        or ``"ground × segment"``; None where the edit went through.
    contacts : ContactReport
        Contacts of the resulting motion (``contacts.touching[prop_id]`` colours the props).
    samples : int
        Sweep samples used (see the module docstring).
    """

    fraction: Array
    stopped: NDArray[np.bool_]
    reasons: tuple[str | None, ...]
    contacts: ContactReport
    samples: int = 0

    @property
    def stopped_frames(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.stopped)

    @property
    def any_stopped(self) -> bool:
        return bool(self.stopped.any())

    def _by_reason(self) -> dict[str, list[int]]:
        by: dict[str, list[int]] = {}
        for f in self.stopped_frames:
            by.setdefault(str(self.reasons[f]), []).append(int(f))
        return by

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: stopped frame ranges grouped by constraint, and the contacts summary."""
        by = self._by_reason()
        return {
            "frames": len(self.fraction),
            "stopped": [
                {
                    "constraint": k,
                    "frames": frame_runs(np.isin(np.arange(len(self.fraction)), v)),
                    "min_fraction": float(self.fraction[v].min()),
                }
                for k, v in by.items()
            ],
            "fraction_min": float(self.fraction.min()),
            "contacts": self.contacts.to_dict(),
        }

    def __str__(self) -> str:
        n = len(self.fraction)
        if not self.any_stopped:
            return f"edit applied in full on all {n} frame(s); no constraint stopped it"
        lines = [f"edit stopped on {int(self.stopped.sum())} of {n} frame(s):"]
        for k, v in self._by_reason().items():
            lines.append(
                f"  {k}: {len(v)} frame(s) from {v[0]}, at {100 * self.fraction[v].min():.1f}%"
                f"–{100 * self.fraction[v].max():.1f}% of the edit"
            )
        return "\n".join(lines)


class _Constraints:
    """The columns of constraint depths of a scene: self pairs, props × segments, ground × segments."""

    def __init__(self, scene: CollisionScene, self_collision: bool, ground: bool) -> None:
        self.scene = scene
        self.self_collision = self_collision and scene.allowance.checked[0].size > 0
        self.props = tuple(p for p in scene.props if not isinstance(p, Ground))
        self.ground = ground or any(isinstance(p, Ground) for p in scene.props)
        segs = scene.body.segments
        labels: list[str] = []
        if self.self_collision:
            labels += [f"self-collision {a} × {b}" for a, b in scene.pair_names]
        for p in self.props:
            labels += [f"prop {p.id!r} × {s}" for s in segs]
        if self.ground:
            labels += [f"ground × {s}" for s in segs]
        self.labels = tuple(labels)
        body = scene.body
        thick = [float(body.radius.min())]
        if self.self_collision:
            ia, ib = scene.allowance.checked
            thick.append(float((body.radius[ia] + body.radius[ib] - scene.allowance.matrix[ia, ib]).min()))
        self.step = max(min(thick), 0.005)  # [m] the largest capsule step that cannot tunnel

    def depths(self, motion: Motion) -> Array:
        """Penetration depths (F, K) [m] of every constraint column (negative = clear)."""
        m = self.scene.measure(motion, self_collision=self.self_collision)
        cols = []
        if self.self_collision:
            ia, ib = self.scene.allowance.checked
            cols.append(-m["self"] - self.scene.allowance.matrix[ia, ib])
        cols += [-m["props"][p.id] for p in self.props]
        if self.ground:
            cols.append(-m["ground"])
        return np.concatenate(cols, axis=1) if cols else np.zeros((motion.num_frames, 0))

    def ends(self, motion: Motion) -> Array:
        return np.concatenate(self.scene.body.capsules(motion), axis=1)  # (F, 2S, 3)


def _call(edit_fn: EditFn, motion: Motion, s: Array) -> Motion:
    out = edit_fn(motion, s)
    if isinstance(out, tuple) and out:
        out = out[0]
    if not isinstance(out, Motion) or out.num_frames != motion.num_frames:
        raise MotionValueError(
            "edit_fn(motion, s) must return a Motion with as many frames as the input "
            f"({motion.num_frames}), got {type(out).__name__}"
        )
    if not out.skeleton.same_hierarchy(motion.skeleton):
        raise MotionValueError("edit_fn(motion, s) returned a motion on another skeleton")
    return out


def _changed(a: Motion, b: Motion) -> NDArray[np.bool_]:
    ch = np.any(a.local_rotations != b.local_rotations, axis=(1, 2))
    ch |= np.any(a.root_positions != b.root_positions, axis=1)
    if a.joint_translations is not None or b.joint_translations is not None:
        ch |= np.any(a.local_translations != b.local_translations, axis=(1, 2))
    return ch


def constrained(
    edit_fn: EditFn,
    motion: Motion,
    *,
    props: Iterable[Any] = (),
    model: Humanoid | None = None,
    self_collision: bool = True,
    ground: bool = True,
    tol: float = 1e-4,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
    contact_tol: float = 0.005,
    max_samples: int = 256,
) -> tuple[Motion, StopReport]:
    """Apply ``edit_fn`` as far as the constraints admit, frame by frame.

    Parameters
    ----------
    edit_fn : callable ``(motion, s) -> Motion``
        The edit at per-frame fractions ``s`` (ndarray (F,) in [0, 1]); frame ``f`` of its result is
        the edit at ``s[f]``. It may return a tuple whose first item is the Motion.
    motion : Motion
        On the humanoid.
    props : iterable of props
        Spheres, bars, boxes (and a Ground) the body may not enter.
    model : Humanoid, optional
        Capsules (default: the humanoid in the motion's metadata).
    self_collision : bool
        Stop where segments would penetrate each other beyond the allowance matrix.
    ground : bool
        Stop where a segment would go below the ground (the Ground prop, else ``z = 0``); always on
        when a Ground is among ``props``.
    tol : float
        Precision of the stop in ``s`` (fraction of the edit).
    allowance : Allowance or mapping, optional
        See :func:`~.contacts.check_contacts`.
    contact_tol : float
        For the contacts of the result [m].
    max_samples : int
        Upper bound of the sweep's grid (see the module docstring).

    Returns
    -------
    motion : Motion
        ``edit_fn(motion, fraction)``.
    report : StopReport
    """
    if not isinstance(tol, float | int) or not 0.0 < tol < 1.0:
        raise MotionValueError(f"tol is a fraction of the edit in (0, 1), got {tol!r}")
    if not isinstance(max_samples, int) or max_samples < 1:
        raise MotionValueError(f"max_samples must be an int >= 1, got {max_samples!r}")
    if not callable(edit_fn):
        raise MotionValueError(
            f"edit_fn must be callable (motion, s) -> Motion, got {type(edit_fn).__name__}"
        )
    scene = CollisionScene.build(motion, props, model=model, allowance=allowance)
    cons = _Constraints(scene, bool(self_collision), bool(ground))
    n = motion.num_frames
    m0 = _call(edit_fn, motion, np.zeros(n))
    m1 = _call(edit_fn, motion, np.ones(n))
    sub = np.flatnonzero(_changed(m0, m1))
    frac = np.ones(n)
    reasons: list[str | None] = [None] * n
    samples = 0
    if sub.size and cons.labels:
        base = np.maximum(cons.depths(m0[sub]), 0.0) + _DEPTH_SLACK
        # pilot: how far the capsule ends travel, to size the sweep's grid (its motions are reused)
        pilot = {k / _PILOT: _call(edit_fn, motion, np.full(n, k / _PILOT)) for k in range(1, _PILOT)}
        pilot[1.0] = m1
        ends = np.stack([cons.ends(m[sub]) for m in (m0, *(pilot[k / _PILOT] for k in range(1, _PILOT + 1)))])
        path = np.linalg.norm(np.diff(ends, axis=0), axis=-1).max(axis=2).sum(axis=0)  # (n,) [m]

        def at(s_val: float) -> Motion:
            return pilot[s_val] if s_val in pilot else _call(edit_fn, motion, np.full(n, s_val))

        samples = int(min(max_samples, max(_PILOT, _PILOT * np.ceil(path.max() / cons.step / _PILOT))))
        lo = np.zeros(sub.size)
        hi = np.ones(sub.size)
        label = np.full(sub.size, -1)
        pending = np.ones(sub.size, dtype=bool)
        for k in range(1, samples + 1):
            rows = np.flatnonzero(pending)
            if not rows.size:
                break
            depth = cons.depths(at(k / samples)[sub[rows]]) - base[rows]
            bad = (depth > 0).any(axis=1)
            hit = rows[bad]
            hi[hit] = k / samples
            lo[hit] = (k - 1) / samples
            label[hit] = np.argmax(depth[bad], axis=1)
            pending[hit] = False
        pilot.clear()
        active = np.flatnonzero(~pending)
        iters = int(np.ceil(np.log2(1.0 / (samples * tol)))) if samples * tol < 1 else 0
        for _ in range(iters):
            if not active.size:
                break
            mid = 0.5 * (lo[active] + hi[active])
            s = np.ones(n)
            s[sub[active]] = mid
            depth = cons.depths(_call(edit_fn, motion, s)[sub[active]]) - base[active]
            bad = (depth > 0).any(axis=1)
            hi[active[bad]] = mid[bad]
            label[active[bad]] = np.argmax(depth[bad], axis=1)
            lo[active[~bad]] = mid[~bad]
        frac[sub] = np.where(pending, 1.0, lo)
        for r in active:
            reasons[sub[r]] = cons.labels[label[r]]
    result = m1 if np.all(frac == 1.0) else _call(edit_fn, motion, frac)
    contacts = check_contacts(
        result, scene.props, model=model, contact_tol=contact_tol, allowance=scene.allowance
    )
    return result, StopReport(frac, frac < 1.0, tuple(reasons), contacts, samples)


def rotate_joint_constrained(
    motion: Motion,
    joint: str | int,
    dof: str,
    angle: ArrayLike,
    *,
    frames: Any = None,
    limits: Any = "humanoid",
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
    from ..edit.fk import frame_indices, rotate_joint  # edit/ sits above constraints/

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

    kw = {"self_collision": self_collision, "ground": ground, "tol": tol, "allowance": allowance}
    return constrained(edit, motion, props=props, model=model, **kw)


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
    from ..kinematics import ik

    ik._check_humanoid(motion)
    if effector not in ik.EFFECTORS:
        raise InvalidJointName(str(effector), tuple(ik.EFFECTORS), "effector")
    idx = ik._frame_indices(frames, motion.num_frames)
    tgt = np.broadcast_to(ik._as_points(targets, len(idx), "targets"), (len(idx), 3))
    end = motion.skeleton.index(ik.EFFECTORS[effector][2])
    cur = motion.global_positions[idx, end]
    options.pop("props", None)

    def targets_at(s: Array) -> Array:
        return cur + s[idx, None] * (tgt - cur)

    def edit(m: Motion, s: Array) -> Motion:
        return ik.reach(m, effector, targets_at(s), frames=idx, model=model, **options)[0]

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
    )
    _, reached = ik.reach(motion, effector, targets_at(rep.fraction), frames=idx, model=model, **options)
    w = float(options.get("weight", 1.0))
    goal = cur + w * (tgt - cur)
    in_contact = np.zeros(len(idx), dtype=bool)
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
    limits: Any = None,
    model: Humanoid | None = None,
    props: Iterable[Any] = (),
    self_collision: bool = True,
    ground: bool = True,
    tol: float = 1e-4,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
) -> tuple[Motion, StopReport]:
    """:func:`motionsphere.displace` under the constraints.

    The displacement layer's weight at each frame is multiplied by that frame's fraction ``s``:
    every frame of the window keeps as much of the change as the constraints admit.
    """
    from ..edit.fk import humanoid_of, project_joint, resolve_limits
    from ..edit.layers import Layer
    from ..rotations import quat_exp, quat_multiply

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
    )
    idx, w = layer.weights(motion.num_frames)
    joints = np.flatnonzero(np.any(layer.rotation_deltas != 0.0, axis=1))
    hm = humanoid_of(motion, model)
    resolved = resolve_limits(limits, hm)

    def edit(m: Motion, s: Array) -> Motion:
        ws = w * s[idx]
        rot = np.array(m.local_rotations)
        new = quat_multiply(
            rot[idx][:, joints], quat_exp(ws[:, None, None] * layer.rotation_deltas[joints][None])
        )
        for k, j in enumerate(joints):
            new[:, k] = project_joint(resolved, hm.joints[j], new[:, k])
        rot[idx[:, None], joints[None, :]] = new
        pos = np.array(m.root_positions)
        pos[idx] += ws[:, None] * layer.root_delta
        return m.replace(local_rotations=rot, root_positions=pos)

    kw = {"self_collision": self_collision, "ground": ground, "tol": tol, "allowance": allowance}
    return constrained(edit, motion, props=props, model=model, **kw)

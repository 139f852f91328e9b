"""Analytical two-bone inverse kinematics on the humanoid, vectorised over frames.

Two layers (KINEMATICS.md §1.2):

* :func:`solve_two_bone` is a pure kernel on positions: root ``A``, mid joint ``B`` and tip ``C``
  of a two-bone chain, a target and a pole (hint) point per row. It returns the new mid and tip
  positions and whether each target was reached. No skeleton, no rotations.
* :func:`reach`, :func:`pin` and :func:`fixed_feet` drive the humanoid's hands and feet. They use
  the **hinge form**: the elbow/knee local rotation is a pure turn about the rig's flexion axis
  (``model.joint("r_lower_arm").axes[0]``) by the angle the law of cosines gives, clamped to the
  joint's range, so the limb can never bend sideways or backwards and stays well defined when
  straight. The upper segment is then turned to put the tip on the target with the elbow/knee
  toward the pole, and the shoulder/hip rotation is kept inside its joint limits by sweeping the
  swivel angle about the shoulder→target axis (Tolani, Goswami & Badler 2000).

Effectors are the *joints* at the distal end of each chain, i.e. the wrist (``r_hand``,
``l_hand``) and the ankle (``r_foot``, ``l_foot``); a target is where that joint goes [m].

Every function works on all selected frames at once (numpy over frames, one target per frame);
none loops over frames in Python.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._cache import Memo
from ..errors import InvalidJointName, MotionValueError, SkeletonMismatch
from ..humanoid import SEGMENTS, Humanoid, humanoid_of
from ..motion import Motion
from ..skeleton import Skeleton
from .limb import _Chain, _LimbSolution, _solve_limb
from .limit_modes import DofBox, Limits, resolve_limits
from .limits import JointLimits
from .two_bone import DEFAULT_SOFT, _soft_ratio, as_points, solve_two_bone

__all__ = ["EFFECTORS", "DEFAULT_SOFT", "as_points", "fixed_feet", "pin", "reach", "solve_two_bone"]

Array = NDArray[np.float64]


#: Effector -> (upper segment, lower segment, end segment): the joints at the shoulder/hip, the
#: elbow/knee and the wrist/ankle.
EFFECTORS: Mapping[str, tuple[str, str, str]] = {
    "r_hand": ("r_upper_arm", "r_lower_arm", "r_hand"),
    "l_hand": ("l_upper_arm", "l_lower_arm", "l_hand"),
    "r_foot": ("r_upper_leg", "r_lower_leg", "r_foot"),
    "l_foot": ("l_upper_leg", "l_lower_leg", "l_foot"),
}

#: Body-frame bend conventions, in the frame of the chain's parent segment (chest for arms,
#: pelvis for legs): elbows backward and down, knees forward (a little up, so that a leg reaching
#: straight forward still gets a defined bend).
_BODY_BEND = {
    "arm": np.array([-1.0, 0.0, -1.0]) / np.sqrt(2.0),
    "leg": np.array([1.0, 0.0, 0.25]) / np.hypot(1.0, 0.25),
}


# --- the humanoid chain (hinge form) ----------------------------------------------------------------


def _expected_parents() -> dict[str, str | None]:
    parents: dict[str, str | None] = {"pelvis": None, "chest": "pelvis"}
    for effector, (upper, mid, end) in EFFECTORS.items():
        parents[upper] = "chest" if "hand" in effector else "pelvis"
        parents[mid] = upper
        parents[end] = mid
    return parents


_HUMANOID_PARENTS = _expected_parents()
#: Skeleton hierarchies (names, parents) that passed :func:`check_humanoid`.
_PASSED: Memo[bool] = Memo(16)


def check_humanoid(motion: Motion) -> None:
    """MotionValueError unless ``motion`` is on the humanoid's segments and hierarchy."""
    if not isinstance(motion, Motion):
        raise MotionValueError(f"expected a Motion, got {type(motion).__name__}")
    sk = motion.skeleton
    _PASSED.get((sk.names, tuple(sk.parents.tolist())), lambda: _check_hierarchy(sk))


def _check_hierarchy(sk: Skeleton) -> bool:
    """True when ``sk`` has the humanoid's segments and hierarchy (which depends on the names and
    parents only), else MotionValueError."""
    problems = [f"{n!r}" for n in SEGMENTS if n not in sk]
    problems += [
        f"{n!r} (parent {sk.parent_of(n)!r}, not {_HUMANOID_PARENTS[n]!r})"
        for n in SEGMENTS
        if n in sk and sk.parent_of(n) != _HUMANOID_PARENTS[n]
    ]
    if not problems:
        return True
    raise MotionValueError(
        f"IK needs a motion on the humanoid skeleton ({', '.join(SEGMENTS)}); this one lacks or "
        f"misplaces {', '.join(problems[:4])}{' ...' if len(problems) > 4 else ''}. "
        "Call motionsphere.to_humanoid(motion) first."
    )


def _ik_limits(limits: Limits, model: Humanoid) -> JointLimits | None:
    """The JointLimits a ``limits=`` argument names for IK (see :mod:`.limit_modes`; None: none)."""
    resolved = resolve_limits(limits, model)
    if isinstance(resolved, DofBox):
        raise MotionValueError("IK takes limits 'humanoid', a JointLimits or None (not 'dof')")
    return resolved


def _chain(motion: Motion, model: Humanoid, effector: str) -> _Chain:
    if effector not in EFFECTORS:
        raise InvalidJointName(str(effector), tuple(EFFECTORS), "effector")
    upper, mid, end = EFFECTORS[effector]
    sk = motion.skeleton
    spec = model.joint(mid)
    if spec.kind != "hinge":
        raise MotionValueError(
            f"two-bone IK needs a 1-DoF hinge at {mid!r}; the model gives it DoF {spec.dof} "
            "(change its [joints] section in the humanoid config)"
        )
    lo, hi = (float(x) for x in spec.limits[0])
    return _Chain(
        effector,
        sk.index(upper),
        sk.index(mid),
        sk.index(end),
        np.asarray(spec.axes[0], dtype=np.float64),
        lo,
        hi,
        _BODY_BEND["arm" if "hand" in effector else "leg"],
    )


def selected_frames(frames: Any, num_frames: int) -> NDArray[np.int64]:
    """Selected frames as unique indices (n,), in the order given; MotionValueError when invalid."""
    if frames is None:
        return np.arange(num_frames)
    if isinstance(frames, bool | np.bool_):
        raise MotionValueError(f"frames must be None, an int, a slice or an array of ints, got {frames!r}")
    if isinstance(frames, int | np.integer):
        f = int(frames)
        if not -num_frames <= f < num_frames:
            raise MotionValueError(f"frame {f} is out of range for a motion of {num_frames} frames")
        return np.array([f % num_frames])
    if isinstance(frames, slice):
        idx = np.arange(num_frames)[frames]
    else:
        try:
            idx = np.asarray(frames)
        except (TypeError, ValueError):
            raise MotionValueError(
                f"frames must be an int, a slice or an array of ints, got {frames!r}"
            ) from None
        if idx.dtype == bool:
            if idx.shape != (num_frames,):
                raise MotionValueError(
                    f"a boolean frame mask must have shape ({num_frames},), got {idx.shape}"
                )
            idx = np.flatnonzero(idx)
        elif idx.ndim != 1 or not (np.issubdtype(idx.dtype, np.integer) or idx.size == 0):
            raise MotionValueError(f"frames must be a 1-D array of ints, got shape {idx.shape} {idx.dtype}")
        idx = idx.astype(np.int64)
        if idx.size and (idx.max() >= num_frames or idx.min() < -num_frames):
            raise MotionValueError(f"frame index out of range for a motion of {num_frames} frames")
        idx = idx % num_frames
        if np.unique(idx).size != idx.size:
            raise MotionValueError("frames must not repeat a frame (one target per frame)")
    if idx.size == 0:
        raise MotionValueError(f"the frame selection {frames!r} is empty")
    return idx


def _selector(idx: NDArray[np.int64], num_frames: int) -> NDArray[np.int64] | slice:
    """``idx`` as a slice when it selects every frame in order (cheaper to gather and scatter)."""
    if len(idx) == num_frames and (len(idx) == 1 or (np.diff(idx) == 1).all()) and idx[0] == 0:
        return slice(None)
    return idx


# --- public API ---------------------------------------------------------------------------------


def _check_weight(weight: Any) -> float:
    try:
        w = float(weight)
    except (TypeError, ValueError):
        raise MotionValueError(f"weight must be a number in [0, 1], got {weight!r}") from None
    if not 0.0 <= w <= 1.0:
        raise MotionValueError(f"weight must be in [0, 1], got {weight!r}")
    return w


def _check_tol(tol: Any) -> float:
    t = float(tol)
    if not (np.isfinite(t) and t > 0):
        raise MotionValueError(f"tol must be a positive distance [m], got {tol!r}")
    return t


def _with_rotations(
    motion: Motion,
    idx: NDArray[np.int64] | slice,
    solved: Sequence[tuple[_Chain, _LimbSolution] | tuple[_Chain, _LimbSolution, NDArray[np.int64]]],
) -> Motion:
    """A copy of ``motion`` whose chain joints on the selected frames (``idx``, or a chain's own
    frames given third) are replaced; the rest bit-for-bit."""
    rot = np.array(motion.local_rotations)
    for ch, sol, *own in solved:
        at = own[0] if own else idx
        for j, q in ((ch.upper, sol.upper), (ch.mid, sol.mid), (ch.end, sol.end)):
            for i, c in enumerate(q):
                rot[at, j, i] = c
    rot.setflags(write=False)  # read-only and unit: Motion takes it as it is (no renormalisation)
    # only the chain joints not unit by construction are checked
    checked = [j for ch, sol, *_ in solved
               for j, unit in zip((ch.upper, ch.mid, ch.end), sol.unit, strict=True) if not unit]  # fmt: skip
    return motion._with_joint_rotations(rot, checked)


def reach(
    motion: Motion,
    effector: str,
    targets: ArrayLike,
    *,
    frames: int | slice | ArrayLike | None = None,
    pole: ArrayLike | None = None,
    keep_end_orientation: bool = True,
    soft: bool | float | None = None,
    weight: float = 1.0,
    limits: Limits = "humanoid",
    model: Humanoid | None = None,
    tol: float = 1e-6,
) -> tuple[Motion, NDArray[np.bool_]]:
    """Move a hand or foot to target positions by analytical two-bone IK, frame by frame.

    Parameters
    ----------
    motion : Motion
        On the humanoid skeleton (:data:`motionsphere.humanoid.SEGMENTS`); convert other
        skeletons with :func:`motionsphere.to_humanoid` first.
    effector : {"r_hand", "l_hand", "r_foot", "l_foot"}
        The wrist or ankle joint to move. The chain is shoulder/elbow/wrist or hip/knee/ankle.
    targets : array-like, shape (3,) or (n, 3)
        World positions [m] of the effector joint, one per selected frame (or one for all).
    frames : int, slice or array-like of int or bool, optional
        The frames to edit (default all). Other frames are returned bit-for-bit unchanged.
    pole : array-like, shape (3,) or (n, 3), optional
        World points [m] the elbow/knee should point toward (its projection off the
        shoulder→target axis). Default: each frame's current bend direction (the elbow/knee side
        of the shoulder–wrist line, plus a little of the side the rig's hinge bends to, which alone
        defines it for a straight limb), carried to the new reach axis by the shortest arc from
        the current one, as Unity does: the edit keeps the limb's swivel, so it is temporally
        coherent and leaves the pose unchanged when the target is where the effector already is.
        Where that arc is ill defined (a target nearly opposite the limb's current direction) the
        body convention is blended in: elbows backward/down in the chest frame, knees forward in
        the pelvis frame; should the bend direction still fall on the reach axis, the previous
        selected frame's is used.
    keep_end_orientation : bool
        ``True``: the hand/foot keeps its pre-IK **world** orientation as far as its joint limits
        allow. The default humanoid has no wrist/ankle DoF (the joints are "locked"), so there the
        hand/foot is projected onto its allowed set, i.e. becomes rigid on the forearm/shank, and
        the limits stay clean; with a config that frees the wrist or ankle, the world orientation
        is kept exactly (an orientation target). With ``limits=None`` it is kept exactly.
        ``False``: the hand/foot keeps its **local** rotation (rigid on the forearm/shank as it was).
    soft : bool or float, optional
        Soft IK ratio (``True`` = 0.97, see :func:`solve_two_bone`); off by default.
    weight : float
        Blend in [0, 1] of the target from the current effector position (Unity style):
        0 leaves the motion unchanged, 1 goes to the target.
    limits : "humanoid", JointLimits or None
        Joint limits (:mod:`~motionsphere.kinematics.limit_modes`; default the model's). The
        elbow/knee is always a pure hinge inside its range; the shoulder/hip is kept inside
        ``limits`` by the swivel search, else projected onto them. ``None`` disables
        shoulder/hip/hand limits.
    model : Humanoid, optional
        Gives the hinge axes, ranges and default limits. Default: the humanoid recorded in
        ``motion.metadata["humanoid"]`` (variant and height), else the default male 1.75 m.
    tol : float
        Distance [m] under which a target counts as reached.

    Returns
    -------
    motion : Motion
        The edited motion; only the three joints of the chain change, on the selected frames.
    reached : ndarray of bool, shape (n,)
        Per selected frame: the effector is within ``tol`` of the (weighted) target after the
        limits were enforced. Where not, the pose is the closest valid alternative: the target's
        direction at the nearest reachable distance, then the nearest allowed shoulder/hip.

    Raises
    ------
    MotionValueError
        A motion not on the humanoid, bad shapes, NaN targets or poles, a weight outside [0, 1].
    InvalidJointName
        An unknown effector (the message lists the valid ones).
    """
    check_humanoid(motion)
    model = humanoid_of(motion, model)
    ch = _chain(motion, model, effector)
    idx = selected_frames(frames, motion.num_frames)
    n = len(idx)
    sel = _selector(idx, motion.num_frames)
    tgt = np.broadcast_to(as_points(targets, n, "targets"), (n, 3))
    pol = None if pole is None else np.broadcast_to(as_points(pole, n, "pole"), (n, 3))
    w = _check_weight(weight)
    s = _soft_ratio(soft)
    tol = _check_tol(tol)
    lim = _ik_limits(limits, model)
    if w == 0.0:
        return motion, np.ones(n, dtype=bool)
    sol = _solve_limb(
        motion, sel, ch, tgt, pol, end_world=None, keep_end_orientation=bool(keep_end_orientation),
        soft=s, weight=w, limits=lim, tol=tol,
    )  # fmt: skip
    return _with_rotations(motion, sel, [(ch, sol)]), sol.reached


def pin(
    edited: Motion,
    reference: Motion | None,
    effectors: Sequence[str] = ("r_foot", "l_foot"),
    *,
    frames: int | slice | ArrayLike | None = None,
    positions: Mapping[str, ArrayLike] | None = None,
    keep_end_orientation: bool = True,
    pole: Mapping[str, ArrayLike] | None = None,
    soft: bool | float | None = None,
    limits: Limits = "humanoid",
    model: Humanoid | None = None,
    tol: float = 1e-6,
) -> tuple[Motion, NDArray[np.bool_]]:
    """Keep hands/feet where they were after an edit of the pelvis or upper body.

    Each pinned effector is moved by two-bone IK, on every selected frame, to the world position
    it has in ``reference`` at the same frame (or to ``positions``), wherever reachable. Frames on
    which the edit did not move an effector's chain (its joints, their ancestors and the root bit
    for bit the reference's) already hold it there and are left as they are: pinning the feet
    after an arm edit changes nothing.

    Parameters
    ----------
    edited : Motion
        The motion after the edit (a lowered or turned pelvis, a bent chest...), on the humanoid.
    reference : Motion or None
        Same skeleton and frame count: where the effectors should stay. May be None when
        ``positions`` gives every effector.
    effectors : sequence of str
        Effectors to pin (default both feet).
    frames : int, slice or array-like, optional
        Frames to fix (default all); others are returned unchanged.
    positions : mapping of str to array-like (3,) or (n, 3), optional
        Explicit world positions [m] per effector, instead of the reference's.
    keep_end_orientation : bool
        Hands/feet take the reference's world orientation (the edited motion's pre-IK one when
        ``reference`` is None) as far as their limits allow (see
        :func:`reach`; a locked foot of the default humanoid stays rigid on its shank). ``False``
        keeps the edited motion's local rotation.
    pole : mapping of str to array-like, optional
        Pole points per effector (default: the edited motion's current bend directions).
    soft : bool or float, optional
        Soft IK (off by default: pinned contacts must be exact).
    limits, model, tol
        As in :func:`reach`.

    Returns
    -------
    motion : Motion
    reached : ndarray of bool, shape (n, len(effectors))
        Per selected frame and effector (columns in the order of ``effectors``).
    """
    check_humanoid(edited)
    model = humanoid_of(edited, model)
    if isinstance(effectors, str):
        effectors = (effectors,)
    effectors = tuple(effectors)
    if not effectors:
        raise MotionValueError("pin needs at least one effector")
    if len(set(effectors)) != len(effectors):
        raise MotionValueError(f"effectors repeat: {effectors}")
    chains = [_chain(edited, model, e) for e in effectors]
    idx = selected_frames(frames, edited.num_frames)
    n = len(idx)
    sel = _selector(idx, edited.num_frames)
    positions = dict(positions or {})
    unknown = set(positions) - set(effectors)
    if unknown:
        raise MotionValueError(f"positions given for effectors not pinned: {sorted(unknown)}")
    poles = dict(pole or {})
    if set(poles) - set(effectors):
        raise MotionValueError(f"poles given for effectors not pinned: {sorted(set(poles) - set(effectors))}")
    if reference is None:
        if any(e not in positions for e in effectors):
            raise MotionValueError("pin needs a reference motion, or positions for every effector")
    else:
        if not isinstance(reference, Motion) or not reference.skeleton.same_hierarchy(edited.skeleton):
            raise SkeletonMismatch("the reference must be a Motion on the same skeleton as the edited one")
        if reference.num_frames != edited.num_frames:
            raise MotionValueError(
                f"the reference has {reference.num_frames} frames, the edited motion {edited.num_frames}"
            )
    s = _soft_ratio(soft)
    tol = _check_tol(tol)
    lim = _ik_limits(limits, model)
    solved = []
    reached = np.ones((n, len(effectors)), dtype=bool)
    for k, (e, ch) in enumerate(zip(effectors, chains, strict=True)):
        # a chain the edit did not move on a frame is where the reference has it: left bit for bit
        if e in positions:
            rows = np.arange(n)
        else:
            rows = np.flatnonzero(_chain_moved(edited, reference, idx, ch.end))
        if not rows.size:
            continue
        at = idx[rows]
        if e in positions:
            tgt = np.broadcast_to(as_points(positions[e], n, f"positions[{e!r}]"), (n, 3))[rows]
        else:
            tgt = reference.global_positions[at, ch.end]
        pol = None if e not in poles else np.broadcast_to(as_points(poles[e], n, f"pole[{e!r}]"), (n, 3))
        end_world = None if reference is None else reference.global_rotations[at, ch.end]
        sol = _solve_limb(
            edited, _selector(at, edited.num_frames), ch, tgt, None if pol is None else pol[rows],
            end_world=end_world, keep_end_orientation=bool(keep_end_orientation), soft=s, weight=1.0,
            limits=lim, tol=tol,
        )  # fmt: skip
        solved.append((ch, sol, at))
        reached[rows, k] = sol.reached
    return _with_rotations(edited, sel, solved), reached


def _chain_moved(edited: Motion, reference: Motion, idx: NDArray[np.int64], joint: int) -> NDArray[np.bool_]:
    """Per selected frame (n,): whether ``joint`` or any of its ancestors (or the root position, or
    their translations) differs between the motions — where it does not, the joint's world pose is
    the reference's bit for bit."""
    sk = edited.skeleton
    path = [joint]
    while sk.parents[path[-1]] >= 0:
        path.append(int(sk.parents[path[-1]]))
    a, b = edited.local_rotations[idx][:, path], reference.local_rotations[idx][:, path]
    moved = np.any(a != b, axis=(1, 2))
    moved |= np.any(edited.root_positions[idx] != reference.root_positions[idx], axis=1)
    if edited.joint_translations is not None or reference.joint_translations is not None:
        a, b = edited.local_translations[idx][:, path], reference.local_translations[idx][:, path]
        moved |= np.any(a != b, axis=(1, 2))
    return moved


def fixed_feet(edited: Motion, reference: Motion, **options: Any) -> tuple[Motion, NDArray[np.bool_]]:
    """Fixed-foot mode: :func:`pin` both feet of ``edited`` where they are in ``reference``; returns
    the motion and ``reached`` of shape (n, 2) (columns ``r_foot``, ``l_foot``). Under the
    constraints (``props=[Ground()]``...): :func:`motionsphere.edit.constrained.fixed_feet`."""
    return pin(edited, reference, ("r_foot", "l_foot"), **options)

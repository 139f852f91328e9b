"""The hinge-form two-bone solver of one humanoid limb on selected frames (see :func:`.ik.reach`).

The elbow/knee local rotation is a pure turn about the rig's flexion axis by the angle the law of
cosines gives, clamped to the joint's range; the upper segment is turned to put the tip on the
target with the elbow/knee toward the pole; the shoulder/hip is kept inside its joint limits by
sweeping the swivel angle about the shoulder→target axis (Tolani, Goswami & Badler 2000).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._cache import Memo
from ..errors import MotionValueError
from ..motion import Motion
from ..rotations import cross, quat_apply, quat_conjugate, quat_from_axis_angle, quat_multiply
from .limit_kernels import ALLOWS_TOL_MAX, _cone_quick_axes, _on_cone_axes, _quick_constants
from .two_bone import (
    _ABS_EPS,
    _REL_EPS,
    _automatic_pole_factors,
    _bend_directions,
    _distances,
    _dot,
    _norm,
    _reach_axes,
)

if TYPE_CHECKING:
    from .limits import JointLimits

Array = NDArray[np.float64]
#: Vectors (3 components) and quaternions (w, x, y, z) as one array per component, each (n,), a
#: scalar or an array broadcasting to (n,): the solver works on contiguous columns.
Vec = tuple[Any, Any, Any]
Quat = tuple[Any, Any, Any, Any]

_SWIVEL_SAMPLES = 36  # swivel steps of 10°, searched outward from the hint
_SWIVEL_STEPS_PER_CALL = 3  # steps each way per limits call (calls are costly, so are samples)
_SWIVEL_LOCAL = 12  # ternary-search steps for narrow valid intervals between samples
_SWIVEL_REFINE = 10  # bisections of the first valid step: the boundary to 10°/1024 ≈ 0.01°
_VIOLATION_TOL = 1e-12  # [rad] a rotation whose limit violation is below this counts as inside


@dataclass(frozen=True)
class _Chain:
    """One limb on one skeleton: joint indices, the rig's hinge and the body-frame bend convention."""

    effector: str
    upper: int
    mid: int
    end: int
    hinge: Array  # (3,) unit flexion axis of the mid joint, in the upper segment's frame
    flex_lo: float  # [rad]
    flex_hi: float
    body_bend: Array  # (3,) fallback bend direction in the parent's frame


def _translations(motion: Motion, idx: NDArray[np.int64] | slice, j: int) -> Array:
    """Translation of joint ``j`` from its parent for the selected frames, (3,) or (n, 3) [m]."""
    if motion.joint_translations is not None:
        return motion.joint_translations[idx, j]
    return motion.skeleton.offsets[j]


# --- arithmetic on components: the formulas of motionsphere.rotations, term for term ----------------


def _cols(a: Array) -> tuple[Any, ...]:
    """The components of vectors or quaternions (..., k): k contiguous arrays (scalars for (k,))."""
    if a.ndim == 1:
        return tuple(float(c) for c in a)
    return tuple(np.ascontiguousarray(a[..., i]) for i in range(a.shape[-1]))


def _stacked(c: tuple[Any, ...], n: int) -> Array:
    """Components back as one array (n, k)."""
    return np.stack(np.broadcast_arrays(*(np.broadcast_to(x, (n,)) for x in c)), axis=-1)


def _vdot(a: Vec, b: Vec) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _qdot(a: Quat, b: Quat) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


def _vcross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _qmul(a: Quat, b: Quat) -> Quat:
    """``a ⊗ b`` (:func:`~motionsphere.rotations.quat_multiply`)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _qapply(q: Quat, v: Vec) -> Vec:
    """``q`` applied to ``v`` (:func:`~motionsphere.rotations.quat_apply`)."""
    w, ux, uy, uz = q
    vx, vy, vz = v
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    return (
        vx + w * tx + (uy * tz - uz * ty),
        vy + w * ty + (uz * tx - ux * tz),
        vz + w * tz + (ux * ty - uy * tx),
    )


def _qconj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _parent_frame(motion: Motion, idx: NDArray[np.int64] | slice, joint: int) -> tuple[Quat, Vec]:
    """World rotation of ``joint``'s parent and world position of ``joint`` on the selected frames.

    Partial forward kinematics along the ancestors only (or a slice of the cached FK).
    """
    sk = motion.skeleton
    parent = int(sk.parents[joint])
    if "_fk" in motion.__dict__:  # the motion's FK is already cached: slice it
        return _cols(motion.global_rotations[idx, parent]), _cols(motion.global_positions[idx, joint])
    path = [parent]
    while sk.parents[path[-1]] >= 0:
        path.append(int(sk.parents[path[-1]]))
    path.reverse()
    rot = _cols(motion.local_rotations[idx, path[0]])
    if path[0] == 0:
        pos = _cols(motion.root_positions[idx])
    else:
        pos = _cols(np.broadcast_to(_translations(motion, idx, path[0]), (len(rot[0]), 3)))
    for j in path[1:]:
        pos = _add(pos, _qapply(rot, _cols(_translations(motion, idx, j))))
        rot = _qmul(rot, _cols(motion.local_rotations[idx, j]))
    return rot, _add(pos, _qapply(rot, _cols(_translations(motion, idx, joint))))


def _translations(motion: Motion, idx: NDArray[np.int64] | slice, j: int) -> Array:
    """Translation of joint ``j`` from its parent for the selected frames, (3,) or (n, 3) [m]."""
    if motion.joint_translations is not None:
        return motion.joint_translations[idx, j]
    return motion.skeleton.offsets[j]


@dataclass(frozen=True)
class _LimbSolution:
    upper: Quat  # local rotations (n,) per component, in the hemisphere of the motion's own
    mid: Quat
    end: Quat
    reached: NDArray[np.bool_]
    #: Whether the upper, mid and end rotations are unit by construction (|q|² within a few ulp of
    #: 1: a turn about a unit hinge axis, the identity, the motion's own); the others must be checked.
    unit: tuple[bool, bool, bool] = (False, False, False)


def _hinge_model(o_b: Array, o_c: Array, h: Array) -> tuple[Array, Array, Array]:
    """The tip distance of the rig as a function of the flexion: ``d²(θ) = k + 2r·cos(θ − θ*)``.

    Returns ``k`` [m²], ``r`` [m²] and ``θ*`` [rad] (the straightest flexion, 0 for the humanoid).
    """
    hb, hc = _dot(o_b, h), _dot(o_c, h)
    ob_p = o_b - hb[..., None] * h
    oc_p = o_c - hc[..., None] * h
    k = _dot(o_b, o_b) + _dot(o_c, o_c) + 2.0 * hb * hc
    x = _dot(ob_p, oc_p)
    y = _dot(ob_p, cross(np.broadcast_to(h, oc_p.shape), oc_p))
    return k, np.hypot(x, y), np.arctan2(y, x)


@dataclass(frozen=True)
class _Rig:
    """Constants of a limb's rig in :func:`_solve_limb`: scalars and (3,) vectors, or (n, ...)
    when the motion has per-frame joint translations."""

    k: Any  # [m²] d²(θ) = k + 2r·cos(θ − θ*)
    r: Any  # [m²]
    theta_star: Any  # [rad]
    lo: Any  # [rad] the flexion range, on the rig's branch
    hi: Any
    d_max: Any  # [m] reachable distances
    d_min: Any
    project_mid: bool  # the mid joint's limit is not the rig's hinge: project the solved rotation
    h_b: Array  # the hinge axis, broadcast like the bones
    sigma: Array  # (..., 1) which side of the root->tip line the mid joint is on
    scale: Any  # [m] limb length
    w_bone: Array  # the rig's bend direction of the upper bone (unit, signed by sigma)


def _rig_constants(o_b: Array, o_c: Array, h: Array, ch: _Chain, mid_limit: Any) -> _Rig:
    """The :class:`_Rig` of bones ``o_b``, ``o_c`` (3,) or (n, 3) [m] about the hinge ``h``."""
    k, r, theta_star = _hinge_model(o_b, o_c, h)
    if np.any(r <= 1e-12 * k):
        raise MotionValueError(f"the {ch.effector} chain cannot bend: its bones lie along the hinge axis")
    flex_lo, flex_hi, project_mid = _flexion_range(ch, mid_limit)
    lo = np.maximum(flex_lo, theta_star)
    hi = np.minimum(flex_hi, theta_star + np.pi)
    d_max = np.sqrt(np.maximum(k + 2.0 * r * np.cos(lo - theta_star), 0.0))
    d_min = np.sqrt(np.maximum(k + 2.0 * r * np.cos(hi - theta_star), 0.0))
    tip_ref = o_b + quat_apply(quat_from_axis_angle(h, theta_star + 0.5 * np.pi), o_c)
    e_ref = tip_ref / _norm(tip_ref)[..., None]
    w_ref = o_b - _dot(o_b, e_ref)[..., None] * e_ref
    h_b = np.broadcast_to(h, np.shape(e_ref))
    sigma = np.where(_dot(w_ref, cross(h_b, e_ref)) >= 0.0, 1.0, -1.0)[..., None]
    scale = _norm(o_b) + _norm(o_c)
    w_bone = cross(np.broadcast_to(h, np.shape(o_b)), o_b)
    w_bone = sigma * w_bone / _norm(w_bone)[..., None]
    return _Rig(k, r, theta_star, lo, hi, d_max, d_min, project_mid, h_b, sigma, scale, w_bone)


#: The rig constants of the skeleton's (3,) bones, once per rig (arrays read-only).
_RIGS: Memo[_Rig] = Memo(64)


def _rig_of(o_b: Array, o_c: Array, ch: _Chain, mid_limit: Any) -> _Rig:
    """The :class:`_Rig` of the limb: kept per rig when the bones are the skeleton's offsets (3,),
    keyed on the bones, the hinge, the rig's flexion range and the mid joint's (immutable,
    identity-hashed) JointLimit; worked out afresh for per-frame joint translations."""
    h = ch.hinge
    if not (np.ndim(o_b) == 1 and np.ndim(o_c) == 1 and _hashable(mid_limit)):
        return _rig_constants(o_b, o_c, h, ch, mid_limit)
    vectors = tuple(tuple(float(x) for x in np.asarray(v, dtype=np.float64)) for v in (o_b, o_c, h))
    key = (*vectors, ch.effector, ch.flex_lo, ch.flex_hi, mid_limit)
    return _RIGS.get(key, lambda: _read_only(_rig_constants(o_b, o_c, h, ch, mid_limit)))


def _read_only(rig: _Rig) -> _Rig:
    for value in vars(rig).values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return rig


def _hashable(value: Any) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def _flexion_range(ch: _Chain, lim: Any) -> tuple[float, float, bool]:
    """The mid joint's flexion range [rad]: the rig's, narrowed by a hinge limit about the same axis.

    Returns ``(lo, hi, project)``; ``project`` is True when the limit is not a hinge about the
    rig's axis (or does not overlap the rig's range), so the solved rotation must be projected.
    """
    lo, hi = ch.flex_lo, ch.flex_hi
    if lim is None or lim.kind == "free":
        return lo, hi, False
    if lim.kind == "locked":
        return (0.0, 0.0, False) if lo <= 0.0 <= hi else (lo, hi, True)
    if lim.kind == "hinge" and lim.axis is not None and lim.range is not None:
        c = float(np.dot(lim.axis, ch.hinge))
        if abs(abs(c) - 1.0) < 1e-12:
            r0, r1 = (float(x) for x in lim.range)
            if c < 0:
                r0, r1 = -r1, -r0
            if max(lo, r0) <= min(hi, r1):
                return max(lo, r0), min(hi, r1), False
    return lo, hi, True


@dataclass(frozen=True)
class _Current:
    """The chain as the motion has it on the selected frames (n rows), what the solve starts from;
    every field as components (:data:`Quat`, :data:`Vec`)."""

    p_rot: Quat  # world rotation of the upper joint's parent
    a: Vec  # [m] world position of the upper joint
    q0: tuple[Quat, Quat, Quat]  # local rotations of the upper, mid and end joints
    o_b: Vec  # [m] the mid and end joints' translations (scalars: the skeleton's offsets)
    o_c: Vec
    g_a0: Quat  # world rotation of the upper segment
    b0: Vec | None  # [m] world mid and end joints, where the pole or the weight needs them
    c0: Vec | None
    end_world: Quat | None  # the end segment's world rotation to keep, if any


def _current(motion: Motion, idx: Any, ch: _Chain, end_world: Array | None, need_current: bool,
             keep_end: bool) -> _Current:  # fmt: skip
    """The chain's current pose on the frames ``idx`` (partial FK along the chain only)."""
    p_rot, a = _parent_frame(motion, idx, ch.upper)
    rot = motion.local_rotations
    q0 = (_cols(rot[idx, ch.upper]), _cols(rot[idx, ch.mid]), _cols(rot[idx, ch.end]))
    o_b = _cols(_translations(motion, idx, ch.mid))
    o_c = _cols(_translations(motion, idx, ch.end))
    g_a0 = _qmul(p_rot, q0[0])
    b0 = c0 = None
    ew = None if end_world is None else _cols(end_world)
    if need_current or keep_end:
        g_b0 = _qmul(g_a0, q0[1])
        if keep_end:
            ew = _qmul(g_b0, q0[2])
    if need_current:
        b0 = _add(a, _qapply(g_a0, o_b))
        c0 = _add(b0, _qapply(g_b0, o_c))
    return _Current(p_rot, a, q0, o_b, o_c, g_a0, b0, c0, ew)


def _unit(v: Vec, norm: Any) -> Vec:
    return (v[0] / norm, v[1] / norm, v[2] / norm)


def _reach_direction(cur: _Current, ch: _Chain, rig: _Rig, target: Vec, pole: Array | None) -> tuple[
    Vec, Array, Vec
]:  # fmt: skip
    """The reach axes ``u``, requested distances (n,) [m] and bend directions (unit, ⊥ ``u``).

    The pole is a given point, else the current bend direction (defined even when straight): the
    elbow/knee side of the root->tip line, plus a little of the side the rig's hinge bends to
    (which alone defines it for a straight limb), carried along with the reach axis. The rare
    rows (a target on the root, a pole on the reach axis) go through :mod:`.two_bone`'s helpers.
    """
    n = len(cur.p_rot[0])
    a = cur.a
    scale_n = np.broadcast_to(rig.scale, (n,))
    if pole is None:
        ac = _sub(cur.c0, a)
        ac = _unit(ac, np.maximum(np.sqrt(_vdot(ac, ac)), 1e-300))
        lift = 0.1 * np.sqrt(_vdot(cur.o_b, cur.o_b))
        wb = _qapply(cur.g_a0, _cols(rig.w_bone))
        w0 = _sub(cur.b0, a)
        w0 = (w0[0] + lift * wb[0], w0[1] + lift * wb[1], w0[2] + lift * wb[2])
        d = _vdot(w0, ac)
        w0 = (w0[0] - d * ac[0], w0[1] - d * ac[1], w0[2] - d * ac[2])
        u, d_req = _axes(a, target, w0, scale_n)

        def body(rows: NDArray[np.int64]) -> Vec:  # the body convention in world, on ``rows``
            return _qapply(tuple(np.broadcast_to(c, (n,))[rows] for c in cur.p_rot), _cols(ch.body_bend))

        pole_vec = _carried_pole(ac, w0, u, body)
    else:
        pole_vec = _sub(_cols(pole), a)
        u, d_req = _axes(a, target, pole_vec, scale_n)
    d = _vdot(pole_vec, u)
    v = (pole_vec[0] - d * u[0], pole_vec[1] - d * u[1], pole_vec[2] - d * u[2])
    vn = np.sqrt(_vdot(v, v))
    ok = vn > np.maximum(_REL_EPS * np.sqrt(_vdot(pole_vec, pole_vec)), _ABS_EPS * scale_n)
    if ok.all():
        return u, d_req, _unit(v, vn)

    def fallback(rows: NDArray[np.int64]) -> Array:
        return quat_apply(_stacked(cur.p_rot, n)[rows], ch.body_bend)

    vhat = _bend_directions(_stacked(u, n), _stacked(pole_vec, n), fallback, scale_n)
    return u, d_req, _cols(vhat)


def _axes(a: Vec, target: Vec, pole_vec: Vec, scale: Array) -> tuple[Vec, Array]:
    """:func:`.two_bone._reach_axes` on components."""
    diff = _sub(target, a)
    d_req = np.sqrt(_vdot(diff, diff))
    tiny = d_req <= _ABS_EPS * scale
    if not tiny.any():
        return _unit(diff, d_req), d_req
    n = len(d_req)
    u, d_req = _reach_axes(_stacked(a, n), _stacked(target, n), _stacked(pole_vec, n), scale)
    return _cols(u), d_req


def _carried_pole(u0: Vec, w0: Vec, u: Vec, body: Any) -> Vec:
    """:func:`.two_bone._automatic_pole` on components; ``body(rows)`` gives the body convention on
    the rows (k,) that lean on it. The others (no lean: ``1·t + 0·b``) are the carried direction
    ``t`` itself, worked out without the body, except where a component of ``t`` is ±0 (whose
    sign the sum takes from ``b``)."""
    nz = np.sqrt(_vdot(u0, u0)) > 0
    u0 = tuple(np.where(nz, c0, c) for c0, c in zip(u0, u, strict=True))
    c = _vdot(u0, u)
    k = _vcross(u0, u)
    opposite = 1.0 + c <= 1e-12
    f = _vdot(k, w0) / np.where(opposite, 1.0, 1.0 + c)
    kw = _vcross(k, w0)
    wt = tuple(c * w + x + kk * f for w, x, kk in zip(w0, kw, k, strict=True))
    if opposite.any():
        wt = tuple(np.where(opposite, w, t) for w, t in zip(w0, wt, strict=True))
    wn = np.sqrt(_vdot(wt, wt))
    wt = _unit(wt, np.where(wn > 0, wn, 1.0))
    keep, lean = _automatic_pole_factors(c)
    rows = np.flatnonzero((lean != 0.0) | (wt[0] == 0.0) | (wt[1] == 0.0) | (wt[2] == 0.0))
    if rows.size == len(lean):
        return tuple(keep * t + lean * b for t, b in zip(wt, body(rows), strict=True))
    if rows.size:  # wt is this function's own: changed in place
        k, ln = keep[rows], lean[rows]
        for t, b in zip(wt, body(rows), strict=True):
            t[rows] = k * t[rows] + ln * b
    return wt  # keep = 1 exactly where lean = 0


def _hinge_turn(rig: _Rig, d: Array, h: Array, o_b: Vec, o_c: Vec) -> tuple[Quat, Vec, Vec, Vec]:
    """The mid joint's turn for distances ``d`` (n,) [m], from the law of cosines on the rig's
    branch θ >= θ*: its local rotation, the tip in the upper segment's frame and the segment's tip
    and bend directions there (unit), all as components."""
    c = np.clip((d * d - rig.k) / (2.0 * rig.r), -1.0, 1.0)
    theta = np.clip(rig.theta_star + np.arccos(c), rig.lo, rig.hi)
    half = 0.5 * theta
    sh = np.sin(half)
    hx, hy, hz = (float(x) for x in h)
    q_b = (np.cos(half), sh * hx, sh * hy, sh * hz)
    dh = _vdot(o_c, (hx, hy, hz))  # Rodrigues, with o_c split along and across the hinge
    oc_h = (dh * hx, dh * hy, dh * hz)
    oc_p = _sub(o_c, oc_h)
    ct, st = np.cos(theta), np.sin(theta)
    side = _vcross(_cols(rig.h_b), oc_p)
    base = _add(o_b, oc_h)
    tip_local = tuple(b + ct * p + st * x for b, p, x in zip(base, oc_p, side, strict=True))
    e1 = _unit(tip_local, np.sqrt(_vdot(tip_local, tip_local)))
    w_loc = _vcross((hx, hy, hz), e1)
    sigma, w_len = rig.sigma[..., 0], np.sqrt(_vdot(w_loc, w_loc))
    w_loc = tuple(sigma * w / w_len for w in w_loc)
    return q_b, tip_local, e1, w_loc


def _upper_inside(lim_a: Any, p_rot: Quat, g_a: Quat, q_a: Quat, u: Vec) -> tuple[Quat, Quat]:
    """The upper segment turned about the reach axes where its rotation leaves its limits: the
    valid swivel nearest the hint, else the nearest allowed rotation. Returns ``(g_a, q_a)``: the
    caller's own arrays (components (n,)), changed in place on those rows."""
    n = len(u[0])
    moved = ~lim_a._allows(q_a, _VIOLATION_TOL)
    if not moved.any():
        return g_a, q_a
    rows = np.flatnonzero(moved)
    p_rows = _stacked(tuple(np.broadcast_to(c, (n,))[rows] for c in p_rot), len(rows))
    g_rows = _stacked(tuple(c[rows] for c in g_a), len(rows))
    u_rows = _stacked(tuple(c[rows] for c in u), len(rows))
    psi, found = _swivel(p_rows, g_rows, u_rows, lim_a)
    spin = quat_from_axis_angle(u_rows, psi)
    q_new = quat_multiply(quat_conjugate(p_rows), quat_multiply(spin, g_rows))
    if not found.all():  # no valid swivel: the nearest allowed shoulder/hip
        q_new[~found] = lim_a.project(q_new[~found])
    g_new = quat_multiply(p_rows, q_new)
    for i in range(4):
        q_a[i][rows] = q_new[:, i]
        g_a[i][rows] = g_new[:, i]
    return g_a, q_a


def _same_side(q: Quat, q0: Quat) -> Quat:
    """``q`` in the hemisphere of ``q0`` (components (n,)), so that the edited series has no sign jumps."""
    sign = np.where(_qdot(q, q0) < 0.0, -1.0, 1.0)
    return tuple(c * sign for c in q)


def _solve_limb(
    motion: Motion,
    idx: NDArray[np.int64] | slice,
    ch: _Chain,
    targets: Array,
    pole: Array | None,
    *,
    end_world: Array | None,
    keep_end_orientation: bool,
    soft: float | None,
    weight: float,
    limits: JointLimits | None,
    tol: float,
) -> _LimbSolution:
    """Hinge-form two-bone IK for one limb on the selected frames ``idx`` (see :func:`.ik.reach`).

    Rig vectors (offsets, hinge axis) stay (3,) when the skeleton's offsets are used, so the rig
    constants are computed once; per-frame joint translations make them (n, 3) and it all broadcasts.
    The chain is solved on components (one contiguous array per coordinate).
    """
    n = len(targets)
    h = ch.hinge
    names = motion.skeleton.names
    end_locked = keep_end_orientation and limits is not None and limits[names[ch.end]].kind == "locked"
    need_current = pole is None or weight != 1.0
    keep_end = keep_end_orientation and end_world is None and not end_locked
    cur = _current(motion, idx, ch, end_world, need_current, keep_end)
    target = _cols(np.broadcast_to(targets, (n, 3)))
    if weight != 1.0:
        target = tuple(c0 + weight * (t - c0) for c0, t in zip(cur.c0, target, strict=True))

    o_b, o_c = (_translations(motion, idx, j) for j in (ch.mid, ch.end))
    rig = _rig_of(o_b, o_c, ch, None if limits is None else limits[names[ch.mid]])
    u, d_req, vhat = _reach_direction(cur, ch, rig, target, pole)
    q_b, tip_local, e1, w_loc = _hinge_turn(rig, _distances(d_req, rig.d_min, rig.d_max, soft), h, cur.o_b,
                                            cur.o_c)  # fmt: skip

    # upper segment: local tip direction e1 -> u, local bend direction w_loc -> vhat
    g_a = _align(e1, w_loc, u, vhat)
    q_a = _qmul(_qconj(cur.p_rot), g_a)
    if limits is not None:
        if rig.project_mid:
            q_b = _cols(limits[names[ch.mid]].project(_stacked(q_b, n)))
            tip_local = _add(cur.o_b, _qapply(q_b, cur.o_c))
        g_a, q_a = _upper_inside(limits[names[ch.upper]], cur.p_rot, g_a, q_a, u)

    q_a0, q_b0, q_c0 = cur.q0
    if end_locked:  # a rigid hand/foot: its only allowed rotation is the identity, on q_c0's side
        sign = np.where(q_c0[0] < 0.0, -1.0, 1.0)  # as _same_side: (1, 0, 0, 0)·q_c0 < 0 iff w < 0
        zero = 0.0 * sign
        end: Quat = (sign, zero, zero, zero)
    elif keep_end_orientation:
        q_c = _qmul(_qconj(_qmul(g_a, q_b)), cur.end_world)
        if limits is not None:
            q_c = _cols(limits[names[ch.end]].project(_stacked(q_c, n)))
        end = _same_side(q_c, q_c0)
    else:
        end = q_c0  # the motion's own, on its own side
    tip = _add(cur.a, _qapply(g_a, tip_local))
    miss = _sub(tip, target)
    reached = np.sqrt(_vdot(miss, miss)) < tol
    upper, mid = _same_side(q_a, q_a0), _same_side(q_b, q_b0)
    hinge_turn = (limits is None or not rig.project_mid) and abs(float(h @ h) - 1.0) <= 1e-15
    end_unit = end_locked or not keep_end_orientation  # the identity, or the motion's own
    return _LimbSolution(upper, mid, end, reached, (False, hinge_turn, end_unit))


def _align(e1: Vec, w1: Vec, u: Vec, v: Vec) -> Quat:
    """Rotations taking the orthonormal pairs (e1, w1) onto (u, v), as components.

    The shortest arc e1 -> u, then a turn about u that brings the image of w1 onto v.
    """
    n = len(u[0])
    e1 = tuple(np.broadcast_to(c, (n,)) for c in e1)
    dot = _vdot(e1, u)
    q1 = (1.0 + dot, *_vcross(e1, u))
    opposite = dot < -1.0 + 1e-12
    if opposite.any():  # 180° about an axis perpendicular to e1; w1 is one
        w1b = tuple(np.broadcast_to(c, (n,)) for c in w1)
        q1 = (np.where(opposite, 0.0, q1[0]),
              *(np.where(opposite, w, q) for w, q in zip(w1b, q1[1:], strict=True)))  # fmt: skip
    q1n = np.sqrt(_qdot(q1, q1))
    q1 = tuple(c / q1n for c in q1)
    w = _qapply(q1, w1)
    # the turn about u by phi, from (cos phi, sin phi) by the half-way vector: no trigonometry
    x, y = _vdot(w, v), _vdot(u, _vcross(w, v))
    q2 = (np.hypot(x, y) + x, y * u[0], y * u[1], y * u[2])
    flip = q2[0] <= 1e-15  # phi = 180°: half-way vector undefined
    if flip.any():
        q2 = (np.where(flip, 0.0, q2[0]), *(np.where(flip, uc, q) for uc, q in zip(u, q2[1:], strict=True)))
    q2n = np.sqrt(_qdot(q2, q2))
    q2 = tuple(c / q2n for c in q2)
    return _qmul(q2, q1)


def _quick_pencil(lim: Any, p_inv: Quat, g: Quat, axis: Vec, u_len: Array) -> Any:
    """The quick chart of a cone limit (:func:`.limit_kernels._cone_quick`) on the swivelled rotations
    ``p_inv ⊗ spin(u, ψ) ⊗ g`` of each row (m,), or None where it does not apply (not a cone, a
    narrow cone). The rotations are the pencil ``cos(ψ/2)·A + sin(ψ/2)·B`` with ``A = p_inv ⊗ g`` and
    ``B = p_inv ⊗ (0, u/|u|) ⊗ g``: A and B are put on the cone's axes once, so a swivel costs
    8 products instead of two quaternion products and the axes. The chart differs from the quick
    chart of the rotations themselves by a few ulp, far inside its margin of 1e-9: where it is
    certain, its answer is the kernel's (``JointLimit._allows``) on the rotations themselves.

    Returns ``chart(c, s, rows) -> (ok, certain)`` for the half-angle cosines and sines ``c``, ``s``
    of the rows ``rows`` (k indices, or a slice): (k,) each, or (a, 1) for a grid of ``a`` swivels
    on every row, answered (a, k).
    """
    if lim.kind != "cone" or _VIOLATION_TOL > ALLOWS_TOL_MAX:
        return None
    P = lim._params
    K = _quick_constants(P)
    if K is None:
        return None
    spin_axis = (0.0, *(c / u_len for c in axis))
    a = _on_cone_axes(*_qmul(p_inv, g), P)
    b = _on_cone_axes(*_qmul(p_inv, _qmul(spin_axis, g)), P)

    def chart(c: Array, s: Array, rows: NDArray[np.int64] | slice) -> tuple[NDArray[np.bool_], ...]:
        w, v1, v2, p = (c * ca[rows] + s * cb[rows] for ca, cb in zip(a, b, strict=True))
        sign = np.where(w < 0.0, -1.0, 1.0)
        return _cone_quick_axes(w * sign, v1 * sign, v2 * sign, p * sign, P, K)

    return chart


class _SwivelCircle:
    """The upper joint's local rotations as each row (m,) swivels about its reach axis, and whether
    they are valid: what :func:`_swivel` asks of a swivel."""

    def __init__(self, p_rot: Array, g_a: Array, u: Array, lim: Any) -> None:
        self.lim = lim
        self.p_inv = _cols(quat_conjugate(p_rot))
        self.g = _cols(g_a)
        self.axis = _cols(u)
        self.u_len = np.linalg.norm(u, axis=-1)  # as quat_from_axis_angle normalises the axes
        self.pencil = _quick_pencil(lim, self.p_inv, self.g, self.axis, self.u_len)

    def rotations(self, angles: Array, rows: NDArray[np.int64] | slice) -> Quat:
        """The rotations after swivels ``angles`` (k,) of ``rows`` (k,), as
        :func:`~motionsphere.rotations.quat_from_axis_angle` and two products give them."""
        half = 0.5 * angles
        sh, ul = np.sin(half), self.u_len[rows]
        spin = (np.cos(half), *(sh * c[rows] / ul for c in self.axis))
        return _qmul(tuple(c[rows] for c in self.p_inv), _qmul(spin, tuple(c[rows] for c in self.g)))

    def violation(self, angles: Array, rows: NDArray[np.int64]) -> Array:
        """The limit's violation angles [rad] (k,) of those rotations."""
        q = _stacked(self.rotations(angles, rows), len(rows))
        return np.asarray(self.lim.violation(q), dtype=np.float64)

    def valid(self, angles: Array, rows: NDArray[np.int64] | slice) -> NDArray[np.bool_]:
        """Whether the swivels ``angles`` (k,) of ``rows`` are valid (violation <= _VIOLATION_TOL)."""
        if self.pencil is None:
            return self.lim._allows(self.rotations(angles, rows), _VIOLATION_TOL)
        half = 0.5 * angles
        ok, certain = self.pencil(np.cos(half), np.sin(half), rows)
        if not certain.all():  # the rotations themselves, as JointLimit._allows takes them
            open_ = np.flatnonzero(~certain)
            at = open_ if isinstance(rows, slice) else rows[open_]
            ok[open_] = self.lim._allows(self.rotations(angles[open_], at), _VIOLATION_TOL)
        return ok

    def valid_grid(self, angles: Array, rows: NDArray[np.int64]) -> NDArray[np.bool_]:
        """:meth:`valid` of every swivel of ``angles`` (a,) on every row of ``rows`` (k,): (a, k)."""
        if self.pencil is None:
            ok = self.valid(np.repeat(angles, rows.size), np.tile(rows, angles.size))
            return ok.reshape(angles.size, rows.size)
        half = 0.5 * angles
        ok, certain = self.pencil(np.cos(half)[:, None], np.sin(half)[:, None], rows)
        if not certain.all():
            ia, ik = np.nonzero(~certain)
            ok[ia, ik] = self.lim._allows(self.rotations(angles[ia], rows[ik]), _VIOLATION_TOL)
        return ok


def _swivel(p_rot: Array, g_a: Array, u: Array, lim: Any) -> tuple[Array, NDArray[np.bool_]]:
    """Swivel angles (m,) [rad] about the reach axes ``u`` putting the upper joint inside its limits.

    The swivel circle is searched outward from the hint (swivel 0) in steps of
    ``2π / _SWIVEL_SAMPLES``, both ways, a few steps per call and only for the rows still without
    a valid swivel; the first valid step is refined by bisection toward the hint. The result is the
    valid swivel closest to the hint (to the sampling resolution for valid intervals narrower than
    a step). Where no swivel is valid, the least-violating sample, and ``found`` False there (the
    caller projects it). Tolani, Goswami & Badler (2000).

    The search and the bisection only ask whether a swivel is valid (``JointLimit._allows``, the
    answer of ``violation <= _VIOLATION_TOL`` without the projection where the answer is certain);
    violation angles are worked out only for the rows no sample suits.

    Returns
    -------
    psi : ndarray, shape (m,) [rad]
    found : ndarray of bool, shape (m,)
    """
    m = len(u)
    step = 2.0 * np.pi / _SWIVEL_SAMPLES
    circle = _SwivelCircle(p_rot, g_a, u, lim)
    valid, valid_grid, violation = circle.valid, circle.valid_grid, circle.violation

    inside = np.zeros(m)
    outside = np.zeros(m)
    found = np.zeros(m, dtype=bool)
    pending = np.arange(m)
    half = _SWIVEL_SAMPLES // 2
    batches = [np.arange(first, min(first + _SWIVEL_STEPS_PER_CALL, half + 1))
               for first in range(1, half + 1, _SWIVEL_STEPS_PER_CALL)]  # fmt: skip
    for ks in batches:
        if not pending.size:
            break
        # candidates ordered by distance from the hint: +k1, -k1, +k2, -k2, ...
        angles = np.stack((ks, -ks), axis=1).reshape(-1) * step
        ok = valid_grid(angles, pending)
        hit = ok.any(axis=0)
        psi_in = angles[np.argmax(ok, axis=0)[hit]]  # the valid candidate closest to the hint
        inside[pending[hit]] = psi_in
        outside[pending[hit]] = psi_in - np.sign(psi_in) * step
        found[pending[hit]] = True
        pending = pending[~hit]
    best_v = np.full(m, np.inf)
    best_psi = np.zeros(m)
    if pending.size:
        # no sample was valid: the least violating one (the first, in the search order, of equals)
        for ks in batches:
            angles = np.stack((ks, -ks), axis=1).reshape(-1) * step
            v = violation(np.repeat(angles, pending.size), np.tile(pending, len(angles)))
            v = v.reshape(len(angles), pending.size)
            j = np.argmin(v, axis=0)
            better = v[j, np.arange(pending.size)] < best_v[pending]
            best_v[pending[better]] = v[j, np.arange(pending.size)][better]
            best_psi[pending[better]] = angles[j[better]]
        # a valid interval narrower than a step can only lie near the least violating sample, so
        # narrow down on the violation's minimum there (ternary search)
        center = best_psi[pending].copy()
        lo, hi = center - step, center + step
        hit = np.zeros(pending.size, dtype=bool)
        at = np.zeros(pending.size)
        for _ in range(_SWIVEL_LOCAL):
            m1, m2 = lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0
            v = violation(np.concatenate((m1, m2)), np.concatenate((pending, pending))).reshape(2, -1)
            new = ~hit & ((v[0] <= _VIOLATION_TOL) | (v[1] <= _VIOLATION_TOL))
            at[new] = np.where(v[0, new] <= _VIOLATION_TOL, m1[new], m2[new])
            hit |= new
            left = v[0] < v[1]
            hi = np.where(left, m2, hi)
            lo = np.where(left, lo, m1)
            better = np.minimum(v[0], v[1]) < best_v[pending]
            best_v[pending[better]] = np.minimum(v[0], v[1])[better]
            best_psi[pending[better]] = np.where(left, m1, m2)[better]
        rows = pending[hit]
        inside[rows] = at[hit]
        # the bracket's end on the hint's side: a sample (or the hint), so invalid
        outside[rows] = center[hit] - np.sign(center[hit]) * step
        found[rows] = True
    out = best_psi
    if found.any():
        rows = slice(None) if found.all() else np.flatnonzero(found)  # a slice: views, no gathers
        lo, hi = inside[rows], outside[rows]
        for _ in range(_SWIVEL_REFINE):
            mid = 0.5 * (lo + hi)
            ok = valid(mid, rows)
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        out[rows] = lo
    return out, found

"""The position kernel of two-bone IK: root, mid joint and tip of a chain, a target and a pole per row.

:func:`solve_two_bone` returns the new mid and tip positions and whether each target was reached;
no skeleton, no rotations (KINEMATICS.md §1.2). The small vector helpers and the reach geometry
(reach axes, bend directions, reachable distances, the automatic pole) here are shared with the
hinge-form limb solver (:mod:`.limb`). Everything works on all rows at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MotionValueError
from ..rotations import cross

__all__ = ["DEFAULT_SOFT", "as_points", "solve_two_bone"]

Array = NDArray[np.float64]

#: Soft-IK ratio used when ``soft=True`` (Unreal's "typically set to 0.97").
DEFAULT_SOFT = 0.97

_REL_EPS = 1e-9  # relative size below which a projected pole counts as lying on the reach axis
_ABS_EPS = 1e-12  # the same, as a fraction of the chain length
_UNIT_EPS = 1e-6  # for projections of unit fallback directions
_AUTO_POLE_BLEND = 0.15  # 1 + cos of the reach-axis turn beyond which (~148°) automatic poles lean


# --- small vectorised helpers -----------------------------------------------------------------------


def _dot(a: Array, b: Array) -> Array:
    """Dot products over the last axis (3 or 4 components); explicit sums beat einsum here."""
    out = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]
    if a.shape[-1] == 4:
        out += a[..., 3] * b[..., 3]
    return out


def _norm(a: Array) -> Array:
    return np.sqrt(_dot(a, a))


def _any_perpendicular(u: Array) -> Array:
    """Unit vectors (N, 3) perpendicular to unit ``u`` (Unreal ``FindBestAxisVectors``)."""
    basis = np.eye(3)[np.argmin(np.abs(u), axis=-1)]
    p = cross(u, basis)
    return p / _norm(p)[..., None]


# --- the position kernel ---------------------------------------------------------------------------


def _soft_ratio(soft: bool | float | None) -> float | None:
    if soft is None or soft is False:
        return None
    if soft is True:
        return DEFAULT_SOFT
    try:
        s = float(soft)
    except (TypeError, ValueError):
        raise MotionValueError(f"soft must be None, True or a ratio in (0, 1], got {soft!r}") from None
    if not 0.0 < s <= 1.0:
        raise MotionValueError(f"soft must be a ratio in (0, 1], got {soft!r}")
    return None if s == 1.0 else s


def _bend_directions(u: Array, pole_vec: Array, fallback: Any, scale: Array) -> Array:
    """Unit bend directions (N, 3) perpendicular to the reach axes ``u``.

    ``pole_vec`` (N, 3) is projected off ``u``. Where it lies on the axis, the previous row's
    direction is used (rows are frames in time order), then ``fallback`` (N, 3) projected off
    ``u``, then any perpendicular. The bend direction is never derived from a straight pose.
    ``fallback`` may also be a function of the row indices that returns their fallbacks (m, 3).
    """
    v = pole_vec - _dot(pole_vec, u)[..., None] * u
    n = _norm(v)
    ok = n > np.maximum(_REL_EPS * _norm(pole_vec), _ABS_EPS * scale)
    vhat = v / np.where(ok, n, 1.0)[..., None]
    if ok.all():
        return vhat
    bad = ~ok
    count = len(u)
    last = np.where(ok, np.arange(count), -1)
    np.maximum.accumulate(last, out=last)
    rows = np.flatnonzero(bad & (last >= 0))
    if rows.size:  # 1. the previous frame's bend direction (temporal coherence)
        cand = vhat[last[rows]]
        cand = cand - _dot(cand, u[rows])[..., None] * u[rows]
        cn = _norm(cand)
        good = cn > _UNIT_EPS
        vhat[rows[good]] = cand[good] / cn[good, None]
        bad[rows[good]] = False
    if bad.any() and fallback is not None:  # 2. the body-frame convention
        rows = np.flatnonzero(bad)
        fb0 = fallback(rows) if callable(fallback) else fallback[rows]
        fb = fb0 - _dot(fb0, u[rows])[..., None] * u[rows]
        fn = _norm(fb)
        good = fn > _UNIT_EPS * np.maximum(_norm(fb0), 1e-300)
        vhat[rows[good]] = fb[good] / fn[good, None]
        bad[rows[good]] = False
    if bad.any():  # 3. any perpendicular
        vhat[bad] = _any_perpendicular(u[bad])
    return vhat


def _reach_axes(a: Array, target: Array, pole_vec: Array, scale: Array) -> tuple[Array, Array]:
    """Unit reach axes (N, 3) and requested distances (N,) [m]; a target on the root looks at the pole."""
    diff = target - a
    d_req = _norm(diff)
    tiny = d_req <= _ABS_EPS * scale
    u = diff / np.where(tiny, 1.0, d_req)[..., None]
    if tiny.any():
        p = pole_vec[tiny]
        pn = _norm(p)
        x = np.broadcast_to(np.array([1.0, 0.0, 0.0]), p.shape)
        u[tiny] = np.where((pn > 0)[..., None], p / np.where(pn > 0, pn, 1.0)[..., None], x)
    return u, d_req


def _distances(d_req: Array, d_min: Array, d_max: Array, soft: float | None) -> Array:
    """Soften (Unreal exponential form) and clamp the requested distances to ``[d_min, d_max]``."""
    d = d_req
    if soft is not None:
        ds = d_max * (1.0 - soft)
        da = d_max - ds
        over = d_req > da
        if over.any():
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                softened = da + ds * (1.0 - np.exp(-(d_req - da) / ds))
            d = np.where(over, softened, d_req)
    return np.clip(d, d_min, d_max)


def _automatic_pole(u0: Array, w0: Array, u: Array, body: Array | None) -> Array:
    """The current bend direction ``w0`` (⊥ ``u0``) carried to the new reach axis ``u``.

    ``w0`` is turned by the shortest arc from the current root->tip direction ``u0`` to ``u``
    (Unity's FromTo step): the limb keeps its swivel, and a straight limb's bend direction never
    degenerates when the target passes through the direction it points at. Near a half-turn, where
    the shortest arc is ill defined, the body convention ``body`` (unit) is blended in smoothly.
    """
    u0 = np.where((_norm(u0) > 0)[..., None], u0, u)
    c = _dot(u0, u)
    k = cross(u0, u)
    opposite = 1.0 + c <= 1e-12
    # Rodrigues for the shortest arc: R w = c·w + k × w + k (k·w) / (1 + c)
    wt = c[..., None] * w0 + cross(k, w0) + k * (_dot(k, w0) / np.where(opposite, 1.0, 1.0 + c))[..., None]
    if opposite.any():
        wt[opposite] = w0[opposite]  # any half-turn about an axis perpendicular to u0 and w0 keeps w0
    if body is None:
        return wt
    wn = _norm(wt)
    wt = wt / np.where(wn > 0, wn, 1.0)[..., None]
    keep, lean = _automatic_pole_factors(c)
    return keep[..., None] * wt + lean[..., None] * body


def _automatic_pole_factors(c: Array) -> tuple[Array, Array]:
    """Weights of the carried bend direction and of the body convention in an automatic pole, from
    the cosine ``c`` of the reach axis' turn: the body convention leans in near a half-turn."""
    lean = np.clip(1.0 - (1.0 + c) / _AUTO_POLE_BLEND, 0.0, 1.0) ** 2
    return 1.0 - lean, lean


def as_points(value: ArrayLike, n: int | None, name: str) -> Array:
    """``value`` as finite points (n, 3) or (3,) [m]; MotionValueError otherwise."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionValueError(f"{name} must be an array of 3-D points [m], got {value!r}") from None
    if arr.shape == (3,):
        pass
    elif arr.ndim == 2 and arr.shape[1] == 3 and (n is None or arr.shape[0] == n):
        pass
    else:
        want = "(3,) or (N, 3)" if n is None else f"(3,) or ({n}, 3)"
        raise MotionValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.isfinite(arr).all():
        if arr.ndim == 1:
            raise MotionValueError(f"{name} is not finite: {arr.tolist()}")
        i = int(np.argmax(~np.isfinite(arr).all(axis=1)))
        raise MotionValueError(f"{name}[{i}] is not finite: {arr[i].tolist()}")
    return arr


def _extension(l1: Array, l2: Array, flexion: Array) -> Array:
    """Root-to-tip distance [m] of a straight-boned hinge chain at a flexion angle [rad]."""
    return np.sqrt(np.maximum(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(flexion), 0.0))


def solve_two_bone(
    a: ArrayLike,
    b0: ArrayLike,
    c0: ArrayLike,
    target: ArrayLike,
    pole: ArrayLike | None = None,
    l1: ArrayLike | None = None,
    l2: ArrayLike | None = None,
    *,
    soft: bool | float | None = None,
    min_flexion: float = 0.0,
    max_flexion: float | None = None,
    fallback_bend: ArrayLike | None = None,
    tol: float = 1e-6,
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Analytical two-bone IK on positions, vectorised over rows (KINEMATICS.md §1.2).

    Parameters
    ----------
    a, b0, c0 : array-like, shape (N, 3) or (3,)
        Root, current mid joint and current tip [m], world.
    target : array-like, shape (N, 3) or (3,)
        Where the tip should go [m].
    pole : array-like, shape (N, 3) or (3,), optional
        Pole (hint) points [m]: the mid joint bends toward the pole's projection off the
        root→target axis. Default: the current bend direction (``b0`` off the line ``a``–``c0``)
        carried to the new reach axis by the shortest arc, leaning toward ``fallback_bend`` when
        the target is nearly opposite the current tip direction.
    l1, l2 : float or array-like, shape (N,), optional
        Bone lengths [m]. Default ``|b0 − a|`` and ``|c0 − b0|``.
    soft : bool or float, optional
        Soft IK ratio ``s`` in (0, 1] (``True`` = 0.97): beyond ``s·d_max`` the tip approaches
        full extension exponentially instead of popping straight (it then trails the target,
        and ``reached`` is False there). ``None``/``False``/1 = off.
    min_flexion, max_flexion : float
        Range of the mid joint's flexion [rad] (0 = straight, π = fully folded; default ``[0, π]``).
        They define the reachable annulus ``d_min = d(max_flexion)``, ``d_max = d(min_flexion)``.
    fallback_bend : array-like, shape (N, 3) or (3,), optional
        Bend direction used where neither the pole nor the previous row defines one (a body-frame
        convention); then any perpendicular.
    tol : float
        A target counts as reached when the tip is within ``tol`` of it [m].

    Returns
    -------
    mid : ndarray, shape (N, 3)
        New mid joint positions [m]; ``|mid − a| = l1`` and ``|tip − mid| = l2``.
    tip : ndarray, shape (N, 3)
        New tip positions [m]: the target when reachable, else the closest point of the reachable
        annulus on the ray from ``a`` through the target.
    reached : ndarray of bool, shape (N,)

    Notes
    -----
    Rows are taken as frames in time order: where the pole lies on the reach axis, the previous
    row's bend direction is carried forward (temporal coherence).
    """
    pts = {k: as_points(v, None, k) for k, v in (("a", a), ("b0", b0), ("c0", c0), ("target", target))}
    if pole is not None:
        pts["pole"] = as_points(pole, None, "pole")
    if fallback_bend is not None:
        pts["fallback_bend"] = as_points(fallback_bend, None, "fallback_bend")
    shapes = {v.shape[0] for v in pts.values() if v.ndim == 2}
    if len(shapes) > 1:
        raise MotionValueError(f"point arrays have different numbers of rows: {sorted(shapes)}")
    n = shapes.pop() if shapes else 1
    p = {k: np.broadcast_to(v, (n, 3)) for k, v in pts.items()}
    a_, b_, c_ = p["a"], p["b0"], p["c0"]
    L1 = _norm(b_ - a_) if l1 is None else np.broadcast_to(np.asarray(l1, dtype=np.float64), (n,))
    L2 = _norm(c_ - b_) if l2 is None else np.broadcast_to(np.asarray(l2, dtype=np.float64), (n,))
    if not (np.isfinite(L1).all() and np.isfinite(L2).all()) or (L1 <= 0).any() or (L2 <= 0).any():
        raise MotionValueError("bone lengths l1 and l2 must be finite and positive [m]")
    lo = float(min_flexion)
    hi = np.pi if max_flexion is None else float(max_flexion)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi <= np.pi):
        raise MotionValueError(
            f"flexion range must satisfy 0 <= min_flexion <= max_flexion <= π, got [{lo}, {hi}]"
        )
    s = _soft_ratio(soft)
    scale = L1 + L2
    fb = p.get("fallback_bend")
    if pole is None:  # the current bend direction, carried along with the reach axis
        u0 = c_ - a_
        u0 = u0 / np.maximum(_norm(u0), 1e-300)[..., None]
        ab = b_ - a_
        w0 = ab - _dot(ab, u0)[..., None] * u0
        u, d_req = _reach_axes(a_, p["target"], w0, scale)
        body = None if fb is None else fb / np.maximum(_norm(fb), 1e-300)[..., None]
        pole_vec = _automatic_pole(u0, w0, u, body)
    else:
        pole_vec = p["pole"] - a_
        u, d_req = _reach_axes(a_, p["target"], pole_vec, scale)
    vhat = _bend_directions(u, pole_vec, fb, scale)
    d_min = _extension(L1, L2, np.full(n, hi))
    d_max = _extension(L1, L2, np.full(n, lo))
    d = _distances(d_req, d_min, d_max, s)
    safe_d = np.where(d > 0, d, 1.0)
    cos_a = np.where(d > 0, np.clip((L1 * L1 + d * d - L2 * L2) / (2.0 * L1 * safe_d), -1.0, 1.0), 0.0)
    sin_a = np.sqrt(np.maximum(1.0 - cos_a * cos_a, 0.0))
    mid = a_ + L1[..., None] * (cos_a[..., None] * u + sin_a[..., None] * vhat)
    tip = a_ + d[..., None] * u
    reached = np.abs(d - d_req) <= tol
    return mid, tip, reached

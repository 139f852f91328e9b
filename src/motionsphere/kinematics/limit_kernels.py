"""The kernels of the joint limits (:mod:`.limits`): components in, components out.

Per kind of limit, one vectorised kernel (free, locked, hinge, cone; Euler ranges through scipy) that
projects unit quaternions onto the allowed set and measures how far outside they are; the closest point
of an ellipse (the swing cones), the distances of bone directions to a limit, and the violations of a
whole skeleton, grouped by kind. Only :mod:`.limits` uses them.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MotionValueError
from ..rotations import check_quaternions, cross, euler_from_quat, quat_from_euler
from ..skeleton import Skeleton, frozen_array

if TYPE_CHECKING:
    from .limits import JointLimit  # noqa: F401 (annotations)


Array = NDArray[np.float64]

#: The kinds of :class:`JointLimit`.
KINDS = ("free", "locked", "hinge", "cone", "euler")
#: Rotations closer than this to the allowed set [rad] are inside (returned unchanged, violation 0).
INSIDE_TOL = 1e-9
#: Projections stop this far [rad] short of a swing of π, where the twist is undefined.
POLE_MARGIN = 1e-6

_TWO_PI = 2.0 * math.pi
#: Below this a cone half-angle [rad] is zero: that quadrant of the ellipse is a segment.
_DEGENERATE = 1e-12
#: Below this ``hypot(w, q·b)`` the twist of a rotation is undefined (swing within 2e-9 rad of π).
_TWIST_SINGULAR = 1e-9
#: Perpendicularity tolerance for axes (|cos| of the angle between them).
_PERP_TOL = 1e-6
#: Fixed Newton iterations for the ellipse, then more only on the few points not converged.
_NEWTON_FIXED = 5
_NEWTON_EXTRA = 60
#: Twists sampled per direction by :meth:`JointLimit.contains_direction` for Euler limits.
_EULER_TWIST_SAMPLES = 180


_INNER_MARGIN = 1e-6  # relative: |θ| and α of a chart point agree to a few ulp

# --- small helpers ------------------------------------------------------------------------------


def _vector(value: ArrayLike, what: str) -> Array:
    """A finite, non-zero 3-vector, normalised."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionValueError(f"{what} must be a 3-vector, got {value!r}") from None
    if v.shape != (3,):
        raise MotionValueError(f"{what} must be a 3-vector, got shape {v.shape}")
    if not np.isfinite(v).all():
        raise MotionValueError(f"{what} must be finite, got {v.tolist()}")
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise MotionValueError(f"{what} must be non-zero")
    return frozen_array(v / n)


def _interval(value: ArrayLike, what: str) -> Array:
    """A ``[lo, hi]`` pair [rad], ``lo <= hi``, not NaN (infinite bounds allowed)."""
    try:
        r = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionValueError(f"{what} must be [lo, hi] in radians, got {value!r}") from None
    if r.shape != (2,):
        raise MotionValueError(f"{what} must be [lo, hi] in radians, got shape {r.shape}")
    if np.isnan(r).any():
        raise MotionValueError(f"{what} must not be NaN, got {r.tolist()}")
    if not r[0] <= r[1]:
        raise MotionValueError(f"{what} has lo > hi: [{r[0]:.6g}, {r[1]:.6g}] rad")
    return frozen_array(r)


def _circle_params(r: NDArray[np.float64]) -> tuple[Array, Array]:
    """``(lo, span)`` of ranges (..., 2) for :func:`_clamp_circular`; ``span = inf`` = unrestricted."""
    lo, hi = r[..., 0], r[..., 1]
    span = hi - lo
    free = ~(span < _TWO_PI)  # also inf - inf = nan
    return np.where(free, 0.0, lo), np.where(free, np.inf, span)


def _clamp_circular(phi: Array, lo: Any, span: Any) -> tuple[Array, Array]:
    """Clamp angles [rad] to ``[lo, lo + span]`` on the circle: an angle outside goes to the bound
    nearer on the circle. Returns the clamped angles and the distances moved [rad]."""
    d = np.mod(phi - lo, _TWO_PI)  # in [0, 2π)
    over = d - span  # past the upper bound (going forward)
    under = _TWO_PI - d  # before the lower bound (going back)
    inside = over <= 0.0
    out = np.where(inside, phi, np.where(over <= under, lo + span, lo))
    dist = np.where(inside, 0.0, np.minimum(over, under))
    return out, dist


def _geodesic(w, x, y, z, W, X, Y, Z) -> Array:
    """Geodesic angle [rad] between unit quaternions (w, x, y, z) and (W, X, Y, Z), componentwise."""
    dot = w * W + x * X + y * Y + z * Z
    cx = w * X - W * x - (y * Z - z * Y)
    cy = w * Y - W * y - (z * X - x * Z)
    cz = w * Z - W * z - (x * Y - y * X)
    return 2.0 * np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), np.abs(dot))


def _as_quaternions(q: ArrayLike, name: str = "rotations") -> Array:
    """Unit quaternions (..., 4): those already unit to round-off keep their bits, others (norm
    within 1e-3 of 1) are normalised; :class:`QuaternionError` for a wrong shape, NaN, inf or zero."""
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        return check_quaternions(arr, name=name)  # raises, with the project's message
    norm = np.sqrt(np.einsum("...i,...i->...", arr, arr))
    dev = np.abs(norm - 1.0)
    if not (dev <= 1e-3).all():  # also NaN
        return check_quaternions(arr, name=name)  # raises
    unit = dev <= 1e-15
    if unit.all():  # the usual case (x · 1.0 is x, bit for bit); callers do not write to it
        return arr
    return arr * np.where(unit, 1.0, 1.0 / norm)[..., None]


def _stack(w, x, y, z) -> Array:
    return np.stack((w, x, y, z), axis=-1)


# --- the ellipse ----------------------------------------------------------------------------------


def _newton_step(t, au, bv, a2, b2):
    """One Newton step on ``h(t) = G(t)^(-1/2) - 1``, ``G = (au/(t+a²))² + (bv/(t+b²))²``.

    ``h`` is nearly linear in ``t`` where one term dominates (``G`` falls like 1/t²), so this
    converges much faster than Newton on ``G - 1`` from far away; both share the root.
    """
    ta = t + a2
    tb = t + b2
    ea = au / ta
    eb = bv / tb
    ea *= ea
    eb *= eb
    g = ea + eb
    gp = ea / ta + eb / tb  # = -G'/2
    return t + (g * np.sqrt(g) - g) / gp


def _ellipse_closest(u: Array, v: Array, a: Array, b: Array) -> tuple[Array, Array]:
    """Closest points on the ellipse ``(x/a)² + (y/b)² = 1`` to points (u, v) outside it.

    All arrays are 1-D and ``u, v >= 0``, ``a, b > 0`` (first quadrant). The closest point is
    ``(a²u/(t+a²), b²v/(t+b²))`` for the root ``t > 0`` of ``G(t) = 1``; the start
    ``t0 = max(au - a², bv - b², 0)`` is a lower bound of the root with ``G(t0) <= 2``.
    """
    a2 = a * a
    b2 = b * b
    au = a * u
    bv = b * v
    t = np.maximum(np.maximum(au - a2, bv - b2), 0.0)
    for _ in range(_NEWTON_FIXED):
        t = _newton_step(t, au, bv, a2, b2)
    # a few points with extreme aspect ratios need more: iterate on those only
    idx = np.arange(t.size)
    scale = np.minimum(a2, b2)
    for _ in range(_NEWTON_EXTRA):
        ti = t[idx]
        tn = _newton_step(ti, au[idx], bv[idx], a2[idx], b2[idx])
        t[idx] = tn
        moved = np.abs(tn - ti) > 1e-12 * (ti + scale[idx])  # then the error is ~1e-24
        if not moved.any():
            break
        idx = idx[moved]
    x = a2 * u / (t + a2)
    y = b2 * v / (t + b2)
    k = 1.0 / np.sqrt((x / a) ** 2 + (y / b) ** 2)  # snap onto the ellipse (a few ulp)
    return x * k, y * k


def _quadrant_values(th1: Array, th2: Array, half: tuple[Any, Any, Any, Any]) -> tuple[Array, ...]:
    """``|θ1|``, ``|θ2|``, the half-angles of each point's quadrant, and ``(θ1/A1)² + (θ2/A2)²``
    in it (> 1: outside its quadrant's ellipse; any shapes that broadcast)."""
    a1p, a1n, a2p, a2n = half
    u = np.abs(th1)
    v = np.abs(th2)
    a = np.where(th1 >= 0.0, a1p, a1n)
    b = np.where(th2 >= 0.0, a2p, a2n)
    with np.errstate(divide="ignore", invalid="ignore"):
        ra = np.divide(u, a, out=np.zeros_like(u), where=u > 0.0)
        rb = np.divide(v, b, out=np.zeros_like(v), where=v > 0.0)
    return u, v, a, b, ra * ra + rb * rb


def _quadrants(th1: Array, th2: Array, half: tuple[Any, Any, Any, Any]) -> tuple[Array, ...]:
    """``|θ1|``, ``|θ2|``, the half-angles of each point's quadrant, and whether the point lies
    outside its quadrant's ellipse (see :func:`_quadrant_ellipse`; any shapes that broadcast)."""
    u, v, a, b, s = _quadrant_values(th1, th2, half)
    return u, v, a, b, s > 1.0


def _inside_rows(th1: Array, th2: Array, alpha: Array, P: _ConeParams) -> NDArray[np.bool_]:
    """Per chart point: whether it is inside the allowed ellipse (its closest point is itself, at
    distance 0): within the inner circle, or else by the quadrant test of the closest-point search."""
    return (alpha <= P.rin) | ~_quadrants(th1, th2, P.half)[4]


def _inside_ellipse(th1: Array, th2: Array, alpha: Array, P: _ConeParams) -> bool:
    """Whether every chart point is inside the allowed ellipse (see :func:`_inside_rows`)."""
    return bool((alpha <= P.rin).all()) or not _quadrants(th1, th2, P.half)[4].any()


def _quadrant_ellipse(th1: Array, th2: Array, half: tuple[Any, Any, Any, Any]) -> tuple[Array, Array, Array]:
    """Closest point of the per-quadrant ellipse region to chart points (θ1, θ2).

    Parameters
    ----------
    th1, th2 : ndarray, shape (N,)
        Chart points [rad].
    half : 4 scalars or arrays of shape (N,)
        Half-angles ``(A1+, A1-, A2+, A2-)`` [rad], >= 0.

    Returns
    -------
    c1, c2 : ndarray, shape (N,)
        The closest allowed chart points (the input itself where inside).
    dist : ndarray, shape (N,)
        Chart distance to them [rad] (0 inside).
    """
    u, v, a, b, out = _quadrants(th1, th2, half)
    x = u.copy()
    y = v.copy()
    if out.any():
        uo, vo, ao, bo = u[out], v[out], a[out], b[out]
        deg_a = ao <= _DEGENERATE
        deg_b = bo <= _DEGENERATE
        xo = np.where(deg_a, 0.0, np.minimum(uo, ao))  # degenerate quadrants: a segment (or a point)
        yo = np.where(deg_b, 0.0, np.minimum(vo, bo))
        full = ~(deg_a | deg_b)
        if full.any():
            xo[full], yo[full] = _ellipse_closest(uo[full], vo[full], ao[full], bo[full])
        x[out] = xo
        y[out] = yo
    c1 = np.copysign(x, th1)
    c2 = np.copysign(y, th2)
    dist = np.hypot(th1 - c1, th2 - c2)
    return c1, c2, dist


# --- kernels: components in, components out ------------------------------------------------------
#
# Every kernel takes the four components (w, x, y, z) of unit quaternions (arrays of one shape S,
# any sign) and parameters that are scalars or arrays broadcasting to S (one value per joint when
# JointLimits groups joints of a kind), and returns the projected components, in the input's
# hemisphere, and the violation angles [rad] (or None when not asked for).


class _HingeParams(NamedTuple):
    nx: Any
    ny: Any
    nz: Any
    lo: Any
    span: Any


class _ConeParams(NamedTuple):
    a1: tuple[Any, Any, Any]
    a2: tuple[Any, Any, Any]
    b: tuple[Any, Any, Any]
    eps: Any  # a1 × a2 = eps · b
    sigma: Any  # twist DoF axis = sigma · b
    half: tuple[Any, Any, Any, Any]  # A1+, A1-, A2+, A2-
    rmax: Any  # largest half-angle
    tlo: Any
    tspan: Any
    rin: Any  # a swing radius [rad] safely inside the ellipse (its smallest half-angle, less 1e-6 of it)


def _hemisphere(w, x, y, z, W, X, Y, Z):
    s = np.where(w * W + x * X + y * Y + z * Z < 0.0, -1.0, 1.0)
    return W * s, X * s, Y * s, Z * s


def _kernel_free(w, x, y, z, P, want_violation):
    return (w, x, y, z), (np.zeros(np.shape(w)) if want_violation else None)


def _kernel_locked(w, x, y, z, P, want_violation):
    angle = 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), np.abs(w))
    inside = angle <= INSIDE_TOL
    one = np.where(w < 0.0, -1.0, 1.0)
    out = (
        np.where(inside, w, one),
        np.where(inside, x, 0.0),
        np.where(inside, y, 0.0),
        np.where(inside, z, 0.0),
    )
    return out, (np.where(inside, 0.0, angle) if want_violation else None)


def _kernel_hinge(w, x, y, z, P: _HingeParams, want_violation):
    nx, ny, nz = P.nx, P.ny, P.nz
    p = x * nx + y * ny + z * nz
    s = np.where(w < 0.0, -1.0, 1.0)
    phi = 2.0 * np.arctan2(p * s, w * s + 0.0)  # angle of normalize(w, p n), in [-π, π]
    phi, _ = _clamp_circular(phi, P.lo, P.span)
    half = 0.5 * phi
    cw = np.cos(half)
    sn = np.sin(half)
    W, X, Y, Z = _hemisphere(w, x, y, z, cw, sn * nx, sn * ny, sn * nz)
    angle = _geodesic(w, x, y, z, W, X, Y, Z)
    inside = angle <= INSIDE_TOL
    out = (np.where(inside, w, W), np.where(inside, x, X), np.where(inside, y, Y), np.where(inside, z, Z))
    return out, (np.where(inside, 0.0, angle) if want_violation else None)


def _on_cone_axes(w, x, y, z, P: _ConeParams):
    """Rotations on the cone's axes, their sign kept: ``(w, v1, v2, p)``, ``v1``, ``v2`` the vector
    part along the swing axes ``a1``, ``a2`` and ``p`` along the bone ``b``."""
    (a1x, a1y, a1z), (a2x, a2y, a2z), (bx, by, bz) = P.a1, P.a2, P.b
    return w, x * a1x + y * a1y + z * a1z, x * a2x + y * a2y + z * a2z, x * bx + y * by + z * bz


def _cone_axes(w, x, y, z, P: _ConeParams):
    """Rotations (any sign) on the cone's axes (:func:`_on_cone_axes`), the sign taken so that w >= 0."""
    s = np.where(w < 0.0, -1.0, 1.0)
    return tuple(c * s for c in _on_cone_axes(w, x, y, z, P))


def _cone_chart(w, x, y, z, P: _ConeParams):
    """Swing chart point (θ1, θ2), swing angle α, |v⊥| and twist φ of rotations (any sign)."""
    w, v1, v2, p = _cone_axes(w, x, y, z, P)
    n = np.hypot(w, p)  # |twist| before normalising; 0 at a swing of π
    sv = np.hypot(v1, v2)  # |swing vector| = sin(α/2)
    alpha = 2.0 * np.arctan2(sv, n)
    sing = n < _TWIST_SINGULAR
    inv_n = 1.0 / np.where(sing, 1.0, n)
    wh = np.where(sing, 1.0, w * inv_n)  # twist = (wh, ph·b)
    ph = np.where(sing, 0.0, p * inv_n)
    eps_ph = P.eps * ph
    k = alpha / np.where(sv > 0.0, sv, 1.0)
    th1 = k * (wh * v1 - eps_ph * v2)
    th2 = k * (wh * v2 + eps_ph * v1)
    phi = 2.0 * np.arctan2(P.sigma * ph, wh + 0.0)
    return th1, th2, alpha, sv, phi


def _cone_swing_target(th1, th2, alpha, P: _ConeParams, shape):
    """Closest allowed chart points (c1, c2) over both chart points of each rotation, and distances."""
    half = tuple(np.broadcast_to(h, shape).ravel() if np.ndim(h) else h for h in P.half)
    a = alpha.ravel()
    c1, c2, dist = _quadrant_ellipse(th1.ravel(), th2.ravel(), half)
    # the other chart point θ(α - 2π)/α of the same rotation is nearer only if α > π - rmax/2
    cand = (dist > 0.0) & (a > math.pi - 0.5 * np.broadcast_to(P.rmax, shape).ravel() - 1e-12)
    if cand.any():
        ka = (a[cand] - _TWO_PI) / a[cand]
        hc = tuple(h[cand] if np.ndim(h) else h for h in half)
        d1, d2, dd = _quadrant_ellipse(th1.ravel()[cand] * ka, th2.ravel()[cand] * ka, hc)
        better = dd < dist[cand]
        sel = np.flatnonzero(cand)[better]
        c1[sel], c2[sel], dist[sel] = d1[better], d2[better], dd[better]
    return c1.reshape(shape), c2.reshape(shape), dist.reshape(shape)


def _take(value: Any, shape: tuple[int, ...], rows: NDArray[np.int64]) -> Any:
    """A kernel parameter (a scalar, or an array broadcasting to ``shape``) at the flat ``rows``."""
    return np.broadcast_to(value, shape).reshape(-1)[rows] if np.ndim(value) else value


def _cone_params_at(P: _ConeParams, shape: tuple[int, ...], rows: NDArray[np.int64]) -> _ConeParams:
    """The parameters of the rotations at the flat ``rows`` of ``shape`` (scalars stay scalars)."""
    return _ConeParams(*(
        tuple(_take(c, shape, rows) for c in f) if isinstance(f, tuple) else _take(f, shape, rows) for f in P
    ))  # fmt: skip


def _kernel_cone(w, x, y, z, P: _ConeParams, want_violation):
    shape = np.shape(w)
    th1, th2, alpha, sv, phi = _cone_chart(w, x, y, z, P)
    phi_c, dphi = _clamp_circular(phi, P.tlo, P.tspan)
    twist_ok = dphi <= INSIDE_TOL
    # a rotation whose twist is in range and whose swing is within the ellipse's inner circle
    # (|θ| = α) or inside its quadrant's ellipse needs no closest-point search: it comes back
    # unchanged. The search and the rebuild run on the other rows only (each row's result is its own).
    quick = twist_ok & _inside_rows(th1, th2, alpha, P)
    outs = [np.array(c, dtype=np.float64, order="C") for c in (w, x, y, z)]  # copies, flat views write
    viol = np.zeros(shape) if want_violation else None
    if quick.all():
        return tuple(outs), viol
    rows = np.flatnonzero(~quick)
    Pr = _cone_params_at(P, shape, rows)
    w, x, y, z, th1, th2, alpha, phi_c, twist_ok = (
        np.reshape(a, -1)[rows] for a in (w, x, y, z, th1, th2, alpha, phi_c, twist_ok)
    )
    c1, c2, dist = _cone_swing_target(th1, th2, alpha, Pr, (len(rows),))
    inside = (dist <= INSIDE_TOL) & twist_ok
    if inside.all():
        return tuple(outs), viol
    # rebuild exp(c1 a1 + c2 a2) ⊗ exp(φ σ b), at most π - POLE_MARGIN of swing
    r = np.hypot(c1, c2)
    cap = math.pi - POLE_MARGIN
    r_c = np.minimum(r, cap)
    hr = 0.5 * r_c
    sw = np.cos(hr)
    g = np.where(r > 1e-12, np.sin(hr) / np.where(r > 0.0, r, 1.0), 0.5)  # sin(r_c/2)/r
    g1 = g * c1
    g2 = g * c2
    ht = 0.5 * phi_c
    ct = np.cos(ht)
    st = np.sin(ht) * Pr.sigma  # twist = (ct, st·b)
    e_st = Pr.eps * st
    C1 = ct * g1 + e_st * g2
    C2 = ct * g2 - e_st * g1
    Cb = sw * st
    (a1x, a1y, a1z), (a2x, a2y, a2z), (bx, by, bz) = Pr.a1, Pr.a2, Pr.b
    W = sw * ct
    X = C1 * a1x + C2 * a2x + Cb * bx
    Y = C1 * a1y + C2 * a2y + Cb * by
    Z = C1 * a1z + C2 * a2z + Cb * bz
    W, X, Y, Z = _hemisphere(w, x, y, z, W, X, Y, Z)
    for out, old, new in zip(outs, (w, x, y, z), (W, X, Y, Z), strict=True):
        out.reshape(-1)[rows] = np.where(inside, old, new)
    if want_violation:
        viol.reshape(-1)[rows] = np.where(inside, 0.0, _geodesic(w, x, y, z, W, X, Y, Z))
    return tuple(outs), viol


#: Largest tolerance [rad] :func:`_cone_allows` answers without the kernel where it is certain.
ALLOWS_TOL_MAX = 1e-12
#: Its margins: a swing at least this far [rad] outside the allowed area (in the chart); a twist
#: this far [rad] outside its range; swings this close [rad] to π and cones with a half-angle
#: below the last one are left to the kernel.
_CLEAR_DIST = 1e-8
_CLEAR_TWIST = 1e-8
_CLEAR_POLE = 0.02
_CLEAR_HALF = 0.01


def _clear_out(P: _ConeParams) -> float:
    """The quadrant value beyond which a chart point is at least :data:`_CLEAR_DIST` outside the
    allowed area (whose smallest half-angle is at least ``P.rin``)."""
    return (1.0 + _CLEAR_DIST / P.rin) ** 2


#: Relative margin [rad, or of a quadrant value] by which :func:`_cone_allows`'s quick chart
#: must clear a test to answer for the kernel's chart (the two differ by a few ulp).
_QUICK_MARGIN = 1e-9


@functools.lru_cache(maxsize=64)
def _quick_constants(P: _ConeParams) -> tuple[float, ...] | None:
    """The cosines and sines of the half-angle bounds the quick chart compares against, or None
    when the quick chart does not apply (a half-angle below 0.01, a twist range reaching ±π)."""
    if min(P.half) < _CLEAR_HALF:
        return None
    m = _QUICK_MARGIN
    free_twist = not math.isfinite(P.tspan)
    lo, hi = (0.0, 0.0) if free_twist else (P.tlo, P.tlo + P.tspan)
    if not -math.pi + 0.1 < lo <= hi < math.pi - 0.1:
        return None
    bounds = (
        0.5 * (P.rin - m),  # inside the inner circle
        0.5 * (math.pi - _CLEAR_POLE - m),  # a regular swing
        0.5 * lo + m, 0.5 * hi - m,  # the twist inside
        0.5 * lo - 0.5 * _CLEAR_TWIST - m, 0.5 * hi + 0.5 * _CLEAR_TWIST + m,  # the twist outside
    )  # fmt: skip
    out: list[float] = [1.0 if free_twist else 0.0]
    for b in bounds:
        out += [math.cos(b), math.sin(b)]
    return tuple(out)


def _limit_allows(limit: JointLimit, q: Any, tol: float) -> NDArray[np.bool_]:
    """``limit.violation(q) <= tol``, the same answer on every rotation.

    ``q`` is unit quaternions (..., 4), or their components ``(w, x, y, z)``, (n,) each and unit
    to round-off (the rows the quick chart leaves open are then stacked and taken as an array
    is). For a cone and ``tol <= ALLOWS_TOL_MAX`` most rows are answered by :func:`_cone_quick`
    and the rest without the projection where the kernel's chart decides it.
    """
    cone = limit.kind == "cone" and tol <= ALLOWS_TOL_MAX
    if not isinstance(q, tuple):
        if not cone:
            return limit.violation(q) <= tol
        arr = _as_quaternions(q)
        return _cone_allows(arr[..., 0], arr[..., 1], arr[..., 2], arr[..., 3], limit._params, tol)
    quick = _cone_quick(*q, limit._params) if cone else None
    if quick is None:
        return _limit_allows(limit, np.stack(q, axis=-1), tol)
    ok, certain = quick
    if not certain.all():
        rows = np.flatnonzero(~certain)
        ok[rows] = _limit_allows(limit, np.stack([c[rows] for c in q], axis=-1), tol)
    return ok


def _cone_allows(w, x, y, z, P: _ConeParams, tol: float) -> NDArray[np.bool_]:
    """Whether the cone's violation of each rotation is at most ``tol`` (<= :data:`ALLOWS_TOL_MAX`):
    the answer of ``_kernel_cone(...)[1] <= tol`` on every row (of unit quaternions, as the
    kernel gets them). :func:`_cone_quick` answers most rows; the others go to
    :func:`_cone_allows_exact`.
    """
    quick = _cone_quick(w, x, y, z, P)
    if quick is None:
        return _cone_allows_exact(w, x, y, z, P, tol)
    ok, certain = quick
    if not certain.all():
        rows = np.flatnonzero(~certain)
        comps = (np.reshape(c, -1)[rows] for c in (w, x, y, z))
        ok.reshape(-1)[rows] = _cone_allows_exact(*comps, P, tol)
    return ok


def _cone_quick(w, x, y, z, P: _ConeParams) -> tuple[NDArray[np.bool_], NDArray[np.bool_]] | None:
    """``(ok, certain)``: the answer of :func:`_cone_allows_exact` where ``certain``, from a quick
    chart; None where it does not apply to the cone (see :func:`_quick_constants`).

    A quick chart (one arctangent; the twist and the inner circle by sign tests on the half-angle
    forms ``Y cos β - X sin β``; no scale: the rows need not be unit) answers the rows that clear
    the tests of :func:`_cone_allows_exact` by :data:`_QUICK_MARGIN`, much more than the few ulp
    by which the two charts differ; the others go to that function.
    """
    K = _quick_constants(P)
    if K is None:
        return None
    return _cone_quick_axes(*_cone_axes(w, x, y, z, P), P, K)


def _cone_quick_axes(wa, v1, v2, p, P: _ConeParams, K: tuple[float, ...]) -> tuple[NDArray[np.bool_], ...]:
    """:func:`_cone_quick` of rotations given on the cone's axes as :func:`_cone_axes` gives them
    (``wa >= 0``), with the cone's :func:`_quick_constants` ``K``."""
    free_twist, c_in, s_in, c_reg, s_reg, c_tlo, s_tlo, c_thi, s_thi, c_olo, s_olo, c_ohi, s_ohi = K
    shape = np.shape(wa)
    sv = np.sqrt(v1 * v1 + v2 * v2)
    n = np.sqrt(wa * wa + p * p)
    # swing α = 2·atan2(sv, n): inside the inner circle, regular (away from π)
    in_circle = sv * c_in - n * s_in < 0.0
    regular = sv * c_reg - n * s_reg < 0.0
    # twist φ = 2·atan2(σp, w): inside its range, or out by more than _CLEAR_TWIST
    t = P.sigma * p
    if free_twist:
        twist_in = np.ones(shape, dtype=bool)
        twist_out = np.zeros(shape, dtype=bool)
    else:
        twist_in = (t * c_tlo - wa * s_tlo > 0.0) & (t * c_thi - wa * s_thi < 0.0)
        twist_out = (t * c_olo - wa * s_olo < 0.0) | (t * c_ohi - wa * s_ohi > 0.0)
    # the quadrant value of the chart point θ = α·(w v1 - ε p v2, w v2 + ε p v1)/(sv n)
    alpha = 2.0 * np.arctan2(sv, n)
    eps_p = P.eps * p
    a1p, a1n, a2p, a2n = P.half
    with np.errstate(divide="ignore", invalid="ignore"):  # NaN where sv = 0 (in_circle holds)
        k = alpha / (sv * n)
        th1 = k * (wa * v1 - eps_p * v2)
        th2 = k * (wa * v2 + eps_p * v1)
        r1 = th1 / np.where(th1 >= 0.0, a1p, a1n)
        r2 = th2 / np.where(th2 >= 0.0, a2p, a2n)
        q = r1 * r1 + r2 * r2
    swing_in = in_circle | (q < 1.0 - _QUICK_MARGIN)
    ok = twist_in & swing_in
    certain = ok | (regular & (q > _clear_out(P) + _QUICK_MARGIN)) | (regular & swing_in & twist_out)
    certain &= n > 1e-6  # the twist is defined (the kernel takes it as 0 within 1e-9 of a swing of π)
    return ok, certain


def _cone_allows_exact(w, x, y, z, P: _ConeParams, tol: float) -> NDArray[np.bool_]:
    """Whether the cone's violation of each rotation is at most ``tol`` (<= :data:`ALLOWS_TOL_MAX`):
    the answer of ``_kernel_cone(...)[1] <= tol`` on every row, from the kernel's own chart, with
    the closest-point search and the rebuild run only on the rows where the chart leaves it open.

    Certain from the chart (scalar parameters, one joint), for swings ``α <= π - 0.02``:

    * inside: the kernel's own test (twist in range, swing in the inner circle or inside its
      quadrant's ellipse): violation 0.
    * swing outside: quadrant value ``s >= (1 + 1e-8/r)²``, ``r`` the smallest half-angle (at least
      0.01). The allowed area R is convex and holds the disk of radius ``r``, so the chart point θ
      (``|θ| = α``) is at least ``ε = (√s - 1)·r >= 1e-8`` (> :data:`INSIDE_TOL`) from it; the
      other chart point the kernel may try, at ``2π - α``, is at least 0.02 from R (which lies
      within π). The projection's swing ``y`` is in R (R is star-shaped, so also after the cap at
      π - 1e-6). The violation is at least the angle ``D`` between the bone directions of θ and
      ``y``: ``D >= |y| - α >= 0.01`` if ``|y| >= π - 0.01``, else, by the spherical law of
      cosines, ``D >= 0.866 · sin(π - 0.01)/(π - 0.01) · ε > 2.7e-11``.
    * twist outside: the swing inside (so the projection keeps it) and the twist more than 1e-8
      rad out of range: the violation is the twist's distance to its range, to round-off.
    """
    shape = np.shape(w)
    th1, th2, alpha, sv, phi = _cone_chart(w, x, y, z, P)
    phi_c, dphi = _clamp_circular(phi, P.tlo, P.tspan)
    twist_ok = dphi <= INSIDE_TOL
    s = _quadrant_values(th1, th2, P.half)[4]
    swing_in = (alpha <= P.rin) | ~(s > 1.0)  # as _inside_rows
    ok = twist_ok & swing_in
    if ok.all():
        return ok
    regular = alpha <= math.pi - _CLEAR_POLE
    if P.rin >= _CLEAR_HALF:
        swing_out = regular & (s >= _clear_out(P))
    else:
        swing_out = np.zeros(shape, dtype=bool)
    twist_out = regular & swing_in & (dphi > _CLEAR_TWIST)
    open_ = ~(ok | swing_out | twist_out)
    if open_.any():
        rows = np.flatnonzero(open_)
        comps = (np.reshape(c, -1)[rows] for c in (w, x, y, z))
        ok.reshape(-1)[rows] = _kernel_cone(*comps, P, True)[1] <= tol
    return ok.reshape(shape)


def _fmt_deg(r: ArrayLike) -> str:
    vals = np.degrees(np.asarray(r, dtype=float)).ravel()
    return "[" + ", ".join(f"{v:g}" for v in np.round(vals, 4)) + "]°"


def _fmt_vec(v: ArrayLike) -> str:
    return "(" + ", ".join(f"{float(c):g}" for c in np.round(np.asarray(v, dtype=float), 6)) + ")"


# --- Euler limits (scipy) ---------------------------------------------------------------------------


class _EulerSetup(NamedTuple):
    order: str  # scipy's intrinsic order, the limit's axes first, then the locked ones
    lo: Array  # (3,) per-angle ranges on the scipy angles (about +x, +y, +z)
    span: Array  # (3,), inf = unrestricted
    parity: float  # +1 for the cyclic orders XYZ, YZX, ZXY
    hinge: JointLimit | None  # one axis: the exact hinge


def _euler_run(limit: JointLimit, arr: Array, want_violation: bool) -> tuple[Array, Array | None]:
    setup = limit._euler_setup
    if setup.hinge is not None:
        return setup.hinge._run(arr, want_violation)
    shape = arr.shape[:-1]
    flat = arr.reshape(-1, 4)
    if flat.shape[0] == 0:
        return arr.copy(), (np.zeros(shape) if want_violation else None)
    lo, span = setup.lo, setup.span
    e = euler_from_quat(flat, setup.order)  # scipy; at gimbal lock the angles still give the rotation
    alt = np.stack((e[:, 0] + math.pi, math.pi - e[:, 1], e[:, 2] + math.pi), axis=-1)  # the other triple
    clamped, dist = _clamp_circular(e, lo, span)
    clamped_alt, dist_alt = _clamp_circular(alt, lo, span)
    take = np.sum(dist_alt * dist_alt, axis=-1) < np.sum(dist * dist, axis=-1)
    clamped = np.where(take[:, None], clamped_alt, clamped)
    dist = np.where(take[:, None], dist_alt, dist)
    # gimbal lock (middle angle ±90°): only e0 + s·e2 matters; share it out within both ranges
    lock = (np.abs(np.cos(e[:, 1])) < 1e-7) & (dist[:, 1] <= INSIDE_TOL)
    if lock.any():
        el = e[lock]
        s = np.sign(el[:, 1]) * setup.parity
        fin = np.isfinite(span)
        lo_a, sp_a = (lo[0], span[0]) if fin[0] else (-math.pi, _TWO_PI)
        lo_c, sp_c = (lo[2], span[2]) if fin[2] else (-math.pi, _TWO_PI)
        lo_cs = np.where(s > 0, lo_c, -lo_c - sp_c)  # range of s·e2
        k = el[:, 0] + s * el[:, 2]
        kl = lo_a + lo_cs
        k_c, k_d = _clamp_circular(k, kl, np.full(k.shape, sp_a + sp_c))
        k_c = kl + np.mod(k_c - kl, _TWO_PI)  # unwrapped into [kl, kl + sp_a + sp_c]
        a0 = np.clip(k_c - lo_cs, lo_a, lo_a + sp_a)
        c0 = s * (k_c - a0)
        clamped[lock, 0] = a0
        clamped[lock, 1] = el[:, 1]
        clamped[lock, 2] = c0
        dist[lock, 0] = k_d
        dist[lock, 2] = 0.0
    inside = (dist <= INSIDE_TOL).all(axis=-1)
    proj = quat_from_euler(clamped, setup.order)
    w, x, y, z = flat.T
    W, X, Y, Z = _hemisphere(w, x, y, z, *proj.T)
    out = np.stack(
        (np.where(inside, w, W), np.where(inside, x, X), np.where(inside, y, Y), np.where(inside, z, Z)),
        axis=-1,
    ).reshape(arr.shape)
    if not want_violation:
        return out, None
    viol = np.where(inside, 0.0, _geodesic(w, x, y, z, W, X, Y, Z))
    return out, viol.reshape(shape)


# --- directions ------------------------------------------------------------------------------------


def _angle_between(d: Array, b: Array) -> Array:
    return np.arctan2(np.linalg.norm(cross(d, b), axis=-1), np.sum(d * b, axis=-1))


def _hinge_arc_distance(d: Array, b: Array, n: Array, rng: Array) -> Array:
    """Angle [rad] from directions d (..., 3) to the arc {R(n, φ) b : φ in rng}."""
    bn = float(b @ n)
    bp = b - bn * n  # b's component perpendicular to the axis: the arc's radius vector
    dn = d @ n
    dp = d - dn[..., None] * n
    # azimuth of d about n, measured from bp (0 where either vanishes)
    sin_phi = cross(bp, dp) @ n
    cos_phi = dp @ bp
    phi = np.arctan2(sin_phi, cos_phi)
    lo, span = _circle_params(np.asarray(rng))
    phi, _ = _clamp_circular(phi, float(lo), float(span))
    c, s = np.cos(phi)[..., None], np.sin(phi)[..., None]
    nearest = bn * n + c * bp + s * cross(n, bp)
    return _angle_between(d, nearest)


def _cone_direction_distance(d: Array, limit: JointLimit) -> Array:
    """Chart distance [rad] from the swings taking the bone axis to d (..., 3) to the allowed ellipse."""
    b, a1, a2 = limit.bone_axis, limit.a1, limit.a2
    axis = cross(b, d)
    sv = np.linalg.norm(axis, axis=-1)
    alpha = np.arctan2(sv, d @ b)
    k = alpha / np.where(sv > 0.0, sv, 1.0)
    th1 = k * (axis @ a1)
    th2 = k * (axis @ a2)
    P = limit._params
    shape = alpha.shape
    if _inside_ellipse(th1, th2, alpha, P):  # distance 0 everywhere (see _kernel_cone)
        dist = np.zeros(shape)
    else:
        _, _, dist = _cone_swing_target(th1, th2, alpha, P, shape)
    # the reversed bone (α = π, no unique swing axis) is inside iff the ellipse reaches π somewhere
    rev = (sv < 1e-15) & (d @ b < 0.0)
    return np.where(rev, math.pi - P.rmax, dist)


def _euler_direction_inside(d: Array, limit: JointLimit, tol: float) -> NDArray[np.bool_]:
    from ..rotations import quat_between, quat_exp, quat_multiply

    b = limit.bone_axis
    shape = d.shape[:-1]
    flat = d.reshape(-1, 3)
    k = _EULER_TWIST_SAMPLES
    twists = quat_exp(np.linspace(-math.pi, math.pi, k, endpoint=False)[:, None] * b)  # (K, 4)
    slack = math.pi / k  # half the sampling step: the violation is 1-Lipschitz in the twist
    out = np.zeros(flat.shape[0], dtype=bool)
    chunk = max(1, 200_000 // k)
    for start in range(0, flat.shape[0], chunk):
        q = quat_between(b, flat[start : start + chunk])  # (n, 4)
        qs = quat_multiply(q[:, None, :], twists[None, :, :])  # (n, K, 4)
        viol = limit.violation(qs)
        out[start : start + chunk] = (viol <= tol + slack).any(axis=-1)
    return out.reshape(shape)


class LimitViolation(NamedTuple):
    """Where one joint leaves its limits: unpacks as ``(joint, frames, max_angle)``."""

    joint: str
    #: Indices of the violating frames, ascending.
    frames: NDArray[np.int64]
    #: Largest violation [rad].
    max_angle: float

    @property
    def count(self) -> int:
        return int(len(self.frames))

    def __str__(self) -> str:
        n = self.count
        span = f"frame {self.frames[0]}" if n == 1 else f"{n} frames, {self.frames[0]}–{self.frames[-1]}"
        return f"{self.joint}: {span}, up to {math.degrees(self.max_angle):.3g}° outside its limits"


class _Group(NamedTuple):
    kind: str
    index: NDArray[np.int64]
    params: Any


def _stack_params(limits: list[JointLimit]) -> Any:
    """One parameter record whose fields are arrays over the joints (the last axis)."""
    ps = [lim._params for lim in limits]

    def col(values: list[Any]) -> Any:
        if isinstance(values[0], tuple):
            return tuple(col([v[i] for v in values]) for i in range(len(values[0])))
        return np.array(values, dtype=np.float64)

    return type(ps[0])(*(col([p[i] for p in ps]) for i in range(len(ps[0]))))


def _bone_direction(skeleton: Skeleton, j: int) -> NDArray[np.float64] | None:
    kids = np.flatnonzero(skeleton.parents == j)
    for k in kids:
        off = skeleton.offsets[k]
        if np.linalg.norm(off) > 1e-12:
            return off
    ends = np.flatnonzero(skeleton.end_site_parents == j)
    for e in ends:
        off = skeleton.end_site_offsets[e]
        if np.linalg.norm(off) > 1e-12:
            return off
    return None

"""Closed-form distances between segments, points, boxes and planes, vectorised over any leading shape.

Every function broadcasts its inputs over leading axes (frames × pairs, typically) and works with
plain numpy, branch-free: conditions are ``np.where``/``np.clip``, never Python ``if`` per element.
Points and vectors are ``(..., 3)`` arrays [m]. A capsule is a segment ``p0–p1`` with a radius; the
gap between two capsules is ``segment distance − r₀ − r₁`` (negative = penetration depth).

* :func:`segment_segment` — closest points of two segments, Ericson, *Real-Time Collision
  Detection* (2005) §5.1.9, including degenerate (point) and parallel segments.
* :func:`point_segment` — closest point of a segment to a point (spheres against capsules).
* :func:`segment_box` — exact signed distance from a segment to an oriented box: outside, the
  squared distance along the segment is a convex piecewise quadratic whose pieces start where the
  segment crosses one of the six face planes, so it is minimised exactly on each of at most 13
  pieces; inside, the depth is a concave piecewise-linear function maximised at one of the
  pairwise crossings of its six linear pieces. No iteration, no SAT approximation.
* :func:`segment_plane_z` — lowest height of a capsule above a horizontal plane (the ground).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..rotations import quat_apply, quat_conjugate

__all__ = [
    "SegmentClosest",
    "closest_parameters",
    "point_segment",
    "segment_box",
    "segment_plane_z",
    "segment_segment",
]

Array = NDArray[np.float64]

#: Squared length [m²] below which a segment is taken as a point (a 1 nm segment).
DEGENERATE_SQ = 1e-18
#: Relative size of ``a·e − b²`` below which two segments are taken as parallel (sin θ < 1e-6).
PARALLEL_REL = 1e-12


def _dot(a: Array, b: Array) -> Array:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def closest_parameters(a: Array, b: Array, c: Array, e: Array, f: Array) -> tuple[Array, Array]:
    """Parameters ``s, t`` in [0, 1] of the closest points of two segments, from their dot products.

    With ``d1 = q1 − p1``, ``d2 = q2 − p2`` and ``r = p1 − p2``: ``a = d1·d1``, ``b = d1·d2``,
    ``c = d1·r``, ``e = d2·d2``, ``f = d2·r`` (arrays of one common shape). The closest points are
    ``p1 + s·d1`` and ``p2 + t·d2``.

    Ericson §5.1.9, branch-free: ``s`` from the closest points of the two lines, ``t`` from ``s``
    and clamped, then ``s`` again from the clamped ``t``. For (near-)parallel segments
    (``a·e − b² <= 1e-12·a·e``, sin θ < 1e-6) the first ``s`` is arbitrary in [0, 1], which the two
    clamped steps turn into closest points (Ericson picks 0; here it costs no branch). A point
    segment (``a`` or ``e`` below :data:`DEGENERATE_SQ`) needs no special case: its ``b`` and ``c``
    (or ``b`` and ``f``) vanish with it, so dividing by ``max(a, DEGENERATE_SQ)`` gives it
    parameter 0.
    """
    shape = np.shape(a)
    ae = a * e
    denom = np.multiply(b, b, out=np.empty(shape))
    np.subtract(ae, denom, out=denom)
    # (near-)parallel: any start s in [0, 1] gives closest points after the two clamped steps below
    # (Ericson takes 0), so the denominator is only kept away from 0; 1e-300 covers point segments,
    # whose numerator vanishes
    ae *= PARALLEL_REL
    np.maximum(denom, ae, out=denom)
    denom += 1e-300
    num = np.multiply(b, f, out=np.empty(shape))
    num -= c * e
    s = np.divide(num, denom, out=denom)
    np.clip(s, 0.0, 1.0, out=s)
    t = np.multiply(b, s, out=num)  # reuses num's memory
    t += f
    t /= np.maximum(e, DEGENERATE_SQ)
    np.clip(t, 0.0, 1.0, out=t)
    np.multiply(b, t, out=s)
    s -= c
    s /= np.maximum(a, DEGENERATE_SQ)
    np.clip(s, 0.0, 1.0, out=s)
    return s, t


@dataclass(frozen=True, eq=False)
class SegmentClosest:
    """Closest points of two segments (shapes are the broadcast leading shape ``...``).

    Attributes
    ----------
    distance : ndarray, shape (...)
        Distance between the segments [m] (≥ 0).
    s, t : ndarray, shape (...)
        Parameters in [0, 1] of the closest points along the first and second segment.
    point_a, point_b : ndarray, shape (..., 3)
        The closest (witness) points [m]; ``point_b − point_a`` over ``distance`` is the separating
        normal from the first segment to the second.
    """

    distance: Array
    s: Array
    t: Array
    point_a: Array
    point_b: Array


def segment_segment(p1: ArrayLike, q1: ArrayLike, p2: ArrayLike, q2: ArrayLike) -> SegmentClosest:
    """Closest points of segments ``p1–q1`` and ``p2–q2`` (Ericson §5.1.9), vectorised.

    Parameters
    ----------
    p1, q1, p2, q2 : array-like, shape (..., 3)
        Segment end points [m]; leading shapes broadcast. A segment whose ends coincide is a point.

    Returns
    -------
    SegmentClosest
        Distances, parameters and witness points. Capsule gap: ``distance − r1 − r2``.
    """
    p1, q1, p2, q2 = (np.asarray(x, dtype=np.float64) for x in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    dots = np.broadcast_arrays(_dot(d1, d1), _dot(d1, d2), _dot(d1, r), _dot(d2, d2), _dot(d2, r))
    s, t = closest_parameters(*(np.asarray(x, dtype=np.float64) for x in dots))
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    diff = c2 - c1
    return SegmentClosest(np.sqrt(_dot(diff, diff)), s, t, c1, c2)


def point_segment(p: ArrayLike, a: ArrayLike, b: ArrayLike) -> tuple[Array, Array, Array]:
    """Distance from points to segments ``a–b``, vectorised.

    Parameters
    ----------
    p, a, b : array-like, shape (..., 3)
        Points and segment ends [m]; leading shapes broadcast.

    Returns
    -------
    distance : ndarray, shape (...) [m]
    t : ndarray, shape (...)
        Parameter in [0, 1] of the closest point ``a + t (b − a)``.
    closest : ndarray, shape (..., 3) [m]
    """
    p, a, b = (np.asarray(x, dtype=np.float64) for x in (p, a, b))
    d = b - a
    dd = _dot(d, d)
    ok = dd > DEGENERATE_SQ
    t = np.where(ok, np.clip(_dot(p - a, d) / np.where(ok, dd, 1.0), 0.0, 1.0), 0.0)
    closest = a + t[..., None] * d
    diff = p - closest
    return np.sqrt(_dot(diff, diff)), t, closest


def _box_dist2(x: Array, h: Array) -> Array:
    """Squared distance (...) from box-frame points (..., 3) to the box ``|x_i| <= h_i``."""
    excess = np.maximum(np.abs(x) - h, 0.0)
    return _dot(excess, excess)


def segment_box(
    p0: ArrayLike,
    p1: ArrayLike,
    center: ArrayLike,
    rotation_wxyz: ArrayLike,
    half_extents: ArrayLike,
) -> tuple[Array, Array, Array]:
    """Exact signed distance from segments to oriented boxes, vectorised.

    Parameters
    ----------
    p0, p1 : array-like, shape (..., 3)
        Segment ends [m], world.
    center : array-like, shape (..., 3)
        Box centres [m].
    rotation_wxyz : array-like, shape (..., 4)
        Box orientations (unit quaternions): the box's local axes in the world.
    half_extents : array-like, shape (..., 3)
        Half sizes along the box's local axes [m] (≥ 0).

    Returns
    -------
    signed : ndarray, shape (...)
        Minimum over the segment of the box's signed distance [m]: the distance when the segment
        misses the box, minus the depth of its deepest point below the nearest face when it enters.
        A capsule's gap is ``signed − radius``.
    t : ndarray, shape (...)
        Parameter in [0, 1] of that segment point.
    box_point : ndarray, shape (..., 3)
        World point of the box surface nearest to it (on the box for the outside case; on the nearest
        face for the inside case) [m].

    Notes
    -----
    In the box frame the segment is ``x(t) = a + t d``. Outside, ``dist²(t) = Σ_i max(|x_i| − h_i,
    0)²`` is convex and quadratic between the (at most six) parameters where ``x_i = ±h_i``; each
    piece's minimiser is found in closed form and clamped to the piece. Inside, the depth
    ``min_i (h_i − |x_i|)`` is the minimum of six linear functions of ``t``; its maximum lies at an
    end or at one of the 15 pairwise crossings.
    """
    p0, p1, c, q, h = (np.asarray(x, dtype=np.float64) for x in (p0, p1, center, rotation_wxyz, half_extents))
    q_inv = quat_conjugate(q)
    a = quat_apply(q_inv, p0 - c)
    d = quat_apply(q_inv, p1 - p0)
    shape = np.broadcast_shapes(a.shape, d.shape, h.shape)
    a, d, h = (np.broadcast_to(v, shape) for v in (a, d, h))
    lead = shape[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        moving = np.abs(d) > 1e-15
        safe_d = np.where(moving, d, 1.0)
        bps = np.concatenate(
            [np.where(moving, (h - a) / safe_d, 0.0), np.where(moving, (-h - a) / safe_d, 0.0)], axis=-1
        )
    knots = np.sort(
        np.concatenate([np.zeros(lead + (1,)), np.ones(lead + (1,)), np.clip(bps, 0.0, 1.0)], -1), -1
    )
    lo, hi = knots[..., :-1], knots[..., 1:]  # (..., 13) pieces
    mid = 0.5 * (lo + hi)
    xm = a[..., None, :] + mid[..., None] * d[..., None, :]  # (..., 13, 3)
    hh = h[..., None, :]
    sigma = np.where(xm > hh, hh, np.where(xm < -hh, -hh, np.nan))  # the active face per axis
    active = ~np.isnan(sigma)
    dd = np.where(active, d[..., None, :], 0.0)
    num = np.sum(np.where(active, dd * (sigma - a[..., None, :]), 0.0), axis=-1)
    den = np.sum(dd * dd, axis=-1)
    t_star = np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), mid)
    t_cand = np.clip(t_star, lo, hi)
    x_cand = a[..., None, :] + t_cand[..., None] * d[..., None, :]
    d2 = _box_dist2(x_cand, hh)
    k = np.argmin(d2, axis=-1)[..., None]
    t_out = np.take_along_axis(t_cand, k, -1)[..., 0]
    dist = np.sqrt(np.take_along_axis(d2, k, -1)[..., 0])

    # inside: maximise min_i (h_i - |x_i(t)|) over t (six lines g = h_i - σ x_i, σ = ±1)
    sg = np.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0])
    ax = np.array([0, 1, 2, 0, 1, 2])
    g0 = h[..., ax] - sg * a[..., ax]  # (..., 6): g_k(t) = g0_k + g1_k t
    g1 = -sg * d[..., ax]
    iu, ju = np.triu_indices(6, 1)
    den2 = g1[..., iu] - g1[..., ju]
    with np.errstate(divide="ignore", invalid="ignore"):
        tc = np.where(np.abs(den2) > 1e-15, (g0[..., ju] - g0[..., iu]) / np.where(den2 != 0, den2, 1.0), 0.0)
    cand = np.concatenate([np.zeros(lead + (1,)), np.ones(lead + (1,)), np.clip(tc, 0.0, 1.0)], -1)
    xi = a[..., None, :] + cand[..., None] * d[..., None, :]
    inner = np.min(hh - np.abs(xi), axis=-1)  # (..., 17)
    kk = np.argmax(inner, axis=-1)[..., None]
    depth = np.take_along_axis(inner, kk, -1)[..., 0]
    t_in = np.take_along_axis(cand, kk, -1)[..., 0]

    inside = dist <= 0.0
    signed = np.where(inside, -np.maximum(depth, 0.0), dist)
    t = np.where(inside, t_in, t_out)
    x = a + t[..., None] * d
    on_box = np.clip(x, -h, h)
    # inside: the nearest face point (push the deepest axis out to its face)
    gap = h - np.abs(x)
    axis = np.argmin(gap, axis=-1)
    face = x.copy()
    sel = np.take_along_axis(x, axis[..., None], -1)
    face_val = np.where(sel >= 0, 1.0, -1.0) * np.take_along_axis(h, axis[..., None], -1)
    np.put_along_axis(face, axis[..., None], face_val, -1)
    local = np.where(inside[..., None], face, on_box)
    return signed, t, c + quat_apply(q, local)


def segment_plane_z(p0: ArrayLike, p1: ArrayLike, height: float | ArrayLike = 0.0) -> Array:
    """Lowest height of segments above a horizontal plane ``z = height``, ``min(p0_z, p1_z) − height``.

    Subtract a capsule's radius for its clearance (negative = below the plane, i.e. ground
    penetration depth).
    """
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    return np.minimum(p0[..., 2], p1[..., 2]) - np.asarray(height, dtype=np.float64)

"""Quaternion kernels, vectorised over any leading shape.

Conventions, stated once for the whole project:

* Quaternions are ``(w, x, y, z)`` (scalar first), Hamilton product, unit length, and represent
  *active* rotations of column vectors: ``v' = q ⊗ (0, v) ⊗ q⁻¹``.
* Arrays of quaternions have shape ``(..., 4)``; arrays of vectors ``(..., 3)``; every function
  broadcasts its leading dimensions the way numpy does.
* Angles are radians. Euler angles exist only through :func:`quat_from_euler` /
  :func:`euler_from_quat`, with an explicit scipy order string (upper case = intrinsic).
* scipy's ``Rotation`` is ``(x, y, z, w)`` by default; this module talks to it only with
  ``scalar_first=True``. :func:`quat_xyzw_from_wxyz` and :func:`quat_wxyz_from_xyzw` are the only
  converters, for file formats that store ``(x, y, z, w)`` (glTF).

The kernels do not validate: call :func:`check_quaternions` once at a boundary (a reader, a public
constructor) and then compute freely.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np

from .errors import QuaternionError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

    Array = NDArray[np.float64]

__all__ = [
    "canonicalize_hemisphere",
    "check_quaternions",
    "cross",
    "euler_from_quat",
    "matrix_from_quat",
    "quat_angle",
    "quat_apply",
    "quat_between",
    "quat_conjugate",
    "quat_exp",
    "quat_from_axis_angle",
    "quat_from_euler",
    "quat_from_matrix",
    "quat_identity",
    "quat_inverse",
    "quat_log",
    "quat_multiply",
    "quat_normalize",
    "quat_slerp",
    "quat_wxyz_from_xyzw",
    "quat_xyzw_from_wxyz",
    "axis_angle_from_quat",
    "swing_twist",
    "twist_angle",
]


def _scipy_rotation():
    """scipy's ``Rotation`` class, imported on first use: ``scipy.spatial`` takes longer to import
    (its KD-tree, qhull, sparse matrices) than numpy itself, and most work never needs it."""
    from scipy.spatial.transform import Rotation

    return Rotation


#: Below this norm a quaternion is treated as zero (not a rotation).
_ZERO_NORM = 1e-12


def check_quaternions(q: ArrayLike, *, name: str = "quaternions", unit_tol: float | None = 1e-3) -> Array:
    """Validate and normalise an array of quaternions.

    Parameters
    ----------
    q : array-like, shape (..., 4)
        Quaternions (w, x, y, z).
    name : str
        What the array is called in error messages.
    unit_tol : float or None
        Largest accepted ``| |q| - 1 |``; ``None`` accepts any non-zero norm.

    Returns
    -------
    ndarray, shape (..., 4), float64
        Unit quaternions.

    Raises
    ------
    QuaternionError
        For a wrong shape, NaN or infinite values, zero norm, or a norm further than ``unit_tol``
        from 1. The message names the first offending index.
    """
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise QuaternionError(f"expected {name} to have shape (..., 4), got {arr.shape}")

    def where(bad: NDArray[np.bool_]) -> tuple[tuple[int, ...], str]:
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        return idx, f"{name}{list(idx)}" if idx else name  # a single quaternion has no index

    finite = np.isfinite(arr).all(axis=-1)
    if not finite.all():
        idx, at = where(~finite)
        raise QuaternionError(f"{at} is not finite: {arr[idx].tolist()}")
    norm = np.linalg.norm(arr, axis=-1)
    if (norm < _ZERO_NORM).any():
        idx, at = where(norm < _ZERO_NORM)
        raise QuaternionError(f"{at} has zero norm and is not a rotation")
    if unit_tol is not None:
        bad = np.abs(norm - 1.0) > unit_tol
        if bad.any():
            idx, at = where(bad)
            raise QuaternionError(f"{at} has norm {norm[idx]:.6g}, not 1 (tolerance {unit_tol:g})")
    return arr / norm[..., None]


def quat_identity(shape: tuple[int, ...] = ()) -> Array:
    """Identity quaternions of shape ``shape + (4,)``."""
    out = np.zeros((*shape, 4))
    out[..., 0] = 1.0
    return out


def quat_normalize(q: ArrayLike) -> Array:
    """Unit quaternions ``q / |q|``; raises :class:`QuaternionError` on zero or NaN input."""
    return check_quaternions(q, unit_tol=None)


def quat_multiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product ``a ⊗ b`` (apply ``b`` first, then ``a``), shapes broadcast."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def quat_conjugate(q: ArrayLike) -> Array:
    """Conjugate ``(w, -x, -y, -z)``; the inverse of a unit quaternion."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_inverse(q: ArrayLike) -> Array:
    """Inverse ``q* / |q|²`` (equal to the conjugate for unit quaternions)."""
    q = np.asarray(q, dtype=np.float64)
    return quat_conjugate(q) / np.sum(q * q, axis=-1, keepdims=True)


def cross(a: Array, b: Array) -> Array:
    """Cross product of 3-vectors (..., 3), shapes broadcast: ``np.cross``'s products and
    differences without its axis handling (a few microseconds less a call, which counts in
    per-call kernels such as the IK and the joint limits)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    x = a1 * b2 - a2 * b1
    out = np.empty(x.shape + (3,))
    out[..., 0] = x
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def quat_apply(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors: ``q ⊗ (0, v) ⊗ q⁻¹`` for unit ``q``.

    Parameters
    ----------
    q : array-like, shape (..., 4)
    v : array-like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    w, ux, uy, uz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    # v + w t + u × t with t = 2 u × v (written out: np.cross is several times slower)
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    out = np.empty(np.broadcast_shapes(q.shape[:-1], v.shape[:-1]) + (3,))
    out[..., 0] = vx + w * tx + (uy * tz - uz * ty)
    out[..., 1] = vy + w * ty + (uz * tx - ux * tz)
    out[..., 2] = vz + w * tz + (ux * ty - uy * tx)
    return out


def matrix_from_quat(q: ArrayLike) -> Array:
    """Rotation matrices, shape (..., 3, 3), from unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.stack(
        (
            1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
        ),
        axis=-1,
    )  # fmt: skip
    return m.reshape(q.shape[:-1] + (3, 3))


def quat_from_matrix(m: ArrayLike) -> Array:
    """Unit quaternions (..., 4) with ``w >= 0`` from rotation matrices (..., 3, 3)."""
    m = np.asarray(m, dtype=np.float64)
    if m.shape[-2:] != (3, 3):
        raise QuaternionError(f"expected matrices of shape (..., 3, 3), got {m.shape}")
    flat = m.reshape(-1, 3, 3)
    if (np.einsum("ni,ni->n", flat[:, 0], np.cross(flat[:, 1], flat[:, 2])) <= 0).any():  # determinants
        raise QuaternionError("a matrix is not a rotation (its determinant is not positive)")
    gram = flat @ flat.swapaxes(-1, -2)
    skewed = ~np.all(np.abs(gram - np.eye(3)) <= 1e-12 + 1e-5 * np.eye(3), axis=(-2, -1))
    if skewed.any():  # the nearest rotation (polar factor), as scipy's from_matrix takes it
        u, _, vt = np.linalg.svd(flat[skewed])
        flat = flat.copy()
        flat[skewed] = u @ vt
    q = _quat_from_rotation_matrix(flat)
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(m.shape[:-2] + (4,))


def _quat_from_rotation_matrix(r: Array) -> Array:
    """Unit quaternions (M, 4) from rotation matrices (M, 3, 3), by Shepperd's method (the
    largest of ``w, x, y, z`` computed from the diagonal, the others from the off-diagonal
    sums): the same choice and formulas as scipy's ``Rotation.from_matrix``, without its import."""
    trace = r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    choice = np.argmax(np.stack([r[:, 0, 0], r[:, 1, 1], r[:, 2, 2], trace], axis=-1), axis=-1)
    xyzw = np.empty((len(r), 4))
    for c in range(3):  # x, y or z is the largest: scipy's cases 0-2
        sel = choice == c
        if not sel.any():
            continue
        i, j, k = c, (c + 1) % 3, (c + 2) % 3
        s = r[sel]
        xyzw[sel, i] = 1 - trace[sel] + 2 * s[:, i, i]
        xyzw[sel, j] = s[:, j, i] + s[:, i, j]
        xyzw[sel, k] = s[:, k, i] + s[:, i, k]
        xyzw[sel, 3] = s[:, k, j] - s[:, j, k]
    sel = choice == 3  # w is the largest
    s = r[sel]
    xyzw[sel, 0] = s[:, 2, 1] - s[:, 1, 2]
    xyzw[sel, 1] = s[:, 0, 2] - s[:, 2, 0]
    xyzw[sel, 2] = s[:, 1, 0] - s[:, 0, 1]
    xyzw[sel, 3] = 1 + trace[sel]
    xyzw /= np.linalg.norm(xyzw, axis=-1, keepdims=True)
    return xyzw[:, [3, 0, 1, 2]]


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Rotation by ``angle`` [rad] about ``axis`` (normalised here), shapes broadcast."""
    axis = np.asarray(axis, dtype=np.float64)
    angle = np.asarray(angle, dtype=np.float64)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if (n < _ZERO_NORM).any():
        raise QuaternionError("rotation axis has zero length")
    half = 0.5 * angle[..., None]
    vec = np.sin(half) * axis / n
    w = np.broadcast_to(np.cos(half), vec.shape[:-1] + (1,))  # one angle for many axes broadcasts
    return np.concatenate((w, vec), axis=-1)


def axis_angle_from_quat(q: ArrayLike) -> tuple[Array, Array]:
    """Split unit quaternions into unit axes (..., 3) and angles (...,) in [0, π].

    The identity gets the axis (1, 0, 0).
    """
    v = quat_log(q)
    angle = np.linalg.norm(v, axis=-1)
    safe = np.where(angle[..., None] > 1e-15, v / np.maximum(angle, 1e-300)[..., None], 0.0)
    axis = np.where(angle[..., None] > 1e-15, safe, np.array([1.0, 0.0, 0.0]))
    return axis, angle


def quat_exp(rotvec: ArrayLike) -> Array:
    """Unit quaternions from rotation vectors (axis × angle [rad]), shape (..., 3) → (..., 4)."""
    r = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(θ/2)/θ, with its Taylor series near 0
    k = np.where(angle > 1e-8, np.sin(half) / np.maximum(angle, 1e-300), 0.5 - angle**2 / 48.0)
    return np.concatenate((np.cos(half), k * r), axis=-1)


def quat_log(q: ArrayLike) -> Array:
    """Rotation vectors (axis × angle, angle in [0, π]) of unit quaternions; q and -q agree."""
    q = np.asarray(q, dtype=np.float64)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    k = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0 / np.maximum(q[..., :1], 1e-300))
    return k * v


def quat_slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
    """Shortest-path spherical linear interpolation, ``t`` in [0, 1], shapes broadcast.

    ``t`` has the leading shape (no trailing 4); ``a`` and ``b`` are unit quaternions.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0, -b, b)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-9
    safe = np.where(near, 1.0, sin_theta)
    wa = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(near, t, np.sin(t * theta) / safe)
    out = wa * a + wb * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def canonicalize_hemisphere(q: ArrayLike, axis: int = 0) -> Array:
    """Flip signs along ``axis`` (time) so that neighbouring quaternions have a dot product >= 0.

    The first element keeps its sign. Needed before interpolating, blending, filtering or drawing
    a trajectory of rotations, so that ``q`` and ``-q`` (the same rotation) never make a jump.

    Parameters
    ----------
    q : array-like, shape (..., 4)
    axis : int
        The time axis (not the last one).
    """
    q = np.asarray(q, dtype=np.float64)
    ax = axis % q.ndim
    if ax == q.ndim - 1:
        raise QuaternionError("the time axis cannot be the quaternion axis")
    qt = np.moveaxis(q, ax, 0)
    if qt.shape[0] < 2:
        return q.copy()
    dots = np.sum(qt[1:] * qt[:-1], axis=-1)
    signs = np.where(dots < 0, -1.0, 1.0)
    flips = np.concatenate((np.ones((1,) + signs.shape[1:]), np.cumprod(signs, axis=0)), axis=0)
    return np.moveaxis(qt * flips[..., None], 0, ax)


def swing_twist(q: ArrayLike, axis: ArrayLike) -> tuple[Array, Array]:
    """Split rotations into ``q = swing ⊗ twist`` about a unit ``axis``.

    ``twist`` is a rotation about ``axis`` (applied first, in the rotated body's own frame) and
    ``swing`` a rotation about an axis perpendicular to ``axis``. Near the 180° swing singularity
    (``q`` has no component about ``axis``) the twist is the identity.

    Parameters
    ----------
    q : array-like, shape (..., 4)
    axis : array-like, shape (..., 3)
        Unit twist axis.

    Returns
    -------
    swing, twist : ndarray, shape (..., 4)
        Both with ``w >= 0``.
    """
    q = np.asarray(q, dtype=np.float64)
    axis = np.asarray(axis, dtype=np.float64)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    proj = np.sum(q[..., 1:] * axis, axis=-1, keepdims=True) * axis
    twist = np.concatenate((q[..., :1] * np.ones_like(proj[..., :1]), proj), axis=-1)
    n = np.linalg.norm(twist, axis=-1, keepdims=True)
    twist = np.where(n > 1e-12, twist / np.maximum(n, 1e-300), quat_identity())
    swing = quat_multiply(q, quat_conjugate(twist))
    swing = swing * np.where(swing[..., :1] < 0, -1.0, 1.0)
    return swing, twist


def twist_angle(q: ArrayLike, axis: ArrayLike) -> Array:
    """Signed twist angle [rad] in (-π, π] of ``q`` about the unit ``axis`` (see :func:`swing_twist`)."""
    q = np.asarray(q, dtype=np.float64)
    axis = np.asarray(axis, dtype=np.float64)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    w = q[..., 0] + 0.0  # -0.0 → +0.0, else atan2(+0, -0) = π and the angle would be 2π
    # the dot product written out: np.sum over an axis of 3 is several times slower; + 0.0 gives its
    # bits (a sum reduction starts from +0.0, so it never returns -0.0)
    s = q[..., 1] * axis[..., 0] + q[..., 2] * axis[..., 1] + q[..., 3] * axis[..., 2] + 0.0
    angle = 2.0 * np.arctan2(s, w)
    angle = np.where(angle <= -np.pi, angle + 2 * np.pi, angle)
    # at the 180° swing singularity swing_twist returns the identity twist; agree with it. The test
    # hypot(s, w) > 1e-12 is decided by s² + w² (hypot costs as much as the arctan2) except in a
    # band around the threshold, far wider than both roundings, and for NaN, where hypot decides
    n2 = s * s + w * w
    turned = n2 > 4e-24
    unsure = ~(turned | (n2 < 0.25e-24))
    if unsure.any():
        turned = np.where(unsure, np.hypot(s, w) > 1e-12, turned)
    return np.where(turned, angle, 0.0)


def quat_angle(a: ArrayLike, b: ArrayLike | None = None) -> Array:
    """Geodesic angle [rad] in [0, π] between rotations ``a`` and ``b`` (or of ``a`` from identity).

    Uses ``2·atan2(|vec(a⁻¹ b)|, |w|)``, which is accurate for small angles, and treats ``q`` and
    ``-q`` as the same rotation.
    """
    r = np.asarray(a, dtype=np.float64) if b is None else quat_multiply(quat_conjugate(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0]))


def quat_between(u: ArrayLike, v: ArrayLike) -> Array:
    """Shortest-arc rotations taking directions ``u`` to ``v`` (..., 3) → (..., 4).

    For opposite directions the rotation is 180° about an axis perpendicular to ``u``.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    nu = np.linalg.norm(u, axis=-1, keepdims=True)
    nv = np.linalg.norm(v, axis=-1, keepdims=True)
    if (
        (nu < _ZERO_NORM).any()
        or (nv < _ZERO_NORM).any()
        or not (np.isfinite(nu).all() and np.isfinite(nv).all())
    ):
        raise QuaternionError("quat_between needs finite, non-zero directions")
    u = u / nu
    v = v / nv
    u, v = np.broadcast_arrays(u, v)
    d = np.sum(u * v, axis=-1, keepdims=True)
    c = np.cross(u, v)
    q = np.concatenate((1.0 + d, c), axis=-1)
    opposite = (1.0 + d[..., 0]) < 1e-12
    if opposite.any():
        # any axis perpendicular to u: cross with the basis vector least aligned with u
        uo = u[opposite]
        basis = np.eye(3)[np.argmin(np.abs(uo), axis=-1)]
        perp = np.cross(uo, basis)
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        q[opposite] = np.concatenate((np.zeros((len(uo), 1)), perp), axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_from_euler(angles: ArrayLike, order: str, *, degrees: bool = False) -> Array:
    """Quaternions (..., 4) from Euler angles (..., len(order)) through scipy.

    ``order`` is scipy's string: upper case intrinsic (``"ZXY"``: ``R = Rz·Rx·Ry``, as in BVH),
    lower case extrinsic.
    """
    angles = np.asarray(angles, dtype=np.float64)
    n = len(order)
    if angles.shape[-1:] != (n,):
        raise QuaternionError(f"expected angles of shape (..., {n}) for order {order!r}")
    flat = angles.reshape(-1, n)
    q = _scipy_rotation().from_euler(order, flat, degrees=degrees).as_quat(scalar_first=True)
    return q.reshape(angles.shape[:-1] + (4,))


def euler_from_quat(q: ArrayLike, order: str, *, degrees: bool = False) -> Array:
    """Euler angles (..., 3) in scipy's ``order`` (see :func:`quat_from_euler`) from quaternions."""
    q = np.asarray(q, dtype=np.float64)
    flat = q.reshape(-1, 4)
    with warnings.catch_warnings():  # gimbal lock: scipy warns, the rotation is still exact
        warnings.simplefilter("ignore", UserWarning)
        e = _scipy_rotation().from_quat(flat, scalar_first=True).as_euler(order, degrees=degrees)
    return e.reshape(q.shape[:-1] + (len(order),))


def quat_xyzw_from_wxyz(q: ArrayLike) -> Array:
    """Reorder (w, x, y, z) → (x, y, z, w), for formats such as glTF."""
    return np.roll(np.asarray(q, dtype=np.float64), -1, axis=-1)


def quat_wxyz_from_xyzw(q: ArrayLike) -> Array:
    """Reorder (x, y, z, w) → (w, x, y, z), for formats such as glTF."""
    return np.roll(np.asarray(q, dtype=np.float64), 1, axis=-1)

"""Joint limits: hinges, swing cones with a twist range, locked and free joints, Euler ranges.

One :class:`JointLimit` per joint, one :class:`JointLimits` per skeleton. Each limit knows

* :meth:`JointLimit.project`: the nearest allowed rotation (idempotent, continuous away from the
  singular poses named below, the identity on allowed rotations);
* :meth:`JointLimit.violation`: the geodesic angle [rad] between a rotation and its projection;
* :meth:`JointLimit.contains_direction`: whether a bone direction lies in the allowed (swing) area,
  which is what the Motion-Sphere draws as the KCA, so that what the editor enforces and what the
  sphere validates come from the same object.

Kinds (all rotations are local rotations relative to the rest pose, in the parent's frame):

``"free"``
    Anything goes (the pelvis root). ``project`` returns its input.
``"locked"``
    Only the identity (rigid hands, feet and head of the default humanoid).
``"hinge"``
    A turn by ``range[0] <= φ <= range[1]`` about a fixed unit ``axis`` (elbow, knee). The
    projection is exact: for ``q = (w, v)`` the nearest rotation about ``axis`` is
    ``normalize(w, (v·axis) axis)``, whose angle is then clamped (a wrapped angle goes to the
    bound nearer on the circle, which is the geodesically nearer one). Sideways bending and twist
    are removed.
``"cone"``
    Swing-twist about the bone axis ``b``, exactly as :meth:`motionsphere.JointSpec.rotation`:
    ``q = exp(θ1·a1 + θ2·a2) ⊗ exp(φ·σb)``, where ``a1, a2`` are orthonormal swing axes
    perpendicular to ``b`` (flexion and abduction), ``σ = ±1`` the sign of the twist DoF axis, and
    ``φ`` the twist. The swing is allowed inside the per-quadrant ellipse
    ``(θ1/A1±)² + (θ2/A2±)² <= 1`` of the chart ``(θ1, θ2)`` (the exponential map of the swing,
    an azimuthal equidistant map of bone directions around ``b``), with ``A1+`` used for
    ``θ1 >= 0`` and ``A1-`` for ``θ1 < 0`` (likewise ``A2±``). The twist is allowed in
    ``twist_range``. Projection: the closest point of the ellipse in the chart (Newton on the
    Lagrange parameter, van den Bergen, *Game Engine Gems 3* §10; the quadrant pieces meet with a
    common tangent, so the allowed area is convex and the per-quadrant closest point is the global
    one), and the twist clamped to the nearer bound on the circle.
``"euler"``
    Per-axis ranges on intrinsic Euler angles ``q = R(axes[0], e0) ⊗ R(axes[1], e1) ⊗ ...`` with
    axes ``±x, ±y, ±z`` (ASF/AMC limits). Decomposed with scipy, each angle clamped, recomposed;
    the two Euler triples of a rotation are both tried, and the one needing the smaller clamp is
    used. This is the engines' "pyramid" limit: simple, and not the exact nearest rotation.

Tolerances and singular poses:

* A rotation within :data:`INSIDE_TOL` (1e-9 rad) of the allowed set counts as inside: it is
  returned unchanged and its violation is 0. This makes ``project`` exactly idempotent in
  floating point.
* A swing of π (the bone reversed) is the singularity of swing-twist: there the twist is not
  defined (the twist is taken as 0, as :func:`motionsphere.rotations.swing_twist` does). Half-angles
  up to π are supported and tested as inside exactly, but a projection never lands closer than
  :data:`POLE_MARGIN` (1e-6 rad) to a swing of π, where the twist could not be recovered; near a
  half-angle of π the projection is therefore up to 1e-6 rad short of the exact boundary. Both
  chart points of a rotation with a swing near π (``θ`` and ``θ - 2π θ/|θ|``) are tried, so a
  shoulder just past 180° of flexion projects back to ≈180° of flexion, not to 60° of extension.
* A hinge given a half-turn about an axis perpendicular to its own has no nearest rotation about
  its axis (all are equally far); it projects to the clamp of angle 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._cache import memoized
from ..errors import InvalidJointName, MotionValueError, SkeletonMismatch
from ..skeleton import Skeleton, frozen_array

if TYPE_CHECKING:
    from ..humanoid import Humanoid, JointSpec

from .limit_kernels import (
    _INNER_MARGIN,
    _PERP_TOL,
    INSIDE_TOL,
    KINDS,
    POLE_MARGIN,
    Array,
    LimitViolation,
    _angle_between,
    _as_quaternions,
    _bone_direction,
    _circle_params,
    _cone_direction_distance,
    _ConeParams,
    _euler_direction_inside,
    _euler_run,
    _EulerSetup,
    _fmt_deg,
    _fmt_vec,
    _Group,
    _hinge_arc_distance,
    _HingeParams,
    _interval,
    _kernel_cone,
    _kernel_free,
    _kernel_hinge,
    _kernel_locked,
    _limit_allows,
    _stack,
    _stack_params,
    _vector,
)

__all__ = ["INSIDE_TOL", "KINDS", "POLE_MARGIN", "JointLimit", "JointLimits", "LimitViolation"]

# --- the joint limit -------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class JointLimit:
    """The allowed local rotations of one joint (see the module docstring for the kinds).

    Build one with :meth:`free`, :meth:`locked`, :meth:`hinge`, :meth:`cone` or :meth:`euler`.
    Vectors are unit (normalised on construction), in the parent's (joint rest) frame; angles are
    radians.

    Attributes
    ----------
    kind : {"free", "locked", "hinge", "cone", "euler"}
    bone_axis : ndarray, shape (3,), or None
        Rest direction of the bone (cone: the twist axis). Needed by :meth:`contains_direction`.
    axis : ndarray, shape (3,), or None
        Hinge axis; positive angles turn by the right-hand rule.
    range : ndarray, shape (2,), or None
        Hinge ``[lo, hi]`` [rad].
    a1, a2 : ndarray, shape (3,), or None
        Cone swing axes (flexion, abduction), orthonormal and perpendicular to ``bone_axis``.
    half_angles : ndarray, shape (4,), or None
        Cone half-angles ``(a1_pos, a1_neg, a2_pos, a2_neg)`` [rad] in ``[0, π]``: the largest swing
        about ``+a1``, ``-a1``, ``+a2``, ``-a2``.
    twist_range : ndarray, shape (2,), or None
        Cone twist ``[lo, hi]`` [rad] about ``twist_sign · bone_axis``.
    twist_sign : float
        ``+1`` or ``-1``: the twist DoF axis is ``twist_sign · bone_axis``.
    axes : ndarray, shape (n, 3), or None
        Euler axes, each ``±x, ±y`` or ``±z``, in composition order (``axes[0]`` outermost).
    ranges : ndarray, shape (n, 2), or None
        Euler ``[lo, hi]`` per axis [rad].
    """

    kind: str
    bone_axis: Array | None = None
    axis: Array | None = None
    range: Array | None = None
    a1: Array | None = None
    a2: Array | None = None
    half_angles: Array | None = None
    twist_range: Array | None = None
    twist_sign: float = 1.0
    axes: Array | None = None
    ranges: Array | None = None

    # --- construction -----------------------------------------------------------------------------

    def __post_init__(self) -> None:
        kind = self.kind
        if kind not in KINDS:
            raise MotionValueError(f"unknown joint-limit kind {kind!r}; valid: {', '.join(KINDS)}")
        if self.bone_axis is not None:
            object.__setattr__(self, "bone_axis", _vector(self.bone_axis, "bone_axis"))
        if kind == "hinge":
            if self.axis is None or self.range is None:
                raise MotionValueError("a hinge needs an axis and a range [lo, hi]")
            object.__setattr__(self, "axis", _vector(self.axis, "hinge axis"))
            object.__setattr__(self, "range", _interval(self.range, "hinge range"))
        elif kind == "cone":
            self._check_cone()
        elif kind == "euler":
            self._check_euler()
        if self.twist_sign not in (1.0, -1.0):
            raise MotionValueError(f"twist_sign must be +1 or -1, got {self.twist_sign!r}")
        object.__setattr__(self, "twist_sign", float(self.twist_sign))

    def _check_cone(self) -> None:
        if self.bone_axis is None or self.a1 is None or self.a2 is None or self.half_angles is None:
            raise MotionValueError("a cone needs bone_axis, a1, a2 and half_angles")
        b = self.bone_axis
        a1 = _vector(self.a1, "swing axis a1")
        a2 = _vector(self.a2, "swing axis a2")
        for name, a in (("a1", a1), ("a2", a2)):
            if abs(float(a @ b)) > _PERP_TOL:
                raise MotionValueError(
                    f"swing axis {name} {_fmt_vec(a)} is not perpendicular to the bone axis {_fmt_vec(b)} "
                    f"(angle {math.degrees(math.acos(min(1.0, abs(float(a @ b))))):.4g}°)"
                )
        if abs(float(a1 @ a2)) > _PERP_TOL:
            raise MotionValueError(
                f"swing axes a1 {_fmt_vec(a1)} and a2 {_fmt_vec(a2)} are not perpendicular"
            )
        try:
            half = np.asarray(self.half_angles, dtype=np.float64)
        except (TypeError, ValueError):
            raise MotionValueError(f"half_angles must be 4 numbers [rad], got {self.half_angles!r}") from None
        if half.shape != (4,):
            raise MotionValueError(
                f"half_angles must be (a1_pos, a1_neg, a2_pos, a2_neg) [rad], got shape {half.shape}"
            )
        if not np.isfinite(half).all() or (half < 0).any() or (half > math.pi + 1e-12).any():
            raise MotionValueError(f"half_angles must be in [0, π] rad, got {_fmt_deg(half)}")
        tr = (0.0, 0.0) if self.twist_range is None else self.twist_range
        object.__setattr__(self, "a1", a1)
        object.__setattr__(self, "a2", a2)
        object.__setattr__(self, "half_angles", frozen_array(np.minimum(half, math.pi)))
        object.__setattr__(self, "twist_range", _interval(tr, "twist_range"))

    def _check_euler(self) -> None:
        if self.axes is None or self.ranges is None:
            raise MotionValueError("an Euler limit needs axes (n, 3) and ranges (n, 2)")
        try:
            axes = np.asarray(self.axes, dtype=np.float64)
            ranges = np.asarray(self.ranges, dtype=np.float64)
        except (TypeError, ValueError):
            raise MotionValueError("Euler axes and ranges must be numeric arrays") from None
        axes = axes.reshape(-1, 3) if axes.ndim == 1 and axes.size == 3 else axes
        ranges = ranges.reshape(-1, 2) if ranges.ndim == 1 and ranges.size == 2 else ranges
        if axes.ndim != 2 or axes.shape[1] != 3 or not 1 <= len(axes) <= 3:
            raise MotionValueError(f"Euler axes must have shape (n, 3) with n in 1..3, got {axes.shape}")
        if ranges.shape != (len(axes), 2):
            raise MotionValueError(f"Euler ranges must have shape ({len(axes)}, 2), got {ranges.shape}")
        unit = []
        for i, a in enumerate(axes):
            a = _vector(a, f"Euler axis {i}")
            k = int(np.argmax(np.abs(a)))
            if abs(abs(a[k]) - 1.0) > 1e-9:
                raise MotionValueError(
                    f"Euler axis {i} {_fmt_vec(axes[i])} is not aligned with x, y or z: Euler limits take "
                    "±x, ±y, ±z axes of the joint frame (use a cone or a hinge for other axes)"
                )
            unit.append(np.sign(a[k]) * np.eye(3)[k])
        letters = [int(np.argmax(np.abs(a))) for a in unit]
        if len(set(letters)) != len(letters):
            raise MotionValueError(
                f"Euler axes must be distinct, got {''.join('xyz'[k] for k in letters)} "
                "(repeated axes such as XYX are not supported)"
            )
        for i, r in enumerate(ranges):
            _interval(r, f"Euler range {i}")
        object.__setattr__(self, "axes", frozen_array(np.array(unit)))
        object.__setattr__(self, "ranges", frozen_array(ranges))

    @classmethod
    def free(cls) -> JointLimit:
        """No limit (a root joint)."""
        return cls("free")

    @classmethod
    def locked(cls, bone_axis: ArrayLike | None = None) -> JointLimit:
        """Only the rest orientation; ``bone_axis`` (3,) is the rest direction, for
        :meth:`contains_direction`."""
        return cls("locked", bone_axis=None if bone_axis is None else np.asarray(bone_axis, dtype=float))

    @classmethod
    def hinge(
        cls, axis: ArrayLike, lo: float, hi: float, *, bone_axis: ArrayLike | None = None
    ) -> JointLimit:
        """A hinge turning by ``lo <= φ <= hi`` [rad] about ``axis`` (3,).

        ``bone_axis`` (3,) is the rest direction of the bone, needed by :meth:`contains_direction`.
        """
        return cls(
            "hinge",
            bone_axis=None if bone_axis is None else np.asarray(bone_axis, dtype=float),
            axis=np.asarray(axis, dtype=float),
            range=np.array([lo, hi], dtype=float),
        )

    @classmethod
    def cone(
        cls,
        bone_axis: ArrayLike,
        a1: ArrayLike,
        a2: ArrayLike,
        half_angles: ArrayLike,
        twist_range: ArrayLike = (0.0, 0.0),
        *,
        twist_axis: ArrayLike | None = None,
    ) -> JointLimit:
        """A swing cone with per-quadrant half-angles and a twist range (swing-twist about the bone).

        Parameters
        ----------
        bone_axis : array-like, shape (3,)
            Rest direction of the bone, the twist axis.
        a1, a2 : array-like, shape (3,)
            Swing axes (flexion, abduction): perpendicular to ``bone_axis`` and to each other.
        half_angles : array-like, shape (4,)
            ``(a1_pos, a1_neg, a2_pos, a2_neg)`` [rad] in ``[0, π]``: for a DoF range
            ``[lo, hi]`` about ``a1`` that is ``(hi, -lo, ...)``.
        twist_range : array-like, shape (2,)
            ``[lo, hi]`` [rad] of the twist; ``(0, 0)`` (the default) allows none, a span of 2π or
            more allows any.
        twist_axis : array-like, shape (3,), optional
            ``±bone_axis``: the axis twist angles are measured about (the "rotation" DoF axis).
        """
        b = _vector(bone_axis, "bone_axis")
        sign = 1.0
        if twist_axis is not None:
            t = _vector(twist_axis, "twist_axis")
            c = float(t @ b)
            if abs(abs(c) - 1.0) > _PERP_TOL:
                raise MotionValueError(f"twist_axis {_fmt_vec(t)} must be ± the bone axis {_fmt_vec(b)}")
            sign = 1.0 if c > 0 else -1.0
        return cls(
            "cone",
            bone_axis=b,
            a1=np.asarray(a1, dtype=float),
            a2=np.asarray(a2, dtype=float),
            half_angles=np.asarray(half_angles, dtype=float),
            twist_range=np.asarray(twist_range, dtype=float),
            twist_sign=sign,
        )

    @classmethod
    def euler(cls, axes: ArrayLike, ranges: ArrayLike, *, bone_axis: ArrayLike | None = None) -> JointLimit:
        """Per-axis ranges on intrinsic Euler angles: ``q = R(axes[0], e0) ⊗ R(axes[1], e1) ⊗ ...``.

        Parameters
        ----------
        axes : array-like, shape (n, 3)
            ``n`` in 1..3 distinct axes, each ``±x, ±y, ±z`` of the joint frame, in composition
            order, outermost first: ``[x, y, z]`` means ``q = Rx(e0)·Ry(e1)·Rz(e2)`` (scipy's
            intrinsic ``"XYZ"``). Converting a format's own convention (ASF/AMC) to this order is
            the reader's job. Axes not given are locked at 0.
        ranges : array-like, shape (n, 2)
            ``[lo, hi]`` [rad] per axis; infinite bounds (or a span of 2π) leave an axis free.
        bone_axis : array-like, shape (3,), optional
            Rest direction of the bone, for :meth:`contains_direction`.
        """
        return cls(
            "euler",
            bone_axis=None if bone_axis is None else np.asarray(bone_axis, dtype=float),
            axes=np.asarray(axes, dtype=float),
            ranges=np.asarray(ranges, dtype=float),
        )

    # --- kernel parameters --------------------------------------------------------------------------

    @cached_property
    def _params(self) -> Any:
        if self.kind == "hinge":
            lo, span = _circle_params(np.asarray(self.range))
            n = self.axis
            return _HingeParams(float(n[0]), float(n[1]), float(n[2]), float(lo), float(span))
        if self.kind == "cone":
            a1, a2, b = self.a1, self.a2, self.bone_axis
            lo, span = _circle_params(np.asarray(self.twist_range))
            h = self.half_angles
            return _ConeParams(
                tuple(float(c) for c in a1),
                tuple(float(c) for c in a2),
                tuple(float(c) for c in b),
                1.0 if float(np.cross(a1, a2) @ b) > 0 else -1.0,
                self.twist_sign,
                tuple(float(c) for c in h),
                float(h.max()),
                float(lo),
                float(span),
                float(h.min()) * (1.0 - _INNER_MARGIN),
            )
        return None

    @cached_property
    def _euler_setup(self) -> _EulerSetup:
        axes, ranges = self.axes, self.ranges
        letters = [int(np.argmax(np.abs(a))) for a in axes]
        rng = []
        for a, k, (lo, hi) in zip(axes, letters, ranges, strict=True):
            rng.append((lo, hi) if a[k] > 0 else (-hi, -lo))  # about -x by e is about +x by -e
        for k in range(3):
            if k not in letters:
                letters.append(k)
                rng.append((0.0, 0.0))
        lo, span = _circle_params(np.array(rng, dtype=float))
        hinge = None
        if len(axes) == 1:
            hinge = JointLimit.hinge(axes[0], ranges[0][0], ranges[0][1], bone_axis=self.bone_axis)
        parity = 1.0 if (letters[1] - letters[0]) % 3 == 1 else -1.0  # XYZ, YZX, ZXY: +1
        return _EulerSetup("".join("XYZ"[k] for k in letters), lo, span, parity, hinge)

    def _run(
        self, q: ArrayLike, want_violation: bool, want_projection: bool = True
    ) -> tuple[Array | None, Array | None]:
        """``(projection (..., 4) or None, violation (...) or None)``."""
        arr = _as_quaternions(q)
        if self.kind == "euler":
            return _euler_run(self, arr, want_violation)
        kernel = _KERNELS[self.kind]
        w, x, y, z = arr[..., 0], arr[..., 1], arr[..., 2], arr[..., 3]
        out, viol = kernel(w, x, y, z, self._params, want_violation)
        return (_stack(*out) if want_projection else None), viol

    # --- the API -------------------------------------------------------------------------------------

    def project(self, q: ArrayLike) -> Array:
        """The nearest allowed rotations.

        Parameters
        ----------
        q : array-like, shape (..., 4)
            Unit quaternions (w, x, y, z), local rotations of this joint.

        Returns
        -------
        ndarray, shape (..., 4)
            Allowed rotations, in the same hemisphere as the input (``q·q' >= 0``); rotations that
            are already allowed (within :data:`INSIDE_TOL`) come back unchanged.

        Raises
        ------
        QuaternionError
            For a wrong shape or NaN, infinite or zero quaternions.
        """
        return self._run(q, False)[0]

    def violation(self, q: ArrayLike) -> Array:
        """Geodesic angle [rad] between each rotation (..., 4) and its projection: shape (...), 0 inside."""
        return self._run(q, True, want_projection=False)[1]  # the projection is not stacked

    def _allows(self, q: Any, tol: float) -> NDArray[np.bool_]:
        """``violation(q) <= tol``, the same answer on every rotation, faster for a cone (see
        :func:`~.limit_kernels._limit_allows`); ``q`` (..., 4) or components ``(w, x, y, z)``."""
        return _limit_allows(self, q, tol)

    def contains_direction(self, d: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether bone directions lie in the allowed (swing) area, the Motion-Sphere's KCA.

        Parameters
        ----------
        d : array-like, shape (..., 3)
            Bone directions in the parent's frame (normalised here).
        tol : float
            Angular tolerance [rad]: the area is widened by it (the hinge's arc becomes a lune of
            half-width ``tol``; locked accepts directions within ``tol`` of the rest direction). For
            cones it is measured in the swing chart, which is exact radially from the rest
            direction and approximate sideways. 1e-9 rad is always added for round-off.

        Returns
        -------
        ndarray of bool, shape (...)

        Notes
        -----
        free: every direction. locked: the rest direction. hinge: the arc of directions the hinge
        reaches. cone: the per-quadrant ellipse (a direction is inside iff the swing taking the rest
        direction to it is allowed; the twist does not matter). euler: directions some in-range
        Euler angles reach, found by sampling 180 twists about the bone, so the boundary is resolved
        to about 1°.
        """
        dv = np.asarray(d, dtype=np.float64)
        if dv.ndim == 0 or dv.shape[-1] != 3:
            raise MotionValueError(f"directions must have shape (..., 3), got {dv.shape}")
        if not np.isfinite(dv).all():
            raise MotionValueError("directions must be finite")
        norm = np.linalg.norm(dv, axis=-1, keepdims=True)
        if (norm < 1e-12).any():
            raise MotionValueError("directions must be non-zero")
        if not (np.isfinite(tol) and tol >= 0):
            raise MotionValueError(f"tol must be a non-negative angle [rad], got {tol!r}")
        dv = dv / norm
        tol = float(tol) + 1e-9
        if self.kind == "free":
            return np.ones(dv.shape[:-1], dtype=bool)
        if self.bone_axis is None:
            raise MotionValueError(
                f"this {self.kind} limit has no bone_axis: pass bone_axis= when building it to ask "
                "about directions"
            )
        b = self.bone_axis
        if self.kind == "locked":
            return _angle_between(dv, b) <= tol
        if self.kind == "hinge":
            return _hinge_arc_distance(dv, b, self.axis, self.range) <= tol
        if self.kind == "cone":
            return _cone_direction_distance(dv, self) <= tol
        hinge = self._euler_setup.hinge
        if hinge is not None:
            return hinge.contains_direction(dv, tol - 1e-9)
        return _euler_direction_inside(dv, self, tol)

    # --- readable -----------------------------------------------------------------------------------

    def __repr__(self) -> str:
        if self.kind in ("free", "locked"):
            return f"JointLimit.{self.kind}()"
        if self.kind == "hinge":
            return f"JointLimit.hinge(axis={_fmt_vec(self.axis)}, range={_fmt_deg(self.range)})"
        if self.kind == "cone":
            h = _fmt_deg(self.half_angles)
            return (
                f"JointLimit.cone(bone={_fmt_vec(self.bone_axis)}, a1={_fmt_vec(self.a1)}, "
                f"a2={_fmt_vec(self.a2)}, half_angles(a1+,a1-,a2+,a2-)={h}, "
                f"twist={_fmt_deg(self.twist_range)} about {'+' if self.twist_sign > 0 else '-'}bone)"
            )
        axes = " ".join(("-" if a.sum() < 0 else "") + "xyz"[int(np.argmax(np.abs(a)))] for a in self.axes)
        return f"JointLimit.euler(axes='{axes}', ranges={_fmt_deg(self.ranges)})"


_KERNELS = {"free": _kernel_free, "locked": _kernel_locked, "hinge": _kernel_hinge, "cone": _kernel_cone}


# --- a whole skeleton --------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class JointLimits:
    """The limits of every joint of a skeleton, in the skeleton's joint order.

    Parameters
    ----------
    names : tuple of str, length J
        Joint names.
    limits : tuple of JointLimit, length J
    """

    names: tuple[str, ...]
    limits: tuple[JointLimit, ...]

    def __post_init__(self) -> None:
        names = tuple(self.names)
        limits = tuple(self.limits)
        if len(names) != len(limits):
            raise MotionValueError(f"{len(names)} joint names but {len(limits)} limits")
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise MotionValueError(f"joint names appear more than once: {', '.join(dup)}")
        for n, lim in zip(names, limits, strict=True):
            if not isinstance(lim, JointLimit):
                raise MotionValueError(f"limit of {n!r} must be a JointLimit, got {type(lim).__name__}")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "limits", limits)

    # --- construction -----------------------------------------------------------------------------

    @classmethod
    def from_humanoid(cls, model: Humanoid, *, anatomy: bool = False) -> JointLimits:
        """The limits of a humanoid's joints (its DoF and ranges, see ``humanoid.toml``); with
        ``anatomy``, of its anatomical range of motion (``Humanoid.anatomy``) instead.

        free → free; fixed → locked; hinge (1 DoF) → hinge; swing (2 swing DoF, e.g. the chest) →
        cone with the twist locked; ball (swing DoF + a twist about the bone) → cone. The cone's
        half-angles are ``(hi, -lo)`` of each swing DoF, so the cone in the DoF chart is exactly the
        per-quadrant ellipse through the DoF ranges.

        Raises
        ------
        MotionValueError
            For DoF this model cannot express: swing axes not perpendicular to the bone or to each
            other, a swing range that does not contain 0 or exceeds ±180°, three swing DoF.
        """
        specs = model.anatomy if anatomy else model.joints
        if cls is not JointLimits:
            return cls(model.skeleton.names, tuple(_limit_from_spec(spec) for spec in specs))
        return _humanoid_limits(model.skeleton.names, specs)

    @classmethod
    def from_euler_ranges(
        cls, skeleton: Skeleton, ranges: Mapping[str, tuple[ArrayLike, ArrayLike]]
    ) -> JointLimits:
        """Euler limits for some joints of a skeleton (ASF ``dof``/``limits``); the others are free.

        Parameters
        ----------
        skeleton : Skeleton
        ranges : mapping of joint name to (axes, ranges)
            ``axes`` (n, 3): ±x/±y/±z axes in composition order (``R = R(axes[0]) ⊗ ...``);
            ``ranges`` (n, 2): ``[lo, hi]`` per axis [rad].

        The bone axis of each joint (for :meth:`JointLimit.contains_direction`) is the direction to
        its first child (or end site).
        """
        if not isinstance(skeleton, Skeleton):
            raise MotionValueError(f"skeleton must be a Skeleton, got {type(skeleton).__name__}")
        limits: list[JointLimit] = [JointLimit.free()] * skeleton.num_joints
        for name, spec in ranges.items():
            j = skeleton.index(name)
            try:
                axes, rng = spec
            except (TypeError, ValueError):
                raise MotionValueError(f"limits of {name!r} must be (axes (n, 3), ranges (n, 2))") from None
            try:
                limits[j] = JointLimit.euler(axes, rng, bone_axis=_bone_direction(skeleton, j))
            except MotionValueError as e:
                raise MotionValueError(f"joint {name!r}: {e}") from None
        return cls(skeleton.names, tuple(limits))

    def with_limit(self, name: str, limit: JointLimit) -> JointLimits:
        """A copy with one joint's limit replaced."""
        j = self._index(name)
        limits = list(self.limits)
        limits[j] = limit
        return JointLimits(self.names, tuple(limits))

    # --- look-ups -----------------------------------------------------------------------------------

    def _index(self, name: str | int) -> int:
        if isinstance(name, int | np.integer):
            if not -len(self.names) <= name < len(self.names):
                raise InvalidJointName(str(name), self.names)
            return int(name) % len(self.names)
        try:
            return self.names.index(name)
        except ValueError:
            raise InvalidJointName(str(name), self.names) from None

    def __getitem__(self, name: str | int) -> JointLimit:
        return self.limits[self._index(name)]

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __contains__(self, name: object) -> bool:
        return name in self.names

    def items(self) -> Iterator[tuple[str, JointLimit]]:
        return zip(self.names, self.limits, strict=True)

    @property
    def kinds(self) -> dict[str, str]:
        """Joint name → kind."""
        return {n: lim.kind for n, lim in self.items()}

    def __repr__(self) -> str:
        counts: dict[str, int] = {}
        for lim in self.limits:
            counts[lim.kind] = counts.get(lim.kind, 0) + 1
        return f"JointLimits({len(self)} joints: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + ")"

    # --- vectorised ---------------------------------------------------------------------------------

    @cached_property
    def _groups(self) -> tuple[_Group, ...]:
        groups = []
        for kind in ("locked", "hinge", "cone"):
            idx = [j for j, lim in enumerate(self.limits) if lim.kind == kind]
            if idx:
                params = _stack_params([self.limits[j] for j in idx]) if kind in ("hinge", "cone") else None
                groups.append(_Group(kind, np.array(idx, dtype=np.int64), params))
        for j, lim in enumerate(self.limits):
            if lim.kind == "euler":
                groups.append(_Group("euler", np.array([j], dtype=np.int64), lim))
        return tuple(groups)

    def _rotations(self, local_rotations: Any) -> Array:
        rot = getattr(local_rotations, "local_rotations", None)
        if rot is not None:  # a Motion
            names = tuple(local_rotations.skeleton.names)
            if names != self.names:
                missing = sorted(set(self.names) ^ set(names))
                raise SkeletonMismatch(
                    "the motion's joints are not these limits' joints"
                    + (f" (differ: {', '.join(missing)})" if missing else " (same names, other order)")
                )
            return np.asarray(rot)
        arr = _as_quaternions(local_rotations, "local_rotations")
        if arr.ndim < 2 or arr.shape[-2] != len(self.names):
            raise MotionValueError(
                f"local rotations must have shape (..., {len(self.names)}, 4) for these {len(self.names)} "
                f"joints, got {arr.shape}"
            )
        return arr

    def _run(self, arr: Array, want_violation: bool) -> tuple[Array, Array | None]:
        out = arr.copy()
        viol = np.zeros(arr.shape[:-1]) if want_violation else None
        for g in self._groups:
            sub = arr[..., g.index, :]
            if g.kind == "euler":
                res, v = _euler_run(g.params, sub, want_violation)
            else:
                w, x, y, z = np.moveaxis(sub, -1, 0)
                comps, v = _KERNELS[g.kind](w, x, y, z, g.params, want_violation)
                res = _stack(*comps)
            out[..., g.index, :] = res
            if want_violation:
                viol[..., g.index] = v
        return out, viol

    def project(self, local_rotations: ArrayLike) -> Array:
        """Project every joint's rotation onto its limits, vectorised over frames and joints.

        Parameters
        ----------
        local_rotations : array-like, shape (..., J, 4)
            Local rotations (w, x, y, z) in these limits' joint order.

        Returns
        -------
        ndarray, shape (..., J, 4)
            Each joint's rotation through :meth:`JointLimit.project`.
        """
        return self._run(self._rotations(local_rotations), False)[0]

    def violations(self, motion_or_local_rotations: Any) -> Array:
        """Violation angles [rad], shape (..., J) (``(F, J)`` for a Motion); 0 where allowed.

        Accepts a Motion on a skeleton with these joint names (in this order) or rotations
        (..., J, 4).
        """
        return self._run(self._rotations(motion_or_local_rotations), True)[1]

    def violating(self, motion: Any, tol: float = 1e-9) -> list[LimitViolation]:
        """The joints that leave their limits by more than ``tol`` [rad] in some frame.

        Parameters
        ----------
        motion : Motion or array-like, shape (F, J, 4)
        tol : float
            Violations up to this angle [rad] are ignored (use e.g. ``radians(2)`` for sensor noise).

        Returns
        -------
        list of LimitViolation
            ``(joint, frames, max_angle)`` per violating joint, in joint order; ``str()`` of each
            is a readable line.
        """
        v = self.violations(motion)
        if v.ndim == 1:
            v = v[None]
        if v.ndim != 2:
            raise MotionValueError(
                f"violating() takes frames (F, J, 4), got rotations of shape {v.shape + (4,)}"
            )
        out = []
        for j, name in enumerate(self.names):
            frames = np.flatnonzero(v[:, j] > tol)
            if frames.size:
                out.append(LimitViolation(name, frames, float(v[frames, j].max())))
        return out


def _limit_from_spec(spec: JointSpec) -> JointLimit:
    """The JointLimit of one humanoid JointSpec (see :meth:`JointLimits.from_humanoid`)."""
    kind = spec.kind
    name = spec.name
    if kind == "free":
        return JointLimit.free()
    b = np.asarray(spec.bone_axis, dtype=float)
    if kind == "fixed":
        return JointLimit.locked(b)
    axes = np.asarray(spec.axes, dtype=float)
    lims = np.asarray(spec.limits, dtype=float)
    if kind == "hinge":
        return JointLimit.hinge(axes[0], lims[0, 0], lims[0, 1], bone_axis=b)
    twist = None
    for i, a in enumerate(axes):
        if abs(abs(float(a @ b)) - 1.0) < 1e-9:
            twist = i
            break
    swing = [i for i in range(len(spec.dof)) if i != twist]
    if len(swing) > 2:
        raise MotionValueError(
            f"joint {name!r}: {len(swing)} swing DoF {tuple(spec.dof[i] for i in swing)} cannot be a "
            "swing cone (at most two swing axes plus a twist about the bone)"
        )
    for i in swing:
        lo, hi = lims[i]
        if not lo <= 0.0 <= hi:
            raise MotionValueError(
                f"joint {name!r}: the range of {spec.dof[i]!r} {_fmt_deg(lims[i])} must contain 0 "
                "for a swing cone"
            )
        if hi > math.pi + 1e-9 or lo < -math.pi - 1e-9:
            raise MotionValueError(
                f"joint {name!r}: the range of {spec.dof[i]!r} {_fmt_deg(lims[i])} exceeds ±180°"
            )
    a1 = axes[swing[0]]
    h1 = (min(lims[swing[0], 1], math.pi), min(-lims[swing[0], 0], math.pi))
    if len(swing) == 2:
        a2 = axes[swing[1]]
        h2 = (min(lims[swing[1], 1], math.pi), min(-lims[swing[1], 0], math.pi))
    else:
        a2 = np.cross(b, a1)
        h2 = (0.0, 0.0)
    if twist is None:
        twist_range, twist_axis = (0.0, 0.0), b
    else:
        twist_range, twist_axis = lims[twist], axes[twist]
    try:
        return JointLimit.cone(b, a1, a2, (*h1, *h2), twist_range, twist_axis=twist_axis)
    except MotionValueError as e:
        raise MotionValueError(f"joint {name!r}: {e}") from None


@memoized(32)
def _humanoid_limits(names: tuple[str, ...], joints: tuple[JointSpec, ...]) -> JointLimits:
    """:meth:`JointLimits.from_humanoid`, built once per joint set.

    JointSpecs hash by identity and are immutable; humanoids of one config share theirs
    (``humanoid._joint_specs``), so every body size reuses one JointLimits (and its lazily built
    kernels). The key holds the specs, so their ids are never reused while cached.
    """
    return JointLimits(names, tuple(_limit_from_spec(spec) for spec in joints))

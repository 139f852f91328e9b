"""The kinematically constrained area (KCA) of each bone on the Motion-Sphere, and its complement (KUA).

A :class:`Region` is the set of swing points (bone directions in the parent's frame, see
:mod:`motionsphere.sphere.trajectory`) a joint allows: the **KCA** (kinematically constrained area,
where the joint's constraints let the bone be). Its complement on the sphere is the **KUA**
(kinematically unconstrained area: motion outside the constraints). A trajectory entering the KUA
is a violation. ("KCA"/"KUA" are the paper's names; the semantics here are allowed/forbidden, as
MOTION_SPHERE.md §1.7 infers them.)

``mode="anatomy"`` (default for validation)
    The KCA is the body's range of motion, ``Humanoid.anatomy`` (``[anatomy.X]`` in
    ``humanoid.toml``: AAOS ranges plus 10°, with the DoF the editing model locks — forearm
    pronation, wrists, ankles, neck, trunk rotation, the small sideways give of elbows and knees):
    the same :class:`~motionsphere.kinematics.limits.JointLimit` kinds, built the same way
    (``JointLimits.from_humanoid`` on those specs). Every rotation the editing limits allow is
    allowed here, so an edit within the editor's limits never fails validation.
``mode="limits"``
    The KCA is drawn from the very :class:`~motionsphere.kinematics.limits.JointLimit` objects the
    editor enforces (``JointLimits.from_humanoid(model)``, the cached instance
    ``kinematics.limit_modes.resolve_limits("humanoid", model)`` returns), so that enforcement and
    validation cannot disagree: a rotation is allowed by its limit **iff** its swing point is in
    the KCA (:meth:`Region.contains`, which *is* ``JointLimit.contains_direction``) and its twist
    is in :attr:`Region.twist_bounds`. Kinds:

    * ``free`` (the pelvis): the whole sphere; no twist bound.
    * ``locked`` (hands, feet): the rest axis alone; twist locked at 0.
    * ``hinge`` (elbows, knees): the arc ``{R(axis, φ)·v0 : φ in range}``, zero width; twist
      locked at 0 (exact for hinge axes perpendicular to the bone, as all of the humanoid's are).
    * ``cone`` (shoulders, hips, chest): the per-quadrant ellipse of the swing chart; the twist in
      the limit's ``twist_range`` (the chest's is locked at 0).

``mode="legacy"``
    The authors' fixed areas (MOTION_SPHERE.md §1.7), on the forearms and shanks only: a lune of
    ±4° of azimuth about the flexion meridian, from 0 to 132° of flexion. In the humanoid's
    anatomical frame the forearm flexes toward +X and the shank toward −X. Every other bone is
    unconstrained (the whole sphere), and no twist is checked.

**Distances.** :meth:`Region.outside_angle` is the angle [rad] from a point to its nearest KCA
point :meth:`Region.nearest` (0 inside). For locked, hinge and lune regions that point is the
exact nearest one, so the angle is the exact angular distance to the KCA. For cones the nearest
point is the limit's own projection (the closest point of the ellipse in the swing chart,
``JointLimit.project``): the angle is exact radially from the rest axis and an upper bound
sideways (where the chart stretches), and it is 0 exactly where ``contains`` is true.

**Sphere coordinates** (:meth:`Region.direction`, :meth:`Region.mask`): polar angle ``θ`` from
the rest axis ``v0`` and azimuth ``φ`` about it, measured from :attr:`Region.reference` (the
flexion direction of hinges and lunes, the positive first swing axis of cones), toward
``v0 × reference``: ``p = cos θ·v0 + sin θ·(cos φ·e0 + sin φ·e1)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MotionValueError
from ..humanoid import Humanoid
from ..kinematics.limits import INSIDE_TOL, JointLimit
from ..motion import Motion
from ..rotations import quat_apply, quat_between, quat_exp
from ..skeleton import frozen_array

__all__ = ["LEGACY_LUNE", "MODES", "Region", "cone_inside", "mode_limits", "mode_specs", "regions_for"]

Array = NDArray[np.float64]

#: The region modes.
MODES: tuple[str, ...] = ("anatomy", "limits", "legacy")

#: The authors' forearm/shank area: bone -> (flexion direction in the parent frame, half-width of
#: the lune [rad], largest flexion [rad]) — ±4° about the meridian, 0..132° (OpenIA ``getQuadPoints``).
LEGACY_LUNE: dict[str, tuple[tuple[float, float, float], float, float]] = {
    "r_lower_arm": ((1.0, 0.0, 0.0), math.radians(4.0), math.radians(132.0)),
    "l_lower_arm": ((1.0, 0.0, 0.0), math.radians(4.0), math.radians(132.0)),
    "r_lower_leg": ((-1.0, 0.0, 0.0), math.radians(4.0), math.radians(132.0)),
    "l_lower_leg": ((-1.0, 0.0, 0.0), math.radians(4.0), math.radians(132.0)),
}

_TWO_PI = 2.0 * math.pi


def _unit(v: ArrayLike) -> Array:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _angle(a: Array, b: Array) -> Array:
    """Angle [rad] between unit vectors (..., 3), accurate at 0 and π."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    return np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


def _points(points: ArrayLike) -> Array:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise MotionValueError(f"points must have shape (..., 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise MotionValueError("points must be finite")
    n = np.linalg.norm(p, axis=-1, keepdims=True)
    if (n < 1e-12).any():
        raise MotionValueError("points must be non-zero directions")
    return p / n


def _perpendicular(b: Array) -> Array:
    """A direction perpendicular to b: world +X (made perpendicular), else +Z."""
    return np.array([1.0, 0.0, 0.0]) if abs(float(b[0])) < 0.9 else np.array([0.0, 0.0, 1.0])


def _arc_nearest(p: Array, b: Array, e: Array, tmax: float) -> tuple[Array, Array]:
    """Nearest points (..., 3) of the great-circle arc ``cos t·b + sin t·e``, t in [0, tmax] (tmax <= π),
    to points p (..., 3), and the angles to them [rad].

    The foot of the perpendicular on the great circle where it falls on the arc, else the nearer
    end (on a great circle the distance grows with the circular angle from the foot).
    """
    t = np.arctan2(p @ e, p @ b)
    foot = np.cos(t)[..., None] * b + np.sin(t)[..., None] * e
    end = math.cos(tmax) * b + math.sin(tmax) * e
    d0 = _angle(p, np.broadcast_to(b, p.shape))
    d1 = _angle(p, np.broadcast_to(end, p.shape))
    on = (t >= 0.0) & (t <= tmax)
    near = np.where(on[..., None], foot, np.where((d0 <= d1)[..., None], b, end))
    dist = np.where(on, _angle(p, foot), np.minimum(d0, d1))
    return near, dist


@dataclass(frozen=True, eq=False)
class Region:
    """The KCA of one bone (the KUA is its complement); see the module docstring.

    Attributes
    ----------
    bone : str
        The humanoid segment.
    limit : JointLimit or None
        The joint limit the KCA is drawn from (``"anatomy"``, ``"limits"``); ``None`` in legacy mode.
    mode : {"anatomy", "limits", "legacy"}
    rest_axis : ndarray, shape (3,)
        ``v0``, the bone's rest direction in the parent frame (the sphere's pole).
    reference : ndarray, shape (3,)
        The azimuth-0 direction, perpendicular to ``rest_axis``.
    lune : (float, float) or None
        Legacy mode, forearms and shanks: ``(half_width, max_flexion)`` [rad] of the lune about
        the meridian toward ``reference``.
    """

    bone: str
    limit: JointLimit | None
    mode: str
    rest_axis: Array | None = None
    reference: Array | None = None
    lune: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise MotionValueError(f"unknown region mode {self.mode!r}; valid: {', '.join(MODES)}")
        lim = self.limit
        if lim is not None and not isinstance(lim, JointLimit):
            raise MotionValueError(f"limit must be a JointLimit or None, got {type(lim).__name__}")
        b = self.rest_axis
        if b is None:
            b = lim.bone_axis if lim is not None and lim.bone_axis is not None else (0.0, 0.0, 1.0)
        b = _unit(b)
        ref = self.reference
        if ref is None:
            if lim is not None and lim.kind == "hinge":
                ref = np.cross(lim.axis, b)
            elif lim is not None and lim.kind == "cone":
                ref = np.cross(lim.a1, b)
            if ref is None or np.linalg.norm(ref) < 1e-9:
                ref = _perpendicular(b)
        ref = np.asarray(ref, dtype=np.float64)
        ref = ref - (ref @ b) * b
        if np.linalg.norm(ref) < 1e-9:
            raise MotionValueError("the region's reference direction must not be parallel to its rest axis")
        object.__setattr__(self, "rest_axis", frozen_array(b))
        object.__setattr__(self, "reference", frozen_array(_unit(ref)))
        if self.lune is not None:
            w, tmax = (float(x) for x in self.lune)
            if not (0.0 <= w < math.pi and 0.0 <= tmax <= math.pi):
                raise MotionValueError(
                    f"lune (half_width, max_flexion) must be angles [rad] in [0, π], got {self.lune}"
                )
            object.__setattr__(self, "lune", (w, tmax))

    # --- what it is --------------------------------------------------------------------------------

    @property
    def kind(self) -> str:
        """``"free"``, ``"locked"``, ``"hinge"``, ``"cone"``, ``"euler"`` or ``"lune"`` (legacy)."""
        if self.lune is not None:
            return "lune"
        return "free" if self.limit is None else self.limit.kind

    @property
    def frame(self) -> Array:
        """Columns ``(e0, e1, v0)`` (3, 3): azimuth 0, azimuth 90°, pole."""
        b, e0 = self.rest_axis, self.reference
        return np.stack((e0, np.cross(b, e0), b), axis=1)

    @property
    def has_twist_dof(self) -> bool:
        """Whether the joint can twist (a cone whose twist range is not a single value)."""
        lim = self.limit
        return bool(lim is not None and lim.kind == "cone" and lim.twist_range[1] > lim.twist_range[0])

    @property
    def twist_bounds(self) -> tuple[float, float] | None:
        """Allowed twist ``(lo, hi)`` [rad] about the trajectory's twist axis; ``None`` = any.

        Cones: the limit's ``twist_range`` (about ``twist_sign · v0``, the twist DoF axis);
        hinges and locked joints: ``(0, 0)``; free and legacy regions: ``None``.
        """
        lim = self.limit
        if lim is None or lim.kind in ("free", "euler"):
            return None
        if lim.kind == "cone":
            lo, hi = (float(x) for x in lim.twist_range)
            return None if not hi - lo < _TWO_PI else (lo, hi)
        return (0.0, 0.0)

    def twist_excess(self, twist: ArrayLike) -> Array:
        """Angle [rad] by which twists (...,) leave :attr:`twist_bounds` on the circle; 0 inside.

        Values up to ``INSIDE_TOL`` (1e-9 rad, the limits' own round-off allowance) count as 0.
        """
        t = np.asarray(twist, dtype=np.float64)
        d = np.abs(np.remainder(t - self.clamp_twist(t) + math.pi, _TWO_PI) - math.pi)
        return np.where(d <= INSIDE_TOL, 0.0, d)

    def clamp_twist(self, twist: ArrayLike) -> Array:
        """Twists (...,) [rad] clamped into :attr:`twist_bounds`, an angle outside going to the bound
        nearer on the circle (as ``JointLimit.project`` clamps it); unchanged inside or unbounded."""
        t = np.asarray(twist, dtype=np.float64)
        bounds = self.twist_bounds
        if bounds is None:
            return t.copy()
        lo, hi = bounds
        span = hi - lo
        d = np.mod(t - lo, _TWO_PI)
        return np.where(d <= span, t, np.where(d - span <= _TWO_PI - d, hi, lo))

    # --- membership and distance ---------------------------------------------------------------------

    def contains(self, points: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether swing points (..., 3) lie in the KCA (widened by ``tol`` [rad]).

        In limits mode this is ``limit.contains_direction(points, tol)`` itself; in legacy mode
        ``outside_angle(points) <= tol`` (plus 1e-9 rad for round-off, as the limits add).
        """
        p = _points(points)
        if not (np.isfinite(tol) and tol >= 0):
            raise MotionValueError(f"tol must be a non-negative angle [rad], got {tol!r}")
        if self.limit is not None:
            return self.limit.contains_direction(p, tol)
        if self.lune is None:
            return np.ones(p.shape[:-1], dtype=bool)
        return self._lune_outside(p) <= tol + 1e-9

    def nearest(self, points: ArrayLike) -> Array:
        """The KCA point (..., 3) nearest each swing point (the point itself when inside).

        Hinges and lunes: the exact nearest point. Cones: the direction of the limit's projection
        of the swing (``JointLimit.project``). Locked: the rest axis.
        """
        return self._nearest(_points(points))

    def outside_angle(self, points: ArrayLike) -> Array:
        """Angular distance [rad] from swing points (..., 3) to the KCA; 0 inside (see module docs)."""
        return self._outside(_points(points))

    def _nearest(self, p: Array) -> Array:
        kind = self.kind
        b = self.rest_axis
        if kind == "free":
            return p.copy()
        if kind == "locked":
            return np.broadcast_to(b, p.shape).copy()
        if kind == "hinge":
            return self._hinge_nearest(p)
        if kind == "lune":
            return self._lune_nearest(p)
        return self._projected(p)[0]

    def _projected(self, p: Array) -> tuple[Array, NDArray[np.bool_]]:
        """Cones (and Euler limits): the direction of the limit's projection of the swing taking the
        rest axis to p, computed only where p is outside; and the outside mask."""
        out = p.copy()
        outside = ~self.limit.contains_direction(p)
        if outside.any():
            sub = p[outside]
            q = self.limit.project(quat_between(np.broadcast_to(self.rest_axis, sub.shape), sub))
            out[outside] = quat_apply(q, self.rest_axis)
        return out, outside

    def _outside(self, p: Array) -> Array:
        kind = self.kind
        if kind == "free":
            return np.zeros(p.shape[:-1])
        if kind == "lune":
            d = self._lune_outside(p)
        elif kind == "locked":
            d = _angle(p, np.broadcast_to(self.rest_axis, p.shape))
        elif kind == "hinge":
            d = _angle(p, self._hinge_nearest(p))
        else:
            near, outside = self._projected(p)
            d = np.zeros(p.shape[:-1])
            d[outside] = _angle(p[outside], near[outside])
        return np.where(d <= INSIDE_TOL, 0.0, d)

    # --- hinge -----------------------------------------------------------------------------------------

    @property
    def _hinge_frame(self) -> tuple[Array, Array, Array, float, float, float]:
        lim = self.limit
        n, b = lim.axis, self.rest_axis
        bn = float(b @ n)
        bp = b - bn * n  # the arc's radius vector (perpendicular to the axis)
        lo, hi = (float(x) for x in lim.range)
        return n, bp, np.cross(n, bp), bn, lo, hi - lo

    def _hinge_nearest(self, p: Array) -> Array:
        """Nearest point of the arc ``R(n, φ)·b``, φ in range (the limits' own arc distance)."""
        n, bp, nbp, bn, lo, span = self._hinge_frame
        # azimuth of p about n from bp: (bp × p_perp)·n = p·(n × bp), p_perp·bp = p·bp
        phi = np.arctan2(p @ nbp, p @ bp)
        if span < _TWO_PI:
            d = np.mod(phi - lo, _TWO_PI)
            phi = np.where(d <= span, phi, np.where(d - span <= _TWO_PI - d, lo + span, lo))
        c, s = np.cos(phi)[..., None], np.sin(phi)[..., None]
        return bn * n + c * bp + s * nbp

    # --- legacy lune ---------------------------------------------------------------------------------

    def _polar(self, p: Array) -> tuple[Array, Array]:
        e0, e1, b = self.frame.T
        x, y, z = p @ e0, p @ e1, p @ b
        return np.arctan2(np.hypot(x, y), z), np.arctan2(y, x)

    def _lune_pieces(self, p: Array) -> tuple[Array, Array]:
        """Distances (3, ...) to the lune's three edges and the nearest point (3, ..., 3) on each."""
        w, tmax = self.lune
        e0, e1, b = self.frame.T
        _, phi = self._polar(p)
        dists, near = [], []
        for side in (w, -w):
            e = math.cos(side) * e0 + math.sin(side) * e1
            q, d = _arc_nearest(p, b, e, tmax)
            dists.append(d)
            near.append(q)
        pc = np.clip(phi, -w, w)
        q = math.cos(tmax) * b + math.sin(tmax) * (np.cos(pc)[..., None] * e0 + np.sin(pc)[..., None] * e1)
        dists.append(_angle(p, q))
        near.append(q)
        return np.stack(dists), np.stack(near)

    def _lune_inside(self, p: Array) -> NDArray[np.bool_]:
        w, tmax = self.lune
        theta, phi = self._polar(p)
        return (theta <= tmax) & ((np.abs(phi) <= w) | (theta <= 1e-12))

    def _lune_outside(self, p: Array) -> Array:
        d, _ = self._lune_pieces(p)
        return np.where(self._lune_inside(p), 0.0, d.min(axis=0))

    def _lune_nearest(self, p: Array) -> Array:
        d, q = self._lune_pieces(p)
        k = np.argmin(d, axis=0)
        best = np.take_along_axis(q, k[None, ..., None], axis=0)[0]
        return np.where(self._lune_inside(p)[..., None], p, best)

    # --- drawing -------------------------------------------------------------------------------------

    def direction(self, theta: ArrayLike, phi: ArrayLike) -> Array:
        """Unit points (..., 3) at polar angle ``theta`` and azimuth ``phi`` [rad] (broadcast)."""
        t = np.asarray(theta, dtype=np.float64)[..., None]
        f = np.asarray(phi, dtype=np.float64)[..., None]
        e0, e1, b = self.frame.T
        return np.cos(t) * b + np.sin(t) * (np.cos(f) * e0 + np.sin(f) * e1)

    def boundary(self, n: int = 256) -> list[Array]:
        """The KCA's edge as closed polylines on the unit sphere, each (N, 3) with last == first.

        free: none (``[]``). locked: the rest axis, ``[[v0, v0]]``. hinge: the arc out and back.
        cone: the ellipse of the swing chart, ``n`` segments. lune: its three edges. euler: none
        (not drawn; use :meth:`mask`).
        """
        if not isinstance(n, int | np.integer) or n < 4:
            raise MotionValueError(f"n must be an integer >= 4, got {n!r}")
        kind = self.kind
        b = self.rest_axis
        if kind in ("free", "euler"):
            return []
        if kind == "locked":
            return [np.stack((b, b))]
        if kind == "hinge":
            lim = self.limit
            lo, hi = (float(x) for x in lim.range)
            if not hi - lo < _TWO_PI:
                phi = np.linspace(0.0, _TWO_PI, n + 1)
            else:
                half = np.linspace(lo, hi, n // 2 + 1)
                phi = np.concatenate((half, half[-2::-1]))
            return [quat_apply(quat_exp(phi[:, None] * lim.axis), b)]
        if kind == "cone":
            lim = self.limit
            t = np.linspace(0.0, _TWO_PI, n + 1)
            c, s = np.cos(t), np.sin(t)
            h1p, h1n, h2p, h2n = (float(x) for x in lim.half_angles)
            c1 = c * np.where(c >= 0, h1p, h1n)
            c2 = s * np.where(s >= 0, h2p, h2n)
            pts = quat_apply(quat_exp(c1[:, None] * lim.a1 + c2[:, None] * lim.a2), b)
            pts[-1] = pts[0]
            return [pts]
        w, tmax = self.lune
        k = max(2, n // 3)
        theta = np.linspace(0.0, tmax, k)
        up = self.direction(theta, w)
        cap = self.direction(tmax, np.linspace(w, -w, k)[1:])
        down = self.direction(theta[::-1][1:], -w)
        return [np.concatenate((up, cap, down))]

    def mask(self, step_deg: float = 2.0, *, tol_deg: float | None = None) -> tuple[Array, Array, NDArray]:
        """A (θ, φ) raster of the KCA about the rest axis, for drawing (the authors' 2° cells).

        Parameters
        ----------
        step_deg : float
            Cell size [deg] in θ and φ (OpenIA: 2°).
        tol_deg : float, optional
            A cell is inside when its centre is within this angle of the KCA; default half a step,
            so that zero-width areas (hinge arcs, the locked rest axis) show as a band one cell
            wide.

        Returns
        -------
        theta : ndarray, shape (T,)
            Cell-centre polar angles from the rest axis [rad], in (0, π).
        phi : ndarray, shape (P,)
            Cell-centre azimuths from :attr:`reference` [rad], in (0, 2π).
        inside : ndarray of bool, shape (T, P)
        """
        try:
            step = float(step_deg)
        except (TypeError, ValueError):
            raise MotionValueError(f"step_deg must be a number [deg], got {step_deg!r}") from None
        if not 0.05 <= step <= 90.0:
            raise MotionValueError(f"step_deg must be between 0.05 and 90 degrees, got {step_deg!r}")
        tol = math.radians(0.5 * step if tol_deg is None else float(tol_deg))
        nt = int(math.ceil(180.0 / step - 1e-9))
        npf = int(math.ceil(360.0 / step - 1e-9))
        theta = (np.arange(nt) + 0.5) * (math.pi / nt)
        phi = (np.arange(npf) + 0.5) * (_TWO_PI / npf)
        pts = self.direction(theta[:, None], phi[None, :])
        return theta, phi, self._outside(pts) <= tol + 1e-9

    def __repr__(self) -> str:
        if self.kind == "lune":
            w, tmax = self.lune
            return f"Region({self.bone}: legacy lune ±{math.degrees(w):g}°, 0..{math.degrees(tmax):g}°)"
        return f"Region({self.bone}: {self.mode}, {self.limit!r})"


def regions_for(motion_or_model: Motion | Humanoid | Any, *, mode: str = "anatomy") -> dict[str, Region]:
    """The KCA of every segment of the humanoid.

    Parameters
    ----------
    motion_or_model : Motion or Humanoid
        A motion on the humanoid (its model is taken from its metadata) or the humanoid itself.
    mode : {"anatomy", "limits", "legacy"}
        See the module docstring.

    Returns
    -------
    dict of str to Region
        In skeleton order.
    """
    from .trajectory import humanoid_motion

    if mode not in MODES:
        raise MotionValueError(f"unknown region mode {mode!r}; valid: {', '.join(MODES)}")
    if isinstance(motion_or_model, Humanoid):
        model = motion_or_model
    elif isinstance(motion_or_model, Motion):
        _, model = humanoid_motion(motion_or_model)
    else:
        raise MotionValueError(f"expected a Motion or a Humanoid, got {type(motion_or_model).__name__}")
    limits = mode_limits(model, mode)
    out = {}
    for spec in model.joints:
        name = spec.name
        if limits is not None:
            out[name] = Region(name, limits[name], mode, rest_axis=spec.bone_axis)
        elif name in LEGACY_LUNE:
            ref, w, tmax = LEGACY_LUNE[name]
            out[name] = Region(name, None, mode, rest_axis=spec.bone_axis, reference=ref, lune=(w, tmax))
        else:
            out[name] = Region(name, None, mode, rest_axis=spec.bone_axis)
    return out


def mode_specs(model: Humanoid, mode: str) -> tuple[Any, ...]:
    """The JointSpecs a mode's areas come from: the anatomical ones, else the editing ones."""
    return model.anatomy if mode == "anatomy" else model.joints


def mode_limits(model: Humanoid, mode: str) -> Any:
    """The JointLimits of a mode (cached per joint set), or None for the legacy lunes."""
    if mode == "legacy":
        return None
    if mode == "limits":
        from ..kinematics.limit_modes import resolve_limits

        return resolve_limits("humanoid", model)
    from ..kinematics.limits import JointLimits

    return JointLimits.from_humanoid(model, anatomy=True)


def cone_inside(d: NDArray[np.float64], limits: list) -> NDArray[np.bool_]:
    """Directions (F, K, 3) whose swing chart point lies inside its cone's per-quadrant ellipse
    (a subset of ``contains_direction``: what it passes is inside, the rest is checked exactly)."""
    b = np.stack([lim.bone_axis for lim in limits])
    a1 = np.stack([lim.a1 for lim in limits])
    a2 = np.stack([lim.a2 for lim in limits])
    half = np.stack([lim.half_angles for lim in limits])  # (K, 4): a1+, a1-, a2+, a2-
    dx, dy, dz = np.moveaxis(d, -1, 0).copy()  # component-major: contiguous (F, K) each
    bx, by, bz = b.T
    cx = by * dz - bz * dy  # b × d
    cy = bz * dx - bx * dz
    cz = bx * dy - by * dx
    sv = np.sqrt(cx * cx + cy * cy + cz * cz)
    alpha = np.arctan2(sv, dx * bx + dy * by + dz * bz)
    k = alpha / np.maximum(sv, 1e-300)
    th1 = (cx * a1[:, 0] + cy * a1[:, 1] + cz * a1[:, 2]) * k
    th2 = (cx * a2[:, 0] + cy * a2[:, 1] + cz * a2[:, 2]) * k
    # 1 / half-angle per quadrant; a zero half-angle admits only 0 there (inf · 0 is taken as 0)
    with np.errstate(divide="ignore"):
        inv = 1.0 / half
    ra = th1 * np.where(th1 >= 0.0, inv[:, 0], inv[:, 1])
    rb = th2 * np.where(th2 >= 0.0, inv[:, 2], inv[:, 3])
    ra = np.where(th1 == 0.0, 0.0, ra)
    rb = np.where(th2 == 0.0, 0.0, rb)
    return ra * ra + rb * rb < 1.0 - 1e-12

"""The hinge plane a limb's lower bone turns in, fitted robustly (the elbows' and knees' functional
calibration, :mod:`.calibration`, is built on it).

A motion on the humanoid has, for each elbow and knee, the lower bone's direction in the upper
bone's frame, ``d(t) = (G_upper⁻¹ ⊗ G_lower)(t) · b`` (``b`` the bone's rest axis). A hinge keeps
``d`` on one plane through ``b`` — the humanoid's is the plane ⟂ its hinge axis ``h``.

**The fit** (:func:`fit_hinge`) is a robust great-circle fit: over frames bent more than
``min_bend_deg`` (default 15°), the plane through ``b`` minimising ``Σ w (n·d)²`` with ``n ⟂ b``
(a 2 × 2 eigenproblem), reweighted with Tukey's biweight (scale 1.4826 · MAD, at least 0.5°) until
it settles, so that windows of bad frames do not drag it. The sign of ``n`` makes the limb flex
positively about it. A small-circle fit (``j · (d − b) = 0``, the same weights) gives the axis'
tilt, reported only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionValueError
from ..rotations import quat_apply, quat_conjugate, quat_from_axis_angle, quat_multiply

if TYPE_CHECKING:
    from ..humanoid import Humanoid

__all__ = ["LIMBS", "HingeFit", "fit_hinge", "fit_plane", "fitted_meridian", "lower_directions"]

Array = NDArray[np.float64]

#: Each limb: (upper segment, hinge segment, end segment).
LIMBS: Mapping[str, tuple[str, str, str]] = MappingProxyType(
    {
        "r_arm": ("r_upper_arm", "r_lower_arm", "r_hand"),
        "l_arm": ("l_upper_arm", "l_lower_arm", "l_hand"),
        "r_leg": ("r_upper_leg", "r_lower_leg", "r_foot"),
        "l_leg": ("l_upper_leg", "l_lower_leg", "l_foot"),
    }
)

MIN_FRAMES = 10  # bent frames needed for a fit
_MIN_SPREAD_DEG = 5.0  # the bent directions must spread this much (RMS about their mean) [deg]
_MIN_SCALE = math.radians(0.5)  # smallest robust scale of the residuals [rad]
_TUKEY_C = 4.685


@dataclass(frozen=True)
class HingeFit:
    """The fitted hinge plane of one limb (one recording, or pooled over a session).

    Attributes
    ----------
    limb : str
        ``"r_arm"``, ``"l_arm"``, ``"r_leg"`` or ``"l_leg"``.
    turn_deg : float
        Angle [deg] about the bone axis from the humanoid's hinge axis to the fitted plane's normal.
    tilt_deg : float
        Small-circle fit: the angle [deg] of the lower bone's best turning axis out of the plane
        ⟂ the bone (0 for a hinge; reported, not applied).
    p95_deg, rms_deg : float
        95th percentile and robust RMS [deg] of the bent frames' distance from the fitted plane.
    frames : int
        Bent frames used.
    inliers : float
        Fraction of them the robust fit kept (non-zero weight).
    max_bend_deg : float
        Largest bend of the limb over those frames [deg].
    """

    limb: str
    turn_deg: float
    tilt_deg: float
    p95_deg: float
    rms_deg: float
    frames: int
    inliers: float
    max_bend_deg: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "limb": self.limb,
            "turn_deg": round(self.turn_deg, 4),
            "tilt_deg": round(self.tilt_deg, 4),
            "p95_deg": round(self.p95_deg, 4),
            "rms_deg": round(self.rms_deg, 4),
            "frames": int(self.frames),
            "inliers": round(self.inliers, 4),
            "max_bend_deg": round(self.max_bend_deg, 4),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "hinge fit") -> HingeFit:
        try:
            return cls(
                limb=limb_name(d["limb"], where),
                turn_deg=number(d["turn_deg"], f"{where}.turn_deg"),
                tilt_deg=number(d.get("tilt_deg", 0.0), f"{where}.tilt_deg"),
                p95_deg=number(d.get("p95_deg", 0.0), f"{where}.p95_deg"),
                rms_deg=number(d.get("rms_deg", 0.0), f"{where}.rms_deg"),
                frames=int(number(d.get("frames", 0), f"{where}.frames")),
                inliers=number(d.get("inliers", 1.0), f"{where}.inliers"),
                max_bend_deg=number(d.get("max_bend_deg", 0.0), f"{where}.max_bend_deg"),
            )
        except KeyError as e:
            raise MotionValueError(f"{where}: missing {e.args[0]!r}") from None
        except TypeError:
            raise MotionValueError(f"{where}: expected a table of numbers, got {type(d).__name__}") from None


def lower_directions(global_rotations: Array, model: Humanoid, limb: str) -> Array:
    """The hinge bone's rest axis seen from the upper bone, per frame: ``d(t)`` (F, 3), unit."""
    upper, hinge, _ = LIMBS[limb]
    sk = model.skeleton
    rel = quat_multiply(
        quat_conjugate(global_rotations[:, sk.index(upper)]), global_rotations[:, sk.index(hinge)]
    )
    b = np.asarray(model.joint(hinge).bone_axis, dtype=np.float64)
    return quat_apply(rel, np.broadcast_to(b, rel.shape[:-1] + (3,)))


def hinge_frame(model: Humanoid, limb: str) -> tuple[Array, Array, Array]:
    """``(b, h, k)``: the hinge bone's rest axis, the humanoid's hinge axis, and ``k = b × h``."""
    spec = model.joint(LIMBS[limb][1])
    b = np.asarray(spec.bone_axis, dtype=np.float64)
    h = np.asarray(spec.axes[0], dtype=np.float64)
    h = h - (h @ b) * b
    h /= np.linalg.norm(h)
    return b, h, np.cross(b, h)


def tukey(r: Array) -> Array:
    """Tukey's biweight (F,) of residuals (F,), scale 1.4826 · MAD (at least 0.5°)."""
    scale = max(1.4826 * float(np.median(np.abs(r))), _MIN_SCALE)
    u = r / (_TUKEY_C * scale)
    return np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)


def _plane_normal(x: Array, y: Array, w: Array) -> tuple[float, float]:
    """``(cos α, sin α)`` minimising ``Σ w (cos α·x + sin α·y)²`` (the smallest eigenvector)."""
    m = np.array([[np.sum(w * x * x), np.sum(w * x * y)], [np.sum(w * x * y), np.sum(w * y * y)]])
    _, vecs = np.linalg.eigh(m)
    return float(vecs[0, 0]), float(vecs[1, 0])


def fit_hinge(
    directions: Array | Sequence[Array],
    model: Humanoid,
    limb: str,
    *,
    min_bend_deg: float = 15.0,
    iterations: int = 30,
) -> HingeFit | None:
    """Robust fit of the plane a limb's lower bone turns in (see the module docstring).

    Parameters
    ----------
    directions : ndarray (F, 3), or a sequence of them
        ``d(t)`` from :func:`lower_directions` (several recordings are pooled).
    model : Humanoid
    limb : str
        A key of :data:`LIMBS`.
    min_bend_deg : float
        Frames bent less than this are left out [deg].
    iterations : int
        Most reweighting steps.

    Returns
    -------
    HingeFit or None
        None when fewer than 10 frames are bent or they do not spread enough (5° RMS) to show a
        plane.
    """
    if limb not in LIMBS:
        raise MotionValueError(f"unknown limb {limb!r}; valid: {', '.join(LIMBS)}")
    parts = [directions] if isinstance(directions, np.ndarray) else list(directions)
    d = np.concatenate([np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in parts]) if parts else None
    b, h, _ = hinge_frame(model, limb)
    found = fit_plane(np.zeros((0, 3)) if d is None else d, b, h, min_bend_deg=min_bend_deg,
                      iterations=iterations)  # fmt: skip
    if found is None:
        return None
    n, bent, w = found
    bend = np.arctan2(np.linalg.norm(np.cross(bent, b), axis=-1), bent @ b)
    dist = np.degrees(np.abs(np.arcsin(np.clip(bent @ n, -1.0, 1.0))))
    rms = float(np.sqrt(np.sum(w * dist**2) / max(np.sum(w), 1e-12)))
    return HingeFit(
        limb=limb,
        turn_deg=math.degrees(math.atan2(float(np.cross(h, n) @ b), float(h @ n))),
        tilt_deg=_small_circle_tilt(bent, b, n, w),
        p95_deg=float(np.percentile(dist, 95)),
        rms_deg=rms,
        frames=int(len(bent)),
        inliers=float((w > 0).mean()),
        max_bend_deg=float(np.degrees(bend.max())),
    )


def fit_plane(
    directions: Array,
    rest_axis: Array,
    hinge_axis: Array,
    *,
    min_bend_deg: float = 15.0,
    iterations: int = 30,
) -> tuple[Array, Array, Array] | None:
    """The plane through ``rest_axis`` that directions (F, 3) of a bending bone lie in, robustly.

    Returns ``(n, bent, w)``: the plane's unit normal (⟂ the rest axis, oriented so that the bone
    flexes positively about it, nearest ``hinge_axis`` among the two when the data cannot tell),
    the bent directions used and their final Tukey weights; None when fewer than 10 directions are
    bent more than ``min_bend_deg`` or they spread less than 5° (no plane to see).
    """
    b = np.asarray(rest_axis, dtype=np.float64)
    b = b / np.linalg.norm(b)
    h = np.asarray(hinge_axis, dtype=np.float64)
    h = h - (h @ b) * b
    h /= np.linalg.norm(h)
    k = np.cross(b, h)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    bend = np.arctan2(np.linalg.norm(np.cross(d, b), axis=-1), d @ b)
    d = d[bend > math.radians(min_bend_deg)]
    if len(d) < MIN_FRAMES:
        return None
    spread = float(np.sqrt(np.mean(np.sum((d - d.mean(axis=0)) ** 2, axis=1))))
    if math.degrees(math.asin(min(1.0, spread))) < _MIN_SPREAD_DEG:
        return None
    x, y = d @ h, d @ k
    w = np.ones(len(d))
    ca, sa = _plane_normal(x, y, w)
    for _ in range(iterations):
        w_new = tukey(ca * x + sa * y)
        if not w_new.any():
            break
        ca_new, sa_new = _plane_normal(x, y, w_new)
        if ca_new * ca + sa_new * sa < 0:
            ca_new, sa_new = -ca_new, -sa_new
        done = abs(ca_new * sa - sa_new * ca) < 1e-10
        ca, sa, w = ca_new, sa_new, w_new
        if done:
            break
    n = ca * h + sa * k
    if np.sum(w * np.sign(np.cross(b, d) @ n)) < 0:  # the bone turns positively about n
        n = -n
    return n, d, w


def fitted_meridian(
    directions: Array, rest_axis: Array, hinge_axis: Array, *, max_flexion_deg: float = 150.0, n: int = 76
) -> tuple[Array, float] | None:
    """The hinge plane fitted to a bone's directions (F, 3), as the arc it bends along (``n``
    points ``R(normal, φ)·rest_axis``, φ from 0 to ``max_flexion_deg``), and its turn [deg] about
    the rest axis from ``hinge_axis``; None when the directions show no plane (for drawing)."""
    found = fit_plane(directions, rest_axis, hinge_axis)
    if found is None:
        return None
    normal = found[0]
    b = np.asarray(rest_axis, dtype=np.float64) / np.linalg.norm(rest_axis)
    phi = np.radians(np.linspace(0.0, max_flexion_deg, n))
    arc = quat_apply(quat_from_axis_angle(normal, phi), np.broadcast_to(b, (n, 3)))
    h = np.asarray(hinge_axis, dtype=np.float64)
    h = h - (h @ b) * b
    turn = math.degrees(math.atan2(float(np.cross(h, normal) @ b), float(h @ normal) / np.linalg.norm(h)))
    return arc, turn


def _small_circle_tilt(d: Array, b: Array, n: Array, w: Array) -> float:
    """The tilt [deg] out of the plane ⟂ b of the axis j with ``j·(d − b) = 0`` (weighted, oriented
    like n)."""
    e = (d - b) * np.sqrt(w)[:, None]
    j = np.linalg.svd(e, full_matrices=False)[2][-1]
    if j @ n < 0:
        j = -j
    return float(np.degrees(np.arcsin(np.clip(j @ b, -1.0, 1.0))))


def number(value: Any, what: str) -> float:
    """``value`` as a finite float; MotionValueError naming ``what`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise MotionValueError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise MotionValueError(f"{what} must be finite, got {value!r}")
    return v


def limb_name(value: Any, what: str) -> str:
    """``value`` if it is a key of :data:`LIMBS`; MotionValueError naming ``what`` otherwise."""
    if value not in LIMBS:
        raise MotionValueError(f"{what}: unknown limb {value!r}; valid: {', '.join(LIMBS)}")
    return str(value)


def wrap_deg(a: float) -> float:
    """An angle [deg] wrapped to [-180, 180)."""
    return (a + 180.0) % 360.0 - 180.0


def angle_deg(q: Any) -> float:
    """The rotation angle [deg] of a quaternion (w, x, y, z), in [0, 180]."""
    v = np.asarray(q, dtype=np.float64)
    return float(np.degrees(2.0 * np.arctan2(np.linalg.norm(v[1:]), abs(v[0]))))

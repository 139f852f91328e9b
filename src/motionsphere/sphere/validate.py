"""Computed Motion-Sphere validation: which bones leave their KCA, when, and by how much.

The authors' validation is visual only (the user sees a trajectory enter the grey area). Here it is
computed (MOTION_SPHERE.md §1.7, "recommended computed rule"), plus the position checks the
paper names as its own limitation.

Rotation checks, per bone (see :mod:`.trajectory` for the points and twists, :mod:`.regions` for
the areas):

``"sphere"``
    A frame violates when its swing point's :meth:`Region.outside_angle` exceeds
    ``tolerance_deg`` (strictly, plus the limits' 1e-9 rad round-off allowance). Violating frames
    are kept only in runs of at least ``min_run`` consecutive frames (sensor noise).
``"twist"``
    For joints with a twist DoF (shoulders, hips): frames whose twist leaves the twist range by
    more than ``tolerance_deg``, filtered by ``min_run`` likewise.
``"jumps"``
    Orientation jumps no joint can make between two consecutive frames (a flipped sensor, a
    segment solved upside down): :func:`.jumps.find_jumps` on the local rotations, with the bounds
    per joint of :data:`.jumps.JOINT_SPEEDS` at the motion's frame rate; the frames between a jump
    and its return (at most :data:`.jumps.MAX_WINDOW_S`) are flagged on the bone that jumped, even
    when the flipped pose is one its joint can take. For sensed (IMU) data, each segment with its
    own sensor is also judged in the world: its orientation cannot turn in one frame more than the
    sensor's gyroscope measures (:data:`.jumps.SENSOR_SPEED_DPS`), which finds a sensor turned by
    90° that a shoulder, relative to the chest, could turn at 60 Hz. Windows shorter than
    ``min_run`` are dropped.
``"locked_twist"`` (not in the default checks)
    The same for joints whose twist the limits lock at 0 (elbows, knees, chest, hands, feet):
    the twist these joints cannot make, e.g. the forearm pronation an IMU on the forearm
    records. With it, a report with no violations at tolerance 0 is exactly "every frame within
    the joint limits" (``JointLimits.violations == 0``).

**Tolerance conventions.** ``max_excursion_deg`` and ``max_twist_excess_deg`` are the full angles
outside the KCA / twist range over the violating frames, the tolerance *not* subtracted (a bone
20° off its hinge reports 20° whatever the tolerance); 0 when no frame violates.
``peak_outside_deg`` is the largest outside angle over all frames, violating or not.

Position checks (:mod:`motionsphere.evaluate.metrics`, on the humanoid's capsules), with the
pass/fail :data:`THRESHOLDS` (override with ``thresholds=``):

``"ground"``   deepest penetration below z = 0 ≤ 1 cm;
``"floating"`` no run of ≥ 0.25 s with the whole body > 5 cm above the ground;
``"skating"``  skate ratio ≤ 0.1 (contact: foot ≤ 5 cm; skating: > 0.5 m/s in contact);
``"self"``     no segment pair penetrating beyond its allowance by more than 5 mm;
``"props"``    no segment inside a prop by more than 5 mm;
``"bones"``    bone lengths constant (std/mean ≤ 1e-6);
``"jerk"``     reported only (no threshold unless ``thresholds={"jerk_mps3": ...}``).

``"self"`` and ``"props"`` call :func:`motionsphere.constraints.check_contacts` once for both.

With ``reference="first"`` or a frame number the trajectories are re-referenced (see
:mod:`.trajectory`) but the KCA stays the anatomical one: this assumes the reference frame is the
attention pose, as the OpenIA sensor reference does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import replace
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._cache import Memo
from ..errors import MotionValueError
from ..evaluate import metrics
from ..humanoid import Humanoid
from ..motion import Motion
from ..rotations import quat_apply, twist_angle
from .regions import Region, cone_inside, mode_specs, regions_for
from .trajectory import bone_axes, humanoid_motion, relative_rotations
from .unmodelled import editing_violations, unmodelled_dof
from .validation_report import BoneReport, UnmodelledDoF, ValidationReport

__all__ = ["CHECKS", "MIN_RUNS", "SOURCE_THRESHOLDS", "THRESHOLDS", "TOLERANCES", "BoneReport",
           "UnmodelledDoF", "ValidationReport", "data_source", "validate"]  # fmt: skip

#: The default checks, in report order.
CHECKS: tuple[str, ...] = (
    "sphere", "twist", "jumps", "ground", "floating", "skating", "self", "props", "bones", "jerk"
)  # fmt: skip
_ALL_CHECKS = CHECKS + ("locked_twist",)
_ROTATION_CHECKS = ("sphere", "twist", "jumps", "locked_twist")

#: Pass/fail thresholds of the position checks (see the module docstring).
THRESHOLDS: Mapping[str, float | None] = MappingProxyType(
    {
        "ground_depth_m": 0.01,
        "floating_height_m": 0.05,
        "floating_min_s": 0.25,
        "contact_height_m": 0.05,
        "skate_speed_mps": 0.5,
        "skate_ratio": 0.1,
        "self_depth_m": 0.005,
        "prop_depth_m": 0.005,
        "bone_relative_std": 1e-6,
        "jerk_mps3": None,
    }
)

_ROUND_OFF = 1e-9  # rad, the joint limits' INSIDE_TOL
_TWO_PI = 2.0 * math.pi


# --- the rotation checks ----------------------------------------------------------------------------


def _bone_report(
    region: Region,
    outside: NDArray[np.float64],
    twist_excess: NDArray[np.float64] | None,
    tol: float,
    min_run: int,
    check_sphere: bool,
) -> BoneReport:
    n = outside.shape[0]
    mask, runs = _runs(outside > tol + _ROUND_OFF, min_run) if check_sphere else (np.zeros(n, dtype=bool), [])
    frames = np.flatnonzero(mask)
    if twist_excess is not None:
        tmask, truns = _runs(twist_excess > tol + _ROUND_OFF, min_run)
    else:
        tmask, truns = np.zeros(n, dtype=bool), []
    tframes = np.flatnonzero(tmask)
    anyv = mask | tmask
    return BoneReport(
        bone=region.bone,
        kind=region.kind,
        frames=frames,
        runs=runs,
        max_excursion_deg=float(np.degrees(outside[mask].max())) if frames.size else 0.0,
        first=int(np.argmax(anyv)) if anyv.any() else None,
        last=int(n - 1 - np.argmax(anyv[::-1])) if anyv.any() else None,
        twist_frames=tframes,
        twist_runs=truns,
        max_twist_excess_deg=float(np.degrees(twist_excess[tmask].max())) if tframes.size else 0.0,
        peak_outside_deg=float(np.degrees(outside.max())) if n else 0.0,
        twist_checked=twist_excess is not None,
        outside_deg=np.degrees(outside),
        twist_excess_deg=np.zeros(n) if twist_excess is None else np.degrees(twist_excess),
    )


def _runs(above: NDArray[np.bool_], min_run: int) -> tuple[NDArray[np.bool_], list[tuple[int, int]]]:
    """``metrics.runs_of(above, min_run)``; a mask with no True (the usual case) returned at once."""
    if not above.any():
        return np.zeros(above.shape[0], dtype=bool), []
    return metrics.runs_of(above, min_run)


def rotation_reports(
    motion: Motion,
    model: Humanoid,
    regions: Mapping[str, Region],
    *,
    tolerance: float,
    min_run: int,
    reference: Any,
    checks: Iterable[str],
    mode: str = "limits",
    sensed: Iterable[str] = (),
) -> tuple[dict[str, BoneReport], Any]:
    """Per-bone sphere and twist reports of a motion already on ``model`` (tolerance [rad]), and,
    in ``mode="anatomy"``, what gives the motion in DoF the editing model lacks (a callable
    returning the :class:`UnmodelledDoF` per bone; ``{}`` in the other modes). ``sensed``: the
    bones that carry their own IMU, whose orientation the jumps check also judges against the
    sensor's range (:data:`.jumps.SENSOR_SPEED_DPS`)."""
    checks = set(checks)
    r, _ = relative_rotations(motion, reference)
    specs = mode_specs(model, mode)
    rest, taxis = bone_axes(model, specs)
    names = model.skeleton.names
    p = _swing_points(r, rest) if "sphere" in checks else None
    twist_of = {}
    for j, name in enumerate(names):
        reg = regions[name]
        if ("twist" in checks and reg.has_twist_dof) or (
            "locked_twist" in checks and not reg.has_twist_dof and reg.twist_bounds is not None
        ):
            twist_of[j] = reg
    if "jumps" in checks:
        from .jumps import find_jumps

        sk = model.skeleton
        sensed = tuple(sensed)
        jumps = find_jumps(
            np.asarray(motion.local_rotations), sk.parents, names, motion.fps, min_run=min_run,
            global_rotations=np.asarray(motion.global_rotations) if sensed else None, sensed=sensed,
        )  # fmt: skip
    else:
        jumps = {}
    cols = sorted(twist_of)
    want_all = mode == "anatomy" and p is not None
    n = r.shape[0]
    outside = _outside_all(regions, names, p) if p is not None else None
    excess_all = _twist_excess_all([twist_of[j] for j in cols], r, taxis, cols) if cols else None
    out = {}
    for j, name in enumerate(names):
        reg = regions[name]
        excess = excess_all[:, cols.index(j)] if j in twist_of else None
        out[name] = _bone_report(
            reg, outside[:, j] if p is not None else np.zeros(n), excess, tolerance, min_run, p is not None
        )
        found = jumps.get(name)
        if found is not None and found.frames.size:
            anyv = np.zeros(n, dtype=bool)
            anyv[found.frames] = True
            for f in (out[name].frames, out[name].twist_frames):
                anyv[f] = True
            out[name] = replace(
                out[name],
                jump_frames=found.frames,
                jump_runs=found.runs,
                jumps=found.jumps,
                max_jump_deg=float(found.angles_deg.max()),
                first=int(np.argmax(anyv)),
                last=int(n - 1 - np.argmax(anyv[::-1])),
            )
    if not want_all:
        return out, {}

    def unmodelled() -> dict[str, UnmodelledDoF]:  # on first access (it needs every bone's twist)
        beyond = editing_violations(r, p, twist_angle(r, taxis[None]), taxis, model)
        return unmodelled_dof(beyond, r, model, out, tolerance, min_run)

    return out, unmodelled


def _twist_excess_all(
    regions: list[Region], r: NDArray[np.float64], taxis: NDArray[np.float64], cols: list[int]
) -> NDArray[np.float64]:
    """:meth:`Region.twist_excess` [rad] (F, K) of the twists of rotations ``r[:, cols]`` (F, K, 4)
    about their twist axes ``taxis[cols]`` for the K regions at once, in blocks of :data:`_ROWS`
    frames (elementwise: the same bits as on the whole arrays).

    A twist with ``0 <= tw − lo <= span`` is inside its range without the wrap: there ``mod`` gives
    ``tw − lo`` itself, the clamp keeps ``tw`` and the excess is exactly 0, so only the other cells
    (and NaNs) go through the wrapped clamp.
    """
    bounds = np.array([reg.twist_bounds for reg in regions], dtype=np.float64)  # (K, 2)
    lo, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    axes = taxis[cols][None]
    out = np.zeros((r.shape[0], len(cols)))
    for i in range(0, r.shape[0], _ROWS):
        tw = twist_angle(r[i : i + _ROWS, cols], axes)
        rel = tw - lo
        f, k = np.nonzero(~((rel >= 0.0) & (rel <= span)))
        if f.size:
            out[i + f, k] = _wrapped_excess(tw[f, k], lo[k], span[k])
    return out


def _wrapped_excess(tw: NDArray[np.float64], lo: NDArray[np.float64], span: NDArray[np.float64]) -> NDArray:
    """Angle [rad] (n,) from twists ``tw`` (n,) to their ranges ``[lo, lo + span]`` (n,) on the
    circle, 0 within :data:`_ROUND_OFF` (:meth:`Region.twist_excess`'s arithmetic)."""
    d = np.mod(tw - lo, _TWO_PI)
    clamped = np.where(d <= span, tw, np.where(d - span <= _TWO_PI - d, lo + span, lo))
    e = np.abs(np.remainder(tw - clamped + math.pi, _TWO_PI) - math.pi)
    return np.where(e <= _ROUND_OFF, 0.0, e)


#: Frames per block of the swing points and the cone screen: their temporaries stay in the CPU cache
#: (elementwise passes over a whole long motion's arrays are several times slower).
_ROWS = 1024


def _swing_points(r: NDArray[np.float64], rest: NDArray[np.float64]) -> NDArray[np.float64]:
    """``quat_apply(r, rest[None])``: swing points (F, J, 3) of rotations (F, J, 4) for rest axes
    (J, 3), computed in blocks of :data:`_ROWS` frames (elementwise: the same bits)."""
    p = np.empty(r.shape[:-1] + (3,))
    for i in range(0, r.shape[0], _ROWS):
        p[i : i + _ROWS] = quat_apply(r[i : i + _ROWS], rest[None])
    return p


def _outside_all(regions: Mapping[str, Region], names: tuple[str, ...], p: NDArray[np.float64]) -> NDArray:
    """Outside angles (F, J) [rad] of swing points (F, J, 3): cones are screened together (the
    exp-map chart point against its quadrant's ellipse, for all cone bones at once, in blocks of
    :data:`_ROWS` frames), and only the cells outside get :meth:`Region._outside`'s exact distance
    (bone by bone over all frames); other kinds bone by bone."""
    out = np.zeros(p.shape[:2])
    cones = [j for j, b in enumerate(names) if regions[b].kind == "cone"]
    if cones:
        limits = [regions[names[j]].limit for j in cones]
        inside = np.empty((p.shape[0], len(cones)), dtype=bool)
        for i in range(0, p.shape[0], _ROWS):
            inside[i : i + _ROWS] = cone_inside(p[i : i + _ROWS, cones], limits)
        for k, j in enumerate(cones):
            bad = np.flatnonzero(~inside[:, k])
            if bad.size:
                out[bad, j] = regions[names[j]]._outside(p[bad, j])
    for j, b in enumerate(names):
        if j not in cones and regions[b].kind != "free":
            out[:, j] = regions[b]._outside(p[:, j])
    return out


# --- the position checks ------------------------------------------------------------------------------


def position_reports(
    motion: Motion,
    model: Humanoid,
    checks: Iterable[str],
    props: tuple,
    thresholds: Mapping[str, Any],
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """The position checks asked for, and the ones that could not run (the contacts come from
    :func:`~motionsphere.constraints.check_contacts`, which keeps its report on the motion, so a
    caller that measured them already does not pay twice)."""
    checks = tuple(checks)
    th = thresholds
    out: dict[str, dict[str, Any]] = {}
    skipped: dict[str, str] = {}
    low = metrics.lowest_points(motion, model) if "ground" in checks or "floating" in checks else None
    if "ground" in checks:
        g = metrics.ground_penetration(motion, model, lowest=low)
        out["ground"] = {"ok": g["max_depth_m"] <= th["ground_depth_m"], **g}
    if "floating" in checks:
        f = metrics.floating(
            motion, model, height=th["floating_height_m"], min_duration=th["floating_min_s"], lowest=low
        )
        out["floating"] = {"ok": not f["runs"], **f}
    if "skating" in checks:
        s = metrics.foot_skating(
            motion, model, contact_height=th["contact_height_m"], speed_threshold=th["skate_speed_mps"]
        )
        out["skating"] = {"ok": s["skate_ratio"] <= th["skate_ratio"], **s}
    if "self" in checks or "props" in checks:
        from ..constraints import check_contacts  # constraints builds on edit/, imported on use

        report = check_contacts(motion, props, model=model)
        if "self" in checks:
            out["self"] = metrics.self_penetration(report, float(th["self_depth_m"]))
        if "props" in checks:
            out["props"] = metrics.prop_penetration(report, float(th["prop_depth_m"]))
    if "bones" in checks:
        b = metrics.bone_length_variation(motion)
        out["bones"] = {"ok": b["max_relative_std"] <= th["bone_relative_std"], **b}
    if "jerk" in checks:
        j = metrics.jerk(motion)
        limit = th.get("jerk_mps3")
        out["jerk"] = {"ok": limit is None or j["mean_mps3"] <= float(limit), "threshold_mps3": limit, **j}
    return {k: out[k] for k in CHECKS if k in out}, skipped


# --- the entry point ----------------------------------------------------------------------------------


def _check_options(tolerance_deg: Any, min_run: Any, checks: Any, thresholds: Any) -> tuple:
    try:
        tol = float(tolerance_deg)
    except (TypeError, ValueError):
        raise MotionValueError(f"tolerance_deg must be an angle [deg], got {tolerance_deg!r}") from None
    if not (np.isfinite(tol) and 0.0 <= tol < 180.0):
        raise MotionValueError(f"tolerance_deg must be in [0, 180) degrees, got {tolerance_deg!r}")
    if isinstance(min_run, bool) or not isinstance(min_run, int | np.integer) or min_run < 1:
        raise MotionValueError(f"min_run must be an integer >= 1 (frames), got {min_run!r}")
    if isinstance(checks, str):
        checks = (checks,)
    checks = tuple(checks)
    unknown = [c for c in checks if c not in _ALL_CHECKS]
    if unknown:
        raise MotionValueError(f"unknown check {unknown[0]!r}; valid: {', '.join(_ALL_CHECKS)}")
    th = dict(THRESHOLDS)
    if thresholds:
        bad = [k for k in thresholds if k not in THRESHOLDS]
        if bad:
            raise MotionValueError(f"unknown threshold {bad[0]!r}; valid: {', '.join(THRESHOLDS)}")
        th.update(thresholds)
    return math.radians(tol), tol, int(min_run), checks, th


def _regions(model: Humanoid, mode: str) -> Mapping[str, Region]:
    """``regions_for(model, mode=mode)``, built once per joint set (read-only).

    The regions depend only on the segment names and the JointSpecs (their bone axes and, through
    ``JointLimits.from_humanoid``, their limits), which humanoids of one config share whatever
    their size; the key holds the (immutable, identity-hashed) specs, not the humanoid.
    """
    key = (model.skeleton.names, model.joints, mode)
    return _REGIONS.get(key, lambda: MappingProxyType(regions_for(model, mode=mode)))


_REGIONS: Memo[Mapping[str, Region]] = Memo(16)


#: Default tolerance per data source [deg]: IMU segment orientations are good to a few degrees
#: (two sensors' relative orientation: about 2-4° p95 in the sensed unit motions' hinge fits, Xsens
#: MTw dynamic accuracy 0.75° roll/pitch and 1.5° heading RMS per sensor); optical mocap and
#: motions made on the humanoid to about one OpenIA grid cell (2°).
TOLERANCES: Mapping[str, float] = MappingProxyType({"imu": 5.0, "mocap": 2.0, "humanoid": 2.0})
#: Default min run per data source [frames]: a violation must last this long (a spike of one or two
#: frames is sensor noise or a marker swap, not a pose).
MIN_RUNS: Mapping[str, int] = MappingProxyType({"imu": 3, "mocap": 3, "humanoid": 3})
#: Position thresholds that differ from :data:`THRESHOLDS` per data source. Mocap mapped from
#: another skeleton is judged on the humanoid's capsules, which are not the performer's body: its
#: feet are capsules (clean CMU walks dip 2-4.5 cm into the floor at heel strike and toe-off), its
#: thighs and hips are wider than most performers' (hands resting on a thigh or a hip overlap it by
#: up to 8 cm in CMU 131), and its contact phases carry the source's foot roll (skate ratio 0.12
#: in clean CMU walks). A foot 5 cm into the floor, a hand 10 cm into the body or feet sliding in
#: a fifth of the contact steps are still flagged. Sensed orientations (IMU) place the body from
#: the pelvis out, with no root translation and with the generic segment lengths, so each segment
#: tip carries the orientation errors of the chain above it: the 5° tolerance over a 0.86 m leg is
#: 7.5 cm, and two legs passing each other in a kick carry both. Measured on the 52 OpenIA unit
#: motions (default pipeline): 39 files have a pair deeper than 5 mm, median 1.8 cm, p95 9.8 cm,
#: max 10.9 cm (shank into shank, RF_UM04; every pair deeper than 3 cm is leg against leg in a
#: kick; the arms' deepest, hand into hand, 2.8 cm): the sensed threshold is 12 cm. A forearm
#: driven through the chest is 15.6 cm deep and still fails.
SOURCE_THRESHOLDS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "mocap": MappingProxyType({"ground_depth_m": 0.05, "skate_ratio": 0.2, "self_depth_m": 0.10}),
        "imu": MappingProxyType({"self_depth_m": 0.12}),
    }
)
_NO_ROOT = ("ground", "floating", "skating")


def data_source(motion: Motion) -> str:
    """Where a motion's data come from, for the defaults: ``"imu"`` (sensed orientations: OpenIA,
    Xsens MT, MVNX, or ``metadata["data_source"] == "imu"``), ``"mocap"`` (read from a file, or
    mapped onto the humanoid from another skeleton: optical mocap, rigs) or ``"humanoid"`` (made in
    memory on the humanoid: authored, the demo). ``metadata["data_source"]`` overrides."""
    from ..humanoid import SEGMENTS
    from ..kinematics.calibration import is_sensed

    if is_sensed(motion):
        return "imu"
    kind = motion.metadata.get("data_source")
    if kind in TOLERANCES:
        return str(kind)
    if motion.metadata.get("format") is not None:  # read from a file: recorded (or retargeted) data
        return "mocap"
    joints = (motion.metadata.get("retargeted_from") or {}).get("source_joints")
    names = joints if joints is not None else motion.skeleton.names
    return "humanoid" if set(SEGMENTS) <= set(names) and set(names) <= set(SEGMENTS) | {"head"} else "mocap"


def sensed_segments(motion: Motion, model: Humanoid) -> tuple[str, ...]:
    """The segments of a sensed motion on the humanoid that carry their own IMU: those its source
    drives (``metadata["retargeted_from"]["mapping"]``; every segment of a motion made on the
    humanoid and marked ``data_source="imu"``). Hands, feet and a head without a sensor ride on
    their parents and are not among them."""
    from ..kinematics.limb_turns import mapped_segments

    mapped = mapped_segments(motion)
    return tuple(b for b in model.skeleton.names if mapped is None or b in mapped)


def validate(
    motion: Motion,
    *,
    tolerance_deg: float | None = None,
    min_run: int | None = None,
    reference: str | int = "rest",
    mode: str = "anatomy",
    calibration: Any = None,
    props: Iterable[Any] = (),
    model: Humanoid | None = None,
    checks: Iterable[str] = CHECKS,
    thresholds: Mapping[str, float | None] | None = None,
) -> ValidationReport:
    """Validate a motion on the Motion-Sphere (joint areas) and by position (ground, contacts...).

    Parameters
    ----------
    motion : Motion
        On the humanoid (``motionsphere.to_humanoid`` first; the OpenIA 10-bone skeleton is mapped
        here, with ``calibration``).
    tolerance_deg : float, optional
        Angles outside the KCA / twist range up to this [deg] are not violations; default by data
        source (:func:`data_source`), :data:`TOLERANCES` (IMU 5°, mocap and humanoid 2°).
    min_run : int, optional
        Violating frames count only in runs of at least this many consecutive frames; default
        :data:`MIN_RUNS` (3).
    reference : {"rest", "first"} or int
        Reference pose of the trajectories (see :mod:`.trajectory`).
    mode : {"anatomy", "limits", "legacy"}
        The KCA: the body's anatomical range of motion (default), the editing humanoid's joint
        limits, or the authors' forearm/shank lunes.
    calibration : optional
        The hinge calibration (:mod:`motionsphere.kinematics.calibration`): ``None`` takes the
        motion as it is (``to_humanoid`` calibrated it, ``"auto"``, by default); a motion on the
        OpenIA skeleton is mapped with it (default ``"auto"``); for a motion on the humanoid that is
        not calibrated yet, any other value (``"recording"``, a file, a folder...) is applied here.
    props : iterable of props
        For the ``"props"`` check (``motionsphere.constraints``).
    model : Humanoid, optional
        The humanoid the motion is on; default from its metadata.
    checks : iterable of str
        A subset of :data:`CHECKS`, plus ``"locked_twist"`` (see the module docstring).
    thresholds : mapping, optional
        Overrides of :data:`THRESHOLDS` (after the data source's, :data:`SOURCE_THRESHOLDS`).

    Returns
    -------
    ValidationReport

    Raises
    ------
    MotionValueError
        For a motion not on the humanoid, or bad options.
    """
    source = data_source(motion)
    tolerance_deg = TOLERANCES[source] if tolerance_deg is None else tolerance_deg
    min_run = MIN_RUNS[source] if min_run is None else min_run
    by_source = {**SOURCE_THRESHOLDS.get(source, {}), **(thresholds or {})}
    tol, tol_deg, min_run, checks, th = _check_options(tolerance_deg, min_run, checks, by_source)
    motion, model = humanoid_motion(motion, model, calibration=calibration)
    if calibration is not None and "hinge_calibration" not in motion.metadata:
        from ..kinematics.calibration import calibrate_motion

        motion = calibrate_motion(motion, calibration, model)
    regions = _regions(model, mode)
    bones, unmodelled = rotation_reports(
        motion, model, regions, tolerance=tol, min_run=min_run, reference=reference, checks=checks, mode=mode,
        sensed=sensed_segments(motion, model) if source == "imu" else (),
    )  # fmt: skip
    skipped: dict[str, str] = {}
    run = checks
    if source == "imu" and np.ptp(np.asarray(motion.root_positions), axis=0).max() == 0.0:
        run = tuple(c for c in checks if c not in _NO_ROOT)
        for c in checks:
            if c in _NO_ROOT:
                skipped[c] = "the sensed motion has no root translation (IMU orientations only)"
    position, more = position_reports(motion, model, run, tuple(props), th)
    skipped.update(more)
    ok = all(r.ok for r in bones.values()) and all(v.get("ok", True) for v in position.values())
    options = {
        "tolerance_deg": tol_deg,
        "min_run": min_run,
        "reference": reference if isinstance(reference, str) else int(reference),
        "mode": mode,
        "data_source": source,
        "checks": list(checks),
        "thresholds": dict(th),
        "source": str(motion.metadata.get("source") or motion.metadata.get("path") or "") or None,
    }
    cal = motion.metadata.get("hinge_calibration")
    return ValidationReport(ok, bones, position, motion.num_frames, float(motion.fps), options, skipped,
                            unmodelled, None if cal is None else dict(cal))  # fmt: skip

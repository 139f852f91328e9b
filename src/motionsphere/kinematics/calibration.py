"""Functional calibration of the elbows and knees: where each hinge really turns (and, for mocap rigs,
where the hands' and feet's rotations belong and what their neutral is).

A motion mapped onto the humanoid has, for each elbow and knee, the lower bone's direction in the
upper bone's frame, ``d(t) = (G_upper⁻¹ ⊗ G_lower)(t) · b`` (``b`` the bone's rest axis). A hinge
keeps ``d`` on one plane through ``b`` — the humanoid's is the plane ⟂ its hinge axis ``h``. Real
data put it elsewhere:

* **retargeted mocap rigs**: the rest frames cannot tell how the source's elbow axis sits about
  the bone (a T-pose says nothing about it), so a perfect hinge turns about an axis turned by a
  constant angle about the bone (CMU: about 20° in 01_01, 30° in 131_02);
* **sensed IMU data** (the OpenIA unit motions): every clip is calibrated to its own frame 0, the
  attention pose; the upper-arm sensor then misses part of the humerus' own rotation (the
  soft-tissue artefact of skin-mounted upper-arm sensors), so the forearm seems to swing sideways
  as the arm rises into the guard — in the upper arm's sensed frame it runs along a small circle
  (an axis tilted ≈ −44° right, +36° left, out of the plane ⟂ the bone) instead of a hinge plane.

Two corrections are **turns of limbs about their own bones**, so no joint moves in the world; for
mocap rigs, two more give a rotation the rig keeps in the wrong segment to the segment the body
keeps it in (again turning a bone about itself), and a standing reference sets the end segments'
neutral:

``turn``
    A constant turn ``φ`` of the upper and lower bone about the lower bone's axis:
    ``G ← G ⊗ R(b, φ)`` for both, with ``φ`` the angle about ``b`` from ``h`` to the normal of the
    fitted hinge plane. The lower bone's local rotation becomes ``R(b, φ)⁻¹ ⊗ L ⊗ R(b, φ)``: the
    fitted plane lands on the humanoid's, the twists are kept. A hand or foot the source drives
    keeps its global orientation (its frame is the rig's, not its elbow's: CMU's wrist axes are
    the T-pose's while its elbow axis is turned 20-30°); one the source lacks turns with its parent.
``soft_tissue`` (sensed data)
    A turn ``δ`` of the upper bone alone about its axis (the humerus' or femur's own rotation the
    skin sensor missed), ``G_upper ← G_upper ⊗ R(b, δ)``, that grows with the limb's bend
    ``β(t)`` as the session shows it: ``δ = c1·β + c2·β²``, the coefficients a robust fit (Tukey
    reweighting) of the lower bone's azimuth about ``b`` from the hinge meridian over the
    session's frames bent more than :data:`SOFT_TISSUE_MIN_BEND_DEG`, clipped to ``±bound_deg``.
    It is a property of the session, not of each frame: a window of bad frames is not followed
    (a sideways elbow stays sideways), it only changes the frame's bend. The lower bone keeps its
    global rotation, so its twist relative to the upper bone (the forearm's pronation) loses the
    part the upper sensor missed.
``pronation`` and ``tibial rotation`` (rigs mapped from another skeleton)
    The hand's twist about the forearm moves to the forearm (:func:`pronation_to_forearm`: CMU's
    ASF ``wrist`` bone pronates, its ``hand`` flexes and deviates in the pronated frame), and the
    foot's rotation about the shank moves to the shank as far as the knee's tibial rotation allows
    (:func:`tibial_rotation_to_shank`: a rig whose knee is a hinge keeps it in the ankle). The
    hand and foot keep their global orientation; the forearm and shank turn about their own bones.
``standing reference`` (rigs mapped from another skeleton)
    Where the body stands still (both feet on the floor and still, the pelvis upright, for 0.2 s:
    :func:`standing_mask`) the feet's and head's local rotation, and where an arm hangs
    (:func:`hanging_mask`) its hand's, becomes their neutral (``G ← G ⊗ L0⁻¹``: the rig's rest
    pose is not anatomical — CMU's feet read 25° dorsiflexed and 20° inverted standing, its hands'
    frames 35° (subject 01) and 55° (subject 131) off the forearm's, alike in every take of a
    subject). The head keeps only the swing of ``L0`` (where a standing person looks is theirs),
    a hand only its twist (a turn about its own bone: the hand's direction is measured, the wrist
    to the finger markers, and stays where they put it). The root is shifted down by the feet's
    median height over the floor there (up when they stood below it). This one moves the feet's
    tips, the head's and the body vertically; what
    moved, at most, is ``metadata["hinge_calibration"]["moved_m"]``.

**The fit** (:func:`fit_hinge`) is a robust great-circle fit: over frames bent more than
``min_bend_deg`` (default 15°), the plane through ``b`` minimising ``Σ w (n·d)²`` with ``n ⟂ b``
(a 2 × 2 eigenproblem), reweighted with Tukey's biweight (scale 1.4826 · MAD, at least 0.5°) until
it settles, so that windows of bad frames do not drag it. The sign of ``n`` makes the limb flex
positively about it. A small-circle fit (``j · (d − b) = 0``, the same weights) gives the axis'
tilt, reported only.

**Scopes.** Per recording, or per **session** (a folder of recordings with the same sensor
mounting, or any list of motions): the session's fit pools every recording's bent frames, each
recording also gets its own fit, and a recording whose own turn differs from the session's by
more than :data:`DISAGREE_DEG` stands out (:meth:`Calibration.outliers`).

**Defaults** (:func:`resolve_calibration`, ``calibration="auto"``): sensed data (formats
:data:`SENSED_FORMATS`) read from a file take the session of that file's folder (every file of
the same format in it) with the soft-tissue compensation; everything else is its own session,
turn only. ``"recording"``: the motion alone; ``"none"``: nothing; a :class:`Calibration`, a
JSON file written by :meth:`Calibration.save` (``motionsphere calibrate``), or a folder.

The calibration applied is recorded in ``motion.metadata["hinge_calibration"]``
(:func:`applied_summary`): scope, session, per limb the turn, the fit and the soft-tissue
correction's size.

**Modules.** :mod:`.hinge_fit` (the fit), :mod:`.calibration_value` (the :class:`Calibration` value
and its JSON form), :mod:`.soft_tissue`, :mod:`.limb_turns` (turning limbs about their bones),
:mod:`.standing` (the standing reference); this module fits and applies them. Session folders and
calibration files are read by :mod:`motionsphere.io.calibration_files` (files are the io layer's):
:func:`session_members`, :func:`session_calibration`, :func:`load_calibration` and
:meth:`Calibration.save` call it through :func:`.calibration_value.calibration_files`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import MotionValueError
from .calibration_value import (
    DISAGREE_DEG,
    ENDS,
    HANGING_ARMS,
    Calibration,
    calibration_files,
    floor_text,
)
from .hinge_fit import (
    LIMBS,
    Array,
    HingeFit,
    fit_hinge,
    fit_plane,
    fitted_meridian,
    lower_directions,
    wrap_deg,
)
from .limb_turns import (
    SENSED_FORMATS,
    is_rig,
    is_sensed,
    locals_from_globals,
    mapped_segments,
    on_humanoid_rig,
    pronation_to_forearm,
    tibial_rotation_to_shank,
    turn_limbs,
)
from .soft_tissue import soft_tissue_fit
from .standing import apply_neutral, standing_reference

if TYPE_CHECKING:
    from ..humanoid import Humanoid
    from ..motion import Motion

__all__ = [
    "CALIBRATION_SCOPES",
    "DISAGREE_DEG",
    "ENDS",
    "LIMBS",
    "SENSED_FORMATS",
    "Calibration",
    "HingeFit",
    "apply_calibration",
    "pronation_to_forearm",
    "tibial_rotation_to_shank",
    "calibrate",
    "calibrate_motion",
    "calibrate_members",
    "calibration_metadata",
    "describe_metadata",
    "fit_hinge",
    "fit_plane",
    "fitted_meridian",
    "is_sensed",
    "load_calibration",
    "lower_directions",
    "resolve_calibration",
    "session_calibration",
    "session_members",
]

#: The names ``resolve_calibration`` takes besides a Calibration, a JSON file or a folder.
CALIBRATION_SCOPES: tuple[str, ...] = ("auto", "session", "recording", "none")
MAX_TURN_DEG = 90.0  # a fitted turn beyond this would bend the limb backwards: not applied


# --- fitting over recordings -------------------------------------------------------------------------


def calibrate(
    motions: Sequence[Motion] | Mapping[str, Motion],
    *,
    session: str | None = None,
    soft_tissue: bool | None = None,
    bound_deg: float = 45.0,
    min_bend_deg: float = 15.0,
) -> Calibration:
    """Fit the hinge calibration of one recording or of a session of them.

    Parameters
    ----------
    motions : sequence or mapping name -> Motion
        Recordings with the same mounting (sensor placement, or rig), each on a source skeleton
        (mapped here with ``to_humanoid(m, calibration="none")``) or on the humanoid without a
        calibration.
    session : str, optional
        What the session is (a folder, a label); stored in the result.
    soft_tissue : bool, optional
        Fit the soft-tissue turn of every limb; default: when the recordings are sensed
        (:func:`is_sensed`).
    bound_deg : float
        The soft-tissue turn's largest value [deg].
    min_bend_deg : float
        Frames bent less than this do not take part in the fits [deg].

    Returns
    -------
    Calibration
        ``scope="session"`` for several recordings, ``"recording"`` for one; limbs that bend too
        little (or whose fitted turn exceeds 90°) get no turn.
    """
    from ..errors import SkeletonMismatch
    from ..humanoid import humanoid_of
    from .retarget import to_humanoid

    if isinstance(motions, Mapping):
        items = list(motions.items())
    else:
        items = [(str(m.metadata.get("source") or f"motion {i}"), m) for i, m in enumerate(motions)]
    if not items:
        raise MotionValueError("calibrate needs at least one motion")
    members = []
    for name, m in items:
        if "hinge_calibration" in m.metadata:
            raise MotionValueError(f"{name}: this motion is calibrated already; fit on the source motion")
        try:
            model = humanoid_of(m)
            hm = m
        except (SkeletonMismatch, MotionValueError):  # not on the humanoid: map it
            hm = to_humanoid(m, calibration="none")
            model = humanoid_of(hm)
        label = Path(name).stem if ("/" in name or os.sep in name) else name
        members.append((label, hm, model, is_sensed(m)))
    return calibrate_members(members, session=session, soft_tissue=soft_tissue, bound_deg=bound_deg,
                             min_bend_deg=min_bend_deg)  # fmt: skip


def calibrate_members(
    members: Sequence[tuple[str, Motion, Humanoid, bool]],
    *,
    session: str | None = None,
    soft_tissue: bool | None = None,
    bound_deg: float = 45.0,
    min_bend_deg: float = 15.0,
) -> Calibration:
    """:func:`calibrate` on ``(name, motion on the humanoid (not calibrated), its model, sensed)``."""
    sensed = all(m[3] for m in members)
    fit_soft = sensed if soft_tissue is None else bool(soft_tissue)
    dirs: dict[str, list[Array]] = {limb: [] for limb in LIMBS}
    files: dict[str, dict[str, HingeFit]] = {}
    model0 = members[0][2]
    for name, motion, model, _ in members:
        g = np.asarray(motion.global_rotations)
        own = {}
        for limb in LIMBS:
            if LIMBS[limb][0] not in model.skeleton.names:
                continue
            d = lower_directions(g, model, limb)
            dirs[limb].append(d)
            fit = fit_hinge(d, model, limb, min_bend_deg=min_bend_deg)
            if fit is not None:
                own[limb] = fit
        files[name] = own
    fits = {}
    for limb in LIMBS:
        fit = fit_hinge(dirs[limb], model0, limb, min_bend_deg=min_bend_deg) if dirs[limb] else None
        if fit is not None:
            fits[limb] = fit
    turns = {limb: f.turn_deg for limb, f in fits.items() if abs(f.turn_deg) <= MAX_TURN_DEG}
    soft = soft_tissue_fit(members, turns, limbs=tuple(turns)) if fit_soft else {}
    rigs = [m for m in members if not m[3] and not on_humanoid_rig(m[1])]
    neutral, floor, standing, hanging = standing_reference(rigs, turns) if rigs else ({}, None, 0, 0)
    many = len(members) > 1
    return Calibration(
        turns_deg=turns,
        soft_tissue=soft,
        bound_deg=bound_deg,
        scope="session" if many else "recording",
        session=session if session is not None else (None if many else members[0][0]),
        fits=fits,
        files=files if many else {},
        neutral=neutral,
        floor_m=floor,
        standing_frames=standing,
        hanging_frames=hanging,
    )


# --- session folders and calibration files (read by motionsphere.io) --------------------------------


def session_members(folder: str | Path, fmt: str | None = None) -> list[Path]:
    """The recordings of a session folder: its files of format ``fmt`` (default: any readable)."""
    return calibration_files().members(folder, fmt)


def session_calibration(folder: str | Path, *, fmt: str | None = None) -> Calibration:
    """The calibration of a session folder (every recording of format ``fmt`` in it, read with the
    readers' defaults), fitted once per state of the folder (names, sizes, modification times)."""
    return calibration_files().session(folder, fmt=fmt)


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration written by :meth:`Calibration.save` (JSON); FormatError naming the file,
    line and field on bad input."""
    return calibration_files().load(path)


def resolve_calibration(
    source: Motion, calibration: Any, own: Callable[[], Calibration] | None = None
) -> Calibration | None:
    """The calibration to apply to a motion being mapped onto the humanoid.

    Parameters
    ----------
    source : Motion
        The motion as read (its ``metadata`` gives the format and the source file).
    calibration : "auto", "session", "recording", "none", None, Calibration, or a path
        See the module docstring; a path is a JSON calibration file or a session folder.
    own : callable, optional
        Returns the recording's own calibration (``to_humanoid`` fits it on the mapped rotations);
        default :func:`calibrate` of ``source``.
    """
    if calibration is None or (isinstance(calibration, str) and calibration == "none"):
        return None
    if isinstance(calibration, Calibration):
        return calibration
    if isinstance(calibration, str) and calibration in ("auto", "session", "recording"):
        src = source.metadata.get("source")
        from_file = bool(src) and Path(str(src)).is_file()
        if calibration == "session" and not from_file:
            raise MotionValueError(
                "calibration='session' needs a motion read from a file (its folder is the session)"
            )
        if calibration == "session" or (calibration == "auto" and from_file and is_sensed(source)):
            return session_calibration(Path(str(src)).parent, fmt=source.metadata.get("format"))
        return own() if own is not None else calibrate([source])
    if isinstance(calibration, str | Path):
        p = Path(calibration)
        if p.is_dir():
            return session_calibration(p, fmt=source.metadata.get("format"))
        if p.is_file():
            return load_calibration(p)
        raise MotionValueError(
            f"calibration {str(calibration)!r} is neither one of {', '.join(CALIBRATION_SCOPES)}, nor a "
            "calibration file (motionsphere calibrate ... -o cal.json), nor a session folder"
        )
    raise MotionValueError(
        f"calibration must be one of {', '.join(CALIBRATION_SCOPES)}, a Calibration, a calibration file or a "
        f"folder; got {type(calibration).__name__}"
    )


# --- applying it -------------------------------------------------------------------------------------


def apply_calibration(
    motion: Motion, calibration: Calibration, model: Humanoid
) -> tuple[Motion, dict[str, Any]]:
    """A motion on ``model`` with a calibration applied, and what was applied.

    The hinge turns and the soft-tissue turns change the limbs' rotations about their own bones
    (no joint moves); a standing reference sets the end segments' neutral (their tips move) and
    lowers the root by the floor offset; for a rig mapped from another skeleton, each hand's twist
    about the forearm (the pronation the source put at its wrist) moves to the forearm, which turns
    about its own bone (:func:`pronation_to_forearm`). ``applied``: per limb the turn [deg], the
    soft-tissue turn's 95th percentile and largest size [deg] and the pronation moved (95th
    percentile and largest) [deg]; ``"neutral"`` per end segment [deg]; ``"floor_m"``;
    ``"moved_m"``: how far joints and end sites moved at most [m].
    """
    g = np.array(motion.global_rotations, dtype=np.float64)
    sk = model.skeleton
    applied: dict[str, Any] = {"limbs": turn_limbs(g, motion, model, calibration)}
    out = motion.replace(local_rotations=locals_from_globals(g, sk))
    out, done = apply_neutral(out, model, calibration.neutral)
    if done:
        applied["neutral_deg"] = done
    if is_rig(motion):
        for share in (pronation_to_forearm, tibial_rotation_to_shank):
            out, moved = share(out, model, mapped_segments(motion))
            for limb, entry in moved.items():
                applied["limbs"].setdefault(limb, {}).update(entry)
    if calibration.floor_m:
        root = np.array(out.root_positions)
        root[:, 2] -= calibration.floor_m
        out = out.replace(root_positions=root)
        applied["floor_m"] = float(calibration.floor_m)
    if done or calibration.floor_m:
        before = np.concatenate((motion.global_positions, motion.end_site_positions), axis=1)
        after = np.concatenate((out.global_positions, out.end_site_positions), axis=1)
        applied["moved_m"] = float(np.linalg.norm(after - before, axis=-1).max())
    else:
        applied["moved_m"] = 0.0
    return out, applied


def calibration_metadata(
    calibration: Calibration, applied: Mapping[str, Any], source: Any = None
) -> dict[str, Any]:
    """The JSON-ready ``metadata["hinge_calibration"]`` of a motion a calibration was applied to:
    scope, session, per limb what was applied, the fits, and — when the recording is a member of the
    session — its own fits and how far each is from the session's."""
    out: dict[str, Any] = {
        "scope": calibration.scope,
        "session": calibration.session,
        "limbs": {k: dict(v) for k, v in applied["limbs"].items()},
        "neutral_deg": dict(applied.get("neutral_deg", {})),
        "floor_m": applied.get("floor_m"),
        "standing_frames": calibration.standing_frames,
        "hanging_frames": calibration.hanging_frames,
        "moved_m": applied.get("moved_m", 0.0),
        "fits": {k: f.to_dict() for k, f in calibration.fits.items()},
        "soft_tissue": {k: list(c) for k, c in calibration.soft_tissue.items()},
        "bound_deg": calibration.bound_deg,
    }
    name = Path(str(source)).stem if source else None
    own = calibration.files.get(name) if name else None
    if own is not None:
        out["recording"] = name
        out["own_fits"] = {
            k: {**f.to_dict(), "difference_deg": round(wrap_deg(f.turn_deg - calibration.turns_deg[k]), 3)}
            for k, f in own.items() if k in calibration.turns_deg
        }  # fmt: skip
    return out


def describe_metadata(meta: Mapping[str, Any] | None) -> list[str]:
    """Lines describing a motion's ``metadata["hinge_calibration"]`` (for ``info`` and ``validate``)."""
    if not meta:
        return ["hinge calibration: none"]
    where = f" {meta.get('session')}" if meta.get("session") else ""
    lines = [f"hinge calibration: {meta.get('scope')}{where}"]
    fits = meta.get("fits", {})
    own = meta.get("own_fits", {})
    for limb in LIMBS:
        a = meta.get("limbs", {}).get(limb, {})
        f = fits.get(limb)
        if "turn_deg" in a:
            text = f"  {limb:<6} turned {a['turn_deg']:+6.1f}° about its bone"
        else:
            text = f"  {limb:<6} not turned ({'bends too little to fit' if f is None else 'fit beyond 90°'})"
        if f:
            text += (f"; fit: {f['frames']} bent frames, p95 {f['p95_deg']:.1f}° off the plane, "
                     f"tilt {f['tilt_deg']:+.0f}°")  # fmt: skip
        if "soft_tissue_max_deg" in a:
            text += f"; soft tissue p95 {a['soft_tissue_p95_deg']:.0f}°, max {a['soft_tissue_max_deg']:.0f}°"
        o = own.get(limb)
        if o is not None:
            flag = " (STANDS OUT)" if abs(o["difference_deg"]) > DISAGREE_DEG else ""
            text += f"; own hinge {o['difference_deg']:+.1f}° from the session's{flag}"
        lines.append(text)
    for seg, deg in meta.get("neutral_deg", {}).items():
        frames = (f"{meta.get('hanging_frames', 0)} frames with the arm hanging" if seg in HANGING_ARMS
                  else f"{meta.get('standing_frames', 0)} standing frames")  # fmt: skip
        lines.append(f"  {seg:<6} neutral set from {frames} ({deg:.1f}°)")
    if meta.get("floor_m") is not None:
        lines.append(f"  floor  {floor_text(meta['floor_m'])}")
    if meta.get("moved_m"):
        lines.append(
            f"  moved  {100 * meta['moved_m']:.1f} cm at most: the end segments' tips and the floor offset "
            "(the limbs' turns about their bones move no joint)"
        )
    return lines


def calibrate_motion(motion: Motion, calibration: Any, model: Humanoid | None = None) -> Motion:
    """A motion on the humanoid with a hinge calibration applied (``"none"``: the motion itself).

    ``to_humanoid`` calls this when mapping; it also serves motions already on the humanoid and not
    calibrated (authored, or mapped with ``calibration="none"``). ``"auto"`` and ``"session"`` use
    the motion's ``metadata`` (format, source file) to find its session. The result's
    ``metadata["hinge_calibration"]`` says what was applied.

    Raises
    ------
    MotionValueError
        For a motion calibrated already (map its source again instead).
    """
    from ..humanoid import humanoid_of

    if "hinge_calibration" in motion.metadata:
        raise MotionValueError(
            "this motion is calibrated already (metadata['hinge_calibration']); map its source again with "
            "to_humanoid(source, calibration=...) to use another calibration"
        )
    model = humanoid_of(motion, model)

    def own() -> Calibration:
        name = str(motion.metadata.get("source") or "motion")
        return calibrate_members([(name, motion, model, is_sensed(motion))])

    cal = resolve_calibration(motion, calibration, own)
    if cal is None:
        return motion
    out, applied = apply_calibration(motion, cal, model)
    return out.with_metadata(
        hinge_calibration=calibration_metadata(cal, applied, motion.metadata.get("source"))
    )


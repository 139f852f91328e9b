"""The hinge calibration as a value: :class:`Calibration` (what to turn, per limb, and the fits it comes
from) and its JSON form; :meth:`Calibration.save` writes it through the io layer's
:mod:`~motionsphere.kinematics.calibration_port`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import MotionValueError
from .calibration_port import CalibrationFiles, calibration_files, install_calibration_files
from .hinge_fit import LIMBS, HingeFit, angle_deg, limb_name, number, wrap_deg

__all__ = [
    "DISAGREE_DEG",
    "ENDS",
    "HANGING_ARMS",
    "Calibration",
    "CalibrationFiles",
    "calibration_files",
    "install_calibration_files",
]

#: A recording whose own hinge turn differs from its session's by more than this [deg] stands out.
DISAGREE_DEG = 10.0
#: End segments whose neutral a standing reference sets (mocap rigs).
ENDS: tuple[str, ...] = ("r_hand", "l_hand", "r_foot", "l_foot", "head")
#: Largest floor offset a standing reference may take off the root [m].
MAX_FLOOR_M = 0.15
#: The arm a hand hangs from: (upper arm, forearm).
HANGING_ARMS: Mapping[str, tuple[str, str]] = MappingProxyType(
    {"r_hand": ("r_upper_arm", "r_lower_arm"), "l_hand": ("l_upper_arm", "l_lower_arm")}
)
#: The file format written by :meth:`Calibration.save`.
FORMAT_NAME = "motionsphere-hinge-calibration"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Calibration:
    """What to turn, per limb, so that each elbow and knee bends about the humanoid's hinge.

    Attributes
    ----------
    turns_deg : mapping of str to float
        Per limb, the constant turn about the bone applied to the whole limb [deg].
    soft_tissue : mapping of str to (float, float)
        Per limb, the soft-tissue turn's coefficients ``(c1, c2)``: ``δ = c1·β + c2·β²`` [rad] for
        a bend ``β`` [rad].
    bound_deg : float
        Largest soft-tissue turn [deg].
    scope : str
        ``"session"`` (pooled over several recordings), ``"recording"`` (one motion's own).
    session : str or None
        What the session is (a folder) or the recording's source.
    fits : mapping of str to HingeFit
        The fits the turns come from (the session's pooled fit).
    files : mapping of str to mapping of str to HingeFit
        Each member recording's own fits, by name.
    neutral : mapping of str to (w, x, y, z)
        Standing reference (mocap rigs): per end segment (:data:`ENDS`), the local rotation it has
        while the body stands still, which becomes its neutral (``G ← G ⊗ L0⁻¹``).
    floor_m : float or None
        Standing reference: the height of the feet above the ground while standing [m], taken
        off the root.
    standing_frames : int
        How many standing frames the reference comes from.
    hanging_frames : int
        How many frames with the arm hanging the hands' neutral comes from (the most of the two).
    """

    turns_deg: Mapping[str, float]
    soft_tissue: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    bound_deg: float = 45.0
    scope: str = "recording"
    session: str | None = None
    fits: Mapping[str, HingeFit] = field(default_factory=dict)
    files: Mapping[str, Mapping[str, HingeFit]] = field(default_factory=dict)
    neutral: Mapping[str, tuple[float, float, float, float]] = field(default_factory=dict)
    floor_m: float | None = None
    standing_frames: int = 0
    hanging_frames: int = 0

    def __post_init__(self) -> None:
        turns = {}
        for limb, value in dict(self.turns_deg).items():
            v = number(value, f"turns_deg.{limb}")
            if abs(v) > 180.0:
                raise MotionValueError(f"turns_deg.{limb} must be an angle in [-180, 180] degrees, got {v:g}")
            turns[limb_name(limb, "turns_deg")] = v
        object.__setattr__(self, "turns_deg", MappingProxyType(turns))
        soft = {}
        for limb, c in dict(self.soft_tissue).items():
            if isinstance(c, str) or not isinstance(c, Sequence | np.ndarray) or len(c) != 2:
                raise MotionValueError(f"soft_tissue.{limb} must be two coefficients (c1, c2), got {c!r}")
            soft[limb_name(limb, "soft_tissue")] = tuple(number(x, f"soft_tissue.{limb}") for x in c)
        object.__setattr__(self, "soft_tissue", MappingProxyType(soft))
        bound = number(self.bound_deg, "bound_deg")
        if not 0.0 <= bound <= 90.0:
            raise MotionValueError(f"bound_deg must be in [0, 90] degrees, got {bound:g}")
        object.__setattr__(self, "bound_deg", bound)
        object.__setattr__(self, "fits", MappingProxyType(dict(self.fits)))
        neutral = {}
        for seg, q in dict(self.neutral).items():
            if seg not in ENDS:
                raise MotionValueError(f"neutral: unknown segment {seg!r}; valid: {', '.join(ENDS)}")
            try:
                v = np.asarray(q, dtype=np.float64)
            except (TypeError, ValueError):
                v = np.zeros(0)
            if v.shape != (4,) or not np.isfinite(v).all() or abs(float(np.linalg.norm(v)) - 1.0) > 1e-6:
                raise MotionValueError(f"neutral.{seg} must be a unit quaternion (w, x, y, z), got {q!r}")
            neutral[seg] = tuple(float(x) for x in v / np.linalg.norm(v))
        object.__setattr__(self, "neutral", MappingProxyType(neutral))
        if self.floor_m is not None:
            floor = number(self.floor_m, "floor_m")
            if abs(floor) > MAX_FLOOR_M:
                raise MotionValueError(f"floor_m must be within ±{MAX_FLOOR_M:g} m, got {floor:g}")
            object.__setattr__(self, "floor_m", floor)
        object.__setattr__(
            self, "files", MappingProxyType({k: MappingProxyType(dict(v)) for k, v in self.files.items()})
        )

    def outliers(self, threshold_deg: float = DISAGREE_DEG) -> list[tuple[str, str, float]]:
        """Recordings whose own hinge turn differs from the session's by more than the threshold:
        ``(recording, limb, difference [deg])``, largest first."""
        out = []
        for name, fits in self.files.items():
            for limb, fit in fits.items():
                if limb in self.turns_deg:
                    diff = wrap_deg(fit.turn_deg - self.turns_deg[limb])
                    if abs(diff) > threshold_deg:
                        out.append((name, limb, diff))
        return sorted(out, key=lambda t: -abs(t[2]))

    def describe(self) -> list[str]:
        """Lines for ``info``/``validate``: scope, per limb turn and fit, soft tissue, outliers."""
        where = f" {self.session}" if self.session else ""
        members = f", {len(self.files)} recordings" if self.scope == "session" and self.files else ""
        lines = [f"hinge calibration: {self.scope}{where}{members}"]
        for limb in LIMBS:
            fit = self.fits.get(limb)
            if limb not in self.turns_deg and fit is None:
                lines.append(f"  {limb:<6} not fitted (bends too little)")
                continue
            turn = self.turns_deg.get(limb)
            text = f"  {limb:<6} turn {turn:+6.1f}°" if turn is not None else f"  {limb:<6} turn   none"
            if fit is not None:
                text += (f"  (fit of {fit.frames} bent frames: p95 {fit.p95_deg:.1f}° off the plane, "
                         f"axis tilt {fit.tilt_deg:+.0f}°)")  # fmt: skip
            if limb in self.soft_tissue:
                c1, c2 = self.soft_tissue[limb]
                text += f"; soft tissue δ = {c1:+.2f}·β {c2:+.2f}·β² (±{self.bound_deg:g}° at most)"
            lines.append(text)
        for seg, q in self.neutral.items():
            frames = (f"{self.hanging_frames} frames with the arm hanging" if seg in HANGING_ARMS
                      else f"{self.standing_frames} standing frames")  # fmt: skip
            lines.append(
                f"  {seg:<6} neutral from {frames}: "
                f"{angle_deg(q):.1f}° off the rig's rest"
            )
        if self.floor_m is not None:
            lines.append(f"  floor  {floor_text(self.floor_m)}")
        for name, limb, diff in self.outliers():
            lines.append(f"  stands out: {name} {limb}: its own hinge is {diff:+.1f}° from the session's")
        return lines

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "scope": self.scope,
            "session": self.session,
            "turns_deg": {k: round(v, 4) for k, v in self.turns_deg.items()},
            "soft_tissue": {k: [round(x, 9) for x in c] for k, c in self.soft_tissue.items()},
            "bound_deg": self.bound_deg,
            "fits": {k: f.to_dict() for k, f in self.fits.items()},
            "files": {n: {k: f.to_dict() for k, f in fits.items()} for n, fits in self.files.items()},
            "neutral": {k: [round(x, 9) for x in q] for k, q in self.neutral.items()},
            "floor_m": None if self.floor_m is None else round(self.floor_m, 6),
            "standing_frames": int(self.standing_frames),
            "hanging_frames": int(self.hanging_frames),
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "calibration") -> Calibration:
        """A Calibration from :meth:`to_dict`'s form; MotionValueError naming the bad field."""
        if not isinstance(d, Mapping):
            raise MotionValueError(f"{where}: expected a JSON object, got {type(d).__name__}")
        if d.get("format", FORMAT_NAME) != FORMAT_NAME:
            raise MotionValueError(f"{where}: format is {d.get('format')!r}, not {FORMAT_NAME!r}")
        if int(number(d.get("version", FORMAT_VERSION), f"{where}.version")) > FORMAT_VERSION:
            raise MotionValueError(f"{where}: version {d['version']} is newer than this motionsphere reads")
        turns = d.get("turns_deg")
        if not isinstance(turns, Mapping):
            raise MotionValueError(f"{where}.turns_deg: expected a table limb -> degrees")
        fits = d.get("fits") or {}
        files = d.get("files") or {}
        if not isinstance(fits, Mapping) or not isinstance(files, Mapping):
            raise MotionValueError(f"{where}: fits and files must be tables")
        neutral = d.get("neutral") or {}
        if not isinstance(neutral, Mapping):
            raise MotionValueError(f"{where}.neutral: expected a table segment -> [w, x, y, z]")
        soft = d.get("soft_tissue") or {}
        if not isinstance(soft, Mapping):
            raise MotionValueError(f"{where}.soft_tissue: expected a table limb -> [c1, c2], got {soft!r}")
        try:
            return cls(
                turns_deg={str(k): v for k, v in turns.items()},
                soft_tissue={str(k): v for k, v in soft.items()},
                bound_deg=d.get("bound_deg", 45.0),
                scope=str(d.get("scope", "session")),
                session=None if d.get("session") is None else str(d.get("session")),
                fits={str(k): HingeFit.from_dict(v, f"{where}.fits.{k}") for k, v in fits.items()},
                files={
                    str(n): {str(k): HingeFit.from_dict(v, f"{where}.files.{n}.{k}") for k, v in f.items()}
                    for n, f in files.items()
                },  # fmt: skip
                neutral={str(k): v for k, v in neutral.items()},
                floor_m=d.get("floor_m"),
                standing_frames=int(number(d.get("standing_frames", 0), f"{where}.standing_frames")),
                hanging_frames=int(number(d.get("hanging_frames", 0), f"{where}.hanging_frames")),
            )
        except MotionValueError as e:
            msg = str(e)
            raise MotionValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None
        except (AttributeError, TypeError):
            raise MotionValueError(f"{where}: malformed (fits and files must be tables of tables)") from None

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the calibration as JSON (atomically; an existing file only with ``overwrite``), by
        :func:`motionsphere.io.calibration_files.save_calibration`."""
        return calibration_files().save(self, path, overwrite=overwrite)


def floor_text(floor_m: float) -> str:
    """How far the standing feet were from the ground, and what it did to the root."""
    where, how = ("above", "lowered") if floor_m >= 0 else ("below", "raised")
    return f"the feet stood {100 * abs(floor_m):.1f} cm {where} the ground: the root {how} by that"

"""What :func:`motionsphere.sphere.validate.validate` returns: per bone (:class:`BoneReport`), the
motion the editing model cannot make (:class:`UnmodelledDoF`), and the whole verdict
(:class:`ValidationReport`, its table and its JSON form)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoneReport", "UnmodelledDoF", "ValidationReport"]


def _ints(a: NDArray) -> list[int]:
    return [int(x) for x in a]


@dataclass(frozen=True, eq=False)
class BoneReport:
    """What one bone's trajectory does against its KCA.

    Attributes
    ----------
    bone : str
    kind : str
        The region's kind (``"hinge"``, ``"cone"``, ...).
    frames : ndarray of int, shape (N,)
        Frames outside the KCA by more than the tolerance (in runs of ``>= min_run``).
    runs : list of (int, int)
        Those frames as half-open ``(start, stop)`` runs.
    max_excursion_deg : float
        Largest outside angle over ``frames`` [deg] (tolerance not subtracted); 0 if none.
    first, last : int or None
        First and last violating frame (sphere or twist).
    twist_frames : ndarray of int, shape (M,)
        Frames whose twist leaves the range by more than the tolerance (empty when not checked).
    twist_runs : list of (int, int)
    max_twist_excess_deg : float
        Largest twist excess over ``twist_frames`` [deg]; 0 if none.
    peak_outside_deg : float
        Largest outside angle over all frames [deg].
    twist_checked : bool
        Whether the twist of this bone was checked.
    outside_deg : ndarray, shape (F,)
        Outside angle per frame [deg] (0 inside), for drawing.
    twist_excess_deg : ndarray, shape (F,)
        Twist excess per frame [deg] (0 inside or unchecked).
    jump_frames : ndarray of int, shape (K,)
        Frames flagged by the ``"jumps"`` check (flip windows of this bone, :mod:`.jumps`).
    jump_runs : list of (int, int)
    jumps : ndarray of int
        The frames this bone's rotation jumps on (``t``: from ``t - 1`` to ``t``).
    max_jump_deg : float
        Largest of those jumps [deg]; 0 if none.
    """

    bone: str
    kind: str
    frames: NDArray[np.int64]
    runs: list[tuple[int, int]]
    max_excursion_deg: float
    first: int | None
    last: int | None
    twist_frames: NDArray[np.int64]
    twist_runs: list[tuple[int, int]] = field(default_factory=list)
    max_twist_excess_deg: float = 0.0
    peak_outside_deg: float = 0.0
    twist_checked: bool = False
    outside_deg: NDArray[np.float64] | None = None
    twist_excess_deg: NDArray[np.float64] | None = None
    jump_frames: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    jump_runs: list[tuple[int, int]] = field(default_factory=list)
    jumps: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    max_jump_deg: float = 0.0

    @property
    def ok(self) -> bool:
        return self.frames.size == 0 and self.twist_frames.size == 0 and self.jump_frames.size == 0

    def to_dict(self, *, per_frame: bool = False) -> dict[str, Any]:
        d: dict[str, Any] = {
            "bone": self.bone,
            "kind": self.kind,
            "ok": self.ok,
            "frames": _ints(self.frames),
            "runs": [list(r) for r in self.runs],
            "max_excursion_deg": float(self.max_excursion_deg),
            "first": self.first,
            "last": self.last,
            "twist_checked": self.twist_checked,
            "twist_frames": _ints(self.twist_frames),
            "twist_runs": [list(r) for r in self.twist_runs],
            "max_twist_excess_deg": float(self.max_twist_excess_deg),
            "peak_outside_deg": float(self.peak_outside_deg),
            "jump_frames": _ints(self.jump_frames),
            "jump_runs": [list(r) for r in self.jump_runs],
            "jumps": _ints(self.jumps),
            "max_jump_deg": float(self.max_jump_deg),
        }
        if per_frame:
            d["outside_deg"] = [] if self.outside_deg is None else [float(x) for x in self.outside_deg]
            tw = self.twist_excess_deg
            d["twist_excess_deg"] = [] if tw is None else [float(x) for x in tw]
        return d


@dataclass(frozen=True, eq=False)
class UnmodelledDoF:
    """Motion of one bone that the body can make but the 18-DoF editing model cannot.

    Frames where the bone leaves the editing model's limits (its locked wrist, ankle, neck, the
    forearm's pronation, the trunk's rotation, a few degrees of sideways give at an elbow or knee)
    by more than the tolerance while staying inside its anatomical range: not a violation, but
    motion the editor would remove when it projects the joint onto its limits.

    Attributes
    ----------
    bone : str
    dof : tuple of str
        The anatomical DoF involved (``"flexion"``, ``"rotation"``, ...).
    frames : ndarray of int
    runs : list of (int, int)
    max_deg : float
        Largest angle beyond the editing limits [deg].
    """

    bone: str
    dof: tuple[str, ...]
    frames: NDArray[np.int64]
    runs: list[tuple[int, int]]
    max_deg: float

    def to_dict(self) -> dict[str, Any]:
        return {"bone": self.bone, "dof": list(self.dof), "frames": int(self.frames.size),
                "runs": [list(r) for r in self.runs], "max_deg": float(self.max_deg)}  # fmt: skip


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """The result of :func:`validate`.

    Attributes
    ----------
    ok : bool
        No bone violates and every position check passes.
    bones : dict of str to BoneReport
        Every segment, in skeleton order.
    position : dict of str to dict
        Each position check's figures (JSON-ready), with an ``"ok"`` entry.
    num_frames, fps : int, float
    options : dict
        The options the report was made with (tolerance, min_run, reference, mode, checks).
    skipped : dict of str to str
        Checks that could not run, and why.
    unmodelled : dict of str to UnmodelledDoF
        Motion inside the body's range that the editing model cannot make, per bone (worked out on
        first access: validating many motions for their verdict does not pay for it).
    calibration : dict or None
        The motion's ``metadata["hinge_calibration"]``.
    """

    ok: bool
    bones: dict[str, BoneReport]
    position: dict[str, dict[str, Any]]
    num_frames: int
    fps: float
    options: dict[str, Any]
    skipped: dict[str, str] = field(default_factory=dict)
    unmodelled_source: Any = field(default=None, repr=False)  # a dict, or a callable giving it
    calibration: dict[str, Any] | None = None

    @property
    def unmodelled(self) -> dict[str, UnmodelledDoF]:
        found = self.unmodelled_source
        if callable(found):
            found = found()
            object.__setattr__(self, "unmodelled_source", found)
        return found or {}

    @property
    def violations(self) -> list[str]:
        """The bones that leave their KCA or twist range."""
        return [b for b, r in self.bones.items() if not r.ok]

    @property
    def failed_checks(self) -> list[str]:
        """The position checks that fail."""
        return [k for k, v in self.position.items() if not v.get("ok", True)]

    def to_dict(self, *, per_frame: bool = False) -> dict[str, Any]:
        """JSON-ready form (``per_frame=True`` adds each bone's per-frame angles)."""
        return {
            "ok": self.ok,
            "num_frames": self.num_frames,
            "fps": self.fps,
            "options": dict(self.options),
            "violations": self.violations,
            "failed_checks": self.failed_checks,
            "bones": {b: r.to_dict(per_frame=per_frame) for b, r in self.bones.items()},
            "position": {k: dict(v) for k, v in self.position.items()},
            "skipped": dict(self.skipped),
            "unmodelled": {b: u.to_dict() for b, u in self.unmodelled.items()},
            "calibration": self.calibration,
        }

    def __str__(self) -> str:
        o = self.options
        verdict = "OK" if self.ok else "FAILED"
        src = f" ({o['data_source']} data)" if o.get("data_source") else ""
        lines = [
            f"Motion-Sphere validation: {self.num_frames} frames at {self.fps:g} Hz, tolerance "
            f"{o['tolerance_deg']:g}°{src}, min run {o['min_run']}, reference {o['reference']}, mode "
            f"{o['mode']}: {verdict}",
            f"{'bone':<12} {'kind':<7} {'frames':>6} {'runs':>5} {'first':>6} {'last':>6} {'max °':>7} "
            f"{'twist fr':>8} {'twist °':>8} {'flip fr':>7}",
        ]
        for b, r in self.bones.items():
            if r.twist_checked:
                tw = f"{r.twist_frames.size:>8} {r.max_twist_excess_deg:>8.1f}"
            else:
                tw = f"{'-':>8} {'-':>8}"
            first = "-" if r.first is None else str(r.first)
            last = "-" if r.last is None else str(r.last)
            lines.append(
                f"{b:<12} {r.kind:<7} {r.frames.size:>6} {len(r.runs):>5} {first:>6} {last:>6} "
                f"{r.max_excursion_deg:>7.1f} {tw} {r.jump_frames.size:>7}"
            )
        for b in self.violations:
            lines.append(f"  VIOLATION {_violation_text(self.bones[b])}")
        if self.unmodelled:
            lines.append(
                "unmodelled DoF (inside the body's range, outside the 18-DoF editing model; not violations):"
            )
            for b, u in self.unmodelled.items():
                lines.append(
                    f"  {b:<12} {', '.join(u.dof) or '-':<28} {u.frames.size:>6} frames, "
                    f"up to {u.max_deg:.1f}°"
                )
        if self.calibration is not None:
            from ..kinematics.calibration import describe_metadata

            lines += describe_metadata(self.calibration)
        if self.position:
            lines.append("position checks:")
            for k, v in self.position.items():
                lines.append(f"  {k:<9} {'ok' if v.get('ok', True) else 'FAILED':<6} {_summary(k, v)}")
        for k, why in self.skipped.items():
            lines.append(f"  {k:<9} not run: {why}")
        return "\n".join(lines)


def _violation_text(r: BoneReport) -> str:
    """One line naming a violating bone, its frames and degrees."""
    parts = []
    if r.frames.size:
        parts.append(f"outside its area in frames {_runs_text(r.runs)}, up to {r.max_excursion_deg:.1f}°")
    if r.twist_frames.size:
        parts.append(
            f"twisted beyond its range in frames {_runs_text(r.twist_runs)}, by up to "
            f"{r.max_twist_excess_deg:.1f}°"
        )
    if r.jump_frames.size:
        parts.append(
            f"flipped in frames {_runs_text(r.jump_runs)} (its rotation jumps up to {r.max_jump_deg:.0f}° "
            "in one frame)"
        )
    return f"{r.bone}: " + "; ".join(parts)


def _runs_text(runs: list[tuple[int, int]], most: int = 4) -> str:
    """The first ``most`` runs ``[a, b)`` as ``a-(b-1)``, and how many more there are."""
    text = ", ".join(f"{a}-{b - 1}" if b - a > 1 else f"{a}" for a, b in runs[:most])
    return text + (f" (+{len(runs) - most} runs)" if len(runs) > most else "")


def _summary(check: str, v: Mapping[str, Any]) -> str:
    if check == "ground":
        return f"max depth {100 * v['max_depth_m']:.1f} cm, {100 * v['fraction_frames']:.0f}% of frames"
    if check == "floating":
        jumps = f", {len(v['flights'])} flight(s) in free fall (jumps)" if v.get("flights") else ""
        above = f"> {100 * v['height_m']:.0f} cm above ground"
        return f"{v['frames']} frames in {len(v['runs'])} run(s) {above}{jumps}"
    if check == "skating":
        return (
            f"skate ratio {v['skate_ratio']:.2f}, mean contact speed {v['mean_contact_speed_mps']:.3f} m/s "
            f"({v['contact_steps']} contact steps)"
        )
    if check in ("self", "props"):
        return f"max depth {100 * v['max_depth_m']:.1f} cm, {100 * v['fraction_frames']:.0f}% of frames"
    if check == "bones":
        return f"max std/mean {v['max_relative_std']:.2g}"
    if check == "jerk":
        return f"mean {v['mean_mps3']:.4g} m/s³, max {v['max_mps3']:.4g} m/s³"
    return ""

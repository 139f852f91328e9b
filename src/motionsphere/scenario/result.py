"""What running a scenario gives: the motion, its history, and the checks of its constraints."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MotionValueError
from ..motion import Motion
from .model import Output, Scenario, _output_kind, thaw
from .yamlio import yaml_text

__all__ = ["ScenarioResult"]

#: Penetration depth [m] below which a segment does not count as crossing a bar (rounding).
CROSSING_DEPTH = 1e-6
#: Joint-limit excess [deg] below which a rotation counts as inside its limits (rounding).
LIMIT_TOLERANCE_DEG = 1e-6
_BLOCKERS = ("bar", "box")


def _runs(mask: np.ndarray) -> list[list[int]]:
    from ..constraints.contacts import frame_runs

    return frame_runs(mask)


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """The result of :func:`motionsphere.run_scenario`.

    Attributes
    ----------
    scenario : Scenario
    motion : Motion
        The edited motion.
    base : Motion
        The motion the steps started from.
    history : list of dict
        The session operations that made ``motion`` from ``base`` (``{"op", "params"}``, concrete
        numbers); :meth:`motionsphere.EditSession.replay` reproduces ``motion`` from them.
    contacts : ContactReport
        Self, prop and ground contacts of ``motion`` with every prop of the scenario.
    targets : dict
        Per target sphere: the closest segment, its gap [m] (0 = touching or inside), the frame.
    bars : dict
        Per bar and box: the deepest penetration [m] and the frames where a segment is inside.
    limits : dict
        The largest joint-limit excess [deg] per joint (0 = inside), and the overall maximum.
    checks : list of dict
        The scenario's touch checks, each with its distance and ``ok``.
    validation : ValidationReport or None
        The Motion-Sphere validation (:func:`motionsphere.validate`), if run.
    sources : MotionSources
        How the run resolved motion references (``EditSession.replay(base, history,
        sources=result.sources)`` gives ``motion`` again).
    """

    scenario: Scenario
    motion: Motion
    base: Motion
    history: list[dict[str, Any]]
    contacts: Any
    targets: dict[str, dict[str, Any]]
    bars: dict[str, dict[str, Any]]
    limits: dict[str, Any]
    checks: list[dict[str, Any]]
    validation: Any = None
    sources: Any = field(default=None, repr=False)

    @classmethod
    def build(cls, scenario: Scenario, session: Any, model: Any, *, validate: bool = True) -> ScenarioResult:
        from ..constraints import check_contacts
        from ..kinematics.limits import JointLimits

        motion = session.motion
        contacts = check_contacts(motion, scenario.props, model=model)
        segs = contacts.segments
        targets = {}
        for p in scenario.props:
            if p.kind != "sphere":
                continue
            gap = np.maximum(contacts.prop_gap[p.id], 0.0)  # (F, S)
            f, s = np.unravel_index(int(np.argmin(gap)), gap.shape)
            targets[p.id] = {
                "segment": segs[s],
                "distance_m": float(gap[f, s]),
                "frame": int(f),
                "touching_frames": _runs(contacts.touching[p.id]),
                "per_segment_m": {seg: float(gap[:, k].min()) for k, seg in enumerate(segs)},
            }
        bars = {}
        for p in scenario.props:
            if p.kind not in _BLOCKERS:
                continue
            depth = contacts.prop_depth[p.id]
            inside = depth > CROSSING_DEPTH
            crossing = sorted({segs[k] for k in np.flatnonzero(inside.any(axis=0))})
            bars[p.id] = {
                "kind": p.kind,
                "crossed": bool(inside.any()),
                "max_depth_m": float(depth.max()),
                "segments": crossing,
                "frames": _runs(inside.any(axis=1)),
                "min_gap_m": float(contacts.prop_gap[p.id].min()),
            }
        excess = np.degrees(JointLimits.from_humanoid(model).violations(motion))  # (F, J)
        per_joint = {n: float(excess[:, j].max()) for j, n in enumerate(motion.skeleton.names)}
        limits = {
            "max_violation_deg": float(excess.max()),
            "inside": bool(excess.max() <= LIMIT_TOLERANCE_DEG),
            "joints": {n: v for n, v in per_joint.items() if v > LIMIT_TOLERANCE_DEG},
        }
        checks = []
        for c in scenario.touch:
            gap = float(np.maximum(contacts.prop_gap[c.target][:, segs.index(c.effector)], 0.0).min())
            checks.append(
                {
                    "effector": c.effector,
                    "target": c.target,
                    "distance_m": gap,
                    "ok": gap <= scenario.tolerance,
                }
            )
        report = None
        if validate:
            from ..sphere import validate as run_validation

            report = run_validation(motion, props=scenario.props, model=model)  # contacts: memoised
        return cls(
            scenario=scenario,
            motion=motion,
            base=session.base,
            history=session.history,
            contacts=contacts,
            targets=targets,
            bars=bars,
            limits=limits,
            checks=checks,
            validation=report,
            sources=session.sources,
        )

    # --- verdicts --------------------------------------------------------------------------------

    @property
    def no_bar_crossed(self) -> bool:
        return not any(b["crossed"] for b in self.bars.values())

    @property
    def ok(self) -> bool:
        """Every touch check passes, no bar or box is crossed, every joint stays inside its limits."""
        return all(c["ok"] for c in self.checks) and self.no_bar_crossed and self.limits["inside"]

    def target_distance(self, target: str, effector: str | None = None) -> float:
        """Smallest gap [m] between a target sphere and a segment (default: the closest one)."""
        if target not in self.targets:
            raise MotionValueError(f"no target sphere {target!r}; targets: {', '.join(self.targets)}")
        t = self.targets[target]
        return t["distance_m"] if effector is None else t["per_segment_m"][effector]

    # --- reports ---------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: motion size, steps, target distances, bar crossings, limits, checks."""
        v = self.validation
        return {
            "scenario": self.scenario.name,
            "source": None if self.scenario.source is None else str(self.scenario.source),
            "ok": self.ok,
            "motion": {
                "frames": self.motion.num_frames,
                "fps": self.motion.fps,
                "duration_s": self.motion.duration,
                "base_frames": self.base.num_frames,
            },
            "steps": len(self.scenario.steps),
            "operations": [r["op"] for r in self.history],
            "targets": {
                k: {kk: vv for kk, vv in t.items() if kk != "per_segment_m"} for k, t in self.targets.items()
            },
            "bars": self.bars,
            "limits": self.limits,
            "checks": self.checks,
            "validation": None
            if v is None
            else {"ok": v.ok, "violations": v.violations, "failed_checks": v.failed_checks},
        }

    def __str__(self) -> str:
        m = self.motion
        lines = [
            f"scenario {self.scenario.name!r}: {'OK' if self.ok else 'FAILED'} — {m.num_frames} frames at "
            f"{m.fps:g} Hz ({m.duration:.2f} s) from {self.base.num_frames}, {len(self.history)} operations",
        ]
        for pid, t in self.targets.items():
            lines.append(
                f"  target {pid!r}: {t['distance_m'] * 100:.2f} cm from {t['segment']} (frame {t['frame']})"
            )
        for pid, b in self.bars.items():
            state = f"crossed by {', '.join(b['segments'])}" if b["crossed"] else "not crossed"
            lines.append(f"  {b['kind']} {pid!r}: {state} (closest gap {b['min_gap_m'] * 100:.2f} cm)")
        lim = self.limits
        lines.append(
            f"  joint limits: {'inside' if lim['inside'] else 'LEFT by ' + ', '.join(lim['joints'])} "
            f"(max excess {lim['max_violation_deg']:.2g}°)"
        )
        for c in self.checks:
            lines.append(
                f"  check: {c['effector']} touches {c['target']!r}: {'ok' if c['ok'] else 'FAILED'} "
                f"({c['distance_m'] * 100:.2f} cm)"
            )
        if self.validation is not None:
            v = self.validation
            lines.append(
                f"  Motion-Sphere validation: {'OK' if v.ok else 'FAILED'}"
                + (f" (bones {', '.join(v.violations)})" if v.violations else "")
                + (f" (checks {', '.join(v.failed_checks)})" if v.failed_checks else "")
            )
        return "\n".join(lines)

    # --- files -------------------------------------------------------------------------------------

    def replay_scenario(self) -> Scenario:
        """The scenario with its steps replaced by the concrete history: it runs to the same motion."""
        from .model import parse_scenario

        data = thaw(self.scenario.data)
        data["steps"] = [{"op": r["op"], "params": r["params"]} for r in self.history]
        data["outputs"] = []
        data["feet"] = "free"  # the history already holds the fixed-foot steps
        data.pop("constraints", None)
        return parse_scenario(data, source=self.scenario.source)

    def save(
        self, *outputs: str | Path | Output, out_dir: str | Path | None = None, overwrite: bool = False
    ) -> list[Path]:
        """Write outputs: the given paths, else the scenario's ``outputs`` (relative to ``out_dir``,
        default the current folder). The kind follows the ending (``.history.json`` the history,
        ``.json`` the report, ``.yaml`` the replayable scenario, anything else the motion in that
        format). Writes are atomic; existing files are kept unless ``overwrite``.
        """
        from .. import save as save_motion
        from ..io.registry import atomic_write

        items = [o if isinstance(o, Output) else Output(str(o), _output_kind(str(o))) for o in outputs]
        if not outputs:
            items = list(self.scenario.outputs)
        base = Path(out_dir) if out_dir is not None else Path.cwd()
        written = []
        for o in items:
            path = Path(o.path)
            if not path.is_absolute():
                path = base / path
            if o.kind == "motion":
                save_motion(self.motion, path, overwrite=overwrite)
            elif o.kind == "report":
                atomic_write(path, json.dumps(self.to_dict(), indent=2) + "\n", overwrite=overwrite)
            elif o.kind == "history":
                data = {"format": "motionsphere-history", "version": 1, "history": self.history}
                atomic_write(path, json.dumps(data, indent=1, allow_nan=False) + "\n", overwrite=overwrite)
            else:
                atomic_write(path, yaml_text(self.replay_scenario().to_dict()), overwrite=overwrite)
            written.append(path)
        return written

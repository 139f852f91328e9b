"""An EditSession's history as a scenario: the same steps, replayable to the identical motion."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import MotionValueError
from .model import FORMAT, VERSION, Scenario, parse_scenario

__all__ = ["scenario_from_session"]


def scenario_from_session(
    session: Any,
    motion: str,
    *,
    name: str = "session",
    humanoid: Mapping[str, Any] | None = None,
    motions: Mapping[str, Any] | None = None,
    props: Iterable[Any] = (),
    path: str | Path | None = None,
    overwrite: bool = False,
) -> Scenario:
    """A scenario whose steps are ``session``'s history (an :class:`~motionsphere.EditSession`).

    Parameters
    ----------
    session : EditSession
    motion : str
        The reference of the session's base motion (a path relative to ``path``'s folder or a data
        root, ``library:<id>``, or a name in ``motions``): running the scenario loads it and
        replays the steps, giving the session's current motion exactly.
    name : str
    humanoid : mapping, optional
        ``{variant, height}`` (default: the base motion's, from its metadata).
    motions : mapping, optional
        Named motions the steps refer to (``join``'s ``other``...), as in a scenario file.
    props : iterable of props, optional
        Props to record (for the reports of the run).
    path : path, optional
        Also write the scenario there (YAML, atomic; relative motion paths are taken from its folder).
    """
    if not hasattr(session, "history") or not hasattr(session, "base"):
        raise MotionValueError(f"scenario_from_session takes an EditSession, got {type(session).__name__}")
    hm = dict(humanoid or session.base.metadata.get("humanoid") or {"variant": "male", "height": 1.75})
    data: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "scenario": name,
        "humanoid": {"variant": hm.get("variant", "male"), "height": float(hm.get("height", 1.75))},
        "motion": motion,
    }
    if motions:
        data["motions"] = dict(motions)
    plist = [p if isinstance(p, Mapping) else p.to_dict() for p in props]
    if plist:
        data["props"] = plist
    data["steps"] = [{"op": r["op"], "params": r["params"]} for r in session.history]
    scenario = parse_scenario(data, source=None if path is None else Path(path))
    if path is not None:
        scenario.save(path, overwrite=overwrite)
    return scenario

"""What a tab keeps beside its motion: the editor settings, autosaved and recovered.

:class:`SettingsPart` is the part of :class:`~.EditorState` that writes the settings (frame,
selection, scope, keys, props, history, playback, camera, views) to ``<dir>/<tab>.editor.json``
beside the session's own autosave ``<dir>/<tab>.session.json``, and recovers a tab from both.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...constraints import prop_from_dict
from ...edit.session import EditSession, MotionSources
from ...errors import MotionError
from ...io.registry import atomic_write
from ..choices import FALLOFFS, FOOT_MODES, KEY_SPEEDS, SCOPES
from ..history import EditorHistory
from .library import EditorLibrary

if TYPE_CHECKING:
    from . import EditorState

__all__ = ["MAX_TRAIL_FRAMES", "SettingsPart"]

#: Longest half-length of a motion trail [frames].
MAX_TRAIL_FRAMES = 240
_SETTINGS_FORMAT = "motionsphere-editor"


class SettingsPart:
    """The tab's settings file: written after each change, read back by :meth:`recover`."""

    @property
    def side_file(self) -> Path | None:
        return None if self.autosave_dir is None else self.autosave_dir / f"{self.tab}.session.json"

    @property
    def settings_file(self) -> Path | None:
        return None if self.autosave_dir is None else self.autosave_dir / f"{self.tab}.editor.json"

    # --- persistence ------------------------------------------------------------------------------------

    def settings(self) -> dict[str, Any]:
        """The editor settings as JSON data (everything but the motion, which the session keeps)."""
        return {
            "format": _SETTINGS_FORMAT,
            "version": 1,
            "frame": self.frame,
            "selected": self.selected,
            "mode": self.mode,
            "scope": self.scope,
            "window": self.window,
            "falloff": self.falloff,
            "foot_mode": self.foot_mode,
            "props_stop": self.props_stop,
            "props": [p.to_dict() for p in self.props],
            "keys": list(self.keys),
            "speeds": {str(k): v for k, v in self.speeds.items()},
            "history": self.history.to_json(),
            "loop": self.loop,
            "speed": self.speed,
            "play_range": None if self.play_range is None else list(self.play_range),
            "camera": self.camera,
            "follow": self.follow,
            "trail": self.trail,
            "trail_frames": self.trail_frames,
            "sphere_views": self.sphere_views,
            "sphere_3d": self.sphere_3d,
            "library": None if self._library is None else str(self._library.path),
        }

    def apply_settings(self, data: Mapping[str, Any]) -> None:
        """Restore :meth:`settings` (unknown or bad entries are ignored, not fatal)."""
        with self.lock:
            try:
                self.frame = int(data.get("frame", 0))
                if data.get("selected") in self.session.motion.skeleton.names:
                    self.selected = data["selected"]
                self.mode = data.get("mode") if data.get("mode") in ("fk", "ik") else self.mode
                self.scope = data.get("scope") if data.get("scope") in SCOPES else self.scope
                self.window = int(data.get("window", self.window))
                self.falloff = data.get("falloff") if data.get("falloff") in FALLOFFS else self.falloff
                self.foot_mode = data.get("foot_mode") if data.get("foot_mode") in FOOT_MODES else "fixed"
                self.props_stop = bool(data.get("props_stop", True))
                self.props = [prop_from_dict(p) for p in data.get("props", [])]
                self.keys = sorted(int(k) for k in data.get("keys", []))
                self.speeds = {int(k): v for k, v in data.get("speeds", {}).items() if v in KEY_SPEEDS}
                history = EditorHistory.from_json(data.get("history"), self.session_step)
                self.history = history if history is not None else self._plain_history()
                self.loop = bool(data.get("loop", True))
                self.speed = float(data.get("speed", 1.0))
                pr = data.get("play_range")
                self.play_range = None if pr is None else (int(pr[0]), int(pr[1]))
                from ..camera import view_from_json

                view = view_from_json(data.get("camera"))
                self.camera = None if view is None else view.to_json()
                self.follow = bool(data.get("follow", False))
                self.trail = bool(data.get("trail", False))
                self.trail_frames = int(np.clip(int(data.get("trail_frames", 30)), 1, MAX_TRAIL_FRAMES))
                from ..views import SPHERE_VIEWS

                sv = data.get("sphere_views")
                self.sphere_views = sv if sv in SPHERE_VIEWS else "front and back"
                self.sphere_3d = bool(data.get("sphere_3d", False))
            except (TypeError, ValueError, MotionError):
                self.message = "some editor settings could not be restored"
            self._clamp_frame()

    def save_settings(self) -> None:
        path = self.settings_file
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps(self.settings(), indent=1) + "\n", overwrite=True)

    @classmethod
    def recover(
        cls, autosave_dir: str | Path, tab: str, *, library: EditorLibrary | None = None
    ) -> EditorState | None:
        """The tab's state from its autosave files, or ``None`` if there are none (or unreadable).

        ``library`` (default: the one the tab last used, from its settings file) resolves the
        ``library:<id>`` references of the history while it is replayed.
        """
        d = Path(autosave_dir)
        side = d / f"{tab}.session.json"
        if not side.exists():
            return None
        try:
            settings = json.loads((d / f"{tab}.editor.json").read_text("utf-8"))
        except (OSError, ValueError):
            settings = {}
        if not isinstance(settings, dict):
            settings = {}
        if library is None and isinstance(settings.get("library"), str):
            library = EditorLibrary(settings["library"])
        try:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                session = EditSession.recover(side, sources=MotionSources(library=library))
        except MotionError:
            return None
        state = cls(session.motion, autosave_dir=d, tab=tab, session=session, library=library)
        state.apply_settings(settings)
        state.message = "restored the autosaved session"
        return state

    def close(self) -> None:
        """Commit a drag under way (the autosave then holds everything)."""
        with self.lock:
            self.commit()
            self.save_settings()

"""The editor's model for one browser tab: an :class:`EditorState`, with no viser in it.

Every gesture of the browser becomes a call here, and every change of the motion a named
operation of the tab's :class:`~motionsphere.edit.session.EditSession` (``session.apply(op, ...)``),
so undo/redo, the replayable history and the autosave come from the session. A drag is previewed
while it lasts (the same operation run on the current motion, not recorded) and committed once
when it ends, so one gesture is one undo step.

Editor settings that are not part of the motion (the frame, the selection, the edit scope, the
keyframes, the props) are kept here and written, with the session, to the tab's autosave files:
``<dir>/<tab>.session.json`` (+ ``.npz``) from the session and ``<dir>/<tab>.editor.json``.

Whole-motion operations (trim, join, duplicate, mirror a limb, speed, blend) are session steps
too; ``join`` and ``blend`` name their second motion ``library:<id>``, found in the app's motion
library (:class:`.library.EditorLibrary`). The edited motion goes back to the library with its provenance
(:meth:`EditorState.save_to_library`) or out as a replayable scenario
(:meth:`EditorState.save_scenario`).

:class:`EditorState` is the one object the UI and the tests talk to; it composes one part per
concern, each in its own module: :mod:`.editing` (the motion, previews and commits, the undo list,
the frame), :mod:`.loading`, :mod:`.pose` (FK, IK), :mod:`.keys`, :mod:`.props`, :mod:`.ops` (the
Ops tab), :mod:`.library` (library, scenarios, export) and :mod:`.settings` (autosave, recovery).
The dropdowns' choices come from the operations registry (:mod:`motionsphere.editor.choices`).
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from ...constraints.props import Prop
from ...edit.fk import humanoid_of
from ...edit.session import EditSession
from ...motion import Motion
from ..history import EditorHistory
from .editing import EditingPart
from .keys import KeysPart, remap_frame
from .library import EditorLibrary, LibraryPart, parse_tag_text, writable_extensions
from .loading import MAX_NEW_FRAMES, MAX_UPLOAD_BYTES, LoadingPart, on_humanoid
from .ops import OpsPart
from .pose import PosePart, ReachResult, effector_of, heading
from .props import PropsPart, moved_prop
from .settings import MAX_TRAIL_FRAMES, SettingsPart

__all__ = [
    "MAX_NEW_FRAMES",
    "MAX_TRAIL_FRAMES",
    "MAX_UPLOAD_BYTES",
    "EditorLibrary",
    "EditorState",
    "ReachResult",
    "effector_of",
    "heading",
    "moved_prop",
    "on_humanoid",
    "parse_tag_text",
    "remap_frame",
    "writable_extensions",
]


class EditorState(
    EditingPart, LoadingPart, PosePart, KeysPart, PropsPart, OpsPart, LibraryPart, SettingsPart
):
    """One tab's editing state over an :class:`EditSession`.

    Parameters
    ----------
    motion : Motion
        The motion to edit (mapped onto the humanoid if it is not on it).
    source : path, optional
        Where it came from (shown, and the default export folder).
    autosave_dir : path, optional
        Folder of the tab's autosave files; ``None``: no autosave.
    tab : str
        The tab's id (the autosave files' stem).
    library : EditorLibrary, optional
        Where ``library:<id>`` references (join, blend) are found and edits are saved to.
    """

    def __init__(
        self,
        motion: Motion,
        *,
        source: str | Path | None = None,
        autosave_dir: str | Path | None = None,
        tab: str = "tab",
        session: EditSession | None = None,
        library: EditorLibrary | None = None,
    ) -> None:
        self.lock = threading.RLock()  # viser calls back from many threads: every part holds it
        # the motion, previews, the undo list, the frame (editing.py)
        self.frame = 0
        self.play_range: tuple[int, int] | None = None  # frames [first, last] playback loops over
        self._pending: tuple[str, dict[str, Any], Motion, Any] | None = None
        self._validation: tuple[int, Any] | None = None
        self.history = EditorHistory()
        self.last_info: Any = None
        self.message = ""
        # posing (pose.py)
        self.selected = "r_upper_arm"
        self.mode = "ik"  # "fk" or "ik"
        self.scope = "window with falloff"  # a key of choices.SCOPES
        self.window = 15  # half-width [frames]
        self.falloff = "smooth"
        self.foot_mode = "fixed"  # one of choices.FOOT_MODES
        self.props_stop = True
        self.last_reach: ReachResult | None = None
        # props (props.py), keys (keys.py)
        self.props: list[Prop] = []
        self.keys: list[int] = []
        self.speeds: dict[int, str] = {}  # key interval index -> speed
        # the library (library.py), the autosave files (settings.py)
        self._library = library
        self.tab = tab
        self.autosave_dir = None if autosave_dir is None else Path(autosave_dir)
        # the page's settings, kept and autosaved (settings.py) but used by the UI only
        self.playing = False
        self.loop = True
        self.speed = 1.0
        self.camera: dict[str, Any] | None = None  # the page's last camera (camera.View.to_json)
        self.follow = False  # the camera follows the pelvis
        self.trail = False  # the selected effector's motion trail
        self.trail_frames = 30  # its half-length [frames]
        self.sphere_views = "front and back"
        self.sphere_3d = False  # the Motion-Sphere beside the body in the 3D view
        if session is not None:
            self.session = session
            session.sources = self._sources()
            self.model = humanoid_of(session.motion)
            self.history = self._plain_history()
        else:
            self._start(on_humanoid(motion), source)

    def __repr__(self) -> str:
        return f"EditorState(tab {self.tab}, {self.motion!r}, frame {self.frame}, step {self.session_step})"

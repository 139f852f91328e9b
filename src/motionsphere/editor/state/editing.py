"""The tab's motion and its one undo list: previews, commits, undo/redo, the frame.

:class:`EditingPart` is the part of :class:`~.EditorState` that owns the session (``session``),
the drag under way (``_pending``: previewed, not recorded), the editor's history (``history``: the
session's steps and the prop/key changes in one list), the current frame and the playback range.
Every change of the motion runs a registered operation
(:func:`motionsphere.edit.operations.run_operation`), its values checked first against the
operation's declared parameters (:func:`motionsphere.editor.gate.check_operation`).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np

from ...constraints import prop_from_dict
from ...edit.operations import run_operation
from ...errors import MotionValueError
from ...motion import Motion
from ..choices import SCOPES
from ..gate import check_operation
from ..history import EditorHistory, Entry, Snapshot

__all__ = ["EditingPart"]


def _plain(params: Mapping[str, Any]) -> dict[str, Any]:
    """Parameters as the session records them (JSON round trip), so previews equal commits."""

    def default(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
        raise TypeError(type(v).__name__)

    return json.loads(json.dumps(dict(params), default=default))


class EditingPart:
    """The motion shown, its previews and commits, the undo list, the frame and the playback range."""

    @property
    def motion(self) -> Motion:
        """The motion shown: the previewed drag if one is under way, else the session's."""
        return self._pending[2] if self._pending is not None else self.session.motion

    @property
    def num_frames(self) -> int:
        return self.motion.num_frames

    # --- previews and commits --------------------------------------------------------------------------

    def preview(self, op: str, **params: Any) -> Motion:
        """Run an operation on the session's motion without recording it (a drag under way)."""
        with self.lock:
            plain = _plain(params)
            s = self.session
            motion, info = run_operation(check_operation(op, plain), s.motion, plain, s.model, s.sources)
            self._pending = (op, plain, motion, info)
            self.last_info = info
            return motion

    def commit(self) -> Motion:
        """Record the previewed operation (if any) as one session step; returns the motion."""
        with self.lock:
            if self._pending is None:
                return self.session.motion
            op, params, _, _ = self._pending
            self._pending = None
            before = self.snapshot()
            motion = self.session.apply(op, **params)
            self.history.record(Entry(True, before, before, op))
            self.last_info = self.session.last_info
            self.save_settings()
            return motion

    def cancel(self) -> None:
        """Drop the previewed operation."""
        with self.lock:
            self._pending = None

    def apply(self, op: str, **params: Any) -> Motion:
        """Run and record an operation at once (a click, not a drag)."""
        with self.lock:
            self.commit()
            before = self.snapshot()
            plain = _plain(params)
            check_operation(op, plain)
            motion = self.session.apply(op, **plain)
            self.history.record(Entry(True, before, before, op))
            self.last_info = self.session.last_info
            self._clamp_frame()
            self.save_settings()
            return motion

    def _run(self, op: str, params: dict[str, Any], preview: bool) -> Motion:
        if preview:
            return self.preview(op, **params)
        with self.lock:
            self._pending = None
            return self.apply(op, **params)

    # --- scope ------------------------------------------------------------------------------------------

    def scope_params(self, frame: int | None = None) -> dict[str, Any]:
        """``scope``/``window``/``keys``/``falloff`` for a layered operation at ``frame``."""
        f = self.frame if frame is None else frame
        scope = SCOPES[self.scope]
        out: dict[str, Any] = {"frame": f, "scope": scope, "falloff": self.falloff}
        n = self.session.motion.num_frames
        if scope == "range":
            out["window"] = [max(0, f - self.window), min(n - 1, f + self.window)]
        elif scope == "interval":
            out["keys"] = sorted(k for k in self.keys if 0 <= k < n)
        return out

    # --- history ----------------------------------------------------------------------------------------

    @property
    def session_step(self) -> int:
        return len(self.session.history)

    def undo(self) -> Motion:
        """Take back the last step: a motion step (the session's) or a prop or key change."""
        return self._step_back_or_on(back=True)

    def redo(self) -> Motion:
        """Make the last undone step again."""
        return self._step_back_or_on(back=False)

    def _step_back_or_on(self, *, back: bool) -> Motion:
        with self.lock:
            self.commit()
            entry = self.history.pop_undo() if back else self.history.pop_redo()
            if entry is None:
                raise MotionValueError(f"nothing to {'undo' if back else 'redo'}")
            if entry.motion:
                (self.session.undo if back else self.session.redo)()
            self._restore(entry.before if back else entry.after)
            self._clamp_frame()
            done = "undone" if back else "redone"
            self.message = f"{done}: {entry.what}" if entry.what else done
            self.save_settings()
            return self.session.motion

    @property
    def can_undo(self) -> bool:
        return self.history.can_undo or self._pending is not None

    @property
    def can_redo(self) -> bool:
        return self.history.can_redo and self._pending is None

    @property
    def unsaved(self) -> bool:
        """Whether there is work not yet exported or saved (a drag under way counts)."""
        return self.history.unsaved or self._pending is not None

    def snapshot(self) -> Snapshot:
        """The editor's data beside the motion (props, keys, speeds), for the undo history."""
        return Snapshot(
            tuple(p.to_dict() for p in self.props), tuple(self.keys), tuple(sorted(self.speeds.items()))
        )

    def _restore(self, snap: Snapshot) -> None:
        self.props = [prop_from_dict(d) for d in snap.props]
        self.keys = list(snap.keys)
        self.speeds = dict(snap.speeds)

    @contextmanager
    def _editor_step(self, what: str) -> Iterator[None]:
        """Record what the block changes in the props, keys or speeds as one undoable step."""
        before = self.snapshot()
        yield
        after = self.snapshot()
        if after != before:
            self.history.record(Entry(False, before, after, what))

    def _plain_history(self) -> EditorHistory:
        """A history of the session's applied steps alone (a recovered session without the
        editor's own record)."""
        snap = self.snapshot()
        h = EditorHistory([Entry(True, snap, snap, r["op"]) for r in self.session.history])
        h.version = h.saved = len(h.done)
        return h

    def _clamp_frame(self) -> None:
        n = self.session.motion.num_frames
        self.frame = int(min(max(self.frame, 0), n - 1))
        if self.play_range is not None:
            a, b = (int(min(max(x, 0), n - 1)) for x in self.play_range)
            self.play_range = None if (a, b) == (0, n - 1) or b <= a else (a, b)

    @property
    def playback(self) -> tuple[int, int]:
        """The frames ``[first, last]`` playback runs over: the playback range, or the motion."""
        return self.play_range if self.play_range is not None else (0, self.num_frames - 1)

    def set_play_range(self, first: int, last: int) -> tuple[int, int]:
        """Play only frames ``[first, last]`` (the whole motion when they are its ends)."""
        with self.lock:
            n = self.num_frames
            a, b = int(first), int(last)
            if not 0 <= a < b <= n - 1:
                raise MotionValueError(
                    f"a playback range is two frames 0 <= first < last <= {n - 1}, got {a}, {b}"
                )
            self.play_range = None if (a, b) == (0, n - 1) else (a, b)
            self.save_settings()
            return self.playback

    def set_frame(self, frame: int) -> int:
        with self.lock:
            self.commit()
            self.frame = int(min(max(int(frame), 0), self.num_frames - 1))
            return self.frame

    # --- validation -------------------------------------------------------------------------------------

    def validation(self) -> Any:
        """The Motion-Sphere validation of the session's motion (cached per motion)."""
        from ...sphere import validate

        with self.lock:
            m = self.session.motion
            if self._validation is None or self._validation[0] != id(m):
                self._validation = (id(m), validate(m, props=self.props, model=self.model))
            return self._validation[1]

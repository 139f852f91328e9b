"""The panels' actions on one tab's editor: keys, props, loading over unsaved work, export.

:class:`ActionsPart` is the part of :class:`~.app.ClientUI` behind the Keys, Props and File
tabs' buttons: each calls one :class:`~.state.EditorState` method and redraws what it changed;
a load over unsaved work asks first (``_confirm``, the open dialog).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MotionValueError
from .gate import check_pose, path_inside
from .props_view import prop_center
from .state import writable_extensions

__all__ = ["ActionsPart"]


class ActionsPart:
    """Keys, props, the replace-unsaved-work dialog, uploads and exports."""

    def replace_motion(self, what: str, fn: Callable[[], Any]) -> None:
        """Replace the tab's motion with ``fn()`` (a load), asking first when there is unsaved
        work; then clear what belonged to the old motion and frame the new one."""
        s = self.state
        with s.lock:
            self._end_gesture()
            if s.unsaved:
                self.ask_to_replace(what, fn)
                return
        self._replace_now(fn)

    def _replace_now(self, fn: Callable[[], Any]) -> None:
        with self.state.lock:
            fn()
            self._sphere_key = None
            self.panels.export_readout.content = ""
            self.panels.reach_readout.content = ""
            self.refresh(full=True)
            self.camera.frame("3/4")

    def ask_to_replace(self, what: str, fn: Callable[[], Any]) -> None:
        """The dialog: replace the unsaved work, or keep editing it."""
        gui = self.client.gui
        if self._confirm is not None:
            self._confirm.close()
        steps = len(self.state.history.done)
        with gui.add_modal("Replace unsaved work?") as modal:
            gui.add_markdown(
                f"This tab has unsaved changes ({steps} step(s) in its history). To {what}, they will be "
                "dropped: export or save them first (**File** tab) to keep them."
            )
            replace_button = gui.add_button("Replace the motion", color="red")
            keep_button = gui.add_button("Keep editing")
        self._confirm = modal

        def replace(event: Any) -> None:
            self._close_confirm()
            self._replace_now(fn)

        def keep(event: Any) -> None:
            self._close_confirm()
            self.state.message = "kept the unsaved work; nothing loaded"
            self.panels.status.content = self.status_text()

        self._on(replace_button, replace, "click")
        self._on(keep_button, keep, "click")

    def _close_confirm(self) -> None:
        if self._confirm is not None:
            self._confirm.close()
            self._confirm = None

    def _keys(self, fn: Callable[[], Any]) -> None:
        with self.state.lock:
            self._end_gesture()
            fn()
            self.panels.sync_keys(self.state)
            self.draw_sphere()
            self.panels.status.content = self.status_text()

    def set_key(self) -> None:
        """A key at the current frame (K)."""
        self._keys(lambda: self.state.capture_key())

    def remove_key(self) -> None:
        """Remove the key at the current frame (Delete)."""
        s = self.state
        if s.frame not in s.keys:
            raise MotionValueError(f"no key at frame {s.frame} to remove (keys: {s.keys or 'none'})")
        self._keys(lambda: s.delete_key(s.frame))

    def _key_action(self, event: Any) -> None:
        v = self.panels.key.value
        if not v.isdigit():
            raise MotionValueError("no key selected: capture one first")
        if event.target.value == "Go to":
            self.goto(int(v))
        else:
            self._keys(lambda: self.state.delete_key(int(v)))

    def _interval_speed(self, event: Any) -> None:
        v = self.panels.interval.value
        if ":" not in v:
            raise MotionValueError("no key interval: capture at least two keys")
        self._keys(lambda: self.state.set_speed(int(v.split(":")[0]), event.target.value))

    def _props(self, fn: Callable[[], Any]) -> None:
        with self.state.lock:
            self._end_gesture()
            out = fn()
            self.refresh(full=True)
            if out is not None and hasattr(out, "id"):
                self.panels.prop.value = out.id
                self._show_prop()

    def _show_prop(self) -> None:
        """The selected prop's size and position in its boxes."""
        pid = self.panels.prop.value
        for p in self.state.props:
            if p.id == pid:
                size = max(p.half_extents) if p.kind == "box" else p.radius  # type: ignore[union-attr]
                self.panels.prop_size.value = round(float(size), 3)
                self.panels.prop_position.value = tuple(round(float(x), 3) for x in prop_center(p))

    def _prop_typed(self, position: Any) -> None:
        pid = self.panels.prop.value
        if pid not in {p.id for p in self.state.props}:
            raise MotionValueError("no prop to move: add one first")
        self._props(lambda: self.state.move_prop(pid, np.asarray(position, dtype=float)))

    def on_prop_move(self, prop_id: str, position: np.ndarray, phase: str) -> None:
        position, _ = check_pose(position, (1.0, 0.0, 0.0, 0.0), f"prop {prop_id}")
        s = self.state
        with s.lock:
            if phase == "end":
                self._props(lambda: s.move_prop(prop_id, position))
            elif phase == "update":
                self.props.sync(s.props, s.touching(moved={prop_id: position}))

    def _uploaded(self, event: Any) -> None:
        f = event.target.value
        name, content = f.name, f.content
        self.panels.export_readout.content = f"reading {name}…"
        self.replace_motion(f"load {Path(name).name}", lambda: self.state.load_upload(name, content))

    def _export(self, event: Any) -> None:
        p, s = self.panels, self.state
        self._end_gesture()
        ext = p.export_format.value
        if ext not in writable_extensions():  # the gate allows only the dropdown's choices; still
            raise MotionValueError(f"{ext[:20]!r} is not a format the editor writes")
        if event.target.value == "Download":
            name, data = s.export_bytes(ext)
            self.client.send_file_download(name, data, save_immediately=True)
            p.export_readout.content = f"downloading {name} ({len(data) / 1e3:.0f} kB)"
            self.panels.status.content = self.status_text()
            return
        stem = Path(str(p.export_name.value)).name.strip() or "edited"
        stem = stem[: -len(ext)] if stem.lower().endswith(ext) else stem
        path = path_inside(self.app.export_dir, f"{stem}{ext}")
        written = s.export(path, overwrite=bool(p.export_overwrite.value))
        p.export_readout.content = f"saved **{written}**"
        s.message = f"exported {written.name}"
        self.panels.status.content = self.status_text()

"""The gizmos of one tab's editor: the handles a user drags, and what a drag does.

:class:`GizmoPart` is the part of :class:`~.app.ClientUI` that owns the scene's transform controls
(``gizmos``: in IK mode a hand, a foot, the chest and the pelvis, only the selected segment's
shown; in FK mode the selected joint's), the drag under way (``_drag``), the "not reached" hint
(``_labels``) and the drag timings (``timings``). A drag is previewed on each update (only the
latest pending update runs: :class:`Latest`) and recorded once at its end.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .choices import EFFECTORS
from .gate import RefusedValue, check_pose
from .state import effector_of

__all__ = ["GIZMO_PX", "GizmoPart", "Latest"]

#: Size of a gizmo on screen [px] (the chest's and pelvis' a little larger).
GIZMO_PX = 120.0


class Latest:
    """Run ``fn`` after every call, but skip calls that a newer one makes stale (drag updates)."""

    def __init__(self, fn: Callable[[], None]) -> None:
        self._fn = fn
        self._run = threading.Lock()
        self._flag = threading.Lock()
        self._dirty = False

    def __call__(self) -> None:
        with self._flag:
            self._dirty = True
        while True:
            if not self._run.acquire(blocking=False):
                return
            try:
                while True:
                    with self._flag:
                        if not self._dirty:
                            break
                        self._dirty = False
                    self._fn()
            finally:
                self._run.release()
            with self._flag:
                if not self._dirty:
                    return


class GizmoPart:
    """The mode's gizmos: built, placed on the body, and their drags turned into edits."""

    def rebuild_gizmos(self) -> None:
        """The mode's gizmos, drawn at a fixed size on screen: IK: a hand, a foot, the chest (turn)
        or the pelvis (move, turn), only the one of the selected segment; FK: the selected joint."""
        for g in self.gizmos.values():
            g.remove()
        self.gizmos.clear()
        scene = self.client.scene
        s = self.state
        if s.mode == "ik":
            for eff in EFFECTORS:
                self.gizmos[eff] = scene.add_transform_controls(
                    f"/gizmo/{eff}", scale=GIZMO_PX, fixed=True, disable_rotations=True, depth_test=False,
                    line_width=3.0, visible=False,
                )  # fmt: skip
            self.gizmos["chest"] = scene.add_transform_controls(
                "/gizmo/chest", scale=GIZMO_PX * 1.2, fixed=True, disable_axes=True, disable_sliders=True,
                depth_test=False, line_width=3.0, visible=False,
            )  # fmt: skip
            self.gizmos["pelvis"] = scene.add_transform_controls(
                "/gizmo/pelvis", scale=GIZMO_PX * 1.3, fixed=True, disable_sliders=True, depth_test=False,
                line_width=3.0, visible=False,
            )  # fmt: skip
        else:
            self.gizmos["fk"] = scene.add_transform_controls(
                "/gizmo/fk", scale=GIZMO_PX * 1.2, fixed=True, disable_axes=True, disable_sliders=True,
                depth_test=False, line_width=3.0,
            )  # fmt: skip
        for name, g in self.gizmos.items():
            g.on_update(self._gizmo_handler(name))
        self.place_gizmos()

    @property
    def active_gizmo(self) -> str | None:
        """The gizmo shown: the selected segment's IK handle, or the FK gizmo."""
        if self.state.mode != "ik":
            return "fk"
        return effector_of(self.state.selected)

    def place_gizmos(self, skip: str | None = None) -> None:
        s = self.state
        m = s.motion
        f = s.frame
        gp, gr = m.global_positions[f], m.global_rotations[f]
        idx = m.skeleton.index
        shown = self.active_gizmo
        for name, g in self.gizmos.items():
            visible = name == shown
            if g.visible != visible:
                g.visible = visible
            if name == skip or not visible:
                continue
            if name in EFFECTORS:
                g.position = tuple(float(x) for x in gp[idx(name)])
            elif name == "fk":
                g.position = tuple(float(x) for x in gp[idx(s.selected)])
                g.wxyz = tuple(float(x) for x in gr[idx(s.selected)])
            else:
                g.position = tuple(float(x) for x in gp[idx(name)])
                g.wxyz = tuple(float(x) for x in gr[idx(name)])
        if skip is None:
            self._show_target()

    def _gizmo_handler(self, name: str) -> Callable[[Any], None]:
        latest = Latest(lambda: self._gizmo_step(name, "update"))

        def handler(event: Any) -> None:
            t0 = time.perf_counter()
            if event.phase == "start":
                with self.state.lock:
                    self._end_gesture()
                    self.state.commit()
                    self._drag = {"name": name, "token": self._drag["token"] + 1}
                return
            if event.phase == "update":
                if self._drag["name"] != name:
                    return
                self._drag["t0"] = t0
                latest()
                return
            with self.state.lock:  # end: record the gesture (unless a pose of it was refused)
                refused = self._drag.get("refused", False)
                self._drag = {"name": None, "token": self._drag["token"] + 1}
                if not refused:
                    self._gizmo_step(name, "end")

        return self._guarded(handler)

    def _gizmo_step(self, name: str, phase: str) -> None:
        """Apply gizmo ``name``'s pose: previewed while dragging, recorded at the end."""
        g = self.gizmos.get(name)
        if g is None:
            return
        s = self.state
        preview = phase != "end"
        with s.lock:
            if preview and self._drag["name"] != name:
                return  # the drag ended meanwhile: its end was recorded
            t0 = self._drag.get("t0", time.perf_counter())
            try:
                pos, wxyz = check_pose(g.position, g.wxyz, f"the {name} gizmo")
            except RefusedValue:
                self._drag["refused"] = True  # the whole gesture is void: its end records nothing
                s.cancel()  # drop the drag's preview, put the gizmos back where the body is
                self.body.pose(s.motion, s.frame)
                self.place_gizmos()
                raise
            if name in EFFECTORS:
                s.reach(name, pos, preview=preview)
            elif name == "pelvis":
                s.move_pelvis(pos, wxyz, preview=preview)
            elif name == "chest":
                s.rotate_to(wxyz, joint="chest", preview=preview)
            else:
                s.rotate_to(wxyz, preview=preview)
            if preview:
                self.body.pose(s.motion, s.frame)
                self.timings.append((t0, time.perf_counter()))
                self._reach_hint(name)
            else:
                self.refresh(full=True)
                if name in EFFECTORS:
                    self._reach_hint(name)

    def _reach_hint(self, name: str) -> None:
        """A red line from the hand/foot to a target it could not reach, and a label beside the
        hand or foot (not on the gizmo, which is at the target)."""
        r = self.state.last_reach
        for h in self._labels.values():
            h.remove()
        self._labels.clear()
        text = ""
        if r is not None and name == r.effector and not r.reached and name in self.gizmos:
            m = self.state.motion
            at = m.global_positions[self.state.frame, m.skeleton.index(name)]
            target = np.asarray(r.target)
            scene = self.client.scene
            self._labels["line"] = scene.add_line_segments(
                "/hint/line",
                np.stack((at, target))[None].astype(np.float32),
                (230, 40, 40),
                thickness=3.0,
                thickness_units="screen",
            )
            away = at - target
            away[2] = 0.0
            n = float(np.linalg.norm(away))
            side = away / n * 0.12 if n > 1e-6 else np.zeros(3)
            self._labels["label"] = scene.add_label(
                "/hint/label",
                f"not reached ({100 * r.distance:.1f} cm)",
                position=tuple(float(x) for x in at + side + [0.0, 0.0, 0.1]),
                anchor="bottom-center",
            )
            why = r.why or "the closest valid pose"
            text = f"**not reached**: {name} stopped {100 * r.distance:.1f} cm short — {why}"
        elif r is not None and name == r.effector:
            text = f"{name}: reached"
        self.panels.reach_readout.content = text

    def _show_target(self) -> None:
        m, s = self.state.motion, self.state
        eff = self.panels.effector.value
        self.panels.target.value = tuple(
            round(float(x), 3) for x in m.global_positions[s.frame, m.skeleton.index(eff)]
        )

"""What one tab's editor draws over the body: the motion trail, the Motion-Sphere, the validation.

:class:`OverlayPart` is the part of :class:`~.app.ClientUI` that owns the trail's scene nodes
(``_trail``), the sphere beside the body in the 3D view (``sphere``, ``_sphere_key``: drawn again
only when its motion, bone or body changed) and the validation list's frames
(``_violation_frames``, one per violation button).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .panels import MAX_VIOLATION_BUTTONS
from .state import effector_of
from .views import ViewRequest

__all__ = ["OverlayPart"]

_SPHERE_AT = (0.0, -1.0, 1.1)
_SPHERE_SCALE = 0.32


class OverlayPart:
    """The trail, the Motion-Sphere (views panel and 3D view) and the validation readout."""

    def draw_trail(self) -> None:
        """The selected hand's, foot's or segment's path over ± ``trail_frames`` frames (past blue,
        ahead orange, a dot every 5 frames)."""
        s = self.state
        if self._trail is not None:
            for h in self._trail:
                h.remove()
            self._trail = None
        if not s.trail:
            return
        m = s.motion
        joint = effector_of(s.selected) if s.mode == "ik" else s.selected
        j = m.skeleton.index(joint if joint in m.skeleton.names else s.selected)
        a, b = max(0, s.frame - s.trail_frames), min(m.num_frames - 1, s.frame + s.trail_frames)
        if b <= a:
            return
        pts = np.asarray(m.global_positions[a : b + 1, j], dtype=np.float32)
        t = (np.arange(a, b + 1) - s.frame) / max(s.trail_frames, 1)
        rgb = (
            np.where((t < 0)[:, None], [[40, 110, 230]], [[240, 130, 20]]) * (1 - 0.65 * np.abs(t))[:, None]
            + 255 * 0.65 * np.abs(t)[:, None]
        )
        colours = np.stack((rgb[:-1], rgb[1:]), axis=1).astype(np.uint8)
        scene = self.client.scene
        line = scene.add_line_segments(
            "/trail/line",
            np.stack((pts[:-1], pts[1:]), axis=1),
            colours,
            thickness=3.0,
            thickness_units="screen",
        )
        dots = np.flatnonzero((np.arange(a, b + 1) - s.frame) % 5 == 0)
        cloud = scene.add_point_cloud(
            "/trail/dots", pts[dots], rgb[dots].astype(np.uint8), point_size=0.018, point_shape="circle"
        )
        self._trail = (line, cloud)

    def draw_sphere(self, force: bool = False) -> None:
        """The selected bone's Motion-Sphere: the picture of the views panel (always) and the sphere
        beside the body in the 3D view (when asked for), with the before-edit motion."""
        s = self.state
        p = self.panels
        m = s.session.motion
        compare = s.session.base if p.sphere_compare.value and s.session.can_undo else None
        self.views.update(
            ViewRequest(
                m, compare, s.selected, min(s.frame, m.num_frames - 1), tuple(s.keys), s.model, s.sphere_views
            )  # fmt: skip
        )
        if not s.sphere_3d:
            if self.sphere is not None:
                self.sphere.remove()
                self.sphere = None
        else:
            from ..sphere.render_viser import SphereView
            from ..sphere.scene import bone_scene

            key = (id(m), s.selected, id(compare), id(s.model))
            if self.sphere is None:
                self.sphere = SphereView(
                    self.client.scene, "/sphere", position=_SPHERE_AT, scale=_SPHERE_SCALE, subdivisions=4
                )
                force = True
            if force or key != self._sphere_key:
                scene = bone_scene(m, s.selected, compare=compare, names=("now", "before edits"))
                self.sphere.show(scene, current_frame=min(s.frame, m.num_frames - 1))
                self._sphere_key = key
            else:
                self.sphere.set_frame(min(s.frame, m.num_frames - 1))
        p.sphere_readout.content = (
            f"**Motion-Sphere of {s.selected}** (the panel on the left): light = allowed (KCA), dark = "
            "forbidden (KUA); red = now, beads coloured by twist, blue = before the edits, white ring = "
            "this frame"
        )

    def draw_validation(self) -> None:
        report = self.state.validation()
        p = self.panels
        lines = [f"**Validation: {'OK' if report.ok else 'problems found'}**"]
        self._violation_frames = []
        items: list[tuple[str, int]] = []
        for bone, r in report.bones.items():
            for run in r.runs:
                items.append(
                    (
                        f"{bone}: frames {run[0]}–{run[1] - 1} outside its area ({r.max_excursion_deg:.0f}°)",
                        run[0],
                    )
                )
            for run in r.twist_runs:
                items.append((f"{bone}: twist frames {run[0]}–{run[1] - 1}", run[0]))  # runs are half-open
            for run in r.jump_runs:  # a flipped sensor: the orientation jumps in and out
                items.append((f"{bone}: flipped frames {run[0]}–{run[1] - 1}", run[0]))
        failed = report.failed_checks
        if failed:
            lines.append("position checks failing: " + ", ".join(failed))
        if not items:
            lines.append("no bone leaves its allowed area")
        else:
            lines.append(f"{len(items)} violation(s); click one to jump to it")
        p.validation.content = "  \n".join(lines)
        for k, b in enumerate(p.violations):
            if k < len(items) and k < MAX_VIOLATION_BUTTONS:
                b.label, b.visible = items[k][0], True
                self._violation_frames.append(items[k][1])
            else:
                b.visible = False

    def _violation_clicked(self, k: int) -> Callable[[Any], None]:
        def fn(event: Any) -> None:
            if k < len(self._violation_frames):
                self.goto(self._violation_frames[k])

        return fn

"""The editor's GUI panels, built on one viser client: handles only, no editing logic.

:class:`Panels` creates the controls (timeline, history, and the tabs Pose, Keys, Ops, Props,
Sphere, File; the Ops tab and the save controls come from :mod:`.ops_panel`) and
:meth:`Panels.sync` shows an :class:`~motionsphere.editor.state.EditorState` in them; what the
controls do is wired by :class:`motionsphere.editor.app.ClientUI`. Values the server sets
call the handles' callbacks with ``event.client is None``; the wiring ignores those, so only the
user's own gestures edit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..humanoid import VARIANTS
from .camera import PRESETS
from .choices import EFFECTORS, FALLOFFS, FOOT_MODES, KEY_SPEEDS, SCOPES
from .gate import MAX_DRAG_M
from .ops_panel import OpsPanel, SavePanel
from .page import CHANNEL_LABEL
from .state import MAX_NEW_FRAMES, MAX_TRAIL_FRAMES, EditorState, writable_extensions
from .views import SPHERE_VIEWS

__all__ = ["CAMERA_BUTTONS", "MAX_VIOLATION_BUTTONS", "PLAYBACK_SPEEDS", "Panels"]

PLAYBACK_SPEEDS = {"0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "2x": 2.0}
MAX_VIOLATION_BUTTONS = 6
_MODES = {"IK": "ik", "FK": "fk"}
#: The camera buttons: "Frame (F)" keeps the viewing direction, the others are presets.
CAMERA_BUTTONS = {"Frame (F)": None, **{name.capitalize(): name for name in PRESETS}}


class Panels:
    """Every GUI handle of one client's editor."""

    def __init__(self, gui: Any, state: EditorState) -> None:
        self.gui = gui
        names = state.motion.skeleton.names
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        self.status = gui.add_markdown("**motionsphere editor**")

        with gui.add_folder("Timeline"):
            self.frame = gui.add_slider("Frame", 0, max(1, state.num_frames - 1), 1, state.frame)
            self.time = gui.add_markdown("")
            self.play = gui.add_button("Play", icon=None, hint="Space")
            self.loop = gui.add_checkbox("Loop", state.loop)
            self.speed = gui.add_dropdown("Speed", tuple(PLAYBACK_SPEEDS), initial_value="1x")
            a, b = state.playback
            self.play_range = gui.add_multi_slider(
                "Play range", 0, max(1, state.num_frames - 1), 1, (a, b), min_range=1
            )
            self.history = gui.add_button_group("History", ("Undo", "Redo"))
            self.help = gui.add_button("Keyboard shortcuts (?)")

        tabs = gui.add_tab_group()
        with tabs.add_tab("Pose"):
            self.mode = gui.add_dropdown(
                "Mode",
                tuple(_MODES),
                initial_value="IK" if state.mode == "ik" else "FK",
                hint="IK: drag a hand, foot, the chest or the pelvis. FK: click a segment and turn it.",
            )
            self.segment = gui.add_dropdown("Segment", names, initial_value=state.selected)
            self.dofs = [gui.add_slider(f"DoF {i}", -180.0, 180.0, 0.5, 0.0) for i in range(3)]
            self.dof_readout = gui.add_markdown("")
            self.scope = gui.add_dropdown("Edit scope", tuple(SCOPES), initial_value=state.scope)
            self.window = gui.add_slider("Window ± frames", 1, 120, 1, state.window)
            self.falloff = gui.add_dropdown("Falloff", tuple(FALLOFFS), initial_value=state.falloff)
            self.feet = gui.add_dropdown(
                "Feet",
                FOOT_MODES,
                initial_value=state.foot_mode,
                hint="fixed: a pelvis move keeps the feet planted",
            )
            self.props_stop = gui.add_checkbox("Props stop the limb", state.props_stop)
            self.effector = gui.add_dropdown("IK effector", EFFECTORS, initial_value="r_hand")
            self.target = gui.add_vector3(
                "IK target [m]", (0.0, 0.0, 0.0), min=(-MAX_DRAG_M,) * 3, max=(MAX_DRAG_M,) * 3, step=0.01
            )
            self.reach = gui.add_button("Reach target")
            self.reach_readout = gui.add_markdown("")

        with tabs.add_tab("View"):
            self.camera = gui.add_button_group("Camera", tuple(CAMERA_BUTTONS))
            self.camera_readout = gui.add_markdown(
                "Front, Side and Top use a long lens (nearly orthographic: viser has no orthographic camera)."
            )
            self.follow = gui.add_checkbox(
                "Follow the body", state.follow, hint="the camera moves with the pelvis"
            )
            self.trail = gui.add_checkbox(
                "Motion trail",
                state.trail,
                hint="the selected hand's, foot's or segment's path around this frame",
            )
            self.trail_frames = gui.add_slider("Trail ± frames", 1, MAX_TRAIL_FRAMES, 1, state.trail_frames)

        with tabs.add_tab("Keys"):
            self.capture = gui.add_button("Capture key at this frame")
            self.keys_readout = gui.add_markdown("")
            self.key = gui.add_dropdown("Key", ("(none)",))
            self.key_actions = gui.add_button_group("Key actions", ("Go to", "Delete"))
            self.interval = gui.add_dropdown("Interval", ("(none)",))
            self.interval_speed = gui.add_dropdown("Interval speed", KEY_SPEEDS, initial_value="keep")
            self.rebuild = gui.add_button("Rebuild by SLERP")
            self.scratch_frames = gui.add_number("New motion frames", 61, min=2, max=MAX_NEW_FRAMES, step=1)
            self.scratch = gui.add_button("New from attention pose")

        with tabs.add_tab("Ops"):
            self.ops = OpsPanel(gui, state)

        with tabs.add_tab("Props"):
            self.add_prop = gui.add_button_group("Add", ("sphere", "bar", "box"))
            self.prop = gui.add_dropdown("Prop", ("(none)",))
            self.prop_position = gui.add_vector3(
                "Position [m]", (0.0, 0.0, 0.0), min=(-MAX_DRAG_M,) * 3, max=(MAX_DRAG_M,) * 3, step=0.01
            )
            self.prop_size = gui.add_number("Size [m]", 0.08, min=0.005, max=2.0, step=0.005)
            self.prop_remove = gui.add_button("Remove prop")
            self.props_readout = gui.add_markdown("")

        with tabs.add_tab("Sphere"):
            self.sphere_views = gui.add_dropdown(
                "Sphere views", SPHERE_VIEWS, initial_value=state.sphere_views
            )
            self.sphere_compare = gui.add_checkbox("Before-edit overlay", True)
            self.sphere_show = gui.add_checkbox(
                "Sphere in the 3D view", state.sphere_3d, hint="also draw the sphere beside the body"
            )
            self.sphere_readout = gui.add_markdown("")
            self.validation = gui.add_markdown("")
            self.violations = [
                gui.add_button(f"violation {i}", visible=False) for i in range(MAX_VIOLATION_BUTTONS)
            ]

        with tabs.add_tab("File"):
            self.source = gui.add_markdown("")
            self.upload = gui.add_upload_button(
                "Load a motion file", hint="BVH, glTF, FBX, OpenIA, CSV... (50 MB)"
            )
            exts = writable_extensions()
            self.export_format = gui.add_dropdown("Export format", exts, initial_value=exts[0])
            self.export_name = gui.add_text("File name", "edited")
            self.export_overwrite = gui.add_checkbox("Overwrite", False)
            self.export_actions = gui.add_button_group("Export", ("Save on server", "Download"))
            self.export_readout = gui.add_markdown("")
            self.save = SavePanel(gui)
            self.variant = gui.add_dropdown("Body", VARIANTS, initial_value=state.model.variant)
            self.height = gui.add_slider("Height [m]", 1.2, 2.2, 0.01, round(state.model.height, 2))
        self.tabs = tabs
        self.channel = gui.add_text(CHANNEL_LABEL, "")  # hidden: the page's script writes here (.page)

    # --- showing the state ---------------------------------------------------------------------------

    def sync(self, state: EditorState) -> None:
        """Show ``state`` in every control (values set here do not edit: see the module docstring)."""
        n = state.num_frames
        self.frame.max = max(1, n - 1)
        self.frame.value = state.frame
        self.sync_play_range(state)
        self.set_key_marks(state.keys)
        self.sync_time(state)
        self.loop.value = state.loop
        self.play.label = "Pause" if state.playing else "Play"
        self.mode.value = "IK" if state.mode == "ik" else "FK"
        self.segment.value = state.selected
        self.scope.value = state.scope
        self.window.value = state.window
        self.falloff.value = state.falloff
        self.feet.value = state.foot_mode
        self.props_stop.value = state.props_stop
        self.sync_dofs(state)
        self.sync_keys(state)
        self.sync_props(state, None)
        self.ops.sync(state)
        self.follow.value = state.follow
        self.trail.value = state.trail
        self.trail_frames.value = state.trail_frames
        self.sphere_views.value = state.sphere_views
        self.sphere_show.value = state.sphere_3d
        self.source.content = (
            f"**Motion:** {state.session.source or state.motion.metadata.get('source') or 'unsaved'}"
        )
        self.variant.value = state.model.variant
        self.height.value = round(state.model.height, 2)

    def sync_play_range(self, state: EditorState) -> None:
        top = max(1, state.num_frames - 1)
        if self.play_range.max != top:
            self.play_range.value = (0, 1)  # within any range, while the range changes
            self.play_range.max = top
        self.play_range.value = tuple(int(x) for x in state.playback)

    def sync_time(self, state: EditorState) -> None:
        n, f, fps = state.num_frames, state.frame, state.motion.fps
        self.time.content = (
            f"frame **{f}** / {n - 1} · **{f / fps:.3f} s** / {(n - 1) / fps:.3f} s at {fps:g} Hz"
        )

    def set_key_marks(self, keys: list[int]) -> None:
        from viser._messages import GuiSliderMark

        marks = tuple(GuiSliderMark(value=float(k), label=str(k)) for k in keys) or None
        try:
            self.frame._marks = marks
        except Exception:  # noqa: BLE001 - marks are cosmetic
            pass

    def sync_dofs(self, state: EditorState, skip: str | None = None) -> None:
        """The DoF sliders and readout of the selected joint (not the slider ``skip``, which the
        user is dragging: the page has its value)."""
        values = state.dof_values()
        limits = state.dof_limits()
        names = list(values)
        for i, slider in enumerate(self.dofs):
            if i < len(names):
                if names[i] == skip:
                    continue
                lo, hi = limits[names[i]]
                slider.label = names[i]
                slider.min, slider.max = round(lo, 1), round(hi, 1)
                slider.value = float(np.clip(round(values[names[i]], 1), round(lo, 1), round(hi, 1)))
                slider.visible = True
            else:
                slider.visible = False
        if not names:
            text = f"**{state.selected}** is locked (no DoF)"
        else:
            at_limit = [
                d for d in names if min(abs(values[d] - limits[d][0]), abs(values[d] - limits[d][1])) < 0.05
            ]
            parts = [f"{d} {values[d]:.1f}° ({limits[d][0]:.0f}…{limits[d][1]:.0f}°)" for d in names]
            text = f"**{state.selected}**: " + ", ".join(parts)
            if at_limit:
                text += f"  \n**at the limit:** {', '.join(at_limit)}"
        self.dof_readout.content = text

    def sync_keys(self, state: EditorState) -> None:
        keys = state.keys
        if keys:
            rows = []
            for i, k in enumerate(keys):
                speed = f" → {state.speeds.get(i, 'keep')}" if i < len(keys) - 1 else ""
                rows.append(f"{k} ({k / state.motion.fps:.2f} s){speed}")
            self.keys_readout.content = "**Keys:** " + " · ".join(rows)
        else:
            self.keys_readout.content = "**Keys:** none yet: capture the current frame's pose"
        opts = tuple(str(k) for k in keys) or ("(none)",)
        self.key.options = opts
        cur = str(state.frame) if str(state.frame) in opts else opts[0]
        self.key.value = cur
        ints = tuple(f"{i}: {keys[i]}→{keys[i + 1]}" for i in range(len(keys) - 1)) or ("(none)",)
        self.interval.options = ints
        self.set_key_marks(keys)

    def sync_props(self, state: EditorState, touching: dict[str, bool] | None) -> None:
        ids = tuple(p.id for p in state.props) or ("(none)",)
        self.prop.options = ids
        if touching is not None:
            if state.props:
                rows = [
                    f"{p.id}: {'**touched**' if touching.get(p.id) else 'not touched'}" for p in state.props
                ]
                self.props_readout.content = "At this frame: " + " · ".join(rows)
            else:
                self.props_readout.content = "No props: add a target sphere, a bar or a box"

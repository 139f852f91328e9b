"""The editor's Ops tab and library/scenario controls: their handles and what they do.

:class:`OpsPanel` builds the controls of the whole-motion operations (trim, duplicate a chunk,
mirror a limb, change the speed, join or blend with a library motion) inside the Ops tab, and
:class:`SavePanel` those of "Save to library" and "Save as scenario" inside the File tab.
:func:`wire` connects both to a :class:`~motionsphere.editor.app.ClientUI`: every button calls
one :class:`~motionsphere.editor.state.EditorState` method (one undoable session step), and an
error is shown in the page and changes nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import MotionValueError
from .choices import BLEND_MASKS, LIMBS, RESAMPLE_SPEEDS
from .gate import path_inside
from .state import EditorState

if TYPE_CHECKING:
    from .app import ClientUI

__all__ = ["MAX_BLEND_FRAMES", "NO_MOTION", "OpsPanel", "SavePanel", "wire"]

#: The library dropdown's entry when the library holds no motion.
NO_MOTION = "(none)"
#: Longest seam of a join [frames].
MAX_BLEND_FRAMES = 600
_FACTOR = "factor"


class OpsPanel:
    """Handles of the Ops tab (build it inside ``tabs.add_tab("Ops")``)."""

    def __init__(self, gui: Any, state: EditorState) -> None:
        n = state.num_frames
        self._frames = n
        self.readout = gui.add_markdown("")
        with gui.add_folder("Trim"):
            self.trim_start = gui.add_number("Trim start", 0, min=0, max=n, step=1)
            self.trim_stop = gui.add_number("Trim stop", n, min=1, max=n, step=1)
            self.trim = gui.add_button("Trim", hint="keep frames [start, stop), stop excluded")
        with gui.add_folder("Duplicate a chunk"):
            self.dup_start = gui.add_number("Chunk start", 0, min=0, max=n, step=1)
            self.dup_stop = gui.add_number("Chunk stop", min(n, 2), min=1, max=n, step=1)
            self.dup_times = gui.add_number("Times", 1, min=1, max=100, step=1)
            self.dup_pingpong = gui.add_checkbox("Ping-pong", False, hint="each copy goes back, then on")
            self.duplicate = gui.add_button("Duplicate chunk")
        with gui.add_folder("Mirror a limb"):
            self.limb = gui.add_dropdown("Limb", tuple(LIMBS), initial_value="r_arm")
            self.mirror = gui.add_button("Mirror onto the other side")
        with gui.add_folder("Speed"):
            self.speed = gui.add_dropdown("New speed", (*RESAMPLE_SPEEDS, _FACTOR), initial_value="fast")
            self.speed_factor = gui.add_number("Speed factor", 1.25, min=0.05, max=20.0, step=0.05)
            self.change_speed = gui.add_button("Change speed", hint="2 = twice as fast (half the frames)")
        with gui.add_folder("Join or blend"):
            self.other = gui.add_dropdown("Library motion", (NO_MOTION,))
            self.refresh_library = gui.add_button("Refresh library list")
            self.open_other = gui.add_button("Open it for editing", hint="a new session on that motion")
            self.blend_frames = gui.add_number("Blend frames", 10, min=0, max=MAX_BLEND_FRAMES, step=1)
            self.join = gui.add_button("Join after this motion")
            self.weight = gui.add_slider("Blend weight", 0.0, 1.0, 0.05, 0.5)
            self.mask = gui.add_dropdown("Blend mask", tuple(BLEND_MASKS), initial_value="whole body")
            self.blend = gui.add_button("Blend with it")

    def sync(self, state: EditorState) -> None:
        """Show the frame count; when it changed, the range boxes follow (stop = the new end)."""
        n = state.num_frames
        self.readout.content = f"**{n} frames** (0..{n - 1}); ranges are [start, stop), stop excluded"
        if n != self._frames:
            self._frames = n
            for box in (self.trim_start, self.trim_stop, self.dup_start, self.dup_stop):
                box.max = n  # the range the server accepts follows the motion
            self.trim_stop.value = n
            for box in (self.trim_start, self.dup_start, self.dup_stop):
                box.value = min(int(box.value), n)

    def set_library(self, ids: list[str]) -> None:
        """Show the library's ids in the dropdown (keeping the chosen one if it is still there)."""
        keep = self.other.value
        self.other.options = tuple(ids) or (NO_MOTION,)
        if keep in ids:
            self.other.value = keep


class SavePanel:
    """Handles of "Save to library" and "Save as scenario" (build them inside the File tab)."""

    def __init__(self, gui: Any) -> None:
        with gui.add_folder("Save to library"):
            self.library_id = gui.add_text("Library id", "")
            self.tags = gui.add_text("Tags", "", hint="key=value, comma separated: action=hook, speed=fast")
            self.save_library = gui.add_button("Save to library")
        with gui.add_folder("Save as scenario"):
            self.scenario_name = gui.add_text("Scenario name", "session")
            self.save_scenario = gui.add_button(
                "Save as scenario", hint="the history as a replayable scenario file (Overwrite above applies)"
            )
        self.readout = gui.add_markdown("")


def _frame_number(handle: Any, what: str) -> int:
    v = float(handle.value)
    if not v.is_integer():
        raise MotionValueError(f"{what} must be a whole frame number, got {v:g}")
    return int(v)


def wire(ui: ClientUI, ops: OpsPanel, save: SavePanel) -> None:
    """Connect the Ops tab and the save controls to ``ui``'s state (user events only)."""
    s = ui.state

    def edited(fn: Any) -> Any:
        def run(event: Any) -> None:
            ui._edited(lambda: fn())

        return run

    def speed() -> Any:
        v = ops.speed.value
        return s.change_speed(float(ops.speed_factor.value) if v == _FACTOR else v)

    def refresh_library(event: Any = None) -> None:
        ops.set_library(s.library.ids() if s.library is not None else [])
        n = len(ops.other.options) if ops.other.options != (NO_MOTION,) else 0
        ops.readout.content = f"library: {n} motion(s) in {s.library.path if s.library else 'none'}"

    def save_library(event: Any) -> None:
        with s.lock:
            lid = s.save_to_library(str(save.library_id.value), str(save.tags.value))
            save.readout.content = f"saved **library:{lid}**"
            refresh_library()
            ui.panels.status.content = ui.status_text()

    def save_scenario(event: Any) -> None:
        name = str(save.scenario_name.value).strip().removesuffix(".yaml") or "session"
        if "/" in name or "\\" in name or name.startswith("."):
            raise MotionValueError(f"scenario name {name!r} must be a plain file name")
        with s.lock:
            path = s.save_scenario(
                path_inside(ui.app.export_dir, f"{name}.yaml"),
                overwrite=bool(ui.panels.export_overwrite.value),
            )
            uses = s.library is not None and "library:" in path.read_text("utf-8")
            hint = f"; replay with library {s.library.path}" if uses and s.library is not None else ""
            save.readout.content = f"saved scenario **{path}**{hint}"
            ui.panels.status.content = ui.status_text()

    ui._on(
        ops.trim,
        edited(
            lambda: s.trim(
                _frame_number(ops.trim_start, "trim start"), _frame_number(ops.trim_stop, "trim stop")
            )
        ),
        "click",
    )
    ui._on(
        ops.duplicate,
        edited(
            lambda: s.duplicate(
                _frame_number(ops.dup_start, "chunk start"),
                _frame_number(ops.dup_stop, "chunk stop"),
                _frame_number(ops.dup_times, "times"),
                bool(ops.dup_pingpong.value),
            )
        ),
        "click",
    )
    ui._on(ops.mirror, edited(lambda: s.mirror_limb(ops.limb.value)), "click")
    ui._on(ops.change_speed, edited(speed), "click")
    ui._on(
        ops.join,
        edited(lambda: s.join_library(ops.other.value, _frame_number(ops.blend_frames, "blend frames"))),
        "click",
    )
    ui._on(
        ops.blend,
        edited(lambda: s.blend_library(ops.other.value, float(ops.weight.value), ops.mask.value)),
        "click",
    )
    ui._on(ops.refresh_library, refresh_library, "click")
    def open_other(event: Any) -> None:
        entry = str(ops.other.value)  # now: the box may change while the user is asked
        ui.replace_motion(f"open {entry}", lambda: s.load_library(entry))

    ui._on(ops.open_other, open_other, "click")
    ui._on(save.save_library, save_library, "click")
    ui._on(save.save_scenario, save_scenario, "click")
    ui._guarded(refresh_library)()

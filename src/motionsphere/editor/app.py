"""The editor server: a viser app where every browser tab edits its own motion.

:class:`EditorApp` starts a :class:`viser.ViserServer` (127.0.0.1 by default, refusing pages of
other origins: :mod:`.origin`) and, for each connecting page, finds the tab's
:class:`~motionsphere.editor.state.EditorState` (see :mod:`.store`) and builds a :class:`ClientUI`
on that client only: the body, the gizmos, the props, the Motion-Sphere and the panels. Every value
the page sends is checked before it reaches them (:mod:`.gate`). A gesture calls the state (which
records a session operation) and the UI redraws what changed. A playback thread advances playing
tabs.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MotionError, MotionValueError
from ..motion import Motion
from . import ops_panel
from .actions import ActionsPart
from .body import BodyView, head_height
from .camera import DEFAULT_FOV, CameraControl
from .choices import EFFECTORS
from .curves import frame_at
from .gate import Gate, check_value
from .gizmos import GizmoPart
from .keys import install_shortcuts, shortcut_rows
from .origin import OriginPolicy, start_server
from .overlays import OverlayPart
from .page import PageEvent, page_script, parse_event
from .panels import CAMERA_BUTTONS, PLAYBACK_SPEEDS, Panels
from .props_view import PropsView
from .state import MAX_UPLOAD_BYTES, EditorLibrary, EditorState, effector_of
from .store import TabStore, default_autosave_dir
from .views import ViewsPanel

__all__ = ["ClientUI", "EditorApp", "serve"]

_TAB_KEY = "motionsphere-tab"
_CAMERA = {"position": (3.7, -2.3, 1.6), "look_at": (0.25, -0.05, 0.95)}
#: Width of the control panel, docked on the right [px].
PANEL_WIDTH = 400


def _tab_script(client_id: int) -> str:
    """JavaScript run in the page: its tab id from sessionStorage (made once), handed back via
    viser's localStorage channel under a key only this connection asks for."""
    return (
        "(function(){var k='" + _TAB_KEY + "',id=null;try{id=sessionStorage.getItem(k);}catch(e){}"
        "if(!id){id=((window.crypto&&crypto.randomUUID)?crypto.randomUUID():"
        "(Math.random().toString(36).slice(2)+Date.now().toString(36))).replace(/[^A-Za-z0-9]/g,'');"
        "try{sessionStorage.setItem(k,id);}catch(e){}}"
        "try{localStorage.setItem('viser-user:" + _TAB_KEY + "-" + str(client_id) + "',id);}catch(e){}})();"
    )


def _set_tab_script(tab: str) -> str:
    return "try{sessionStorage.setItem('" + _TAB_KEY + "','" + tab + "');}catch(e){}"


class ClientUI(GizmoPart, OverlayPart, ActionsPart):
    """One browser tab's editor: scene nodes and panels bound to its :class:`EditorState`.

    The gizmos and their drags are :class:`~.gizmos.GizmoPart`'s, the trail, sphere and validation
    readout :class:`~.overlays.OverlayPart`'s, the Keys, Props and File actions
    :class:`~.actions.ActionsPart`'s; this class builds the scene and the panels, wires the
    controls, and holds the timeline (frame, playback), selection and mode.
    """

    def __init__(self, app: EditorApp, client: Any, tab: str, state: EditorState) -> None:
        self.app = app
        self.client = client
        self.tab = tab
        self.state = state
        self.timings: list[tuple[float, float]] = []  # (gizmo event received, pose queued) [s]
        self._drag: dict[str, Any] = {"name": None, "token": 0}
        self._gesture: tuple | None = None  # the slider gesture under way (previewed, not recorded)
        self._released: str | None = None  # a slider let go before its last value arrived (its id)
        self._last_tick = time.perf_counter()
        self._frame_acc = float(state.frame)
        self._sphere_key: Any = None
        self._violation_frames: list[int] = []
        self._confirm: Any = None  # the open "replace unsaved work?" dialog
        # before any control exists: every value and upload the page sends is checked
        self.gate = Gate(client.gui, self.show_error, MAX_UPLOAD_BYTES)
        scene = client.scene
        scene.set_up_direction("+z")
        scene.add_grid(
            "/ground",
            width=12.0,
            height=12.0,
            plane="xy",
            cell_size=0.25,
            section_size=1.0,
            cell_color=(200, 200, 205),
            section_color=(150, 150, 160),
        )
        self.panels = Panels(client.gui, state)
        self.views = ViewsPanel(client.gui)
        self.body = BodyView(scene, state.model, on_click=self._guarded(self.on_segment_click))
        self.props = PropsView(scene, self._guarded(self.on_prop_move))
        self.camera = CameraControl(client.camera, state, head=head_height(state.model))
        self.gizmos: dict[str, Any] = {}
        self._labels: dict[str, Any] = {}
        self._trail: Any = None
        self.sphere: Any = None
        self._wire()
        self.commands = install_shortcuts(client.gui, self._shortcut_actions())
        from viser import _messages

        client._websock_connection.queue_message(
            _messages.RunJavascriptMessage(
                source=page_script(self.panels.channel._impl.uuid, shortcut_rows())
            )
        )
        with state.lock:
            self.body.select(state.selected)
            self.rebuild_gizmos()
            self.refresh(full=True)
            if not self.camera.restore():
                self.camera.frame("3/4")
        client.camera.on_update(self._guarded(lambda cam: self.camera.reported()))

    # --- helpers ------------------------------------------------------------------------------------------

    def _guarded(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` with user errors shown in the page (status + notification), never raised into viser."""

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return fn(*args, **kwargs)
            except MotionError as e:
                self.show_error(str(e))
            except Exception as e:  # noqa: BLE001 - a bug must not take the server down
                traceback.print_exc()
                self.show_error(f"internal error: {type(e).__name__}: {e}")
            return None

        return wrapper

    def show_error(self, text: str) -> None:
        self.state.message = text
        self.panels.status.content = f"**Error:** {text}"
        try:
            self.client.add_notification("motionsphere", text, color="red", auto_close_seconds=8.0)
        except Exception:  # noqa: BLE001 - the client may have gone
            pass

    def _on(self, handle: Any, fn: Callable[[Any], None], kind: str = "update") -> None:
        """Attach ``fn(event)`` for user events only (server-side assignments carry no client)."""

        def cb(event: Any) -> None:
            if event.client is None:
                return
            fn(event)

        g = self._guarded(cb)
        if kind == "click":
            handle.on_click(g)
        elif kind == "upload":
            handle.on_upload(g)
        else:
            handle.on_update(g)

    # --- wiring -------------------------------------------------------------------------------------------

    def _wire(self) -> None:
        p, s = self.panels, self.state
        self._on(p.frame, lambda e: self.goto(int(e.target.value)))
        self._on(p.play, lambda e: self.toggle_play(), "click")
        self._on(p.loop, lambda e: self._set("loop", bool(e.target.value)))
        self._on(p.speed, lambda e: self._set("speed", PLAYBACK_SPEEDS[e.target.value]))
        self._on(p.play_range, lambda e: self.set_play_range(*e.target.value))
        self._on(p.history, lambda e: self.undo() if e.target.value == "Undo" else self.redo(), "click")
        self._on(p.help, lambda e: self.show_help(), "click")
        self._on(p.mode, lambda e: self.set_mode("ik" if e.target.value == "IK" else "fk"))
        self._on(p.segment, lambda e: self.select(e.target.value))
        for slider in p.dofs:
            self._on(slider, self._dof_changed(slider))
        self._on(p.scope, lambda e: self._set("scope", e.target.value))
        self._on(p.window, lambda e: self._set("window", int(e.target.value)))
        self._on(p.falloff, lambda e: self._set("falloff", e.target.value))
        self._on(p.feet, lambda e: self._set("foot_mode", e.target.value))
        self._on(p.props_stop, lambda e: self._set("props_stop", bool(e.target.value)))
        self._on(p.effector, lambda e: self._effector_chosen(e.target.value))
        self._on(p.reach, lambda e: self.reach_to(p.effector.value, np.asarray(p.target.value)), "click")
        self._on(p.camera, lambda e: self.frame_camera(CAMERA_BUTTONS[e.target.value]), "click")
        self._on(p.follow, lambda e: self._set("follow", bool(e.target.value)))
        self._on(p.trail, lambda e: self._view_setting("trail", bool(e.target.value)))
        self._on(p.trail_frames, lambda e: self._view_setting("trail_frames", int(e.target.value)))
        self._on(p.capture, lambda e: self.set_key(), "click")
        self._on(p.key_actions, self._key_action, "click")
        self._on(p.interval_speed, self._interval_speed)
        self._on(p.rebuild, lambda e: self._edited(s.rebuild), "click")
        self._on(
            p.scratch,
            lambda e: self.replace_motion(
                "start a new motion", lambda: s.new_from_attention(int(p.scratch_frames.value))
            ),
            "click",
        )
        self._on(p.add_prop, lambda e: self._props(lambda: s.add_prop(e.target.value)), "click")
        self._on(p.prop, lambda e: self._show_prop())
        self._on(
            p.prop_size, lambda e: self._props(lambda: s.resize_prop(p.prop.value, float(e.target.value)))
        )
        self._on(p.prop_position, lambda e: self._prop_typed(e.target.value))
        self._on(p.prop_remove, lambda e: self._props(lambda: s.remove_prop(p.prop.value)), "click")
        self._on(p.sphere_show, lambda e: self._view_setting("sphere_3d", bool(e.target.value)))
        self._on(p.sphere_compare, lambda e: self.draw_sphere(force=True))
        self._on(p.sphere_views, lambda e: self._view_setting("sphere_views", e.target.value))
        for k, b in enumerate(p.violations):
            self._on(b, self._violation_clicked(k), "click")
        self._on(p.upload, self._uploaded, "upload")
        self._on(p.export_actions, self._export, "click")
        self._on(
            p.variant, lambda e: self._reloaded(lambda: s.set_body(e.target.value, float(p.height.value)))
        )
        self._on(
            p.height, lambda e: self._reloaded(lambda: s.set_body(p.variant.value, float(e.target.value)))
        )
        self._on(p.channel, lambda e: self.on_page_event(parse_event(str(e.target.value))))
        ops_panel.wire(self, p.ops, p.save)

    def _shortcut_actions(self) -> dict[str, Callable[[], None]]:
        g = self._guarded
        return {
            "undo": g(self.undo),
            "redo": g(self.redo),
            "play": g(self.toggle_play),
            "previous": g(lambda: self.step(-1)),
            "next": g(lambda: self.step(1)),
            "previous_key": g(lambda: self.step_key(-1)),
            "next_key": g(lambda: self.step_key(1)),
            "first": g(lambda: self.goto(self.state.playback[0])),
            "last": g(lambda: self.goto(self.state.playback[1])),
            "key": g(self.set_key),
            "unkey": g(self.remove_key),
            "frame": g(lambda: self.frame_camera(None)),
        }

    def _set(self, name: str, value: Any) -> None:
        with self.state.lock:
            self.state.commit()
            setattr(self.state, name, value)
            self.state.save_settings()

    def _view_setting(self, name: str, value: Any) -> None:
        self._set(name, value)
        with self.state.lock:
            self.draw_trail()
            self.draw_sphere(force=True)

    # --- the page's own events ----------------------------------------------------------------------------

    def on_page_event(self, event: PageEvent) -> None:
        """A slider let go (the gesture is recorded) or a curve clicked (go to its frame)."""
        if event.kind == "curve":
            self.goto(frame_at(event.value, self.state.num_frames))
            return
        slider = next((h for h in self.panels.dofs if h._impl.uuid == event.control), None)
        with self.state.lock:
            if slider is None or not slider.visible:
                return
            if self._gesture is None:
                self._released = event.control  # a typed number's value may come after its Enter
                return
            value = check_value(slider, {"value": event.value})
            self._dof_preview(slider.label, float(value))
            self._end_gesture()

    def _end_gesture(self) -> None:
        """Record the slider gesture under way (one undo step) and redraw what depends on it."""
        with self.state.lock:
            self._released = None
            if self._gesture is None:
                return
            self._gesture = None
            self.state.commit()
            self.refresh(full=True)

    def show_help(self) -> None:
        """The keyboard-shortcut overlay (the same as ``?`` in the page)."""
        from viser import _messages

        self.client._websock_connection.queue_message(
            _messages.RunJavascriptMessage(source="window.__motionsphereHelp&&window.__motionsphereHelp(true);")
        )

    # --- scene --------------------------------------------------------------------------------------------

    def refresh(self, *, full: bool = False, keep_hint: bool = False) -> None:
        """Draw the current frame (and, with ``full``, everything that depends on the motion)."""
        s = self.state
        with s.lock:
            if self.body.model is not s.model:
                self.body.build(s.model)
                self.body.select(s.selected)
                self.camera.head = head_height(s.model)
            with self.client.atomic():
                self.body.pose(s.motion, s.frame)
                self.place_gizmos()
            touching = s.touching()
            self.props.sync(s.props, touching)
            if full:
                self.panels.sync(s)
                self.draw_validation()
                self._show_prop()
            else:
                self.panels.frame.value = s.frame
                self.panels.sync_time(s)
                self.panels.sync_dofs(s)
            self.panels.sync_props(s, touching)
            self.draw_sphere()
            self.draw_trail()
            self.camera.follow()
            if not keep_hint:
                self._reach_hint("")
            self.panels.status.content = self.status_text()

    def status_text(self) -> str:
        s = self.state
        steps = len(s.history.done)
        head = f"**{s.mode.upper()}** · {s.scope} · step {steps}" + (" · can redo" if s.can_redo else "")
        if s.unsaved:
            head += " · unsaved"
        return head + (f"  \n{s.message}" if s.message else "")

    # --- gestures -----------------------------------------------------------------------------------------

    def goto(self, frame: int) -> None:
        with self.state.lock:
            self._end_gesture()
            self.state.set_frame(frame)
            self._frame_acc = float(self.state.frame)
            self.refresh()

    def step(self, delta: int) -> None:
        """Go ``delta`` frames on (back if negative), stopping at the ends."""
        with self.state.lock:
            self.goto(self.state.frame + int(delta))

    def step_key(self, direction: int) -> None:
        """Go to the next key after (``direction`` 1) or before (-1) the current frame."""
        with self.state.lock:
            f, keys = self.state.frame, self.state.keys
            near = [k for k in keys if (k > f if direction > 0 else k < f)]
            if not near:
                raise MotionValueError(f"no key {'after' if direction > 0 else 'before'} frame {f}")
            self.goto(min(near) if direction > 0 else max(near))

    def set_play_range(self, first: float, last: float) -> None:
        with self.state.lock:
            self._end_gesture()
            self.state.set_play_range(int(first), int(last))
            a, b = self.state.playback
            if not a <= self.state.frame <= b:
                self.goto(a)

    def toggle_play(self) -> None:
        with self.state.lock:
            self._end_gesture()
            self.state.commit()
            s = self.state
            s.playing = not s.playing
            a, b = s.playback
            if s.playing and not a <= s.frame < b:
                s.frame = a  # playing from outside the range (or at its end) starts it over
            self._last_tick = time.perf_counter()
            self._frame_acc = float(s.frame)
            self.panels.play.label = "Pause" if s.playing else "Play"

    def tick(self) -> None:
        """Advance playback by the time since the last tick (called by the app's playback thread)."""
        now = time.perf_counter()
        dt, self._last_tick = now - self._last_tick, now
        s = self.state
        if not s.playing or self._drag["name"] is not None:
            return
        with s.lock:
            a, b = s.playback
            self._frame_acc += dt * s.motion.fps * s.speed
            if self._frame_acc > b:
                if s.loop:
                    self._frame_acc = a + (self._frame_acc - a) % (b - a + 1)
                else:
                    self._frame_acc = b
                    s.playing = False
                    self.panels.play.label = "Play"
            s.frame = int(min(max(self._frame_acc, a), b))
            self.refresh()

    def frame_camera(self, preset: str | None) -> None:
        """Frame the body (along the present view, or from a preset)."""
        with self.state.lock:
            self.camera.frame(preset)
            self.state.save_settings()

    def on_segment_click(self, segment: str) -> None:
        self.select(segment)

    def select(self, segment: str) -> None:
        s = self.state
        with s.lock:
            if segment not in s.motion.skeleton.names:
                raise MotionValueError(f"no segment {segment!r}")
            self._end_gesture()
            s.commit()
            s.selected = segment
            s.save_settings()
            self.body.select(segment)
            self.panels.segment.value = segment
            eff = effector_of(segment)
            if eff in EFFECTORS:
                self.panels.effector.value = eff
            self.panels.sync_dofs(s)
            self.place_gizmos()
            self.draw_sphere()
            self.draw_trail()

    def _effector_chosen(self, effector: str) -> None:
        """The IK effector box: select that hand or foot (its gizmo shows)."""
        if effector_of(self.state.selected) != effector:
            self.select(effector)
        else:
            self._show_target()

    def set_mode(self, mode: str) -> None:
        with self.state.lock:
            self._end_gesture()
            self.state.commit()
            self.state.mode = mode
            self.state.save_settings()
            self.rebuild_gizmos()
            self.draw_trail()
            self.panels.status.content = self.status_text()

    def _dof_changed(self, slider: Any) -> Callable[[Any], None]:
        def fn(event: Any) -> None:
            with self.state.lock:
                late = self._released == slider._impl.uuid  # let go already: this value ends it
                self._dof_preview(slider.label, float(event.target.value))
                if late:
                    self._end_gesture()

        return fn

    def _dof_preview(self, dof: str, value: float) -> None:
        """A DoF slider moved: preview the edit (one gesture per slider, segment and frame; it is
        recorded when the slider is let go, or by the next gesture, whichever comes first)."""
        s = self.state
        values = s.dof_values()
        if dof not in values:
            return
        gesture = ("dof", s.selected, s.frame, dof)
        if self._gesture != gesture:
            self._end_gesture()
            if abs(values[dof] - value) < 0.05:
                return  # the page's late copy of a value already applied: no new gesture
            self._gesture = gesture
        s.set_dofs({dof: value}, preview=True)
        with self.client.atomic():
            self.body.pose(s.motion, s.frame)
            self.place_gizmos()
        self.panels.sync_dofs(s, skip=dof)
        self.panels.status.content = self.status_text()

    def reach_to(self, effector: str, target: np.ndarray) -> None:
        with self.state.lock:
            self._end_gesture()
            self.state.reach(effector, target)
            self.refresh(full=True, keep_hint=True)
            self._reach_hint(effector)

    def _edited(self, fn: Callable[[], Any]) -> None:
        with self.state.lock:
            self._end_gesture()
            fn()
            self.refresh(full=True)

    def _reloaded(self, fn: Callable[[], Any]) -> None:
        with self.state.lock:
            self._end_gesture()
            fn()
            self._sphere_key = None
            self.refresh(full=True)

    def undo(self) -> None:
        self._edited(self.state.undo)

    def redo(self) -> None:
        self._edited(self.state.redo)

    def close(self) -> None:
        self.views.remove()
        for g in self.gizmos.values():
            try:
                g.remove()
            except Exception:  # noqa: BLE001
                pass


class EditorApp:
    """The editor server.

    Parameters
    ----------
    motion : Motion, optional
        What new tabs start with (default: the embedded boxing hook).
    source : str, optional
        Where ``motion`` came from (shown; default export folder).
    host, port : str, int
        Where to listen (127.0.0.1 unless told otherwise).
    autosave_dir : path or None
        Autosave folder (default :func:`~motionsphere.editor.store.default_autosave_dir`);
        ``False``: no autosave.
    export_dir : path, optional
        Where "Save on server" and "Save as scenario" write (default the current folder); nothing
        the page sends can make them write elsewhere.
    library : path or Library, optional
        The motion library of the Ops tab (join, blend) and "Save to library" (default
        :func:`motionsphere.library.default_library_path`; opened on first use, made on the first save).
    allow_origins : sequence of str
        Web origins (``http://host:port``, ``*`` for any) allowed to connect besides the editor's
        own page (see :mod:`.origin`).
    """

    def __init__(
        self,
        motion: Motion | None = None,
        *,
        source: str | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        autosave_dir: str | Path | None | bool = None,
        export_dir: str | Path | None = None,
        library: Any = None,
        verbose: bool = False,
        allow_origins: tuple[str, ...] | list[str] = (),
    ) -> None:
        import viser

        if motion is None:
            from ..demo import boxing_hook

            motion, source = boxing_hook(), None
        initial = motion
        if autosave_dir is None or autosave_dir is True:
            autosave_dir = default_autosave_dir()
        self.store = TabStore(lambda: (initial, source), None if autosave_dir is False else autosave_dir)
        self.export_dir = Path(export_dir) if export_dir is not None else Path.cwd()
        self.library = library if isinstance(library, EditorLibrary) else EditorLibrary(library)
        self.clients: dict[int, ClientUI] = {}
        self.origins = OriginPolicy(host, tuple(allow_origins))
        self.server = start_server(
            lambda: viser.ViserServer(host=host, port=port, verbose=verbose), self.origins
        )
        self.server.gui.set_panel_label("motionsphere")
        self.server.gui.main_panel.dock_right()  # the 3D view is beside the panel, not under it
        self.server.gui.main_panel.set_width(PANEL_WIDTH)
        self.server.scene.set_up_direction("+z")
        cam = self.server.initial_camera
        cam.position, cam.look_at = _CAMERA["position"], _CAMERA["look_at"]
        cam.up, cam.fov = (0, 0, 1), DEFAULT_FOV
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._stop = threading.Event()
        self._player = threading.Thread(target=self._play, name="motionsphere-playback", daemon=True)
        self._player.start()

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    @property
    def host(self) -> str:
        return str(self.server.get_host())

    def _connect(self, client: Any) -> None:
        tab = None
        try:
            from viser import _messages

            client._websock_connection.queue_message(
                _messages.RunJavascriptMessage(source=_tab_script(client.client_id))
            )
            tab = client.local_storage.get_item(f"{_TAB_KEY}-{client.client_id}", timeout=10.0)
            client.local_storage.remove_item(f"{_TAB_KEY}-{client.client_id}")
        except Exception:  # noqa: BLE001 - no tab id: a fresh tab
            tab = None
        tab_id, state, restored = self.store.attach(tab, client.client_id)
        if state.library is None or state.library.path != self.library.path:
            state.library = self.library
        if tab_id != tab:
            try:
                from viser import _messages

                client._websock_connection.queue_message(
                    _messages.RunJavascriptMessage(source=_set_tab_script(tab_id))
                )
            except Exception:  # noqa: BLE001
                pass
        ui = ClientUI(self, client, tab_id, state)
        self.clients[client.client_id] = ui
        if restored:
            ui.panels.status.content = ui.status_text() + "  \n_restored this tab's work_"

    def _disconnect(self, client: Any) -> None:
        ui = self.clients.pop(client.client_id, None)
        if ui is not None:
            ui.state.playing = False
            ui.close()
            self.store.detach(ui.tab, client.client_id)

    def _play(self) -> None:
        while not self._stop.wait(1 / 30):
            for ui in list(self.clients.values()):
                if ui.state.playing:
                    try:
                        ui.tick()
                    except Exception:  # noqa: BLE001 - a client gone mid-tick
                        ui.state.playing = False
                else:
                    ui._last_tick = time.perf_counter()

    def client_ui(self, index: int = -1) -> ClientUI:
        """The UI of a connected client (the latest by default), for tests and scripts."""
        return list(self.clients.values())[index]

    def stop(self) -> None:
        self._stop.set()
        for ui in list(self.clients.values()):
            ui.state.close()
        self.server.stop()


def serve(motion: Motion | None = None, **options: Any) -> None:
    """Run the editor until interrupted (Ctrl-C); ``options`` are :class:`EditorApp`'s (``source``,
    ``host``, ``port``, ``autosave_dir``, ``export_dir``, ``library``, ``allow_origins``)."""
    app = EditorApp(motion, **options)
    host, allow_origins = options.get("host", "127.0.0.1"), options.get("allow_origins", ())
    print(f"motionsphere editor: http://{host}:{app.port}  (Ctrl-C to stop)", flush=True)
    if host.strip("[]") in ("", "0.0.0.0", "::") and not allow_origins:
        print(
            "  listening on every interface: pages opened by another name than "
            f"http://localhost:{app.port} or this machine's name need --allow-origin http://NAME:{app.port}",
            flush=True,
        )
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()

"""Browser tests of the editor: one editor server and one headless chromium per module.

The server runs in this process (viser serves from its own threads), so a test drives the real
page with Playwright and checks the server's model of the same tab. Chromium is Debian's
(``/usr/bin/chromium``, installed by ``scripts/test.sh``), never a downloaded one.

Every wait is for a state — the server's model of the tab, the server's value of a control, the
page's text, or the page having applied what the server sent (:meth:`EditorPage.sync`) — never
for a fixed time, so the tests pass on a loaded machine; each wait gives up after ``TIMEOUT``.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from .headless import ARGS, CHROMIUM, NO_RENDERER_NAME, VIEWPORT, free_port

TIMEOUT = 90.0
"""Seconds any one wait may take: generous for a machine at a load of 10 on 2 cores (software
WebGL), yet bounded, so that a test that cannot pass fails."""


def wait_until(cond: Callable[[], Any], timeout: float = TIMEOUT, what: str = "condition") -> Any:
    """Poll ``cond`` until it is truthy; fail with ``what`` after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = cond()
        if value:
            return value
        time.sleep(0.05)
    pytest.fail(f"timed out after {timeout:g} s waiting for {what}")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not CHROMIUM.exists():
        pytest.fail(
            f"{CHROMIUM} is missing: the browser tests need Debian's chromium (apt-get install chromium)"
        )
    from playwright.sync_api import sync_playwright  # the test extra; never a downloaded browser

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def editor(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from motionsphere.editor.app import EditorApp

    root = tmp_path_factory.mktemp("editor")
    app = EditorApp(port=free_port(), autosave_dir=root / "autosave", export_dir=root / "exports")
    app.export_dir.mkdir()
    yield app
    app.stop()


class EditorPage:
    """A tab of the editor: the Playwright page and the server's :class:`ClientUI` of it."""

    wait_until = staticmethod(wait_until)

    def __init__(self, app: Any, context: Any) -> None:
        self.app = app
        self.context = context
        context.set_default_timeout(TIMEOUT * 1000)
        context.add_init_script(NO_RENDERER_NAME)
        self.page = context.new_page()
        self._marks = 0
        self.ui = self.open(self.page)

    def open(self, page: Any) -> Any:
        """Load the editor in ``page``; the server's :class:`ClientUI` of it, once its panel is up."""
        before = set(self.app.clients)
        page.goto(f"http://127.0.0.1:{self.app.port}")
        cid = wait_until(lambda: [c for c in self.app.clients if c not in before], what="the page")[0]
        page.get_by_text("Reach target", exact=True).wait_for()
        return self.app.clients[cid]

    @property
    def state(self) -> Any:
        return self.ui.state

    def reset(self) -> None:
        """Back to the default motion and settings (test setup, done on the server)."""
        from motionsphere.demo import boxing_hook

        ui, s = self.ui, self.ui.state
        with s.lock:
            s.playing = False
            s.props = []
            s.scope, s.window, s.foot_mode, s.props_stop = "window with falloff", 15, "fixed", True
            s.load_motion(boxing_hook())
            ui.set_mode("ik")
            ui.select("r_upper_arm")
            ui.refresh(full=True)
            ui.timings.clear()
            framed = ui.camera.frame("3/4")
        self.tab("Pose")
        self.sync()
        cam = ui.client.camera
        wait_until(lambda: np.allclose(cam.position, framed.position, atol=1e-3), what="the camera framed")

    # --- driving the GUI ----------------------------------------------------------------------------

    def row(self, label: str) -> Any:
        lab = self.page.locator("label", has_text=re.compile(f"^{re.escape(label)}$"))
        return self.page.locator("div.mantine-Flex-root", has=lab).last

    def handle(self, label: str) -> Any:
        """The server's handle of the control labelled ``label`` in this tab's panels."""
        from viser import GuiInputHandle

        found, seen = [], set()

        def walk(obj: Any) -> None:
            if id(obj) in seen:
                return
            seen.add(id(obj))
            for value in vars(obj).values():
                for v in value if isinstance(value, list) else (value,):
                    if isinstance(v, GuiInputHandle):
                        if v.label == label:
                            found.append(v)
                    elif type(v).__module__.startswith("motionsphere.editor") and hasattr(v, "__dict__"):
                        walk(v)

        walk(self.ui.panels)
        assert len(found) == 1, f"{len(found)} controls labelled {label!r}"
        return found[0]

    def set_number(self, label: str, value: float, index: int = 0) -> None:
        """Type ``value`` into the number box ``label`` (component ``index`` of a vector) and press
        Enter, as a user does; wait until the server has it."""
        box = self.row(label).locator("input.mantine-NumberInput-input").nth(index)
        # the box keeps the last number typed into it even after the server has changed it, and
        # retyping that number fires nothing: clear it first, as a user would select and delete
        box.fill("")
        box.fill(f"{value:g}")
        box.press("Enter")
        handle = self.handle(label)
        close = (getattr(handle, "step", None) or 0) / 2 + 1e-9  # the page rounds to the box's step

        def arrived() -> bool:
            got = handle.value
            got = got[index] if isinstance(got, tuple | list) else got
            return abs(float(got) - float(f"{value:g}")) <= close

        wait_until(arrived, what=f"{label} = {value:g} on the server")

    def set_frame(self, frame: int) -> None:
        self.set_number("Frame", frame)
        wait_until(lambda: self.state.frame == frame, what=f"frame {frame}")
        self.sync()

    def click(self, text: str) -> None:
        self.page.get_by_role("button", name=text, exact=True).click()

    def tab(self, name: str) -> None:
        """Open the panel's tab ``name`` and wait until the page shows it."""
        tab = self.page.get_by_role("tab", name=name, exact=True)
        tab.click()
        self.page.wait_for_function(
            "el => el.getAttribute('aria-selected') === 'true'", arg=tab.element_handle()
        )

    def choose(self, label: str, option: str, handle: Any = None) -> None:
        """Pick ``option`` in the dropdown ``label``; wait until the server has it."""
        self.page.get_by_label(label, exact=True).click()
        self.page.get_by_role("option", name=option, exact=True).click()
        handle = self.handle(label) if handle is None else handle
        wait_until(lambda: handle.value == option, what=f"{label}: {option}")
        self.sync()

    def reach_by_numbers(self, value: float, index: int = 0) -> None:
        """Type one coordinate [m] of the IK target, press Reach target, wait for the new step."""
        step = self.state.session_step
        self.set_number("IK target [m]", value, index=index)
        self.click("Reach target")
        wait_until(lambda: self.state.session_step == step + 1, what="the reach")
        self.idle()  # the step is recorded while the server is still at it (the reach's result)

    def sync(self) -> None:
        """Wait until the page has applied, and drawn, everything the server has sent it so far.

        The server first finishes what it is doing for this tab (:meth:`idle`); then a script that
        marks the page is queued behind what was sent. viser applies its messages in order, so
        when the page has the mark it has the rest; two animation frames later React and the 3D
        view have drawn them.
        """
        from viser import _messages

        self.idle()
        self._marks += 1
        mark = self._marks
        self.ui.client._websock_connection.queue_message(
            _messages.RunJavascriptMessage(source=f"window.__motionsphereMark = {mark};")
        )
        self.page.wait_for_function(f"(window.__motionsphereMark || 0) >= {mark}")
        self.frames()

    def settle(self) -> None:
        """Wait until the views panel has drawn what the server asked of it, then :meth:`sync`."""
        wait_until(lambda: self.ui.views.idle, what="the views panel to finish drawing")
        self.sync()

    def frames(self, n: int = 2) -> None:
        """Wait for the page to draw ``n`` animation frames."""
        self.page.evaluate(
            "n => new Promise(done => { const step = k => k ? requestAnimationFrame(() => step(k - 1)) "
            ": done(); step(n); })",
            n,
        )

    def idle(self) -> None:
        """Wait for the server to finish what it is doing for this tab (its state's lock)."""
        with self.state.lock:
            pass

    # --- the 3D view --------------------------------------------------------------------------------

    def screen(self, point: Any) -> tuple[float, float]:
        """Pixel (x, y) of a world point [m], from the camera the page reports to the server."""
        from motionsphere.rotations import quat_apply, quat_conjugate

        cam = self.ui.client.camera
        v = quat_apply(
            quat_conjugate(np.asarray(cam.wxyz)), np.asarray(point, float) - np.asarray(cam.position)
        )
        x0, y0, w, h = self.view_box()
        f = (h / 2) / np.tan(cam.fov / 2)
        return x0 + w / 2 + f * v[0] / v[2], y0 + h / 2 + f * v[1] / v[2]

    def view_box(self) -> tuple[float, float, float, float]:
        """``(left, top, width, height)`` [px] of the 3D view in the page (between the panels)."""
        box = self.page.locator("canvas").first.bounding_box()
        return box["x"], box["y"], box["width"], box["height"]

    def pixels(self, path: Path | None = None) -> np.ndarray:
        """A screenshot as an (H, W, 3) uint8 array (also written to ``path``)."""
        import io

        from PIL import Image

        data = self.page.screenshot(path=None if path is None else str(path))
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def drag(self, start: tuple[float, float], delta: tuple[float, float], steps: int = 12) -> None:
        """A real mouse drag: press at ``start``, move by ``delta`` in steps, release."""
        m = self.page.mouse
        m.move(*start)
        self.frames()  # the gizmo under the pointer is found on the next frame
        m.down()
        for k in range(1, steps + 1):
            m.move(start[0] + delta[0] * k / steps, start[1] + delta[1] * k / steps)
            self.frames(1)
        m.up()


@pytest.fixture(scope="module")
def shared_tab(browser: Any, editor: Any) -> Iterator[EditorPage]:
    """One tab (its own browser context: its own sessionStorage and editor state) for the module."""
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    page = EditorPage(editor, context)
    yield page
    context.close()


@pytest.fixture
def tab(shared_tab: EditorPage) -> EditorPage:
    """The module's tab, back on the default motion with default settings (a page load per test
    would cost seconds each in software WebGL)."""
    shared_tab.reset()
    return shared_tab

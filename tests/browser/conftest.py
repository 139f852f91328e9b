"""Browser tests of the editor: one editor server and one headless chromium per module.

The server runs in this process (viser serves from its own threads), so a test drives the real
page with Playwright and checks the server's model of the same tab. Chromium is Debian's
(``/usr/bin/chromium``, installed by ``scripts/test.sh``), never a downloaded one.
"""

from __future__ import annotations

import re
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
VIEWPORT = {"width": 1280, "height": 800}


def wait_until(cond: Callable[[], Any], timeout: float = 15.0, what: str = "condition") -> Any:
    """Poll ``cond`` until it is truthy; fail with ``what`` after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = cond()
        if value:
            return value
        time.sleep(0.05)
    pytest.fail(f"timed out after {timeout:g} s waiting for {what}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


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
    app = EditorApp(port=_free_port(), autosave_dir=root / "autosave", export_dir=root / "exports")
    app.export_dir.mkdir()
    yield app
    app.stop()


class EditorPage:
    """A tab of the editor: the Playwright page and the server's :class:`ClientUI` of it."""

    wait_until = staticmethod(wait_until)

    def __init__(self, app: Any, context: Any) -> None:
        self.app = app
        self.context = context
        self.page = context.new_page()
        self.ui = self.open(self.page)

    def open(self, page: Any) -> Any:
        before = set(self.app.clients)
        page.goto(f"http://127.0.0.1:{self.app.port}")
        cid = wait_until(lambda: [c for c in self.app.clients if c not in before], 30, "the page")[0]
        page.get_by_text("Reach target", exact=True).wait_for(timeout=30000)
        page.wait_for_timeout(600)
        for close in page.locator(".mantine-Notification-closeButton").all():
            close.click()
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
        self.tab("Pose")
        self.settle(300)

    # --- driving the GUI ----------------------------------------------------------------------------

    def row(self, label: str) -> Any:
        lab = self.page.locator("label", has_text=re.compile(f"^{re.escape(label)}$"))
        return self.page.locator("div.mantine-Flex-root", has=lab).last

    def set_number(self, label: str, value: float, index: int = 0) -> None:
        box = self.row(label).locator("input.mantine-NumberInput-input").nth(index)
        # the box keeps the last number typed into it even after the server has changed it, and
        # retyping that number fires nothing: clear it first, as a user would select and delete
        box.fill("")
        box.fill(f"{value:g}")
        box.press("Enter")

    def set_frame(self, frame: int) -> None:
        self.set_number("Frame", frame)
        wait_until(lambda: self.state.frame == frame, what=f"frame {frame}")
        self.settle()

    def click(self, text: str) -> None:
        self.page.get_by_role("button", name=text, exact=True).click()

    def tab(self, name: str) -> None:
        self.page.get_by_role("tab", name=name, exact=True).click()
        self.page.wait_for_timeout(200)

    def choose(self, label: str, option: str, handle: Any = None) -> None:
        """Pick ``option`` in the dropdown ``label``; with its server ``handle``, wait until the
        server has it."""
        self.page.get_by_label(label, exact=True).click()
        self.page.get_by_role("option", name=option, exact=True).click()
        if handle is not None:
            wait_until(lambda: handle.value == option, what=f"{label}: {option}")
            self.settle(300)

    def reach_by_numbers(self, value: float, index: int = 0) -> None:
        """Type one coordinate [m] of the IK target, press Reach target, wait for the new step."""
        step = self.state.session_step
        self.set_number("IK target [m]", value, index=index)
        self.click("Reach target")
        wait_until(lambda: self.state.session_step == step + 1, what="the reach")

    def settle(self, ms: int = 500) -> None:
        self.page.wait_for_timeout(ms)
        self.idle()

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
        f = (VIEWPORT["height"] / 2) / np.tan(cam.fov / 2)
        return VIEWPORT["width"] / 2 + f * v[0] / v[2], VIEWPORT["height"] / 2 + f * v[1] / v[2]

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
        self.page.wait_for_timeout(200)
        m.down()
        for k in range(1, steps + 1):
            m.move(start[0] + delta[0] * k / steps, start[1] + delta[1] * k / steps)
            self.page.wait_for_timeout(40)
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

"""Screenshots of the editor for docs/editor/: screen, keys help, IK, FK, props, view, ops, sphere, curves.

Run: ``.venv/bin/python scripts/editor_gallery.py [--out docs/editor]``

The editor runs on the embedded boxing hook in this process and Debian's headless chromium shows it;
each picture is set up through the editor's own state (the same calls its controls make), then the
matching tab of the control panel is opened and the page is captured.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from browser.headless import ARGS, CHROMIUM, NO_RENDERER_NAME, VIEWPORT, free_port  # noqa: E402

SENSED = ROOT.parent / "shared" / "data" / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "editor")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    from playwright.sync_api import sync_playwright

    from motionsphere.editor.app import EditorApp

    tmp = Path(tempfile.mkdtemp(prefix="editor-gallery-"))
    app = EditorApp(port=free_port(), autosave_dir=tmp / "autosave", export_dir=tmp, library=tmp / "lib.db")
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
            context = browser.new_context(viewport=VIEWPORT)
            context.add_init_script(NO_RENDERER_NAME)
            page = context.new_page()
            page.goto(f"http://127.0.0.1:{app.port}")
            page.get_by_text("Reach target", exact=True).wait_for(timeout=60000)
            while not app.clients:
                time.sleep(0.05)
            ui = next(iter(app.clients.values()))
            s = ui.state
            page.wait_for_timeout(1500)

            def settle() -> None:
                """Wait until the views panel has drawn, then for the page to show it."""
                while not ui.views.idle:
                    time.sleep(0.05)
                with s.lock:
                    pass
                page.wait_for_timeout(1200)

            def shot(
                name: str, tab: str | None, views_tab: str = "Motion-Sphere", clip: dict | None = None
            ) -> None:
                if tab is not None:  # None: leave the page as it is (the help overlay is open)
                    page.get_by_role("tab", name=tab, exact=True).click()
                    page.get_by_role("tab", name=views_tab, exact=True).click()
                settle()
                page.screenshot(path=str(args.out / f"{name}.png"), clip=clip)
                print("wrote", args.out / f"{name}.png")

            views_box = page.locator("canvas").first.bounding_box()
            left = {"x": 0, "y": 0, "width": views_box["x"], "height": VIEWPORT["height"]}

            # the screen on load: the body framed between the views panel and the control panel
            shot("screen", "Pose")
            page.keyboard.press("?")
            page.get_by_role("dialog", name="Keyboard shortcuts").wait_for()
            shot("help", None)
            page.keyboard.press("Escape")

            def redraw() -> None:
                with s.lock:
                    ui.refresh(full=True)

            # IK: the right hand pulled 30 cm forward and up at the hook's peak; too far, so the
            # closest valid pose and the "not reached" line
            peak = int(np.argmax(s.motion.global_positions[:, 4, 0]))
            s.set_frame(peak)
            ui.set_mode("ik")
            hand = s.motion.global_positions[peak, 4]
            with s.lock:
                s.reach("r_hand", hand + [0.30, 0.05, 0.15])
                ui.refresh(full=True)
                ui._reach_hint("r_hand")
            shot("ik", "Pose")

            # FK: the left forearm selected, its flexion set with the DoF sliders
            ui.set_mode("fk")
            ui.select("l_lower_arm")
            s.set_dofs({"flexion": 110.0})
            redraw()
            shot("fk", "Pose")

            # props: a target sphere the hand touches (green), a bar the body does not touch
            ui.set_mode("ik")
            ui.select("r_upper_arm")
            with s.lock:
                hand = s.motion.global_positions[peak, 4]
                sphere = s.add_prop("sphere", hand + [0.12, 0.0, 0.0])
                s.reach("r_hand", sphere.center)
                s.add_prop("bar", hand + [0.1, -0.45, 0.3])
            redraw()
            shot("props", "Props")

            # the View tab: the front view (long lens) with the right hand's trail around the peak
            with s.lock:
                s.props = []
                s.trail, s.trail_frames = True, 30
                s.set_frame(peak)
                ui.refresh(full=True)
                ui.frame_camera("front")
            shot("view", "View")
            with s.lock:
                s.trail = False
                ui.refresh(full=True)
                ui.frame_camera("3/4")

            # keyframes: keys at the start, the peak and the end; the marks on the timeline
            for f in (0, peak, s.num_frames - 1):
                s.capture_key(f)
            s.set_frame(peak)
            redraw()
            shot("keyframes", "Keys")

            # ops: the hook's punch duplicated (a single tap becomes a double tap), one undoable step
            s.duplicate(20, peak + 8)
            redraw()
            shot("ops", "Ops")
            shot("file", "File")

            # the Motion-Sphere panel on the authors' sensed right hook (RHS_UM05): the forearm's
            # sphere, its hinge arc (KCA), the sensed trajectory leaving it, the validation list
            import motionsphere as ms

            with s.lock:
                s.props = []
                s.load_motion(ms.load(SENSED, fps=60), SENSED)
                ui.select("r_lower_arm")
                s.set_frame(60)
                ui.refresh(full=True)
                ui.frame_camera("3/4")
            shot("sphere", "Sphere")
            shot("sphere_view", "Sphere", clip=left)
            with s.lock:
                ui.select("r_upper_arm")
            shot("curves", "Pose", views_tab="Curves", clip=left)

            browser.close()
    finally:
        app.stop()


if __name__ == "__main__":
    main()

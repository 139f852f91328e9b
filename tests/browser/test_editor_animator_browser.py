"""The editor as an animator uses it (issue #16), through real mouse and keyboard in headless chromium.

One slider drag is one undo step; each keyboard shortcut does what the help overlay says; loading
a file (CMU 01_01, whose body stood half behind the panel before) frames the body inside the 3D
view; only the selected effector's gizmo is shown; the Motion-Sphere panel shows its twist colour
bar; a click on a curve goes to that frame; props are undoable; a SLERP rebuild keeps the pose of
the current frame; loading asks before replacing unsaved work. Every check is on the server's
model of the tab or on the page's pixels, waited for, never timed.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

import motionsphere as ms
from motionsphere.editor.camera import body_points, check_view
from motionsphere.editor.curves import frame_at

pytestmark = pytest.mark.browser

DATA = Path(__file__).resolve().parents[3] / "shared" / "data"
CMU_01_01 = DATA / "bvh-cmu" / "01_01.bvh"


def _press(tab, *keys: str) -> None:
    """Press ``keys`` with nothing focused (as after a click in the 3D view), one after another."""
    tab.page.evaluate(
        "document.activeElement && document.activeElement.blur && document.activeElement.blur()"
    )
    for k in keys:
        tab.page.keyboard.press(k)


def _steps(tab) -> int:
    return len(tab.state.history.done)


def _body_on_screen(tab) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The body's outline points at the current frame in page pixels (N, 2), and the view's box."""
    from motionsphere.rotations import quat_apply, quat_conjugate

    s = tab.state
    pts = body_points(s.motion, s.frame, tab.ui.camera.head)
    cam = tab.ui.client.camera
    depth = quat_apply(quat_conjugate(np.asarray(cam.wxyz)), pts - np.asarray(cam.position))[:, 2]
    xy = np.array([tab.screen(p) for p in pts])
    xy[depth <= 0] = np.inf  # behind the camera: not on the screen
    return xy, tab.view_box()


def _inside(xy: np.ndarray, box, margin: float = 4.0) -> bool:
    x0, y0, w, h = box
    return bool(
        (xy[:, 0] > x0 + margin).all()
        and (xy[:, 0] < x0 + w - margin).all()
        and (xy[:, 1] > y0 + margin).all()
        and (xy[:, 1] < y0 + h - margin).all()
    )


def _framed(tab) -> bool:
    """The page's camera is the one the editor set last and the body is wholly inside the view."""
    cam, set_ = tab.ui.client.camera, tab.ui.camera._set
    reported = check_view(cam.position, cam.look_at, cam.up_direction, cam.fov)
    if reported is None or set_ is None or not np.allclose(reported.position, set_.position, atol=1e-3):
        return False
    return _inside(*_body_on_screen(tab))


def _drag_slider(tab, label: str, dx: float, steps: int = 10) -> None:
    """Press on the thumb of slider ``label``, move ``dx`` pixels in ``steps``, release."""
    thumb = tab.row(label).locator("[role=slider]").first
    box = thumb.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    m = tab.page.mouse
    m.move(x, y)
    m.down()
    for k in range(1, steps + 1):
        m.move(x + dx * k / steps, y)
        tab.frames(1)
    m.up()


def test_a_slider_drag_is_one_undo_step(tab):
    tab.choose("Mode", "FK")
    tab.set_frame(38)
    base = tab.state.motion
    before = tab.state.dof_values()["flexion"]
    steps = _steps(tab)
    _drag_slider(tab, "flexion", 70)
    tab.wait_until(lambda: _steps(tab) == steps + 1, what="the drag recorded as one step")
    tab.wait_until(lambda: tab.ui._gesture is None, what="the gesture to end")
    tab.sync()
    after = tab.state.dof_values()["flexion"]
    assert after - before > 10.0, f"flexion {before:.1f} -> {after:.1f}"
    assert _steps(tab) == steps + 1 and tab.state.session_step == 1  # one step, not one per move
    tab.click("Undo")
    tab.wait_until(lambda: tab.state.motion is base, what="one undo to take the whole drag back")
    assert _steps(tab) == steps


def test_each_shortcut_does_what_the_help_says(tab):
    s = tab.state
    tab.set_frame(10)
    _press(tab, "ArrowRight")
    tab.wait_until(lambda: s.frame == 11, what="→: frame 11")
    _press(tab, "ArrowLeft", "ArrowLeft")
    tab.wait_until(lambda: s.frame == 9, what="← ←: frame 9")
    _press(tab, "End")
    tab.wait_until(lambda: s.frame == s.num_frames - 1, what="End: the last frame")
    _press(tab, "Home")
    tab.wait_until(lambda: s.frame == 0, what="Home: frame 0")
    _press(tab, "k")
    tab.wait_until(lambda: s.keys == [0], what="K: a key at frame 0")
    tab.set_frame(40)
    _press(tab, "k")
    tab.wait_until(lambda: s.keys == [0, 40], what="K: a key at frame 40")
    _press(tab, "Shift+ArrowLeft")
    tab.wait_until(lambda: s.frame == 0, what="Shift+←: the previous key")
    _press(tab, "Shift+ArrowRight")
    tab.wait_until(lambda: s.frame == 40, what="Shift+→: the next key")
    _press(tab, "Delete")
    tab.wait_until(lambda: s.keys == [0], what="Delete: the key at frame 40 removed")
    _press(tab, "Control+z")
    tab.wait_until(lambda: s.keys == [0, 40], what="Ctrl+Z: the removal undone")
    _press(tab, "Control+Shift+z")
    tab.wait_until(lambda: s.keys == [0], what="Ctrl+Shift+Z: redone")
    _press(tab, "Control+z")
    tab.wait_until(lambda: s.keys == [0, 40], what="Ctrl+Z again")
    _press(tab, "Control+y")
    tab.wait_until(lambda: s.keys == [0], what="Ctrl+Y: redone")
    _press(tab, "Space")
    tab.wait_until(lambda: s.playing, what="Space: playing")
    tab.wait_until(lambda: s.frame != 40, what="the frame to move while playing")
    _press(tab, "Space")
    tab.wait_until(lambda: not s.playing, what="Space: paused")
    # F: the camera, sent far away, frames the body again
    from motionsphere.editor.camera import View

    with s.lock:
        tab.ui.camera.apply(View((30.0, -30.0, 12.0), (60.0, -60.0, 12.0), (0.0, 0.0, 1.0), 0.75))
    cam = tab.ui.client.camera

    def away() -> bool:  # the page reports the whole new view (it applies position and look-at apart)
        return (
            np.allclose(cam.position, (30.0, -30.0, 12.0), atol=1e-3)
            and np.allclose(cam.look_at, (60.0, -60.0, 12.0), atol=1e-3)
            and not _inside(*_body_on_screen(tab))
        )

    tab.wait_until(away, what="the page's camera away, the body out of view")
    _press(tab, "f")
    tab.wait_until(lambda: _framed(tab), what="F: the body framed")
    # ?: the overlay lists the shortcuts; Escape closes it
    _press(tab, "Shift+?")
    help_ = tab.page.get_by_role("dialog", name="Keyboard shortcuts")
    help_.wait_for()
    for keys in ("Ctrl+Z", "Space", "Home", "Delete"):
        assert help_.get_by_text(keys, exact=True).count() >= 1
    tab.page.keyboard.press("Escape")
    help_.wait_for(state="detached")


def test_arrow_keys_on_a_focused_slider_move_the_slider_only(tab):
    tab.set_frame(20)
    thumb = tab.row("Window ± frames").locator("[role=slider]").first
    thumb.focus()
    thumb.press("ArrowRight")
    tab.wait_until(lambda: tab.state.window == 16, what="the window slider to step")
    tab.sync()
    assert tab.state.frame == 20


def test_loading_cmu_01_01_frames_the_body_and_the_camera_survives_a_reload(tab):
    tab.tab("File")
    tab.page.locator("input[type=file]").set_input_files(str(CMU_01_01))
    tab.wait_until(lambda: "01_01" in str(tab.state.session.source or ""), 180, "CMU 01_01 loaded")
    tab.wait_until(lambda: _framed(tab), what="the new motion framed inside the 3D view")
    xy, box = _body_on_screen(tab)
    height = xy[:, 1].max() - xy[:, 1].min()
    assert height > 0.4 * box[3], f"the body is only {height:.0f} of {box[3]:.0f} px tall"
    # the camera is kept across a reload of the page
    kept = tab.state.camera
    before = set(tab.app.clients)
    tab.page.reload()
    cid = tab.wait_until(lambda: next((c for c in tab.app.clients if c not in before), None), what="reload")
    tab.ui = tab.app.clients[cid]
    tab.page.get_by_text("Reach target", exact=True).wait_for()
    cam = tab.ui.client.camera
    tab.wait_until(
        lambda: np.allclose(cam.position, kept["position"], atol=1e-3),
        what="the camera restored after the reload",
    )


def test_only_the_selected_effectors_gizmo_is_visible(tab, tmp_path):
    ui = tab.ui
    tab.set_frame(38)
    assert ui.state.mode == "ik"
    shown = {n for n, g in ui.gizmos.items() if g.visible}
    assert shown == {"r_hand"}, shown  # r_upper_arm is selected: its hand's gizmo alone
    m = tab.state.motion
    x, y = (int(v) for v in tab.screen(m.global_positions[38, m.skeleton.index("r_hand")]))
    img = tab.pixels(tmp_path / "r_hand.png")
    red = (img[..., 0] > 200) & (img[..., 1] < 90) & (img[..., 2] < 120)  # the gizmo's x arrow

    def reds(x: int, y: int) -> int:
        return int(red[max(0, y - 90) : y + 90, max(0, x - 90) : x + 90].sum())

    assert reds(x, y) > 30
    tab.choose("Segment", "l_lower_leg")
    tab.wait_until(
        lambda: {n for n, g in ui.gizmos.items() if g.visible} == {"l_foot"}, what="the foot's gizmo"
    )
    tab.sync()
    img = tab.pixels(tmp_path / "l_foot.png")
    red = (img[..., 0] > 200) & (img[..., 1] < 90) & (img[..., 2] < 120)
    assert reds(x, y) < 5, "the hand's gizmo is still drawn"
    fx, fy = (int(v) for v in tab.screen(m.global_positions[38, m.skeleton.index("l_foot")]))
    assert reds(fx, fy) > 30


def test_a_gizmo_drag_that_wanders_off_the_gizmo_moves_the_hand_not_the_camera(tab, tmp_path):
    """Pressed on the hand's gizmo, the drag stays the gizmo's however far the pointer leaves it:
    the hand moves, one step is recorded, and the camera does not orbit."""
    s, cam = tab.state, tab.ui.client.camera
    tab.set_frame(38)
    hand = s.motion.skeleton.index("r_hand")
    before = s.motion.global_positions[38, hand].copy()
    x, y = (int(v) for v in tab.screen(before))
    img = tab.pixels(tmp_path / "gizmo.png")
    red = (img[..., 0] > 200) & (img[..., 1] < 90) & (img[..., 2] < 120)  # the x arrow and its plane
    near = np.zeros_like(red)
    near[max(0, y - 90) : y + 90, max(0, x - 90) : x + 90] = True
    ys, xs = np.nonzero(red & near)
    assert xs.size > 30, "no gizmo drawn at the hand"
    k = int(np.argmin(np.hypot(xs - np.median(xs), ys - np.median(ys))))  # a red pixel amid the others
    camera = (np.array(cam.position), np.array(cam.wxyz))
    step = s.session_step
    tab.drag((float(xs[k]), float(ys[k])), (-260.0, 170.0), steps=24)  # far off the gizmo and back down
    tab.wait_until(lambda: s.session_step == step + 1, what="the drag to be recorded")
    tab.sync()
    assert np.linalg.norm(s.motion.global_positions[38, hand] - before) > 0.03
    assert np.allclose(cam.position, camera[0], atol=1e-6) and np.allclose(cam.wxyz, camera[1], atol=1e-6), (
        "the camera orbited during the gizmo's drag"
    )


def test_the_sphere_view_shows_the_twist_colour_bar_and_the_legend_of_what_is_drawn(tab, tmp_path):
    sensed = ms.load(DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt", fps=60)
    with tab.state.lock:
        tab.state.load_motion(sensed, "RHS_UM05.txt")
        tab.ui.select("r_lower_arm")
        tab.ui.refresh(full=True)
    views = tab.ui.views
    tab.wait_until(lambda: views.idle and views.picture is not None and "lower arm" in views.picture.title,
                   what="the r_lower_arm picture")  # fmt: skip
    tab.sync()
    tab.page.get_by_role("tab", name="Motion-Sphere", exact=True).click()
    from PIL import Image

    def picture_box():  # the largest image shown in the page: the sphere picture
        boxes = tab.page.evaluate(
            "[...document.querySelectorAll('img')].map(i => i.getBoundingClientRect())"
            ".filter(r => r.width > 0 && r.height > 0).map(r => [r.x, r.y, r.width, r.height])"
        )
        return max(boxes, key=lambda b: b[2] * b[3]) if boxes else None

    box = tab.wait_until(lambda: (b := picture_box()) and b[2] > 250 and b, what="the sphere picture shown")
    clip = {"x": box[0], "y": box[1], "width": box[2], "height": min(box[3], 800 - box[1])}
    shot = tab.page.screenshot(path=str(tmp_path / "sphere.png"), clip=clip)
    img = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))
    h, w = img.shape[:2]
    assert w > 250, f"the sphere picture is only {w} px wide"
    r, g, b = (img[..., k].astype(int) for k in range(3))
    purple = (r - g > 25) & (b - g > 25)
    green = (g - r > 25) & (g - b > 0)
    rows = [
        y for y in range(h) if purple[y, : w // 3].sum() > w // 20 and green[y, 2 * w // 3 :].sum() > w // 20
    ]
    assert rows, "no row of the picture goes from purple (negative twist) to green (positive): no colour bar"
    legend = views.picture.legend
    assert any("twist" in e for e in legend) and "KCA (allowed)" in legend and "KUA (forbidden)" in legend
    assert "before the edits" not in legend  # nothing edited: no before-edit track, none in the legend


def test_a_click_on_a_curve_goes_to_that_frame(tab):
    tab.page.get_by_role("tab", name="Curves", exact=True).click()
    views = tab.ui.views
    tab.wait_until(lambda: views.idle and len(views.curves.charts) == 3, what="three curves of r_upper_arm")
    over = tab.page.locator(".uplot .u-over").first
    over.wait_for()
    tab.wait_until(lambda: (over.bounding_box() or {}).get("width", 0) > 100, what="the chart drawn")
    box = over.bounding_box()
    n = tab.state.num_frames
    tab.page.mouse.click(box["x"] + 0.25 * box["width"], box["y"] + box["height"] / 2)
    want = frame_at(0.25, n)
    tab.wait_until(lambda: abs(tab.state.frame - want) <= 1, what=f"the jump to frame {want}")
    tab.page.mouse.click(box["x"] + 0.9 * box["width"], box["y"] + box["height"] / 2)
    want = frame_at(0.9, n)
    tab.wait_until(lambda: abs(tab.state.frame - want) <= 1, what=f"the jump to frame {want}")


def test_props_added_and_moved_are_undoable(tab):
    s = tab.state
    tab.tab("Props")
    tab.click("sphere")
    tab.wait_until(lambda: len(s.props) == 1, what="a prop")
    prop = s.props[0]
    chest = s.motion.global_positions[s.frame, s.motion.skeleton.index("chest")]
    assert np.linalg.norm(np.asarray(prop.center)[:2] - chest[:2]) > 0.3  # in front, not in the chest
    tab.sync()
    tab.set_number("Position [m]", 0.9, index=0)
    tab.wait_until(lambda: s.props and abs(s.props[0].center[0] - 0.9) < 1e-6, what="the prop moved")
    _press(tab, "Control+z")
    tab.wait_until(lambda: s.props and np.allclose(s.props[0].center, prop.center), what="the move undone")
    _press(tab, "Control+z")
    tab.wait_until(lambda: not s.props, what="the prop's adding undone")
    _press(tab, "Control+Shift+z")
    tab.wait_until(lambda: len(s.props) == 1, what="the prop back")


def test_a_slerp_rebuild_keeps_the_pose_of_the_current_frame(tab):
    s = tab.state
    tab.tab("Keys")
    for f in (0, 40, 80):
        tab.set_frame(f)
        tab.click("Capture key at this frame")
        tab.wait_until(lambda f=f: f in s.keys, what=f"key {f}")
    tab.choose("Interval", "0: 0→40")
    tab.choose("Interval speed", "fast")
    tab.set_frame(40)
    old = s.motion
    tab.click("Rebuild by SLERP")
    tab.wait_until(lambda: s.session_step == 1, what="the rebuild")
    tab.idle()
    assert s.frame == s.keys[1]  # the frame moved with its key
    q_new, q_old = s.motion.local_rotations[s.frame], old.local_rotations[40]
    assert np.allclose(np.abs(np.sum(q_new * q_old, -1)), 1, atol=1e-12)
    tab.sync()
    assert tab.handle("Frame").value == s.frame


def test_loading_asks_before_replacing_unsaved_work(tab, tmp_path):
    s = tab.state
    tab.set_frame(38)
    tab.reach_by_numbers(0.55)
    edited = s.motion
    tab.tab("Props")
    tab.click("sphere")
    tab.wait_until(lambda: s.props, what="a prop")
    assert s.unsaved
    short = ms.save(ms.demo.boxing_hook()[:30], tmp_path / "short.bvh")
    tab.tab("File")
    tab.page.locator("input[type=file]").set_input_files(str(short))
    dialog = tab.page.get_by_role("dialog").filter(has_text="Replace unsaved work?")
    dialog.wait_for()
    tab.page.get_by_role("button", name="Keep editing", exact=True).click()
    dialog.wait_for(state="detached")
    tab.wait_until(lambda: "kept the unsaved work" in s.message, what="kept")
    assert s.motion is edited and s.props
    tab.page.locator("input[type=file]").set_input_files([])
    tab.page.locator("input[type=file]").set_input_files(str(short))
    dialog.wait_for()
    tab.page.get_by_role("button", name="Replace the motion", exact=True).click()
    # the new motion, with the old one's props and unsaved work gone (a state, not a moment)
    tab.wait_until(
        lambda: s.motion.num_frames == 30 and not s.props and not s.unsaved, what="the file loaded"
    )
    tab.wait_until(lambda: _framed(tab), what="the new motion framed")

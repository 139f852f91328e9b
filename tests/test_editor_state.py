"""The editor's server-side model (no browser): EditorState and TabStore over an EditSession."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms
from motionsphere.demo import boxing_hook
from motionsphere.editor.state import MAX_UPLOAD_BYTES, EditorState, writable_extensions
from motionsphere.editor.store import TabStore
from motionsphere.errors import FormatError, MotionValueError

HAND = 4  # r_hand in the humanoid's joint order


@pytest.fixture(scope="module")
def hook() -> ms.Motion:
    return boxing_hook()


@pytest.fixture
def state(hook, tmp_path) -> EditorState:
    s = EditorState(hook, autosave_dir=tmp_path, tab="tab0001")
    s.frame = 38
    return s


def test_ik_drag_moves_the_hand_within_the_window_only(state, hook):
    target = hook.global_positions[38, HAND] + [0.08, -0.05, 0.04]
    r = state.reach("r_hand", target)
    m = state.motion
    assert r.reached and r.distance < 1e-6
    np.testing.assert_allclose(m.global_positions[38, HAND], target, atol=1e-9)
    a, b = 38 - state.window, 38 + state.window
    assert np.array_equal(m.local_rotations[: a + 1], hook.local_rotations[: a + 1])
    assert np.array_equal(m.local_rotations[b:], hook.local_rotations[b:])
    assert not np.array_equal(m.local_rotations[a + 1 : b], hook.local_rotations[a + 1 : b])
    assert [h["op"] for h in state.session.history] == ["reach_layer"]


def test_a_previewed_drag_is_one_step_equal_to_its_preview(state, hook):
    t0 = hook.global_positions[38, HAND]
    for k in range(1, 6):  # a drag: five updates, none recorded
        state.reach("r_hand", t0 + [0.02 * k, 0, 0], preview=True)
        assert state.session_step == 0
    shown = state.motion
    state.commit()
    assert state.session_step == 1
    assert np.array_equal(state.motion.local_rotations, shown.local_rotations)
    assert state.undo() is hook or np.array_equal(state.motion.local_rotations, hook.local_rotations)


def test_unreachable_target_gives_the_closest_valid_pose(state, hook):
    shoulder = hook.global_positions[38, 2]
    far = shoulder + np.array([2.0, 0.0, 0.0])
    r = state.reach("r_hand", far)
    assert not r.reached and r.distance > 1.0
    hand = state.motion.global_positions[38, HAND]
    direction = (hand - shoulder) / np.linalg.norm(hand - shoulder)
    assert direction[0] > 0.95  # the arm points at the target, as far as it goes


def test_a_reach_blocked_by_a_bar_says_which_bar_stopped_it(state, hook):
    """Issue #15: a reach a prop stopped said only "closest valid pose"; now it names the prop and
    segment, and the hand ends nearer the target than it was, never further."""
    start = hook.global_positions[38, HAND]
    target = start + [0.25, 0.0, 0.0]
    state.props_stop = True
    state.add_prop("bar", position=(start + [0.12, 0.0, 0.0]).tolist())  # across the way
    r = state.reach("r_hand", target)
    assert not r.reached and r.distance < np.linalg.norm(target - start)
    assert "stopped by prop 'bar1'" in r.why, r.why


def test_fk_stops_at_the_joint_limit_and_says_so(state):
    state.selected = "r_lower_arm"
    state.set_dofs({"flexion": 200.0})
    assert state.dof_values()["flexion"] == pytest.approx(150.0)
    assert state.last_info.any_clamped
    lo, hi = state.dof_limits()["flexion"]
    assert (lo, hi) == (0.0, 150.0)


def test_rotation_gizmo_turns_within_the_dof(state):
    state.selected = "r_lower_arm"
    m = state.motion
    parent = m.global_rotations[38, 2]  # r_upper_arm
    bend = ms.humanoid().joint("r_lower_arm").rotation([np.radians(40.0)])
    state.rotate_to(ms.rotations.quat_multiply(parent, bend))
    assert state.dof_values()["flexion"] == pytest.approx(40.0, abs=1e-6)


def test_fixed_feet_keep_the_feet_when_the_pelvis_drops(state, hook):
    feet = [10, 13]
    root = hook.root_positions[38] + [0.0, 0.0, -0.08]
    state.move_pelvis(root)
    np.testing.assert_allclose(
        state.motion.global_positions[38, feet], hook.global_positions[38, feet], atol=1e-6
    )
    assert state.motion.root_positions[38, 2] == pytest.approx(root[2])
    state.undo()
    state.foot_mode = "free"
    state.move_pelvis(root)
    drop = hook.global_positions[38, feet, 2] - state.motion.global_positions[38, feet, 2]
    np.testing.assert_allclose(drop, 0.08, atol=1e-9)


@pytest.mark.parametrize("how", ["gizmo", "slider"])
def test_fixed_feet_stay_planted_on_every_frame_the_pelvis_edit_spreads_over(state, hook, how, tmp_path):
    """The window scope spreads a pelvis edit over ±15 frames: the feet stay where they were on each
    of them (not only at the edited frame), and the step replays as a scenario."""
    feet = [10, 13]
    if how == "gizmo":
        state.move_pelvis(hook.root_positions[38] + [0.03, 0.0, -0.08])
    else:
        state.selected = "pelvis"
        now = state.dof_values()
        state.set_dofs({"yaw": now["yaw"] + 12.0, "pitch": now["pitch"] + 6.0})
    m = state.motion
    moved = m.root_positions if how == "gizmo" else m.local_rotations[:, 0]
    assert not np.array_equal(moved, hook.root_positions if how == "gizmo" else hook.local_rotations[:, 0])
    slide = np.linalg.norm(m.global_positions[:, feet] - hook.global_positions[:, feet], axis=-1)
    # the legs' limits leave a turned pelvis's feet about a millimetre off, at the edited frame too
    # (the two-bone pin's closest valid pose); pinning that frame alone left 2-3 cm on the others
    assert slide.max() < 2e-3, f"slid {slide.max() * 100:.1f} cm, {slide[38].max() * 100:.2f} at the edit"
    assert state.session.history[-1]["op"] == "fixed_feet"
    path = state.save_scenario(tmp_path / "feet.yaml")
    replayed = ms.run_scenario(path, validate=False).motion
    np.testing.assert_allclose(replayed.global_positions, m.global_positions, atol=1e-9, rtol=0)


def test_chest_bend_carries_the_arms(state, hook):
    state.selected = "chest"
    state.set_dofs({"flexion": 40.0})
    moved = np.linalg.norm(
        state.motion.global_positions[38, [2, 3, 4]] - hook.global_positions[38, [2, 3, 4]], axis=1
    )
    assert (moved > 0.05).all()
    assert np.array_equal(state.motion.global_positions[38, [10, 13]], hook.global_positions[38, [10, 13]])


def test_scopes(state, hook):
    state.selected = "r_lower_arm"
    state.scope = "this frame"
    state.set_dofs({"flexion": 30.0})
    changed = np.flatnonzero(np.any(state.motion.local_rotations != hook.local_rotations, axis=(1, 2)))
    assert changed.tolist() == [38]
    state.undo()
    state.keys = [18, 60]
    state.scope = "between keyframes"
    state.set_dofs({"flexion": 30.0})
    changed = np.flatnonzero(np.any(state.motion.local_rotations != hook.local_rotations, axis=(1, 2)))
    assert changed.min() > 18 and changed.max() < 60
    state.undo()
    state.scope = "whole motion"
    state.set_dofs({"flexion": 30.0})
    changed = np.any(state.motion.local_rotations != hook.local_rotations, axis=(1, 2))
    # every frame turns by the same change in flexion, except those already at the joint's range end
    flex = ms.edit.joint_dofs(hook, "r_lower_arm", degrees=True)["flexion"]
    lo, hi = state.dof_limits("r_lower_arm")["flexion"]
    at_end = np.isclose(flex, lo if flex[38] > 30 else hi, atol=1e-9)
    assert np.array_equal(~changed, at_end) and changed.sum() >= hook.num_frames - 5


def test_keyframes_rebuild_changes_the_motion_and_undo_restores_keys(state, hook):
    for f in (0, 40, 80):
        state.capture_key(f)
    state.set_speed(0, "fast")
    state.set_speed(1, "slow")
    out = state.rebuild()
    fast, slow = ms.edit.keyframes.INTERMEDIATE["fast"], ms.edit.keyframes.INTERMEDIATE["slow"]
    assert out.num_frames == fast + slow + 3
    assert state.keys == [0, fast + 1, fast + slow + 2]
    q_new = out.local_rotations[fast + 1]
    q_old = hook.local_rotations[40]
    assert np.allclose(np.abs(np.sum(q_new * q_old, axis=-1)), 1.0, atol=1e-12)  # the key pose is kept
    state.undo()
    assert state.keys == [0, 40, 80] and state.motion.num_frames == hook.num_frames
    state.redo()
    assert state.keys == [0, fast + 1, fast + slow + 2]


def test_rebuild_needs_two_keys(state):
    state.capture_key(3)
    with pytest.raises(MotionValueError, match="two keys"):
        state.rebuild()


def test_author_from_scratch(state):
    state.new_from_attention(31)
    assert state.motion.num_frames == 31 and state.keys == [0]
    assert np.all(state.motion.local_rotations[..., 0] == 1.0)
    state.frame = 30
    state.selected = "r_upper_arm"
    state.set_dofs({"flexion": 90.0})
    state.capture_key()
    state.set_speed(0, "medium")
    out = state.rebuild()
    mid = ms.edit.keyframes.INTERMEDIATE["medium"]
    assert out.num_frames == mid + 2
    assert ms.edit.fk.joint_dofs(out, "r_upper_arm", frames=[-1], degrees=True)["flexion"][
        0
    ] == pytest.approx(90.0)


def test_props_touching_and_moving(state):
    state.frame = 38
    hand = state.motion.global_positions[38, HAND]
    p = state.add_prop("sphere", hand + [0.0, 0.0, 0.5])
    assert state.touching() == {p.id: False}
    assert state.touching(moved={p.id: hand}) == {p.id: True}
    state.move_prop(p.id, hand)
    assert state.touching() == {p.id: True}
    bar = state.add_prop("bar", hand + [0.0, 0.0, 1.0])
    moved = state.move_prop(bar.id, [0.0, 0.0, 3.0])
    assert np.allclose((np.add(moved.start, moved.end)) / 2, [0, 0, 3.0])
    state.remove_prop(p.id)
    assert [q.id for q in state.props] == [bar.id]


def test_export_writes_a_file_that_loads_back_equal(state, tmp_path):
    state.reach("r_hand", state.motion.global_positions[38, HAND] + [0.05, 0, 0])
    path = state.export(tmp_path / "out.csv")
    back = ms.load(path)
    np.testing.assert_allclose(back.global_positions, state.motion.global_positions, atol=1e-12)
    with pytest.raises(ms.FileExists):
        state.export(tmp_path / "out.csv")
    name, data = state.export_bytes(".bvh")
    assert name.endswith(".bvh") and data.startswith(b"HIERARCHY")
    assert ".bvh" in writable_extensions() and ".csv" in writable_extensions()


def test_upload_reads_with_the_normal_readers(state, hook):
    _, data = EditorState(hook).export_bytes(".bvh")
    state.load_upload("../../etc/my hook.bvh", data)
    assert state.motion.num_frames == hook.num_frames and state.session_step == 0
    np.testing.assert_allclose(state.motion.global_positions, hook.global_positions, atol=1e-6)


def test_upload_errors_name_the_uploaded_file(state):
    with pytest.raises(FormatError, match=r"^broken\.bvh") as e:
        state.load_upload("broken.bvh", b"HIERARCHY\nROOT pelvis\n{ OFFSET 0 0\n")
    assert "motionsphere-upload" not in str(e.value)
    with pytest.raises(FormatError, match="limited to 50 MB"):
        state.load_upload("big.bvh", b"x" * (MAX_UPLOAD_BYTES + 1))
    with pytest.raises(FormatError, match="no format"):
        state.load_upload("notes.xyz", b"hello")


def test_upload_maps_a_cmu_bvh_onto_the_humanoid(state):
    path = next(require_shared_data("bvh-cmu").rglob("*.bvh"))
    state.load_upload(path.name, path.read_bytes())
    assert state.motion.skeleton.names[:14] == ms.SEGMENTS


def test_body_variant_and_height(state, hook):
    state.set_body("female", 1.6)
    assert state.model.variant == "female" and state.model.height == pytest.approx(1.6)
    assert np.array_equal(state.motion.local_rotations, hook.local_rotations)
    assert state.motion.metadata["humanoid"] == {"variant": "female", "height": pytest.approx(1.6)}
    with pytest.raises(MotionValueError, match="variant"):
        state.set_body("robot", 1.6)


def test_autosave_recovers_motion_history_and_settings(state, tmp_path, hook):
    state.reach("r_hand", hook.global_positions[38, HAND] + [0.05, 0.02, 0])
    state.capture_key(38)
    state.add_prop("box")
    state.selected = "l_lower_leg"
    state.save_settings()
    back = EditorState.recover(tmp_path, "tab0001")
    assert back is not None
    assert np.array_equal(back.motion.local_rotations, state.motion.local_rotations)
    assert back.keys == [38] and [p.id for p in back.props] == ["box1"]
    assert back.frame == 38 and back.selected == "l_lower_leg"
    back.undo()  # the box, then the key, then the reach: the order they were made in
    assert back.props == [] and back.keys == [38]
    back.undo()
    assert back.keys == [] and back.session_step == 1
    back.undo()
    assert np.array_equal(back.motion.local_rotations, hook.local_rotations)
    back.redo()
    back.redo()
    assert back.keys == [38] and back.session_step == 1
    assert EditorState.recover(tmp_path, "nosuchtab") is None


def test_a_recovered_tab_after_a_load_has_the_new_motion_and_none_of_the_old_props(state, tmp_path, hook):
    """Loading saves the tab's settings with the new session: a crash right after it recovers the new
    motion at frame 0 without the props placed for the old one."""
    state.add_prop("box")
    state.save_settings()
    state.load_motion(hook[:30], "short.bvh")
    back = EditorState.recover(tmp_path, "tab0001")
    assert back is not None and back.motion.num_frames == 30
    assert back.props == [] and back.frame == 0


def test_tab_store_keeps_tabs_apart_and_reloads_restore(tmp_path, hook):
    store = TabStore(lambda: (hook, None), tmp_path)
    a_id, a, restored = store.attach(None, client_id=1)
    assert not restored
    b_id, b, _ = store.attach("freshtab01", client_id=2)
    assert a_id != b_id and a is not b
    a.frame = 38
    a.reach("r_hand", hook.global_positions[38, HAND] + [0.06, 0, 0])
    assert b.session_step == 0 and np.array_equal(b.motion.local_rotations, hook.local_rotations)
    store.detach(a_id, 1)  # a reload: the page leaves and comes back with its tab id
    again_id, again, restored = store.attach(a_id, client_id=3)
    assert again_id == a_id and again is a and restored
    dup_id, dup, _ = store.attach(a_id, client_id=4)  # a duplicated tab (same sessionStorage)
    assert dup_id != a_id and dup is not a
    assert np.array_equal(dup.motion.local_rotations, a.motion.local_rotations)
    fresh = TabStore(lambda: (hook, None), tmp_path)  # a restarted server
    _, back, restored = fresh.attach(a_id, client_id=9)
    assert restored and np.array_equal(back.motion.local_rotations, a.motion.local_rotations)


# --- whole-motion operations, the library and scenarios ---------------------------------------------


@pytest.fixture
def lib_state(hook, tmp_path):
    """A tab with a library holding the hook (as 'hook') and its reverse (as 'back')."""
    from motionsphere.editor.state import EditorLibrary

    library = EditorLibrary(tmp_path / "lib.sqlite")
    lib = library.open(create=True)
    lib.add_motion(hook, "hook", tags={"action": "hook"})
    lib.add_motion(ms.edit.ops.reverse(hook), "back")
    s = EditorState(hook, autosave_dir=tmp_path / "auto", tab="tab0002", library=library)
    return s


def test_trim_keeps_the_frame_range_and_is_undoable(state, hook):
    m = state.trim(10, 50)
    assert m.num_frames == 40
    assert np.array_equal(m.local_rotations, hook.local_rotations[10:50])
    assert state.session.history == [{"op": "trim", "params": {"start": 10, "stop": 50}}]
    assert state.frame == 38  # still inside
    state.undo()
    assert state.motion.num_frames == hook.num_frames


@pytest.mark.parametrize(("start", "stop"), [(50, 10), (0, 500), (-200, 3)])
def test_a_bad_frame_range_changes_nothing(state, hook, start, stop):
    with pytest.raises(MotionValueError, match="trim"):
        state.trim(start, stop)
    assert state.session_step == 0 and state.motion is hook


def test_duplicate_a_chunk_pingpong(state, hook):
    m = state.duplicate(20, 40, times=2, pingpong=True)
    assert m.num_frames == 81 + 2 * 2 * (40 - 20 - 1)
    assert np.array_equal(m.local_rotations[:40], hook.local_rotations[:40])
    # the first copy goes back: frame 40 of the result is the chunk's frame 38
    assert np.array_equal(m.local_rotations[40], hook.local_rotations[38])
    assert state.session.history[-1] == {
        "op": "duplicate",
        "params": {"start": 20, "stop": 40, "times": 2, "pingpong": True},
    }
    with pytest.raises(MotionValueError, match="times"):
        state.duplicate(20, 40, times=0)
    assert state.session_step == 1


def test_mirror_limb_copies_the_right_arm_onto_the_left(state, hook):
    m = state.mirror_limb("r_arm")
    sk = m.skeleton
    r, left = sk.index("r_upper_arm"), sk.index("l_upper_arm")
    expected = hook.local_rotations[:, r] * np.array([1.0, -1.0, 1.0, -1.0])
    np.testing.assert_array_equal(m.local_rotations[:, left], expected)
    np.testing.assert_array_equal(m.local_rotations[:, r], hook.local_rotations[:, r])
    with pytest.raises(MotionValueError, match="limb"):
        state.mirror_limb("tail")
    assert state.session_step == 1


@pytest.mark.parametrize(("speed", "frames"), [("fast", 54), ("slow", 161), (2.0, 41), ("0.5", 161)])
def test_speed_change_resamples(state, speed, frames):
    m = state.change_speed(speed)
    assert m.num_frames == frames and m.fps == 60.0
    assert state.session.history[-1]["op"] == "resample"


@pytest.mark.parametrize("speed", ["quick", 0.0, -1.0, "nan"])
def test_bad_speeds_change_nothing(state, hook, speed):
    with pytest.raises(MotionValueError, match="speed"):
        state.change_speed(speed)
    assert state.motion is hook


def test_join_with_a_library_motion(lib_state, hook):
    m = lib_state.join_library("back", blend_frames=10)
    assert m.num_frames == 2 * hook.num_frames
    assert np.array_equal(m.local_rotations[:81], hook.local_rotations)
    back = ms.edit.ops.reverse(hook)
    np.testing.assert_allclose(m.local_rotations[91:, 5:], back.local_rotations[10:, 5:], atol=1e-12)
    assert lib_state.session.history[-1] == {
        "op": "join",
        "params": {"other": "library:back", "blend_frames": 10},
    }


def test_unknown_library_id_names_close_ids_and_changes_nothing(lib_state, hook):
    from motionsphere.library import UnknownMotion

    with pytest.raises(UnknownMotion, match="did you mean hook"):
        lib_state.join_library("hooks")
    with pytest.raises(UnknownMotion):
        lib_state.blend_library("nope", 0.5)
    assert lib_state.session_step == 0 and lib_state.motion is hook


def test_ops_without_a_library_say_so(state):
    with pytest.raises(MotionValueError, match="no motion library"):
        state.join_library("hook")


@pytest.mark.parametrize("mask", ["whole body", "arms", "legs"])
def test_blend_with_a_library_motion_by_mask(lib_state, hook, mask):
    back = ms.edit.ops.reverse(hook)
    m = lib_state.blend_library("back", 1.0, mask)
    sk = m.skeleton
    arm, leg = sk.index("r_lower_arm"), sk.index("r_lower_leg")
    src = {"whole body": (back, back), "arms": (back, hook), "legs": (hook, back)}[mask]
    np.testing.assert_array_equal(m.local_rotations[:, arm], src[0].local_rotations[:, arm])
    np.testing.assert_array_equal(m.local_rotations[:, leg], src[1].local_rotations[:, leg])
    with pytest.raises(MotionValueError, match="weight"):
        lib_state.blend_library("back", 1.5)
    with pytest.raises(MotionValueError, match="mask"):
        lib_state.blend_library("back", 0.5, "tail")
    assert lib_state.session_step == 1


def test_save_to_library_from_a_library_motion_records_parent_and_steps(lib_state, tmp_path):
    lib_state.load_library("hook")
    lib_state.duplicate(20, 40, times=1)
    lib_state.blend_library("back", 0.3, "legs")
    assert lib_state.base_library_id() == "hook"
    lid = lib_state.save_to_library("hook-double", "action=hook, speed = fast")
    lib = lib_state.library.open()
    entry = lib.entry(lid)
    assert entry.kind == "derived" and dict(entry.tags)["speed"] == "fast"
    assert entry.parents == ("hook", "back")
    prov = lib.provenance(lid)
    rec = prov.records[0]
    assert rec.tool == "editor" and rec.steps == lib_state.session.history
    assert [r.id for r in prov.records] == ["hook-double", "back", "hook"]
    stored = lib.get(lid)
    assert np.array_equal(stored.local_rotations, lib_state.motion.local_rotations)
    replayed = ms.EditSession.replay(
        lib.get("hook"), rec.steps, sources=ms.edit.session.MotionSources(library=lib)
    )
    assert np.array_equal(replayed.local_rotations, stored.local_rotations)


def test_save_to_library_stores_a_foreign_base_first(lib_state, hook):
    lib_state.load_motion(ms.edit.ops.trim(hook, 5, 70), "somewhere/hook.bvh")
    lib_state.mirror_limb("l_leg")
    lib_state.save_to_library("hook-mirrored")
    lib = lib_state.library.open()
    assert lib.entry("hook-mirrored").parents == ("hook-mirrored-base",)
    base = lib.entry("hook-mirrored-base")
    assert base.kind == "imported" and base.num_frames == 65


def test_save_to_library_duplicates_are_clear(lib_state, hook):
    from motionsphere.library import LibraryError

    lib_state.trim(0, 60)
    lib_state.save_to_library("short")
    with pytest.raises(LibraryError, match="'short' is taken"):
        lib_state.save_to_library("short")
    with pytest.raises(LibraryError, match="already in the library as 'short'"):
        lib_state.save_to_library("short2")
    lib_state.undo()  # the hook itself: stored already as 'hook'
    with pytest.raises(LibraryError, match="as 'hook'"):
        lib_state.save_to_library("again")
    with pytest.raises(MotionValueError, match="KEY=VALUE"):
        lib_state.save_to_library("tagged", "speed fast")
    assert "again" not in lib_state.library.open() and "short2-base" not in lib_state.library.open()


def _replayed(path, library=None):
    r = ms.run_scenario(path, library=library, validate=False)
    return r.motion


def test_scenario_from_a_library_motion_replays_to_the_tab_motion(lib_state, tmp_path):
    lib_state.load_library("hook")
    lib_state.duplicate(30, 45, times=2, pingpong=True)
    lib_state.join_library("back", blend_frames=8)
    lib_state.change_speed(1.3)
    lib_state.add_prop("sphere")
    path = lib_state.save_scenario(tmp_path / "out" / "double.yaml")
    text = path.read_text()
    assert "motion: library:hook" in text and "sphere1" in text and "variant: male" in text
    m = _replayed(path, lib_state.library.open())
    assert np.array_equal(m.local_rotations, lib_state.motion.local_rotations)
    assert np.array_equal(m.root_positions, lib_state.motion.root_positions)


def test_scenario_writes_a_lossless_base_beside_it(state, tmp_path):
    state.set_body("female", 1.62)  # the base is now a rescaled motion no file holds
    state.mirror_limb("r_arm")
    state.change_speed("slow")
    out = tmp_path / "out"
    out.mkdir()
    path = state.save_scenario(out / "slow.yaml")
    assert (out / "slow.base.csv").is_file()
    assert "path: slow.base.csv" in path.read_text() and "variant: female" in path.read_text()
    m = _replayed(path)
    np.testing.assert_allclose(m.local_rotations, state.motion.local_rotations, atol=1e-9, rtol=0)
    np.testing.assert_allclose(m.root_positions, state.motion.root_positions, atol=1e-9, rtol=0)
    with pytest.raises(ms.errors.FileExists, match="Overwrite"):
        state.save_scenario(out / "slow.yaml")
    state.trim(0, 100)
    state.save_scenario(out / "slow.yaml", overwrite=True)
    assert _replayed(path).num_frames == 100


def test_scenario_references_the_source_file_by_absolute_path(state, tmp_path, hook):
    src = ms.save(hook, tmp_path / "hook.csv")
    state.load_motion(ms.load(src), str(src))
    state.trim(3, 60)
    path = state.save_scenario(tmp_path / "sc" / "t.yaml")
    assert f"path: {src.resolve()}" in path.read_text()
    assert not (tmp_path / "sc" / "t.base.csv").exists()
    assert np.array_equal(_replayed(path).local_rotations, state.motion.local_rotations)


def test_recovered_tab_replays_library_steps(lib_state, tmp_path, hook):
    lib_state.join_library("back", blend_frames=4)
    lib_state.close()
    back = EditorState.recover(tmp_path / "auto", "tab0002")
    assert back is not None and back.session_step == 1 and back.session.can_undo
    assert back.library.path == lib_state.library.path
    assert np.array_equal(back.motion.local_rotations, lib_state.motion.local_rotations)


def _key_poses(state) -> np.ndarray:
    return state.motion.local_rotations[state.keys]


def test_keys_follow_their_poses_through_trim_duplicate_and_speed(state):
    for f in (0, 40, 80):
        state.capture_key(f)
    poses = _key_poses(state)
    state.trim(10, 81)  # the key at 0 is cut away; the others shift with their frames
    assert state.keys == [30, 70] and "1 key(s) cut away" in state.message
    np.testing.assert_array_equal(_key_poses(state), poses[1:])
    state.duplicate(5, 25, times=2)  # 40 frames inserted before both keys
    assert state.keys == [70, 110]
    np.testing.assert_array_equal(_key_poses(state), poses[1:])
    n = state.num_frames
    state.change_speed(2.0)  # half the frames: keys at the same instant of the movement
    m = state.num_frames
    assert state.keys == [round(k * (m - 1) / (n - 1)) for k in (70, 110)]


def test_load_library_opens_an_entry_as_its_base(lib_state):
    from motionsphere.library import UnknownMotion

    lib_state.load_library("library:back")
    assert str(lib_state.session.source) == "library:back" and lib_state.base_library_id() == "back"
    with pytest.raises(MotionValueError, match="choose a library motion"):
        lib_state.load_library("(none)")
    with pytest.raises(UnknownMotion, match="'bak'"):
        lib_state.load_library("bak")
    assert lib_state.base_library_id() == "back"


def test_a_scenario_saved_from_an_uploaded_sensed_clip_replays_to_the_editor_motion(tmp_path):
    """Issue #15, without a browser (tests/browser/test_editor_replay_browser.py drives the page):
    the uploaded base is saved beside the scenario as CSV (~1e-14 off), and the replay through the
    command line lands within 1e-9 m of what the editor shows (it was 2.27 cm)."""
    import subprocess
    import sys

    clip = require_shared_data("openia-unit-motions", "right-arm", "RHS_UM05.txt")
    state = EditorState(boxing_hook(), autosave_dir=tmp_path / "autosave", tab="tab0002")
    state.load_upload(clip.name, clip.read_bytes())
    state.frame, state.selected, state.window = 60, "r_lower_arm", 15
    state.set_dofs({"flexion": state.dof_values()["flexion"] + 25.0})
    state.frame = 70
    hand = state.motion.skeleton.index("r_hand")
    state.reach("r_hand", state.motion.global_positions[70, hand] + [0.0, 0.0, 0.05])
    assert [h["op"] for h in state.session.history] == ["set_dofs_layer", "reach_layer"]
    path = state.save_scenario(tmp_path / "replayed.yaml")
    assert (tmp_path / "replayed.base.csv").exists()
    name, data = state.export_bytes(".csv")
    (tmp_path / name).write_bytes(data)
    shown = ms.load(tmp_path / name, format="text")
    out = tmp_path / "replay.csv"
    run = subprocess.run(
        [sys.executable, "-m", "motionsphere", "scenario", "run", str(path), "-o", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode in (0, 1), run.stderr  # 1: the sensed recording fails the validation
    replay = ms.load(out)
    gap = float(np.abs(replay.global_positions - shown.global_positions).max())
    assert gap <= 1e-9, f"the replay is {gap:.3g} m from the editor's motion"

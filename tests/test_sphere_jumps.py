"""The 'jumps' check: orientation jumps no joint makes between two frames (flipped sensors)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.errors import MotionValueError
from motionsphere.rotations import quat_conjugate, quat_from_axis_angle, quat_multiply
from motionsphere.sphere.jumps import JOINT_SPEEDS, find_jumps, jump_limits

H = ms.humanoid()
SK = H.skeleton


def swinging(n: int, fps: float = 60.0) -> ms.Motion:
    """A smooth motion: the right shoulder flexes 0-90° and the elbow 10-100° at 0.5 Hz."""
    t = np.arange(n) / fps
    rot = np.tile(np.array([1.0, 0, 0, 0]), (n, SK.num_joints, 1))
    for bone, lo, hi in (("r_upper_arm", 0.0, 90.0), ("r_lower_arm", 10.0, 100.0)):
        angle = np.radians(lo + (hi - lo) * 0.5 * (1 - np.cos(2 * math.pi * 0.5 * t)))
        values = np.zeros((n, len(H.joint(bone).dof)))
        values[:, 0] = angle
        rot[:, SK.index(bone)] = H.joint(bone).rotation(values)
    return H.motion(np.tile(H.rest_root_position, (n, 1)), rot, fps)


def flipped(m: ms.Motion, bone: str, start: int, stop: int, axis=None, angle=math.pi) -> ms.Motion:
    """The bone's global orientation turned over [start, stop), its children's kept (a flipped sensor)."""
    j = SK.index(bone)
    g = np.array(m.global_rotations)
    axis = H.joint(bone).axes[0] if axis is None else axis
    g[start:stop, j] = quat_multiply(g[start:stop, j], quat_from_axis_angle(axis, angle))
    local = np.array(m.local_rotations)
    p = SK.parents[j]
    local[start:stop, j] = quat_multiply(quat_conjugate(g[start:stop, p]), g[start:stop, j])
    for c in np.flatnonzero(SK.parents == j):
        local[start:stop, c] = quat_multiply(quat_conjugate(g[start:stop, j]), g[start:stop, c])
    return m.replace(local_rotations=local)


def test_bounds_per_joint_and_rate():
    lim = np.degrees(jump_limits(SK.names, 60.0))
    assert lim[SK.index("r_upper_arm")] == pytest.approx(JOINT_SPEEDS["upper_arm"] / 60.0)  # 158°
    assert lim[SK.index("l_lower_leg")] == pytest.approx(50.0)
    assert np.degrees(jump_limits(SK.names, 10.0)).max() == pytest.approx(180.0)  # at most a half turn
    for bad in (0.0, -5.0, float("nan")):
        with pytest.raises(MotionValueError, match="fps"):
            jump_limits(SK.names, bad)


def test_clean_motion_has_no_jumps():
    m = swinging(600)
    assert find_jumps(np.asarray(m.local_rotations), SK.parents, SK.names, m.fps, min_run=3) == {}
    rep = ms.validate(m, checks=("jumps",))
    assert rep.ok and all(b.jump_frames.size == 0 for b in rep.bones.values())


def test_a_flip_the_shoulder_can_take_is_found_on_the_upper_arm():
    """An upper arm turned 180° about its flexion axis points up: a pose, but not one reached in a frame."""
    m = flipped(swinging(600), "r_upper_arm", 235, 245)  # flexion 0-2° there: flipped, 178-180°
    rot = ms.validate(m, checks=("sphere", "twist"))
    assert rot.bones["r_upper_arm"].ok and not rot.bones["r_lower_arm"].ok  # the areas: only the child
    rep = ms.validate(m, checks=("sphere", "twist", "jumps"))
    b = rep.bones["r_upper_arm"]
    assert b.jump_frames.tolist() == list(range(235, 245))
    assert b.jumps.tolist() == [235, 245] and b.max_jump_deg > 170
    assert rep.bones["r_lower_arm"].jump_frames.size == 0  # its child moved with it, did not jump
    assert not rep.ok and "r_upper_arm" in rep.violations
    text = str(rep)
    assert "flip fr" in text and "r_upper_arm: flipped in frames 235-244" in text
    d = rep.to_dict()["bones"]["r_upper_arm"]
    assert d["jump_frames"][0] == 235 and d["jump_runs"] == [[235, 245]]


def test_flips_at_the_clip_ends_and_short_ones():
    m = swinging(600)
    start = ms.validate(flipped(m, "r_lower_arm", 0, 40), checks=("jumps",)).bones["r_lower_arm"]
    assert start.jump_frames.tolist() == list(range(40))
    end = ms.validate(flipped(m, "chest", 570, 600), checks=("jumps",)).bones["chest"]
    assert end.jump_frames.tolist() == list(range(570, 600))
    short = flipped(m, "r_upper_leg", 300, 302)  # two frames: below min_run, like the other spikes
    assert ms.validate(short, checks=("jumps",)).bones["r_upper_leg"].ok
    assert ms.validate(short, checks=("jumps",), min_run=1).bones["r_upper_leg"].jump_frames.tolist() == [
        300,
        301,
    ]


def test_a_jump_with_no_return_far_from_the_ends_is_one_frame():
    m = flipped(swinging(900), "r_upper_arm", 300, 900)  # flipped from 300 to the end, 10 s
    q = np.asarray(m.local_rotations)
    three = find_jumps(q, SK.parents, SK.names, 60.0, min_run=3)["r_upper_arm"]
    assert three.frames.size == 0 and three.jumps.tolist() == [300]  # found, one frame: a spike
    one = find_jumps(q, SK.parents, SK.names, 60.0, min_run=1)["r_upper_arm"]
    assert one.frames.tolist() == [300] and one.jumps.tolist() == [300]


@settings(deadline=None, max_examples=25)
@given(
    bone=st.sampled_from(["chest", "r_upper_arm", "r_lower_arm", "l_upper_leg", "l_lower_leg"]),
    start=st.integers(10, 500),
    length=st.integers(3, 200),
    axis=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
        lambda v: np.linalg.norm(v) > 0.3
    ),
)
def test_any_half_turn_window_is_found_exactly(bone, start, length, axis):
    m = flipped(swinging(720), bone, start, start + length, axis=np.asarray(axis) / np.linalg.norm(axis))
    found = find_jumps(np.asarray(m.local_rotations), SK.parents, SK.names, 60.0, min_run=3)
    assert set(found) == {bone}
    assert found[bone].frames.tolist() == list(range(start, start + length))


def test_a_clip_that_starts_flipped_and_flips_again_pairs_the_later_jumps():
    """Flips come in pairs: three jumps and the first near the start is a start flipped, then a window."""
    m = flipped(flipped(swinging(900), "r_lower_arm", 0, 40), "r_lower_arm", 100, 130)
    b = ms.validate(m, checks=("jumps",)).bones["r_lower_arm"]
    assert b.jump_runs == [(0, 40), (100, 130)]
    m = flipped(flipped(swinging(900), "r_lower_arm", 700, 730), "r_lower_arm", 880, 900)
    assert ms.validate(m, checks=("jumps",)).bones["r_lower_arm"].jump_runs == [(700, 730), (880, 900)]


def test_one_jump_in_a_short_clip_flags_the_side_nearer_its_end():
    m = flipped(swinging(200), "l_lower_arm", 170, 200)  # 3.3 s: the jump is near both ends
    assert ms.validate(m, checks=("jumps",)).bones["l_lower_arm"].jump_runs == [(170, 200)]
    m = flipped(swinging(200), "l_lower_arm", 0, 30)
    assert ms.validate(m, checks=("jumps",)).bones["l_lower_arm"].jump_runs == [(0, 30)]


def test_a_window_is_a_jump_and_the_one_that_undoes_it():
    """A step that never returns (a sensor remounted at 100) then a flip over 150-179: the step is
    not the flip's start (their turns do not compose to nothing), the flip is its window."""
    m = flipped(swinging(900), "r_lower_arm", 100, 900, axis=[1.0, 0.0, 0.0], angle=math.radians(120))
    m = flipped(m, "r_lower_arm", 150, 180)
    b = ms.validate(m, checks=("jumps",)).bones["r_lower_arm"]
    assert b.jumps.tolist() == [100, 150, 180]
    assert b.jump_runs == [(150, 180)]


def test_pairing_explains_the_most_jumps_with_the_fewest_frames():
    """A window whose start was below the bound (an abrupt error at 28 about a hinge bent 30°)
    leaves its end, 33, alone: the next window, 85-95, is not paired with it."""
    from motionsphere.sphere.jumps import _windows

    def always(a: int, b: int) -> bool:
        return True

    t = np.array([33, 85, 95])
    assert _windows(t, 116, 300, 3, False, False, always) == [(85, 95)]
    assert _windows(t, 116, 300, 3, False, True, always) == [(33, 85), (95, 116)]  # the end flipped
    assert _windows(np.array([300, 302]), 600, 300, 3, True, True, always) == []  # a 2-frame spike
    assert _windows(np.array([40, 100, 130]), 900, 300, 3, True, False, always) == [(0, 40), (100, 130)]


def test_a_sensor_turned_a_quarter_turn_is_found_in_the_world():
    """A 90° flip of an upper-arm sensor at 60 Hz is within what a shoulder turns in one frame
    (158°), but beyond what the sensor's gyroscope reports (±2000 °/s per axis: 72° per frame with
    the margin); it is found on the sensed bone, in the window between the flip and its return."""
    m = swinging(600)
    axis = np.cross(H.joint("r_upper_arm").bone_axis, (1.0, 0.0, 0.0))
    bad = flipped(m, "r_upper_arm", 200, 210, axis=axis / np.linalg.norm(axis), angle=0.5 * math.pi)
    q, g = np.asarray(bad.local_rotations), np.asarray(bad.global_rotations)
    assert "r_upper_arm" not in find_jumps(q, SK.parents, SK.names, 60.0, min_run=3)
    found = find_jumps(q, SK.parents, SK.names, 60.0, min_run=3, global_rotations=g, sensed=SK.names)
    assert set(found) == {"r_upper_arm"}  # its children kept their sensors' orientations
    assert found["r_upper_arm"].frames.tolist() == list(range(200, 210))
    assert found["r_upper_arm"].jumps.tolist() == [200, 210]
    assert found["r_upper_arm"].angles_deg == pytest.approx([90.0, 90.0], abs=5.0)  # with the swing
    # the validator judges sensed data so, and other data by the joints' speeds alone
    imu = ms.validate(bad.with_metadata(data_source="imu"), checks=("jumps",))
    assert imu.bones["r_upper_arm"].jump_frames.tolist() == list(range(200, 210))
    assert not imu.ok and "r_upper_arm" in imu.violations
    mocap = ms.validate(bad.with_metadata(data_source="mocap"), checks=("jumps",))
    assert mocap.bones["r_upper_arm"].jump_frames.size == 0  # the shoulder could turn so (its
    # forearm, whose elbow could not, is what the joints' speeds see)
    assert ms.validate(m.with_metadata(data_source="imu"), checks=("jumps",)).ok  # the clean one


def test_the_sensor_bound_needs_a_positive_speed_and_judges_only_sensed_bones():
    m = swinging(120)
    q, g = np.asarray(m.local_rotations), np.asarray(m.global_rotations)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(MotionValueError, match="sensor_speed_dps"):
            find_jumps(q, SK.parents, SK.names, 60.0, global_rotations=g, sensed=SK.names,
                       sensor_speed_dps=bad)  # fmt: skip
    # a bound below the swing's own speed (at most 270 °/s here) flags the sensed bone only
    slow = find_jumps(q, SK.parents, SK.names, 60.0, global_rotations=g, sensed=("r_lower_arm",),
                      sensor_speed_dps=100.0)  # fmt: skip
    assert set(slow) == {"r_lower_arm"}

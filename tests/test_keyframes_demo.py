"""Keyframe SLERP and the embedded boxing-hook demo."""

import numpy as np
import pytest

import motionsphere as ms
from motionsphere.demo import HOOK_KEYS, boxing_hook
from motionsphere.edit import interpolate_keyframes
from motionsphere.rotations import quat_angle, quat_from_axis_angle
from motionsphere.testing import assert_quats_close


def test_keys_are_hit_and_midpoints_are_halfway():
    q0 = np.array([[1.0, 0, 0, 0]])
    q1 = quat_from_axis_angle([0, 0, 1], np.pi / 2)[None]
    rot, pos = interpolate_keyframes([0, 10], np.stack([q0, q1]), [[0, 0, 0], [1, 0, 0]])
    assert rot.shape == (11, 1, 4) and pos.shape == (11, 3)
    assert_quats_close(rot[0], q0)
    assert_quats_close(rot[10], q1)
    assert quat_angle(rot[5, 0]) == pytest.approx(np.pi / 4)
    np.testing.assert_allclose(pos[5], [0.5, 0, 0])


def test_shortest_path_even_when_keys_are_in_opposite_hemispheres():
    q1 = quat_from_axis_angle([0, 0, 1], 0.2)
    rot, _ = interpolate_keyframes([0, 4], np.stack([[[1.0, 0, 0, 0]], [-q1]]), np.zeros((2, 3)))
    steps = quat_angle(rot[1:, 0], rot[:-1, 0])
    np.testing.assert_allclose(steps, 0.05, atol=1e-12)


def test_smooth_easing_stops_at_keys():
    q1 = quat_from_axis_angle([0, 0, 1], 1.0)
    rot, _ = interpolate_keyframes(
        [0, 20], np.stack([[[1.0, 0, 0, 0]], [q1]]), np.zeros((2, 3)), easing="smooth"
    )
    a = quat_angle(rot[:, 0])
    assert a[1] - a[0] < a[11] - a[10]  # slow near the key, fast in the middle
    assert a[10] == pytest.approx(0.5)


@pytest.mark.parametrize("frames", [[1, 5], [0, 5, 5], [0, 3, 2]])
def test_bad_key_frames(frames):
    q = np.tile([1.0, 0, 0, 0], (len(frames), 1, 1))
    with pytest.raises(ms.MotionValueError, match="key_frames"):
        interpolate_keyframes(frames, q, np.zeros((len(frames), 3)))


def test_demo_hook_is_a_plausible_right_hook():
    m = boxing_hook()
    h = ms.humanoid()
    assert m.num_frames == HOOK_KEYS[-1][0] + 1 and m.fps == 60
    tips = list(h.skeleton.end_site_parents)
    r_hand = m.end_site_positions[:, tips.index(h.skeleton.index("r_hand"))]
    chest = m.global_positions[:, h.skeleton.index("chest")]
    impact = 38
    # at impact the right fist is in front of the chest, at about shoulder height, past the midline
    assert r_hand[impact, 0] - chest[impact, 0] > 0.3
    assert 1.1 < r_hand[impact, 2] < 1.6
    assert r_hand[impact, 1] > 0.0
    # it starts and ends in the attention pose, and every key pose is within the joint limits
    assert_quats_close(m.local_rotations[0, 1:], np.tile([1.0, 0, 0, 0], (13, 1)))
    assert_quats_close(m.local_rotations[-1, 1:], np.tile([1.0, 0, 0, 0], (13, 1)))
    for _, pose in HOOK_KEYS:
        for seg, dofs in pose.items():
            spec = h.joint(seg)
            for name, deg in dofs.items():
                if spec.free:
                    continue
                lo, hi = np.degrees(spec.limits[spec.dof.index(name)])
                assert lo <= deg <= hi, (seg, name, deg)


def test_demo_feet_stay_on_the_ground():
    h = ms.humanoid()
    m = boxing_hook(h)
    from motionsphere.rotations import quat_apply

    lows = []
    for name in ("r_foot", "l_foot"):
        j = h.skeleton.index(name)
        c = h.capsules[j]
        z = [
            m.global_positions[:, j, 2] + quat_apply(m.global_rotations[:, j], p)[:, 2] - c.radius
            for p in (c.start, c.end)
        ]
        lows.append(np.minimum(*z))
    np.testing.assert_allclose(np.minimum(*lows), 0.0, atol=1e-12)


def test_demo_scales_with_fps_and_body():
    m = boxing_hook(ms.humanoid("female", 1.6), fps=120)
    assert m.fps == 120 and m.num_frames == 161

"""Laws and known answers of the whole-motion operations (motionsphere.edit.ops).

Random motions on the humanoid come from a hypothesis-drawn seed: normalised gaussian quaternions
for every joint and frame, random root positions; the laws must hold bit for bit where the
docstrings promise it.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.edit import ops
from motionsphere.errors import MotionValueError, SkeletonMismatch
from motionsphere.rotations import quat_from_axis_angle, quat_multiply, quat_slerp
from motionsphere.testing import assert_quats_close

law = settings(max_examples=25, deadline=None, derandomize=True)
MODEL = ms.humanoid()
SK = MODEL.skeleton


def random_motion(seed: int, frames: int, fps: float = 60.0) -> ms.Motion:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(frames, SK.num_joints, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    root = rng.normal(scale=0.5, size=(frames, 3)) + [0, 0, 1]
    return MODEL.motion(root, q, fps)


def same(a: ms.Motion, b: ms.Motion) -> bool:
    return (
        a.num_frames == b.num_frames
        and np.array_equal(a.local_rotations, b.local_rotations)
        and np.array_equal(a.root_positions, b.root_positions)
        and a.fps == b.fps
    )


seeds = st.integers(0, 2**31 - 1)
lengths = st.integers(1, 12)


# --- laws -------------------------------------------------------------------------------------


@law
@given(seeds, lengths, lengths, st.integers(0, 12), st.sampled_from(ops.ALIGNMENTS))
def test_trim_of_join_gives_the_first_motion_back(seed, na, nb, blend, align):
    a, b = random_motion(seed, na), random_motion(seed + 1, nb)
    j = ops.join(a, b, blend_frames=min(blend, nb), align=align)
    assert j.num_frames == na + nb
    assert same(ops.trim(j, 0, na), a)


@law
@given(seeds, lengths, lengths)
def test_trim_of_unaligned_unblended_join_gives_the_second_back(seed, na, nb):
    a, b = random_motion(seed, na), random_motion(seed + 1, nb)
    j = ops.join(a, b, align="none")
    assert same(ops.trim(j, na), b)
    # aligned, the second part is the aligned second motion
    assert same(ops.trim(ops.join(a, b), na), ops.align_to(b, a))


@law
@given(seeds, lengths, lengths, st.integers(0, 12))
def test_remove_of_insert_is_identity(seed, n, nc, at):
    m, c = random_motion(seed, n), random_motion(seed + 1, nc)
    at = min(at, n)
    out = ops.insert_frames(m, at, c)
    assert same(ops.trim(out, at, at + nc), c)
    assert same(ops.remove_frames(out, at, at + nc), m)


@law
@given(seeds, lengths)
def test_mirror_twice_is_identity(seed, n):
    m = random_motion(seed, n)
    assert same(ops.mirror(ops.mirror(m)), m)  # bit for bit in the world plane
    twice = ops.mirror(ops.mirror(m, plane="body"), plane="body")
    assert_quats_close(twice.local_rotations, m.local_rotations, atol=1e-12)
    np.testing.assert_allclose(twice.root_positions, m.root_positions, atol=1e-12)


@law
@given(seeds, lengths)
def test_resample_to_the_same_length_is_identity(seed, n):
    m = random_motion(seed, n)
    assert same(ops.resample(m, n), m)
    assert same(ops.resample(m, speed="medium"), m)
    assert same(ops.resample(m, fps=m.fps), m)


@law
@given(seeds, lengths)
def test_blend_weights_zero_and_one_give_the_endpoints(seed, n):
    a, b = random_motion(seed, n), random_motion(seed + 1, n)
    assert same(ops.blend(a, b, 0.0), a)
    assert same(ops.blend(a, b, 1.0), b)
    assert same(ops.blend(a, b, np.zeros(n)), a)
    mixed = ops.blend(a, b, 0.5, joints={"arms": 0.0, "legs": 1.0})
    arms = SK.indices(ops.GROUPS["arms"])
    legs = SK.indices(ops.GROUPS["legs"])
    assert np.array_equal(mixed.local_rotations[:, arms], a.local_rotations[:, arms])
    assert np.array_equal(mixed.local_rotations[:, legs], b.local_rotations[:, legs])
    mid = ops.blend(a, b, 0.5)
    assert_quats_close(mid.local_rotations, quat_slerp(a.local_rotations, b.local_rotations, 0.5))


@law
@given(seeds, lengths)
def test_reverse_twice_is_identity(seed, n):
    m = random_motion(seed, n)
    r = ops.reverse(m)
    assert np.array_equal(r.local_rotations[0], m.local_rotations[-1])
    assert same(ops.reverse(r), m)


@law
@given(seeds, st.integers(2, 10))
def test_ops_never_change_their_arguments(seed, n):
    a, b = random_motion(seed, n), random_motion(seed + 1, n)
    before = (a.local_rotations.copy(), a.root_positions.copy(), b.local_rotations.copy())
    ops.join(a, b, blend_frames=2)
    ops.mirror(a)
    ops.mirror_limb(a, "r_arm")
    ops.blend(a, b, 0.3)
    ops.resample(a, speed="slow")
    ops.duplicate(a, 0, n, pingpong=True)
    assert np.array_equal(a.local_rotations, before[0]) and np.array_equal(a.root_positions, before[1])
    assert np.array_equal(b.local_rotations, before[2])


# --- known answers -------------------------------------------------------------------------------


def held(pose: np.ndarray, n: int, root=(0.0, 0.0, 0.9)) -> ms.Motion:
    return MODEL.motion(np.tile(root, (n, 1)), np.tile(pose, (n, 1, 1)), 60.0)


def test_join_places_the_second_where_the_first_ends_facing_its_way():
    a = random_motion(3, 6)
    # the second motion starts somewhere else, facing somewhere else
    b = random_motion(4, 5)
    j = ops.join(a, b)
    second = j[6:]
    np.testing.assert_allclose(second.root_positions[0, :2], a.root_positions[-1, :2], atol=1e-12)
    assert second.root_positions[0, 2] == b.root_positions[0, 2]  # its own height
    h_a = ops.heading(a.global_rotations[-1, 0])
    h_j = ops.heading(second.global_rotations[0, 0])
    assert abs(np.angle(np.exp(1j * (h_j - h_a)))) < 1e-9
    # the shape of the second motion is kept: relative root path turned by the heading change
    turn = h_j - ops.heading(b.global_rotations[0, 0])
    rel_b = b.root_positions - b.root_positions[0]
    rel_j = second.root_positions - second.root_positions[0]
    c, s = np.cos(turn), np.sin(turn)
    expected = np.stack(
        (c * rel_b[:, 0] - s * rel_b[:, 1], s * rel_b[:, 0] + c * rel_b[:, 1], rel_b[:, 2]), 1
    )
    np.testing.assert_allclose(rel_j, expected, atol=1e-12)
    # non-root joints are not touched by the alignment
    assert np.array_equal(second.local_rotations[:, 1:], b.local_rotations[:, 1:])


def test_join_known_answer_for_a_quarter_turn():
    a = held(MODEL.pose({"pelvis": {"yaw": 90}}), 3, root=(1.0, 2.0, 0.9))
    b = held(MODEL.pose({}), 3, root=(5.0, 5.0, 0.8))
    j = ops.join(a, b)
    np.testing.assert_allclose(j.root_positions[3], [1.0, 2.0, 0.8], atol=1e-12)
    assert_quats_close(j.local_rotations[3, 0], quat_from_axis_angle([0, 0, 1], np.pi / 2), atol=1e-12)


def test_join_seam_is_slerp_between_held_poses():
    p = MODEL.pose({"r_upper_arm": {"flexion": 80}, "chest": {"flexion": 20}, "r_lower_arm": {"flexion": 60}})
    q = MODEL.pose({"r_upper_arm": {"abduction": 40}, "l_lower_arm": {"flexion": 90}})
    n = 4
    j = ops.join(held(p, 3), held(q, 8, root=(0.0, 0.0, 0.7)), blend_frames=n, align="none")
    for k in range(n):
        t = (k + 1) / (n + 1)
        assert_quats_close(j.local_rotations[3 + k], quat_slerp(p, q, t), atol=1e-12)
        np.testing.assert_allclose(j.root_positions[3 + k, 2], 0.9 + t * (0.7 - 0.9), atol=1e-12)
    assert np.array_equal(j.local_rotations[3 + n :], np.tile(q, (8 - n, 1, 1)))  # after the seam: b itself


def test_mirror_reflects_positions_and_swaps_sides():
    m = random_motion(11, 5)
    perm = ops.mirror_pairs(SK)
    assert SK.names[perm[SK.index("r_upper_arm")]] == "l_upper_arm"
    assert SK.names[perm[SK.index("chest")]] == "chest"
    mm = ops.mirror(m)
    np.testing.assert_allclose(mm.global_positions, m.global_positions[:, perm] * [1, -1, 1], atol=1e-12)
    q = m.local_rotations[:, SK.index("r_upper_arm")]
    assert np.array_equal(mm.local_rotations[:, SK.index("l_upper_arm")], q * [1, -1, 1, -1])


def test_mirror_in_the_body_plane_of_a_turned_shifted_body():
    m = random_motion(12, 4)
    rot = np.array(m.local_rotations)
    rot[:, 0] = quat_multiply(quat_from_axis_angle([0, 0, 1], 0.7), rot[:, 0])
    m = m.replace(local_rotations=rot, root_positions=m.root_positions + [1.0, 2.0, 0.0])
    mm = ops.mirror(m, plane="body")
    c = m.root_positions[0]
    h = ops.heading(m.global_rotations[0, 0])
    n = np.array([-np.sin(h), np.cos(h), 0.0])  # the plane's normal: the body's left
    p = m.global_positions[:, ops.mirror_pairs(SK)]
    np.testing.assert_allclose(mm.global_positions, p - 2 * ((p - c) @ n)[..., None] * n, atol=1e-12)


def test_mirror_limb_copies_the_right_arm_onto_the_left():
    m = random_motion(13, 8)
    out = ops.mirror_limb(m, "r_arm")
    for r, l in (("r_upper_arm", "l_upper_arm"), ("r_lower_arm", "l_lower_arm"), ("r_hand", "l_hand")):
        assert np.array_equal(
            out.local_rotations[:, SK.index(l)], m.local_rotations[:, SK.index(r)] * [1, -1, 1, -1]
        )
    others = [i for i, n in enumerate(SK.names) if not n.startswith("l_") or "leg" in n or "foot" in n]
    assert np.array_equal(out.local_rotations[:, others], m.local_rotations[:, others])
    # for a symmetric body (rest chest), the left hand is the mirror image of the right
    rest = m.replace(local_rotations=np.array(m.local_rotations))
    rot = np.array(rest.local_rotations)
    rot[:, :2] = [1, 0, 0, 0]
    sym = ops.mirror_limb(rest.replace(local_rotations=rot), "r_arm")
    pr, pl = sym.global_positions[:, SK.index("r_hand")], sym.global_positions[:, SK.index("l_hand")]
    np.testing.assert_allclose(pl - sym.root_positions, (pr - sym.root_positions) * [1, -1, 1], atol=1e-12)
    shifted = ops.mirror_limb(m, "r_arm", shift=3)
    li, ri = SK.index("l_upper_arm"), SK.index("r_upper_arm")
    assert np.array_equal(shifted.local_rotations[3:, li], m.local_rotations[:-3, ri] * [1, -1, 1, -1])
    assert np.array_equal(shifted.local_rotations[:3, li], m.local_rotations[:3, li])


def frames_of(m: ms.Motion) -> list[int]:
    """The source frame numbers, read back from root x (set to the frame index)."""
    return [int(round(x)) for x in m.root_positions[:, 0]]


def indexed(n: int) -> ms.Motion:
    m = random_motion(5, n)
    root = np.array(m.root_positions)
    root[:, 0] = np.arange(n)
    return m.replace(root_positions=root)


def test_duplicate_pose_chunk_and_pingpong():
    m = indexed(8)
    assert frames_of(ops.duplicate(m, 3, times=2)) == [0, 1, 2, 3, 3, 3, 4, 5, 6, 7]
    assert frames_of(ops.duplicate(m, 2, 5)) == [0, 1, 2, 3, 4, 2, 3, 4, 5, 6, 7]
    # the double tap: back from the hit (frame 4) to the pull-back (frame 2) and in again
    assert frames_of(ops.duplicate(m, 2, 5, pingpong=True)) == [0, 1, 2, 3, 4, 3, 2, 3, 4, 5, 6, 7]
    assert frames_of(ops.duplicate(m, 2, 5, times=2, pingpong=True)) == [
        0,
        1,
        2,
        3,
        4,
        3,
        2,
        3,
        4,
        3,
        2,
        3,
        4,
        5,
        6,
        7,
    ]
    assert frames_of(ops.reverse(m)) == list(range(7, -1, -1))
    assert frames_of(ops.remove_frames(m, 2, 4)) == [0, 1, 4, 5, 6, 7]
    assert frames_of(ops.trim(m, -3)) == [5, 6, 7]


def test_resample_speeds_and_exact_frames():
    m = random_motion(21, 11)
    slow = ops.resample(m, 21)  # twice the frames: every other frame is an original one
    assert np.array_equal(slow.local_rotations[::2], m.local_rotations)
    assert np.array_equal(slow.root_positions[::2], m.root_positions)
    np.testing.assert_allclose(slow.root_positions[1::2], (m.root_positions[1:] + m.root_positions[:-1]) / 2)
    assert_quats_close(slow.local_rotations[1], quat_slerp(m.local_rotations[0], m.local_rotations[1], 0.5))
    assert ops.resample(m, speed="fast").num_frames == round(10 / 1.5) + 1
    assert ops.resample(m, speed="slow").num_frames == 21
    assert ops.resample(m, speed=2).num_frames == 6
    conv = ops.resample(m, fps=120)
    assert conv.fps == 120 and conv.num_frames == 21 and conv.duration == pytest.approx(m.duration)
    assert np.array_equal(ops.resample(m, 3).local_rotations[[0, -1]], m.local_rotations[[0, -1]])


# --- errors ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda m: ops.trim(m, 5, 5), "empty"),
        (lambda m: ops.trim(m, 0, 99), "out of range"),
        (lambda m: ops.trim(m, 1.5), "whole number"),
        (lambda m: ops.remove_frames(m, 0, 10), "no frame"),
        (lambda m: ops.duplicate(m, 2, 5, times=0), "at least 1"),
        (lambda m: ops.duplicate(m, 2, 3, pingpong=True), "at least 2"),
        (lambda m: ops.resample(m, 5, speed=2), "exactly one"),
        (lambda m: ops.resample(m, speed="warp"), "fast, medium, slow"),
        (lambda m: ops.resample(m, speed=-1), "positive"),
        (lambda m: ops.mirror(m, plane="coronal"), "world, body"),
        (lambda m: ops.blend(m, m, 1.5), "[0, 1]"),
        (lambda m: ops.blend(m, m, 0.5, joints={"tail": 1}), "tail"),
        (lambda m: ops.blend(m, m[:5]), "resample"),
        (lambda m: ops.join(m, m, blend_frames=11), "blend_frames"),
        (lambda m: ops.join(m, m, align="sideways"), "position_heading"),
        (lambda m: ops.join(m, ops.resample(m, fps=30)), "frame rates differ"),
        (lambda m: ops.mirror_limb(m, "r_arm", shift=10), "out of the motion"),
        (lambda m: ops.mirror_limb(m, "chest"), "no opposite limb"),
        (lambda m: ops.trim("not a motion"), "must be a Motion"),
    ],
)
def test_bad_parameters_raise_clear_errors(call, message):
    m = random_motion(0, 10)
    with pytest.raises(ms.MotionError, match=None) as info:
        call(m)
    assert message in str(info.value)


def test_other_skeletons_cannot_be_joined():
    m = random_motion(0, 3)
    tall = ms.humanoid(height=1.9).rest_motion(3)
    with pytest.raises(SkeletonMismatch, match="offsets differ"):
        ops.join(m, tall)
    with pytest.raises(MotionValueError):
        ops.insert_frames(m, 4, m)

"""``reach`` gives, bit for bit, what it gave before its overhead was removed (issue #18).

``tests/data/reach_golden.npz`` holds the chain rotations and ``reached`` flags of five reaches on
frames 1000-1119 of CMU 01_01 mapped onto the humanoid, computed by the implementation before the
change (default limits, no limits, a foot with soft IK and a weight, a frame subset with a pole, the
hand kept local); every other joint must come back bit for bit as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms
from motionsphere.kinematics.ik import EFFECTORS
from motionsphere.kinematics.limits import JointLimits

GOLDEN = Path(__file__).parent / "data" / "reach_golden.npz"


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint8)


@pytest.fixture(scope="module")
def motion() -> ms.Motion:
    # the inputs the golden outputs were made from: the mapping alone, without the hinge calibration
    cmu = ms.load(require_shared_data("bvh-cmu", "01_01.bvh"))
    return ms.to_humanoid(cmu, calibration="none")[1000:1120]


def _cases(m: ms.Motion):
    rng = np.random.default_rng(18)
    sk = m.skeleton
    hand = m.global_positions[:, sk.index("r_hand")]
    foot = m.global_positions[:, sk.index("l_foot")]
    t_hand = hand + rng.normal(scale=0.25, size=hand.shape)
    t_foot = foot + rng.normal(scale=0.15, size=foot.shape)
    idx = np.arange(3, 120, 7)
    return {
        "default": ("r_hand", t_hand, {}),
        "no_limits": ("r_hand", t_hand, {"limits": None}),
        "foot_soft_weight": ("l_foot", t_foot, {"soft": True, "weight": 0.6}),
        "frames_pole": ("r_hand", t_hand[idx], {"frames": idx, "pole": hand[idx] + [0.0, -0.3, -0.2]}),
        "local_end": ("r_hand", t_hand, {"keep_end_orientation": False}),
    }


@pytest.mark.parametrize("case", ["default", "no_limits", "foot_soft_weight", "frames_pole", "local_end"])
def test_reach_is_bit_for_bit_what_it_was(motion, case):
    effector, targets, options = _cases(motion)[case]
    edited, reached = ms.reach(motion, effector, targets, **options)
    golden = np.load(GOLDEN)
    joints = [motion.skeleton.index(j) for j in EFFECTORS[effector]]
    np.testing.assert_array_equal(_bits(edited.local_rotations[:, joints]), _bits(golden[f"{case}/rot"]))
    np.testing.assert_array_equal(reached, golden[f"{case}/reached"])
    others = np.setdiff1d(np.arange(motion.num_joints), joints)
    np.testing.assert_array_equal(
        _bits(edited.local_rotations[:, others]), _bits(motion.local_rotations[:, others])
    )
    assert 0 < reached.mean() < 1  # the cases do include unreachable targets and limited shoulders


@pytest.mark.parametrize("case", ["r_hand_auto", "r_hand_pole", "l_foot_auto", "l_foot_pole"])
def test_reach_all_around_is_bit_for_bit_what_it_was(case):
    """Targets all around the shoulder or hip (behind, across, above; ``reach_golden_wide.npz``,
    made before the swivel search asked ``JointLimit._allows``): of their 1,567 limited rows the
    swivel search finds no valid sample on 1,044 (the ternary search and the projection run)."""
    golden = np.load(GOLDEN.with_name("reach_golden_wide.npz"))
    effector = case.rsplit("_", 1)[0]
    pole = golden[f"{case}/pole"] if f"{case}/pole" in golden.files else None
    edited, reached = ms.reach(ms.humanoid().rest_motion(500), effector, golden[f"{case}/targets"], pole=pole)
    joints = [edited.skeleton.index(j) for j in EFFECTORS[effector]]
    np.testing.assert_array_equal(_bits(edited.local_rotations[:, joints]), _bits(golden[f"{case}/rot"]))
    np.testing.assert_array_equal(reached, golden[f"{case}/reached"])


@pytest.mark.parametrize("options", [{}, {"limits": None}, {"keep_end_orientation": False},
                                     {"limits": None, "keep_end_orientation": False}])  # fmt: skip
@pytest.mark.parametrize("off_unit", [(), ("pelvis", "chest"), ("r_upper_arm", "r_lower_arm", "r_hand")])
def test_the_edited_motion_is_the_one_a_full_rebuild_gives(motion, options, off_unit):
    """Also from rotations a little off unit (|q|² = 1 + 8e-13, kept as they are by Motion): the
    new shoulder (off the trunk's) or the kept hand (off the arm's) is then further off, and the
    rebuild renormalises as replace() does."""
    if off_unit:
        rot = np.array(motion.local_rotations)
        rot[:, [motion.skeleton.index(j) for j in off_unit]] *= 1.0 + 4e-13
        motion = motion.replace(local_rotations=rot)
        np.testing.assert_array_equal(_bits(motion.local_rotations), _bits(rot))
    hand = motion.skeleton.index("r_hand")
    edited, _ = ms.reach(motion, "r_hand", motion.global_positions[:, hand] + [0.05, 0.0, 0.1], **options)
    rebuilt = motion.replace(local_rotations=np.array(edited.local_rotations))
    for name in ("local_rotations", "root_positions"):
        np.testing.assert_array_equal(_bits(getattr(edited, name)), _bits(getattr(rebuilt, name)))
    assert edited.skeleton is motion.skeleton and dict(edited.metadata) == dict(rebuilt.metadata)
    assert not edited.local_rotations.flags.writeable
    np.testing.assert_array_equal(_bits(edited.global_positions), _bits(rebuilt.global_positions))


def test_a_rebuild_with_non_unit_joints_is_validated_like_replace(motion):
    elbow = motion.skeleton.index("r_lower_arm")
    rot = np.array(motion.local_rotations)
    rot[:, elbow] *= 1.0 + 1e-6  # off unit: replace() renormalises
    rot.setflags(write=False)
    via = motion._with_joint_rotations(rot, [elbow])
    want = motion.replace(local_rotations=rot)
    np.testing.assert_array_equal(_bits(via.local_rotations), _bits(want.local_rotations))
    assert not np.array_equal(via.local_rotations, rot)


@pytest.mark.parametrize("joints", [["r_upper_arm", "r_lower_arm", "r_hand"], ["r_hand", "r_upper_arm"], []])
def test_the_rebuild_checks_the_given_joints(motion, joints):
    sk = motion.skeleton
    idx = [sk.index(j) for j in joints]
    rot = np.array(motion.local_rotations)
    rot[:, idx] *= 1.0 + 1e-6
    rot.setflags(write=False)
    via = motion._with_joint_rotations(rot, idx)
    want = motion.replace(local_rotations=rot)
    np.testing.assert_array_equal(_bits(via.local_rotations), _bits(want.local_rotations))
    assert np.array_equal(via.local_rotations, rot) == (not joints)


def test_the_violation_alone_is_the_violation_of_the_full_run(motion):
    limits = JointLimits.from_humanoid(ms.humanoid())
    q = motion.local_rotations[:, motion.skeleton.index("r_upper_arm")]
    lim = limits["r_upper_arm"]
    np.testing.assert_array_equal(_bits(lim.violation(q)), _bits(lim._run(q, True)[1]))


# --- the limb solver's arithmetic on components is motionsphere.rotations', bit for bit -------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from motionsphere.kinematics import limb, two_bone  # noqa: E402
from motionsphere.kinematics.two_bone import _dot  # noqa: E402
from motionsphere.rotations import cross, quat_apply, quat_conjugate, quat_multiply  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), scale=st.sampled_from([1e-8, 1.0, 1e6]))
def test_component_arithmetic_is_the_rotations_modules(seed, n, scale):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(2, n, 4)) * scale
    v = rng.normal(size=(n, 3)) * scale
    c = rng.normal(size=3)  # a (3,) vector: components become Python floats
    A, B, V, C = limb._cols(a), limb._cols(b), limb._cols(v), limb._cols(c)
    assert all(isinstance(x, float) for x in C)

    def same(got, want):
        assert _bits(limb._stacked(got, n)).tobytes() == _bits(want).tobytes()

    same(limb._qmul(A, B), quat_multiply(a, b))
    same(limb._qapply(A, V), quat_apply(a, v))
    same(limb._qapply(A, C), quat_apply(a, c))
    same(limb._qconj(A), quat_conjugate(a))
    same(limb._vcross(V, C), cross(v, np.broadcast_to(c, v.shape)))
    assert _bits(limb._vdot(V, V)).tobytes() == _bits(_dot(v, v)).tobytes()
    assert _bits(limb._qdot(A, B)).tobytes() == _bits(_dot(a, b)).tobytes()


def _swivelled(p_rot, g_a, u, psi):
    """The upper joint's rotations after swivels ``psi`` (m,), as ``limb._swivel`` builds them."""
    spin = np.concatenate((np.cos(0.5 * psi)[:, None], np.sin(0.5 * psi)[:, None] * u), axis=1)
    spin[:, 1:] /= np.linalg.norm(u, axis=1, keepdims=True)
    return quat_multiply(quat_conjugate(p_rot), quat_multiply(spin, g_a))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), joint=st.sampled_from(["r_upper_arm", "l_upper_arm", "r_upper_leg"]),
       anatomy=st.booleans(), u_scale=st.sampled_from([1.0, 0.3, 7.0]))  # fmt: skip
def test_the_swivel_pencil_answers_as_the_limit_does(seed, joint, anatomy, u_scale):
    """The quick chart of cos(ψ/2)·A + sin(ψ/2)·B: where it is certain, the answer of
    JointLimit._allows on the swivelled rotations themselves; on swivels all around the circle
    and within 1e-14 .. 1e-3 rad of the swivel search's boundaries."""
    rng = np.random.default_rng(seed)
    lim = JointLimits.from_humanoid(ms.humanoid(), anatomy=anatomy)[joint]
    m = 300
    p_rot, g_a = (q / np.linalg.norm(q, axis=1, keepdims=True) for q in rng.normal(size=(2, m, 4)))
    u = rng.normal(size=(m, 3))
    u *= u_scale / np.linalg.norm(u, axis=1, keepdims=True)
    psi, found = limb._swivel(p_rot, g_a, u, lim)
    near = psi + rng.choice([-1.0, 1.0], m) * 10.0 ** rng.uniform(-14, -3, m)
    chart = limb._quick_pencil(lim, limb._cols(quat_conjugate(p_rot)), limb._cols(g_a), limb._cols(u),
                               np.linalg.norm(u, axis=-1))  # fmt: skip
    assert chart is not None
    for angles in (rng.uniform(-np.pi, np.pi, m), psi, near):
        half = 0.5 * angles
        ok, certain = chart(np.cos(half), np.sin(half), slice(None))
        want = lim.violation(_swivelled(p_rot, g_a, u, angles)) <= limb._VIOLATION_TOL
        assert np.array_equal(ok[certain], want[certain])
        assert certain.mean() > 0.9
        rows = rng.permutation(m)[: m // 2]
        ok_r, certain_r = chart(np.cos(half[rows]), np.sin(half[rows]), rows)
        assert np.array_equal(ok_r, ok[rows]) and np.array_equal(certain_r, certain[rows])
    assert lim._allows(limb._stacked(limb._cols(_swivelled(p_rot, g_a, u, psi)), m)[found], 1e-12).all()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 60), opposite=st.floats(0.0, 1.0),
       zeros=st.floats(0.0, 0.5))  # fmt: skip
def test_the_carried_pole_is_the_array_forms_bit_for_bit(seed, n, opposite, zeros):
    """Rows near a half-turn lean on the body convention, the others not (the body is worked out
    for the leaning rows only); components of ±0 take their sign from the body as the sum does."""
    rng = np.random.default_rng(seed)

    def unit(a):
        return a / np.linalg.norm(a, axis=-1, keepdims=True)

    u0, u, body = (unit(rng.normal(size=(n, 3))) for _ in range(3))
    flip = rng.random(n) < opposite
    u[flip] = unit(-u0[flip] + 0.3 * rng.normal(size=(int(flip.sum()), 3)))
    w0 = rng.normal(size=(n, 3))
    w0 -= _dot(w0, u0)[:, None] * u0
    flat = rng.random(n) < zeros  # in a coordinate plane: exact zeros in the carried direction
    for a in (u0, u, w0):
        a[flat, 1] = 0.0
    body[flat] *= rng.choice([-1.0, 1.0], (int(flat.sum()), 1))
    asked = []

    def body_at(rows):
        asked.append(rows)
        return limb._cols(body[rows]) if len(rows) else (np.zeros(0),) * 3

    got = limb._carried_pole(limb._cols(u0), limb._cols(w0), limb._cols(u), body_at)
    want = two_bone._automatic_pole(u0, w0, u, body)
    assert _bits(limb._stacked(got, n)).tobytes() == _bits(want).tobytes()
    c = _dot(np.where((np.linalg.norm(u0, axis=1) > 0)[:, None], u0, u), u)
    leaning = np.flatnonzero(two_bone._automatic_pole_factors(c)[1] != 0.0)
    assert set(leaning) <= set(np.concatenate(asked + [np.zeros(0, int)]).tolist())

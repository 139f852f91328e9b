"""Joint limits: hinges, swing cones with twist, locked/free joints, Euler ranges, whole skeletons."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.errors import InvalidJointName, MotionValueError, QuaternionError, SkeletonMismatch
from motionsphere.kinematics.limits import INSIDE_TOL, POLE_MARGIN, JointLimit, JointLimits, LimitViolation
from motionsphere.rotations import (
    quat_angle,
    quat_apply,
    quat_exp,
    quat_from_euler,
    quat_multiply,
    swing_twist,
    twist_angle,
)
from motionsphere.testing import assert_quats_close

D = math.pi / 180.0


@pytest.fixture(scope="module")
def model():
    return ms.humanoid()


@pytest.fixture(scope="module")
def limits(model):
    return JointLimits.from_humanoid(model)


def random_rotations(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


# --- hypothesis strategies ------------------------------------------------------------------------

unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def quaternions(draw):
    q = np.array([draw(unit) for _ in range(4)])
    assume(np.linalg.norm(q) > 0.1)
    return q / np.linalg.norm(q)


@st.composite
def frames(draw):
    """An orthonormal frame (bone, a1, a2) from a random rotation."""
    m = ms.rotations.matrix_from_quat(draw(quaternions()))
    return m[:, 0], m[:, 1], m[:, 2] * draw(st.sampled_from([1.0, -1.0]))


half_angle = st.one_of(st.floats(0.05, math.pi), st.sampled_from([0.0, math.pi, math.pi / 2]))


@st.composite
def cones(draw):
    b, a1, a2 = draw(frames())
    half = [draw(half_angle) for _ in range(4)]
    lo = draw(st.floats(-math.pi, 0.0))
    hi = draw(st.floats(0.0, math.pi))
    sign = draw(st.sampled_from([1.0, -1.0]))
    return JointLimit.cone(b, a1, a2, half, (lo, hi), twist_axis=sign * b)


@st.composite
def hinges(draw):
    b, n, _ = draw(frames())
    lo = draw(st.floats(-math.pi, math.pi))
    hi = draw(st.floats(lo, lo + 1.9 * math.pi))
    return JointLimit.hinge(n, lo, hi, bone_axis=b)


@st.composite
def eulers(draw):
    k = draw(st.integers(1, 3))
    letters = draw(st.permutations([0, 1, 2]))[:k]
    axes = [np.eye(3)[i] * draw(st.sampled_from([1.0, -1.0])) for i in letters]
    ranges = []
    for _ in range(k):
        lo = draw(st.floats(-math.pi, math.pi / 2))
        ranges.append((lo, draw(st.floats(lo, math.pi))))
    return JointLimit.euler(axes, ranges, bone_axis=(0.0, 0.0, -1.0))


any_limit = st.one_of(cones(), hinges(), eulers(), st.just(JointLimit.locked()), st.just(JointLimit.free()))


# --- the humanoid -----------------------------------------------------------------------------------


def test_from_humanoid_kinds(limits):
    k = limits.kinds
    assert k["pelvis"] == "free"
    for n in ("r_lower_arm", "l_lower_arm", "r_lower_leg", "l_lower_leg"):
        assert k[n] == "hinge"
    for n in ("r_upper_arm", "l_upper_arm", "r_upper_leg", "l_upper_leg", "chest"):
        assert k[n] == "cone"
    for n in ("r_hand", "l_hand", "r_foot", "l_foot"):
        assert k[n] == "locked"
    assert limits.names == ms.SEGMENTS
    sh = limits["r_upper_arm"]
    np.testing.assert_allclose(sh.half_angles, np.radians([180, 60, 180, 30]))
    np.testing.assert_allclose(sh.twist_range, np.radians([-90, 70]))
    np.testing.assert_allclose(limits["chest"].twist_range, [0.0, 0.0])
    np.testing.assert_allclose(limits["r_lower_arm"].range, np.radians([0, 150]))
    assert limits[3] is limits["r_lower_arm"]
    assert "chest" in limits and len(limits) == 14
    assert "5 cone" in repr(limits) and "hinge" in repr(limits["r_lower_leg"])


def test_head_is_locked_unless_freed():
    lim = JointLimits.from_humanoid(ms.humanoid(head=True))
    assert lim.kinds["head"] == "locked"


def test_unknown_joint_name(limits):
    with pytest.raises(InvalidJointName, match="r_lower_arm"):
        limits["elbow"]


def _in_ellipse_values(spec, lim, n, rng, radius=None):
    """DoF values with the swing at ``radius`` (default: uniform inside) of the per-quadrant ellipse."""
    a = lim.half_angles
    r = np.sqrt(rng.uniform(0, 1, n)) * 0.999 if radius is None else np.full(n, radius)
    t = rng.uniform(0, 2 * np.pi, n)
    t1, t2 = r * np.cos(t), r * np.sin(t)
    cols = [np.where(t1 >= 0, t1 * a[0], t1 * a[1]), np.where(t2 >= 0, t2 * a[2], t2 * a[3])]
    if len(spec.dof) == 3:
        cols.append(rng.uniform(*spec.limits[2], n))
    vals = np.stack(cols, -1)
    return vals[np.hypot(vals[:, 0], vals[:, 1]) < math.pi - 1e-3]


@pytest.mark.parametrize("name", ["r_upper_arm", "l_upper_arm", "r_upper_leg", "l_upper_leg", "chest"])
def test_cone_chart_is_the_jointspec_parametrisation(model, limits, name):
    """Rotations from in-cone DoF values are inside and come back unchanged; just outside is not."""
    spec, lim = model.joint(name), limits[name]
    vals = _in_ellipse_values(spec, lim, 3000, np.random.default_rng(1))
    q = spec.rotation(vals)
    assert lim.violation(q).max() == 0.0
    np.testing.assert_array_equal(lim.project(q), q)
    # just past the ellipse: violated, and projected back onto the boundary
    q_out = spec.rotation(_in_ellipse_values(spec, lim, 3000, np.random.default_rng(2), radius=1.01))
    assert (lim.violation(q_out) > 0).all()
    assert lim.violation(lim.project(q_out)).max() == 0.0


def test_in_range_pose_has_no_violations(model, limits):
    pose = model.pose(
        {
            "chest": {"flexion": 30, "lateral_bend": -10},
            "r_upper_arm": {"flexion": 90, "abduction": 20, "rotation": 40},
            "l_upper_arm": {"flexion": -40, "rotation": -80},
            "r_lower_arm": {"flexion": 150},
            "l_lower_arm": {"flexion": 0},
            "r_upper_leg": {"flexion": 100, "rotation": 30},
            "l_upper_leg": {"abduction": 40},
            "r_lower_leg": {"flexion": 135},
            "pelvis": {"yaw": 170, "pitch": 80},
        }
    )
    assert limits.violations(pose[None]).max() == 0.0
    assert limits.violating(pose[None]) == []
    assert_quats_close(limits.project(pose), pose, atol=1e-15)


@pytest.mark.parametrize(
    "name,dof,value,limit",
    [
        ("r_lower_arm", "flexion", 170, 150),
        ("l_lower_arm", "flexion", -10, 0),
        ("r_lower_leg", "flexion", 150, 135),
        ("r_upper_arm", "flexion", -75, -60),
        ("l_upper_arm", "abduction", -50, -30),
        ("r_upper_arm", "rotation", 85, 70),
        ("l_upper_leg", "rotation", -60, -45),
        ("r_upper_leg", "abduction", 60, 45),
        ("chest", "lateral_bend", 50, 35),
        ("chest", "flexion", -40, -25),
    ],
)
def test_out_of_range_pose_violation_angle(model, limits, name, dof, value, limit):
    pose = model.pose({name: {dof: value}})
    v = limits.violations(pose)
    j = model.skeleton.index(name)
    assert v[j] == pytest.approx(abs(value - limit) * D, abs=1e-9)
    assert np.delete(v, j).max() == 0.0
    # the projection is the pose at the limit
    assert_quats_close(limits.project(pose), model.pose({name: {dof: limit}}), atol=1e-12)


def test_locked_joint_violation(model, limits):
    pose = np.tile([1.0, 0, 0, 0], (14, 1))
    pose[model.skeleton.index("r_hand")] = quat_exp([0.0, 0.3, 0.0])
    v = limits.violations(pose)
    assert v[model.skeleton.index("r_hand")] == pytest.approx(0.3, abs=1e-15)
    assert_quats_close(limits.project(pose), np.tile([1.0, 0, 0, 0], (14, 1)), atol=0.0)


# --- properties of every kind ---------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(lim=any_limit, q=quaternions())
def test_project_is_idempotent_and_inside(lim, q):
    p = lim.project(q)
    assert np.dot(p, q) >= -1e-15  # same hemisphere
    assert_quats_close(lim.project(p), p, atol=1e-12)
    assert lim.violation(p) == 0.0
    v = lim.violation(q)
    if v == 0.0:
        np.testing.assert_array_equal(p, q)
    else:
        assert v == pytest.approx(float(quat_angle(q, p)), abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(lim=any_limit)
def test_batches_equal_single_calls(lim):
    q = random_rotations(64, seed=3).reshape(4, 16, 4)
    p = lim.project(q)
    v = lim.violation(q)
    assert p.shape == (4, 16, 4) and v.shape == (4, 16)
    for i in (0, 7, 40, 63):
        a, b = divmod(i, 16)
        np.testing.assert_allclose(p[a, b], lim.project(q[a, b]), atol=1e-15)
        assert v[a, b] == pytest.approx(float(lim.violation(q[a, b])), abs=1e-15)


@pytest.mark.parametrize("kind", ["cone", "hinge", "euler"])
def test_random_rotations_idempotent_in_bulk(limits, kind):
    lim = {
        "cone": limits["l_upper_arm"],
        "hinge": limits["r_lower_leg"],
        "euler": JointLimit.euler(np.eye(3)[[2, 0, 1]], np.radians([[-170, 160], [-80, 20], [-60, 100]])),
    }[kind]
    q = random_rotations(50_000, seed=4)
    p = lim.project(q)
    assert quat_angle(lim.project(p), p).max() <= 1e-12
    assert lim.violation(p).max() == 0.0
    np.testing.assert_allclose(lim.violation(q), quat_angle(q, p), atol=1e-12)


def _swing_angle(q, b):
    s, _ = swing_twist(q, b)
    return quat_angle(s)


@settings(max_examples=200, deadline=None)
@given(lim=st.one_of(cones(), hinges()), q=quaternions(), dq=quaternions())
def test_continuity_away_from_singular_poses(lim, q, dq):
    step = 1e-7
    q2 = quat_multiply(q, quat_exp(step * dq[1:] / max(np.linalg.norm(dq[1:]), 1e-3)))
    if lim.kind == "cone":
        b = lim.bone_axis
        alpha = float(_swing_angle(q, b))
        # the swing-twist singularity, and where the other chart point of a rotation may win
        assume(alpha < math.pi - lim.half_angles.max() / 2 - 1e-3 and alpha < math.pi - 0.1)
        phi = float(twist_angle(swing_twist(q, b)[1], lim.twist_sign * b))
        lo, hi = lim.twist_range
        tie = lo - (2 * math.pi - (hi - lo)) / 2  # the twist equidistant from both bounds
        assume(abs(math.remainder(phi - tie, 2 * math.pi)) > 1e-3)
    else:
        n = lim.axis
        w, p = abs(q[0]), abs(float(q[1:] @ n))
        assume(math.hypot(w, p) > 0.1)  # the half-turns with no nearest rotation about the axis
        phi = 2 * math.atan2(float(q[1:] @ n) * np.sign(q[0] or 1), abs(q[0]))
        lo, hi = lim.range
        tie = lo - (2 * math.pi - (hi - lo)) / 2
        assume(abs(math.remainder(phi - tie, 2 * math.pi)) > 1e-3)
    moved = float(quat_angle(lim.project(q), lim.project(q2)))
    assert moved <= 50 * step


# --- hinges ---------------------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(lim=hinges(), q=quaternions())
def test_hinge_never_bends_sideways_or_backwards(lim, q):
    p = lim.project(q)
    p = p * np.sign(p[0] or 1.0)
    n = lim.axis
    # a rotation about the hinge axis only (up to the inside tolerance)
    assert 2 * np.linalg.norm(np.cross(p[1:], n)) <= INSIDE_TOL + 1e-15
    angle = 2 * math.atan2(float(p[1:] @ n), p[0])
    lo, hi = lim.range
    rel = math.remainder(angle - lo, 2 * math.pi) % (2 * math.pi)  # angle measured from lo
    assert rel <= hi - lo + INSIDE_TOL or rel >= 2 * math.pi - INSIDE_TOL


def test_hinge_removes_sideways_bend_and_twist(limits):
    elbow = limits["r_lower_arm"]
    q = quat_multiply(quat_exp([0.0, -1.0, 0.0]), quat_exp([0.2, 0.0, 0.3]))  # flex 1 rad + junk
    p = elbow.project(q)
    np.testing.assert_allclose(p[[1, 3]], 0.0, atol=1e-16)  # about (0, -1, 0) only
    # the nearest rotation about the axis is normalize(w, (v·n) n)
    n = elbow.axis
    ref = np.concatenate(([q[0]], (q[1:] @ n) * n))
    assert_quats_close(p, ref / np.linalg.norm(ref), atol=1e-15)


def test_hinge_wraps_to_the_nearer_bound():
    knee = JointLimit.hinge((0, 1, 0), 0.0, 135 * D)
    # -170° is 190°: 55° past 135°, 170° before 0°
    q = quat_exp([0.0, -170 * D, 0.0])
    assert_quats_close(knee.project(q), quat_exp([0.0, 135 * D, 0.0]), atol=1e-15)
    assert knee.violation(q) == pytest.approx(55 * D, abs=1e-12)
    q = quat_exp([0.0, -60 * D, 0.0])  # 60° before 0°, 165° past 135°
    assert_quats_close(knee.project(q), [1.0, 0, 0, 0], atol=1e-15)


# --- cones ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "half",
    [(1.0, 0.5, 0.8, 0.3), (math.pi, 60 * D, math.pi, 30 * D), (0.3, 0.3, 0.3, 0.3), (2.5, 0.2, 1.0, 0.0)],
)
def test_cone_boundary_is_exact(half):
    b, a1, a2 = np.array([0.0, 0, -1]), np.array([0.0, -1, 0]), np.array([-1.0, 0, 0])
    cone = JointLimit.cone(b, a1, a2, half, (-0.5, 0.5))
    for h, axis in zip(half, (a1, -a1, a2, -a2), strict=True):
        q = quat_exp(h * axis)
        assert cone.violation(q) == 0.0, (h, axis)
        over = quat_exp((h + 1e-6) * axis)
        expect = 1e-6 + (POLE_MARGIN if h > math.pi - POLE_MARGIN else 0.0)
        assert cone.violation(over) == pytest.approx(expect, abs=1e-12), (h, axis)
    # twist bounds too
    for t in (-0.5, 0.5):
        assert cone.violation(quat_exp(t * b)) == 0.0
        assert cone.violation(quat_exp((t + math.copysign(1e-6, t)) * b)) == pytest.approx(1e-6, abs=1e-12)


def test_asymmetric_shoulder_quadrants(model, limits):
    sh, spec = limits["r_upper_arm"], model.joint("r_upper_arm")

    def q(flex, abd, rot=0.0):
        return spec.rotation(np.radians([flex, abd, rot]))

    assert sh.violation(q(170, 0)) == 0.0 and sh.violation(q(0, 170)) == 0.0  # up to 180 each way
    assert sh.violation(q(-70, 0)) == pytest.approx(10 * D, abs=1e-12)  # extension 60
    assert sh.violation(q(0, -40)) == pytest.approx(10 * D, abs=1e-12)  # adduction 30
    assert sh.violation(q(100, 100)) == 0.0  # (+,+): a disc of radius 180°
    assert sh.violation(q(-40, -20)) == 0.0  # (-,-): (40/60)² + (20/30)² < 1
    assert sh.violation(q(-50, -25)) > 0.0  # (50/60)² + (25/30)² > 1
    assert sh.violation(q(150, -15)) == 0.0  # (+,-): (150/180)² + (15/30)² < 1
    assert sh.violation(q(150, -20)) > 0.0  # (150/180)² + (20/30)² > 1
    np.testing.assert_allclose(spec.values(sh.project(q(-90, 0, 30))), np.radians([-60, 0, 30]), atol=1e-12)


def test_cone_projection_is_the_closest_point_in_the_chart(model, limits):
    """Compare with a dense sampling of the per-quadrant ellipse."""
    sh, spec = limits["r_upper_leg"], model.joint("r_upper_leg")
    a = sh.half_angles
    t = np.linspace(0, 2 * np.pi, 400_001)
    c, s = np.cos(t), np.sin(t)
    boundary = np.stack((np.where(c >= 0, a[0], a[1]) * c, np.where(s >= 0, a[2], a[3]) * s), -1)
    rng = np.random.default_rng(7)
    for _ in range(30):
        p = rng.uniform(-2.5, 2.5, 2)
        if np.hypot(*p) > math.pi - 0.9:
            continue
        got = spec.values(sh.project(spec.rotation([p[0], p[1], 0.0])))[:2]
        if sh.violation(spec.rotation([p[0], p[1], 0.0])) == 0:
            np.testing.assert_allclose(got, p, atol=1e-12)
            continue
        best = np.min(np.hypot(*(boundary - p).T))
        assert np.hypot(*(got - p)) == pytest.approx(best, abs=1e-9)


def test_cone_with_zero_half_angles():
    cone = JointLimit.cone((0, 0, 1), (1, 0, 0), (0, 1, 0), (1.0, 0.0, 0.5, 0.0))
    q = quat_exp([-0.4, 0.3, 0.0])  # negative a1 (locked side), positive a2
    p = cone.project(q)
    assert_quats_close(p, quat_exp([0.0, 0.3, 0.0]), atol=1e-15)
    q = quat_exp([-0.4, -0.3, 0.0])  # the (-,-) quadrant is a single point: the rest pose
    assert_quats_close(cone.project(q), [1.0, 0, 0, 0], atol=1e-15)
    assert cone.violation(quat_exp([0.7, 0.0, 0.0])) == 0.0


def test_swing_past_180_comes_back_over_the_top(model, limits):
    sh, spec = limits["r_upper_arm"], model.joint("r_upper_arm")
    q = spec.rotation(np.radians([190.0, 0, 0]))  # = 170° of extension, the long way round
    assert sh.violation(q) == pytest.approx(10 * D + POLE_MARGIN, abs=1e-9)
    p = sh.project(q)
    assert quat_angle(p, spec.rotation([math.pi, 0, 0])) == pytest.approx(POLE_MARGIN, abs=1e-12)
    hip = limits["r_upper_leg"]  # 120° flexion, 30° extension: 190° is nearer 120° (70°) than -30° (140°)
    q = model.joint("r_upper_leg").rotation(np.radians([190.0, 0, 0]))
    assert hip.violation(q) == pytest.approx(70 * D, abs=1e-9)
    q = model.joint("r_upper_leg").rotation(np.radians([-100.0, 0, 0]))  # 70° past -30°, 140° past 120°
    assert hip.violation(q) == pytest.approx(70 * D, abs=1e-9)
    np.testing.assert_allclose(model.joint("r_upper_leg").values(hip.project(q)), [-30 * D, 0, 0], atol=1e-12)


def test_twist_wraps_to_the_nearer_bound(model, limits):
    sh, spec = limits["l_upper_arm"], model.joint("l_upper_arm")  # twist [-90, 70]
    for rot, expect in ((160, 70), (-170, -90), (100, 70), (-120, -90)):
        p = sh.project(spec.rotation(np.radians([30.0, 20.0, rot])))
        np.testing.assert_allclose(spec.values(p), np.radians([30.0, 20.0, expect]), atol=1e-12)


# --- directions (the Motion-Sphere KCA) -------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(cone=cones(), q=quaternions(), twist=st.floats(0.0, 1.0))
def test_contains_direction_agrees_with_the_swing_violation(cone, q, twist):
    b = cone.bone_axis
    swing, _ = swing_twist(q, b)
    lo, hi = cone.twist_range
    rot = quat_multiply(swing, quat_exp((lo + twist * (hi - lo)) * cone.twist_sign * b))  # twist in range
    alpha = float(quat_angle(swing))
    assume(alpha < math.pi - 1e-6)
    v = float(cone.violation(rot))
    assume(v == 0.0 or v > 1e-7)  # not on the boundary itself
    assert bool(cone.contains_direction(quat_apply(rot, b))) == (v == 0.0)


def test_contains_direction_kinds(limits):
    rng = np.random.default_rng(2)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    assert limits["pelvis"].contains_direction(d).all()
    hand = limits["r_hand"]
    assert hand.contains_direction([0.0, 0.0, -1.0]) and not hand.contains_direction(d).any()
    assert hand.contains_direction([0.0, math.sin(0.01), -math.cos(0.01)], tol=0.011)
    # the elbow: the flexion meridian from the rest direction (0, 0, -1) to 150° forward
    elbow = limits["r_lower_arm"]
    rest = np.array([0.0, 0.0, -1.0])
    arc = quat_apply(quat_exp(np.radians(np.linspace(0, 150, 31))[:, None] * elbow.axis), rest)
    assert elbow.contains_direction(arc).all()
    assert not elbow.contains_direction(quat_apply(quat_exp(np.radians([0.0, -160.0, 0.0])), rest))
    side = quat_apply(quat_exp(np.radians([3.0, 0, 0])), arc[10])  # 3° out of the flexion plane
    assert not elbow.contains_direction(side) and elbow.contains_direction(side, tol=4 * D)
    # reversed bone: the shoulder reaches it (180°), the hip does not
    assert limits["r_upper_arm"].contains_direction([0.0, 0.0, 1.0])
    assert not limits["r_upper_leg"].contains_direction([0.0, 0.0, 1.0])
    out = limits["r_upper_arm"].contains_direction(d.reshape(40, 50, 3))
    assert out.shape == (40, 50) and out.dtype == bool


def test_contains_direction_needs_a_bone_axis():
    with pytest.raises(MotionValueError, match="bone_axis"):
        JointLimit.hinge((0, 1, 0), 0, 1).contains_direction([0, 0, 1])
    with pytest.raises(MotionValueError, match="shape"):
        JointLimit.free().contains_direction([0, 1])


def test_euler_contains_direction_by_sampling():
    lim = JointLimit.euler(np.eye(3)[[0, 1]], np.radians([[-30, 30], [0, 90]]), bone_axis=(0, 0, -1))
    inside = quat_apply(quat_from_euler(np.radians([[20, 60, 0], [-25, 10, 0]]), "XYZ"), [0, 0, -1.0])
    assert lim.contains_direction(inside).all()
    outside = quat_apply(quat_from_euler(np.radians([[50, 60, 0], [0, -40, 0]]), "XYZ"), [0, 0, -1.0])
    assert not lim.contains_direction(outside).any()


# --- a whole skeleton --------------------------------------------------------------------------------


def test_project_over_frames_equals_per_joint(limits):
    q = random_rotations(60 * 14, seed=5).reshape(60, 14, 4)
    p = limits.project(q)
    v = limits.violations(q)
    assert p.shape == q.shape and v.shape == (60, 14)
    for j, name in enumerate(limits.names):
        np.testing.assert_array_equal(p[:, j], limits[name].project(q[:, j]))
        np.testing.assert_array_equal(v[:, j], limits[name].violation(q[:, j]))
    np.testing.assert_array_equal(p[:, 0], q[:, 0])  # the free pelvis is untouched
    assert limits.project(q[0]).shape == (14, 4)


def test_violating_report(model, limits):
    rot = np.tile([1.0, 0, 0, 0], (10, 14, 1))
    elbow = model.skeleton.index("r_lower_arm")
    flex = np.radians([100, 150, 155, 170, 160, 140, 100, 90, 80, 70])
    rot[:, elbow] = model.joint("r_lower_arm").rotation(flex[:, None])
    motion = model.motion(np.tile(model.rest_root_position, (10, 1)), rot, fps=30)
    report = limits.violating(motion)
    assert len(report) == 1
    joint, frames, worst = report[0]
    assert isinstance(report[0], LimitViolation)
    assert joint == "r_lower_arm" and frames.tolist() == [2, 3, 4]
    assert worst == pytest.approx(20 * D, abs=1e-9)
    assert str(report[0]) == "r_lower_arm: 3 frames, 2–4, up to 20° outside its limits"
    assert limits.violating(motion, tol=25 * D) == []
    np.testing.assert_allclose(limits.violations(motion)[:, elbow], np.maximum(flex - 150 * D, 0), atol=1e-12)


def test_motion_on_another_skeleton_is_refused(limits):
    sk = ms.Skeleton(("a", "b"), np.array([-1, 0]), np.zeros((2, 3)))
    m = ms.Motion(sk, 30, np.zeros((1, 3)), np.tile([1.0, 0, 0, 0], (1, 2, 1)))
    with pytest.raises(SkeletonMismatch):
        limits.violations(m)


def test_with_limit(limits):
    stiff = limits.with_limit("r_lower_arm", JointLimit.locked())
    assert stiff["r_lower_arm"].kind == "locked" and limits["r_lower_arm"].kind == "hinge"


# --- Euler limits (ASF) --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def asf():
    """An ASF-like leg: root, femur (rx ry rz), tibia (rx), foot (rx rz, written -x)."""
    sk = ms.Skeleton(
        ("root", "rfemur", "rtibia", "rfoot"),
        np.array([-1, 0, 1, 2]),
        np.array([[0, 0, 1.0], [0, -0.1, 0], [0, 0, -0.45], [0, 0, -0.42]]),
        np.array([3]),
        np.array([[0.12, 0, -0.05]]),
    )
    ranges = {
        "rfemur": (np.eye(3), np.radians([[-160, 20], [-70, 70], [-60, 70]])),
        "rtibia": ([[1, 0, 0]], np.radians([[-10, 170]])),
        "rfoot": ([[-1, 0, 0], [0, 0, 1]], np.radians([[-45, 90], [-70, 20]])),
    }
    return sk, JointLimits.from_euler_ranges(sk, ranges)


def test_from_euler_ranges(asf):
    sk, lim = asf
    assert lim.kinds == {"root": "free", "rfemur": "euler", "rtibia": "euler", "rfoot": "euler"}
    np.testing.assert_allclose(lim["rfemur"].bone_axis, [0, 0, -1])
    np.testing.assert_allclose(lim["rfoot"].bone_axis, np.array([0.12, 0, -0.05]) / 0.13)
    assert "euler" in repr(lim["rfoot"]) and "-x" in repr(lim["rfoot"])


def test_euler_in_and_out_of_range(asf):
    _, lim = asf
    femur = lim["rfemur"]
    q = quat_from_euler(np.radians([-100, 30, 50]), "XYZ")
    assert femur.violation(q) == 0.0
    assert femur.violation(quat_from_euler(np.radians([-170, 30, 50]), "XYZ")) == pytest.approx(
        10 * D, abs=1e-9
    )
    assert femur.violation(quat_from_euler(np.radians([-100, 30, 80]), "XYZ")) == pytest.approx(
        10 * D, abs=1e-9
    )
    p = femur.project(quat_from_euler(np.radians([-100, 80, 50]), "XYZ"))
    assert_quats_close(p, quat_from_euler(np.radians([-100, 70, 50]), "XYZ"), atol=1e-12)
    # a negative axis: rfoot's first angle is about -x, so +45° about x is -45° on the axis
    foot = lim["rfoot"]
    assert foot.violation(quat_exp([45 * D, 0, 0])) == 0.0
    assert foot.violation(quat_exp([50 * D, 0, 0])) == pytest.approx(5 * D, abs=1e-9)
    assert foot.violation(quat_exp([0, 0.1, 0])) == pytest.approx(0.1, abs=1e-9)  # y is locked
    # one axis: the exact hinge
    tibia = lim["rtibia"]
    hinge = JointLimit.hinge((1, 0, 0), -10 * D, 170 * D)
    q = random_rotations(200, seed=8)
    np.testing.assert_array_equal(tibia.project(q), hinge.project(q))


def test_euler_uses_the_other_triple_when_it_fits():
    lim = JointLimit.euler(np.eye(3), np.radians([[-10, 10], [-170, 170], [-10, 10]]))
    q = quat_exp([0.0, 120 * D, 0.0])  # scipy says (180, 60, 180); (0, 120, 0) is in range
    assert lim.violation(q) == 0.0


@pytest.mark.parametrize("order", ["xyz", "zxy", "yxz", "zyx"])
@pytest.mark.parametrize("middle", [(0.0, 90.0), (-90.0, 90.0), (-90.0, -20.0)])
def test_euler_at_gimbal_lock_is_idempotent(order, middle):
    axes = np.eye(3)[["xyz".index(c) for c in order]]
    lim = JointLimit.euler(axes, np.radians([[-40, 60], middle, [-170, 30]]))
    q = np.concatenate(
        ([[0.0, 1, 0, 0], [0.0, 0, 1, 0], [0.5, 0.5, 0.5, 0.5]], random_rotations(20_000, seed=9))
    )
    p = lim.project(q)
    assert quat_angle(lim.project(p), p).max() <= 1e-12
    assert lim.violation(p).max() == 0.0


def test_from_euler_ranges_errors(asf):
    sk, _ = asf
    with pytest.raises(InvalidJointName):
        JointLimits.from_euler_ranges(sk, {"rhumerus": (np.eye(3), np.zeros((3, 2)))})
    with pytest.raises(MotionValueError, match="'rfemur'.*not aligned"):
        JointLimits.from_euler_ranges(sk, {"rfemur": ([[1, 1, 0]], [[0, 1]])})
    with pytest.raises(MotionValueError, match="shape"):
        JointLimits.from_euler_ranges(sk, {"rfemur": (np.eye(3), [[0, 1]])})
    with pytest.raises(MotionValueError, match="distinct"):
        JointLimit.euler([[1, 0, 0], [-1, 0, 0]], [[0, 1], [0, 1]])


# --- bad input -------------------------------------------------------------------------------------------


def test_bad_quaternions(limits):
    elbow = limits["r_lower_arm"]
    with pytest.raises(QuaternionError, match="shape"):
        elbow.project([1.0, 0, 0])
    with pytest.raises(QuaternionError, match="not finite"):
        elbow.violation([[1.0, 0, 0, 0], [np.nan, 0, 0, 1]])
    with pytest.raises(QuaternionError, match="zero norm"):
        limits["r_upper_arm"].project([0.0, 0, 0, 0])
    with pytest.raises(MotionValueError, match=r"\(\.\.\., 14, 4\)"):
        limits.project(np.tile([1.0, 0, 0, 0], (5, 13, 1)))
    with pytest.raises(QuaternionError):
        limits.violations(np.full((2, 14, 4), np.nan))


def test_bad_parameters():
    with pytest.raises(MotionValueError, match="lo > hi"):
        JointLimit.hinge((0, 1, 0), 1.0, 0.5)
    with pytest.raises(MotionValueError, match="NaN"):
        JointLimit.hinge((0, 1, 0), np.nan, 0.5)
    with pytest.raises(MotionValueError, match="non-zero"):
        JointLimit.hinge((0, 0, 0), 0, 1)
    with pytest.raises(MotionValueError, match="not perpendicular to the bone"):
        JointLimit.cone((0, 0, 1), (0, 1, 0.1), (1, 0, 0), (1, 1, 1, 1))
    with pytest.raises(MotionValueError, match="a1 .* and a2 .* are not perpendicular"):
        JointLimit.cone((0, 0, 1), (0, 1, 0), (1, 1, 0), (1, 1, 1, 1))
    with pytest.raises(MotionValueError, match=r"\[0, π\]"):
        JointLimit.cone((0, 0, 1), (0, 1, 0), (1, 0, 0), (1, 1, 4, 1))
    with pytest.raises(MotionValueError, match="half_angles"):
        JointLimit.cone((0, 0, 1), (0, 1, 0), (1, 0, 0), (1, 1, 1))
    with pytest.raises(MotionValueError, match="twist_range has lo > hi"):
        JointLimit.cone((0, 0, 1), (0, 1, 0), (1, 0, 0), (1, 1, 1, 1), (0.5, -0.5))
    with pytest.raises(MotionValueError, match="twist_axis"):
        JointLimit.cone((0, 0, 1), (0, 1, 0), (1, 0, 0), (1, 1, 1, 1), twist_axis=(0, 1, 0))
    with pytest.raises(MotionValueError, match="unknown joint-limit kind"):
        JointLimit("ball")
    with pytest.raises(MotionValueError, match="2 joint names but 1 limits"):
        JointLimits(("a", "b"), (JointLimit.free(),))


def test_unrepresentable_humanoid_dof(tmp_path):
    from importlib import resources

    text = resources.files("motionsphere.data").joinpath("humanoid.toml").read_text("utf-8")
    bad = text.replace("limits.flexion = [-25, 80]", "limits.flexion = [10, 80]")
    path = tmp_path / "h.toml"
    path.write_text(bad, "utf-8")
    with pytest.raises(MotionValueError, match="'chest'.*contain 0"):
        JointLimits.from_humanoid(ms.humanoid(config=path))

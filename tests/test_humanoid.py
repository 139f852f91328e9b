"""The humanoid model: segments, DoF, proportions, config file, DoF <-> rotation maps."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.humanoid import SEGMENTS
from motionsphere.rotations import quat_apply
from motionsphere.testing import assert_quats_close


def test_segments_and_dof():
    h = ms.humanoid()
    assert h.segment_names == SEGMENTS
    assert len(SEGMENTS) == 14
    assert h.num_dof == 18
    dof = {n: len(h.joint(n).dof) for n in SEGMENTS}
    assert dof["chest"] == 2
    assert dof["r_upper_arm"] == dof["l_upper_arm"] == 3
    assert dof["r_lower_arm"] == dof["l_lower_arm"] == 1
    assert dof["r_upper_leg"] == dof["l_upper_leg"] == 3
    assert dof["r_lower_leg"] == dof["l_lower_leg"] == 1
    assert all(dof[n] == 0 for n in ("r_hand", "l_hand", "r_foot", "l_foot"))
    assert h.joint("pelvis").kind == "free"
    assert h.joint("r_lower_leg").kind == "hinge"
    assert h.joint("chest").kind == "swing"
    assert h.joint("r_upper_arm").kind == "ball"


def test_optional_head_keeps_indices():
    h = ms.humanoid(head=True)
    assert h.segment_names[:14] == SEGMENTS and h.segment_names[14] == "head"
    assert h.num_dof == 18


@pytest.mark.parametrize("variant", ["male", "female", "skeletal"])
@pytest.mark.parametrize("height", [1.5, 1.75, 1.95])
def test_rest_pose_is_exactly_the_height_and_stands_on_the_ground(variant, height):
    h = ms.humanoid(variant, height, head=True)
    m = h.rest_motion()
    tips = m.end_site_positions[0]
    assert tips[:, 2].max() == pytest.approx(height, abs=1e-12)  # head top
    feet = [h.skeleton.index("r_foot"), h.skeleton.index("l_foot")]
    for j in feet:
        c = h.capsules[j]
        low = m.global_positions[0, j, 2] + min(c.start[2], c.end[2]) - c.radius
        assert low == pytest.approx(0.0, abs=1e-12)


def test_rest_pose_faces_plus_x_with_arms_down():
    h = ms.humanoid()
    p = h.skeleton.rest_positions()
    ix = h.skeleton.index
    # left is +Y, right is -Y
    assert p[ix("l_upper_arm"), 1] > 0 > p[ix("r_upper_arm"), 1]
    assert p[ix("l_upper_leg"), 1] > 0 > p[ix("r_upper_leg"), 1]
    # arms hang: elbow below shoulder, wrist below elbow, same x and y
    for side in "rl":
        s, e, w = p[ix(f"{side}_upper_arm")], p[ix(f"{side}_lower_arm")], p[ix(f"{side}_hand")]
        assert s[2] > e[2] > w[2]
        np.testing.assert_allclose(s[:2], w[:2])
    # toes point forward (+X)
    toe = h.skeleton.rest_end_site_positions()[list(h.skeleton.end_site_parents).index(ix("r_foot"))]
    assert toe[0] > 0.1


def test_proportions_follow_de_leva():
    """Thigh : shank : upper arm : forearm ratios are de Leva's (1996) male values."""
    h = ms.humanoid("male", 1.741)
    L = h.skeleton.bone_lengths
    ix = h.skeleton.index
    thigh, shank = L[ix("r_lower_leg")], L[ix("r_foot")]
    upper, fore = L[ix("r_lower_arm")], L[ix("r_hand")]
    assert thigh / shank == pytest.approx(422.2 / 434.0)
    assert upper / fore == pytest.approx(281.7 / 268.9)
    # the female thigh is shorter relative to the shank
    f = ms.humanoid("female", 1.741)
    Lf = f.skeleton.bone_lengths
    assert Lf[ix("r_lower_leg")] / Lf[ix("r_foot")] < thigh / shank


def test_signs_of_named_motions():
    """Positive DoF values are the named anatomical motions."""
    h = ms.humanoid()
    ix = h.skeleton.index
    tips = list(h.skeleton.end_site_parents)

    def m(dofs):
        return h.motion(h.rest_root_position[None], h.pose(dofs)[None], 60)

    def hand(mo, side="r"):
        return mo.end_site_positions[0, tips.index(ix(f"{side}_hand"))]

    rest_hand = hand(m({}))
    assert hand(m({"r_lower_arm": {"flexion": 90}}))[0] > rest_hand[0] + 0.2  # elbow flexion: forward
    assert hand(m({"r_upper_arm": {"flexion": 90}}))[0] > 0.5  # shoulder flexion: forward
    assert hand(m({"r_upper_arm": {"abduction": 90}}))[1] < -0.6  # right abduction: out to the right
    assert hand(m({"l_upper_arm": {"abduction": 90}}), "l")[1] > 0.6
    knee = m({"r_lower_leg": {"flexion": 90}}).global_positions[0, ix("r_foot")]
    assert knee[0] < -0.3  # knee flexion: shank backward
    chest = m({"chest": {"flexion": 30}}).global_positions[0, ix("r_upper_arm")]
    assert chest[0] > 0.1  # bend forward
    bend = m({"chest": {"lateral_bend": 30}}).global_positions[0, ix("l_upper_arm")]
    assert bend[1] < h.skeleton.rest_positions()[ix("l_upper_arm"), 1] - 0.1  # to the right
    yaw = m({"pelvis": {"yaw": 90}}).global_positions[0, ix("l_upper_leg")]
    assert yaw[0] < -0.05  # yaw +90: the left hip turns backward (facing +Y)
    # internal rotation of the right arm turns the front of the arm toward the body (+Y)
    q = h.pose({"r_upper_arm": {"rotation": 90}})[ix("r_upper_arm")]
    np.testing.assert_allclose(quat_apply(q, [1.0, 0, 0]), [0, 1, 0], atol=1e-12)


angles = st.floats(-1.2, 1.2, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(angles, min_size=3, max_size=3),
    st.sampled_from(["r_upper_arm", "l_upper_leg", "chest", "r_lower_leg"]),
)
def test_dof_values_round_trip(values, name):
    spec = ms.humanoid().joint(name)
    v = np.array(values[: len(spec.dof)])
    np.testing.assert_allclose(spec.values(spec.rotation(v)), v, atol=1e-9)
    assert_quats_close(spec.rotation(spec.values(spec.rotation(v))), spec.rotation(v), atol=1e-9)


def test_dof_values_are_vectorised():
    spec = ms.humanoid().joint("r_upper_arm")
    v = np.random.default_rng(1).uniform(-1, 1, (7, 5, 3))
    q = spec.rotation(v)
    assert q.shape == (7, 5, 4)
    np.testing.assert_allclose(spec.values(q), v, atol=1e-9)


def test_pose_rejects_unknown_dof_and_segment():
    h = ms.humanoid()
    with pytest.raises(ms.InvalidJointName, match="flexion"):
        h.pose({"r_lower_arm": {"abduction": 10}})
    with pytest.raises(ms.InvalidJointName, match="r_upper_arm"):
        h.pose({"r_elbow": {"flexion": 10}})


@pytest.mark.parametrize(
    "kwargs, match",
    [({"variant": "giant"}, "variant"), ({"height": -1}, "height"), ({"height": float("nan")}, "height"),
     ({"height": "tall"}, "height")],
)  # fmt: skip
def test_bad_parameters(kwargs, match):
    with pytest.raises(ms.MotionValueError, match=match):
        ms.humanoid(**kwargs)


def test_user_config_copy_and_change(tmp_path: Path):
    from importlib import resources

    text = resources.files("motionsphere.data").joinpath("humanoid.toml").read_text()
    changed = text.replace("limits.flexion = [0, 150]", "limits.flexion = [0, 120]", 1)
    cfg = tmp_path / "mine.toml"
    cfg.write_text(changed)
    h = ms.humanoid(config=cfg)
    assert np.degrees(h.joint("r_lower_arm").limits[0, 1]) == pytest.approx(120)
    broken = tmp_path / "broken.toml"
    broken.write_text(text.replace("[joints.chest]", "[joints.chest"))
    with pytest.raises(ms.FormatError) as e:
        ms.humanoid(config=broken)
    assert e.value.line is not None and "broken.toml" in str(e.value)
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("limits.flexion = [0, 135]", "limits.flexion = [135, 0]", 1))
    with pytest.raises(ms.FormatError, match="min > max"):
        ms.humanoid(config=bad)


def test_capsules_follow_the_bones():
    h = ms.humanoid()
    ix = h.skeleton.index
    c = h.capsule("r_upper_arm")
    np.testing.assert_allclose(c.end, h.skeleton.offsets[ix("r_lower_arm")])
    assert all(c.radius > 0 for c in h.capsules)
    thin = ms.humanoid("skeletal")
    assert all(
        a.radius < b.radius for a, b in zip(thin.capsules, h.capsules, strict=True) if a.segment != "head"
    )

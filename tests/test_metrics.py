"""Position-quality metrics (KINEMATICS.md §5) with known answers, and on real files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms
from motionsphere.errors import MotionValueError
from motionsphere.evaluate import metrics
from motionsphere.skeleton import Skeleton

H = ms.humanoid()


def translated(offsets: np.ndarray, fps: float = 60.0) -> ms.Motion:
    """The rest pose moved by root offsets (F, 3) [m]."""
    n = len(offsets)
    rot = np.tile(np.array([1.0, 0, 0, 0]), (n, H.skeleton.num_joints, 1))
    return H.motion(H.rest_root_position + offsets, rot, fps)


def test_runs_of():
    mask = np.array([0, 1, 1, 0, 1, 0, 1, 1, 1], dtype=bool)
    kept, runs = metrics.runs_of(mask, 2)
    assert runs == [(1, 3), (6, 9)]
    assert kept.tolist() == [False, True, True, False, False, False, True, True, True]
    assert metrics.runs_of(mask)[1] == [(1, 3), (4, 5), (6, 9)]
    assert metrics.runs_of(np.zeros(4, dtype=bool))[1] == []


def test_capsules_at_rest():
    m = translated(np.zeros((2, 3)))
    ends, radii, segs = metrics.capsule_endpoints(m)
    assert ends.shape == (2, 14, 2, 3) and radii.shape == (14,) and segs == H.skeleton.names
    bottoms = metrics.capsule_bottoms(m)
    np.testing.assert_allclose(bottoms, ends[..., 2] - radii[None, :, None], atol=1e-15)
    low, k = metrics.lowest_points(m)
    np.testing.assert_allclose(low, 0.0, atol=1e-12)  # the feet rest on the ground
    assert H.skeleton.names[k[0]] in ("r_foot", "l_foot")


def test_ground_penetration_known_depth():
    m = translated(np.array([[0, 0, 0.0]] * 5 + [[0, 0, -0.03]] * 5))
    g = metrics.ground_penetration(m)
    assert g["max_depth_m"] == pytest.approx(0.03, abs=1e-12)
    assert g["mean_depth_m"] == pytest.approx(0.015, abs=1e-12)
    assert g["fraction_frames"] == 0.5 and g["frames"] == 5 and (g["first"], g["last"]) == (5, 9)
    assert g["worst_segment"] in ("r_foot", "l_foot")
    rest = metrics.ground_penetration(translated(np.zeros((3, 3))))
    assert rest["max_depth_m"] == 0.0 and rest["fraction_frames"] == 0.0 and rest["first"] is None
    assert metrics.ground_penetration(m, ground=-0.05)["max_depth_m"] == 0.0


def test_floating_needs_a_long_enough_run():
    up = np.zeros((60, 3))
    up[10:40, 2] = 0.10  # 0.5 s at 60 Hz, 10 cm up
    up[50:55, 2] = 0.10  # a short hop, 5 frames < 15
    f = metrics.floating(translated(up))
    assert f["min_frames"] == 15 and f["runs"] == [[10, 40]] and f["frames"] == 30
    assert f["max_height_m"] == pytest.approx(0.10, abs=1e-12)
    assert f["fraction_frames"] == pytest.approx(0.5)
    low = up.copy()
    low[:, 2] = np.minimum(low[:, 2], 0.04)  # under the 5 cm threshold
    assert metrics.floating(translated(low))["runs"] == []
    assert metrics.floating(translated(up), min_duration=0.05)["runs"] == [[10, 40], [50, 55]]


@pytest.mark.parametrize("fps", [30.0, 60.0, 120.0])
def test_foot_skating_speed_is_in_metres_per_second(fps):
    n = 40
    t = np.arange(n) / fps
    for speed, ratio in ((1.0, 1.0), (0.3, 0.0)):
        off = np.zeros((n, 3))
        off[:, 0] = speed * t  # the whole body slides forward, feet on the ground
        s = metrics.foot_skating(translated(off, fps))
        assert s["mean_contact_speed_mps"] == pytest.approx(speed, rel=1e-9)
        assert s["skate_ratio"] == ratio
        assert s["weighted_skate_mps"] == pytest.approx(speed, rel=1e-9)  # h = 0: full weight
        assert s["contact_steps"] == 4 * (n - 1)  # two feet, heel and toe
        assert s["feet"]["r_foot"]["mean_contact_speed_mps"] == pytest.approx(speed, rel=1e-9)
    still = metrics.foot_skating(translated(np.zeros((n, 3)), fps))
    assert still["mean_contact_speed_mps"] == 0.0 and still["skate_ratio"] == 0.0


def test_foot_skating_ignores_feet_in_the_air():
    n = 20
    off = np.zeros((n, 3))
    off[:, 0] = np.arange(n) / 60.0  # 1 m/s
    off[:, 2] = 0.2  # 20 cm up: no contact
    s = metrics.foot_skating(translated(off))
    assert s["contact_steps"] == 0 and s["skate_ratio"] == 0.0 and s["weighted_skate_mps"] == 0.0


def test_bone_lengths_and_jerk():
    n, fps = 30, 50.0
    t = np.arange(n) / fps
    off = np.zeros((n, 3))
    off[:, 1] = 2.0 * t**3  # y = 2 t³: d³y/dt³ = 12 m/s³ for every joint
    m = translated(off, fps)
    j = metrics.jerk(m)
    assert j["mean_mps3"] == pytest.approx(12.0, rel=1e-6) and j["max_mps3"] == pytest.approx(12.0, rel=1e-6)
    assert metrics.jerk(m[:3]) == {"mean_mps3": 0.0, "max_mps3": 0.0, "frames": 3}
    b = metrics.bone_length_variation(m)
    assert b["max_relative_std"] < 1e-12 and b["bones"] == 13
    # a stretching bone: lengths 1 and 3 alternate, std/mean = 1/2
    sk = Skeleton(("root", "tip"), np.array([-1, 0]), np.array([[0, 0, 0.0], [0, 0, 1.0]]))
    tr = np.zeros((4, 2, 3))
    tr[:, 1, 2] = [1.0, 3.0, 1.0, 3.0]
    stretch = ms.Motion(sk, 10.0, np.zeros((4, 3)), np.tile([1.0, 0, 0, 0], (4, 2, 1)), joint_translations=tr)
    b2 = metrics.bone_length_variation(stretch)
    assert b2["max_relative_std"] == pytest.approx(0.5) and b2["bone"] == "tip"


def test_bad_parameters_and_skeletons():
    m = translated(np.zeros((3, 3)))
    with pytest.raises(MotionValueError):
        metrics.floating(m, height=-1)
    with pytest.raises(MotionValueError):
        metrics.foot_skating(m, contact_height=0.0)
    with pytest.raises(MotionValueError):
        metrics.foot_skating(m, speed_threshold="fast")
    sk = Skeleton(("root", "a"), np.array([-1, 0]), np.array([[0, 0, 1.0], [0, 0, -0.3]]))
    other = ms.Motion(sk, 30.0, np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 2, 1)))
    with pytest.raises(MotionValueError, match="to_humanoid"):
        metrics.ground_penetration(other)
    assert metrics.jerk(other)["frames"] == 2  # jerk and bone lengths take any skeleton


def test_metrics_on_real_files():
    for folder, name in (("right-foot", "RF_UM01.txt"), ("chest", "CH_UM02.txt")):
        m = ms.to_humanoid(ms.load(require_shared_data("openia-unit-motions", folder, name)))
        out = {
            "ground": metrics.ground_penetration(m),
            "floating": metrics.floating(m),
            "skating": metrics.foot_skating(m),
            "bones": metrics.bone_length_variation(m),
            "jerk": metrics.jerk(m),
        }
        json.dumps(out, allow_nan=False)
        assert out["bones"]["max_relative_std"] < 1e-9  # an FK rig keeps its bone lengths
        assert 0.0 <= out["ground"]["fraction_frames"] <= 1.0
        assert out["jerk"]["mean_mps3"] > 0.0 and np.isfinite(out["jerk"]["max_mps3"])
        assert out["skating"]["contact_steps"] > 0  # OpenIA has no root translation: feet stay down
    bvh = ms.to_humanoid(ms.load(require_shared_data("bvh-cmu", "131_01.bvh")))
    s = metrics.foot_skating(bvh)
    assert s["contact_steps"] > 0 and s["mean_contact_speed_mps"] < 2.0  # a walk, mostly planted feet
    assert metrics.floating(bvh)["min_frames"] == 30  # 0.25 s at 120 Hz


def _random_motion(n: int, seed: int) -> ms.Motion:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, H.skeleton.num_joints, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q[: n // 3] = [1.0, 0.0, 0.0, 0.0]  # the rest pose: ties between the feet, ends at equal heights
    root = H.rest_root_position + rng.normal(scale=0.3, size=(n, 3))
    return H.motion(root, q, 60.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_lowest_points_and_step_speeds_are_the_whole_array_formulas_bit_for_bit(seed):
    """lowest_points (the lower end by np.minimum, in blocks of frames) and foot_skating's speeds
    (sqrt of dx² + dy²) give the bits of the reductions they replaced: a min over the ends' axis,
    the first capsule on a tie, and np.linalg.norm over (dx, dy)."""
    from motionsphere.kinematics import surface

    m = _random_motion(2 * surface._ROWS + 17, seed)  # several blocks, the last one short
    bottoms = metrics.capsule_bottoms(m)
    low = bottoms.min(axis=-1)
    k = np.argmin(low, axis=1)
    got_low, got_k = metrics.lowest_points(m)
    assert got_low.tobytes() == low[np.arange(low.shape[0]), k].tobytes()
    assert got_k.tolist() == k.tolist() and got_k.dtype == np.intp
    pts, radii, _ = metrics.capsule_endpoints(m, H, metrics.FEET)
    pts[..., 2] -= radii[None, :, None]
    v = np.linalg.norm(np.diff(pts[..., :2], axis=0), axis=-1) * m.fps
    h = pts[..., 2]
    contact = (h[:-1] <= 0.05) & (h[1:] <= 0.05)
    s = metrics.foot_skating(m)
    assert s["contact_steps"] == int(contact.sum()) > 100
    assert s["mean_contact_speed_mps"] == float(v[contact].mean())
    assert s["skate_ratio"] == float((v[contact] > 0.5).mean())

"""The Skeleton and Motion values: validation, immutability, look-ups, slicing, and forward kinematics.

FK is checked against an independent reference (a plain Python loop over frames and joints using
scipy's ``Rotation``) and against a synthetic two-bone arm whose positions are known by hand.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionsphere.motion as motion_module
from motionsphere import (
    InvalidJointName,
    Motion,
    MotionError,
    MotionValueError,
    QuaternionError,
    Skeleton,
    SkeletonError,
)
from motionsphere.rotations import quat_from_axis_angle, quat_identity
from motionsphere.testing import assert_quats_close

# --- builders -----------------------------------------------------------------------------------

NAMES = ("hips", "spine", "head", "arm", "hand")
#: hips → spine → {head, arm → hand}: a chain that branches at the spine.
PARENTS = [-1, 0, 1, 1, 3]


def branching_skeleton(seed: int = 0) -> Skeleton:
    rng = np.random.default_rng(seed)
    return Skeleton(
        NAMES,
        PARENTS,
        rng.normal(scale=0.3, size=(5, 3)),
        end_site_parents=[2, 4, 4],
        end_site_offsets=rng.normal(scale=0.1, size=(3, 3)),
    )


def random_quats(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    q = rng.standard_normal((*shape, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def random_motion(seed: int = 0, frames: int = 7, *, translations: bool = False) -> Motion:
    rng = np.random.default_rng(seed)
    sk = branching_skeleton(seed)
    tr = rng.normal(scale=0.3, size=(frames, sk.num_joints, 3)) if translations else None
    return Motion(
        sk,
        30.0,
        rng.normal(size=(frames, 3)),
        random_quats(rng, (frames, sk.num_joints)),
        joint_translations=tr,
        metadata={"source": "test"},
    )


def identity_motion(sk: Skeleton, frames: int = 3) -> Motion:
    return Motion(sk, 30.0, np.tile(sk.offsets[0], (frames, 1)), quat_identity((frames, sk.num_joints)))


def reference_fk(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Plain loops over frames and joints with scipy: global rotations (wxyz) and positions."""
    sk = motion.skeleton
    n_f, n_j = motion.num_frames, sk.num_joints
    rot = np.empty((n_f, n_j, 4))
    pos = np.empty((n_f, n_j, 3))
    for f in range(n_f):
        g: list[Rotation] = []
        for j in range(n_j):
            local = Rotation.from_quat(np.array(motion.local_rotations[f, j]), scalar_first=True)
            if j == 0:
                t = motion.root_positions[f]
            elif motion.joint_translations is not None:
                t = motion.joint_translations[f, j]
            else:
                t = sk.offsets[j]
            p = int(sk.parents[j])
            if p < 0:
                g.append(local)
                pos[f, j] = t
            else:
                g.append(g[p] * local)
                pos[f, j] = pos[f, p] + g[p].apply(np.array(t))
            rot[f, j] = g[j].as_quat(scalar_first=True)
    return rot, pos


def arrays_of(m: Motion) -> dict[str, np.ndarray]:
    return {
        "root_positions": m.root_positions,
        "local_rotations": m.local_rotations,
        "global_positions": m.global_positions,
        "global_rotations": m.global_rotations,
        "local_translations": m.local_translations,
        "end_site_positions": m.end_site_positions,
    }


# --- Skeleton: validation -----------------------------------------------------------------------


def _skeleton(**changes):
    kw = {"names": ("a", "b", "c"), "parents": [-1, 0, 1], "offsets": np.ones((3, 3))}
    kw.update(changes)
    return Skeleton(**kw)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"names": ("a", "b", "a")}, r"'a' appears more than once"),
        ({"names": ("a", "", "c")}, r"joint 1 has an empty or non-text name: ''"),
        ({"names": ("a", "b", "  ")}, r"joint 2 has an empty"),
        ({"names": ("a", None, "c")}, r"joint 1 .*non-text name: None"),
        ({"names": ("a", 3, "c")}, r"joint 1 .*non-text"),
        ({"names": (), "parents": [], "offsets": np.zeros((0, 3))}, r"at least one joint"),
        ({"parents": [-1, 2, 0]}, r"joint 'b' \(index 1\) has parent 2: parents must come before"),
        ({"parents": [-1, 1, 1]}, r"joint 'b' \(index 1\) has parent 1"),
        ({"parents": [-1, 0, -2]}, r"joint 'c' \(index 2\) has parent -2"),
        ({"parents": [0, -1, 1]}, r"first joint 'a' must be a root \(parent -1\)"),
        ({"parents": [1, -1, 1]}, r"first joint 'a' must be a root"),
        ({"parents": [-1, 0]}, r"parents must be 3 integers, got shape \(2,\)"),
        ({"parents": [[-1, 0, 1]]}, r"got shape \(1, 3\)"),
        ({"parents": [-1.0, 0.0, 1.0]}, r"parents must be 3 integers"),
        ({"offsets": np.ones((3, 2))}, r"offsets must have shape \(3, 3\), got \(3, 2\)"),
        ({"offsets": np.ones((2, 3))}, r"offsets must have shape \(3, 3\), got \(2, 3\)"),
        ({"offsets": np.ones(9)}, r"got \(9,\)"),
        ({"offsets": [[0, 0, 0], [0, 0, 0], [0, np.nan, 0]]}, r"offset of joint 'c' is not finite"),
        ({"offsets": [[0, 0, 0], [np.inf, 0, 0], [0, 0, 0]]}, r"offset of joint 'b' is not finite"),
        ({"end_site_parents": [3], "end_site_offsets": [[0, 0, 1]]}, r"end_site_parents"),
        ({"end_site_parents": [-1], "end_site_offsets": [[0, 0, 1]]}, r"end_site_parents"),
        ({"end_site_parents": [1.0], "end_site_offsets": [[0, 0, 1]]}, r"end_site_parents"),
        (
            {"end_site_parents": [1, 2], "end_site_offsets": [[0, 0, 1]]},
            r"2 end sites but 1 end-site offsets",
        ),
        ({"end_site_parents": [2], "end_site_offsets": [[0, 0, np.nan]]}, r"end-site offsets must be finite"),
    ],
)
def test_skeleton_rejects(changes, match):
    with pytest.raises(SkeletonError, match=match) as e:
        _skeleton(**changes)
    assert isinstance(e.value, MotionError) and isinstance(e.value, ValueError)


def test_skeleton_rejects_end_site_offsets_of_wrong_shape():
    with pytest.raises(SkeletonError, match=r"\(2, 2\)"):
        _skeleton(end_site_parents=[1, 2], end_site_offsets=np.zeros((2, 2)))


def test_skeleton_end_site_error_names_the_bad_index():
    with pytest.raises(SkeletonError, match=r"3") as e:
        _skeleton(end_site_parents=[0, 3], end_site_offsets=np.zeros((2, 3)))
    assert "0" in str(e.value) and "2" in str(e.value)  # the valid range 0..2


def test_skeleton_accepts_several_roots():
    sk = Skeleton(
        ("a", "b", "prop", "prop_tip"), [-1, 0, -1, 2], [[1, 0, 0], [0, 1, 0], [5, 5, 5], [0, 0, 1]]
    )
    np.testing.assert_array_equal(sk.roots, [0, 2])
    np.testing.assert_allclose(sk.rest_positions(), [[1, 0, 0], [1, 1, 0], [5, 5, 5], [5, 5, 6]])
    assert sk.parent_of("prop") is None and sk.parent_of("prop_tip") == "prop"
    np.testing.assert_array_equal(sk.descendants("a"), [1])
    np.testing.assert_array_equal(sk.bone_lengths, [0.0, 1.0, 0.0, 1.0])


def test_skeleton_arrays_are_read_only_copies():
    offsets = np.arange(9.0).reshape(3, 3)
    parents = np.array([-1, 0, 1])
    sk = Skeleton(["a", "b", "c"], parents, offsets, [2], [[0.0, 0.0, 1.0]])
    assert sk.names == ("a", "b", "c") and isinstance(sk.names, tuple)
    offsets[1] = 100.0
    parents[2] = 0
    np.testing.assert_array_equal(sk.offsets[1], [3.0, 4.0, 5.0])
    np.testing.assert_array_equal(sk.parents, [-1, 0, 1])
    assert sk.parents.dtype == np.int64 and sk.offsets.dtype == np.float64
    for arr in (sk.offsets, sk.parents, sk.end_site_parents, sk.end_site_offsets):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        sk.names = ("x", "y", "z")


def test_skeleton_defaults_have_no_end_sites():
    sk = _skeleton()
    assert sk.end_site_parents.shape == (0,) and sk.end_site_offsets.shape == (0, 3)
    assert sk.rest_end_site_positions().shape == (0, 3)
    assert identity_motion(sk).end_site_positions.shape == (3, 0, 3)


# --- Skeleton: look-ups -------------------------------------------------------------------------


def test_skeleton_index_and_errors_list_valid_names():
    sk = branching_skeleton()
    assert [sk.index(n) for n in NAMES] == list(range(5))
    assert sk.index(3) == 3 and sk.index(-1) == 4 and sk.index(np.int64(2)) == 2
    np.testing.assert_array_equal(sk.indices(["hand", "hips", 2]), [4, 0, 2])
    for bad in ("Hips", "nope", 5, -6):
        with pytest.raises(InvalidJointName) as e:
            sk.index(bad)
        message = str(e.value)
        assert repr(str(bad)) in message
        assert "valid names: hips, spine, head, arm, hand" in message
        assert e.value.valid == NAMES
        assert isinstance(e.value, KeyError) and isinstance(e.value, MotionError)
    with pytest.raises(InvalidJointName, match="'foot'"):
        sk.indices(["hips", "foot"])
    assert "head" in sk and "foot" not in sk


def test_skeleton_hierarchy_queries():
    sk = branching_skeleton()
    assert sk.num_joints == 5
    assert sk.children("hips") == ("spine",)
    assert sk.children("spine") == ("head", "arm")
    assert sk.children("hand") == ()
    assert sk.parent_of("hips") is None and sk.parent_of("hand") == "arm"
    np.testing.assert_array_equal(sk.descendants("spine"), [2, 3, 4])
    np.testing.assert_array_equal(sk.descendants("spine", include_self=True), [1, 2, 3, 4])
    np.testing.assert_array_equal(sk.descendants("hips"), [1, 2, 3, 4])
    np.testing.assert_array_equal(sk.descendants("head"), [])
    np.testing.assert_array_equal(sk.descendants(3), [4])
    np.testing.assert_array_equal(sk.roots, [0])


def test_skeleton_rest_positions_and_bone_lengths():
    sk = branching_skeleton()
    o = sk.offsets
    expected = np.array(
        [o[0], o[0] + o[1], o[0] + o[1] + o[2], o[0] + o[1] + o[3], o[0] + o[1] + o[3] + o[4]]
    )
    np.testing.assert_allclose(sk.rest_positions(), expected, atol=1e-15)
    np.testing.assert_allclose(sk.bone_lengths, [0.0, *np.linalg.norm(o[1:], axis=1)], atol=1e-15)
    np.testing.assert_allclose(
        sk.rest_end_site_positions(), expected[[2, 4, 4]] + sk.end_site_offsets, atol=1e-15
    )


def test_skeleton_value_semantics():
    a, b = branching_skeleton(0), branching_skeleton(0)
    assert a == b and hash(a) == hash(b) and a is not b
    c = branching_skeleton(1)
    assert a != c and a.same_hierarchy(c)
    assert not a.same_hierarchy(_skeleton())
    assert a != "not a skeleton"
    assert "5 joints" in repr(a) and "hips" in repr(a)


# --- Motion: validation -------------------------------------------------------------------------


def _motion(**changes) -> Motion:
    m = random_motion()
    kw = {
        "skeleton": m.skeleton,
        "fps": 30.0,
        "root_positions": np.array(m.root_positions),
        "local_rotations": np.array(m.local_rotations),
    }
    kw.update(changes)
    return Motion(**kw)


def _rot_with(value, frame: int = 3, joint: int = 2) -> np.ndarray:
    rot = np.array(random_motion().local_rotations)
    rot[frame, joint] = value
    return rot


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"local_rotations": np.zeros((7, 4))}, MotionValueError, r"\(frames, 5, 4\), got \(7, 4\)"),
        ({"local_rotations": np.zeros((7, 6, 4))}, MotionValueError, r"got \(7, 6, 4\)"),
        ({"local_rotations": np.zeros((7, 5, 3))}, MotionValueError, r"got \(7, 5, 3\)"),
        ({"local_rotations": np.zeros((1, 7, 5, 4))}, MotionValueError, r"got \(1, 7, 5, 4\)"),
        (
            {"local_rotations": np.zeros((0, 5, 4)), "root_positions": np.zeros((0, 3))},
            MotionValueError,
            "at least one frame",
        ),
        ({"root_positions": np.zeros((7, 2))}, MotionValueError, r"\(7, 3\), got \(7, 2\)"),
        ({"root_positions": np.zeros((6, 3))}, MotionValueError, r"\(7, 3\), got \(6, 3\)"),
        ({"root_positions": np.zeros(3)}, MotionValueError, r"got \(3,\)"),
        ({"fps": 0}, MotionValueError, r"fps must be a positive number \[Hz\], got 0"),
        ({"fps": -24.0}, MotionValueError, "got -24.0"),
        ({"fps": float("nan")}, MotionValueError, "got nan"),
        ({"fps": float("inf")}, MotionValueError, "got inf"),
        ({"fps": "fast"}, MotionValueError, "fps must be a number, got 'fast'"),
        ({"fps": None}, MotionValueError, "fps must be a number, got None"),
        ({"skeleton": "hips"}, MotionValueError, "skeleton must be a Skeleton, got str"),
        ({"local_rotations": _rot_with(np.nan)}, QuaternionError, r"\[frame 3, joint 'head'\] is not finite"),
        ({"local_rotations": _rot_with(np.inf, 6, 0)}, QuaternionError, r"\[frame 6, joint 'hips'\]"),
        ({"local_rotations": _rot_with(0.0, 0, 4)}, QuaternionError, r"\[frame 0, joint 'hand'\] has zero"),
        (
            {"local_rotations": _rot_with([1.01, 0, 0, 0])},
            QuaternionError,
            r"\[frame 3, joint 'head'\] has norm 1.01, not 1 \(tolerance 0.001\)",
        ),
        ({"local_rotations": _rot_with([0.998, 0, 0, 0])}, QuaternionError, r"norm 0.998"),
        ({"root_positions": np.full((7, 3), np.nan)}, MotionValueError, r"root_positions\[0\] is not finite"),
        (
            {"root_positions": np.where(np.arange(7)[:, None] == 4, np.inf, np.zeros((7, 3)))},
            MotionValueError,
            r"root_positions\[4\] is not finite",
        ),
        ({"joint_translations": np.zeros((7, 5, 2))}, MotionValueError, r"\(7, 5, 3\), got \(7, 5, 2\)"),
        (
            {"joint_translations": np.where(np.arange(5)[:, None] == 3, np.nan, np.zeros((7, 5, 3)))},
            MotionValueError,
            r"joint_translations\[frame 0, 'arm'\] is not finite",
        ),
    ],
)
def test_motion_rejects(changes, error, match):
    with pytest.raises(error, match=match) as e:
        _motion(**changes)
    assert isinstance(e.value, MotionError) and isinstance(e.value, ValueError)


def test_motion_rejects_bad_read_only_rotations():
    """Read-only arrays may skip revalidation only when they are already unit quaternions."""
    for value in (np.nan, 0.0, [2.0, 0.0, 0.0, 0.0]):
        rot = _rot_with(value, 1, 1)
        rot.setflags(write=False)
        with pytest.raises(QuaternionError, match=r"\[frame 1, joint 'spine'\]"):
            _motion(local_rotations=rot)


def test_motion_renormalises_within_tolerance_and_accepts_lists():
    rot = _rot_with([1.0005, 0.0, 0.0, 0.0])
    m = _motion(local_rotations=rot)
    np.testing.assert_allclose(np.linalg.norm(m.local_rotations, axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(m.local_rotations[3, 2], [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    m2 = _motion(local_rotations=rot.tolist(), root_positions=m.root_positions.tolist(), fps=24)
    assert m2.fps == 24.0 and isinstance(m2.fps, float)
    np.testing.assert_array_equal(m2.local_rotations, m.local_rotations)


# --- Motion: immutability -----------------------------------------------------------------------


def test_motion_arrays_are_read_only():
    m = random_motion(translations=True)
    for name, arr in {**arrays_of(m), "joint_translations": m.joint_translations}.items():
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0
        assert not arr.flags.writeable, name
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.fps = 60.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.local_rotations = m.local_rotations


def test_motion_does_not_alias_the_callers_arrays():
    rng = np.random.default_rng(3)
    sk = branching_skeleton()
    root = rng.normal(size=(7, 3))
    rot = random_quats(rng, (7, 5))
    tr = rng.normal(size=(7, 5, 3))
    m = Motion(sk, 30.0, root, rot, joint_translations=tr)
    saved = {k: np.array(v) for k, v in arrays_of(m).items()}
    root[:] = 9.0
    rot[:] = [0.0, 1.0, 0.0, 0.0]
    tr[:] = 9.0
    for k, v in arrays_of(m).items():
        np.testing.assert_array_equal(v, saved[k], err_msg=k)
    np.testing.assert_array_equal(m.joint_translations[:, 1:], m.local_translations[:, 1:])
    assert not np.shares_memory(m.joint_translations, tr)


def test_motion_does_not_alias_a_read_only_view_of_a_writable_array():
    m = random_motion()
    root = np.array(m.root_positions)
    view = root.view()
    view.setflags(write=False)
    m2 = m.replace(root_positions=view)
    root[:] = 9.0
    np.testing.assert_array_equal(m2.root_positions, m.root_positions)


def test_motion_metadata_is_read_only_and_copied():
    meta = {"format": "bvh", "warnings": ["channel order guessed"]}
    m = _motion(metadata=meta)
    with pytest.raises(TypeError):
        m.metadata["format"] = "fbx"
    meta["format"] = "fbx"
    assert m.metadata["format"] == "bvh"
    assert m.warnings == ("channel order guessed",)
    assert _motion().metadata == {} and _motion().warnings == ()


def test_motion_metadata_proxy_is_not_linked_to_the_callers_dict():
    meta = {"format": "bvh"}
    m = _motion(metadata=MappingProxyType(meta))
    meta["format"] = "fbx"
    assert m.metadata["format"] == "bvh"


# --- Motion: forward kinematics -----------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("translations", [False, True], ids=["offsets", "joint_translations"])
def test_fk_matches_an_independent_reference(seed, translations):
    m = random_motion(seed, frames=7, translations=translations)
    ref_rot, ref_pos = reference_fk(m)
    assert m.global_positions.shape == (7, 5, 3) and m.global_rotations.shape == (7, 5, 4)
    np.testing.assert_allclose(m.global_positions, ref_pos, atol=1e-12)
    assert_quats_close(m.global_rotations, ref_rot, atol=1e-12)
    # end sites: the parent joint's global frame applied to the end-site offset
    sk = m.skeleton
    expected = np.empty((7, len(sk.end_site_parents), 3))
    for f in range(7):
        for e, (p, off) in enumerate(zip(sk.end_site_parents, sk.end_site_offsets, strict=True)):
            r = Rotation.from_quat(ref_rot[f, p], scalar_first=True)
            expected[f, e] = ref_pos[f, p] + r.apply(np.array(off))
    np.testing.assert_allclose(m.end_site_positions, expected, atol=1e-12)


def test_fk_of_a_two_bone_arm_is_known():
    """Shoulder at the origin, upper arm 0.3 m and forearm 0.25 m along +x, hand tip 0.1 m further."""
    sk = Skeleton(
        ("shoulder", "elbow", "wrist"),
        [-1, 0, 1],
        [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.25, 0.0, 0.0]],
        end_site_parents=[2],
        end_site_offsets=[[0.1, 0.0, 0.0]],
    )
    x, y, z = np.eye(3)
    one = quat_identity()
    rz90 = quat_from_axis_angle(z, np.pi / 2)
    rx90 = quat_from_axis_angle(x, np.pi / 2)
    ry_90 = quat_from_axis_angle(y, -np.pi / 2)  # takes +x to +z
    rot = np.array(
        [
            [one, one, one],  # rest: along +x
            [rz90, one, one],  # whole arm swung to +y
            [rz90, rz90, one],  # elbow bent 90° more: forearm along -x
            [rx90, ry_90, one],  # forearm along +z of the upper arm, which rx90 turns to -y
        ]
    )
    root = np.array([[0.0, 0, 0], [0, 0, 0], [0, 0, 0], [1.0, 2.0, 3.0]])
    m = Motion(sk, 10.0, root, rot)
    expected = np.array(
        [
            [[0, 0, 0], [0.3, 0, 0], [0.55, 0, 0]],
            [[0, 0, 0], [0, 0.3, 0], [0, 0.55, 0]],
            [[0, 0, 0], [0, 0.3, 0], [-0.25, 0.3, 0]],
            [[1, 2, 3], [1.3, 2, 3], [1.3, 1.75, 3]],
        ]
    )
    np.testing.assert_allclose(m.global_positions, expected, atol=1e-15)
    np.testing.assert_allclose(
        m.end_site_positions[:, 0], [[0.65, 0, 0], [0, 0.65, 0], [-0.35, 0.3, 0], [1.3, 1.65, 3]], atol=1e-15
    )
    rz180 = quat_from_axis_angle(z, np.pi)
    assert_quats_close(m.global_rotations[2], np.stack([rz90, rz180, rz180]), atol=1e-15)
    np.testing.assert_allclose(
        Rotation.from_quat(np.array(m.global_rotations[3, 2]), scalar_first=True).as_matrix(),
        [[0, 0, -1], [-1, 0, 0], [0, 1, 0]],  # columns: the wrist's x, y, z axes in the world
        atol=1e-15,
    )


def test_fk_of_the_rest_pose_is_the_skeleton_rest_pose():
    sk = branching_skeleton()
    m = identity_motion(sk)
    np.testing.assert_allclose(
        m.global_positions, np.broadcast_to(sk.rest_positions(), (3, 5, 3)), atol=1e-15
    )
    np.testing.assert_allclose(
        m.end_site_positions, np.broadcast_to(sk.rest_end_site_positions(), (3, 3, 3)), atol=1e-15
    )
    np.testing.assert_array_equal(m.global_rotations, quat_identity((3, 5)))


def test_fk_with_several_roots():
    """A second root (a prop) sits at its own offset and does not follow root_positions."""
    sk = Skeleton(("a", "b", "prop", "tip"), [-1, 0, -1, 2], [[0, 0, 0], [1, 0, 0], [5, 0, 0], [0, 1, 0]])
    rng = np.random.default_rng(7)
    rot = random_quats(rng, (4, 4))
    m = Motion(sk, 30.0, rng.normal(size=(4, 3)), rot)
    ref_rot, ref_pos = reference_fk(m)
    np.testing.assert_allclose(m.global_positions, ref_pos, atol=1e-12)
    assert_quats_close(m.global_rotations, ref_rot, atol=1e-12)
    np.testing.assert_array_equal(m.global_positions[:, 2], np.tile([5.0, 0, 0], (4, 1)))
    np.testing.assert_array_equal(m.global_rotations[:, 2], m.local_rotations[:, 2])


# FK takes a depth of the hierarchy at a time on short motions, and one joint at a time, in chunks of
# frames, on long ones (motionsphere.forward): the same numbers every way.


def _forest(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two roots, the first with a branching chain: parents, offsets, and 300 frames of rotations and
    translations."""
    rng = np.random.default_rng(seed)
    parents = np.array([-1, 0, 1, 1, 3, -1, 5, 5, 4])
    rot = random_quats(rng, (300, parents.size))
    offsets = rng.normal(scale=0.3, size=(parents.size, 3))
    return parents, offsets, rot, rng.normal(size=(300, parents.size, 3))


@pytest.mark.parametrize("root", [True, False], ids=["root_positions", "offsets_at_the_root"])
@pytest.mark.parametrize("translations", [False, True], ids=["offsets", "joint_translations"])
def test_fk_is_the_same_bit_for_bit_a_depth_or_a_joint_at_a_time(monkeypatch, root, translations):
    """... and in chunks of frames (down to one frame a chunk), and close to the reference."""
    from motionsphere import forward

    parents, offsets, rot, tr = _forest(int(root) + 2 * int(translations))
    args = (parents, rot, offsets, tr[:, 0] if root else None, tr if translations else None)
    by_depth = forward.forward_kinematics(*args)
    results = {}
    for joint_at_a_time, chunk in ((1, 1 << 16), (1, 64), (10**9, 64), (1, 1)):
        monkeypatch.setattr(forward, "JOINT_AT_A_TIME_FRAMES", joint_at_a_time)
        monkeypatch.setattr(forward, "CHUNK_FRAMES", chunk)
        results[joint_at_a_time, chunk] = forward.forward_kinematics(*args)
    for how, (g_rot, g_pos) in results.items():
        assert g_rot.tobytes() == by_depth[0].tobytes(), how
        assert g_pos.tobytes() == by_depth[1].tobytes(), how
    sk = Skeleton(tuple(f"j{i}" for i in range(parents.size)), parents, offsets)
    first_root = tr[:, 0] if root or translations else np.broadcast_to(offsets[0], (300, 3))
    ref_rot, ref_pos = reference_fk(Motion(sk, 30.0, first_root, rot, joint_translations=args[-1]))
    np.testing.assert_allclose(by_depth[1], ref_pos, atol=1e-12)
    assert_quats_close(by_depth[0], ref_rot, atol=1e-12)


def test_fk_of_a_long_motion_matches_the_reference():
    """Long enough to be computed a joint at a time."""
    from motionsphere import forward

    m = random_motion(8, frames=forward.JOINT_AT_A_TIME_FRAMES + 88)
    ref_rot, ref_pos = reference_fk(m)
    np.testing.assert_allclose(m.global_positions, ref_pos, atol=1e-12)
    assert_quats_close(m.global_rotations, ref_rot, atol=1e-12)


def test_fk_of_a_long_motion_allocates_its_result_and_a_few_rows():
    """No temporary the size of the motion: the peak is the result plus nine rows of scratch."""
    import tracemalloc

    from motionsphere import forward

    m = random_motion(9, frames=20_000)
    args = (m.skeleton.parents, m.local_rotations, m.skeleton.offsets, m.root_positions)
    forward.forward_kinematics(*args)  # the hierarchy's steps are memoized: not part of the peak
    tracemalloc.start()
    try:
        g_rot, g_pos = forward.forward_kinematics(*args)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    result = g_rot.base.nbytes + g_pos.base.nbytes
    assert peak <= result + 9 * 20_000 * 8 + 2**16, (peak, result)


def test_joint_translations_replace_offsets():
    base = random_motion(4)
    sk = base.skeleton
    same = base.replace(joint_translations=np.broadcast_to(sk.offsets, (7, 5, 3)))
    np.testing.assert_allclose(same.global_positions, base.global_positions, atol=1e-15)
    rng = np.random.default_rng(5)
    tr = rng.normal(size=(7, 5, 3))
    moved = base.replace(joint_translations=tr)
    _, ref_pos = reference_fk(moved)
    np.testing.assert_allclose(moved.global_positions, ref_pos, atol=1e-12)
    # column 0 is ignored: root_positions hold the first root
    np.testing.assert_array_equal(moved.global_positions[:, 0], base.root_positions)
    np.testing.assert_array_equal(moved.local_translations[:, 0], base.root_positions)
    np.testing.assert_array_equal(moved.local_translations[:, 1:], tr[:, 1:])
    np.testing.assert_array_equal(base.local_translations[:, 1:], np.broadcast_to(sk.offsets[1:], (7, 4, 3)))
    # bone lengths follow the translations
    lengths = np.linalg.norm(
        moved.global_positions[:, 1:] - moved.global_positions[:, sk.parents[1:]], axis=-1
    )
    np.testing.assert_allclose(lengths, np.linalg.norm(tr[:, 1:], axis=-1), atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_bone_lengths_are_constant_over_time(seed):
    m = random_motion(seed, frames=50)
    sk = m.skeleton
    child = np.arange(1, sk.num_joints)
    d = m.global_positions[:, child] - m.global_positions[:, sk.parents[child]]
    np.testing.assert_allclose(
        np.linalg.norm(d, axis=-1), np.broadcast_to(sk.bone_lengths[child], (50, 4)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.norm(m.global_rotations, axis=-1), 1.0, atol=1e-12)


def test_fk_is_the_same_frame_by_frame():
    m = random_motion(6)
    for f in range(m.num_frames):
        one = m.replace(
            root_positions=m.root_positions[f : f + 1], local_rotations=m.local_rotations[f : f + 1]
        )
        np.testing.assert_allclose(one.global_positions[0], m.global_positions[f], atol=1e-15)


def test_kinematics_are_cached():
    m = random_motion()
    assert m.global_positions is m.global_positions
    assert m.global_rotations is m.global_rotations
    assert m.end_site_positions is m.end_site_positions
    assert m.local_translations is m.local_translations


def test_fk_runs_once(monkeypatch):
    calls = []
    real = motion_module.forward_kinematics

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(motion_module, "forward_kinematics", counting)
    m = random_motion()
    assert not calls  # lazy
    _ = m.global_positions, m.global_rotations, m.global_positions, m.end_site_positions
    assert len(calls) == 1


# --- Motion: sizes, slicing ---------------------------------------------------------------------


def test_motion_sizes_and_times():
    m = random_motion(frames=7)
    assert (m.num_frames, m.num_joints, len(m)) == (7, 5, 7)
    assert m.duration == pytest.approx(6 / 30)
    np.testing.assert_allclose(m.times, np.arange(7) / 30.0)
    assert m.joint_index("arm") == 3
    with pytest.raises(InvalidJointName, match="valid names"):
        m.joint_index("leg")
    assert "7 frames at 30 Hz, 5 joints" in repr(m)
    assert identity_motion(branching_skeleton(), 1).duration == 0.0


def _same_frames(sliced: Motion, m: Motion, frames) -> None:
    frames = np.asarray(frames)
    assert sliced.skeleton is m.skeleton and sliced.fps == m.fps and sliced.metadata == m.metadata
    assert sliced.num_frames == len(frames)
    np.testing.assert_array_equal(sliced.local_rotations, m.local_rotations[frames])
    np.testing.assert_array_equal(sliced.root_positions, m.root_positions[frames])
    if m.joint_translations is not None:
        np.testing.assert_array_equal(sliced.joint_translations, m.joint_translations[frames])
    np.testing.assert_allclose(sliced.global_positions, m.global_positions[frames], atol=1e-15)


KEYS = [
    (slice(2, 5), [2, 3, 4]),
    (slice(None, None, 2), [0, 2, 4, 6]),
    (slice(None, None, -3), [6, 3, 0]),
    (slice(-2, None), [5, 6]),
    ([0, 3], [0, 3]),
    (np.array([6, 0, 0]), [6, 0, 0]),
    ([-1, -7], [6, 0]),
    (-1, [6]),
    (0, [0]),
    (np.int64(4), [4]),
    (np.array([True, False, False, True, True, False, False]), [0, 3, 4]),
]
KEY_IDS = ["2:5", "::2", "::-3", "-2:", "list", "array", "negative list", "-1", "0", "np.int64", "mask"]


@pytest.mark.parametrize(("key", "frames"), KEYS, ids=KEY_IDS)
def test_slicing_frames(key, frames):
    m = random_motion(translations=True)
    _same_frames(m[key], m, frames)


@pytest.mark.parametrize(("key", "frames"), KEYS, ids=KEY_IDS)
def test_slicing_after_fk_reuses_the_cache(key, frames, monkeypatch):
    m = random_motion(translations=True)
    _ = m.global_positions
    calls = []
    real = motion_module.forward_kinematics
    monkeypatch.setattr(motion_module, "forward_kinematics", lambda *a, **k: calls.append(1) or real(*a, **k))
    sliced = m[key]
    pos, rot = sliced.global_positions, sliced.global_rotations
    assert not calls  # sliced from the parent, not recomputed
    assert not pos.flags.writeable and not rot.flags.writeable
    fresh = Motion(
        m.skeleton,
        m.fps,
        np.array(sliced.root_positions),
        np.array(sliced.local_rotations),
        joint_translations=np.array(sliced.joint_translations),
    )
    np.testing.assert_allclose(pos, fresh.global_positions, atol=1e-15)
    assert_quats_close(rot, fresh.global_rotations, atol=1e-15)
    np.testing.assert_allclose(sliced.end_site_positions, fresh.end_site_positions, atol=1e-15)
    assert len(calls) == 1  # only for `fresh`


def test_slicing_does_not_change_the_original():
    m = random_motion()
    saved = {k: np.array(v) for k, v in arrays_of(m).items()}
    s = m[1:4]
    _ = s.global_positions
    assert s is not m and m.num_frames == 7
    for k, v in arrays_of(m).items():
        np.testing.assert_array_equal(v, saved[k], err_msg=k)
    for arr in arrays_of(s).values():
        assert not arr.flags.writeable


@pytest.mark.parametrize("key", [7, -8, 100, [0, 7], [-8], np.array([3, 9])], ids=str)
def test_slicing_out_of_range_raises_index_error(key):
    m = random_motion()
    with pytest.raises(IndexError, match="out of range"):
        m[key]


@pytest.mark.parametrize("key", [np.zeros((2, 2), int), [0.5, 1.0], np.array(["a"])], ids=str)
def test_slicing_with_a_bad_key_raises_index_error(key):
    with pytest.raises(IndexError, match="int, a slice, or a 1-D array of ints"):
        random_motion()[key]


@pytest.mark.parametrize("key", [slice(5, 2), slice(7, None), slice(0, 0), np.zeros(7, bool)], ids=str)
def test_empty_selection_raises_motion_value_error(key):
    with pytest.raises(MotionValueError, match="empty"):
        random_motion()[key]


@pytest.mark.parametrize("length", [2, 9])
def test_boolean_mask_of_wrong_length_raises_index_error(length):
    mask = np.zeros(length, bool)
    mask[1] = True
    with pytest.raises(IndexError):
        random_motion()[mask]


# --- Motion: replace and metadata ---------------------------------------------------------------


def test_replace_returns_a_new_revalidated_motion():
    m = random_motion()
    _ = m.global_positions
    faster = m.replace(fps=60)
    assert faster is not m and faster.fps == 60.0 and m.fps == 30.0
    assert faster.duration == pytest.approx(m.duration / 2)
    shifted = m.replace(root_positions=m.root_positions + [1.0, 2.0, 3.0])
    np.testing.assert_allclose(shifted.global_positions, m.global_positions + [1.0, 2.0, 3.0], atol=1e-12)
    with pytest.raises(MotionValueError, match="fps"):
        m.replace(fps=0)
    with pytest.raises(QuaternionError, match=r"\[frame 0, joint 'hips'\]"):
        m.replace(local_rotations=np.zeros((7, 5, 4)))
    with pytest.raises(MotionValueError, match=r"got \(7, 2\)"):
        m.replace(root_positions=np.zeros((7, 2)))
    with pytest.raises(MotionValueError, match=r"local_rotations must have shape \(frames, 3, 4\)"):
        m.replace(skeleton=_skeleton())
    with pytest.raises(TypeError):
        m.replace(frames=3)


def test_with_metadata_returns_a_new_motion():
    m = random_motion()
    m2 = m.with_metadata(path="walk.bvh", source="mocap")
    assert m2 is not m
    assert dict(m2.metadata) == {"source": "mocap", "path": "walk.bvh"}
    assert dict(m.metadata) == {"source": "test"}
    with pytest.raises(TypeError):
        m2.metadata["path"] = "run.bvh"
    np.testing.assert_array_equal(m2.local_rotations, m.local_rotations)
    np.testing.assert_array_equal(m2.global_positions, m.global_positions)

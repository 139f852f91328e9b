"""The per-process caches behind the variations' speed: humanoids, their joint limits and regions,
and source motions read from files (re-read when the file changes)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from motionsphere import humanoid, save
from motionsphere.edit.session import MotionSources
from motionsphere.kinematics.limits import JointLimits, _limit_from_spec
from motionsphere.sphere.validate import _regions


def test_humanoid_is_built_once_per_arguments() -> None:
    a = humanoid("female", 1.7123)
    assert humanoid("female", 1.7123) is a
    assert humanoid("female", 1.7124) is not a
    assert humanoid("male", 1.7123) is not a
    assert humanoid("female", 1.7123, head=True) is not a
    assert humanoid("female", 1.7124).height == pytest.approx(1.7124)


def test_humanoids_of_one_config_share_their_joint_specs() -> None:
    a, b = humanoid("male", 1.61), humanoid("female", 1.93)
    assert a.joints is b.joints
    assert humanoid("male", 1.61, head=True).joints is not a.joints


def test_bad_humanoid_arguments_still_raise() -> None:
    with pytest.raises(Exception, match="height"):
        humanoid("male", float("nan"))
    with pytest.raises(Exception, match="variant"):
        humanoid("giant", 1.8)


def test_joint_limits_are_shared_by_body_sizes_and_equal_a_fresh_build() -> None:
    a, b = humanoid("male", 1.66), humanoid("female", 1.84)
    limits = JointLimits.from_humanoid(a)
    assert JointLimits.from_humanoid(b) is limits
    fresh = JointLimits(a.skeleton.names, tuple(_limit_from_spec(s) for s in a.joints))
    q = np.random.default_rng(3).normal(size=(50, a.skeleton.num_joints, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    assert np.array_equal(limits.project(q), fresh.project(q))
    head = humanoid("male", 1.66, head=True)
    assert JointLimits.from_humanoid(head).names == head.skeleton.names


def test_validation_regions_are_shared_and_read_only() -> None:
    a, b = humanoid("male", 1.66), humanoid("female", 1.84)
    ra = _regions(a, "limits")
    assert _regions(b, "limits") is ra
    assert _regions(a, "legacy") is not ra
    assert list(ra) == list(a.skeleton.names)
    with pytest.raises(TypeError):
        ra["pelvis"] = ra["chest"]  # type: ignore[index]


def _rest_file(path, frames: int, model) -> None:
    save(model.rest_motion(frames), path, overwrite=True)


def test_a_source_file_is_read_once_and_again_when_it_changes(tmp_path) -> None:
    model = humanoid("male", 1.75)
    path = tmp_path / "clip.bvh"
    _rest_file(path, 5, model)
    sources = MotionSources(base_dir=tmp_path)
    first = sources.resolve("clip.bvh")
    assert first.num_frames == 5
    assert sources.resolve("clip.bvh") is first  # unchanged file: the kept motion
    assert MotionSources(data_root=tmp_path).resolve(str(path)) is first  # the same file by another name

    _rest_file(path, 7, model)  # new content (and size)
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    again = sources.resolve("clip.bvh")
    assert again is not first and again.num_frames == 7

    st = path.stat()  # only the modification time changes: read again too
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert sources.resolve("clip.bvh") is not again


def test_load_options_are_part_of_the_key(tmp_path) -> None:
    path = tmp_path / "clip.bvh"
    _rest_file(path, 4, humanoid("male", 1.75))
    plain = MotionSources(base_dir=tmp_path).resolve("clip.bvh")
    other = MotionSources(base_dir=tmp_path, load_options={"units": "m"}).resolve("clip.bvh")
    assert other is not plain


def test_a_source_mapped_onto_another_body_is_kept_per_body(tmp_path) -> None:
    path = tmp_path / "clip.bvh"
    _rest_file(path, 3, humanoid("male", 1.75))
    sources = MotionSources(base_dir=tmp_path)
    small, tall = humanoid("female", 1.62).rest_motion(1), humanoid("female", 1.88).rest_motion(1)
    on_small = sources.resolve("clip.bvh", small)
    assert on_small.skeleton.same_hierarchy(small.skeleton)
    assert np.allclose(on_small.skeleton.offsets, small.skeleton.offsets)
    assert sources.resolve("clip.bvh", small) is on_small
    on_tall = sources.resolve("clip.bvh", tall)
    assert on_tall is not on_small
    assert np.allclose(on_tall.skeleton.offsets, tall.skeleton.offsets)

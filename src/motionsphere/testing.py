"""Assertions for tests of code that uses motionsphere (and for motionsphere's own tests)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .rotations import quat_angle

__all__ = ["assert_quats_close", "assert_motions_close"]


def assert_quats_close(actual: ArrayLike, desired: ArrayLike, *, atol: float = 1e-9) -> None:
    """Assert two arrays of quaternions (..., 4) are the same rotations, treating q and -q as equal.

    ``atol`` is the largest accepted geodesic angle between them [rad].
    """
    a = np.asarray(actual, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    if a.shape != d.shape:
        raise AssertionError(f"shapes differ: {a.shape} != {d.shape}")
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    angle = np.atleast_1d(quat_angle(a, d))
    if not np.all(angle <= atol):
        i = np.unravel_index(int(np.nanargmax(np.where(np.isnan(angle), np.inf, angle))), angle.shape)
        i = tuple(int(k) for k in i)  # print (1, 2), not (np.int64(1), np.int64(2))
        raise AssertionError(
            f"rotations differ by up to {float(angle[i]):.3g} rad (atol {atol:g}) at index {i}: "
            f"{a.reshape(-1, 4)[np.ravel_multi_index(i, angle.shape)] if a.ndim > 1 else a} vs "
            f"{d.reshape(-1, 4)[np.ravel_multi_index(i, angle.shape)] if d.ndim > 1 else d}"
        )


def assert_motions_close(actual, desired, *, atol_rad: float = 1e-6, atol_m: float = 1e-6) -> None:
    """Assert two Motions have the same joints (by name), frame count, fps, and close poses.

    Joints are matched by name, so a writer may reorder them; local rotations are compared with
    :func:`assert_quats_close` and root positions to ``atol_m`` [m].
    """
    if set(actual.skeleton.names) != set(desired.skeleton.names):
        raise AssertionError(
            f"joint names differ: {sorted(set(actual.skeleton.names) ^ set(desired.skeleton.names))}"
        )
    if actual.num_frames != desired.num_frames:
        raise AssertionError(f"frame counts differ: {actual.num_frames} != {desired.num_frames}")
    if not np.isclose(actual.fps, desired.fps, rtol=1e-6):
        raise AssertionError(f"fps differ: {actual.fps} != {desired.fps}")
    idx = actual.skeleton.indices(desired.skeleton.names)
    assert_quats_close(actual.local_rotations[:, idx], desired.local_rotations, atol=atol_rad)
    np.testing.assert_allclose(actual.global_positions[:, idx], desired.global_positions, atol=atol_m)

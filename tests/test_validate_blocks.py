"""The rotation checks' blocked kernels give the bits of the whole-array computations they replace.

``validate`` computes the swing points, the cone screen and the twist excess in blocks of frames
(cache-sized), and measures the wrapped twist clamp only for twists outside their range without
the wrap: on random rotations across several blocks, twists exactly on and around their bounds,
at ±π and NaN, every value must be the whole-array formula's, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import motionsphere as ms
from motionsphere.rotations import quat_apply, quat_from_axis_angle, quat_normalize, twist_angle
from motionsphere.sphere import validate as validate_fn  # noqa: F401 - the package imports the module
from motionsphere.sphere.trajectory import bone_axes

V = __import__("motionsphere.sphere.validate", fromlist=["_ROWS"])


@pytest.fixture(scope="module")
def model() -> ms.Humanoid:
    return ms.humanoid()


def _rotations(n: int, j: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = quat_normalize(rng.normal(size=(n, j, 4)))
    q[: n // 4] = quat_normalize(q[: n // 4] * [8.0, 1.0, 1.0, 1.0])  # near the rest pose too
    q[0] = [1.0, 0.0, 0.0, 0.0]  # the identity: signed zeros in the dot products
    return q


def _whole_array_excess(regions, tw):
    """The twist excess as validate computed it on whole (F, K) arrays."""
    bounds = np.array([reg.twist_bounds for reg in regions], dtype=np.float64)
    lo, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    d = np.mod(tw - lo, 2 * math.pi)
    clamped = np.where(d <= span, tw, np.where(d - span <= 2 * math.pi - d, lo + span, lo))
    e = np.abs(np.remainder(tw - clamped + math.pi, 2 * math.pi) - math.pi)
    return np.where(e <= 1e-9, 0.0, e)


def test_swing_points_in_blocks_are_quat_apply_bit_for_bit(model):
    rest, _ = bone_axes(model, model.anatomy)
    r = _rotations(2 * V._ROWS + 37, rest.shape[0], 1)
    assert V._swing_points(r, rest).tobytes() == quat_apply(r, rest[None]).tobytes()


def test_twist_excess_in_blocks_is_the_whole_array_formula_bit_for_bit(model):
    regions = V._regions(model, "anatomy")
    names = model.skeleton.names
    _, taxis = bone_axes(model, model.anatomy)
    cols = [j for j, b in enumerate(names) if regions[b].has_twist_dof]
    regs = [regions[names[j]] for j in cols]
    n = 2 * V._ROWS + 11
    r = _rotations(n, len(names), 2)
    # twists exactly on, just inside and just outside each bound, and at ±π: rotations about the
    # twist axis by those angles
    lo = np.array([reg.twist_bounds[0] for reg in regs])
    hi = np.array([reg.twist_bounds[1] for reg in regs])
    special = [lo, hi, np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf), lo + 1e-10, hi - 1e-10,
               np.full_like(lo, math.pi), np.full_like(lo, -math.pi), np.zeros_like(lo)]  # fmt: skip
    for row, angles in enumerate(special, start=5):
        for k, j in enumerate(cols):
            r[row, j] = quat_from_axis_angle(taxis[j], angles[k])
    r[3, cols[0]] = np.nan  # a NaN rotation (twist_angle gives it 0)
    got = V._twist_excess_all(regs, r, taxis, cols)
    want = _whole_array_excess(regs, twist_angle(r[:, cols], taxis[cols][None]))
    assert got.tobytes() == want.tobytes()
    assert (got[5:11] == 0).all()  # on the bounds and within the 1e-9 rad round-off of them
    assert (got > 0).any() and (got == 0).any()  # both paths are taken


def _reduction_twist(q, axis):
    """``twist_angle`` as it was: the dot product by a sum reduction, the singularity by ``hypot``."""
    q, axis = np.asarray(q, dtype=np.float64), np.asarray(axis, dtype=np.float64)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    w = q[..., 0] + 0.0
    s = np.sum(q[..., 1:] * axis, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    angle = np.where(angle <= -np.pi, angle + 2 * np.pi, angle)
    return np.where(np.hypot(s, w) > 1e-12, angle, 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_twist_angle_is_the_sum_reduction_bit_for_bit(seed):
    """The twist's written-out dot product gives the bits of ``np.sum(..., axis=-1)``, signed zeros
    included (rotations with zero components, axes along the coordinate axes, -0.0 entries), and its
    singularity test the decisions of ``hypot(s, w) > 1e-12`` (values at and around 1e-12, tiny
    squares, NaN)."""
    rng = np.random.default_rng(seed)
    q = _rotations(3000, 5, seed)
    q[1:200, :, 1:] *= rng.integers(0, 2, size=(199, 5, 3))  # exact zeros in the vector part
    q[200:300] = -q[200:300]  # the other hemisphere: -0.0 after the sign flip
    q[300:400, :, 1:] = -0.0
    q[400:500, :, 1:] *= 1e-200  # tiny products (subnormal, zero)
    q[500:600, :, 1:] *= 1e10  # large vector parts (huge products, not normalised)
    axes = quat_normalize(rng.normal(size=(1, 5, 4)))[..., 1:]
    axes[0, 0] = [0.0, 0.0, 1.0]
    axes[0, 1] = [-0.0, 1.0, -0.0]
    axes[0, 2] = [-1.0, 0.0, 0.0]
    assert twist_angle(q, axes).tobytes() == _reduction_twist(q, axes).tobytes()
    # around the 180° swing singularity (|(s, w)| = 1e-12): w and the twist component at that scale
    near = q[600:1600].copy()
    scale = np.geomspace(1e-14, 1e-10, 1000)[:, None, None] * rng.uniform(0.5, 2.0, size=(1000, 5, 1))
    near[..., :1] *= scale[..., :1]
    near[..., 1:] = near[..., 1:] * np.where(rng.random((1000, 5, 3)) < 0.5, scale, 1.0)
    near[::7] = near[::7] * 1e-150  # underflowing squares
    for ax in (axes, axes[:, :1], axes[0, 1]):
        assert twist_angle(near, ax).tobytes() == _reduction_twist(near, ax).tobytes()
    edge = np.array([[1e-12, 0.0, 0.0, 0.0], [np.nextafter(1e-12, 1), 0, 0, 0], [0.0, 0.0, 0.0, 1e-12],
                     [0.6e-12, 0.0, 0.0, 0.8e-12], [5e-13, 5e-13, 0, 0], [0.0, 0.0, 0.0, 0.0]])  # fmt: skip
    assert twist_angle(edge, [0.0, 0.0, 1.0]).tobytes() == _reduction_twist(edge, [0.0, 0.0, 1.0]).tobytes()
    one = q[:, 3]  # one axis (3,), broadcast
    assert twist_angle(one, axes[0, 1]).tobytes() == _reduction_twist(one, axes[0, 1]).tobytes()
    bad = q.copy()
    bad[7, 1, 2] = np.nan
    bad[8, 2, 1] = np.inf
    with np.errstate(invalid="ignore"):
        assert twist_angle(bad, axes).tobytes() == _reduction_twist(bad, axes).tobytes()

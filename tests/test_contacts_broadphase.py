"""The self-contact broad phase (``contacts.self_depths``) against the full kernel, bit for bit.

``check_contacts`` measures the exact capsule gap only where a box bound cannot clear a pair-frame;
the depths it reports must be the full kernel's (``max(−self_gaps − allowance, 0)``) on every
element: random capsule poses including touching, parallel, point-like and allowance-edge pairs,
runs that straddle the broad phase's frame runs, NaN and infinite coordinates, and the CMU takes
of ``../shared/data/bvh-cmu`` mapped onto the humanoid.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require_shared_data
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.constraints import check_contacts
from motionsphere.constraints.contacts import _SWEEP, CollisionScene, frame_runs, self_depths, self_gaps


def _full_depths(p0, p1, radius, ia, ib, allowance):
    """The depths of the full kernel: every pair-frame measured."""
    return np.maximum(-self_gaps(p0, p1, radius, ia, ib)[0] - allowance, 0.0)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and np.ascontiguousarray(a).tobytes() == b.tobytes()


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    ia, ib = np.triu_indices(n, 1)
    return ia.astype(np.int64), ib.astype(np.int64)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


@st.composite
def capsule_poses(draw):
    """Capsule ends (F, S, 3), radii (S,) and allowances (P,): random segments, with some drawn to
    touch (gap 0), to sit at their allowance's edge (gap = −allowance, ± a few ulps), to be parallel
    to another or to be points; frames across several broad-phase runs; far from the origin or not."""
    n_seg = draw(st.integers(2, 5))
    n_frames = draw(st.integers(1, 3 * _SWEEP + 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from([0.3, 1.0, 3.0]))
    offset = draw(st.sampled_from([0.0, 1.0, 1e3]))
    p0 = rng.normal(scale=scale, size=(n_frames, n_seg, 3)) + offset
    p1 = p0 + rng.normal(scale=0.3, size=(n_frames, n_seg, 3))
    radius = rng.uniform(0.01, 0.15, n_seg)
    ia, ib = _pairs(n_seg)
    allowance = rng.choice([0.0, 0.0, 0.004, 0.03, 0.1], size=ia.size)
    if draw(st.booleans()):  # make one pair touch or sit at its allowance's edge on every frame
        k = draw(st.integers(0, ia.size - 1))
        a, b = ia[k], ib[k]
        edge = draw(st.sampled_from(["touch", "allowance", "allowance+ulp", "allowance-ulp", "deep"]))
        target = {"touch": 0.0, "deep": -0.5 * (radius[a] + radius[b])}.get(edge, -allowance[k])
        for f in range(n_frames):
            d = p1[f, a] - p0[f, a]
            n = _unit(np.cross(d, rng.normal(size=3)))
            shift = n * (radius[a] + radius[b] + target)
            if edge == "allowance+ulp":
                shift = np.nextafter(shift, np.inf)
            elif edge == "allowance-ulp":
                shift = np.nextafter(shift, -np.inf)
            parallel = draw(st.booleans())
            p0[f, b] = p0[f, a] + shift
            p1[f, b] = p1[f, a] + shift if parallel else p0[f, b] + 0.2 * n + 0.1 * _unit(d)
    if draw(st.booleans()):  # a point-like segment
        s = draw(st.integers(0, n_seg - 1))
        p1[:, s] = p0[:, s]
    if draw(st.booleans()):  # two segments parallel and close on some frames
        f = draw(st.integers(0, n_frames - 1))
        p0[f, 1] = p0[f, 0] + [0.0, radius[0] + radius[1] - 0.01, 0.0]
        p1[f, 1] = p1[f, 0] + [0.0, radius[0] + radius[1] - 0.01, 0.0]
    return p0, p1, radius, ia, ib, allowance


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(capsule_poses())
def test_the_broad_phase_gives_the_full_kernels_depths_bit_for_bit(case):
    p0, p1, radius, ia, ib, allowance = case
    fast = self_depths(p0, p1, radius, ia, ib, allowance)
    assert _same_bits(fast, _full_depths(p0, p1, radius, ia, ib, allowance))


def test_pairs_at_their_allowances_edge_are_measured_not_cleared():
    """A pair overlapping by its allowance ± 1 nm on every frame of a long run: every frame's depth
    is the kernel's, the ones 1 nm beyond it are positive (a box bound at the edge clears nothing)."""
    n = 5 * _SWEEP + 3
    radius = np.array([0.05, 0.07])
    allowance = np.array([0.02])
    t = np.linspace(0.0, 1.0, n)
    p0 = np.zeros((n, 2, 3))
    p1 = np.zeros((n, 2, 3))
    p1[:, 0] = [0.3, 0.0, 0.0]
    overlap = allowance[0] + np.where(np.arange(n) % 2 == 0, 1e-9, -1e-9)
    p0[:, 1] = np.stack([0.1 + 0.1 * t, np.full(n, 0.12) - overlap, np.zeros(n)], axis=1)
    p1[:, 1] = p0[:, 1] + [0.0, 0.3, 0.0]
    ia, ib = _pairs(2)
    fast = self_depths(p0, p1, radius, ia, ib, allowance)
    assert _same_bits(fast, _full_depths(p0, p1, radius, ia, ib, allowance))
    assert (fast[::2, 0] > 0).all() and (fast[1::2, 0] == 0).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates_give_the_kernels_values(bad):
    rng = np.random.default_rng(3)
    p0 = rng.normal(size=(2 * _SWEEP + 1, 4, 3))
    p1 = p0 + rng.normal(scale=0.3, size=p0.shape)
    p0[_SWEEP + 2, 1, 0] = bad
    radius = np.full(4, 0.05)
    ia, ib = _pairs(4)
    allowance = np.zeros(ia.size)
    with np.errstate(invalid="ignore"):
        fast = self_depths(p0, p1, radius, ia, ib, allowance)
        full = _full_depths(p0, p1, radius, ia, ib, allowance)
    assert _same_bits(fast, full)
    assert np.isnan(fast[_SWEEP + 2, ia == 1]).any() or np.isnan(fast[_SWEEP + 2, ib == 1]).any()


def test_no_frames_or_no_pairs():
    none = np.zeros((0, 3, 3))
    ia, ib = _pairs(3)
    assert self_depths(none, none, np.ones(3), ia, ib, np.zeros(3)).shape == (0, 3)
    one = np.zeros((4, 1, 3))
    assert self_depths(one, one, np.ones(1), *_pairs(1), np.zeros(0)).shape == (4, 0)


@pytest.mark.parametrize("name", ["01_01.bvh", "01_03.bvh", "131_01.bvh", "131_02.bvh"])
def test_real_takes_report_the_full_kernels_arrays(name):
    """CMU takes on the humanoid (default pipeline): the report's depths, gaps and witness points are
    the full kernel's, bit for bit, and the hands resting on the thighs in 131 are found."""
    motion = ms.to_humanoid(ms.load(require_shared_data("bvh-cmu", name)))
    report = check_contacts(motion)
    scene = CollisionScene.build(motion)
    p0, p1 = scene.body.capsules(motion)
    ia, ib = scene.allowance.checked
    gap, s, t = self_gaps(p0, p1, scene.body.radius, ia, ib)
    assert _same_bits(report.self_depth, scene.self_depth(gap))
    assert _same_bits(report.self_gap, gap)
    for k in (0, len(report.pairs) // 2, len(report.pairs) - 1):
        a, b = report.pairs[k]
        i, j = scene.body.index(a), scene.body.index(b)
        pa, pb = report.witness_points(a, b)
        assert _same_bits(pa, p0[:, i] + s[:, k, None] * (p1[:, i] - p0[:, i]))
        assert _same_bits(pb, p0[:, j] + t[:, k, None] * (p1[:, j] - p0[:, j]))
    assert not report.self_gap.flags.writeable and not report.self_depth.flags.writeable
    if name.startswith("131"):
        assert report.penetrating_pairs(0.001), "CMU 131: hands rest on the thighs"


def _dense_penetrating_pairs(report, min_depth):
    """``ContactReport.penetrating_pairs`` on the dense (F, P) depths, as it was computed."""
    depth = report.self_depth
    hit = depth > min_depth
    cols = np.flatnonzero(hit.any(axis=0))
    out = [(*report.pairs[k], np.flatnonzero(hit[:, k]), float(depth[:, k].max())) for k in cols]
    return sorted(out, key=lambda x: -x[3])


def _dense_self_penetration(report, threshold):
    """``metrics.self_penetration``'s max depth and fraction of frames on the dense depths."""
    depth = np.asarray(report.self_depth)
    per_frame = depth.max(axis=1) if depth.size else np.zeros(depth.shape[0])
    if not per_frame.size:
        return 0.0, 0.0
    return float(per_frame.max()), float((per_frame > threshold).mean())


def _same_summaries(report) -> None:
    from motionsphere.evaluate import metrics

    for min_depth in (0.0, 1e-6, 0.001, 0.005, 0.05, -1.0):
        got, want = report.penetrating_pairs(min_depth), _dense_penetrating_pairs(report, min_depth)
        assert repr([(a, b, d) for a, b, _, d in got]) == repr([(a, b, d) for a, b, _, d in want])
        assert all(_same_bits(g[2], w[2]) for g, w in zip(got, want, strict=True))
        pen = metrics.self_penetration(report, min_depth)
        deepest, fraction = _dense_self_penetration(report, min_depth)
        assert (repr(pen["max_depth_m"]), repr(pen["fraction_frames"])) == (repr(deepest), repr(fraction))
    dense_any = (report.self_depth > 1e-6).any() or (report.ground_depth > 1e-6).any()
    assert report.any_penetration == bool(dense_any)


@pytest.mark.parametrize("name", ["01_01.bvh", "131_02.bvh"])
def test_the_reports_summaries_from_the_measured_cells_are_the_dense_ones(name):
    """penetrating_pairs, any_penetration, to_dict and metrics.self_penetration read the broad
    phase's measured pair-frames alone: the same values, bits, frames and order as on the dense
    depths, also with depths of -0.0, NaN, none positive, and a threshold below 0."""
    from dataclasses import replace

    motion = ms.to_humanoid(ms.load(require_shared_data("bvh-cmu", name)))
    report = check_contacts(motion)
    _same_summaries(report)
    f, k, d = report.self_depth_cells
    assert d.size and not (d < 0).any()
    variants = {
        "ties": d.round(3),  # equal depths in several pairs: the order of the stable sort
        "signed zeros": np.where(d > 0, d, -0.0),
        "none positive": np.where(d > 0, -0.0, d) * 0.0,
        # a NaN in the deepest pair's column (its max is NaN) and one elsewhere
        "nan": np.where(np.isin(np.arange(d.size), [np.flatnonzero(k == k[np.argmax(d)])[0], d.size // 2]),
                        np.nan, d),  # fmt: skip
    }
    for name_, dv in variants.items():
        other = replace(report, _self_cells=(f, k, dv))
        _same_summaries(other)
        if name_ != "nan":
            frames = np.arange(other.num_frames)
            dense = [{"segments": [a, b], "frames": frame_runs(np.isin(frames, fr)), "max_depth_m": dm}
                     for a, b, fr, dm in _dense_penetrating_pairs(other, 1e-6)]  # fmt: skip
            assert other.to_dict()["self_penetration"] == dense, name_

"""The banded DTW against a plain dynamic programme, and the resampling of fractional frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motionsphere.demo import boxing_hook
from motionsphere.errors import MotionValueError
from motionsphere.evaluate.align import band_limits, dtw, frames_from_path, sample_frames


def naive_dtw(a: np.ndarray, b: np.ndarray, allowed: np.ndarray | None = None) -> float:
    """The textbook O(N·M) recurrence, one cell at a time."""
    n, m = len(a), len(b)
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            if allowed is not None and not allowed[i - 1, j - 1]:
                continue
            c = float(np.sum((a[i - 1] - b[j - 1]) ** 2))
            d[i, j] = c + min(d[i - 1, j], d[i, j - 1], d[i - 1, j - 1])
    return float(d[n, m])


def path_cost(a, b, path) -> float:
    return float(np.sum((a[path[:, 0]] - b[path[:, 1]]) ** 2))


def check_path(path: np.ndarray, n: int, m: int) -> None:
    assert path[0].tolist() == [0, 0] and path[-1].tolist() == [n - 1, m - 1]
    steps = np.diff(path, axis=0)
    assert {tuple(s) for s in steps} <= {(1, 0), (0, 1), (1, 1)}


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 14),
    m=st.integers(1, 14),
    d=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
    block=st.integers(1, 5),
)
def test_unconstrained_dtw_is_the_textbook_optimum(n, m, d, seed, block):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, d)), rng.normal(size=(m, d))
    r = dtw(a, b, band=1.0, block=block)
    assert r.cost == pytest.approx(naive_dtw(a, b), rel=1e-9, abs=1e-9)
    check_path(r.path, n, m)
    assert path_cost(a, b, r.path) == pytest.approx(r.cost, rel=1e-9, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 30), m=st.integers(2, 30), band=st.floats(0.01, 0.5), seed=st.integers(0, 2**31 - 1))
def test_banded_dtw_is_the_optimum_inside_the_band(n, m, band, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
    r = dtw(a, b, band=band, block=7)
    lo, hi = band_limits(n, m, r.band_frames)
    allowed = (np.arange(m)[None] >= lo[:, None]) & (np.arange(m)[None] <= hi[:, None])
    check_path(r.path, n, m)
    assert allowed[r.path[:, 0], r.path[:, 1]].all()
    assert r.cost == pytest.approx(naive_dtw(a, b, allowed), rel=1e-9, abs=1e-9)
    assert r.cost >= dtw(a, b, band=1.0).cost - 1e-9


def test_dtw_recovers_a_known_warp():
    t = np.linspace(0, 1, 200)
    a = np.stack([np.sin(6 * t), np.cos(4 * t)], axis=1)
    warp = t**1.5  # the candidate runs slow, then fast
    b = np.stack([np.sin(6 * warp), np.cos(4 * warp)], axis=1)
    r = dtw(a, b, band=0.3)
    j = frames_from_path(r.path, 200)
    expected = np.interp(t, warp, np.arange(200))  # where b reaches a's phase
    assert np.abs(j - expected)[5:-5].max() < 3.0


def test_dtw_input_errors():
    with pytest.raises(MotionValueError, match="feature arrays"):
        dtw(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(MotionValueError, match="at least one frame"):
        dtw(np.zeros((0, 2)), np.zeros((3, 2)))
    with pytest.raises(MotionValueError, match="band"):
        dtw(np.zeros((3, 2)), np.zeros((3, 2)), band=1.5)


def test_sample_frames_hits_integer_frames_exactly_and_interpolates_between():
    m = boxing_hook()
    same = sample_frames(m, np.arange(m.num_frames))
    assert np.array_equal(same.local_rotations, m.local_rotations)
    half = sample_frames(m, [10.5])
    mid = (np.asarray(m.root_positions[10]) + np.asarray(m.root_positions[11])) / 2
    np.testing.assert_allclose(half.root_positions[0], mid)
    with pytest.raises(MotionValueError, match=r"lie in \[0, 80\]"):
        sample_frames(m, [81.0])

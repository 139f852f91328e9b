"""The cone kernel's shortcuts (rotations whose swing is within the ellipse's inner circle or inside
their quadrant's ellipse skip the closest-point search, row by row) give bitwise the results of the
full closest-point search on every row."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from motionsphere import humanoid
from motionsphere.kinematics import limit_kernels as K
from motionsphere.kinematics import limits as L


def _cones():
    lims = L.JointLimits.from_humanoid(humanoid("male", 1.75))
    return [(n, lims[n]) for n in lims.names if lims[n].kind == "cone"]


def _rotations(scale: float, n: int = 400, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4)) * scale
    q[:, 0] += 1.0
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _full_search(w, x, y, z, P, want):
    """The kernel without its shortcut (the quadrant test of the search itself always runs)."""
    keep = K._inside_rows
    K._inside_rows = lambda th1, *args: np.zeros(np.shape(th1), dtype=bool)
    try:
        return K._kernel_cone(w, x, y, z, P, want)
    finally:
        K._inside_rows = keep


def _assert_kernel_is_the_full_search(q, P, name):
    w, x, y, z = q.T
    for want in (True, False):
        fast_out, fast_v = K._kernel_cone(w, x, y, z, P, want)
        slow_out, slow_v = _full_search(w, x, y, z, P, want)
        for a, b in zip(fast_out, slow_out, strict=True):
            assert a.tobytes() == b.tobytes(), name
        if want:
            assert fast_v.tobytes() == slow_v.tobytes(), name


@pytest.mark.parametrize("scale", [0.01, 0.1, 0.3, 1.0])
def test_cone_kernel_shortcuts_match_the_full_search(scale: float) -> None:
    for name, lim in _cones():
        P = lim._params
        for rows in (slice(None), slice(0, 1), slice(0, 7)):  # few rows: often every one inside
            _assert_kernel_is_the_full_search(_rotations(scale)[rows], P, name)
        q = _rotations(scale)  # (compared whole above, rows = slice(None))
        # every rotation inside (the all-inside return): the input itself, no violation
        inside = q[lim.violation(q) == 0.0]
        if len(inside):
            assert lim.project(inside).tobytes() == inside.tobytes()
            assert not lim.violation(inside).any()


def test_inner_radius_is_inside_every_cone() -> None:
    for name, lim in _cones():
        P = lim._params
        assert 0.0 <= P.rin < min(P.half) or min(P.half) == 0.0, name
        # a swing of just under rin about any axis perpendicular to the bone is allowed
        b = np.asarray(lim.bone_axis)
        perp = np.cross(b, lim.a1)
        for axis in (lim.a1, lim.a2, perp / np.linalg.norm(perp)):
            half = 0.5 * P.rin
            q = np.concatenate(([np.cos(half)], np.sin(half) * np.asarray(axis)))
            assert lim.violation(q[None])[0] == 0.0, name


def test_contains_direction_shortcut_matches_the_search() -> None:
    rng = np.random.default_rng(4)
    for name, lim in _cones():
        b = np.asarray(lim.bone_axis)
        d = b + rng.normal(size=(300, 3)) * 0.3
        for rows in (slice(None), slice(0, 3)):
            got = lim.contains_direction(d[rows])
            keep = K._inside_ellipse
            K._inside_ellipse = lambda *args: False  # the full search
            try:
                want = lim.contains_direction(d[rows])
            finally:
                K._inside_ellipse = keep
            assert np.array_equal(got, want), name
        assert lim.contains_direction(-b[None]).tolist() == [bool(np.pi - lim._params.rmax <= 1e-9)]


# --- JointLimit._allows: violation <= tol, the same answer without the projection -----------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from test_limits import any_limit, cones, quaternions  # noqa: E402

_TOL = K.ALLOWS_TOL_MAX


def _near_boundary(lim, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Rotations a little off the projections of ``q``, by 1e-14 .. 1e-3 [rad]: both sides of
    the boundary, within and beyond the quick chart's margins."""
    p = lim.project(q)
    scale = 10.0 ** rng.uniform(-14, -3, (len(q), 1))
    out = p + rng.normal(size=q.shape) * scale
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _assert_allows_is_the_violation_test(lim, q: np.ndarray) -> None:
    want = lim.violation(q) <= _TOL
    assert np.array_equal(lim._allows(q, _TOL), want)
    parts = tuple(np.ascontiguousarray(q[:, i]) for i in range(4))
    assert np.array_equal(lim._allows(parts, _TOL), want)


@settings(max_examples=150, deadline=None)
@given(lim=cones(), q=quaternions(), seed=st.integers(0, 2**32 - 1))
def test_allows_is_the_violation_test_on_any_cone(lim, q, seed) -> None:
    rng = np.random.default_rng(seed)
    spread = np.concatenate((q[None], _rotations(1.0, 60, seed % 1000), _rotations(0.2, 60, seed % 997)))
    for rows in (spread, _near_boundary(lim, spread, rng)):
        _assert_allows_is_the_violation_test(lim, rows)


@settings(max_examples=100, deadline=None)
@given(lim=any_limit, q=quaternions())
def test_allows_is_the_violation_test_on_every_kind(lim, q) -> None:
    _assert_allows_is_the_violation_test(lim, np.concatenate((q[None], _rotations(0.5, 20))))


@pytest.mark.parametrize("anatomy", [False, True])
def test_allows_is_the_violation_test_on_the_humanoid_cones(anatomy: bool) -> None:
    rng = np.random.default_rng(7)
    lims = L.JointLimits.from_humanoid(humanoid("male", 1.75), anatomy=anatomy)
    for name in lims.names:
        lim = lims[name]
        for scale in (0.05, 0.3, 1.0, 5.0):
            q = _rotations(scale, 3000, seed=int(scale * 100))
            for rows in (q, _near_boundary(lim, q, rng), lim.project(q)):
                _assert_allows_is_the_violation_test(lim, rows)


def test_the_quick_chart_decides_the_usual_rows() -> None:
    """The point of it: on rotations away from the boundary the projection never runs."""
    lim = L.JointLimits.from_humanoid(humanoid("male", 1.75))["r_upper_arm"]
    q = _rotations(1.0, 5000, seed=3)
    q = q[np.abs(lim.violation(q) - 0.05) > 0.04]  # inside (0) or at least 0.01 rad out
    w, x, y, z = (np.ascontiguousarray(c) for c in q.T)
    ok, certain = K._cone_quick(w, x, y, z, lim._params)
    assert certain.mean() > 0.99
    assert np.array_equal(ok[certain], (lim.violation(q) <= _TOL)[certain])


def test_allows_warns_of_nothing_on_the_singular_swings() -> None:
    """The identity (no swing axis) and swings of π (no twist) in the quick chart."""
    lims = L.JointLimits.from_humanoid(humanoid("male", 1.75))
    q = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in lims.names:
            _assert_allows_is_the_violation_test(lims[name], q)

"""The cone kernel's shortcuts (rotations whose swing is within the ellipse's inner circle or inside
their quadrant's ellipse skip the closest-point search, row by row) give bitwise the results of the
full closest-point search on every row."""

from __future__ import annotations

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

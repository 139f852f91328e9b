"""Closed-form distances against independent brute force, and the props' validation and round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize_scalar

from motionsphere.constraints import (
    Bar,
    Box,
    Ground,
    Sphere,
    point_segment,
    prop_from_dict,
    segment_box,
    segment_plane_z,
    segment_segment,
)
from motionsphere.errors import MotionValueError
from motionsphere.rotations import matrix_from_quat

# --- segment–segment --------------------------------------------------------------------------------


def _brute_segment_distance(p1, q1, p2, q2) -> float:
    """min |p1 + s d1 − p2 − t d2| over [0, 1]²: a bounded linear least-squares problem (BVLS, exact),
    checked against a dense grid refined around its best cell."""
    d1, d2 = q1 - p1, q2 - p2
    a = np.stack((d1, -d2), axis=1)
    res = lsq_linear(a, p2 - p1, bounds=(0.0, 1.0), method="bvls", tol=1e-15)
    exact = float(np.linalg.norm(a @ res.x - (p2 - p1)))
    g = np.linspace(0.0, 1.0, 201)
    pts1 = p1 + g[:, None] * d1
    pts2 = p2 + g[:, None] * d2
    grid = np.linalg.norm(pts1[:, None] - pts2[None], axis=-1).min()
    assert exact <= grid + 1e-12  # the exact minimum is never above a sampled one
    assert grid - exact <= 0.01 * (np.linalg.norm(d1) + np.linalg.norm(d2)) + 1e-12
    return exact


def _random_pairs(rng, n):
    """Random segment pairs, including parallel, anti-parallel, collinear, crossing and point segments."""
    out = []
    for k in range(n):
        p1, q1, p2, q2 = rng.normal(scale=0.3, size=(4, 3))
        kind = k % 8
        if kind == 1:  # parallel, offset
            q2 = p2 + (q1 - p1) * rng.uniform(0.2, 2.0)
        elif kind == 2:  # anti-parallel
            q2 = p2 - (q1 - p1) * rng.uniform(0.2, 2.0)
        elif kind == 3:  # collinear, overlapping or not
            p2 = p1 + (q1 - p1) * rng.uniform(-1, 2)
            q2 = p1 + (q1 - p1) * rng.uniform(-1, 2)
        elif kind == 4:  # first is a point
            q1 = p1.copy()
        elif kind == 5:  # both points
            q1, q2 = p1.copy(), p2.copy()
        elif kind == 6:  # crossing: distance 0
            m = 0.5 * (p1 + q1)
            p2, q2 = m - (q2 - p2) * 0.5, m + (q2 - p2) * 0.5
        elif kind == 7:  # nearly parallel
            q2 = p2 + (q1 - p1) + rng.normal(scale=1e-4, size=3)
        out.append((p1, q1, p2, q2))
    return np.array(out)


def test_segment_distance_matches_brute_force_including_parallel_and_point_segments():
    rng = np.random.default_rng(7)
    pairs = _random_pairs(rng, 400)
    got = segment_segment(pairs[:, 0], pairs[:, 1], pairs[:, 2], pairs[:, 3])
    want = np.array([_brute_segment_distance(*p) for p in pairs])
    np.testing.assert_allclose(got.distance, want, atol=1e-6, rtol=0)
    # the witness points lie on their segments and realise the distance
    np.testing.assert_allclose(np.linalg.norm(got.point_b - got.point_a, axis=-1), got.distance, atol=1e-12)
    np.testing.assert_allclose(got.point_a, pairs[:, 0] + got.s[:, None] * (pairs[:, 1] - pairs[:, 0]))
    assert ((got.s >= 0) & (got.s <= 1) & (got.t >= 0) & (got.t <= 1)).all()


def test_segment_distance_broadcasts_over_frames_and_pairs():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(5, 1, 3))
    b = a + rng.normal(size=(5, 1, 3))
    c = rng.normal(size=(1, 7, 3))
    d = c + rng.normal(size=(1, 7, 3))
    got = segment_segment(a, b, c, d).distance
    assert got.shape == (5, 7)
    assert got[3, 4] == pytest.approx(segment_segment(a[3, 0], b[3, 0], c[0, 4], d[0, 4]).distance, abs=1e-15)


def test_known_cases():
    z = np.zeros(3)
    x = np.array([1.0, 0, 0])
    # parallel at distance 2, overlapping
    assert segment_segment(z, x, [0.5, 2, 0], [3, 2, 0]).distance == pytest.approx(2.0)
    # perpendicular crossing
    assert segment_segment([-1, 0, 0], x, [0, -1, 1], [0, 1, 1]).distance == pytest.approx(1.0)
    # collinear with a gap
    assert segment_segment(z, x, [3, 0, 0], [4, 0, 0]).distance == pytest.approx(2.0)
    # point to point
    assert segment_segment(z, z, [0, 3, 4], [0, 3, 4]).distance == pytest.approx(5.0)


# --- point–segment -----------------------------------------------------------------------------------


def test_point_segment_matches_dense_search():
    rng = np.random.default_rng(3)
    p, a, b = rng.normal(size=(3, 300, 3))
    b[::10] = a[::10]  # some point segments
    d, t, c = point_segment(p, a, b)
    for i in range(0, 300, 7):
        res = minimize_scalar(
            lambda u, i=i: np.linalg.norm(a[i] + u * (b[i] - a[i]) - p[i]),
            bounds=(0, 1),
            method="bounded",
            options={"xatol": 1e-12},
        )
        assert d[i] == pytest.approx(
            min(res.fun, np.linalg.norm(a[i] - p[i]), np.linalg.norm(b[i] - p[i])), abs=1e-6
        )
    np.testing.assert_allclose(np.linalg.norm(c - p, axis=-1), d, atol=1e-12)


# --- segment–box -------------------------------------------------------------------------------------


def _box_sdf(x, c, rot, h):
    local = (x - c) @ rot  # world -> box frame (rot columns are the box axes)
    q = np.abs(local) - h
    outside = np.linalg.norm(np.maximum(q, 0.0))
    return outside + min(q.max(), 0.0)


def _brute_segment_box(p0, p1, c, rot, h):
    f = lambda u: _box_sdf(p0 + u * (p1 - p0), c, rot, h)  # noqa: E731 - convex in u
    g = np.linspace(0, 1, 401)
    vals = np.array([f(u) for u in g])
    k = int(np.argmin(vals))
    lo, hi = g[max(k - 1, 0)], g[min(k + 1, len(g) - 1)]
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    return min(res.fun, vals.min())


def test_segment_box_signed_distance_matches_brute_force():
    rng = np.random.default_rng(11)
    n = 300
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    c = rng.normal(scale=0.1, size=(n, 3))
    h = rng.uniform(0.02, 0.3, size=(n, 3))
    p0 = rng.normal(scale=0.4, size=(n, 3))
    p1 = p0 + rng.normal(scale=0.4, size=(n, 3))
    p1[::9] = p0[::9]  # points
    p0[1::9] = c[1::9] + 0.01  # starting inside the box
    axis = matrix_from_quat(q)
    p1[2::9] = p0[2::9] + axis[2::9, :, 0] * 0.5  # parallel to a box axis
    signed, t, box_pt = segment_box(p0, p1, c, q, h)
    want = np.array([_brute_segment_box(p0[i], p1[i], c[i], axis[i], h[i]) for i in range(n)])
    np.testing.assert_allclose(signed, want, atol=1e-6, rtol=0)
    # outside: the box point is at the reported distance from the segment point
    seg_pt = p0 + t[:, None] * (p1 - p0)
    out = signed > 0
    np.testing.assert_allclose(np.linalg.norm(seg_pt - box_pt, axis=-1)[out], signed[out], atol=1e-9)
    assert (signed < 0).sum() > 20  # the inside branch is exercised


def test_plane_and_capsule_ground():
    assert segment_plane_z([0, 0, 0.3], [0, 0, 0.1], 0.05) == pytest.approx(0.05)
    assert segment_plane_z(np.array([[0, 0, -0.1]]), np.array([[1, 0, 0.2]]))[0] == pytest.approx(-0.1)


# --- props -------------------------------------------------------------------------------------------


PROPS = [
    Sphere("target", (0.4, -0.2, 1.2), 0.05),
    Bar("bar", (0.3, 0.0, 0.0), (0.3, 0.0, 2.0), 0.02),
    Bar.vertical("post", 1.0, 1.0, 0.0, 1.5, 0.03),
    Box("table", (0.8, 0.0, 0.7), (0.4, 0.6, 0.02), (0.9238795, 0.0, 0.0, 0.3826834)),
    Ground(),
    Ground("floor", -0.01),
]


@pytest.mark.parametrize("prop", PROPS, ids=lambda p: p.id)
def test_props_round_trip_through_json(prop):
    d = json.loads(json.dumps(prop.to_dict()))
    assert d["kind"] == prop.kind
    back = prop_from_dict(d)
    assert back == prop
    assert type(back) is type(prop)


def test_box_rotation_is_normalised():
    b = Box("b", (0, 0, 0), (1, 1, 1), (2.0, 0, 0, 0))
    assert b.rotation_wxyz == (1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "data, match",
    [
        ({"kind": "sphere", "id": "s", "center": [0, 0, 0], "radius": -0.1}, "radius"),
        ({"kind": "sphere", "id": "s", "center": [0, 0, 0], "radius": 0}, "radius"),
        ({"kind": "sphere", "id": "s", "center": [float("nan"), 0, 0], "radius": 0.1}, "finite"),
        ({"kind": "sphere", "id": "s", "center": [0, 0], "radius": 0.1}, "3 numbers"),
        (
            {"kind": "bar", "id": "b", "start": [0, 0, 0], "end": [0, 0, float("inf")], "radius": 0.1},
            "finite",
        ),
        ({"kind": "bar", "id": "b", "start": [0, 0, 0], "end": [0, 0, 1], "radius": "thick"}, "radius"),
        ({"kind": "box", "id": "x", "center": [0, 0, 0], "half_extents": [1, -1, 1]}, "half_extents"),
        (
            {
                "kind": "box",
                "id": "x",
                "center": [0, 0, 0],
                "half_extents": [1, 1, 1],
                "rotation_wxyz": [0, 0, 0, 0],
            },
            "non-zero",
        ),
        ({"kind": "ground", "height": float("nan")}, "finite"),
        ({"kind": "cone", "id": "c"}, "unknown prop kind 'cone'; valid kinds: sphere, bar, box, ground"),
        ({"id": "c"}, "unknown prop kind None"),
        ({"kind": "sphere", "id": "s", "center": [0, 0, 0]}, "needs the field"),
        ({"kind": "sphere", "id": "s", "center": [0, 0, 0], "radius": 1, "colour": "red"}, "unknown field"),
        ({"kind": "sphere", "id": "", "center": [0, 0, 0], "radius": 1}, "id"),
    ],
)
def test_bad_props_raise_motion_value_error(data, match):
    with pytest.raises(MotionValueError, match=match.replace("(", r"\(").replace(")", r"\)")):
        prop_from_dict(data)


def test_bad_props_direct_construction():
    with pytest.raises(MotionValueError, match="radius"):
        Sphere("s", (0, 0, 0), -1.0)
    with pytest.raises(MotionValueError, match="finite"):
        Bar("b", (0, 0, np.nan), (0, 0, 1), 0.1)
    with pytest.raises(MotionValueError, match="mapping"):
        prop_from_dict(["sphere"])

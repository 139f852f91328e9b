"""Contact checks over a whole motion: self-penetration, props, ground — all frames × pairs at once.

:func:`check_contacts` places the humanoid's capsules in the world for every frame and measures, in
closed form (:mod:`.geometry`):

* every checked segment pair (all pairs whose :class:`~.body.Allowance` is finite: 78 of the 91 for
  14 segments) — signed gap between the capsules and the penetration depth *beyond the allowance*;
* every segment against every prop (sphere: point–segment; bar: segment–segment; box: exact
  segment–box signed distance; ground: lowest capsule point);
* every segment against the ground (the :class:`~.props.Ground` among the props, else ``z = 0``).

Signed gaps are surface-to-surface distances [m]: positive = apart, negative = overlapping.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidJointName, MotionValueError
from ..humanoid import Humanoid, humanoid_of
from ..motion import Motion
from .body import Allowance, BodyGeometry
from .geometry import closest_parameters, point_segment, segment_box, segment_segment
from .props import Bar, Box, Ground, Prop, Sphere, check_props

__all__ = ["MIN_DEPTH", "CollisionScene", "ContactReport", "check_contacts", "frame_runs"]

Array = NDArray[np.float64]
_FEET = ("r_foot", "l_foot")

#: Depth [m] below which a penetration is rounding, not reported (a foot resting on the ground at
#: rest is at 1e-17 m; constrained edits stop within 1e-9 m of contact).
MIN_DEPTH = 1e-6


def frame_runs(mask: NDArray[np.bool_]) -> list[list[int]]:
    """Runs of True in a (F,) mask as inclusive ``[first, last]`` frame pairs."""
    m = np.asarray(mask, dtype=bool).astype(np.int8)
    edges = np.diff(np.concatenate(([0], m, [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[int(a), int(b)] for a, b in zip(starts, ends, strict=True)]


#: Frames per block of the self-collision kernel: its temporaries stay in the CPU cache.
_BLOCK = 128
#: Frames per box of the broad phase (:func:`self_depths`): each segment's axis is bounded by one
#: box over this many frames (8 frames at 120 Hz: 1/15 s of the motion).
_SWEEP = 8
#: Frames per block of the broad phase's boxes (a multiple of :data:`_SWEEP`).
_BOX_ROWS = 512


def _dot3(u: Array, v: Array) -> Array:
    """``u·v`` of component-major arrays (3, ...), summed in the order x, y, z."""
    out = u[0] * v[0]
    out += u[1] * v[1]
    out += u[2] * v[2]
    return out


def _pair_gaps(
    da: Array, db: Array, r: Array, len2a: Array, len2b: Array, radii: Array
) -> tuple[Array, Array, Array]:
    """Ericson's closest points of segment pairs, component-major: axes ``da, db`` (3, ...),
    ``r = x0a − x0b`` (3, ...; overwritten), squared lengths ``len2a, len2b`` (...) and radius sums
    ``radii`` (broadcast to ...) [m] → signed gaps [m] and parameters ``s, t`` (...).

    Every operation is elementwise, so a pair-frame gets the same bits whatever else is computed
    with it: the full kernel (:func:`self_gaps`) and the broad phase's exact pass
    (:func:`self_depths`) agree bit for bit.
    """
    s, t = closest_parameters(len2a, _dot3(da, db), _dot3(da, r), len2b, _dot3(db, r))
    r += s * da
    r -= t * db
    gap = np.sqrt(_dot3(r, r))
    gap -= radii
    return gap, s, t


def _self_block(x0: Array, d: Array, radius: Array, ia: NDArray[np.int64], ib: NDArray[np.int64]):
    """The kernel on one block, component- and segment-major: ``x0, d`` (3, S, n) → (P, n) arrays."""
    len2 = _dot3(d, d)
    r = x0[:, ia]
    r -= x0[:, ib]
    return _pair_gaps(d[:, ia], d[:, ib], r, len2[ia], len2[ib], (radius[ia] + radius[ib])[:, None])


def self_gaps(
    p0: Array, p1: Array, radius: Array, ia: NDArray[np.int64], ib: NDArray[np.int64]
) -> tuple[Array, Array, Array]:
    """Signed capsule gaps (F, P) [m] and closest-point parameters ``s, t`` (F, P) of segment pairs.

    Parameters
    ----------
    p0, p1 : ndarray, shape (F, S, 3)
        Capsule axis ends [m].
    radius : ndarray, shape (S,) [m]
    ia, ib : ndarray of int, shape (P,)
        The pairs ``(ia[k], ib[k])``.

    Notes
    -----
    Ericson's closest points (:func:`.geometry.closest_parameters`) on all pairs × frames at once,
    in blocks of :data:`_BLOCK` frames, with component- and segment-major arrays (gathering the
    pairs copies contiguous rows) and per-segment dot products computed once: a few dozen array
    operations per block whose temporaries fit in the cache. The results are written pair-major
    and returned as (F, P) views of them (transposed, not C-contiguous).
    """
    n = p0.shape[0]
    gap, s, t = (np.empty((ia.size, n)) for _ in range(3))
    x0_all = np.ascontiguousarray(np.moveaxis(p0, 0, -1).transpose(1, 0, 2))  # (3, S, F)
    d_all = np.ascontiguousarray(np.moveaxis(p1, 0, -1).transpose(1, 0, 2))
    d_all -= x0_all
    for i in range(0, n, _BLOCK):
        blk = slice(i, i + _BLOCK)
        gap[:, blk], s[:, blk], t[:, blk] = _self_block(x0_all[:, :, blk], d_all[:, :, blk], radius, ia, ib)
    return gap.T, s.T, t.T


def self_depths(
    p0: Array, p1: Array, radius: Array, ia: NDArray[np.int64], ib: NDArray[np.int64], allowance: Array
) -> Array:
    """Penetration depths beyond the allowances (F, P) [m]: ``max(−gap − allowance, 0)`` of
    :func:`self_gaps`' gaps, bit for bit, with the exact kernel run only where a pair may be that deep.

    Parameters
    ----------
    p0, p1 : ndarray, shape (F, S, 3)
        Capsule axis ends [m].
    radius : ndarray, shape (S,) [m]
    ia, ib : ndarray of int, shape (P,)
    allowance : ndarray, shape (P,)
        The overlap [m] each pair may have (finite, >= 0).

    Notes
    -----
    Broad phase: per run of :data:`_SWEEP` frames, each segment's axis lies in the axis-aligned box
    of its ends over those frames. Two axes are at least as far apart as their boxes, so a pair
    whose box distance minus its radii is at least ``margin − allowance`` has depth exactly 0 on
    those frames: computing its gap could not give more than −allowance. ``margin`` (1e-9 of the
    largest coordinate, at least 1 nm) is a million times the rounding of either computation.
    The other pair-frames (about 6 % on a walk) get :func:`_pair_gaps`, the full kernel's own
    elementwise arithmetic, so their depths are its bits; the pair-frames of a NaN coordinate, and
    every pair-frame of a motion with an infinite one, are left to the kernel too.
    """
    return dense_depths(self_depth_cells(p0, p1, radius, ia, ib, allowance), (p0.shape[0], ia.size))


def dense_depths(cells: tuple[NDArray[np.int64], NDArray[np.int64], Array], shape: tuple[int, int]) -> Array:
    """Depths (F, P) [m] from measured cells ``(frames, pair columns, depths)`` (m,) each: those
    depths there, 0 elsewhere."""
    f, k, d = cells
    depth = np.zeros(shape)
    depth[f, k] = d
    return depth


def self_depth_cells(
    p0: Array, p1: Array, radius: Array, ia: NDArray[np.int64], ib: NDArray[np.int64], allowance: Array
) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
    """The pair-frames :func:`self_depths` measures (:func:`broad_phase`), frames ``f`` and pair
    columns ``k`` (m,), each once, and their depths (m,) [m]: :func:`self_depths` is 0 everywhere
    else and these values at ``(f, k)``."""
    nseg = p0.shape[1]
    f, k = broad_phase(p0, p1, radius, ia, ib, allowance)
    if k.size == 0:
        return f, k, np.zeros(0)
    ends0, ends1 = p0.reshape(-1, 3), p1.reshape(-1, 3)
    at_a, at_b = f * nseg + ia[k], f * nseg + ib[k]  # (m,) rows of the flattened (F·S, 3)
    x0a, x0b, da, db = (
        np.ascontiguousarray(np.take(e, at, axis=0).T)  # (3, m), component-major
        for e, at in ((ends0, at_a), (ends0, at_b), (ends1, at_a), (ends1, at_b))
    )
    da -= x0a
    db -= x0b
    x0a -= x0b  # r = x0a − x0b
    gap, _, _ = _pair_gaps(da, db, x0a, _dot3(da, da), _dot3(db, db), radius[ia[k]] + radius[ib[k]])
    return f, k, np.maximum(-gap - allowance[k], 0.0)


def broad_phase(
    p0: Array, p1: Array, radius: Array, ia: NDArray[np.int64], ib: NDArray[np.int64], allowance: Array
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The pair-frames :func:`self_depths` measures exactly: frames ``f`` and pair columns ``k``
    (m,) where the box bound cannot show that the pair is no deeper than its allowance (arguments
    as :func:`self_depths`); every other pair-frame has depth 0."""
    n = p0.shape[0]
    if n == 0 or ia.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    bound = _box_bounds(p0, p1, ia, ib) - (radius[ia] + radius[ib])  # (runs, P) [m]
    scale = max(np.max(p0), -np.min(p0), np.max(p1), -np.min(p1))
    if not np.isfinite(scale):  # a NaN or infinite coordinate: measure everything
        bound[:] = -np.inf
    margin = 1e-9 * max(1.0, float(scale))
    run, k = np.nonzero(~(bound >= margin - allowance))
    f = (run[:, None] * _SWEEP + np.arange(_SWEEP)).ravel()
    k = np.repeat(k, _SWEEP)
    keep = f < n
    return f[keep], k[keep]


def _box_bounds(p0: Array, p1: Array, ia: NDArray[np.int64], ib: NDArray[np.int64]) -> Array:
    """Distance (runs, P) [m] between the axis-aligned boxes of two segments' axes over each run of
    :data:`_SWEEP` frames (the last run may be shorter), from the ends (F, S, 3): a lower bound of
    the distance between the axes on each of those frames. Computed in blocks of :data:`_BOX_ROWS`
    frames, whose temporaries stay in the cache."""
    n, nseg = p0.shape[:2]
    out = np.empty((-(-n // _SWEEP), ia.size))
    for i in range(0, n, _BOX_ROWS):
        a, b = p0[i : i + _BOX_ROWS], p1[i : i + _BOX_ROWS]
        low, high = np.minimum(a, b), np.maximum(a, b)
        rows = a.shape[0]
        full = rows - rows % _SWEEP
        lo = low[:full].reshape(-1, _SWEEP, nseg, 3).min(axis=1)  # (runs, S, 3)
        hi = high[:full].reshape(-1, _SWEEP, nseg, 3).max(axis=1)
        if full < rows:
            lo = np.concatenate((lo, low[full:].min(axis=0, keepdims=True)))
            hi = np.concatenate((hi, high[full:].max(axis=0, keepdims=True)))
        lo, hi = lo.transpose(2, 1, 0), hi.transpose(2, 1, 0)  # (3, S, runs) views
        sep = np.maximum(lo[:, ia] - hi[:, ib], lo[:, ib] - hi[:, ia])  # (3, P, runs)
        np.maximum(sep, 0.0, out=sep)
        out[i // _SWEEP : i // _SWEEP + lo.shape[2]] = np.sqrt(_dot3(sep, sep)).T
    return out


def prop_gaps(prop: Prop, p0: Array, p1: Array, radius: Array) -> Array:
    """Signed gaps (F, S) [m] between every capsule and one prop."""
    if isinstance(prop, Sphere):
        d, _, _ = point_segment(np.asarray(prop.center), p0, p1)
        return d - prop.radius - radius
    if isinstance(prop, Bar):
        d = segment_segment(p0, p1, np.asarray(prop.start), np.asarray(prop.end)).distance
        return d - prop.radius - radius
    if isinstance(prop, Box):
        signed, _, _ = segment_box(
            p0, p1, np.asarray(prop.center), np.asarray(prop.rotation_wxyz), np.asarray(prop.half_extents)
        )
        return signed - radius
    if isinstance(prop, Ground):
        return np.minimum(p0[..., 2], p1[..., 2]) - radius - prop.height
    raise MotionValueError(f"not a prop: {prop!r}")  # pragma: no cover - check_props filters


@dataclass(frozen=True, eq=False)
class CollisionScene:
    """What to check a motion against: the body, its allowance matrix, the props and the ground.

    Build with :meth:`build`; :meth:`measure` is the vectorised kernel behind :func:`check_contacts`
    and the constraint-aware edits.
    """

    body: BodyGeometry
    allowance: Allowance
    props: tuple[Prop, ...]
    ground: Ground

    @classmethod
    def build(
        cls,
        motion: Motion,
        props: Iterable[Any] = (),
        *,
        model: Humanoid | None = None,
        allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
    ) -> CollisionScene:
        model = humanoid_of(motion, model)
        body = BodyGeometry.from_humanoid(model)
        if allowance is None or isinstance(allowance, Mapping):
            allowance = Allowance.from_rest(model, overrides=allowance or None)
        elif not isinstance(allowance, Allowance):
            raise MotionValueError(
                f"allowance must be an Allowance or a mapping, got {type(allowance).__name__}"
            )
        if allowance.segments != body.segments:
            raise MotionValueError("the allowance matrix is for other segments than the motion's")
        props = check_props(props)
        ground = next((p for p in props if isinstance(p, Ground)), Ground())
        return cls(body, allowance, props, ground)

    @property
    def pair_names(self) -> tuple[tuple[str, str], ...]:
        ia, ib = self.allowance.checked
        return tuple((self.body.segments[i], self.body.segments[j]) for i, j in zip(ia, ib, strict=True))

    def measure(self, motion: Motion, *, self_collision: bool = True) -> dict[str, Any]:
        """Signed gaps of ``motion``: ``self`` (F, P), ``s``/``t`` (F, P), ``props`` {id: (F, S)},
        ``ground`` (F, S), and the capsule ends ``p0``/``p1`` (F, S, 3)."""
        p0, p1 = self.body.capsules(motion)
        r = self.body.radius
        ia, ib = self.allowance.checked
        out: dict[str, Any] = {"p0": p0, "p1": p1}
        if self_collision and ia.size:
            out["self"], out["s"], out["t"] = self_gaps(p0, p1, r, ia, ib)
        else:
            shape = (motion.num_frames, ia.size)
            out["self"], out["s"], out["t"] = np.full(shape, np.inf), np.zeros(shape), np.zeros(shape)
        out["props"] = {p.id: prop_gaps(p, p0, p1, r) for p in self.props}
        out["ground"] = prop_gaps(self.ground, p0, p1, r)
        return out

    def self_depth(self, gap: Array) -> Array:
        """Penetration depth beyond the allowance (F, P) [m] from signed gaps."""
        ia, ib = self.allowance.checked
        return np.maximum(-gap - self.allowance.matrix[ia, ib], 0.0)

    def self_depth_cells(self, p0: Array, p1: Array) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
        """The penetration depths beyond the allowances of capsule ends ``p0, p1`` (F, S, 3) where
        they can be deep: frames, pair columns and depths (m,) each (:func:`self_depth_cells`)."""
        ia, ib = self.allowance.checked
        return self_depth_cells(p0, p1, self.body.radius, ia, ib, self.allowance.matrix[ia, ib])


@dataclass(frozen=True, eq=False)
class ContactReport:
    """Contacts of a motion, per frame. Depths are ≥ 0 [m]; 0 = none.

    Attributes
    ----------
    segments : tuple of str, length S
    pairs : tuple of (str, str), length P
        The checked segment pairs (parent–child pairs and other excluded pairs are not in it).
    self_gap : ndarray, shape (F, P)
        Signed gap between the two capsules [m] (negative = overlap); measured on first access
        (:attr:`self_depth` needs it only where a pair is close).
    self_depth : ndarray, shape (F, P)
        Penetration depth beyond the allowance [m]; filled in on first access from the pair-frames
        the broad phase measured (the summaries below read those alone).
    allowance : ndarray, shape (P,)
        The overlap each pair is allowed [m].
    prop_gap, prop_depth : mapping of prop id -> ndarray (F, S)
        Signed gap to / penetration depth into each prop [m].
    ground_gap, ground_depth : ndarray, shape (F, S)
        Lowest capsule point above the ground [m] (negative = below) / depth below it.
    touching : mapping of prop id -> ndarray of bool (F,)
        Some segment is within ``contact_tol`` of the prop (or in it): the editor colours these.
    props : tuple of props
    ground : Ground
        The ground used (the Ground prop, else ``z = 0``).
    contact_tol : float [m]
    fps : float [Hz]
    """

    segments: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    allowance: Array
    prop_gap: Mapping[str, Array]
    prop_depth: Mapping[str, Array]
    ground_gap: Array
    ground_depth: Array
    touching: Mapping[str, NDArray[np.bool_]]
    props: tuple[Prop, ...]
    ground: Ground
    contact_tol: float
    fps: float
    _p0: Array
    _p1: Array
    _radius: Array
    _checked: tuple[NDArray[np.int64], NDArray[np.int64]]
    _self_cells: tuple[NDArray[np.int64], NDArray[np.int64], Array]

    @property
    def self_depth_cells(self) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
        """The pair-frames the broad phase measured: frames, pair columns and depths (m,) [m], each
        pair-frame once (read-only); :attr:`self_depth` is these depths there and 0 elsewhere."""
        return self._self_cells

    @cached_property
    def self_depth(self) -> Array:
        depth = dense_depths(self._self_cells, (self.num_frames, len(self.pairs)))
        depth.setflags(write=False)  # the report is a value
        return depth

    def _hits(self, min_depth: float) -> tuple[NDArray[np.int64], NDArray[np.int64], Array] | None:
        """The measured cells deeper than ``min_depth`` [m], sorted by pair column then frame; None
        when the dense :attr:`self_depth` is needed (a negative ``min_depth``: unmeasured cells,
        depth 0, exceed it; a NaN depth, which a column's max returns)."""
        f, k, d = self._self_cells
        if not min_depth >= 0.0 or np.isnan(d).any():
            return None
        hit = d > min_depth
        f, k, d = f[hit], k[hit], d[hit]
        order = np.lexsort((f, k))
        return f[order], k[order], d[order]

    @cached_property
    def _closest(self) -> tuple[Array, Array, Array]:
        """Gaps and closest-point parameters ``s, t`` (F, P) of the checked pairs (:func:`self_gaps`),
        read-only, computed on first access."""
        ia, ib = self._checked
        if ia.size:
            out = self_gaps(self._p0, self._p1, self._radius, ia, ib)
        else:
            shape = (self.num_frames, 0)
            out = np.full(shape, np.inf), np.zeros(shape), np.zeros(shape)
        for a in out:
            if a.base is not None:
                a.base.setflags(write=False)
            a.setflags(write=False)  # the report is a value
        return out

    @property
    def self_gap(self) -> Array:
        return self._closest[0]

    @property
    def num_frames(self) -> int:
        return self.ground_gap.shape[0]

    @property
    def capsule_ends(self) -> tuple[Array, Array]:
        """The capsules' axis ends ``p0, p1`` (F, S, 3) [m] in the world, as checked."""
        return self._p0, self._p1

    def penetrating_pairs(
        self, min_depth: float = MIN_DEPTH
    ) -> list[tuple[str, str, NDArray[np.int64], float]]:
        """Pairs that penetrate beyond their allowance by more than ``min_depth`` [m] on some frame
        (default :data:`MIN_DEPTH`, 1 µm: below it is rounding).

        Returns ``(segment_a, segment_b, frames (n,), max_depth [m])``, deepest first.
        """
        cells = self._hits(min_depth)
        if cells is None:
            hit = self.self_depth > min_depth
            cols = np.flatnonzero(hit.any(axis=0))
            depth = self.self_depth
            out = [(*self.pairs[k], np.flatnonzero(hit[:, k]), float(depth[:, k].max())) for k in cols]
            return sorted(out, key=lambda x: -x[3])
        f, k, d = cells  # a hit column's max is its deepest hit (> min_depth >= 0, the rest is less)
        if k.size == 0:
            return []
        starts = np.flatnonzero(np.diff(k, prepend=-1))
        stops = np.append(starts[1:], k.size)
        runs = zip(starts, stops, strict=True)
        out = [(*self.pairs[int(k[a])], f[a:b], float(d[a:b].max())) for a, b in runs]
        return sorted(out, key=lambda x: -x[3])

    def prop_penetrations(
        self, min_depth: float = MIN_DEPTH
    ) -> list[tuple[str, str, NDArray[np.int64], float]]:
        """``(prop_id, segment, frames, max_depth [m])`` for segments inside props, deepest first."""
        out = []
        for pid, depth in self.prop_depth.items():
            hit = depth > min_depth
            for k in np.flatnonzero(hit.any(axis=0)):
                out.append((pid, self.segments[k], np.flatnonzero(hit[:, k]), float(depth[:, k].max())))
        return sorted(out, key=lambda x: -x[3])

    def ground_penetrations(self, min_depth: float = MIN_DEPTH) -> list[tuple[str, NDArray[np.int64], float]]:
        """``(segment, frames, max_depth [m])`` for segments below the ground, deepest first."""
        hit = self.ground_depth > min_depth
        out = [
            (self.segments[k], np.flatnonzero(hit[:, k]), float(self.ground_depth[:, k].max()))
            for k in np.flatnonzero(hit.any(axis=0))
        ]
        return sorted(out, key=lambda x: -x[2])

    @property
    def foot_clearance(self) -> dict[str, Array]:
        """Lowest point of each foot capsule above the ground (F,) [m]: > 0 floating, < 0 below."""
        return {f: self.ground_gap[:, self.segments.index(f)] for f in _FEET if f in self.segments}

    def witness_points(self, a: str, b: str) -> tuple[Array, Array]:
        """Closest points (F, 3) [m] on the axes of the capsules of segments ``a`` and ``b``.

        The penetration normal is ``(pb − pa) / |pb − pa|``; depth ``r_a + r_b − |pb − pa|``.
        """
        key = (a, b) if (a, b) in self.pairs else (b, a)
        if key not in self.pairs:
            names = [f"{x}|{y}" for x, y in self.pairs]
            raise InvalidJointName(f"{a}|{b}", names, "checked segment pair")
        k = self.pairs.index(key)
        i, j = self.segments.index(key[0]), self.segments.index(key[1])
        _, s, t = self._closest
        pa = self._p0[:, i] + s[:, k, None] * (self._p1[:, i] - self._p0[:, i])
        pb = self._p0[:, j] + t[:, k, None] * (self._p1[:, j] - self._p0[:, j])
        return (pa, pb) if key == (a, b) else (pb, pa)

    @property
    def any_penetration(self) -> bool:
        """Any self-, prop or ground penetration deeper than :data:`MIN_DEPTH` on any frame."""
        return bool(
            (self._self_cells[2] > MIN_DEPTH).any()
            or any((d > MIN_DEPTH).any() for d in self.prop_depth.values())
            or (self.ground_depth > MIN_DEPTH).any()
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: frame ranges (inclusive) and maximum depths [m], no per-frame arrays."""
        return {
            "frames": self.num_frames,
            "fps": self.fps,
            "contact_tol_m": self.contact_tol,
            "checked_pairs": len(self.pairs),
            "self_penetration": [
                {
                    "segments": [a, b],
                    "frames": frame_runs(np.isin(np.arange(self.num_frames), f)),
                    "max_depth_m": d,
                }
                for a, b, f, d in self.penetrating_pairs()
            ],
            "props": {
                p.id: {
                    **p.to_dict(),
                    "touching_frames": frame_runs(self.touching[p.id]),
                    "penetration": [
                        {
                            "segment": s,
                            "frames": frame_runs(np.isin(np.arange(self.num_frames), f)),
                            "max_depth_m": d,
                        }
                        for pid, s, f, d in self.prop_penetrations()
                        if pid == p.id
                    ],
                }
                for p in self.props
            },
            "ground": {
                "height_m": self.ground.height,
                "penetration": [
                    {
                        "segment": s,
                        "frames": frame_runs(np.isin(np.arange(self.num_frames), f)),
                        "max_depth_m": d,
                    }
                    for s, f, d in self.ground_penetrations()
                ],
                "foot_clearance_min_m": {k: float(v.min()) for k, v in self.foot_clearance.items()},
                "foot_clearance_max_m": {k: float(v.max()) for k, v in self.foot_clearance.items()},
            },
        }

    def __str__(self) -> str:
        n = self.num_frames
        lines = [f"contacts over {n} frames ({len(self.pairs)} segment pairs, {len(self.props)} props):"]
        pen = self.penetrating_pairs()
        if not pen:
            lines.append("  self-penetration: none beyond the allowances")
        for a, b, f, d in pen[:8]:
            lines.append(
                f"  {a} × {b}: {d * 1000:.1f} mm beyond its allowance on {len(f)} frame(s), first {int(f[0])}"
            )
        if len(pen) > 8:
            lines.append(f"  ... and {len(pen) - 8} more pairs")
        for p in self.props:
            t = self.touching[p.id]
            pp = [x for x in self.prop_penetrations() if x[0] == p.id]
            deep = f", deepest {pp[0][1]} {pp[0][3] * 1000:.1f} mm" if pp else ""
            lines.append(f"  {p.kind} {p.id!r}: touched on {int(t.sum())} frame(s){deep}")
        gp = self.ground_penetrations()
        if gp:
            s, f, d = gp[0]
            lines.append(
                f"  ground: {len(gp)} segment(s) below z = {self.ground.height:g} m, deepest "
                f"{s} {d * 1000:.1f} mm on {len(f)} frame(s)"
            )
        else:
            lines.append(f"  ground: nothing below z = {self.ground.height:g} m")
        return "\n".join(lines)


def check_contact_tol(contact_tol: Any) -> float:
    """``contact_tol`` as a finite distance >= 0 [m]; MotionValueError otherwise."""
    try:
        tol = float(contact_tol)
    except (TypeError, ValueError):
        raise MotionValueError(f"contact_tol must be a distance [m], got {contact_tol!r}") from None
    if not np.isfinite(tol) or tol < 0:
        raise MotionValueError(f"contact_tol must be a finite distance >= 0 [m], got {contact_tol!r}")
    return tol


def check_contacts(
    motion: Motion,
    props: Iterable[Any] = (),
    *,
    model: Humanoid | None = None,
    contact_tol: float = 0.005,
    allowance: Allowance | Mapping[tuple[str, str], float | None] | None = None,
) -> ContactReport:
    """Self-penetration, prop contact and ground penetration of a motion, every frame.

    Parameters
    ----------
    motion : Motion
        On the humanoid (``motionsphere.to_humanoid`` maps other skeletons).
    props : iterable of Sphere, Bar, Box, Ground (or their dicts)
        External props; the Ground among them (at most one) sets the ground height (default 0).
    model : Humanoid, optional
        Gives the capsules; default the humanoid in ``motion.metadata`` (variant, height).
    contact_tol : float
        A prop counts as touched when a capsule is within this distance of it [m].
    allowance : Allowance or mapping, optional
        The allowance matrix (default :meth:`Allowance.from_rest`), or overrides of it
        ``{(seg_a, seg_b): metres or None}``.

    Returns
    -------
    ContactReport
    """
    tol = check_contact_tol(contact_tol)
    scene = CollisionScene.build(motion, props, model=model, allowance=allowance)
    key = ("check_contacts", humanoid_of(motion, model), scene.allowance, scene.props, tol)
    try:
        hash(key)
    except TypeError:  # a prop that cannot be hashed: measure every time
        return _check_contacts(motion, scene, tol)
    # the report is a value: the same motion, props and body give it
    return motion.memo(key, lambda: _check_contacts(motion, scene, tol))


def _check_contacts(motion: Motion, scene: CollisionScene, tol: float) -> ContactReport:
    p0, p1 = scene.body.capsules(motion)
    r = scene.body.radius
    ia, ib = scene.allowance.checked
    prop_gap = {p.id: prop_gaps(p, p0, p1, r) for p in scene.props}
    depth = {k: np.maximum(-g, 0.0) for k, g in prop_gap.items()}
    touching = {k: (g <= tol).any(axis=1) for k, g in prop_gap.items()}
    ground = prop_gaps(scene.ground, p0, p1, r)
    cells, ground_depth = scene.self_depth_cells(p0, p1), np.maximum(-ground, 0.0)
    arrays = (p0, p1, ground, *cells, ground_depth, *prop_gap.values(), *depth.values())
    for a in (*arrays, *touching.values()):
        a.setflags(write=False)  # the report is a value
    return ContactReport(
        segments=scene.body.segments,
        pairs=scene.pair_names,
        allowance=scene.allowance.matrix[ia, ib],
        prop_gap=MappingProxyType(prop_gap),
        prop_depth=MappingProxyType(depth),
        ground_gap=ground,
        ground_depth=ground_depth,
        touching=MappingProxyType(touching),
        props=scene.props,
        ground=scene.ground,
        contact_tol=tol,
        fps=motion.fps,
        _p0=p0,
        _p1=p1,
        _radius=r,
        _checked=(ia, ib),
        _self_cells=cells,
    )

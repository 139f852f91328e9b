"""The body's collision geometry: a capsule per segment, boxes for hands and soles, the allowance matrix.

Capsules come from the humanoid (``Humanoid.capsules``: radius, and start/end in the segment's own
joint frame, sized by the body variant and height, see ``data/humanoid.toml``). Per frame they are
placed in the world by the motion's global rotations and positions, all frames and segments in one
vectorised call.

Real bodies touch at rest — a thigh against the pelvis, an arm against the chest, soft tissue
that the capsules only approximate — so self-contact is judged against an **allowance matrix**:
the overlap [m] each pair of segments may have before it counts as penetration.
:meth:`Allowance.from_rest` computes the default from the rest pose:

* parent–child pairs (which share a joint: pelvis–thigh, chest–upper arm, upper arm–forearm, ...)
  are not checked (``inf``);
* every other pair may overlap by ``max(0, rest overlap + margin)`` (``margin`` default 1 cm):
  a pair overlapping at rest (the forearms and hands against the pelvis and the thighs of the
  male and female bodies: the capsules are fat) keeps its rest overlap plus the margin, a pair
  that nearly touches at rest (the two thighs, 6 mm apart for the male body) gets what the
  margin leaves of its gap, and every pair further apart than the margin gets 0 (any overlap is
  a penetration). The rule is continuous in the rest gap.

Override any entry with :meth:`Allowance.with_pairs` (``None`` excludes a pair).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._cache import memoized
from ..errors import InvalidJointName, MotionValueError
from ..humanoid import Humanoid, humanoid_of
from ..motion import Motion
from ..rotations import quat_apply
from ..skeleton import frozen_array
from .geometry import segment_segment

__all__ = ["Allowance", "BodyGeometry", "DEFAULT_MARGIN", "body_boxes"]

Array = NDArray[np.float64]

#: Extra overlap [m] allowed beyond the rest overlap for pairs that touch at rest.
DEFAULT_MARGIN = 0.01
#: Frames per block of :meth:`BodyGeometry.capsules`.
_ROWS = 1024


@dataclass(frozen=True, eq=False)
class BodyGeometry:
    """Capsules of the humanoid's segments in their joint frames.

    Attributes
    ----------
    segments : tuple of str, length S
    radius : ndarray, shape (S,) [m]
    start, end : ndarray, shape (S, 3) [m]
        Capsule axis ends in each segment's frame.
    parents : ndarray of int, shape (S,)
    """

    segments: tuple[str, ...]
    radius: Array
    start: Array
    end: Array
    parents: NDArray[np.int64]

    @classmethod
    def from_humanoid(cls, model: Humanoid) -> BodyGeometry:
        caps = model.capsules
        return cls(
            tuple(c.segment for c in caps),
            frozen_array([c.radius for c in caps]),
            frozen_array([c.start for c in caps]),
            frozen_array([c.end for c in caps]),
            frozen_array(model.skeleton.parents, np.int64),
        )

    def index(self, name: str) -> int:
        try:
            return self.segments.index(name)
        except ValueError:
            raise InvalidJointName(name, self.segments, "segment") from None

    def capsules(self, motion: Motion) -> tuple[Array, Array]:
        """World capsule ends per frame: ``p0, p1`` of shape (F, S, 3) [m].

        ``g_pos + quat_apply(g_rot, start)`` (and ``end``), in blocks of :data:`_ROWS` frames whose
        temporaries stay in the CPU cache (elementwise: the same bits, three times faster on a
        long motion).
        """
        g_rot, g_pos = np.asarray(motion.global_rotations), np.asarray(motion.global_positions)
        p0, p1 = np.empty(g_pos.shape), np.empty(g_pos.shape)
        for i in range(0, g_pos.shape[0], _ROWS):
            q, x = g_rot[i : i + _ROWS], g_pos[i : i + _ROWS]
            np.add(x, quat_apply(q, self.start), out=p0[i : i + _ROWS])
            np.add(x, quat_apply(q, self.end), out=p1[i : i + _ROWS])
        return p0, p1

    def rest_capsules(self, model: Humanoid) -> tuple[Array, Array]:
        """Capsule ends (S, 3) in the rest pose [m]."""
        p0, p1 = self.capsules(model.rest_motion(1))
        return p0[0], p1[0]

    @cached_property
    def adjacent(self) -> NDArray[np.bool_]:
        """(S, S) True for parent–child pairs."""
        n = len(self.segments)
        adj = np.zeros((n, n), dtype=bool)
        for i, p in enumerate(self.parents):
            if p >= 0:
                adj[i, p] = adj[p, i] = True
        return adj


@dataclass(frozen=True, eq=False)
class Allowance:
    """Overlap [m] each pair of segments may have before it counts as penetrating.

    Attributes
    ----------
    segments : tuple of str, length S
    matrix : ndarray, shape (S, S)
        Symmetric; ``inf`` = the pair is never checked. The diagonal is ``inf``.
    margin : float
        The margin the defaults were computed with [m] (for reports).
    """

    segments: tuple[str, ...]
    matrix: Array
    margin: float = DEFAULT_MARGIN

    def __post_init__(self) -> None:
        m = np.array(self.matrix, dtype=np.float64)
        n = len(self.segments)
        if m.shape != (n, n):
            raise MotionValueError(f"the allowance matrix must be ({n}, {n}), got {m.shape}")
        if np.isnan(m).any() or (m < 0).any():
            raise MotionValueError("allowances must be >= 0 [m] (inf excludes a pair)")
        m = np.minimum(m, m.T)
        np.fill_diagonal(m, np.inf)
        object.__setattr__(self, "matrix", frozen_array(m))

    @classmethod
    def from_rest(
        cls,
        model: Humanoid,
        *,
        margin: float = DEFAULT_MARGIN,
        overrides: Mapping[tuple[str, str], float | None] | None = None,
    ) -> Allowance:
        """The default allowances, from the rest pose (see the module docstring).

        Parameters
        ----------
        model : Humanoid
        margin : float
            Extra overlap [m] granted beyond each pair's rest overlap: the allowance is
            ``max(0, rest overlap + margin)`` (rest overlap < 0 for pairs apart at rest).
        overrides : mapping of (segment, segment) to float or None, optional
            Explicit allowances [m]; ``None`` (or ``inf``) excludes the pair.
        """
        margin = float(margin)
        if not np.isfinite(margin) or margin < 0:
            raise MotionValueError(f"margin must be a finite number >= 0 [m], got {margin!r}")
        return _rest_allowance(model, margin).with_pairs(overrides or {})

    def with_pairs(self, overrides: Mapping[tuple[str, str], float | None]) -> Allowance:
        """A copy with some pairs changed; ``None`` or ``inf`` excludes a pair."""
        if not overrides:
            return self
        m = np.array(self.matrix)
        for key, value in overrides.items():
            try:
                a, b = key
            except (TypeError, ValueError):
                raise MotionValueError(f"allowance keys are (segment, segment) pairs, got {key!r}") from None
            i, j = self.index(a), self.index(b)
            if i == j:
                raise MotionValueError(f"an allowance needs two different segments, got {key!r}")
            v = np.inf if value is None else float(value)
            if np.isnan(v) or v < 0:
                raise MotionValueError(f"allowance for {a}–{b} must be >= 0 [m] or None, got {value!r}")
            m[i, j] = m[j, i] = v
        return Allowance(self.segments, m, self.margin)

    def index(self, name: str) -> int:
        try:
            return self.segments.index(name)
        except ValueError:
            raise InvalidJointName(str(name), self.segments, "segment") from None

    def __getitem__(self, pair: tuple[str, str]) -> float:
        a, b = pair
        return float(self.matrix[self.index(a), self.index(b)])

    @cached_property
    def checked(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Indices ``(ia, ib)`` (P,) of the checked pairs (finite allowance), ``ia < ib``, row-major."""
        iu, ju = np.triu_indices(len(self.segments), 1)
        keep = np.isfinite(self.matrix[iu, ju])
        return iu[keep].astype(np.int64), ju[keep].astype(np.int64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the margin and every checked pair with a non-zero allowance, and the excluded pairs."""
        iu, ju = np.triu_indices(len(self.segments), 1)
        v = self.matrix[iu, ju]
        return {
            "margin_m": self.margin,
            "allowed_overlap_m": {
                f"{self.segments[i]}|{self.segments[j]}": float(x)
                for i, j, x in zip(iu, ju, v, strict=True)
                if np.isfinite(x) and x > 0
            },
            "excluded": [
                f"{self.segments[i]}|{self.segments[j]}"
                for i, j, x in zip(iu, ju, v, strict=True)
                if not np.isfinite(x)
            ],
        }


@memoized(16)
def _rest_allowance(model: Humanoid, margin: float) -> Allowance:
    body = BodyGeometry.from_humanoid(model)
    p0, p1 = body.rest_capsules(model)
    n = len(body.segments)
    iu, ju = np.triu_indices(n, 1)
    d = segment_segment(p0[iu], p1[iu], p0[ju], p1[ju]).distance
    overlap = body.radius[iu] + body.radius[ju] - d
    m = np.zeros((n, n))
    m[iu, ju] = np.maximum(overlap + margin, 0.0)
    m[iu, ju] = np.where(body.adjacent[iu, ju], np.inf, m[iu, ju])
    m = m + m.T
    return Allowance(body.segments, m, margin)


def body_boxes(motion: Motion, model: Humanoid | None = None) -> dict[str, tuple[Array, Array, Array]]:
    """Oriented boxes of the hands and the foot soles, per frame.

    The hand box spans the hand capsule (wrist to fingertip), ``1.3 r`` across the palm and ``0.7 r``
    thick; the sole box spans the foot capsule's length from heel to toe, ``1.25 r`` to each side,
    1 cm thick, its bottom where the capsule's bottom is (on the ground at rest). These are
    documented approximations for contact with props and the ground, not anthropometric data.

    Returns
    -------
    dict of segment -> (center (F, 3) [m], rotation_wxyz (F, 4), half_extents (3,) [m])
        For ``r_hand``, ``l_hand``, ``r_foot``, ``l_foot``.
    """
    model = humanoid_of(motion, model)
    out = {}
    g_rot, g_pos = motion.global_rotations, motion.global_positions
    for name in ("r_hand", "l_hand", "r_foot", "l_foot"):
        cap = model.capsule(name)
        j = motion.skeleton.index(name)
        a, b, r = np.asarray(cap.start), np.asarray(cap.end), cap.radius
        if name.endswith("hand"):
            center = 0.5 * (a + b)
            half = np.array([1.3 * r, 0.7 * r, 0.5 * float(np.linalg.norm(b - a)) + r])
        else:
            x0, x1, z0 = a[0] - r, b[0] + r, a[2] - r
            center = np.array([0.5 * (x0 + x1), 0.5 * (a[1] + b[1]), z0 + 0.005])
            half = np.array([0.5 * (x1 - x0), 1.25 * r, 0.005])
        out[name] = (g_pos[:, j] + quat_apply(g_rot[:, j], center), g_rot[:, j].copy(), half)
    return out

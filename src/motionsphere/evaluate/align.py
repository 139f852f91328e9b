"""Aligning a candidate motion with a reference in time and in space, before they are compared.

A synthesized motion and a new capture of the same scenario never share their timing or their
placement, so :func:`motionsphere.compare` first aligns the candidate with the reference:

**In time** (``temporal``), giving for every reference frame ``i`` a (fractional) candidate frame
``j(i)``; the candidate is then sampled there (SLERP of the local rotations, linear root):

``"none"``
    ``j(i) = i``. Both motions must have the same frame rate and number of frames.
``"resample"``
    Uniform time normalisation, ``j(i) = i·(M−1)/(N−1)``: the candidate is stretched to the
    reference's length (frame rates may differ).
``"dtw"``
    Dynamic time warping on per-frame features (:data:`FEATURES`). A candidate at another frame
    rate is first resampled to the reference's rate. The path is searched in a **Sakoe–Chiba
    band** around the diagonal that joins the two motions' first and last frames: cell ``(i, j)``
    is allowed when ``|j − i·(M−1)/(N−1)| ≤ w``, ``w = ceil(band · max(N, M))`` frames (``band``
    a fraction, default 0.1; ``band=1`` is unconstrained), widened when needed so that a path
    always exists. Steps are (1, 0), (0, 1), (1, 1) with equal weight; the cost of a cell is the
    squared Euclidean distance of the two frames' features. Where the path matches a reference
    frame with several candidate frames, ``j(i)`` is their mean. The band makes the cost
    O(N·w) in time and memory (one byte per band cell for the back-pointers, two rows of costs).

**In space** (``spatial``), a rotation about the vertical (world Z) and a translation applied to
the whole candidate after the temporal alignment:

``"none"``
    As recorded.
``"start"``
    The candidate's first aligned frame is put on the reference's: the root's heading (the
    rotation about Z of ``G_ref,root(0) ⊗ G_cand,root(0)⁻¹``) and horizontal root position; height
    is kept, so a height difference remains an error.
``"best"``
    The yaw and horizontal translation minimising the summed squared horizontal distance of every
    compared joint over every frame (2-D Procrustes, closed form).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MotionValueError
from ..motion import Motion
from ..rotations import (
    canonicalize_hemisphere,
    matrix_from_quat,
    quat_apply,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
    quat_slerp,
    swing_twist,
    twist_angle,
)

__all__ = [
    "FEATURES",
    "SPATIAL",
    "TEMPORAL",
    "Alignment",
    "DTWResult",
    "align",
    "dtw",
    "features",
    "heading_free",
    "sample_frames",
    "spatial_transform",
    "transform_motion",
]

Array = NDArray[np.float64]

#: Temporal alignments.
TEMPORAL: tuple[str, ...] = ("none", "resample", "dtw")
#: Spatial alignments.
SPATIAL: tuple[str, ...] = ("none", "start", "best")
#: DTW features: ``"local"`` (parent-relative rotations, the roots without their heading: blind to
#: where the motion is and which way it faces), ``"global"`` (world rotations as recorded) and
#: ``"positions"`` (joint positions from the root, in the root's heading frame [m]).
FEATURES: tuple[str, ...] = ("local", "global", "positions")

_Z = np.array([0.0, 0.0, 1.0])


def _choice(value: Any, valid: Sequence[str], what: str) -> str:
    if value not in valid:
        raise MotionValueError(f"unknown {what} {value!r}; valid: {', '.join(map(repr, valid))}")
    return str(value)


# --- sampling a motion at fractional frames ------------------------------------------------------


def sample_frames(motion: Motion, frames: ArrayLike, *, fps: float | None = None) -> Motion:
    """The motion at fractional frame positions: SLERP of local rotations, linear root.

    Parameters
    ----------
    motion : Motion
    frames : array-like, shape (K,)
        Positions in ``[0, F−1]`` (frame units); integers give the frames exactly.
    fps : float, optional
        Frame rate of the result [Hz]; default the motion's.

    Returns
    -------
    Motion
        K frames on the same skeleton.
    """
    f = np.asarray(frames, dtype=np.float64)
    n = motion.num_frames
    if f.ndim != 1 or f.size == 0:
        raise MotionValueError(f"frames to sample must be a non-empty 1-D array, got shape {f.shape}")
    if not np.isfinite(f).all() or f.min() < -1e-9 or f.max() > n - 1 + 1e-9:
        raise MotionValueError(f"frames to sample must lie in [0, {n - 1}]")
    f = np.clip(f, 0.0, n - 1)
    lo = np.minimum(np.floor(f).astype(np.int64), n - 1)
    hi = np.minimum(lo + 1, n - 1)
    u = f - lo
    exact = u == 0.0
    q = canonicalize_hemisphere(np.asarray(motion.local_rotations), axis=0)
    rot = quat_slerp(q[lo], q[hi], u[:, None])
    rot[exact] = q[lo[exact]]
    root = np.asarray(motion.root_positions)
    pos = root[lo] + u[:, None] * (root[hi] - root[lo])
    trans = None
    if motion.joint_translations is not None:
        t = np.asarray(motion.joint_translations)
        trans = t[lo] + u[:, None, None] * (t[hi] - t[lo])
    return motion.replace(
        fps=motion.fps if fps is None else fps,
        root_positions=pos,
        local_rotations=rot,
        joint_translations=trans,
    )


# --- features --------------------------------------------------------------------------------------


def heading_free(q: ArrayLike) -> Array:
    """World rotations (..., 4) with their heading (the rotation about world Z, applied last) removed.

    ``q = yaw ⊗ tilt`` with ``yaw`` about Z; returns ``tilt``.
    """
    q = np.asarray(q, dtype=np.float64)
    swing, _ = swing_twist(quat_conjugate(q), _Z)  # q⁻¹ = swing ⊗ twist_z → q = twist_z⁻¹ ⊗ swing⁻¹
    return quat_conjugate(swing)


def heading(q: ArrayLike) -> Array:
    """Heading [rad] of world rotations (..., 4): the angle about world Z of ``q = yaw ⊗ tilt``."""
    return -twist_angle(quat_conjugate(np.asarray(q, dtype=np.float64)), _Z)


def features(motion: Motion, joints: ArrayLike, kind: str = "local") -> Array:
    """Per-frame feature vectors (F, D) for DTW (see :data:`FEATURES`).

    Rotations enter as flattened rotation matrices, so ``q`` and ``−q`` agree and the squared
    distance of one joint is ``8·sin²(θ/2)`` for a difference of ``θ``.
    """
    kind = _choice(kind, FEATURES, "DTW feature")
    idx = np.asarray(joints, dtype=np.int64)
    parents = motion.skeleton.parents
    if kind == "positions":
        g = np.asarray(motion.global_positions)
        root_rot = np.asarray(motion.global_rotations[:, 0])
        yaw = quat_from_axis_angle(_Z, heading(root_rot))  # (F, 4)
        rel = g[:, idx] - np.asarray(motion.root_positions)[:, None]
        return quat_apply(quat_conjugate(yaw)[:, None], rel).reshape(motion.num_frames, -1)
    if kind == "global":
        q = np.asarray(motion.global_rotations[:, idx])
    else:
        q = np.array(motion.local_rotations[:, idx])
        roots = parents[idx] < 0
        if roots.any():
            q[:, roots] = heading_free(np.asarray(motion.global_rotations[:, idx[roots]]))
    return matrix_from_quat(q).reshape(motion.num_frames, -1)


# --- DTW ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DTWResult:
    """A warping path and its cost.

    Attributes
    ----------
    path : ndarray of int, shape (P, 2)
        Matched ``(i, j)`` pairs from ``(0, 0)`` to ``(N−1, M−1)``, each step (1,0), (0,1) or (1,1).
    cost : float
        Summed cell cost along the path.
    band_frames : int
        Half-width ``w`` of the Sakoe–Chiba band actually used [frames].
    """

    path: NDArray[np.int64]
    cost: float
    band_frames: int


def band_limits(n: int, m: int, w: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """First and last allowed column of each of ``n`` rows for a band of half-width ``w`` (frames)."""
    centre = np.arange(n) * ((m - 1) / (n - 1)) if n > 1 else np.zeros(1)
    lo = np.clip(np.ceil(centre - w - 1e-9), 0, m - 1).astype(np.int64)
    hi = np.clip(np.floor(centre + w + 1e-9), 0, m - 1).astype(np.int64)
    lo[0], hi[-1] = 0, m - 1
    return lo, hi


def _band_width(n: int, m: int, band: float) -> int:
    b = float(band)
    if not (math.isfinite(b) and 0.0 < b <= 1.0):
        raise MotionValueError(f"band must be a fraction in (0, 1] of the longer motion, got {band!r}")
    slope = (m - 1) / (n - 1) if n > 1 else m
    need = math.ceil((slope + 1.0) / 2.0) + 1  # consecutive rows' bands overlap: a path exists
    return max(int(math.ceil(b * max(n, m))), need)


def _sq_distances(a: Array, b: Array, a2: Array, b2: Array) -> Array:
    d = a2[:, None] + b2[None, :] - 2.0 * (a @ b.T)
    return np.maximum(d, 0.0, out=d)


def dtw(a: ArrayLike, b: ArrayLike, *, band: float = 0.1, block: int = 256) -> DTWResult:
    """Dynamic time warping of two feature sequences within a Sakoe–Chiba band.

    Parameters
    ----------
    a : array-like, shape (N, D)
    b : array-like, shape (M, D)
        Feature vectors per frame; the cell cost is ``|a_i − b_j|²``.
    band : float
        Half-width of the band as a fraction of ``max(N, M)`` (see the module docstring).
    block : int
        Rows whose costs are computed at once (one matrix product per block).

    Returns
    -------
    DTWResult

    Notes
    -----
    Within a row the recurrence ``D[i, j] = c[i, j] + min(A_j, D[i, j−1])`` with
    ``A_j = min(D[i−1, j], D[i−1, j−1])`` is a min-plus scan, solved without a loop over columns:
    ``D[i, ·] = C + minimum.accumulate(A − C + c)`` where ``C`` is the running sum of ``c``. So the
    only Python loop is over rows (and the backtrack).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise MotionValueError(f"DTW needs feature arrays (N, D) and (M, D), got {a.shape} and {b.shape}")
    n, m = a.shape[0], b.shape[0]
    if n == 0 or m == 0:
        raise MotionValueError("DTW needs at least one frame in each motion")
    w = _band_width(n, m, band)
    lo, hi = band_limits(n, m, w)
    width = int((hi - lo).max()) + 1
    back = np.zeros((n, width), dtype=np.int8)  # 0 diagonal, 1 from above (i−1, j), 2 from the left
    a2, b2 = np.einsum("ij,ij->i", a, a), np.einsum("ij,ij->i", b, b)
    inf = np.inf
    # the previous row, padded with inf on both sides: padded[1 + k] = D[i-1, plo + k]
    padded = np.full(2 * width + int(math.ceil((m - 1) / max(n - 1, 1))) + 4, inf)
    prev = np.empty(0)
    plo = 0
    for i0 in range(0, n, block):
        i1 = min(n, i0 + block)
        c0, c1 = int(lo[i0]), int(hi[i1 - 1]) + 1
        costs = _sq_distances(a[i0:i1], b[c0:c1], a2[i0:i1], b2[c0:c1])
        for i in range(i0, i1):
            l, h = int(lo[i]), int(hi[i])
            c = costs[i - i0, l - c0 : h - c0 + 1]
            if i == 0:
                up = np.full(c.size, inf)
                diag = up.copy()
                diag[0] = 0.0  # the virtual start before (0, 0)
            else:
                padded[1 : 1 + prev.size] = prev
                padded[1 + prev.size :] = inf
                k = l - plo
                diag = padded[k : k + c.size]  # D[i-1, j-1]
                up = padded[k + 1 : k + 1 + c.size]  # D[i-1, j]
            from_up = up < diag
            best = np.minimum(up, diag)
            run = np.cumsum(c)
            row = run + np.minimum.accumulate(best - run + c)
            choice = from_up.view(np.int8).copy()
            choice[1:][row[:-1] < best[1:]] = 2  # from the left: D[i, j-1] beats both
            back[i, : c.size] = choice
            prev, plo = row, l
    cost = float(prev[-1])
    path = _backtrack(back, lo, n, m)
    return DTWResult(path, cost, w)


def _backtrack(back: NDArray[np.int8], lo: NDArray[np.int64], n: int, m: int) -> NDArray[np.int64]:
    i, j = n - 1, m - 1
    out = [(i, j)]
    while i > 0 or j > 0:
        step = back[i, j - lo[i]]
        if step == 0:
            i, j = i - 1, j - 1
        elif step == 1:
            i -= 1
        else:
            j -= 1
        out.append((i, j))
    return np.array(out[::-1], dtype=np.int64)


def frames_from_path(path: NDArray[np.int64], n: int) -> Array:
    """Candidate frame per reference frame (n,): the mean ``j`` of the path's pairs at each ``i``."""
    counts = np.bincount(path[:, 0], minlength=n)
    return np.bincount(path[:, 0], weights=path[:, 1].astype(np.float64), minlength=n) / counts


# --- space ---------------------------------------------------------------------------------------------


def transform_motion(motion: Motion, yaw: float, translation: ArrayLike) -> Motion:
    """The motion turned by ``yaw`` [rad] about world Z (about the origin), then moved by ``translation``
    [m]."""
    t = np.asarray(translation, dtype=np.float64).reshape(3)
    if yaw == 0.0 and not t.any():
        return motion
    qz = quat_from_axis_angle(_Z, yaw)
    roots = np.flatnonzero(motion.skeleton.parents < 0)
    rot = np.array(motion.local_rotations)
    rot[:, roots] = quat_multiply(qz, rot[:, roots])
    root = quat_apply(qz, np.asarray(motion.root_positions)) + t
    trans = None
    if motion.joint_translations is not None:
        trans = np.array(motion.joint_translations)
        extra = roots[roots != 0]
        trans[:, extra] = quat_apply(qz, trans[:, extra]) + t
    return motion.replace(root_positions=root, local_rotations=rot, joint_translations=trans)


def spatial_transform(
    reference: Motion, candidate: Motion, method: str, joints: ArrayLike
) -> tuple[float, Array]:
    """Yaw [rad] and translation (3,) [m] that place ``candidate`` on ``reference`` (same frames).

    See the module docstring for the methods.
    """
    method = _choice(method, SPATIAL, "spatial alignment")
    if method == "none":
        return 0.0, np.zeros(3)
    if method == "start":
        rel = quat_multiply(
            reference.global_rotations[0, 0], quat_conjugate(candidate.global_rotations[0, 0])
        )
        yaw = float(heading(rel))
        c0 = quat_apply(quat_from_axis_angle(_Z, yaw), candidate.root_positions[0])
        t = np.asarray(reference.root_positions[0]) - c0
        t[2] = 0.0
        return yaw, t
    idx = np.asarray(joints, dtype=np.int64)
    r = np.asarray(reference.global_positions[:, idx, :2]).reshape(-1, 2)
    c = np.asarray(candidate.global_positions[:, idx, :2]).reshape(-1, 2)
    rm, cm = r.mean(axis=0), c.mean(axis=0)
    r0, c0 = r - rm, c - cm
    yaw = float(np.arctan2(np.sum(r0[:, 1] * c0[:, 0] - r0[:, 0] * c0[:, 1]), np.sum(r0 * c0)))
    cs, sn = np.cos(yaw), np.sin(yaw)
    t = np.zeros(3)
    t[:2] = rm - np.array([cs * cm[0] - sn * cm[1], sn * cm[0] + cs * cm[1]])
    return yaw, t


# --- the whole alignment ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Alignment:
    """How a candidate was aligned with a reference (see the module docstring).

    Attributes
    ----------
    temporal, spatial : str
        The methods used.
    candidate_frames : ndarray, shape (N,)
        For each reference frame, the (fractional) frame of the original candidate compared with it.
    features : str or None
        DTW features (``None`` unless ``temporal == "dtw"``).
    band : float or None
        DTW band as asked for (a fraction); ``band_frames`` the half-width used [frames].
    path : ndarray of int, shape (P, 2), or None
        The DTW path, in frames of the candidate as resampled to the reference's rate.
    dtw_cost : float or None
        Summed feature cost along the path.
    yaw : float
        Rotation about world Z applied to the candidate [rad].
    translation : ndarray, shape (3,)
        Translation applied to the candidate after the rotation [m].
    notes : tuple of str
        Anything the caller should know (a rate change...).
    """

    temporal: str
    spatial: str
    candidate_frames: Array
    features: str | None = None
    band: float | None = None
    band_frames: int | None = None
    path: NDArray[np.int64] | None = None
    dtw_cost: float | None = None
    yaw: float = 0.0
    translation: Array = field(default_factory=lambda: np.zeros(3))
    notes: tuple[str, ...] = ()

    def lag_seconds(self, fps_reference: float, fps_candidate: float) -> Array:
        """Time of the matched candidate frame minus time of the reference frame, per reference frame [s]."""
        n = self.candidate_frames.size
        return self.candidate_frames / fps_candidate - np.arange(n) / fps_reference

    def describe(self) -> str:
        """One line, e.g. ``dtw on local features (band 0.1 = 125 frames), spatial best (yaw 3.2°, ...)``."""
        t = self.temporal
        if t == "dtw":
            t = f"dtw on {self.features} features (band {self.band:g} = ±{self.band_frames} frames)"
        s = self.spatial
        if s != "none":
            dx, dy, _ = self.translation
            s = f"{s} (yaw {math.degrees(self.yaw):+.1f}°, shift {dx:+.3f}, {dy:+.3f} m)"
        return f"time: {t}; space: {s}" + "".join(f"; {n}" for n in self.notes)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "temporal": self.temporal,
            "spatial": self.spatial,
            "features": self.features,
            "band": self.band,
            "band_frames": self.band_frames,
            "dtw_cost": self.dtw_cost,
            "yaw_deg": math.degrees(self.yaw),
            "translation_m": [float(x) for x in self.translation],
            "candidate_frames": [round(float(x), 4) for x in self.candidate_frames],
            "notes": list(self.notes),
        }
        return out


def align(
    reference: Motion,
    candidate: Motion,
    *,
    temporal: str = "none",
    spatial: str = "none",
    features_kind: str = "local",
    band: float = 0.1,
    joints: ArrayLike | None = None,
) -> tuple[Motion, Alignment]:
    """Align ``candidate`` with ``reference`` (same skeleton) in time, then in space.

    Parameters
    ----------
    reference, candidate : Motion
        On the same skeleton.
    temporal : {"none", "resample", "dtw"}
    spatial : {"none", "start", "best"}
    features_kind : {"local", "global", "positions"}
        DTW features.
    band : float
        DTW Sakoe–Chiba band, a fraction of the longer motion (0, 1].
    joints : array-like of int, optional
        Joints whose features (DTW) and positions (``spatial="best"``) count; default all.

    Returns
    -------
    aligned : Motion
        The candidate sampled at ``reference.num_frames`` frames, at the reference's rate, moved.
    alignment : Alignment

    Raises
    ------
    MotionValueError
        For an unknown method, or with ``temporal="none"`` motions of different rate or length.
    """
    temporal = _choice(temporal, TEMPORAL, "temporal alignment")
    spatial = _choice(spatial, SPATIAL, "spatial alignment")
    n, m = reference.num_frames, candidate.num_frames
    idx = np.arange(reference.num_joints) if joints is None else np.asarray(joints, dtype=np.int64)
    notes: list[str] = []
    extra: dict[str, Any] = {}
    if temporal == "none":
        if not math.isclose(reference.fps, candidate.fps, rel_tol=1e-9):
            raise MotionValueError(
                f"the motions have different frame rates ({reference.fps:g} Hz and {candidate.fps:g} Hz); "
                "align='none' compares frame by frame: use align='resample' or 'dtw'"
            )
        if n != m:
            raise MotionValueError(
                f"the motions have {n} and {m} frames; align='none' compares frame by frame: use "
                "align='resample' or 'dtw', or cut them to the same length"
            )
        frames = np.arange(n, dtype=np.float64)
        aligned = candidate
    elif temporal == "resample":
        frames = np.arange(n) * ((m - 1) / (n - 1)) if n > 1 else np.zeros(1)
        aligned = sample_frames(candidate, frames, fps=reference.fps)
        if n != m:
            notes.append(f"candidate stretched from {m} to {n} frames")
    else:
        features_kind = _choice(features_kind, FEATURES, "DTW feature")
        scale = candidate.fps / reference.fps
        moved = candidate
        if not math.isclose(reference.fps, candidate.fps, rel_tol=1e-9):
            k = int(math.floor((m - 1) / scale + 1e-9)) + 1
            moved = sample_frames(candidate, np.arange(k) * scale, fps=reference.fps)
            notes.append(f"candidate resampled from {candidate.fps:g} Hz to {reference.fps:g} Hz before DTW")
        result = dtw(features(reference, idx, features_kind), features(moved, idx, features_kind), band=band)
        on_moved = frames_from_path(result.path, n)
        aligned = sample_frames(moved, on_moved)
        frames = on_moved * scale if moved is not candidate else on_moved
        extra = {
            "features": features_kind,
            "band": float(band),
            "band_frames": result.band_frames,
            "path": result.path,
            "dtw_cost": result.cost,
        }
    yaw, t = spatial_transform(reference, aligned, spatial, idx)
    aligned = transform_motion(aligned, yaw, t)
    info = Alignment(temporal, spatial, frames, yaw=yaw, translation=t, notes=tuple(notes), **extra)
    return aligned, info

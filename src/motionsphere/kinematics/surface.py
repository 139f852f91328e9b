"""The body's surface heights and runs of frames: what the calibration's standing test and the
position metrics (``evaluate.metrics``) both need, kept below both."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..humanoid import Humanoid
    from ..motion import Motion

Array = NDArray[np.float64]


def runs_of(mask: NDArray[np.bool_], min_run: int = 1) -> tuple[NDArray[np.bool_], list[tuple[int, int]]]:
    """Runs of True in a 1-D mask at least ``min_run`` long: as a mask, and as half-open ``(start, stop)``."""
    m = np.asarray(mask, dtype=bool)
    edges = np.diff(np.concatenate(([0], m.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    keep = (stops - starts) >= max(1, int(min_run))
    starts, stops = starts[keep], stops[keep]
    marks = np.zeros(m.size + 1, dtype=np.int8)
    marks[starts] = 1  # runs are separated by a False, so no start is another run's stop
    marks[stops] = -1
    out = np.cumsum(marks[:-1], dtype=np.int8) > 0
    return out, [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def capsule_bottoms(motion: Motion, model: Humanoid) -> Array:
    """Height [m] of the bottom of each capsule end (``z − radius``), shape (F, S, 2).

    Only the third row of each rotation matrix is needed, so this is cheaper than
    :func:`capsule_endpoints`.
    """
    g = np.asarray(motion.global_rotations)
    pz = np.asarray(motion.global_positions)[..., 2]
    out = np.empty(pz.shape + (2,))
    out[..., 0], out[..., 1] = _bottoms(g, pz, model)
    return out


#: Frames per block of :func:`lowest_points`: its (F, S) temporaries stay small enough to be reused
#: from block to block (whole-array temporaries are fresh memory, whose page faults make a first call
#: in a process ~1.7 times slower; on a warm process the blocks cost ~1 ms more on 10k frames).
_ROWS = 2048


def lowest_points(motion: Motion, model: Humanoid) -> tuple[Array, NDArray[np.intp]]:
    """Height [m] of the body's lowest surface point per frame (F,), and the capsule it is on (F,):
    the lower of :func:`capsule_bottoms`' two ends, lowest over the capsules (the first on a tie),
    its bits, without the (F, S, 2) array (a min over its last axis of two is slow), in blocks of
    :data:`_ROWS` frames (elementwise and per frame: the same bits)."""
    g = np.asarray(motion.global_rotations)
    pz = np.asarray(motion.global_positions)[..., 2]
    n = pz.shape[0]
    low, seg = np.empty(n), np.empty(n, dtype=np.intp)
    for i in range(0, n, _ROWS):
        b0, b1 = _bottoms(g[i : i + _ROWS], pz[i : i + _ROWS], model)
        per_capsule = np.ascontiguousarray(np.minimum(b0, b1))  # (B, S), rows contiguous for the argmin
        k = np.argmin(per_capsule, axis=1)
        seg[i : i + _ROWS] = k
        low[i : i + _ROWS] = per_capsule[np.arange(k.size), k]
    return low, seg


def _bottoms(g: Array, pz: Array, model: Humanoid) -> tuple[Array, Array]:
    """Bottom heights [m] (F, S) of the capsules' start and end from global rotations (F, S, 4) and
    joint heights (F, S)."""
    w, x, y, z = g[..., 0], g[..., 1], g[..., 2], g[..., 3]
    r0 = 2.0 * (x * z - w * y)
    r1 = 2.0 * (y * z + w * x)
    r2 = 1.0 - 2.0 * (x * x + y * y)
    caps = model.capsules
    radii = np.array([c.radius for c in caps])
    out = []
    for attr in ("start", "end"):
        lx, ly, lz = np.array([getattr(c, attr) for c in caps], dtype=np.float64).T
        out.append(pz + r0 * lx + r1 * ly + r2 * lz - radii)
    return out[0], out[1]

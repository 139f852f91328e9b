"""Key poses filled in by shortest-path SLERP, vectorised over frames and joints."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MotionValueError
from ..motion import Motion
from ..rotations import canonicalize_hemisphere, check_quaternions, quat_slerp
from ..skeleton import Skeleton

__all__ = ["EASINGS", "interpolate_keyframes", "motion_from_keyframes"]

#: Timing curves u -> u' on [0, 1] within each key interval.
EASINGS = {
    "linear": lambda u: u,
    "smooth": lambda u: u * u * (3.0 - 2.0 * u),  # ease in and out, zero velocity at the keys
}


def interpolate_keyframes(
    key_frames: ArrayLike,
    key_rotations: ArrayLike,
    key_root_positions: ArrayLike,
    *,
    easing: str = "linear",
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Fill the frames between key poses.

    Parameters
    ----------
    key_frames : array-like of int, shape (K,)
        Strictly increasing frame numbers of the keys; the first must be 0.
    key_rotations : array-like, shape (K, J, 4)
        Local rotations at the keys (wxyz).
    key_root_positions : array-like, shape (K, 3)
        Root positions at the keys [m].
    easing : {"linear", "smooth"}
        Timing within each interval.

    Returns
    -------
    local_rotations : ndarray, shape (key_frames[-1] + 1, J, 4)
        SLERP on the shortest path between neighbouring keys.
    root_positions : ndarray, shape (key_frames[-1] + 1, 3)
        Linear interpolation with the same timing.
    """
    kf = np.asarray(key_frames)
    if kf.ndim != 1 or kf.size == 0 or not np.issubdtype(kf.dtype, np.integer):
        raise MotionValueError(f"key_frames must be a 1-D array of frame numbers, got {kf!r}")
    if kf[0] != 0 or (np.diff(kf) <= 0).any():
        raise MotionValueError(f"key_frames must start at 0 and increase strictly, got {kf.tolist()}")
    if easing not in EASINGS:
        raise MotionValueError(f"unknown easing {easing!r}; valid: {', '.join(EASINGS)}")
    q = check_quaternions(key_rotations, name="key_rotations")
    root = np.asarray(key_root_positions, dtype=np.float64)
    if q.ndim != 3 or q.shape[0] != kf.size or root.shape != (kf.size, 3):
        raise MotionValueError(
            f"expected key_rotations (K={kf.size}, J, 4) and key_root_positions ({kf.size}, 3), "
            f"got {q.shape} and {root.shape}"
        )
    q = canonicalize_hemisphere(q, axis=0)
    if kf.size == 1:
        return q.copy(), root.copy()
    frames = np.arange(kf[-1] + 1)
    k = np.clip(np.searchsorted(kf, frames, side="right") - 1, 0, kf.size - 2)
    u = EASINGS[easing]((frames - kf[k]) / (kf[k + 1] - kf[k]))
    rot = quat_slerp(q[k], q[k + 1], u[:, None])
    pos = root[k] + u[:, None] * (root[k + 1] - root[k])
    return rot, pos


def motion_from_keyframes(
    skeleton: Skeleton,
    fps: float,
    key_frames: ArrayLike,
    key_rotations: ArrayLike,
    key_root_positions: ArrayLike,
    *,
    easing: str = "linear",
    metadata: Mapping[str, Any] | None = None,
) -> Motion:
    """A Motion from key poses (see :func:`interpolate_keyframes`)."""
    rot, pos = interpolate_keyframes(key_frames, key_rotations, key_root_positions, easing=easing)
    return Motion(skeleton, fps, pos, rot, metadata=metadata or {})

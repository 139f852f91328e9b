"""Forward kinematics, vectorised over frames: one Python loop over joints, numpy over frames."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..rotations import quat_apply, quat_multiply

__all__ = ["forward_kinematics"]


def forward_kinematics(
    parents: NDArray[np.int64],
    local_rotations: NDArray[np.float64],
    offsets: NDArray[np.float64],
    root_positions: NDArray[np.float64] | None = None,
    joint_translations: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Global rotations and positions of every joint.

    Parameters
    ----------
    parents : ndarray of int, shape (J,)
        Parent indices in topological order (``-1`` for roots).
    local_rotations : ndarray, shape (F, J, 4)
        Rotation of each joint relative to its parent, wxyz.
    offsets : ndarray, shape (J, 3)
        Rest translation of each joint from its parent [m] (roots: world position).
    root_positions : ndarray, shape (F, 3), optional
        World position of joint 0 per frame [m], replacing ``offsets[0]``.
    joint_translations : ndarray, shape (F, J, 3), optional
        Per-frame translations replacing ``offsets`` for joints 1.. (column 0 is ignored when
        ``root_positions`` is given).

    Returns
    -------
    global_rotations : ndarray, shape (F, J, 4)
    global_positions : ndarray, shape (F, J, 3) [m]
    """
    n_frames, n_joints = local_rotations.shape[:2]
    # joint-major buffers keep each joint's frames contiguous for the per-joint products
    g_rot = np.empty((n_joints, n_frames, 4))
    g_pos = np.empty((n_joints, n_frames, 3))
    for j in range(n_joints):
        if j == 0 and root_positions is not None:
            t = root_positions
        elif joint_translations is not None:
            t = joint_translations[:, j]
        else:
            t = offsets[j]
        p = parents[j]
        if p < 0:
            g_rot[j] = local_rotations[:, j]
            g_pos[j] = t
        else:
            g_rot[j] = quat_multiply(g_rot[p], local_rotations[:, j])
            g_pos[j] = g_pos[p] + quat_apply(g_rot[p], t)
    return np.ascontiguousarray(g_rot.transpose(1, 0, 2)), np.ascontiguousarray(g_pos.transpose(1, 0, 2))

"""Forward kinematics, vectorised over frames: one Python loop over joints, numpy over frames."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["forward_kinematics", "rotate_component_major"]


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
    # component-major buffers (J, 4, F) and (J, 3, F): every component of every joint is one
    # contiguous row, which is what the elementwise products below run fastest on
    g_rot = np.empty((n_joints, 4, n_frames))
    g_pos = np.empty((n_joints, 3, n_frames))
    offsets = np.asarray(offsets, dtype=np.float64)
    for j in range(n_joints):
        if j == 0 and root_positions is not None:
            t = root_positions.T
        elif joint_translations is not None:
            t = joint_translations[:, j].T
        else:
            t = offsets[j][:, None]
        q = local_rotations[:, j].T
        p = parents[j]
        if p < 0:
            g_rot[j] = q
            g_pos[j] = t
            continue
        _compose(g_rot[p], np.ascontiguousarray(q), g_rot[j])
        rotate_component_major(g_rot[p], t, g_pos[j])
        g_pos[j] += g_pos[p]
    # (F, J, ·) views of the buffers: a copy would double the peak memory and the time
    return g_rot.transpose(2, 0, 1), g_pos.transpose(2, 0, 1)


def _compose(a: NDArray[np.float64], b: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Hamilton product of component-major quaternions (4, F) into ``out`` (4, F)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


def rotate_component_major(q: NDArray[np.float64], v: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Rotate component-major vectors ``v`` (3, F) or (3, 1) by quaternions ``q`` (4, F) into ``out``."""
    w, ux, uy, uz = q
    vx, vy, vz = v
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    out[0] = vx + w * tx + (uy * tz - uz * ty)
    out[1] = vy + w * ty + (uz * tx - ux * tz)
    out[2] = vz + w * tz + (ux * ty - uy * tx)

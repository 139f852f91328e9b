"""Forward kinematics, vectorised over frames: one Python step per joint (in topological order), numpy over
the frames, every product written in place into the result."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = ["forward_kinematics", "rotate_component_major"]

#: Frames taken together: the scratch rows of one step hold this many floats (9 rows, 4.7 MB at most),
#: whatever the motion's length.
CHUNK_FRAMES = 1 << 16

_mul, _add, _sub = np.multiply, np.add, np.subtract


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
        Views of component-major buffers (4, J, F) and (3, J, F): every component of every joint is one
        contiguous row, which is what the elementwise products run fastest on.
    """
    local_rotations = np.asarray(local_rotations)
    n_frames, n_joints = local_rotations.shape[:2]
    rest = np.asarray(offsets, dtype=np.float64)
    moved = None if joint_translations is None else np.asarray(joint_translations)
    g_rot = np.empty((4, n_joints, n_frames))
    g_pos = np.empty((3, n_joints, n_frames))
    # each joint's products are written into its rows of the result through a few scratch rows
    # reused by every joint: no temporary the size of the motion, and no copy of the result
    scratch = np.empty((9, min(n_frames, CHUNK_FRAMES)))
    for start in range(0, n_frames, CHUNK_FRAMES):
        f = slice(start, min(n_frames, start + CHUNK_FRAMES))
        rows = scratch[:, : f.stop - f.start]
        local = rows[:4]  # the joint's local rotation, component-major
        for j, p in enumerate(parents):
            t = rest[j][:, None] if moved is None else moved[f, j].T  # (3, 1) or (3, n)
            if p < 0:
                g_rot[:, j, f] = local_rotations[f, j].T
                g_pos[:, j, f] = root_positions[f].T if j == 0 and root_positions is not None else t
                continue
            np.copyto(local, local_rotations[f, j].T)
            parent_rot = g_rot[:, p, f]
            _compose_into(parent_rot, local, g_rot[:, j, f], rows[4])
            pos = g_pos[:, j, f]
            _rotate_into(parent_rot, t, pos, rows[4:])
            _add(pos, g_pos[:, p, f], out=pos)
    # (F, J, ·) views of the buffers: a copy would double the peak memory and the time
    return g_rot.transpose(2, 1, 0), g_pos.transpose(2, 1, 0)


def _compose_into(a: NDArray[np.float64], b: NDArray[np.float64], out: NDArray[np.float64],
                  tmp: NDArray[np.float64]) -> None:  # fmt: skip
    """Hamilton product ``a ⊗ b`` of component-major quaternions (4, ...) into ``out`` (4, ...), through
    the scratch ``tmp`` (...); ``out`` may be neither ``a`` nor ``b``. Each component is the sum, left to
    right, of ``aw bw - ax bx - ay by - az bz`` and its like."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    for o, terms in (
        (out[0], ((aw, bw, None), (ax, bx, _sub), (ay, by, _sub), (az, bz, _sub))),
        (out[1], ((aw, bx, None), (ax, bw, _add), (ay, bz, _add), (az, by, _sub))),
        (out[2], ((aw, by, None), (ax, bz, _sub), (ay, bw, _add), (az, bx, _add))),
        (out[3], ((aw, bz, None), (ax, by, _add), (ay, bx, _sub), (az, bw, _add))),
    ):
        _mul(terms[0][0], terms[0][1], out=o)
        for u, v, op in terms[1:]:
            _mul(u, v, out=tmp)
            op(o, tmp, out=o)


def _rotate_into(q: NDArray[np.float64], v: NDArray[np.float64], out: NDArray[np.float64],
                 scratch: NDArray[np.float64]) -> None:  # fmt: skip
    """``v`` (3, ...) rotated by ``q`` (4, ...) into ``out`` (3, ...), through ``scratch`` (5, ...) rows:
    ``v + w t + u × t`` with ``t = 2 u × v``, each term in the order :func:`rotate_component_major`
    states."""
    w, ux, uy, uz = q
    vx, vy, vz = v
    tx, ty, tz, a, b = scratch
    for t, (p1, q1, p2, q2) in ((tx, (uy, vz, uz, vy)), (ty, (uz, vx, ux, vz)), (tz, (ux, vy, uy, vx))):
        _mul(p1, q1, out=t)
        _mul(p2, q2, out=a)
        _sub(t, a, out=t)
        _mul(2.0, t, out=t)
    for o, vi, ti, (p1, q1, p2, q2) in (
        (out[0], vx, tx, (uy, tz, uz, ty)),
        (out[1], vy, ty, (uz, tx, ux, tz)),
        (out[2], vz, tz, (ux, ty, uy, tx)),
    ):
        _mul(w, ti, out=o)
        _add(vi, o, out=o)
        _mul(p1, q1, out=a)
        _mul(p2, q2, out=b)
        _sub(a, b, out=a)
        _add(o, a, out=o)


def rotate_component_major(q: NDArray[np.float64], v: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Rotate component-major vectors ``v`` (3, ...) by quaternions ``q`` (4, ...) into ``out`` (3, ...);
    the trailing shapes broadcast ((3, F) or (3, 1) by (4, F); (3, k, 1) by (4, k, F)).

    ``out = v + w t + u × t`` with ``t = 2 (u × v)``, ``(w, u)`` the quaternion; each component summed
    left to right: ``out_x = vx + w tx + (uy tz - uz ty)``, ``tx = 2 (uy vz - uz vy)``.
    """
    _rotate_into(q, v, out, np.empty((5, *np.broadcast_shapes(q.shape[1:], v.shape[1:]))))

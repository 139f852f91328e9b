"""Forward kinematics, vectorised over frames: numpy over the frames (and the joints of one depth of the
hierarchy), every product written in place into the result."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._cache import memoized

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = ["forward_kinematics", "rotate_component_major"]

#: Frames taken together: the scratch rows of one step hold this many floats (9 rows, 4.7 MB, one joint
#: at a time), whatever the motion's length.
CHUNK_FRAMES = 1 << 16
#: From this many frames on, one joint at a time, written straight into its rows of the result
#: (no copies); below it, the joints of one depth together, through copies, since the numpy calls, not
#: the arithmetic, are then what costs (CMU's 31 joints: 0.9 against 1.5 ms for 150 frames, 3.1
#: against 2.0 ms for 800, 105 against 50 ms for 50,000).
JOINT_AT_A_TIME_FRAMES = 512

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
    rest = np.asarray(offsets, dtype=np.float64).T[:, :, None]  # (3, J, 1)
    moved = None if joint_translations is None else np.asarray(joint_translations)
    g_rot = np.empty((4, n_joints, n_frames))
    g_pos = np.empty((3, n_joints, n_frames))
    one_joint = n_frames >= JOINT_AT_A_TIME_FRAMES
    roots, steps = _steps(tuple(int(p) for p in parents), one_joint)
    # one step's rows: its local rotations (4), the products' scratch (5) and, when the step's joints
    # are copies, their rotations and positions (7); the same rows for every step and chunk of frames
    wide = max((np.size(j) for j, _ in steps), default=1)
    scratch = np.empty((9 if one_joint else 16, wide, min(n_frames, CHUNK_FRAMES)))
    for start in range(0, n_frames, CHUNK_FRAMES):
        f = slice(start, min(n_frames, start + CHUNK_FRAMES))
        for r in roots:  # one at a time: views, no copies
            g_rot[:, r, f] = local_rotations[f, r].T
            if r == 0 and root_positions is not None:
                g_pos[:, 0, f] = root_positions[f].T
            else:
                g_pos[:, r, f] = rest[:, r] if moved is None else moved[f, r].T
        for joints, par in steps:
            rows = scratch[:, 0 if one_joint else slice(np.size(joints)), : f.stop - f.start]
            local, products = rows[:4], rows[4:9]
            np.copyto(local, local_rotations[f, joints].T)
            # one joint: views of its rows of the result, written in place; several: copies, put back
            parent_rot = g_rot[:, par, f]
            rot, pos = (g_rot[:, joints, f], g_pos[:, joints, f]) if one_joint else (rows[9:13], rows[13:16])
            _compose_into(parent_rot, local, rot, products[0])
            _rotate_into(parent_rot, rest[:, joints] if moved is None else moved[f, joints].T, pos, products)
            _add(pos, g_pos[:, par, f], out=pos)
            if not one_joint:
                g_rot[:, joints, f] = rot
                g_pos[:, joints, f] = pos
    # (F, J, ·) views of the buffers: a copy would double the peak memory and the time
    return g_rot.transpose(2, 1, 0), g_pos.transpose(2, 1, 0)


@memoized(64)
def _steps(parents: tuple[int, ...], one_joint: bool) -> tuple[list[int], list[tuple]]:
    """The roots, and the steps below them in topological order: each joint and its parent (ints), or
    per depth of the hierarchy the joints and their parents (index arrays)."""
    par = np.asarray(parents, dtype=np.int64)
    roots = [j for j, p in enumerate(parents) if p < 0]
    if one_joint:
        return roots, [(j, p) for j, p in enumerate(parents) if p >= 0]
    depth = np.zeros(len(parents), dtype=np.int64)
    for j, p in enumerate(parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    levels = []
    for d in range(1, int(depth.max(initial=0)) + 1):
        joints = np.flatnonzero(depth == d)
        levels.append((joints, par[joints]))
    return roots, levels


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
    """``v`` (3, ...) rotated by ``q`` (4, ...) into ``out`` (3, ...; neither ``q`` nor ``v``), through
    ``scratch`` (5, ...) rows: ``v + w t + u × t`` with ``t = 2 u × v``, each term in the order
    :func:`rotate_component_major` states."""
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
    """Rotate component-major vectors ``v`` (3, ...) by quaternions ``q`` (4, ...) into ``out`` (3, ...),
    which shares no memory with either; the trailing shapes broadcast ((3, F) or (3, 1) by (4, F);
    (3, k, 1) by (4, k, F)).

    ``out = v + w t + u × t`` with ``t = 2 (u × v)``, ``(w, u)`` the quaternion; each component summed
    left to right: ``out_x = vx + w tx + (uy tz - uz ty)``, ``tx = 2 (uy vz - uz vy)``.
    """
    _rotate_into(q, v, out, np.empty((5, *np.broadcast_shapes(q.shape[1:], v.shape[1:]))))

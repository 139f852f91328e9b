"""Orientation jumps no body can make between two frames: flipped sensors, swapped markers.

A flipped sensor (an IMU's orientation turned 180° for a while, a rig's segment solved upside
down) can leave a bone in a pose its joint allows — an upper arm turned 180° about its flexion
axis points straight up — so the Motion-Sphere areas alone may see it only on its child. Its
signature is in time instead: the bone's rotation relative to its parent changes, between two
consecutive frames, by more than any joint turns in 1/fps, and changes back when the flip ends.

**The bound.** Per joint, the fastest rotation measured in sport, with a margin of at least 25 %
(:data:`JOINT_SPEEDS`, [deg/s]), so that no real motion reaches it:

* shoulder: internal rotation of professional baseball pitchers, 7550 ± 1360 °/s (Fleisig et al.
  1999, J. Biomech. 32:1371), the fastest joint rotation recorded in sport — 9500 °/s;
* elbow and forearm: elbow extension in pitching 2380 °/s (ibid.), with the forearm's pronation
  added — 4000 °/s; wrist: flexion at ball release and the tennis serve's wrist, about 2000 °/s — 4000 °/s;
* trunk: upper-trunk rotation in pitching 1180 °/s (ibid.) — 2000 °/s; neck: 2000 °/s;
* hip: flexion in kicking, about 1000 °/s — 2500 °/s; knee: extension in kicking, about
  2000–2300 °/s (Lees & Nolan 1998, J. Sports Sci. 16:211) — 3000 °/s; ankle — 3000 °/s;
* pelvis (in the world): whole-body spins (figure skating, about 6 rev/s) — 3000 °/s.

Per frame the bound is ``speed / fps``: at 60 Hz (the OpenIA unit motions) 158° for the shoulder,
33–67° for the others; a jump can only be seen when it is larger than that (a 180° flip at any
rate above 53 Hz; a 90° flip of an upper arm only above 106 Hz).

**The sensor's bound** (sensed data: ``find_jumps(..., global_rotations=, sensed=)``). A segment
that carries its own IMU has the sensor's orientation, integrated from its gyroscope: it cannot turn
in the world, in one frame, by more than the gyroscope measures — :data:`SENSOR_SPEED_DPS`, ±2000 °/s
per axis (Xsens MTw Awinda), × √3, + 25 %: 72° per frame at 60 Hz. A sensor turned a quarter turn is
a 90° jump there, which the joints' bound (158° for a shoulder at 60 Hz) lets through. Such a jump
is the bone's when its parent's joint and sensor did not jump at that frame.

**Which bone.** A bone whose orientation flips turns relative to its parent *and* its children
turn relative to it; its parent does not turn relative to the grandparent. A jump is the bone's
where its own rotation jumps and its parent's does not.

**Which frames.** A jump and the bone's next jump within ``max_window_s`` (default 5 s) that undoes
it (the two frame-to-frame turns, in the bone's frame, compose to less than the bound: a flip ``F``
is ``≈ F`` in and ``≈ F⁻¹`` out, whatever the bone did in between) bound a window, flagged whole
(the frames from the first jump up to the one before the return). A bone's first jump, within that
time of the clip's start and more than twice the bound, may instead close a window opened by the
clip's start (the clip starts flipped), its last one near the end one that the end closes. Of the
ways to pair a bone's jumps so, the one that explains the most jumps (a window two, an edge one),
then flags the fewest frames, is taken: a flip whose start was below the bound (an abrupt error
about a hinge, say) must not pair the next one's start with its end. (Two jumps are one window
between them, never both ends flipped: undecidable from orientations, and the rarer.) Windows
shorter than ``min_run`` frames are dropped like the other checks' spikes. A jump far from both ends
that nothing undoes is one frame (one side of it is wrong, which side is not decidable from
orientations alone): flagged at its frame only with ``min_run=1`` (clean CMU takes have single
marker swaps of a hand or forearm, 37-51° in 1/120 s).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionValueError
from ..kinematics.surface import runs_of
from ..rotations import quat_conjugate, quat_multiply

__all__ = ["JOINT_SPEEDS", "MAX_WINDOW_S", "SENSOR_SPEED_DPS", "BoneJumps", "find_jumps", "jump_limits"]

#: The fastest a joint turns [deg/s] (its bone relative to the parent; the pelvis: in the world),
#: with a margin; see the module docstring for the sources.
JOINT_SPEEDS: Mapping[str, float] = MappingProxyType(
    {
        "pelvis": 3000.0,
        "chest": 2000.0,
        "head": 2000.0,
        "upper_arm": 9500.0,
        "lower_arm": 4000.0,
        "hand": 4000.0,
        "upper_leg": 2500.0,
        "lower_leg": 3000.0,
        "foot": 3000.0,
    }
)
#: Longest flip window [s]: a jump and its return further apart are two separate jumps.
MAX_WINDOW_S = 5.0
#: The fastest an IMU's own orientation turns as it reports it [deg/s]: its gyroscope's full scale,
#: ±2000 °/s per axis in the Xsens MTw Awinda of the sensed unit motions and MT exports (Paulich et al.
#: 2018, the paper's ref. [30]), on all three axes at once (× √3), with 25 % margin. The fastest
#: segment of the 52 sensed unit motions turns at 1650 °/s (a kick's shank).
SENSOR_SPEED_DPS = 2000.0 * math.sqrt(3.0) * 1.25


@dataclass(frozen=True, eq=False)
class BoneJumps:
    """One bone's jumps and the frames they flag.

    Attributes
    ----------
    frames : ndarray of int
        Flagged frames (flip windows, unreturned jumps).
    runs : list of (int, int)
        Those frames as half-open runs.
    jumps : ndarray of int
        The frames each jump lands on (frame ``t``: the rotation from ``t - 1`` to ``t`` jumps).
    angles_deg : ndarray of float
        The rotation of each jump in one frame [deg].
    """

    frames: NDArray[np.int64]
    runs: list[tuple[int, int]]
    jumps: NDArray[np.int64]
    angles_deg: NDArray[np.float64]


def _kind(name: str) -> str:
    return name[2:] if name[:2] in ("r_", "l_") else name


def jump_limits(names: tuple[str, ...], fps: float) -> NDArray[np.float64]:
    """The largest rotation per frame [rad] (J,) of each segment at ``fps`` (at most π)."""
    if not (np.isfinite(fps) and fps > 0):
        raise MotionValueError(f"fps must be positive, got {fps!r}")
    speeds = np.array([JOINT_SPEEDS.get(_kind(n), max(JOINT_SPEEDS.values())) for n in names])
    return np.minimum(np.radians(speeds) / float(fps), math.pi)


def find_jumps(
    local_rotations: NDArray[np.float64],
    parents: NDArray[np.int64],
    names: tuple[str, ...],
    fps: float,
    *,
    min_run: int = 1,
    max_window_s: float = MAX_WINDOW_S,
    global_rotations: NDArray[np.float64] | None = None,
    sensed: Iterable[str] = (),
    sensor_speed_dps: float = SENSOR_SPEED_DPS,
) -> dict[str, BoneJumps]:
    """The bones whose rotation relative to their parent jumps, or, for the bones ``sensed`` by
    their own IMU, whose orientation in the world turns faster than the sensor can measure (see the
    module docstring).

    Parameters
    ----------
    local_rotations : ndarray, shape (F, J, 4)
        Unit quaternions (w, x, y, z); roots are taken in the world.
    parents : ndarray of int, shape (J,)
        Parent indices (-1 for roots).
    names : tuple of str
        Segment names (the bound per joint, :data:`JOINT_SPEEDS`, goes by the name without side).
    fps : float
        Frame rate [Hz].
    min_run : int
        Windows shorter than this [frames] are dropped.
    max_window_s : float
        Longest window between a jump and its return [s].
    global_rotations : ndarray, shape (F, J, 4), optional
        The segments' orientations in the world, for the ``sensed`` bones.
    sensed : iterable of str
        Bones each carrying its own IMU (their world orientation is the sensor's, turned by a
        calibration); judged also against ``sensor_speed_dps``.
    sensor_speed_dps : float
        The fastest turn an IMU reports [deg/s] (:data:`SENSOR_SPEED_DPS`).

    Returns
    -------
    dict of str to BoneJumps
        Only the bones with jumps.
    """
    q = np.asarray(local_rotations, dtype=np.float64)
    n = q.shape[0]
    if n < 2:
        return {}
    window = max(1, int(round(max_window_s * fps)))
    found: dict[int, list[tuple[NDArray[np.bool_], NDArray[np.int64], NDArray[np.float64]]]] = {}
    # |cos(angle / 2)| of each frame-to-frame rotation, (F - 1, J); q and -q are one rotation
    dot = np.abs(np.einsum("fjk,fjk->fj", q[1:], q[:-1]))
    bound = jump_limits(names, fps)
    jumped = dot < np.cos(0.5 * bound)[None]
    sensors = [names.index(b) for b in sensed if b in names] if global_rotations is not None else []
    fast = np.zeros_like(jumped)  # a sensed bone turning in the world faster than its sensor measures
    if sensors:
        if not (np.isfinite(sensor_speed_dps) and sensor_speed_dps > 0):
            raise MotionValueError(f"sensor_speed_dps must be positive, got {sensor_speed_dps!r}")
        g = np.asarray(global_rotations, dtype=np.float64)
        gdot = np.abs(np.einsum("fjk,fjk->fj", g[1:, sensors], g[:-1, sensors]))
        gbound = min(math.radians(sensor_speed_dps) / float(fps), math.pi)
        fast[:, sensors] = gdot < math.cos(0.5 * gbound)
    if not (jumped.any() or fast.any()):
        return {}
    # a parent's jump, of its joint or of its sensor, moves its children too: theirs are not their own
    moved = jumped | fast
    parents = np.asarray(parents)
    has_parent = parents >= 0
    own, own_world = jumped.copy(), fast.copy()
    own[:, has_parent] &= ~moved[:, parents[has_parent]]
    own_world[:, has_parent] &= ~moved[:, parents[has_parent]]
    for j in np.flatnonzero(own.any(axis=0)):
        jumps = _bone_jumps(q[:, j], dot[:, j], own[:, j], bound[j], window, min_run)
        found.setdefault(int(j), []).append(jumps)
    for k, j in enumerate(sensors):
        if own_world[:, j].any():
            jumps = _bone_jumps(g[:, j], gdot[:, k], own_world[:, j], gbound, window, min_run)
            found.setdefault(j, []).append(jumps)
    out = {}
    for j, parts in sorted(found.items()):
        mask = np.logical_or.reduce([m for m, _, _ in parts])
        t = np.concatenate([t for _, t, _ in parts])
        angles = np.concatenate([a for _, _, a in parts])
        t, first = np.unique(t, return_index=True)  # a frame both checks found: its first angle
        runs = runs_of(mask)[1]
        out[names[j]] = BoneJumps(np.flatnonzero(mask), runs, t.astype(np.int64), angles[first])
    return out


def _bone_jumps(
    q: NDArray[np.float64],
    dot: NDArray[np.float64],
    jumped: NDArray[np.bool_],
    bound: float,
    window: int,
    min_run: int,
) -> tuple[NDArray[np.bool_], NDArray[np.int64], NDArray[np.float64]]:
    """One bone's flagged frames (F,), the frames its jumps land on and their angles [deg], from its
    rotations ``q`` (F, 4) (relative to its parent, or in the world), ``dot`` (F - 1,) the |cos| of
    half of each frame-to-frame turn, ``jumped`` (F - 1,) the turns that are the bone's jumps, and
    the largest turn per frame ``bound`` [rad]."""
    n = q.shape[0]
    t = np.flatnonzero(jumped) + 1  # the frame each jump lands on
    angles = np.degrees(2.0 * np.arccos(np.clip(dot[t - 1], 0.0, 1.0)))
    mask = np.zeros(n, dtype=bool)
    # more than twice the bound: the frames between it and an end may be flipped (fewer than
    # min_run of them, whatever the jump: a spike at the clip's edge, like a T-pose frame 0)
    flip = dot[t - 1] < math.cos(min(bound, 0.5 * math.pi))
    starts = bool(t[0] <= window and (flip[0] or t[0] < min_run))
    ends = bool(n - t[-1] <= window and (flip[-1] or n - t[-1] < min_run))

    def delta(f: int) -> NDArray[np.float64]:
        """The bone's turn from frame f - 1 to f, in its own frame."""
        return quat_multiply(quat_conjugate(q[f - 1]), q[f])

    def returns(a: int, b: int) -> bool:
        # the jump at b undoes the one at a: δ_a ⊗ δ_b within the two frames' own turn (a flip F
        # is δ_a ≈ F, δ_b ≈ F⁻¹ whatever the bone did in between)
        d = quat_multiply(delta(a), delta(b))
        return bool(abs(d[0]) >= math.cos(0.5 * bound))

    for a, b in _windows(t, n, window, min_run, starts, ends, returns):
        mask[a:b] = True
    return mask, t.astype(np.int64), angles


def _windows(
    t: NDArray[np.int64], n: int, window: int, min_run: int, starts: bool, ends: bool, returns: Any
) -> list[tuple[int, int]]:
    """The flagged windows [a, b) of one bone's jumps ``t``: each jump is paired with the next (a
    window, when it comes back within ``window`` frames and ``returns``), with the clip's start
    (the first, when ``starts``) or end (the last, when ``ends``), or left alone (one frame, kept
    only with ``min_run <= 1``). Of the pairings, the one that explains the most jumps (a window
    two, an edge one), then flags the fewest frames (a flip missed at one end must not pair the
    next flip's start with the previous one's end). Windows shorter than ``min_run`` flag nothing."""
    m = len(t)

    def size(ws: list[tuple[int, int]]) -> int:
        return sum(b - a for a, b in ws if b - a >= min_run)

    # best[k]: (jumps explained, -frames, windows) for the jumps k.. (a dynamic programme)
    best: list[tuple[int, int, list[tuple[int, int]]]] = [(0, 0, [])] * (m + 2)
    for k in range(m - 1, -1, -1):
        a = int(t[k])
        rest = best[k + 1]
        alone = [(a, a + 1)] if min_run <= 1 else []
        options = [(rest[0], rest[1] - size(alone), alone + rest[2])]
        ends_here = [(0, a)] if k == 0 and starts else []
        ends_here += [(a, n)] if k == m - 1 and ends else []
        for w in ends_here:  # one jump near both ends (a short clip): either side
            options.append((rest[0] + 1, rest[1] - size([w]), [w] + rest[2]))  # explains one jump
        if k + 1 < m and t[k + 1] - a <= window and returns(a, int(t[k + 1])):
            after = best[k + 2]
            w = (a, int(t[k + 1]))
            options.append((after[0] + 2, after[1] - size([w]), [w] + after[2]))  # explains two
        best[k] = max(options, key=lambda o: (o[0], o[1]))
    return [(a, b) for a, b in best[0][2] if b - a >= min_run or (b - a == 1 and min_run <= 1)]

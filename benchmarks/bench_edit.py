"""Benchmark: one displacement edit on a 500-frame humanoid motion (goal: <= 10 ms).

Cases: FK/IK edits spread by a log-space layer, the FK layer operations spread in DoF space
(``spread_dofs``), and the latter on a joint the motion holds outside its limits on every frame.

An FK or IK edit at one frame, spread over a window ("range") or the whole motion ("all") by a
displacement layer, on the embedded boxing hook sampled at 375 Hz (501 frames, 14 joints). The
baseline is one plain-numpy kernel over the same data: ``quat_multiply`` of the (F, J, 4) local
rotations with themselves, measured in the same run, so the ratio is comparable across machines.

Run: ``.venv/bin/python benchmarks/bench_edit.py`` (exit status 1 if a case misses the goal).
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from timing import median_and_best_ms

from motionsphere.demo import boxing_hook
from motionsphere.edit import displace, edit_with_layer, rotate_joint, set_dofs
from motionsphere.edit.layers import spread_dofs
from motionsphere.rotations import quat_from_axis_angle, quat_multiply

GOAL_MS = 10.0
REPEATS = 60


def _time(fn: Callable[[], object], repeats: int = REPEATS) -> tuple[float, float]:
    """Median and best wall time of ``fn`` [ms], after two warm-up calls."""
    return median_and_best_ms(fn, repeats, warmups=2)


def _sideways(rot, j: int):
    """``rot`` with joint ``j`` bent 20° off its hinge (about the bone's x axis) on every frame."""
    out = rot.copy()
    out[:, j] = quat_multiply(rot[:, j], quat_from_axis_angle([1.0, 0.0, 0.0], 0.35))
    return out


def main() -> int:
    motion = boxing_hook(fps=375.0)
    frame = 250
    window = (150, 350)
    rot = motion.local_rotations
    base_med, base_min = _time(lambda: quat_multiply(rot, rot), repeats=200)

    def fk(one):
        return rotate_joint(one, "r_upper_arm", "flexion", 0.4)

    cases: dict[str, Callable[[], object]] = {
        "FK at one frame, scope='range'": lambda: edit_with_layer(
            motion, frame, fk, scope="range", window=window
        ),
        "FK at one frame, scope='all'": lambda: edit_with_layer(motion, frame, fk, scope="all"),
        "FK, scope='range', re-projected on the limits": lambda: edit_with_layer(
            motion, frame, fk, scope="range", window=window, limits="humanoid"
        ),
    }
    try:
        from motionsphere.kinematics.ik import reach
    except ImportError:  # pragma: no cover - the IK module ships with the package
        reach = None
    if reach is not None:
        hand = motion.skeleton.index("r_hand")
        target = motion.global_positions[frame, hand] + [0.05, 0.05, 0.08]

        def ik(one):
            return reach(one, "r_hand", target)

        cases["IK (reach) at one frame, scope='range'"] = lambda: edit_with_layer(
            motion, frame, ik, scope="range", window=window
        )
        cases["IK (reach) at one frame, scope='all'"] = lambda: edit_with_layer(
            motion, frame, ik, scope="all"
        )
    edited = fk(motion[frame])
    cases["displace only (pose given), scope='all'"] = lambda: displace(motion, frame, edited, scope="all")
    # the FK layer operations spread in DoF space, each frame kept within the limits
    turn = {"flexion": 0.4}
    cases["FK in DoF space (spread_dofs), scope='range'"] = lambda: spread_dofs(
        motion, frame, "r_upper_arm", turn, scope="range", window=window
    )
    cases["FK in DoF space (spread_dofs), scope='all'"] = lambda: spread_dofs(
        motion, frame, "r_upper_arm", turn, scope="all"
    )
    # a joint held outside its limits on every frame (sensed data): the limits keep the spread
    # change from going further out, frame by frame (limit_change on the whole window)
    bent = set_dofs(motion, "r_lower_arm", {"flexion": 1.5}, limits=None)
    bent = bent.replace(
        local_rotations=_sideways(bent.local_rotations, bent.skeleton.index("r_lower_arm"))
    )
    cases["FK in DoF space, scope='all', joint outside its limits"] = lambda: spread_dofs(
        bent, frame, "r_lower_arm", {"flexion": 0.5}, scope="all"
    )

    print(f"motion: {motion!r}; frame {frame}, window {window}")
    print(
        f"baseline quat_multiply over ({motion.num_frames}, {motion.num_joints}, 4): "
        f"median {base_med * 1e3:.1f} µs, best {base_min * 1e3:.1f} µs"
    )
    print(f"{'case':<50} {'median ms':>10} {'best ms':>9} {'× baseline':>11}  goal {GOAL_MS:g} ms")
    ok = True
    for name, fn in cases.items():
        med, best = _time(fn)
        passed = med <= GOAL_MS
        ok &= passed
        print(f"{name:<50} {med:>10.3f} {best:>9.3f} {med / base_med:>11.1f}  {'ok' if passed else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark joint-limit projection: µs per rotation, against baselines timed in the same run.

Run: ``.venv/bin/python benchmarks/bench_limits.py [--n 100000] [--frames 10000] [--repeat 7]``

Cases (all vectorised, random rotations uniform on SO(3), so most of them are outside the limits
and take the full projection path, the worst case for the cone):

* cone with twist: the right shoulder of the default humanoid (flexion 180 / extension 60 /
  abduction 180 / adduction 30, twist [-90, 70]°);
* hinge: the right elbow ([0, 150]°);
* the whole humanoid: ``JointLimits.project`` on (frames, 14, 4).

Baselines: one ``quat_multiply`` over the same array (plain numpy), and scipy's
``Rotation.from_quat(...).as_rotvec()`` round trip. The goal is at most 1 µs per rotation.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation
from timing import best_of

import motionsphere as ms
from motionsphere.kinematics.limits import JointLimits
from motionsphere.rotations import quat_multiply

GOAL_US = 1.0


def random_rotations(shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(*shape, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="rotations per single-joint case")
    ap.add_argument("--frames", type=int, default=10_000, help="frames for the whole humanoid")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)

    h = ms.humanoid()
    limits = JointLimits.from_humanoid(h)
    q = random_rotations((args.n,))
    qb = random_rotations((args.n,), seed=1)
    pose = random_rotations((args.frames, h.skeleton.num_joints), seed=2)

    t_mul = best_of(lambda: quat_multiply(q, qb), args.repeat)
    t_scipy = best_of(lambda: Rotation.from_quat(q, scalar_first=True).as_rotvec(), args.repeat)
    rows = [
        ("baseline: quat_multiply", args.n, t_mul),
        ("baseline: scipy from_quat+as_rotvec", args.n, t_scipy),
        (
            "cone + twist (r_upper_arm)",
            args.n,
            best_of(lambda: limits["r_upper_arm"].project(q), args.repeat),
        ),
        ("hinge (r_lower_arm)", args.n, best_of(lambda: limits["r_lower_arm"].project(q), args.repeat)),
        (
            f"humanoid {args.frames} x {h.skeleton.num_joints}",
            pose.shape[0] * pose.shape[1],
            best_of(lambda: limits.project(pose), args.repeat),
        ),
        (
            f"humanoid violations {args.frames} x {h.skeleton.num_joints}",
            pose.shape[0] * pose.shape[1],
            best_of(lambda: limits.violations(pose), args.repeat),
        ),
    ]
    us_mul = t_mul / args.n * 1e6
    us_scipy = t_scipy / args.n * 1e6
    print(f"{'case':44s} {'N':>9s} {'total ms':>9s} {'µs/rot':>8s} {'x mult':>7s} {'x scipy':>8s}")
    ok = True
    for name, n, t in rows:
        us = t / n * 1e6
        print(f"{name:44s} {n:9d} {t * 1e3:9.2f} {us:8.3f} {us / us_mul:7.1f} {us / us_scipy:8.2f}")
        if not name.startswith("baseline"):
            ok &= us <= GOAL_US
    print(f"goal <= {GOAL_US} µs/rotation: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

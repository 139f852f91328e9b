"""Self-collision of the 14 humanoid capsules: the vectorised closed form against python-fcl, one run.

Run: ``.venv/bin/python benchmarks/bench_collision.py`` (about a minute; ``pip install python-fcl``
for the comparison, skipped when it is missing).

A synthetic 2,000-frame walk at 60 fps on the default humanoid (male, 1.75 m, 14 segments). Reports,
per frame:

* the kernel :func:`motionsphere.constraints.contacts.self_gaps` on all 91 segment pairs × 2,000
  frames in one call, from the capsule ends (the figure to compare with KINEMATICS.md §4, 25.5 µs);
* the same from a Motion: capsules placed in the world from the cached FK, the 78 pairs the
  allowance matrix checks, depths beyond the allowances, the ground (``CollisionScene.measure``);
* :func:`motionsphere.check_contacts` end to end, FK included, on a fresh Motion;
* python-fcl on the same capsules: per frame, ``setTransform`` of the 14 objects and one
  ``fcl.distance`` per pair (91), on a few hundred frames, extrapolated; and ``fcl.collide``.

Goals: ≤ 30 µs/frame for all pairs, ≥ 15× faster than fcl; the distances must agree with fcl's
(max |difference| over the separated pairs is printed).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import motionsphere as ms
from motionsphere.constraints.body import BodyGeometry
from motionsphere.constraints.contacts import CollisionScene, check_contacts, self_gaps
from motionsphere.rotations import matrix_from_quat, quat_between


def best_time(fn, repeats: int) -> tuple[float, float]:
    """Best wall time and best CPU time (this process) [s] of ``repeats`` calls.

    On a loaded machine the wall time includes the time other processes hold the CPU; the CPU time
    does not, so both are printed (numpy runs these kernels on one thread).
    """
    wall = cpu = np.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def walk(h: ms.Humanoid, n: int, fps: float = 60.0) -> ms.Motion:
    """A synthetic walk: hips, knees, shoulders, elbows and chest on sines, the root moving forward."""
    ph = 2.0 * np.pi * np.arange(n) / fps
    rot = np.tile([1.0, 0.0, 0.0, 0.0], (n, h.skeleton.num_joints, 1))

    def turn(name: str, **dofs) -> None:
        spec = h.joint(name)
        v = np.zeros((n, len(spec.dof)))
        for k, val in dofs.items():
            v[:, spec.dof.index(k)] = val
        rot[:, h.skeleton.index(name)] = spec.rotation(v)

    turn("r_upper_leg", flexion=0.5 * np.sin(ph), abduction=0.05)
    turn("l_upper_leg", flexion=-0.5 * np.sin(ph), abduction=0.05)
    turn("r_lower_leg", flexion=0.6 * (1 + np.sin(ph + 1)))
    turn("l_lower_leg", flexion=0.6 * (1 - np.sin(ph + 1)))
    turn("r_upper_arm", flexion=-0.4 * np.sin(ph), abduction=0.1)
    turn("l_upper_arm", flexion=0.4 * np.sin(ph), abduction=0.1)
    turn("r_lower_arm", flexion=0.5 + 0.3 * np.sin(ph))
    turn("l_lower_arm", flexion=0.5 - 0.3 * np.sin(ph))
    turn("chest", flexion=0.1 * np.sin(2 * ph), lateral_bend=0.05 * np.sin(ph))
    root = np.tile(h.rest_root_position, (n, 1))
    root[:, 0] = 1.3 * np.arange(n) / fps
    root[:, 2] -= 0.03 * (1 - np.cos(2 * ph))
    return h.motion(root, rot, fps)


def fcl_setup(fcl, body: BodyGeometry, p0: np.ndarray, p1: np.ndarray):
    """fcl capsules (centred, along local z) and their per-frame transforms (R (F, S, 3, 3), T (F, S, 3))."""
    length = np.linalg.norm(p1[0] - p0[0], axis=1)
    objs = [
        fcl.CollisionObject(fcl.Capsule(float(r), float(lz)))
        for r, lz in zip(body.radius, length, strict=True)
    ]
    axis = (p1 - p0) / np.linalg.norm(p1 - p0, axis=-1, keepdims=True)
    rot = matrix_from_quat(quat_between(np.broadcast_to([0.0, 0.0, 1.0], axis.shape), axis))
    return objs, rot, 0.5 * (p0 + p1)


def fcl_frames(fcl, objs, rot, mid, pairs, frames, mode: str) -> np.ndarray:
    """fcl distances (or collision flags) per frame and pair, one Python loop per frame and pair."""
    out = np.empty((len(frames), len(pairs)))
    dreq, creq = fcl.DistanceRequest(), fcl.CollisionRequest()
    for row, f in enumerate(frames):
        for k, o in enumerate(objs):
            o.setTransform(fcl.Transform(rot[f, k], mid[f, k]))
        for col, (i, j) in enumerate(pairs):
            if mode == "distance":
                out[row, col] = fcl.distance(objs[i], objs[j], dreq, fcl.DistanceResult())
            else:
                out[row, col] = fcl.collide(objs[i], objs[j], creq, fcl.CollisionResult())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--fcl-frames", type=int, default=300, help="frames timed with fcl (then per frame)")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()

    h = ms.humanoid()
    motion = walk(h, args.frames)
    body = BodyGeometry.from_humanoid(h)
    p0, p1 = body.capsules(motion)
    iu, ju = np.triu_indices(len(body.segments), 1)
    n, pairs = args.frames, len(iu)
    print(f"{n} frames, {len(body.segments)} capsules, {pairs} pairs (all), motionsphere {ms.__version__}")

    t_kernel = best_time(lambda: self_gaps(p0, p1, body.radius, iu, ju), args.repeats)
    scene = CollisionScene.build(motion)
    checked = scene.allowance.checked[0].size

    def from_motion() -> None:
        m = scene.measure(motion)
        scene.self_depth(m["self"])

    t_scene = best_time(from_motion, args.repeats)
    t_full = best_time(lambda: check_contacts(motion.replace()), args.repeats)  # fresh Motion: FK included
    us = 1e6 / n
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; per frame, wall | CPU time:")

    def row(label: str, t: tuple[float, float], extra: str = "") -> None:
        print(f"  {label:<50s} {t[0] * us:8.1f} | {t[1] * us:7.1f} µs{extra}")

    row(f"numpy kernel, {pairs} pairs x {n} frames, one call", t_kernel,
        f"  ({t_kernel[1] * 1e9 / (n * pairs):.0f} ns/pair CPU)")  # fmt: skip
    row(f"numpy from the Motion (capsules, {checked} pairs, ground)", t_scene)
    row("check_contacts end to end (FK + report)", t_full)

    try:
        import fcl
    except ImportError:
        print("python-fcl not installed: comparison skipped (pip install python-fcl)")
        return
    objs, rot, mid = fcl_setup(fcl, body, p0, p1)
    pair_list = list(zip(iu.tolist(), ju.tolist(), strict=True))
    frames = np.linspace(0, n - 1, min(args.fcl_frames, n)).astype(int)
    t0, c0 = time.perf_counter(), time.process_time()
    d_fcl = fcl_frames(fcl, objs, rot, mid, pair_list, frames, "distance")
    t_fd = ((time.perf_counter() - t0) / len(frames), (time.process_time() - c0) / len(frames))
    t0, c0 = time.perf_counter(), time.process_time()
    fcl_frames(fcl, objs, rot, mid, pair_list, frames, "collide")
    t_fc = ((time.perf_counter() - t0) / len(frames), (time.process_time() - c0) / len(frames))
    row("python-fcl distance: setTransform + per-pair loop", (t_fd[0] * n, t_fd[1] * n))
    row("python-fcl collide: setTransform + per-pair loop", (t_fc[0] * n, t_fc[1] * n))
    speed = [t_fd[k] / (t_kernel[k] / n) for k in (0, 1)]
    print(f"speed-up of the numpy kernel vs fcl distance: {speed[0]:.0f}x wall, {speed[1]:.0f}x CPU; "
          f"vs fcl collide: {t_fc[1] / (t_kernel[1] / n):.0f}x CPU")  # fmt: skip

    gap, _, _ = self_gaps(p0[frames], p1[frames], body.radius, iu, ju)
    apart = gap > 1e-6
    diff = np.abs(gap[apart] - d_fcl[apart])
    print(f"max |numpy − fcl| distance over {int(apart.sum())} separated pairs: {diff.max():.2e} m")
    for label, k in (("wall", 0), ("CPU", 1)):
        ok_t = t_kernel[k] * us <= 30.0
        ok_x = speed[k] >= 15.0
        print(f"goals ({label} time): <= 30 µs/frame {'met' if ok_t else 'MISSED'}; "
              f">= 15x fcl {'met' if ok_x else 'MISSED'}")  # fmt: skip


if __name__ == "__main__":
    main()

"""Two-bone IK: the vectorised closed form against ikpy, on the same targets, in one run.

Run: ``.venv/bin/python benchmarks/bench_ik.py`` (about a minute; ``pip install ikpy`` for the
comparison, which is skipped when ikpy is missing); ``--stages --n 20000`` prints the CPU time of
each step of one reach instead (the profile of issue #18).

Reports, per solve:

* the raw position kernel :func:`motionsphere.kinematics.ik.solve_two_bone` on N targets in one
  call (the figure to compare with KINEMATICS.md §1.3, 113 ns/solve);
* the full humanoid :func:`motionsphere.kinematics.ik.reach` on an N-frame motion (one target per
  frame): partial FK, hinge-form rotations, shoulder limits with the swivel search, the check FK
  and a new Motion; with and without joint limits;
* ikpy 4.2 on a 3-DoF arm (shoulder yaw + pitch, elbow pitch) with the humanoid's arm lengths,
  a few hundred solves, extrapolated to N.

Goals: ≤ 500 ns/solve vectorised, ≥ 10⁴ × faster than ikpy.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import motionsphere as ms
from motionsphere.kinematics.ik import EFFECTORS, reach, solve_two_bone
from motionsphere.kinematics.limits import JointLimits


def settle_allocator() -> None:
    """Put glibc's malloc in the state of a process that has held a large array (a long BVH).

    glibc serves blocks above its mmap threshold (128 KiB at start, raised to the size of the largest
    mapped block freed so far, at most 32 MiB) by fresh mappings, and gives its heap's free top back
    to the system beyond twice that. So in a fresh process whether a 20k-frame reach's columns
    (160 kB each) and rotations (9 MB) come from reused memory or from fresh, faulting pages depends
    on what the process happened to free before: measured 0 or about 3,300 minor faults per reach,
    +400-500 ns/frame on this machine, flipped by unrelated changes in the order of allocations.
    One 32 MB array allocated and freed raises the threshold to 32 MB once and for all, so the
    figures compare the computations, not the allocator's history.
    """
    block = np.ones(4_000_000)
    del block


def minor_faults(fn) -> int:
    """Minor page faults of one call of ``fn`` (0 when its memory is reused)."""
    import resource

    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    fn()
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before


def best_time(fn, repeats: int) -> float:
    """Best wall time [s] of ``repeats`` calls."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def arm_targets(h: ms.Humanoid, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Reachable right-hand targets in front of the body: world points (n, 3) and the shoulder (3,)."""
    sk = h.skeleton
    shoulder = sk.rest_positions()[sk.index("r_upper_arm")]
    lengths = sk.bone_lengths
    reach_len = lengths[sk.index("r_lower_arm")] + lengths[sk.index("r_hand")]
    az = -np.radians(rng.uniform(-25, 40, n))
    el = np.radians(rng.uniform(-70, 50, n))
    d = reach_len * rng.uniform(0.45, 0.95, n)
    dirs = np.stack((np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)), axis=1)
    return shoulder + d[:, None] * dirs, shoulder


def bench_kernel(n: int, rng: np.random.Generator, repeats: int) -> float:
    l1, l2 = 0.29, 0.27
    a = rng.normal(size=(n, 3))
    b0 = a + [0, 0, -l1]
    c0 = b0 + [0, 0, -l2]
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    target = a + rng.uniform(0.1, 0.55, n)[:, None] * dirs
    pole = a + rng.normal(size=(n, 3))
    flex = np.radians(150)

    def run():
        return solve_two_bone(a, b0, c0, target, pole, l1, l2, max_flexion=flex)

    mid, tip, reached = run()
    t = best_time(run, repeats)
    err = np.linalg.norm(tip - target, axis=1)
    bone = max(
        np.abs(np.linalg.norm(mid - a, axis=1) - l1).max(),
        np.abs(np.linalg.norm(tip - mid, axis=1) - l2).max(),
    )
    print(
        f"kernel   solve_two_bone, {n} targets in one call: {t * 1e3:7.2f} ms = {t / n * 1e9:6.0f} ns/solve"
    )
    print(
        f"         reached {reached.mean():.1%}; max |C-T| on reached {err[reached].max():.1e} m; "
        f"bone lengths kept to {bone:.1e} m"
    )
    return t / n


def bench_reach(n: int, rng: np.random.Generator, repeats: int) -> tuple[float, np.ndarray, np.ndarray]:
    h = ms.humanoid()
    motion = h.rest_motion(n)
    targets, shoulder = arm_targets(h, n, rng)
    limits = JointLimits.from_humanoid(h) if _has_limits() else None
    settle_allocator()
    reach(motion, "r_hand", targets, limits=limits or None, model=h)  # warm caches
    out = {}
    for label, lim in (("with limits", limits), ("no limits", None)):
        if label == "with limits" and limits is None:
            print("reach    (kinematics/limits.py not available: limits skipped)")
            continue

        def run(lim=lim):
            return reach(motion, "r_hand", targets, limits=lim, model=h)

        edited, reached = run()
        faults = minor_faults(run)
        t = best_time(run, repeats)
        tip = edited.global_positions[:, h.skeleton.index("r_hand")]
        err = np.linalg.norm(tip - targets, axis=1)
        line = (
            f"reach    humanoid r_hand, {n} frames, {label:11s}: {t * 1e3:7.2f} ms = "
            f"{t / n * 1e9:6.0f} ns/solve; reached {reached.mean():.1%}, "
            f"max |C-T| on reached {err[reached].max():.1e} m, {faults} page faults"
        )
        if label == "with limits":
            line += f", max limit violation {limits.violations(edited).max():.1e} rad"
        print(line)
        if label == "with limits":
            shoulder_q = edited.local_rotations[:, h.skeleton.index("r_upper_arm")]
            t_check = best_time(lambda q=shoulder_q: limits["r_upper_arm"].violation(q), repeats)
            print(
                f"         of which the limits module's shoulder check alone (JointLimit.violation on {n} "
                f"rotations, done once per reach): {t_check * 1e3:.2f} ms = {t_check / n * 1e9:.0f} ns/solve"
            )
        out[label] = t / n
    return out.get("with limits", out["no limits"]), targets, shoulder


def _has_limits() -> bool:
    try:
        import motionsphere.kinematics.limits  # noqa: F401
    except ImportError:
        return False
    return True


def bench_ikpy(targets: np.ndarray, shoulder: np.ndarray, solves: int) -> float | None:
    try:
        from ikpy.chain import Chain
        from ikpy.link import OriginLink, URDFLink
    except ImportError:
        print("ikpy     not installed (pip install ikpy): comparison skipped")
        return None
    h = ms.humanoid()
    sk = h.skeleton
    up, mid, end = EFFECTORS["r_hand"]
    l1, l2 = sk.bone_lengths[sk.index(mid)], sk.bone_lengths[sk.index(end)]
    chain = Chain(
        [
            OriginLink(),
            URDFLink("shoulder_yaw", np.zeros(3), np.zeros(3), rotation=np.array([0.0, 0.0, 1.0])),
            URDFLink("shoulder_pitch", np.zeros(3), np.zeros(3), rotation=np.array([0.0, 1.0, 0.0])),
            URDFLink("elbow", np.array([0.0, 0.0, -l1]), np.zeros(3), rotation=np.array([0.0, 1.0, 0.0])),
            URDFLink("wrist", np.array([0.0, 0.0, -l2]), np.zeros(3), joint_type="fixed"),
        ],
        active_links_mask=[False, True, True, True, False],
    )
    local = targets[:solves] - shoulder
    errs = []
    t0 = time.perf_counter()
    for p in local:
        q = chain.inverse_kinematics(p)
        errs.append(np.linalg.norm(chain.forward_kinematics(q)[:3, 3] - p))
    t = (time.perf_counter() - t0) / len(local)  # includes one FK per solve for the accuracy check
    errs = np.array(errs)
    print(
        f"ikpy     3-DoF arm, {len(local)} solves: {t * 1e3:7.2f} ms/solve "
        f"(extrapolated to {len(targets)}: {t * len(targets):.0f} s); median |C-T| {np.median(errs):.1e} m, "
        f"p95 {np.percentile(errs, 95):.1e} m, {np.mean(errs > 1e-3):.0%} > 1 mm"
    )
    return t


#: The named steps of one reach (module, function): the partial FK of the chain, the reach axes and
#: bend directions, the hinge turn, the upper segment's alignment, the limits (the check of every
#: frame, then the swivel search of the rows outside) and the new Motion.
STAGES = (
    ("limb", "_current"),
    ("limb", "_reach_direction"),
    ("limb", "_hinge_turn"),
    ("limb", "_align"),
    ("limb", "_upper_inside"),
    ("limb", "_swivel"),
    ("ik", "_with_rotations"),
)


def bench_stages(n: int, rng: np.random.Generator, repeats: int) -> None:
    """CPU time [s] of each named step of ``reach`` (default limits), best of ``repeats`` reaches;
    CPU time, not wall time, so that other processes on a shared machine count less."""
    from motionsphere.kinematics import ik, limb

    modules = {"limb": limb, "ik": ik}
    h = ms.humanoid()
    motion = h.rest_motion(n)
    targets, _ = arm_targets(h, n, rng)
    settle_allocator()
    spent: dict[str, float] = {}
    swivel_rows = [0]
    originals = {}
    for mod, name in STAGES:
        fn = getattr(modules[mod], name, None)
        if fn is None:
            continue
        originals[(mod, name)] = fn

        def timed(*args, _fn=fn, _name=name, **kw):
            t0 = time.process_time()
            out = _fn(*args, **kw)
            spent[_name] = spent.get(_name, 0.0) + time.process_time() - t0
            if _name == "_swivel":
                swivel_rows[0] = len(args[2])
            return out

        setattr(modules[mod], name, timed)
    best: dict[str, float] = {}
    total = np.inf
    try:
        for _ in range(repeats):
            spent.clear()
            t0 = time.process_time()
            reach(motion, "r_hand", targets, model=h)
            total = min(total, time.process_time() - t0)
            for k, v in spent.items():
                best[k] = min(best.get(k, np.inf), v)
    finally:
        for (mod, name), fn in originals.items():
            setattr(modules[mod], name, fn)
    faults = minor_faults(lambda: reach(motion, "r_hand", targets, model=h))
    print(f"stages   reach r_hand, {n} frames, default limits, CPU time best of {repeats} "
          f"(total {total / n * 1e9:.0f} ns/frame, {faults} page faults a reach):")  # fmt: skip
    for _, name in STAGES:
        if name in best:
            note = f"  ({swivel_rows[0]} rows outside the shoulder's limits)" if name == "_swivel" else ""
            inner = " (with _swivel)" if name == "_upper_inside" else ""
            print(f"         {name:16s}{inner:19s} {best[name] / n * 1e9:6.0f} ns/frame{note}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10_000, help="targets per vectorised call")
    parser.add_argument("--ikpy-solves", type=int, default=300, help="ikpy solves to time")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--stages", action="store_true", help="only the CPU time of each step of reach")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    if args.stages:
        bench_stages(args.n, rng, args.repeats)
        return
    t_kernel = bench_kernel(args.n, rng, args.repeats)
    t_reach, targets, shoulder = bench_reach(args.n, rng, args.repeats)
    t_ikpy = bench_ikpy(targets, shoulder, args.ikpy_solves)
    goal = 500e-9
    print(
        f"goal     ≤ 500 ns/solve: kernel {'met' if t_kernel <= goal else 'MISSED'}, "
        f"full reach {'met' if t_reach <= goal else 'MISSED'}"
    )
    if t_ikpy is not None:
        print(
            f"ratio    ikpy / kernel = {t_ikpy / t_kernel:,.0f}x "
            f"(goal ≥ 10,000x: {'met' if t_ikpy / t_kernel >= 1e4 else 'MISSED'}); "
            f"ikpy / full reach = {t_ikpy / t_reach:,.0f}x ({'met' if t_ikpy / t_reach >= 1e4 else 'MISSED'})"
        )


if __name__ == "__main__":
    main()

"""Benchmark full-body Motion-Sphere validation of a long humanoid motion, against baselines timed
in the same run.

Run: ``.venv/bin/python benchmarks/bench_validate.py [--frames 10000] [--repeat 5] [--file PATH]``

The motion is a real take mapped onto the humanoid by the default pipeline (its hinge calibration
applied) and tiled to ``--frames`` frames: by default the CMU walk ``bvh-cmu/131_02.bvh`` (optical
mocap: every position check runs); ``--file`` takes another, e.g. an OpenIA unit motion (sensed:
the ground, floating and skating checks are skipped, an IMU gives no root translation). Cases:

* ``validate(motion, checks=("sphere", "twist"))``: the Motion-Sphere proper (every bone's swing
  point against its anatomical KCA and its twist against its range, plus the motion outside the
  editing model's DoF, reported as unmodelled);
* each check alone, on a new Motion whose FK is computed before the timing (a Motion caches what its
  checks derive, e.g. the contacts' capsules and gaps: timed on the same Motion, a second call would
  read them back);
* ``validate(motion)``: everything, on a new Motion with its FK computed before the timing, on a
  fresh Motion (so its FK is included), and again on the same Motion (what a second validation of an
  unchanged motion costs).

Baselines: the motion's forward kinematics alone (a fresh Motion's ``global_positions``), and
scipy's ``Rotation.from_quat(...).apply`` of the F × J rest axes (the swing points by scipy).
The goal is full-body validation in at most 100 ms.

The self-contact depths (``ContactReport.self_depth``) come from a broad phase that measures the
exact capsule gap only where a pair can be deeper than its allowance: its time is printed next to
the full kernel's on every pair-frame (``self_gaps`` + the depths, what the check did before), with
the share of pair-frames the broad phase leaves to the kernel, and the two results are compared bit
for bit.

**First call in a process** (``--first``, run in fresh processes, best of ``--repeat``): the time of
the first ``validate(motion, checks=...)`` after ``import motionsphere`` and the motion's loading
(both outside the timing), next to the same process's second call and to the first call of a plain
numpy baseline of the same angle computations (swing points ``quat_apply`` of the rest axes and
twists ``twist_angle`` about the twist axes, F × J each): what a script or the CLI pays once. The
motion is loaded by the default pipeline (``to_humanoid``) first, as the CLI does; the all-checks
case's first call imports ``motionsphere.constraints`` and builds the capsules (where
``PYTHONDONTWRITEBYTECODE`` is set, as on the CI machine, that import compiles its sources, ~50 ms).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from timing import best_of

import motionsphere as ms
from motionsphere.sphere.trajectory import bone_axes
from motionsphere.sphere.validate import CHECKS, validate

GOAL_MS = 100.0
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
DEFAULT_FILE = SHARED / "bvh-cmu" / "131_02.bvh"


def tiled(path: Path, frames: int) -> ms.Motion:
    m = ms.to_humanoid(ms.load(path))
    reps = -(-frames // m.num_frames)
    rot = np.tile(np.asarray(m.local_rotations), (reps, 1, 1))[:frames]
    root = np.tile(np.asarray(m.root_positions), (reps, 1))[:frames]
    return m.replace(local_rotations=rot, root_positions=root)


FIRST_CASES = {
    "sphere + twist": ("sphere", "twist"),
    "sphere + twist + jumps": ("sphere", "twist", "jumps"),
    "all checks (FK computed)": CHECKS,  # the first contacts check imports and builds the capsules
}


def self_contact_kernels(motion: ms.Motion, repeat: int) -> tuple[float, float, float, bool]:
    """The self-contact depths of ``motion`` by the full kernel and by the broad phase: their best
    times [s], the share of pair-frames the broad phase measures exactly, and whether the two
    depth arrays are equal bit for bit."""
    # imported here: the first-call cases time validate's own first import of the constraints
    from motionsphere.constraints.contacts import CollisionScene, broad_phase, self_depths, self_gaps

    scene = CollisionScene.build(motion)
    p0, p1 = scene.body.capsules(motion)
    r = scene.body.radius
    ia, ib = scene.allowance.checked
    allow = scene.allowance.matrix[ia, ib]
    full = scene.self_depth(self_gaps(p0, p1, r, ia, ib)[0])
    fast = self_depths(p0, p1, r, ia, ib, allow)
    share = broad_phase(p0, p1, r, ia, ib, allow)[0].size / full.size
    t_full = best_of(lambda: scene.self_depth(self_gaps(p0, p1, r, ia, ib)[0]), repeat)
    t_fast = best_of(lambda: self_depths(p0, p1, r, ia, ib, allow), repeat)
    return t_full, t_fast, share, full.tobytes() == fast.tobytes()


def best_on_new(motion: ms.Motion, checks: tuple[str, ...] | None, repeat: int) -> float:
    """Best time [s] of ``validate(·, checks=checks)`` over ``repeat`` calls, each on a new Motion equal
    to ``motion`` whose FK is computed before the timing (nothing a previous call cached is reused)."""
    best = float("inf")
    for _ in range(repeat + 1):  # the first call warms the process (imports, rig constants)
        new = motion.replace()
        _ = new.global_positions, new.global_rotations
        t0 = time.perf_counter()
        validate(new) if checks is None else validate(new, checks=checks)
        best = min(best, time.perf_counter() - t0)
    return best


def first_call(args: argparse.Namespace) -> int:
    """In this (fresh) process: print the first and second call times [ms] of one case."""
    motion = tiled(args.file, args.frames)
    _ = motion.global_positions
    if args.one == "numpy":
        from motionsphere.rotations import quat_apply, twist_angle
        from motionsphere.sphere.trajectory import bone_axes

        h = motion.metadata["humanoid"]
        model = ms.humanoid(h["variant"], h["height"], head="head" in motion.skeleton.names)
        rest, taxis = bone_axes(model, model.anatomy)
        q = np.asarray(motion.local_rotations)

        def fn() -> object:
            return quat_apply(q, rest[None]), twist_angle(q, taxis[None])
    else:
        checks = FIRST_CASES[args.one]

        def fn() -> object:
            return validate(motion, checks=checks)

    t0 = time.perf_counter()
    fn()
    t1 = time.perf_counter()
    fn()
    t2 = time.perf_counter()
    print(f"{1e3 * (t1 - t0):.3f} {1e3 * (t2 - t1):.3f}")
    return 0


def first_calls(args: argparse.Namespace) -> dict[str, tuple[float, float]]:
    """Per case: the best first and second call [ms] over ``args.repeat`` fresh processes."""
    import subprocess

    out = {}
    for case in ("numpy", *FIRST_CASES):
        runs = []
        for _ in range(args.repeat):
            cmd = [sys.executable, __file__, "--one", case, "--frames", str(args.frames)]
            cmd += ["--file", str(args.file)]
            text = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.split()
            runs.append((float(text[0]), float(text[1])))
        out[case] = (min(r[0] for r in runs), min(r[1] for r in runs))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--file", type=Path, default=DEFAULT_FILE)
    ap.add_argument("--first", action="store_true", help="also time the first call in fresh processes")
    ap.add_argument("--one", help=argparse.SUPPRESS)  # a fresh process's case (see --first)
    args = ap.parse_args(argv)
    if not args.file.exists():
        print(f"data not found: {args.file} (see ../shared/data/PROVENANCE.md)", file=sys.stderr)
        return 2
    if args.one:
        return first_call(args)

    motion = tiled(args.file, args.frames)
    h = motion.metadata["humanoid"]
    model = ms.humanoid(h["variant"], h["height"], head="head" in motion.skeleton.names)
    _ = motion.global_positions  # computed once: the baselines and best_on_new start from it
    n, j = motion.num_frames, motion.num_joints
    rest, _ = bone_axes(model, model.anatomy)
    rest_all = np.broadcast_to(rest, (n, j, 3)).reshape(-1, 3)
    quats = np.asarray(motion.local_rotations).reshape(-1, 4)

    t_fk = best_of(lambda: motion.replace().global_positions, args.repeat)
    t_scipy = best_of(lambda: Rotation.from_quat(quats, scalar_first=True).apply(rest_all), args.repeat)
    t_sphere = best_on_new(motion, ("sphere", "twist"), args.repeat)
    t_jumps = best_on_new(motion, ("sphere", "twist", "jumps"), args.repeat)
    per_check = {c: best_on_new(motion, (c,), args.repeat) for c in CHECKS}
    t_full_fk = best_on_new(motion, None, args.repeat)
    t_no_contacts = best_on_new(motion, tuple(c for c in CHECKS if c not in ("self", "props")), args.repeat)
    t_full = best_of(lambda: validate(motion.replace()), args.repeat)
    t_again = best_of(lambda: validate(motion), args.repeat)
    contacts = self_contact_kernels(motion, args.repeat)

    print(f"motion: {args.file.name} tiled to {n} frames × {j} segments ({n * j:,} bone samples)")
    print(f"{'case':<44} {'ms':>9} {'× FK':>7} {'× scipy':>8}")

    def row(label: str, t: float) -> None:
        print(f"{label:<44} {1e3 * t:>9.2f} {t / t_fk:>7.2f} {t / t_scipy:>8.2f}")

    row("baseline: forward kinematics (fresh Motion)", t_fk)
    row("baseline: scipy Rotation.from_quat().apply", t_scipy)
    row("validate sphere + twist", t_sphere)
    row("validate sphere + twist + jumps", t_jumps)
    for c, t in per_check.items():
        row(f"  check {c!r} alone (FK computed)", t)
    row("validate all checks but self/props (FK computed)", t_no_contacts)
    row("validate all checks (FK computed)", t_full_fk)
    row("validate all checks (fresh Motion, with FK)", t_full)
    row("validate all checks again (same Motion)", t_again)
    (t_full_kernel, t_broad, share, same) = contacts
    row("  self depths: full kernel on every pair-frame", t_full_kernel)
    row("  self depths: broad phase + kernel", t_broad)
    print(
        f"  broad phase: {share:.1%} of the pair-frames measured exactly, {t_full_kernel / t_broad:.1f}× "
        f"faster, depths {'bit for bit the same' if same else 'DIFFERENT'}"
    )
    if args.first:
        print(f"\nfirst call in a fresh process (best of {args.repeat}), ms:")
        print(f"{'case':<44} {'first':>9} {'second':>9}")
        for case, (first, second) in first_calls(args).items():
            label = "baseline: numpy swing points + twists" if case == "numpy" else f"validate {case}"
            print(f"{label:<44} {first:>9.2f} {second:>9.2f}")
    verdict = "met" if 1e3 * t_full <= GOAL_MS else "NOT met"
    print(
        f"goal: full-body validation <= {GOAL_MS:g} ms: {verdict} ({1e3 * t_full:.1f} ms; sphere + twist "
        f"{1e3 * t_sphere:.1f} ms, {1e6 * t_sphere / (n * j):.3f} µs per bone sample)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

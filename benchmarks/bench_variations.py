"""Benchmark variations per second for a 200-frame scenario: serial, a local process pool, and a
Dask LocalCluster with 1 and 2 workers, all in one run.

Run: ``.venv/bin/python benchmarks/bench_variations.py [-n 96] [--profile] [--quick]``
(``--quick``: only the serial run and the local pool.)

The scenario is ``tests/data/variations/hook_200.yaml`` (the authors' right hook RHS_UM05 brought
inside the joint limits, cut at the hit, its hit moved onto a target sphere with a constrained
reach, resampled to 200 frames); the sweep moves the target, the body's height and variant.
Every variation runs the whole scenario, validates it, and is written as BVH with its index row.

Figures are steady-state rates: the pool and the cluster's workers are started and warmed up (one
batch each) before the timed run, and each timed run writes into a fresh folder. The baseline is
the serial run in this process; "scaling" is rate(2 workers) / (2 x rate(1 worker)).
Goals: >= 50 variations/s, >= 80 % scaling from 1 to 2 Dask workers.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import logging
import multiprocessing
import os
import pstats
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "tests" / "data" / "variations" / "hook_200.yaml"
DATA_ROOT = ROOT.parent / "shared" / "data" / "openia-unit-motions"
GOAL_RATE = 50.0
GOAL_SCALING = 0.80


def sweep_file(folder: Path) -> Path:
    """The benchmark's sweep: target, height and variant vary; the length stays 200 frames."""
    path = folder / "bench.sweep.yaml"
    path.write_text(yaml.safe_dump({
        "format": "motionsphere-sweep", "seed": 11, "scenario": str(SCENARIO),
        "parameters": {
            "props.target.center.0": {"uniform": [0.80, 0.88]},
            "props.target.center.2": {"jitter": 0.04},
            "humanoid.height": {"uniform": [1.62, 1.88]},
            "humanoid.variant": {"values": ["male", "female"]},
        },
    }))  # fmt: skip
    return path


def timed(sweep: Path, n: int, out: Path, **kw) -> tuple[float, float]:
    """(variations per second, mean compute time of one variation inside its worker [s])."""
    from motionsphere.scenario.variations import generate_variations

    t0 = time.perf_counter()
    report = generate_variations(sweep, n=n, out_dir=out, data_root=DATA_ROOT, **kw)
    seconds = time.perf_counter() - t0
    if report.failed or len(report.computed) != n:
        raise SystemExit(f"benchmark run failed: {report}")
    lines = (out / "journal.jsonl").read_text().splitlines()
    compute = sum(json.loads(line)["seconds"] for line in lines) / len(lines)
    return n / seconds, compute


def profile(sweep: Path, folder: Path, n: int = 20) -> str:
    """Where a serial run spends its time (cumulative, the top entries)."""
    from motionsphere.scenario.variations import generate_variations

    pr = cProfile.Profile()
    pr.enable()
    generate_variations(sweep, n=n, out_dir=folder / "profile", data_root=DATA_ROOT, executor="serial")
    pr.disable()
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats(os.environ.get("BENCH_SORT", "cumulative")).print_stats(28)
    return buf.getvalue()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=96, help="variations per timed run")
    ap.add_argument("--profile", action="store_true", help="print where a serial run spends its time")
    ap.add_argument("--quick", action="store_true", help="serial and local pool only")
    args = ap.parse_args(argv)
    if not DATA_ROOT.is_dir():
        print(f"needs the OpenIA unit motions at {DATA_ROOT}", file=sys.stderr)
        return 2
    logging.getLogger("distributed").setLevel(logging.ERROR)
    from distributed import LocalCluster

    from motionsphere import load_scenario, run_scenario

    rates: dict[str, float] = {}
    compute: dict[str, float] = {}
    workers = {"serial (this process)": 1, "local pool, 2 processes": 2, "dask LocalCluster, 1 worker": 1,
               "dask LocalCluster, 2 workers": 2}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = sweep_file(folder)
        frames = run_scenario(load_scenario(SCENARIO), data_root=DATA_ROOT).motion.num_frames
        print(f"scenario {SCENARIO.name}: {frames} frames per variation; {args.n} variations per run; "
              f"{multiprocessing.cpu_count()} cores")  # fmt: skip

        timed(sweep, 4, folder / "warm-serial", executor="serial")
        name = "serial (this process)"
        rates[name], compute[name] = timed(sweep, args.n, folder / "serial", executor="serial")

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
            timed(sweep, 8, folder / "warm-pool", executor=pool, batch_size=1)
            name = "local pool, 2 processes"
            rates[name], compute[name] = timed(sweep, args.n, folder / "pool", executor=pool)
        cold = "(pool start-up not timed: --quick)"
        if not args.quick:
            t0 = time.perf_counter()
            rate_cold, _ = timed(sweep, args.n, folder / "pool-cold", workers=2)
            cold = f"(with the pool's start-up: {rate_cold:.1f}/s, {time.perf_counter() - t0:.1f} s)"

        for k in () if args.quick else (1, 2):
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True, dashboard_address=None,
                              silence_logs=logging.ERROR) as cluster:  # fmt: skip
                timed(sweep, 4 * k, folder / f"warm-dask{k}", scheduler=cluster, batch_size=1)
                name = f"dask LocalCluster, {k} worker{'s' if k > 1 else ''}"
                rates[name], compute[name] = timed(sweep, args.n, folder / f"dask{k}", scheduler=cluster)

        base = rates["serial (this process)"]
        print(f"\n{'executor':<32}{'variations/s':>14}{'x serial':>10}{'compute ms':>12}{'busy':>7}")
        for name, rate in rates.items():
            busy = rate * compute[name] / workers[name]  # share of the wall time the workers computed
            ms_each = 1000 * compute[name]
            print(f"{name:<32}{rate:>14.1f}{rate / base:>10.2f}{ms_each:>12.1f}{100 * busy:>6.0f}%")
        print("(compute ms: one variation's run inside its worker; busy: how much of the run the "
              "workers spent computing)")
        print(cold)
        best = max(rates.values())
        if args.quick:
            print("\nscaling 1 -> 2 Dask workers: not measured (--quick)")
        else:
            scaling = rates["dask LocalCluster, 2 workers"] / (2 * rates["dask LocalCluster, 1 worker"])
            goal = f"(goal >= {100 * GOAL_SCALING:.0f} %)"
            print(f"\nscaling 1 -> 2 Dask workers: {100 * scaling:.0f} % {goal}")
        print(f"best rate: {best:.1f} variations/s (goal >= {GOAL_RATE:.0f}); per variation "
              f"{1000 / base:.1f} ms of one core")  # fmt: skip
        if args.profile:
            print("\nwhere a serial run spends its time:\n" + profile(sweep, folder))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Issue #18's table in one run: start-up, CLI, large BVH load and FK, end-to-end reach, each row beside
its anchor measured in the same run (numpy, pybvh 0.9.0, ikpy 4.2.1), with the ratio and the goal.

Run from the project root::

    .venv/bin/python benchmarks/bench_startup.py [--rounds R] [--repeat N]

Every figure is the best wall time of fresh processes (start-up rows: N processes per round) or of
N calls in one process (load, FK, reach), over R interleaved rounds, so that a burst of load from
other processes on a shared machine does not decide a ratio. The children run with a private
``PYTHONPYCACHEPREFIX`` and one warm-up run first, so that both sides start with compiled bytecode, as
an installed package does (pip compiles it; the project's own environment may set
``PYTHONDONTWRITEBYTECODE``, which would make every motionsphere start compile its sources).

Rows:

* ``import motionsphere`` against ``import numpy, pybvh`` (and plain ``import numpy``); goal ≤ 0.15 s.
  The file formats are imported on first use: the row below it adds ``motionsphere.load`` (the
  formats' registry, not yet the formats themselves).
* a cold process that imports, reads CMU 01_01 (2,752 frames) and runs FK (all joint positions):
  ``motionsphere.load(...).global_positions`` against ``pybvh.read_bvh_file`` +
  ``frames_to_node_positions``; goal ratio ≤ 1.0.
* ``motionsphere info 01_01.bvh`` (the installed command) against the pybvh cold process; goal ≤ 0.5 s.
* 01_01 tiled to 50,000 frames (37.5 MB): load and FK in one process (``benchmarks/bench_bvh.py``'s
  measurements); goals load ≤ 0.5 × pybvh, FK ≤ 0.1 × pybvh, peak RSS (load + FK) ≤ 250 MiB.
* ``reach`` of the right hand, 20,000 frames, one target per frame, default joint limits, against
  the position kernel ``solve_two_bone`` on the same number of targets and ikpy's solver per target;
  goal ≤ 0.5 µs per frame. The child first puts glibc's malloc in the state of a process that has held
  a large array (``bench_ik.settle_allocator``: otherwise whether a reach's arrays fault in fresh pages
  depends on the allocation history, +400-500 ns/frame); the row shows the page faults of one reach.

The first-call ``validate`` row of the issue belongs to the Motion-Sphere's validation rewrite and is
not measured here.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_bvh  # noqa: E402 - the 50k-frame measurements and the tiling

SOURCE = bench_bvh.SOURCE
BIN = Path(sys.executable).parent
REACH_FRAMES = 20_000


def _child_env(cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(cache)
    return env


def _wall(cmd: list[str], env: dict[str, str]) -> float:
    """Wall time [s] of one run of ``cmd``; an error if it fails."""
    t = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, check=False)
    dt = time.perf_counter() - t
    if res.returncode:
        raise SystemExit(f"{' '.join(cmd[:3])}... failed:\n{res.stderr[-2000:]}")
    return dt


def _cold_commands(path: Path) -> dict[str, list[str]]:
    py = sys.executable
    p = str(path)
    return {
        "import numpy": [py, "-c", "import numpy"],
        "import numpy, pybvh": [py, "-c", "import numpy, pybvh"],
        "import motionsphere": [py, "-c", "import motionsphere"],
        "import motionsphere, load": [py, "-c", "import motionsphere as ms; ms.load"],
        "ours cold load+FK": [py, "-c", f"import motionsphere as ms; ms.load({p!r}).global_positions"],
        "pybvh cold load+FK": [
            py,
            "-W",
            "ignore",
            "-c",
            f"import pybvh; b = pybvh.read_bvh_file({p!r}); pybvh.frames_to_node_positions(b, b.root_pos, "
            "b.joint_angles)",
        ],
        "motionsphere info": [str(BIN / "motionsphere"), "info", p],
    }


def _reach_child(n: int, repeat: int, ikpy_solves: int) -> dict:
    """Run in a child: kernel, reach (default limits, and none), ikpy per solve [s]."""
    import numpy as np
    from bench_ik import arm_targets, bench_ikpy, best_time, minor_faults, settle_allocator

    import motionsphere as ms
    from motionsphere.kinematics.ik import reach, solve_two_bone

    rng = np.random.default_rng(0)
    h = ms.humanoid()
    motion = h.rest_motion(n)
    targets, shoulder = arm_targets(h, n, rng)
    a = np.broadcast_to(shoulder, (n, 3))
    l1, l2 = 0.29, 0.27
    b0, c0 = a + [0.0, 0.0, -l1], a + [0.0, 0.0, -l1 - l2]
    pole = a + [0.0, -1.0, 0.0]
    out: dict = {}
    settle_allocator()  # as in a process that has held a large array (see bench_ik.settle_allocator)
    reach(motion, "r_hand", targets)  # warm the caches (rig constants, limits)
    out["reach_page_faults"] = minor_faults(lambda: reach(motion, "r_hand", targets))
    out["kernel"] = best_time(lambda: solve_two_bone(a, b0, c0, targets, pole, l1, l2), repeat) / n
    out["reach"] = best_time(lambda: reach(motion, "r_hand", targets), repeat) / n
    out["reach_no_limits"] = best_time(lambda: reach(motion, "r_hand", targets, limits=None), repeat) / n
    with contextlib.redirect_stdout(io.StringIO()):
        out["ikpy"] = bench_ikpy(targets, shoulder, ikpy_solves)
    return out


def s(seconds: float) -> str:
    return f"{seconds:.3f} s"


def ns(seconds: float) -> str:
    return f"{seconds * 1e9:.0f} ns"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    parser.add_argument("--repeat", type=int, default=5, help="processes or calls per round (default 5)")
    parser.add_argument("--reach-child", nargs=3, type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.reach_child:
        print(json.dumps(_reach_child(*args.reach_child)))
        return
    if not SOURCE.is_file():
        raise SystemExit(f"benchmark data not found: {SOURCE} (the shared data folder ../shared/data)")
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        env = _child_env(Path(tmp) / "pycache")
        cold = _cold_commands(SOURCE)
        for cmd in cold.values():  # warm-up: compile the bytecode once, read the file once
            _wall(cmd, env)
        best = {k: float("inf") for k in cold}
        tiled = Path(tmp) / f"01_01_x{bench_bvh.TILED_FRAMES}.bvh"
        bench_bvh._tile(SOURCE, bench_bvh.TILED_FRAMES, tiled)
        large: dict[str, dict] = {}
        reach_best: dict[str, float] = {}
        for _ in range(max(1, args.rounds)):
            for _ in range(args.repeat):
                for k, cmd in cold.items():
                    best[k] = min(best[k], _wall(cmd, env))
            for kind in ("ours-load", "pybvh-load", "ours-fk", "pybvh-fk"):
                r = bench_bvh._run(kind, tiled, args.repeat)
                old = large.setdefault(kind, r)
                old["seconds"] = min(old["seconds"], r["seconds"])
                old["maxrss_mib"] = max(old["maxrss_mib"], r["maxrss_mib"])
            cmd = [sys.executable, __file__, "--reach-child", str(REACH_FRAMES), str(args.repeat), "100"]
            res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, check=False)
            if res.returncode:
                raise SystemExit(f"reach measurement failed:\n{res.stderr[-2000:]}")
            for k, v in json.loads(res.stdout.strip().splitlines()[-1]).items():
                if v is not None:
                    reach_best[k] = min(reach_best.get(k, float("inf")), v)

    rows: list[tuple[str, str, str, str, str, bool]] = []

    def row(measure: str, ours: str, anchor: str, ratio: str, goal: str, ok: bool) -> None:
        rows.append((measure, ours, anchor, ratio, goal, ok))

    imp = best["import motionsphere"]
    row("import motionsphere", s(imp), f"numpy+pybvh {s(best['import numpy, pybvh'])}",
        f"{imp / best['import numpy, pybvh']:.2f}", "<= 0.15 s", imp <= 0.15)  # fmt: skip
    row("", "", f"numpy alone {s(best['import numpy'])}", f"{imp / best['import numpy']:.2f}", "", True)
    imp_load = best["import motionsphere, load"]
    row("  same, + ms.load", s(imp_load), f"numpy+pybvh {s(best['import numpy, pybvh'])}",
        f"{imp_load / best['import numpy, pybvh']:.2f}", "", True)  # fmt: skip
    ours, theirs = best["ours cold load+FK"], best["pybvh cold load+FK"]
    row("cold: import+load+FK 01_01", s(ours), f"pybvh {s(theirs)}", f"{ours / theirs:.2f}", "<= 1.0 x",
        ours <= theirs)  # fmt: skip
    info = best["motionsphere info"]
    row("motionsphere info 01_01", s(info), f"pybvh cold {s(theirs)}", f"{info / theirs:.2f}", "<= 0.5 s",
        info <= 0.5)  # fmt: skip
    lo, lp = large["ours-load"]["seconds"], large["pybvh-load"]["seconds"]
    row("50k frames: load", s(lo), f"pybvh {s(lp)}", f"{lo / lp:.2f}", "<= 0.5 x", lo <= 0.5 * lp)
    fo, fp = large["ours-fk"]["seconds"], large["pybvh-fk"]["seconds"]
    row("50k frames: FK", s(fo), f"pybvh {s(fp)}", f"{fo / fp:.3f}", "<= 0.1 x", fo <= 0.1 * fp)
    peak = max(large["ours-load"]["maxrss_mib"], large["ours-fk"]["maxrss_mib"])
    row("50k frames: peak RSS", f"{peak:.0f} MiB", f"pybvh {large['pybvh-fk']['maxrss_mib']:.0f} MiB", "",
        "<= 250 MiB", peak <= 250)  # fmt: skip
    rr, rk = reach_best["reach"], reach_best["kernel"]
    row(f"reach, {REACH_FRAMES // 1000}k frames (per frame)", ns(rr), f"kernel {ns(rk)}", f"{rr / rk:.1f}",
        "<= 500 ns", rr <= 500e-9)  # fmt: skip
    if "ikpy" in reach_best:
        ikpy = reach_best["ikpy"]
        row("", "", f"ikpy {ikpy * 1e3:.2f} ms/solve", f"1/{ikpy / rr:,.0f}", "", True)
    rn = reach_best["reach_no_limits"]
    row("  same, limits=None", ns(rn), f"kernel {ns(rk)}", f"{rn / rk:.1f}", "", True)
    row("  page faults of a reach", f"{reach_best['reach_page_faults']:.0f}", "", "", "", True)

    print(f"python {sys.version.split()[0]}; best of {args.repeat} x {args.rounds} interleaved rounds\n")
    widths = [max(len(r[i]) for r in rows + [("measure", "ours", "anchor", "ratio", "goal", True)])
              for i in range(5)]  # fmt: skip
    head = ("measure", "ours", "anchor", "ratio", "goal")
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)))
    print("-" * (sum(widths) + 12))
    for r in rows:
        mark = "" if not r[4] else ("ok" if r[5] else "MISSED")
        print("  ".join(c.ljust(w) for c, w in zip(r[:5], widths, strict=True)) + "  " + mark)
    goals = [r for r in rows if r[4]]
    print(f"\n{sum(r[5] for r in goals)}/{len(goals)} goals met; {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()

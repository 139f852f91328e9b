"""BVH reading and forward kinematics: motionsphere against pybvh 0.9.0 and plain ``np.loadtxt``.

Run from the project root::

    .venv/bin/python benchmarks/bench_bvh.py [--repeat N] [--rounds R]

Files: CMU ``01_01.bvh`` (2,752 frames, 31 joints; from ../shared/data) and the same motion tiled to
50,000 frames (written to a temporary folder). Every measurement runs in a fresh Python process, which
reports the best of N wall-clock times and its peak resident memory (``ru_maxrss``, so the interpreter
and its imports are included; "imports alone" is a process that only imports numpy, scipy and
motionsphere). The measurements are made R times, interleaved, and the best time of all is reported, so
that a burst of load from other processes on the machine does not decide a ratio. The tracemalloc peak
of one motionsphere load (the memory the reader itself allocates) is measured in a process of its own,
since tracing slows the code down.

What is measured:

* load: ``motionsphere.io.bvh.load_bvh(path)`` (text → quaternion ``Motion`` in metres, Z up) and
  ``pybvh.read_bvh_file(path)`` (text → Euler angles); ``np.loadtxt`` of the MOTION block alone
  (numbers only, no hierarchy) as a yardstick.
* FK: world positions of every joint and end site, all frames: motionsphere ``global_positions`` and
  ``end_site_positions`` of a fresh ``Motion`` (nothing cached) and pybvh
  ``frames_to_node_positions`` (its ``node_positions`` without the cache).

Targets: load <= 0.5 x pybvh, FK <= 0.1 x pybvh, peak memory <= 250 MiB for the 50,000-frame file.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import best_of

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT.parent / "shared" / "data" / "bvh-cmu" / "01_01.bvh"
TILED_FRAMES = 50_000
MIB = 1024.0  # ru_maxrss is in KiB on Linux


# --- the measurements, each run in its own process ------------------------------------------------------


def _measure(kind: str, path: str, repeat: int) -> dict:
    import resource
    import warnings

    warnings.simplefilter("ignore")  # pybvh warns about up-axis guesses
    import numpy as np

    import motionsphere as ms
    from motionsphere.io.bvh import load_bvh

    out: dict = {}
    if kind == "baseline":  # the interpreter with numpy, scipy and motionsphere imported
        out["seconds"] = 0.0
    elif kind == "ours-load":
        out["seconds"] = best_of(lambda: load_bvh(path), repeat, warmups=0)
    elif kind == "ours-fk":
        m = load_bvh(path)

        def fk() -> tuple:
            fresh = ms.Motion(m.skeleton, m.fps, m.root_positions, m.local_rotations, m.joint_translations)
            return fresh.global_positions, fresh.end_site_positions

        out["seconds"] = best_of(fk, repeat, warmups=0)
    elif kind == "ours-tracemalloc":
        import tracemalloc

        tracemalloc.start()
        m = load_bvh(path)
        out["traced_peak_mib"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        out["seconds"] = 0.0
        del m
    elif kind == "pybvh-load":
        import pybvh

        out["seconds"] = best_of(lambda: pybvh.read_bvh_file(path), repeat, warmups=0)
    elif kind == "pybvh-fk":
        import pybvh

        b = pybvh.read_bvh_file(path)

        def fk_pybvh() -> object:
            return pybvh.frames_to_node_positions(b, b.root_pos, b.joint_angles)

        out["seconds"] = best_of(fk_pybvh, repeat, warmups=0)
    elif kind == "loadtxt":
        with open(path, "rb") as f:
            head = f.read(1 << 16)
        skip = head[: head.index(b"Frame Time")].count(b"\n") + 1
        out["seconds"] = best_of(lambda: np.loadtxt(path, skiprows=skip), repeat, warmups=0)
    else:
        raise SystemExit(f"unknown measurement {kind!r}")
    out["maxrss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / MIB
    return out


def _run(kind: str, path: Path, repeat: int) -> dict:
    cmd = [sys.executable, __file__, "--measure", kind, str(path), str(repeat)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=ROOT)
    if res.returncode:
        raise SystemExit(f"{kind} on {path.name} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


# --- the table ---------------------------------------------------------------------------------------------


def _tile(source: Path, frames: int, target: Path) -> None:
    raw = source.read_bytes()
    head_end = raw.index(b"\n", raw.index(b"Frame Time")) + 1
    head = raw[:head_end]
    rows = raw[head_end:].rstrip(b"\n").split(b"\n")
    start = head.index(b"Frames:")
    head = head[:start] + f"Frames: {frames}".encode() + head[head.index(b"\n", start) :]
    reps, rest = divmod(frames, len(rows))
    with open(target, "wb") as f:
        f.write(head)
        block = b"\n".join(rows) + b"\n"
        for _ in range(reps):
            f.write(block)
        f.write(b"\n".join(rows[:rest]) + (b"\n" if rest else b""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--repeat", type=int, default=0, help="timing repetitions per process (default 30 small, 5 large)"
    )
    parser.add_argument("--rounds", type=int, default=2, help="fresh processes per measurement (default 2)")
    parser.add_argument("--measure", nargs=3, metavar=("KIND", "PATH", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        kind, path, n = args.measure
        print(json.dumps(_measure(kind, path, int(n))))
        return
    if not SOURCE.is_file():
        raise SystemExit(f"benchmark data not found: {SOURCE} (the shared data folder ../shared/data)")

    import numpy as np  # noqa: F401 - fail early if the venv is wrong
    import pybvh

    print(f"pybvh {pybvh.__version__}, python {sys.version.split()[0]}")
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tiled = Path(tmp) / f"01_01_x{TILED_FRAMES}.bvh"
        _tile(SOURCE, TILED_FRAMES, tiled)
        files = [(SOURCE, args.repeat or 30), (tiled, args.repeat or 5)]
        rows = []
        kinds = ("baseline", "ours-load", "pybvh-load", "loadtxt", "ours-fk", "pybvh-fk")
        for path, n in files:
            size = path.stat().st_size / 2**20
            r: dict[str, dict] = {}
            for _ in range(max(1, args.rounds)):
                for k in kinds:
                    new = _run(k, path, n)
                    old = r.setdefault(k, new)
                    old["seconds"] = min(old["seconds"], new["seconds"])
                    old["maxrss_mib"] = max(old["maxrss_mib"], new["maxrss_mib"])
            r["trace"] = _run("ours-tracemalloc", path, 1)
            rows.append((path, size, n, r))

    print(f"\n(times: best of N runs in each of {args.rounds} fresh processes; memory: peak RSS [MiB])\n")
    hdr = f"{'file':<22}{'N':>3}  {'measure':<9}" + "".join(f"{h:>10}" for h in ("ours", "pybvh", "loadtxt"))
    hdr += f"{'ours/pybvh':>11}  target"
    print(hdr)
    print("-" * len(hdr))
    verdicts = []

    def line(label: str, n: str, what: str, cells: str, tail: str = "") -> None:
        print(f"{label:<22}{n:>3}  {what:<9}{cells}{tail}")

    def ms_(x: float) -> str:
        return f"{x * 1e3:>8.1f}ms"

    for path, size, n, r in rows:
        lo, lp, lt = r["ours-load"]["seconds"], r["pybvh-load"]["seconds"], r["loadtxt"]["seconds"]
        fo, fp = r["ours-fk"]["seconds"], r["pybvh-fk"]["seconds"]
        ok_load, ok_fk = lo <= 0.5 * lp, fo <= 0.1 * fp
        verdicts += [ok_load, ok_fk]
        label = f"{path.name[:12]} {size:.1f}MiB"
        line(label, str(n), "load", ms_(lo) + ms_(lp) + ms_(lt), f"{lo / lp:>11.2f}  <= 0.50 {_ok(ok_load)}")
        line("", "", "FK", ms_(fo) + ms_(fp) + " " * 10, f"{fo / fp:>11.2f}  <= 0.10 {_ok(ok_fk)}")
        mem = {k: r[k]["maxrss_mib"] for k in r if "maxrss_mib" in r[k]}
        cells = f"{mem['ours-load']:>10.0f}{mem['pybvh-load']:>10.0f}{mem['loadtxt']:>10.0f}"
        line("", "", "RSS load", cells, f"   (imports alone: {mem['baseline']:.0f})")
        line("", "", "RSS +FK", f"{mem['ours-fk']:>10.0f}{mem['pybvh-fk']:>10.0f}")
        line("", "", "traced", f"{r['trace']['traced_peak_mib']:>10.0f}", "   (tracemalloc peak of one load)")
        if path.name != SOURCE.name:
            peak = max(mem["ours-load"], mem["ours-fk"])
            ok_mem = peak <= 250
            verdicts.append(ok_mem)
            line("", "", "peak RSS", f"{peak:>10.0f}", f"   ours, load + FK <= 250 MiB {_ok(ok_mem)}")
    print(f"\n{sum(verdicts)}/{len(verdicts)} targets met; {time.perf_counter() - t_start:.0f} s")


def _ok(ok: bool) -> str:
    return "ok" if ok else "MISSED"


if __name__ == "__main__":
    main()

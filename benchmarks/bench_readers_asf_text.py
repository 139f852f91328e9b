"""ASF/AMC and position + quaternion text: speed against baselines measured in the same run.

Run from the project root::

    .venv/bin/python benchmarks/bench_readers_asf_text.py [--repeat N] [--frames N]

What is measured (best of N wall-clock times, one process):

* ASF/AMC: ``load_asfamc("01_01.amc")`` (CMU trial 01_01: 2,751 frames, 31 bones; ASF parse,
  AMC parse, Euler → quaternion, ``L = C·M·C⁻¹``) against ``load_bvh("01_01.bvh")``, the same trial
  as BVH (2,752 frames), and the ratio.
* Text: ``save`` + ``load`` of a 10,000-frame humanoid motion (the CMU trial mapped onto the
  humanoid and repeated) as CSV, global space (positions from FK, local rotations rebuilt on
  reading), against ``np.savetxt(fmt="%.17g")`` + ``np.loadtxt`` of the same numbers (the table
  of frame, time and 7 values per segment; ``%.17g`` because it round-trips exactly, as the
  writer's ``repr`` does), and the ratio.
"""

from __future__ import annotations

import argparse
import gc
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
sys.path.insert(0, str(ROOT / "src"))

import motionsphere as ms  # noqa: E402
from motionsphere.io.asfamc import load_asfamc  # noqa: E402
from motionsphere.io.bvh import load_bvh  # noqa: E402
from motionsphere.io.text import dumps_text, load_text  # noqa: E402


def best(fn, repeat: int) -> float:
    out = float("inf")
    for _ in range(repeat):
        gc.collect()
        t = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t)
    return out


def humanoid_motion(frames: int) -> ms.Motion:
    h = ms.to_humanoid(load_bvh(DATA / "bvh-cmu" / "01_01.bvh"))
    idx = np.arange(frames) % h.num_frames
    return ms.Motion(h.skeleton, h.fps, h.root_positions[idx], h.local_rotations[idx], metadata=h.metadata)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--frames", type=int, default=10_000)
    args = ap.parse_args()
    amc, asf, bvh = (
        DATA / "asfamc-cmu" / "01_01.amc",
        DATA / "asfamc-cmu" / "01.asf",
        DATA / "bvh-cmu" / "01_01.bvh",
    )
    for p in (amc, asf, bvh):
        if not p.exists():
            sys.exit(f"missing shared data: {p}")

    t_amc = best(lambda: load_asfamc(amc, fps=120), args.repeat)
    t_bvh = best(lambda: load_bvh(bvh), args.repeat)
    m = load_asfamc(amc, fps=120)
    print(f"ASF/AMC load, 01_01 ({m.num_frames} frames, {m.num_joints} joints)")
    print(f"  motionsphere load_asfamc   {t_amc * 1e3:8.1f} ms")
    print(f"  motionsphere load_bvh      {t_bvh * 1e3:8.1f} ms   (same trial as BVH)")
    print(f"  ratio AMC / BVH            {t_amc / t_bvh:8.2f}")

    h = humanoid_motion(args.frames)
    g_pos, g_rot = h.global_positions, h.global_rotations
    table = np.concatenate(
        (
            np.arange(h.num_frames)[:, None],
            h.times[:, None],
            np.concatenate((g_pos, g_rot), axis=2).reshape(h.num_frames, -1),
        ),
        axis=1,
    )
    with tempfile.TemporaryDirectory() as tmp:
        ours, base = Path(tmp) / "m.csv", Path(tmp) / "base.csv"

        def text_round_trip() -> None:
            fresh = ms.Motion(h.skeleton, h.fps, h.root_positions, h.local_rotations, metadata=h.metadata)
            ours.write_text(dumps_text(fresh))  # FK included: the writer needs global poses
            load_text(ours)

        def numpy_round_trip() -> None:
            np.savetxt(base, table, fmt="%.17g", delimiter=",")
            np.loadtxt(base, delimiter=",")

        t_text = best(text_round_trip, args.repeat)
        t_np = best(numpy_round_trip, args.repeat)
        size_ours, size_base = ours.stat().st_size, base.stat().st_size
        back = load_text(ours)
    err = np.abs(back.local_rotations - h.local_rotations).max()
    print(f"\nText write + read, {h.num_frames} frames x {h.num_joints} segments ({table.shape[1]} columns)")
    print(f"  motionsphere text (CSV)    {t_text * 1e3:8.1f} ms   {size_ours / 2**20:6.1f} MiB")
    print(f"  np.savetxt + np.loadtxt    {t_np * 1e3:8.1f} ms   {size_base / 2**20:6.1f} MiB")
    print(f"  ratio text / numpy         {t_text / t_np:8.2f}")
    print(f"  round trip: max |Δq| = {err:.1e}")


if __name__ == "__main__":
    main()

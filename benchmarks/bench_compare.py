"""Benchmark comparing two 10,000-frame motions, with and without DTW, against baselines timed in the same
run.

Run: ``.venv/bin/python benchmarks/bench_compare.py [--frames 10000] [--band 0.1] [--repeat 3]``

The motions are the two CMU takes ``131_01`` and ``131_02`` (``../shared/data/bvh-cmu``), mapped onto
the humanoid (15 segments with the head) and tiled to ``--frames`` frames each (120 Hz). Cases:

* ``compare(a, b)`` (no alignment), ``align="resample"``, ``align="dtw"`` at the band asked for and
  at band 1 on a subsample, with and without ``spatial="best"``; all on fresh Motions, so the
  forward kinematics of both motions is included;
* the DTW alone (features given), and the feature extraction alone.

Baselines:

* forward kinematics of the two motions (what any comparison must pay);
* **dtaidistance** (C, ``dtw_ndim.distance`` with ``window`` = the same Sakoe–Chiba band on these
  equal-length motions; cost only, no path — its path needs the full N×M matrix), whose cost must
  equal ours: it is printed as a cross-check;
* the textbook DTW, a Python double loop over a full N×M matrix, on a subsample, extrapolated per
  cell to the full problem.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from timing import best_of

import motionsphere as ms
from motionsphere.evaluate.align import dtw, features

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "bvh-cmu"


def tiled(m: ms.Motion, frames: int) -> ms.Motion:
    """The motion repeated (forwards, backwards, ... so that it never jumps) to ``frames`` frames."""
    idx = np.concatenate([np.arange(m.num_frames), np.arange(m.num_frames)[::-1]])
    idx = np.tile(idx, -(-frames // idx.size))[:frames]
    return m.replace(local_rotations=np.asarray(m.local_rotations)[idx], root_positions=m.root_positions[idx])


def naive_dtw(a: np.ndarray, b: np.ndarray) -> float:
    """The textbook full-matrix DTW, one Python step per cell (squared Euclidean cell cost)."""
    n, m = len(a), len(b)
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0.0
    al, bl = a.tolist(), b.tolist()
    for i in range(1, n + 1):
        ai = al[i - 1]
        for j in range(1, m + 1):
            c = sum((x - y) ** 2 for x, y in zip(ai, bl[j - 1], strict=True))
            d[i, j] = c + min(d[i - 1, j], d[i, j - 1], d[i - 1, j - 1])
    return float(d[n, m])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--band", type=float, default=0.1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--naive-frames", type=int, default=300)
    args = ap.parse_args(argv)
    files = [SHARED / "131_01.bvh", SHARED / "131_02.bvh"]
    if not all(f.exists() for f in files):
        print(f"data not found: {files} (see ../shared/data/PROVENANCE.md)", file=sys.stderr)
        return 2
    a0 = ms.to_humanoid(ms.load(files[0]))
    model = ms.humanoid(height=a0.metadata["humanoid"]["height"], head=True)
    b0 = ms.to_humanoid(ms.load(files[1]), model=model)
    a, b = tiled(a0, args.frames), tiled(b0, args.frames)
    n, s = a.num_frames, a.num_joints
    w = math.ceil(args.band * n)
    fa, fb = features(a, np.arange(s)), features(b, np.arange(s))
    cells = n * (2 * w + 1)

    t_fk = best_of(lambda: (a.replace().global_positions, b.replace().global_positions), args.repeat)
    cases: list[tuple[str, float]] = []

    def case(label: str, fn: Callable[[], object]) -> float:
        t = best_of(fn, args.repeat)
        cases.append((label, t))
        return t

    case("compare, no alignment", lambda: ms.compare(a.replace(), b.replace()))
    case("compare, resample", lambda: ms.compare(a.replace(), b.replace(), align="resample"))
    case(
        "compare, resample + spatial best",
        lambda: ms.compare(a.replace(), b.replace(), align="resample", spatial="best"),
    )
    t_dtw_compare = case(
        f"compare, dtw band {args.band:g}",
        lambda: ms.compare(a.replace(), b.replace(), align="dtw", band=args.band),
    )
    case(
        f"compare, dtw band {args.band:g} + spatial best",
        lambda: ms.compare(a.replace(), b.replace(), align="dtw", band=args.band, spatial="best"),
    )
    case(
        "  DTW features of both motions (FK cached)",
        lambda: (features(a, np.arange(s)), features(b, np.arange(s))),
    )
    t_dtw = case(f"  DTW alone, band {args.band:g} (path + cost)", lambda: dtw(fa, fb, band=args.band))
    ours = dtw(fa, fb, band=args.band)

    from dtaidistance import dtw_ndim

    t_dtai = best_of(lambda: dtw_ndim.distance(fa, fb, window=w + 1, use_c=True), args.repeat)
    dtai_cost = dtw_ndim.distance(fa, fb, window=w + 1, use_c=True) ** 2  # it returns sqrt(sum)

    k = args.naive_frames
    t_naive = best_of(lambda: naive_dtw(fa[:k], fb[:k]), 1)
    per_cell_naive = t_naive / (k * k)
    sub = min(n, 2000)
    t_full_ours = best_of(lambda: dtw(fa[:sub], fb[:sub], band=1.0), 1)
    t_full_dtai = best_of(lambda: dtw_ndim.distance(fa[:sub], fb[:sub], use_c=True), 1)

    print(
        f"motions: 131_01 and 131_02 on the humanoid, tiled to {n} frames × {s} segments; DTW features "
        f"{fa.shape[1]} per frame; band ±{ours.band_frames} frames ({cells:,} cells)"
    )
    print(f"{'case':<50} {'ms':>9} {'× FK':>7}")
    print(f"{'baseline: FK of both motions (fresh Motions)':<50} {1e3 * t_fk:>9.1f} {1.0:>7.2f}")
    for label, t in cases:
        print(f"{label:<50} {1e3 * t:>9.1f} {t / t_fk:>7.2f}")
    print(
        f"{f'baseline: dtaidistance C, window ±{w}, cost only':<50} {1e3 * t_dtai:>9.1f} "
        f"{t_dtai / t_fk:>7.2f}"
    )
    print(
        f"DTW cost: ours {ours.cost:.6f}, dtaidistance {dtai_cost:.6f} (relative difference "
        f"{abs(ours.cost - dtai_cost) / dtai_cost:.1e}); ours / dtaidistance time {t_dtw / t_dtai:.2f}"
    )
    print(
        f"unbanded, {sub} × {sub} frames: ours {1e3 * t_full_ours:.0f} ms (path + cost), dtaidistance "
        f"{1e3 * t_full_dtai:.0f} ms (cost only)"
    )
    print(
        f"textbook Python DTW: {1e6 * per_cell_naive:.2f} µs per cell ({k} × {k} frames in {t_naive:.2f} s); "
        f"the same band would take {per_cell_naive * cells:.0f} s ({per_cell_naive * cells / t_dtw:.0f}× "
        f"ours), the full {n} × {n} matrix {per_cell_naive * n * n / 60:.0f} min"
    )
    print(
        f"compare with DTW: {t_dtw_compare:.2f} s for two {n}-frame motions "
        f"({1e9 * t_dtw / cells:.1f} ns per band cell in the DTW)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

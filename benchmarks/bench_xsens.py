"""Xsens readers: MT Manager text exports and MVNX, against plain numpy / ElementTree in the same run.

Run from the project root::

    .venv/bin/python benchmarks/bench_xsens.py [--repeat N] [--frames F]

What is measured (best of N wall-clock times, one process; ratios are ours / baseline):

* MT, largest file of ../shared/data/xsens-mt/: ``load_mt(path)`` (text → checked quaternion Motion,
  gaps filled) against ``np.loadtxt`` and ``np.genfromtxt`` of the same numeric columns
  (PacketCounter and the nine ``Mat[i][j]``, chosen by position, nothing checked or converted).
* MT, all 8 files: ``load_mt_export(folder)`` (8 files parsed, aligned on PacketCounter, one Motion)
  against ``np.loadtxt`` of the same columns of the 8 files.
* MVNX: a generated file of F frames (default 10,000) x 23 segments with the children a real frame
  has (orientation, position, velocity, ... jointAngle, centerOfMass), written to a temporary
  folder: ``load_mvnx(path)`` against ``xml.etree.ElementTree.parse(path)`` (the XML tree only, no
  numbers) and against ElementTree + ``np.array(text.split(), float)`` of every frame's orientation
  and position (the "naive reader"). The tracemalloc peak of each is printed too.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from timing import best_of

from motionsphere.io.mvnx import MVN_PARENTS, MVN_SEGMENTS, load_mvnx
from motionsphere.io.xsens_mt import load_mt, load_mt_export
from motionsphere.rotations import quat_apply, quat_from_axis_angle, quat_multiply

ROOT = Path(__file__).resolve().parents[1]
MT_DIR = ROOT.parent / "shared" / "data" / "xsens-mt"
#: Frame children of a real MVNX file besides orientation and position, with their value counts.
EXTRA = {
    "velocity": 69,
    "acceleration": 69,
    "angularVelocity": 69,
    "angularAcceleration": 69,
    "footContacts": 4,
    "sensorFreeAcceleration": 51,
    "sensorMagneticField": 51,
    "sensorOrientation": 68,
    "jointAngle": 66,
    "jointAngleXZY": 66,
    "jointAngleErgo": 36,
    "centerOfMass": 9,
}


def peak_mib(fn) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def mt_columns(path: Path) -> list[int]:
    header = next(ln for ln in path.read_text().splitlines() if not ln.startswith("//")).split("\t")
    return [header.index("PacketCounter")] + [
        header.index(f"Mat[{i}][{j}]") for j in (1, 2, 3) for i in (1, 2, 3)
    ]


def bench_mt(repeat: int) -> None:
    files = sorted(MT_DIR.glob("*.txt"))
    if len(files) != 8:
        raise SystemExit(f"expected the 8 MT Manager exports in {MT_DIR}")
    big = max(files, key=lambda f: f.stat().st_size)
    cols = {f: mt_columns(f) for f in files}
    rows = sum(1 for ln in big.read_text().splitlines() if ln and not ln.startswith("//")) - 1
    print(f"MT Manager export, largest file: {big.name} ({big.stat().st_size / 1e3:.0f} kB, {rows} rows)")
    ours = best_of(lambda: load_mt(big), repeat, warmups=0)
    lt = best_of(lambda: np.loadtxt(big, skiprows=6, delimiter="\t", usecols=cols[big]), repeat, warmups=0)
    gt = best_of(
        lambda: np.genfromtxt(big, skip_header=6, delimiter="\t", usecols=cols[big]), repeat, warmups=0
    )
    print(f"  load_mt          {ours * 1e3:8.1f} ms")
    print(f"  np.loadtxt       {lt * 1e3:8.1f} ms   ratio ours/loadtxt    {ours / lt:5.2f}")
    print(f"  np.genfromtxt    {gt * 1e3:8.1f} ms   ratio ours/genfromtxt {ours / gt:5.2f}")
    ours8 = best_of(lambda: load_mt_export(MT_DIR), repeat, warmups=0)
    lt8 = best_of(
        lambda: [np.loadtxt(f, skiprows=6, delimiter="\t", usecols=cols[f]) for f in files], repeat, warmups=0
    )
    m = load_mt_export(MT_DIR)
    print(f"MT Manager exports, all 8 combined ({m.num_frames} common frames, {m.num_joints} sensors)")
    print(f"  load_mt_export   {ours8 * 1e3:8.1f} ms")
    print(f"  8 x np.loadtxt   {lt8 * 1e3:8.1f} ms   ratio ours/loadtxt    {ours8 / lt8:5.2f}")


def write_mvnx(path: Path, frames: int, seed: int = 0) -> None:
    """A 23-segment MVNX file with two calibration frames and ``frames`` normal frames."""
    rng = np.random.default_rng(seed)
    rv = rng.normal(scale=0.3, size=(frames, 23, 3))
    local = quat_from_axis_angle(rv, np.linalg.norm(rv, axis=-1))
    g = np.empty_like(local)
    p = np.empty((frames, 23, 3))
    for i, n in enumerate(MVN_SEGMENTS):
        par = MVN_PARENTS[n]
        if par is None:
            g[:, i], p[:, i] = local[:, i], [0.0, 0.0, 0.95]
        else:
            k = MVN_SEGMENTS.index(par)
            g[:, i] = quat_multiply(g[:, k], local[:, i])
            p[:, i] = p[:, k] + quat_apply(g[:, k], [0.0, 0.05, 0.1])
    pool = {
        k: [" ".join(f"{v:.6f}" for v in rng.normal(size=n)) for _ in range(16)] for k, n in EXTRA.items()
    }
    with open(path, "w") as f:
        f.write('<?xml version="1.0" encoding="UTF-8"?>\n')
        f.write('<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="4">\n')
        f.write('<subject label="bench" frameRate="60" segmentCount="23">\n<segments>\n')
        for i, n in enumerate(MVN_SEGMENTS):
            f.write(
                f'<segment label="{n}" id="{i + 1}"><points><point label="p"><pos_b>0 0 0</pos_b></point>'
                "</points></segment>\n"
            )
        f.write('</segments>\n<frames segmentCount="23">\n')
        ident = " ".join(["1 0 0 0"] * 23)
        for kind in ("identity", "tpose"):
            f.write(
                f'<frame time="0" index="" type="{kind}"><orientation>{ident}</orientation>'
                f"<position>{' '.join(f'{v:.6f}' for v in p[0].ravel())}</position></frame>\n"
            )
        for t in range(frames):
            f.write(f'<frame time="{t * 1000 // 60}" index="{t}" tc="" ms="" type="normal">\n')
            f.write(f"<orientation>{' '.join(f'{v:.6f}' for v in g[t].ravel())}</orientation>\n")
            f.write(f"<position>{' '.join(f'{v:.6f}' for v in p[t].ravel())}</position>\n")
            for k in EXTRA:
                f.write(f"<{k}>{pool[k][t % 16]}</{k}>\n")
            f.write("</frame>\n")
        f.write("</frames>\n</subject>\n</mvnx>\n")


def naive_mvnx(path: Path) -> tuple[np.ndarray, np.ndarray]:
    ns = {"m": "http://www.xsens.com/mvn/mvnx"}
    root = ET.parse(path).getroot()
    normal = [f for f in root.iterfind("m:subject/m:frames/m:frame", ns) if f.get("type") == "normal"]
    q = np.array([np.array(f.find("m:orientation", ns).text.split(), float) for f in normal])
    p = np.array([np.array(f.find("m:position", ns).text.split(), float) for f in normal])
    return q, p


def bench_mvnx(repeat: int, frames: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mvnx"
        t = time.perf_counter()
        write_mvnx(path, frames)
        print(
            f"MVNX, generated {frames} frames x 23 segments ({path.stat().st_size / 1e6:.1f} MB, "
            f"written in {time.perf_counter() - t:.1f} s)"
        )
        m = load_mvnx(path)
        q, _ = naive_mvnx(path)
        assert m.num_frames == frames and np.allclose(m.global_rotations.reshape(frames, -1), q, atol=1e-5)
        ours = best_of(lambda: load_mvnx(path), repeat, warmups=0)
        et = best_of(lambda: ET.parse(path), repeat, warmups=0)
        naive = best_of(lambda: naive_mvnx(path), repeat, warmups=0)
        mem = [
            peak_mib(lambda: load_mvnx(path)),
            peak_mib(lambda: ET.parse(path)),
            peak_mib(lambda: naive_mvnx(path)),
        ]
        print(f"  load_mvnx        {ours:8.2f} s    peak {mem[0]:6.0f} MiB")
        print(
            f"  ET.parse         {et:8.2f} s    peak {mem[1]:6.0f} MiB   ratio ours/ET.parse {ours / et:5.2f}"
        )
        print(
            f"  ET + np (naive)  {naive:8.2f} s    peak {mem[2]:6.0f} MiB   "
            f"ratio ours/naive    {ours / naive:5.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--frames", type=int, default=10_000)
    args = ap.parse_args()
    bench_mt(args.repeat)
    bench_mvnx(args.repeat, args.frames)


if __name__ == "__main__":
    main()

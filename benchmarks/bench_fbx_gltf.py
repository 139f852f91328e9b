"""Benchmark: glTF and FBX reading, and glTF writing, against baselines measured in the same run.

* glTF read: every clip of ``../shared/data/gltf/RobotExpressive.glb`` (14 clips, 43 joints) with
  :func:`load_gltf_clips` (one parse) and with 14 calls of :func:`load_gltf`, against pygltflib's own
  ``GLTF2().load`` of the file (parse only, no conversion).
* FBX read: ``../shared/data/fbx/animation_with_skeleton.fbx`` with :func:`load_fbx` (the native
  parse in a child process) against the raw ``pufbx.anim_to_array`` call in this process, and
  ``load_fbx(isolate=False)``; the ratio isolated / in-process is the cost of the isolation.
* glTF write: a 10,000-frame humanoid motion with :func:`dumps_gltf`, against writing the same
  motion as BVH text (:func:`dumps_bvh`) and against the bare float32 conversion of its arrays.

Run: ``.venv/bin/python benchmarks/bench_fbx_gltf.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from timing import median_and_best_ms

import motionsphere as ms
from motionsphere.io.bvh import dumps_bvh
from motionsphere.io.fbx import load_fbx
from motionsphere.io.gltf import dumps_gltf, load_gltf, load_gltf_clips

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
GLB = DATA / "gltf" / "RobotExpressive.glb"
FBX = DATA / "fbx" / "animation_with_skeleton.fbx"


def _row(name: str, med: float, best: float, base: float | None = None) -> None:
    ratio = f"  x{med / base:6.2f}" if base else ""
    print(f"  {name:<52s} median {med:9.1f} ms  best {best:9.1f} ms{ratio}")


def _humanoid_motion(frames: int) -> ms.Motion:
    """A smooth 10,000-frame motion on the humanoid: every joint swinging at its own rate."""
    sk = ms.humanoid().skeleton
    t = np.arange(frames)[:, None] / 100.0
    rate = np.linspace(0.5, 2.0, sk.num_joints)[None]
    half = 0.4 * np.sin(rate * t)
    axis = np.stack([np.ones(sk.num_joints), np.linspace(-1, 1, sk.num_joints), np.zeros(sk.num_joints)], 1)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    q = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis], axis=-1)
    root = np.column_stack([np.sin(t[:, 0]), np.cos(t[:, 0]), np.full(frames, 0.95)])
    return ms.Motion(sk, 100.0, root, q)


def main() -> int:
    import pufbx
    import pygltflib

    print(f"glTF read: {GLB.name}")
    base, best = median_and_best_ms(lambda: pygltflib.GLTF2().load(str(GLB)), 5)
    _row("pygltflib GLTF2().load (baseline, parse only)", base, best)
    clips = load_gltf_clips(GLB)
    med, best = median_and_best_ms(lambda: load_gltf_clips(GLB), 5)
    _row(f"load_gltf_clips: all {len(clips)} clips, one parse", med, best, base)
    med, best = median_and_best_ms(lambda: [load_gltf(GLB, clip=name) for name in clips], 2)
    _row(f"load_gltf x {len(clips)} (a parse per clip)", med, best, base * len(clips))
    frames = sum(m.num_frames for m in clips.values())
    print(f"  ({frames} frames in all, {clips['Punch'].num_joints} joints)")

    print(f"FBX read: {FBX.name}")
    base, best = median_and_best_ms(lambda: pufbx.anim_to_array(str(FBX), 0, resample_rate=24.0), 20)
    _row("pufbx.anim_to_array in this process (baseline)", base, best)
    med_in, best = median_and_best_ms(lambda: load_fbx(FBX, isolate=False), 20)
    _row("load_fbx(isolate=False)", med_in, best, base)
    med, best = median_and_best_ms(lambda: load_fbx(FBX), 10)
    _row("load_fbx (native parse in a child process)", med, best, base)
    print(
        f"  isolation overhead: +{med - med_in:.0f} ms per file (x{med / med_in:.1f} of the in-process load)"
    )

    motion = _humanoid_motion(10_000)
    print(f"glTF write: {motion!r}")
    raw, best = median_and_best_ms(lambda: (motion.local_rotations.astype(np.float32).tobytes(),
                               motion.root_positions.astype(np.float32).tobytes()), 10)  # fmt: skip
    _row("float32 copy of the arrays (lower bound)", raw, best)
    bvh, best = median_and_best_ms(lambda: dumps_bvh(motion), 3)
    _row("dumps_bvh (BVH text, baseline)", bvh, best)
    med, best = median_and_best_ms(lambda: dumps_gltf(motion), 5)
    _row("dumps_gltf (.glb)", med, best, bvh)
    print(f"  {len(dumps_gltf(motion)) / 1e6:.2f} MB of .glb")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

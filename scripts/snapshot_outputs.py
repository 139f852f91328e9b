"""Save the outputs of the main operations on the benchmarks' inputs, or compare them with a saved set.

A restructuring must not change a result: run this on the base commit (``save``), then on the
branch (``compare``); every array must be equal bit for bit (NaNs in the same places).

Inputs: the embedded boxing hook at 375 Hz (``bench_edit.py``), the sensed right hook RHS_UM05
(OpenIA unit motions, ``bench_variations.py``'s scenario) and CMU 131_01 mapped onto the humanoid
(``bench_validate.py``). Outputs: every registry operation through an ``EditSession``, the
constrained reach, pin and fixed feet, ``validate`` with its defaults, the shipped scenarios and
the first variations of ``bench_variations.py``'s sweep (files and index, less its wall times).

``limits`` changed meaning in the public IK on this branch (one meaning everywhere: ``None`` is no
limits, where ``ik.reach`` took ``False``), so the IK runs here with its default limits.

Run: ``python scripts/snapshot_outputs.py save out.npz`` then ``python scripts/snapshot_outputs.py
compare out.npz`` (exit status 1 on a difference).
"""

from __future__ import annotations

import csv
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

import motionsphere as ms
from motionsphere.demo import boxing_hook
from motionsphere.edit import EditSession, MotionSources

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
if not DATA.is_dir():
    DATA = Path("/work/shared/data")


def _motion(out: dict[str, np.ndarray], key: str, m: ms.Motion) -> None:
    out[f"{key}.rot"] = np.asarray(m.local_rotations)
    out[f"{key}.root"] = np.asarray(m.root_positions)
    out[f"{key}.pos"] = np.asarray(m.global_positions)


def _safe(out: dict[str, np.ndarray], key: str, fn: Callable[..., object], *args, **kwargs) -> None:
    """``fn(*args, **kwargs)``'s result under ``key``; an error is recorded by its type and message."""
    try:
        value = fn(*args, **kwargs)
    except Exception as e:  # noqa: BLE001 - an error is an output too
        out[f"{key}.error"] = np.array(f"{type(e).__name__}: {e}")
        return
    if isinstance(value, ms.Motion):
        _motion(out, key, value)
    elif isinstance(value, tuple) and value and isinstance(value[0], ms.Motion):
        _motion(out, key, value[0])
        for i, extra in enumerate(value[1:]):
            if isinstance(extra, np.ndarray):
                out[f"{key}.extra{i}"] = extra
    elif isinstance(value, dict):
        for k, v in value.items():
            out[f"{key}.{k}"] = np.asarray(v)
    else:
        out[key] = np.asarray(value)


def _steps(m: ms.Motion) -> list[tuple[str, dict]]:
    n = m.num_frames
    mid = n // 2
    hand = m.global_positions[mid, m.skeleton.index("r_hand")]
    target = (hand + [0.05, -0.03, 0.04]).tolist()
    ball = [{"kind": "sphere", "id": "ball", "center": (hand + [0.12, 0, 0]).tolist(), "radius": 0.05}]
    return [
        ("rotate_joint", {"joint": "r_lower_arm", "dof": "flexion", "angle": 25, "degrees": True,
                          "frames": {"start": 2, "stop": mid}}),
        ("rotate_joint", {"joint": "r_upper_arm", "dof": "flexion", "angle": 30, "degrees": True,
                          "frames": {"start": 0, "stop": mid}, "props": ball}),
        ("set_dofs", {"joint": "chest", "values": {"flexion": 10}, "degrees": True, "frames": [1, 3, mid]}),
        ("move_root", {"delta": [0.1, 0.0, 0.02], "frames": {"start": 1, "stop": n - 1}}),
        ("rotate_joint_layer", {"frame": mid, "joint": "l_upper_arm", "dof": "abduction", "angle": 0.3,
                                "scope": "range", "window": [1, n - 2]}),
        ("set_dofs_layer", {"frame": mid, "joint": "r_lower_leg", "values": {"flexion": 0.4},
                            "scope": "all"}),
        ("reach", {"effector": "r_hand", "targets": target, "frames": {"start": mid - 3, "stop": mid + 3}}),
        ("reach", {"effector": "r_hand", "targets": (hand + [0.3, 0, 0]).tolist(),
                   "frames": [mid], "props": ball}),
        ("reach_layer", {"frame": mid, "effector": "l_hand", "target": target, "window": [1, n - 2]}),
        ("reach_layer", {"frame": mid, "effector": "r_hand", "target": (hand + [0.3, 0, 0]).tolist(),
                         "window": [mid - 10, mid + 10], "props": ball}),
        ("displace", {"frame": mid, "scope": "all",
                      "rotations": ms.rotate_joint(m[mid], "chest", "flexion", 0.2).local_rotations[0]}),
        ("rekey", {"key_frames": [0, mid, n - 1], "intermediate": "fast"}),
        ("trim", {"start": 1, "stop": n - 1}),
        ("remove_frames", {"start": 2, "stop": 5}),
        ("insert_frames", {"at": 3, "chunk": "self", "start": 0, "stop": 4}),
        ("join", {"other": "self", "blend_frames": 4}),
        ("duplicate", {"start": 2, "stop": 6, "times": 2, "pingpong": True}),
        ("resample", {"speed": "slow"}),
        ("mirror", {}),
        ("mirror_limb", {"limb": "r_arm", "shift": 2}),
        ("blend", {"other": "self", "weight": 0.3, "joints": ["r_arm"]}),
        ("reverse", {}),
        ("project_limits", {"falloff_frames": 3}),
        ("fixed_feet", {"step": {"op": "rotate_joint", "params": {"joint": "chest", "dof": "flexion",
                                                                  "angle": 0.3}}}),
        ("fixed_feet", {"step": {"op": "rotate_joint", "params": {"joint": "pelvis", "dof": "pitch",
                                                                  "angle": 0.1}}}),
    ]  # fmt: skip


def outputs() -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    clips = {
        "hook375": boxing_hook(fps=375.0),
        "sensed": ms.to_humanoid(ms.load(DATA / "openia-unit-motions/right-arm/RHS_UM05.txt", fps=60.0)),
        "cmu": ms.to_humanoid(ms.load(DATA / "bvh-cmu" / "131_01.bvh"))[300:420],
    }
    for name, m in clips.items():
        _motion(out, f"{name}.input", m)
        for i, (op, params) in enumerate(_steps(m)):
            _safe(out, f"{name}.{i}.{op}", EditSession(m, sources=MotionSources()).apply, op, **params)
        mid = m.num_frames // 2
        hand = m.global_positions[mid, m.skeleton.index("r_hand")]
        ball = [{"kind": "sphere", "id": "ball", "center": (hand + [0.12, 0, 0]).tolist(), "radius": 0.05}]
        far = hand + [0.3, 0, 0]
        _safe(out, f"{name}.reach_props", ms.reach, m, "r_hand", far, frames=[mid], props=ball)
        _safe(out, f"{name}.reach_left", ms.reach, m, "l_hand", hand, frames=[mid])
        moved = ms.rotate_joint(m, "pelvis", "pitch", 0.1)
        _safe(out, f"{name}.pin", ms.pin, moved, m, ("l_foot",), props=ball)
        _safe(out, f"{name}.fixed_feet", ms.fixed_feet, moved, m)
        rep = ms.validate(m)
        out[f"{name}.validate.text"] = np.array(str(rep))
        for attr in ("ok", "num_violations"):
            if hasattr(rep, attr):
                out[f"{name}.validate.{attr}"] = np.asarray(getattr(rep, attr))
    for path in sorted((ROOT / "examples" / "scenarios").glob("*.yaml")):
        root = DATA / "openia-unit-motions"
        try:
            res = ms.run_scenario(path, data_root=root)
        except Exception as e:  # noqa: BLE001
            out[f"scenario.{path.stem}.error"] = np.array(f"{type(e).__name__}: {e}")
        else:
            _motion(out, f"scenario.{path.stem}", res.motion)
            out[f"scenario.{path.stem}.ok"] = np.asarray(res.ok)
            out[f"scenario.{path.stem}.text"] = np.array(str(res))
    _variations(out)
    return out


def _variations(out: dict[str, np.ndarray]) -> None:
    """The first variations of ``benchmarks/bench_variations.py``'s sweep (its ``sweep_file``)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_variations import sweep_file

    from motionsphere.scenario.variations import generate_variations

    with tempfile.TemporaryDirectory() as tmp:
        sweep = sweep_file(Path(tmp))
        generate_variations(sweep, n=6, out_dir=Path(tmp) / "v", data_root=DATA / "openia-unit-motions",
                            executor="serial")  # fmt: skip
        for f in sorted((Path(tmp) / "v").rglob("*")):
            if f.name == "index.csv":  # less its wall times
                rows = list(csv.reader(f.read_text("utf-8").splitlines()))
                keep = [i for i, c in enumerate(rows[0]) if c != "seconds"]
                out["variations.index"] = np.array([[r[i] for i in keep] for r in rows])
            elif f.is_file() and f.suffix in (".bvh", ".csv", ".txt"):
                out[f"variations.{f.relative_to(Path(tmp) / 'v')}"] = np.frombuffer(f.read_bytes(), np.uint8)


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("save", "compare"):
        print(__doc__)
        return 2
    mode, path = argv
    got = outputs()
    if mode == "save":
        np.savez_compressed(path, **got)
        print(f"saved {len(got)} arrays to {path}")
        return 0
    with np.load(path) as saved:
        want = {k: saved[k] for k in saved.files}
    bad = sorted(set(want) ^ set(got))
    for key in sorted(set(want) & set(got)):
        a, b = want[key], got[key]
        same = a.shape == b.shape and a.dtype == b.dtype
        if not same or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
            bad.append(key)
    for key in bad:
        print(f"DIFFERS: {key}")
        if key in want and key in got and want[key].dtype.kind == "U":
            print(f"  was: {str(want[key])[:300]}\n  now: {str(got[key])[:300]}")
    print(f"{len(want)} saved, {len(got)} now, {len(bad)} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

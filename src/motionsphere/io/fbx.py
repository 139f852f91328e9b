"""FBX skeletal animation (binary and ASCII ``.fbx``): reader, through pufbx (the ufbx C library).

The native parse runs in a child process (the venv's own interpreter, ``python -c``, results back
through a temporary ``.npz``), so that a crash inside the C library becomes a
:class:`~motionsphere.errors.FormatError` naming the file instead of taking the caller down (ufbx
0.0.5's binding was measured to segfault on repeated loads; pufbx 0.1.0 was not, see
``tests/test_fbx.py``). The child imports only numpy and pufbx; the isolation costs about the
start of that interpreter (``benchmarks/bench_fbx_gltf.py`` measures it). ``isolate=False`` runs
the same code in this process.

* **Skeleton**: the bone (LimbNode) nodes; each joint's parent is its nearest bone ancestor, and
  the node tree comes from ufbx's scene (``node.parent``, which ufbx resolves from the Connections
  section), read in the child. Non-bone ancestors (an ``Armature`` null with a scale of 100) stay
  part of every global transform. Leaf bones named ``*_end`` (Blender's leaf bones, Mixamo's
  ``HeadTop_End``) become end sites.
* **Rest pose**: the nodes' own transforms in the file (what Blender, Maya and Mixamo write as the
  bind pose). Rest rotations are baked into the representation exactly as for glTF
  (:func:`motionsphere.io.node_motion.bake_node_motion`): FK gives the file's global joint positions and
  ``M ⊗ B`` its global orientations, ``B = metadata["rest_rotations_wxyz"]``.
* **Animation**: the chosen stack baked by ufbx (``ufbx_bake_anim``: the whole FBX transform chain,
  pivots and pre-rotations, as TRS keys) at ``fps``, then sampled on the frame grid from the
  stack's start to its end (linear, slerp for rotations). Stacks are chosen by name or index;
  by default the first one that has animation curves (Mixamo's empty ``Take 001`` is skipped).
* **Units and axes**: from ``GlobalSettings`` (read here from the file, a few hundred bytes):
  ``UnitScaleFactor`` [cm per unit] and ``UpAxis``/``UpAxisSign``/``CoordAxis``/``CoordAxisSign``;
  the world becomes Z up in metres (a Y-up file is turned by ``Rx(+90°)``, as BVH and glTF).
  The frame rate defaults to the file's ``TimeMode`` (``CustomFrameRate``), else 30 Hz.
"""

from __future__ import annotations

import importlib.util
import inspect
import re
import struct
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._cache import memoized
from ..bounds import check_frames
from ..errors import FormatError, MotionError, MotionValueError
from ..motion import Motion
from ..rotations import quat_wxyz_from_xyzw
from .node_motion import bake_node_motion, dfs, sample_curve, trs_matrices, unique_names, up_to
from .registry import Format, read_bytes

__all__ = ["FORMAT", "clip_names", "fbx_settings", "load_fbx"]

_INSTALL = "pip install motionsphere[fbx]"
_MAGIC = b"Kaydara FBX Binary  \x00"
#: FBX TimeMode -> frames per second (14 = custom: CustomFrameRate).
_TIME_MODES = {1: 120.0, 2: 100.0, 3: 60.0, 4: 50.0, 5: 48.0, 6: 30.0, 7: 30.0, 8: 29.97, 9: 29.97, 10: 25.0,
               11: 24.0, 12: 1000.0, 13: 23.976, 15: 96.0, 16: 72.0, 17: 59.94, 18: 119.88}  # fmt: skip
_SETTINGS = ("UpAxis", "UpAxisSign", "FrontAxis", "FrontAxisSign", "CoordAxis", "CoordAxisSign",
             "UnitScaleFactor", "OriginalUnitScaleFactor", "TimeMode", "CustomFrameRate")  # fmt: skip
_SCALARS = {
    b"Y": ("<h", 2),
    b"C": ("<?", 1),
    b"I": ("<i", 4),
    b"F": ("<f", 4),
    b"D": ("<d", 8),
    b"L": ("<q", 8),
}


# --- GlobalSettings, read from the file without the native library -------------------------------------


def fbx_settings(path: str | Path) -> dict[str, Any]:
    """The ``GlobalSettings`` values of an FBX file that the reader uses, plus ``version``.

    Raises
    ------
    FormatError
        When the file is not FBX (binary or ASCII) or its binary records are corrupt.
    """
    path = Path(path)
    data = read_bytes(path)
    if data.startswith(_MAGIC):
        if len(data) < 27:
            raise FormatError("truncated FBX header", path=path)
        version = int.from_bytes(data[23:27], "little")
        out: dict[str, Any] = {"version": version, "binary": True}
        try:
            out.update(_binary_settings(data, 27, len(data), version >= 7500))
        except (struct.error, IndexError, ValueError, zlib.error):
            raise FormatError("corrupt binary FBX records (truncated or damaged file)", path=path) from None
        return out
    head = data[:65536].decode("utf-8", "replace")
    if not re.search(r"FBXHeaderExtension|^\s*;\s*FBX", head, re.MULTILINE):
        raise FormatError("not an FBX file (no binary FBX header, no ASCII FBX header)", path=path)
    m = re.search(r"FBXVersion:\s*(\d+)", head)
    out = {"version": int(m[1]) if m else None, "binary": False}
    text = data.decode("utf-8", "replace")
    for name in _SETTINGS:
        m = re.search(rf'P:\s*"{name}"\s*,\s*"[^"]*"\s*,\s*"[^"]*"\s*,\s*"[^"]*"\s*,\s*([-+.\deE]+)', text)
        if m:
            out[name] = float(m[1])
    return out


def _records(data: bytes, pos: int, end: int, wide: bool):
    """(name, property start, property count, children start, record end) of each binary record."""
    head, fmt = (25, "<QQQ") if wide else (13, "<III")
    while pos + head <= end:
        rec_end, n_props, props_len = struct.unpack_from(fmt, data, pos)
        if rec_end == 0:
            return
        name_len = data[pos + head - 1]
        start = pos + head + name_len
        if not pos < rec_end <= end or start + props_len > rec_end:
            raise ValueError("record outside its parent")
        yield data[pos + head : start], start, n_props, start + props_len, rec_end
        pos = rec_end


def _properties(data: bytes, pos: int, count: int) -> list[Any]:
    out: list[Any] = []
    for _ in range(count):
        code = data[pos : pos + 1]
        pos += 1
        if code in _SCALARS:
            fmt, size = _SCALARS[code]
            out.append(struct.unpack_from(fmt, data, pos)[0])
            pos += size
        elif code in (b"S", b"R"):
            (size,) = struct.unpack_from("<I", data, pos)
            out.append(data[pos + 4 : pos + 4 + size])
            pos += 4 + size
        elif code in (b"f", b"d", b"l", b"i", b"b"):
            _, _, size = struct.unpack_from("<III", data, pos)
            out.append(None)  # arrays are not needed here
            pos += 12 + size
        else:
            raise ValueError(f"unknown property type {code!r}")
    return out


def _binary_settings(data: bytes, pos: int, end: int, wide: bool) -> dict[str, Any]:
    for name, _, _, kids, rec_end in _records(data, pos, end, wide):
        if name != b"GlobalSettings":
            continue
        for sub, _, _, kids2, end2 in _records(data, kids, rec_end, wide):
            if sub != b"Properties70":
                continue
            out = {}
            for _, p_start, n_props, _, _ in _records(data, kids2, end2, wide):
                props = _properties(data, p_start, n_props)
                key = props[0].decode("utf-8", "replace") if props and isinstance(props[0], bytes) else ""
                if key in _SETTINGS and len(props) > 4 and isinstance(props[4], int | float):
                    out[key] = float(props[4])
            return out
    return {}


def _world(settings: dict[str, Any], up: str, units: Any, warns: list[str]) -> tuple[np.ndarray, float, str]:
    """(4x4 file -> Z-up metres, metres per unit, up axis name)."""
    if units == "auto":
        scale = settings.get("UnitScaleFactor", 1.0) / 100.0
        if not 1e-6 < scale < 1e6:
            warns.append(f"UnitScaleFactor {settings.get('UnitScaleFactor')!r} is not usable; assumed cm")
            scale = 0.01
    elif isinstance(units, int | float) and not isinstance(units, bool) and 0 < units < float("inf"):
        scale = float(units)
    else:
        raise MotionValueError(f"units must be 'auto' or metres per file unit (> 0), got {units!r}")
    if up not in ("auto", "x", "y", "z"):
        raise MotionValueError(f"up must be 'auto', 'x', 'y' or 'z', got {up!r}")
    up_axis = "xyz".index(up) if up != "auto" else int(settings.get("UpAxis", 1))
    up_sign = 1.0 if up != "auto" else float(np.sign(settings.get("UpAxisSign", 1.0)) or 1.0)
    coord = int(settings.get("CoordAxis", 0)) if up == "auto" else (1 if up_axis == 0 else 0)
    coord_sign = float(np.sign(settings.get("CoordAxisSign", 1.0)) or 1.0) if up == "auto" else 1.0
    if up_axis not in (0, 1, 2) or coord not in (0, 1, 2) or coord == up_axis:
        warns.append(f"axes: UpAxis {up_axis} / CoordAxis {coord} are not usable; assumed Y up")
        up_axis, up_sign, coord, coord_sign = 1, 1.0, 0, 1.0
    rot = np.zeros((3, 3))
    rot[0, coord] = coord_sign  # world x <- the file's right axis
    rot[2, up_axis] = up_sign  # world z <- the file's up axis
    rot[1] = np.cross(rot[2], rot[0])
    world = np.eye(4)
    world[:3, :3] = rot * scale
    return world, scale, "-" * (up_sign < 0) + "xyz"[up_axis]


# --- the native part (runs in the child process; imports only numpy and pufbx) -------------------------


def _extract(path: str, clip: Any, fps: float, bake: bool = True) -> dict:
    """Scene nodes, stacks and the chosen stack's baked keys, as plain arrays."""
    import numpy as np
    import pufbx
    from pufbx.animation.bake_anim import bake_anim

    scene = pufbx.load_fbx(path)
    nodes = scene.nodes
    index = {n.element_id: i for i, n in enumerate(nodes)}
    out: dict = {"names": np.array([n.name for n in nodes], dtype=str).reshape(-1)}
    out["parents"] = np.array([-1 if n.parent is None else index.get(n.parent.element_id, -1) for n in nodes])
    out["attrib"] = np.array([getattr(n.attrib_type, "name", str(n.attrib_type)) for n in nodes], dtype=str)
    out["inherit"] = np.array([int(n.inherit_mode) for n in nodes])
    rest = []
    for t in (n.local_transform for n in nodes):
        parts = ((t.translation, "xyz"), (t.rotation, "xyzw"), (t.scale, "xyz"))
        rest.append([getattr(v, c) for v, cs in parts for c in cs])
    out["rest"] = np.array(rest, dtype=np.float64).reshape(-1, 10)
    stacks = list(scene.anim_stacks)
    out["stack_names"] = np.array([s.name for s in stacks], dtype=str).reshape(-1)
    out["stack_range"] = np.array([[s.time_begin, s.time_end] for s in stacks], dtype=np.float64).reshape(
        -1, 2
    )
    out["stack_curves"] = np.array([sum(len(layer.anim_values) for layer in s.layers) for s in stacks], int)
    names = list(out["stack_names"])
    if clip is None:
        chosen = next((i for i, c in enumerate(out["stack_curves"]) if c > 0), -1)
    elif isinstance(clip, int):
        chosen = clip % len(stacks) if -len(stacks) <= clip < len(stacks) else -2
    else:
        chosen = names.index(clip) if clip in names else -2
    out["chosen"] = np.array(chosen)
    if bake and chosen >= 0:
        baked = bake_anim(scene, stacks[chosen].anim, resample_rate=fps)
        ids = []
        keys: dict[str, list] = {"t": [], "r": [], "s": []}
        for bn in baked.modified_nodes:
            ids.append(index.get(nodes[bn.typed_id].element_id, -1))
            for kind, k, cols in (
                ("t", bn.translation_keys, "xyz"),
                ("r", bn.rotation_keys, "xyzw"),
                ("s", bn.scale_keys, "xyz"),
            ):
                keys[kind].append(np.column_stack([k["time"]] + [k["value"][c] for c in cols]))
        out["baked_nodes"] = np.array(ids, dtype=np.int64)
        for kind, parts in keys.items():
            width = 5 if kind == "r" else 4
            out[f"{kind}_keys"] = np.concatenate(parts) if parts else np.zeros((0, width))
            out[f"{kind}_offsets"] = np.cumsum([0] + [len(p) for p in parts])
        del baked
    del nodes, stacks
    return out


def _child_main() -> None:
    """The child process: ``python -c <this source> <json arguments>``."""
    import json
    import sys

    import numpy as np

    a = json.loads(sys.argv[1])
    try:
        result = _extract(a["path"], a["clip"], a["fps"], a["bake"])
    except ImportError as e:
        print(json.dumps({"missing": str(e)}), file=sys.stderr)
        sys.exit(4)
    except Exception as e:  # the native reader's errors, whatever they are
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}), file=sys.stderr)
        sys.exit(3)
    np.savez(a["out"], **result)


@memoized(1)
def _child_code() -> str:
    parts = [inspect.getsource(f) for f in (_extract, _child_main)]
    return "from __future__ import annotations\n" + "\n".join(parts) + "\n_child_main()\n"


def _run(path: Path, clip: Any, fps: float, bake: bool, isolate: bool, timeout: float) -> dict:
    if importlib.util.find_spec("pufbx") is None:
        raise MotionError(f"FBX files need the pufbx package (the ufbx C library): {_INSTALL}")
    if not isolate:
        try:
            return _extract(str(path), clip, fps, bake)
        except Exception as e:
            raise FormatError(
                f"the FBX reader cannot read this file: {type(e).__name__}: {e}", path=path
            ) from None
    import json  # the isolated reader's tools, imported when an FBX file is read
    import signal
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory(prefix="motionsphere-fbx-") as tmp:
        out = Path(tmp) / "scene.npz"
        arg = json.dumps(
            {"path": str(path.resolve()), "clip": clip, "fps": fps, "bake": bake, "out": str(out)}
        )
        try:
            proc = subprocess.run(
                [sys.executable, "-c", _child_code(), arg],
                capture_output=True,
                text=True,
                timeout=timeout,
                cwd=tmp,
                stdin=subprocess.DEVNULL,
            )
        except subprocess.TimeoutExpired:
            raise FormatError(f"the FBX reader did not finish within {timeout:g} s", path=path) from None
        if proc.returncode < 0:
            sig = signal.Signals(-proc.returncode).name if -proc.returncode in signal.valid_signals() else "?"
            raise FormatError(
                f"the native FBX reader (ufbx) crashed on this file ({sig}); this process is unharmed",
                path=path,
            )
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or [""])[-1]
            try:
                info = json.loads(last)
            except ValueError:
                info = {"error": last[-300:] or f"exit code {proc.returncode}"}
            if "missing" in info:
                raise MotionError(f"FBX files need the pufbx package ({info['missing']}): {_INSTALL}")
            raise FormatError(f"the FBX reader cannot read this file: {info.get('error')}", path=path)
        with np.load(out, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}


def _clip_error(path: Path, clip: Any, scene: dict) -> FormatError:
    names = [
        f"{str(n)!r}{' (empty)' if c == 0 else ''}"
        for n, c in zip(scene["stack_names"], scene["stack_curves"], strict=True)
    ]
    if clip is None:
        return FormatError(f"no animation stack with curves; stacks: {', '.join(names) or 'none'}", path=path)
    return FormatError(
        f"no clip {clip!r}; the stacks are: {', '.join(names) or 'none'}", path=path, field="clip"
    )


# --- reading ------------------------------------------------------------------------------------------


def clip_names(path: str | Path, *, isolate: bool = True, timeout: float = 300.0) -> tuple[str, ...]:
    """Names of the animation stacks of an FBX file, in file order (empty ones included)."""
    path = Path(path)
    fbx_settings(path)
    return tuple(str(n) for n in _run(path, None, 30.0, False, isolate, timeout)["stack_names"])


def load_fbx(
    path: str | Path,
    *,
    clip: str | int | None = None,
    fps: float | None = None,
    up: str = "auto",
    units: str | float = "auto",
    isolate: bool = True,
    timeout: float = 300.0,
) -> Motion:
    """Read one animation stack of an FBX file as a Motion (see the module docstring).

    Parameters
    ----------
    path : str or Path
    clip : str or int, optional
        The animation stack by name or index; default the first one with animation curves.
    fps : float, optional
        Sampling rate [Hz]; default the file's frame rate (``TimeMode``), else 30.
    up : {"auto", "x", "y", "z"}
        The file's up axis; ``"auto"`` reads ``GlobalSettings``.
    units : "auto" or float
        Metres per file unit; ``"auto"`` is ``UnitScaleFactor / 100``.
    isolate : bool
        Run the native reader in a child process (default), so that a crash in it is a FormatError.
    timeout : float
        Seconds the child process may take.

    Returns
    -------
    Motion
        Z up, metres; ``metadata`` holds ``clip``, ``clips``, ``units`` [m per unit], ``up``,
        ``fbx_version``, ``rest_rotations_wxyz`` and ``warnings``.

    Raises
    ------
    FormatError
        For a file that is not FBX, is damaged, crashes the native reader, has no bones, or has no
        such clip.
    """
    path = Path(path)
    if isinstance(clip, bool) or not (clip is None or isinstance(clip, str | int)):
        raise MotionValueError(f"clip must be a stack name or index, got {clip!r}")
    settings = fbx_settings(path)
    warns: list[str] = []
    world, scale, up_name = _world(settings, up, units, warns)
    rate = _frame_rate(settings, fps)
    scene = _run(path, clip, rate, True, isolate, timeout)
    chosen = int(scene["chosen"])
    if chosen < 0:
        raise _clip_error(path, clip, scene)
    names = [str(n) for n in scene["names"]]
    parents = scene["parents"].astype(np.int64)
    joints, ends = _skeleton_nodes(scene, names, parents, path)
    if (scene["inherit"][joints] != 0).any():
        warns.append("some joints ignore their parent's scale (FBX inherit mode); read as normal inheritance")
    rest = scene["rest"].copy()
    rest[:, 3:7] = quat_wxyz_from_xyzw(rest[:, 3:7])
    rest[:, 3:7] /= np.linalg.norm(rest[:, 3:7], axis=1, keepdims=True)
    t0, t1 = (float(x) for x in scene["stack_range"][chosen])
    key_times = np.concatenate([scene[f"{k}_keys"][:, 0] for k in "trs"])
    if t1 <= t0 and key_times.size:  # no playback range in the file: the keys' range
        t0, t1 = float(key_times.min()), float(key_times.max())
    n_frames = max(1, round(max(t1 - t0, 0.0) * rate) + 1)
    check_frames(n_frames, len(joints), what=f"the stack ({t1 - t0:.6g} s at {rate:g} Hz)", path=path)
    times = t0 + np.arange(n_frames) / rate
    stack_names = [str(s) for s in scene["stack_names"]]
    meta = {
        "format": "fbx",
        "source": str(path),
        "clip": stack_names[chosen],
        "clips": stack_names,
        "units": scale,
        "up": up_name,
        "fbx_version": settings.get("version"),
        "warnings": warns,
        "start_time": t0,
    }
    names = unique_names(names, joints, warns)
    return bake_node_motion(
        parents,
        names,
        joints,
        trs_matrices(rest),
        _NodeSampler(_node_tracks(scene), rest),
        times,
        rate,
        world,
        end_nodes=ends,
        metadata=meta,
        path=path,
    )


def _frame_rate(settings: dict[str, Any], fps: float | None) -> float:
    """The sampling rate [Hz]: ``fps``, else the file's ``TimeMode`` (or its custom rate), else 30."""
    if fps is None:
        mode = int(settings.get("TimeMode", 0))
        rate = settings.get("CustomFrameRate", 0.0) if mode == 14 else _TIME_MODES.get(mode, 30.0)
        return rate if 0 < rate <= 1e4 else 30.0
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps <= 1e5:
        raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")
    return float(fps)


def _skeleton_nodes(
    scene: dict[str, np.ndarray], names: list[str], parents: NDArray, path: Path
) -> tuple[list[int], list[int]]:
    """(joint nodes depth first, end nodes): the bone nodes, less the leaf bones named ``...end``, which
    are end sites (kept where a joint is above them)."""
    n = len(names)
    bones = scene["attrib"] == "BONE"
    has_children = np.zeros(n, bool)
    has_children[parents[parents >= 0]] = True
    is_end = bones & ~has_children & np.array([nm.lower().endswith("end") for nm in names], bool)
    joints = [k for k in dfs(parents, n) if bones[k] and not is_end[k]]
    if not joints:
        kinds = ", ".join(sorted(set(scene["attrib"].tolist())))
        raise FormatError(
            f"no skeleton: the file has no bone (LimbNode) nodes (its nodes are: {kinds})", path=path
        )
    ends = [k for k in range(n) if is_end[k] and up_to(parents, k, set(joints)) >= 0]
    return joints, ends


#: Per animated node its curves: (slice of the TRS row, key times (K,) [s], values (K, n), is a rotation).
_Tracks = list[tuple[int, list[tuple[slice, NDArray, NDArray, bool]]]]


def _node_tracks(scene: dict[str, np.ndarray]) -> _Tracks:
    """Per animated node its curves of translation (3), rotation (wxyz, 4, normalised) and scale (3),
    those that have keys."""
    tracks = []
    for b, node in enumerate(scene["baked_nodes"]):
        if node < 0:
            continue
        parts = []
        for kind, sl, rot in (
            ("t", slice(0, 3), False),
            ("r", slice(3, 7), True),
            ("s", slice(7, 10), False),
        ):
            off = scene[f"{kind}_offsets"]
            k = scene[f"{kind}_keys"][off[b] : off[b + 1]]
            if len(k):
                vals = quat_wxyz_from_xyzw(k[:, 1:]) if rot else k[:, 1:]
                if rot:
                    vals = vals / np.linalg.norm(vals, axis=1, keepdims=True)
                parts.append((sl, k[:, 0], vals, rot))
        tracks.append((int(node), parts))
    return tracks


@dataclass(frozen=True)
class _NodeSampler:
    """The animated nodes' TRS rows (T, 10) at times (T,) [s]: the rest row where a curve is missing."""

    tracks: _Tracks
    rest: NDArray  # (N, 10) every node's rest TRS row (translation, wxyz, scale)

    def __call__(self, t: np.ndarray) -> dict[int, np.ndarray]:
        out = {}
        for node, parts in self.tracks:
            trs = np.tile(self.rest[node], (len(t), 1))
            for sl, keys, vals, rot in parts:
                trs[:, sl] = sample_curve(keys, vals, "LINEAR", t, rot)
            out[node] = trs
        return out


FORMAT = Format(
    name="fbx",
    extensions=(".fbx",),
    load=load_fbx,
    description="Autodesk FBX skeletal animation (reader, binary and ASCII, via pufbx in a child process)",
)

"""glTF 2.0 skinned animation (``.glb``, ``.gltf``): reader and writer, through pygltflib.

Reading: the joints of the file's skins (all of them by default) are the skeleton; a joint's parent
is its nearest ancestor node that is a joint, and non-joint ancestors (an armature node scaled by
100) stay in every global transform. The rest pose is the nodes' TRS (not the inverse bind
matrices). Leaf nodes under a joint that are neither joints nor meshes (``*_end``) become end
sites. One clip is sampled at ``fps`` with each sampler's interpolation: LINEAR (slerp on the
shortest arc for rotations), STEP, or CUBICSPLINE (Hermite, normalised for rotations), holding the
end values outside the keys. glTF is Y up in metres: the world is turned to Z up by ``C = Rx(+90°)``,
as for BVH.

Rest rotations. motionsphere's are the identity, glTF's are not; :func:`bake_node_motion` moves
them into the values. With ``G_j(t)`` a joint's global rotation in the file and ``B_j`` the same at
rest, the Motion's global rotation is ``M_j(t) = G_j(t) ⊗ B_j⁻¹`` (the rotation from the rest pose),
its local rotation ``M_parent⁻¹ ⊗ M_j``, its offsets the rest positions' differences in the world.
Forward kinematics then gives the file's global joint positions, and its global orientations as
``M_j(t) ⊗ B_j`` with ``B = metadata["rest_rotations_wxyz"]``. Global matrices are composed in full,
so node scales of any kind end up in the positions (offsets, and ``joint_translations`` when they
change); rotations are the matrices' orthonormal part (a non-uniform scale adds a warning, a
mirroring one is refused).

Writing: :func:`dumps_gltf` gives one binary ``.glb``: joints as nodes (rest rotation identity,
translation = offset), end sites as ``<joint>_end`` nodes, one LINEAR animation with a rotation
channel per joint (keys (x, y, z, w) in one hemisphere) and translation channels for the root and
for joints whose translation moves, the exact fps in its ``extras``, and a skinned mesh of one
octahedron per bone so that viewers show it. In Blender: File > Import > glTF 2.0 (.glb/.gltf);
the armature comes with the action (``motionsphere``) and plays on the timeline (frame 0 = time 0).
"""

from __future__ import annotations

import base64
import math
import os
import stat
import warnings
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import unquote

import numpy as np
from numpy.typing import NDArray

from ..bounds import MAX_FRAMES, check_frames
from ..errors import FormatError, MotionError, MotionValueError
from ..motion import Motion
from ..rotations import (
    canonicalize_hemisphere,
    quat_from_matrix,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_wxyz,
)
from .node_motion import ancestors, bake_node_motion, dfs, sample_curve, trs_matrices, unique_names, up_to
from .registry import Format, read_bytes

__all__ = [
    "FORMAT",
    "MAX_BUFFER_BYTES",
    "MAX_FRAMES",
    "bake_node_motion",
    "clip_names",
    "dumps_gltf",
    "load_gltf",
    "load_gltf_clips",
]

#: Rx(+90°): a Y-up file's coordinates in motionsphere's Z-up world.
Y_UP_TO_Z_UP = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
#: Largest buffer read [bytes].
MAX_BUFFER_BYTES = 2**31
_MAX_ZEROS = 2**24  # elements of an accessor without a bufferView (zeros, or sparse values)
_INSTALL = "pip install motionsphere[gltf]"
_TYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_PATHS = {"translation": (slice(0, 3), 3), "rotation": (slice(3, 7), 4), "scale": (slice(7, 10), 3)}
_BROKEN = (TypeError, ValueError, AttributeError, KeyError, IndexError, OverflowError)


def _lib():
    try:
        import pygltflib
    except ImportError:
        raise MotionError(f"glTF files need the pygltflib package: {_INSTALL}") from None
    return pygltflib


# --- reading ------------------------------------------------------------------------------------------


class _File:
    """A parsed glTF with checked access to its arrays; every problem is a FormatError."""

    def __init__(self, path: Path, external: bool = True) -> None:
        self.path, self._buffers, self.external = path, {}, external
        pygltflib = _lib()
        data = read_bytes(path)
        if not data.strip():
            raise FormatError("empty file", path=path)
        if data[:4] == b"glTF" and (size := int.from_bytes(data[8:12], "little")) > len(data):
            raise FormatError(
                f"truncated .glb: its header says {size} bytes, the file has {len(data)}", path=path
            )
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                if data[:4] == b"glTF":
                    self.g = pygltflib.GLTF2.load_from_bytes(data)
                else:
                    self.g = pygltflib.GLTF2.gltf_from_json(data.decode("utf-8"))
        except UnicodeDecodeError:
            raise FormatError("neither a binary glTF (.glb) nor glTF JSON text", path=path) from None
        except Exception as e:  # pygltflib and json raise anything on broken input
            raise FormatError(
                f"not a readable glTF file ({type(e).__name__}: {_clip(e)})", path=path
            ) from None
        if self.g is None or not isinstance(getattr(self.g, "nodes", None), list):
            raise FormatError("not a glTF file: no JSON chunk with a node list", path=path)

    def err(self, reason: str, field: str | None = None) -> FormatError:
        return FormatError(reason, path=self.path, field=field)

    def item(self, kind: str, index: Any, field: str) -> Any:
        items = getattr(self.g, kind, None) or []
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(items):
            raise self.err(f"{kind} index {index!r} does not exist ({len(items)} {kind})", field)
        return items[index]

    def buffer(self, index: int, field: str) -> bytes:
        if index not in self._buffers:
            buf = self.item("buffers", index, field)
            uri, length = buf.uri, buf.byteLength
            if not _count(length) or length > MAX_BUFFER_BYTES:
                raise self.err(
                    f"buffer {index}: byteLength {_clip(length, 30)} is not a size up to "
                    f"{MAX_BUFFER_BYTES:,}",
                    field,
                )
            try:
                if uri is None:
                    data = self.g.binary_blob()
                elif not isinstance(uri, str):
                    raise self.err(f"buffer {index}: uri is not text", field)
                elif uri.startswith("data:"):
                    data = base64.b64decode(uri.split(",", 1)[1])
                else:
                    data = self._external(uri, length, field)
            except (ValueError, IndexError, AttributeError) as e:
                if isinstance(e, FormatError):
                    raise
                raise self.err(f"buffer {index} cannot be decoded ({_clip(e, 60)})", field) from None
            if data is None:
                raise self.err("the binary chunk is missing", field)
            if len(data) < length:
                raise self.err(f"buffer {index} has {len(data)} of its {length} bytes (truncated?)", field)
            self._buffers[index] = data
        return self._buffers[index]

    def _external(self, uri: str, length: int, field: str) -> bytes:
        """The first ``length`` bytes of a buffer file inside the glTF's own folder (see the module
        docstring); errors say why a file is refused, never anything about the file itself."""
        shown = _clip(uri, 60)
        if not self.external:
            raise self.err(
                f"buffer {shown!r} is a separate file, which this glTF may not use (an uploaded .gltf "
                "has no folder of its own: embed its buffers as data: URIs, or upload a .glb)",
                field,
            )
        name = unquote(uri)
        rel = PurePosixPath(name.replace("\\", "/"))
        if ":" in name.split("/")[0]:  # a URI scheme (http:, file:) or a drive letter
            raise self.err(f"buffer {shown!r} is not a local file in the glTF's folder", field)
        if rel.is_absolute() or ".." in rel.parts or "\0" in name:
            raise self.err(f"buffer {shown!r} must be a file name relative to the glTF's folder", field)
        folder = self.path.parent.resolve()
        target = (folder / rel).resolve()
        if not target.is_relative_to(folder):
            raise self.err(f"buffer {shown!r} leads out of the glTF's folder (a symbolic link)", field)
        try:  # non-blocking: opening a FIFO must not wait for a writer
            fd = os.open(target, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):  # /dev/zero, a FIFO, a folder: never read
                os.close(fd)
                raise self.err(f"buffer {shown!r} is not a regular file", field)
            with os.fdopen(fd, "rb") as f:
                if info.st_size < length:
                    raise self.err(
                        f"buffer {shown!r} has {info.st_size} of its {length} bytes (truncated?)", field
                    )
                return f.read(length)
        except OSError as e:
            raise self.err(
                f"buffer {shown!r} cannot be read: {e.strerror or type(e).__name__}", field
            ) from None

    def accessor(self, index: Any, field: str) -> NDArray[np.float64]:
        """An accessor as floats (count, width): bounds checked, normalised, sparse values applied."""
        acc = self.item("accessors", index, field)
        field = f"accessors[{index}]"
        dtype, width, count = _TYPES.get(acc.componentType), _WIDTH.get(acc.type), acc.count
        if dtype is None or width is None or not _count(count):
            raise self.err(f"bad accessor (componentType {acc.componentType}, type {acc.type})", field)
        if acc.bufferView is not None:  # checked against the buffer's bytes before anything is allocated
            out = self._view(acc.bufferView, acc.byteOffset or 0, dtype, width, count, field)
        elif count * width > _MAX_ZEROS:
            raise self.err(f"{count:,} elements with no buffer behind them (at most {_MAX_ZEROS:,})", field)
        else:
            out = np.zeros((count, width))
        if (sp := acc.sparse) is not None:
            ind = _TYPES.get(sp.indices.componentType, np.float32)
            idx = self._view(sp.indices.bufferView, sp.indices.byteOffset or 0, ind, 1, sp.count, field)
            val = self._view(sp.values.bufferView, sp.values.byteOffset or 0, dtype, width, sp.count, field)
            if idx.size and not (0 <= idx.min() and idx.max() < count):
                raise self.err("sparse indices out of range", field)
            out[idx[:, 0].astype(np.int64)] = val
        if acc.normalized and acc.componentType in _NORMALIZE:
            out = np.maximum(out / _NORMALIZE[acc.componentType], -1.0)
        if not np.isfinite(out).all():
            raise self.err("values that are not finite", field)
        return out

    def _view(self, view_index, offset, dtype, width, count, field) -> NDArray[np.float64]:
        view = self.item("bufferViews", view_index, field)
        data = self.buffer(view.buffer, f"bufferViews[{view_index}]")
        item = np.dtype(dtype).itemsize
        stride, start = view.byteStride or width * item, (view.byteOffset or 0) + offset
        need = 0 if count == 0 else (count - 1) * stride + width * item
        if not (
            stride >= width * item
            and start >= offset >= 0
            and offset + need <= view.byteLength
            and start + need <= len(data)
        ):
            raise self.err(f"{count} elements do not fit in bufferView {view_index} or its buffer", field)
        if count == 0:
            return np.zeros((0, width))
        arr = np.ndarray((count, width), dtype=dtype, buffer=data, offset=start, strides=(stride, item))
        return arr.astype(np.float64)


def _count(value: Any) -> bool:
    """Whether a JSON value is a whole number >= 0 (not a bool, not a float)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _clip(e: object, n: int = 120) -> str:
    s = str(e)
    return s if len(s) <= n else s[: n - 3] + "..."


def _clip_names(animations: list) -> list[str]:
    return [
        a.name if isinstance(a.name, str) and a.name else f"animation{i}" for i, a in enumerate(animations)
    ]


def clip_names(path: str | Path) -> tuple[str, ...]:
    """Names of the animation clips of a glTF file (unnamed ones are ``animation<i>``)."""
    return tuple(_clip_names(_File(Path(path)).g.animations or []))


def load_gltf(
    path: str | Path,
    *,
    clip: str | int | None = None,
    fps: float | None = None,
    skin: int | None = None,
    external_buffers: bool = True,
) -> Motion:
    """Read one animation clip of a skinned glTF 2.0 file (``.glb`` or ``.gltf``).

    Parameters
    ----------
    path : str or Path
    clip : str or int, optional
        The animation by name (``"Punch"``) or index; default the first.
    fps : float, optional
        Sampling rate [Hz]; default the writer's (motionsphere's ``extras``), else the key
        spacing when the keys are evenly spaced, else 30.
    skin : int, optional
        Use only this skin's joints; default the joints of all skins.
    external_buffers : bool
        Whether buffers may be separate files (regular files inside the glTF's own folder, symbolic
        links resolved, at least ``byteLength`` long). False: only embedded ``data:`` URIs and the
        ``.glb`` binary chunk (an uploaded ``.gltf``, which has no folder of its own).

    Returns
    -------
    Motion
        Z up, metres; ``metadata`` holds ``clip``, ``clips``, ``rest_rotations_wxyz`` (see the
        module docstring), ``start_time`` [s] and ``warnings``.

    Raises
    ------
    FormatError
        For an unreadable file, one without skins or animations, or an unknown clip.
    """
    return _Reader(Path(path), skin, external_buffers).clip(clip, fps)


def load_gltf_clips(
    path: str | Path, *, fps: float | None = None, skin: int | None = None, external_buffers: bool = True
) -> dict[str, Motion]:
    """Every clip of a glTF file, by name, parsing the file once (see :func:`load_gltf`)."""
    reader = _Reader(Path(path), skin, external_buffers)
    return {name: reader.clip(i, fps) for i, name in enumerate(reader.clip_names)}


class _Reader:
    """The skeleton of a glTF file, ready to sample any of its clips."""

    def __init__(self, path: Path, skin: int | None, external_buffers: bool = True) -> None:
        self.f = f = _File(path, external_buffers)
        try:
            self._skeleton(skin)
        except MotionError:
            raise
        except _BROKEN as e:
            raise f.err(f"malformed glTF ({type(e).__name__}: {_clip(e)})") from None

    def _skeleton(self, skin: int | None) -> None:
        f, nodes = self.f, self.f.g.nodes
        n = len(nodes)
        parents = np.full(n, -1, np.int64)
        for i, node in enumerate(nodes):
            for c in node.children or []:
                if (
                    isinstance(c, bool)
                    or not isinstance(c, int)
                    or not 0 <= c < n
                    or parents[c] >= 0
                    or c == i
                ):
                    raise f.err(f"bad child {c!r} (out of range, or a second parent)", f"nodes[{i}].children")
                parents[c] = i
        skins = f.g.skins or []
        if not skins:
            raise f.err("no skins: a skinned skeleton is needed (this file has no skeleton to animate)")
        if skin is not None and not (isinstance(skin, int) and 0 <= skin < len(skins)):
            raise MotionValueError(f"skin must be an index from 0 to {len(skins) - 1}, got {skin!r}")
        listed = list(
            dict.fromkeys(j for s in (skins if skin is None else [skins[skin]]) for j in s.joints or [])
        )
        for j in listed:
            f.item("nodes", j, "skins.joints")
        if not listed:
            raise f.err("the skins list no joints")
        try:
            ancestors(parents, range(n))
        except ValueError as e:
            raise f.err(str(e)) from None
        joint_set = set(listed)
        pos = {node: k for k, node in enumerate(listed)}
        if not all(pos.get(up_to(parents, j, joint_set), -1) < pos[j] for j in listed):
            listed = [k for k in dfs(parents, n) if k in joint_set]  # skin order is not topological
        self.joints, self.parents = listed, parents
        self.ends = [
            c
            for c in range(n)
            if c not in joint_set
            and parents[c] in joint_set
            and c not in parents
            and nodes[c].mesh is None
            and nodes[c].camera is None
        ]
        self.rest_trs, self.rest_m = np.zeros((n, 10)), np.zeros((n, 4, 4))
        for i, node in enumerate(nodes):
            self.rest_trs[i], self.rest_m[i] = _node_rest(f, node, i)
        self.warns: list[str] = []
        self.names = unique_names([node.name for node in nodes], listed, self.warns)
        self.clip_names = _clip_names(f.g.animations or [])

    def clip(self, clip: str | int | None, fps: float | None) -> Motion:
        f, names_c = self.f, self.clip_names
        if not names_c:
            raise f.err("no animations: the file has a skeleton but no clip to read")
        if clip is None:
            ai = 0
        elif isinstance(clip, int) and not isinstance(clip, bool) and -len(names_c) <= clip < len(names_c):
            ai = clip % len(names_c)
        elif isinstance(clip, str) and clip in names_c:
            ai = names_c.index(clip)
        else:
            raise f.err(f"no clip {clip!r}; the clips are: {', '.join(names_c)}", "clip")
        try:
            return self._bake(ai, fps)
        except MotionError:
            raise
        except _BROKEN as e:
            raise f.err(f"malformed glTF ({type(e).__name__}: {_clip(e)})", f"animations[{ai}]") from None

    def _bake(self, ai: int, fps: float | None) -> Motion:
        f, anim = self.f, self.f.g.animations[ai]
        channels = []
        for ci, ch in enumerate(anim.channels or []):
            if ch.target is None or ch.target.node is None or ch.target.path not in _PATHS:
                continue  # morph weights, extensions
            fld = f"animations[{ai}].channels[{ci}]"
            f.item("nodes", ch.target.node, fld)
            channels.append(
                (ch.target.node, ch.target.path, *_sampler(f, anim, ai, ch.sampler, ch.target.path))
            )
        if not channels:
            raise f.err(f"clip {self.clip_names[ai]!r} animates no node transforms", "clip")
        t0, t1 = min(c[3][0] for c in channels), max(c[3][-1] for c in channels)
        warns = list(self.warns)
        rate = _rate(fps, anim, [c[3] for c in channels], warns)
        n_frames = round((t1 - t0) * rate) + 1
        check_frames(
            n_frames, len(self.joints), what=f"clip {self.clip_names[ai]!r} ({t1 - t0:.6g} s at {rate:g} Hz)",
            path=f.path,
        )  # fmt: skip
        rest_trs = self.rest_trs

        def sample(t: NDArray) -> dict[int, NDArray]:
            out: dict[int, NDArray] = {}
            for node, p, interp, keys, values in channels:
                trs = out.setdefault(node, np.tile(rest_trs[node], (len(t), 1)))
                trs[:, _PATHS[p][0]] = sample_curve(keys, values, interp, t, p == "rotation")
            return out

        meta = {
            "format": "gltf",
            "source": str(f.path),
            "clip": self.clip_names[ai],
            "clips": self.clip_names,
            "up": "y",
            "warnings": warns,
            "start_time": float(t0),
        }
        times = t0 + np.arange(n_frames) / rate
        return bake_node_motion(
            self.parents,
            self.names,
            self.joints,
            self.rest_m,
            sample,
            times,
            rate,
            Y_UP_TO_Z_UP,
            end_nodes=self.ends,
            metadata=meta,
            path=f.path,
        )


def _numbers(f: _File, value: Any, default: list[float], field: str) -> NDArray:
    arr = np.array(default if value is None else value, dtype=np.float64)
    if arr.shape != (len(default),) or not np.isfinite(arr).all():
        raise f.err(f"expected {len(default)} finite numbers, got {_clip(value, 60)}", field)
    return arr


def _node_rest(f: _File, node: Any, i: int) -> tuple[NDArray, NDArray]:
    """Rest ``[t, q wxyz, s]`` and local 4x4 matrix of a node."""
    if node.matrix is not None:
        m = _numbers(f, node.matrix, [0.0] * 16, f"nodes[{i}].matrix").reshape(4, 4).T  # column-major
        s = np.linalg.norm(m[:3, :3], axis=0)
        q = quat_from_matrix(m[:3, :3] / s) if (s > 1e-12).all() else np.array([1.0, 0, 0, 0])
        return np.concatenate([m[:3, 3], q, s]), m
    q = quat_wxyz_from_xyzw(_numbers(f, node.rotation, [0.0, 0, 0, 1], f"nodes[{i}].rotation"))
    if not 1e-6 < (norm := np.linalg.norm(q)):
        raise f.err("rotation is not a unit quaternion", f"nodes[{i}].rotation")
    trs = np.concatenate(
        [
            _numbers(f, node.translation, [0.0, 0, 0], f"nodes[{i}].translation"),
            q / norm,
            _numbers(f, node.scale, [1.0, 1, 1], f"nodes[{i}].scale"),
        ]
    )
    return trs, trs_matrices(trs)


def _sampler(f: _File, anim: Any, ai: int, index: Any, path: str) -> tuple[str, NDArray, NDArray]:
    """(interpolation, key times (K,), values (K or 3K, width), rotations wxyz) of a sampler, checked."""
    samplers = anim.samplers or []
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(samplers):
        raise f.err(f"sampler {index!r} does not exist", f"animations[{ai}].samplers")
    s, fld = samplers[index], f"animations[{ai}].samplers[{index}]"
    interp = s.interpolation or "LINEAR"
    if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
        raise f.err(f"unknown interpolation {interp!r}", fld)
    keys, values = f.accessor(s.input, fld + ".input"), f.accessor(s.output, fld + ".output")
    k = len(keys)
    if keys.shape[1] != 1 or k == 0 or (np.diff(keys[:, 0]) < 0).any():
        raise f.err("key times must be one or more increasing scalars", fld + ".input")
    if values.shape != ((3 * k if interp == "CUBICSPLINE" else k), _PATHS[path][1]):
        raise f.err(f"{path} output has shape {values.shape} for {k} keys ({interp})", fld + ".output")
    if path == "rotation":
        values = quat_wxyz_from_xyzw(values)
        vals = values[1::3] if interp == "CUBICSPLINE" else values
        if ((norm := np.linalg.norm(vals, axis=1, keepdims=True)) < 1e-6).any():
            raise f.err("a rotation key is not a unit quaternion", fld + ".output")
        vals /= norm
    return interp, keys[:, 0], values


def _rate(fps: Any, anim: Any, keys: list[NDArray], warns: list[str]) -> float:
    if fps is not None:
        if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps <= 1e5:
            raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")
        return float(fps)
    extra = anim.extras.get("fps") if isinstance(anim.extras, dict) else None
    if isinstance(extra, int | float) and not isinstance(extra, bool) and 0.001 <= extra <= 1e5:
        return float(extra)
    best = max(keys, key=len)
    if len(best) >= 2 and best[-1] > best[0]:
        dt = (best[-1] - best[0]) / (len(best) - 1)
        ratios = np.concatenate([np.diff(k) for k in keys]) / dt
        ratios, rate = ratios[ratios > 1e-6], 1.0 / dt
        if 1 <= rate <= 1000 and (np.abs(ratios - np.round(ratios)) < 0.01).all() and (ratios > 0.5).all():
            return float(round(rate)) if abs(rate - round(rate)) < 1e-4 * rate else rate
    warns.append("fps: the keys are not evenly spaced; sampled at 30 Hz (pass fps= to choose)")
    return 30.0


# --- writing ------------------------------------------------------------------------------------------


def _y_up(v: NDArray) -> NDArray:
    """Z-up world vectors in glTF's Y-up frame: ``Rx(-90°) v = (x, z, -y)``."""
    return np.stack([v[..., 0], v[..., 2], -v[..., 1]], axis=-1)


def _octahedron(head: NDArray, tail: NDArray, radius: float | None = None) -> NDArray:
    """The 24 vertices (8 flat triangles) of a bone from ``head`` to ``tail`` (a 2 cm diamond if short)."""
    d = tail - head
    if (length := float(np.linalg.norm(d))) < 1e-6:
        d, length, head = np.array([0.0, 0.02, 0.0]), 0.02, head - [0.0, 0.01, 0.0]
    axis = d / length
    u = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 0, 1.0])
    u /= np.linalg.norm(u)
    w, r = np.cross(axis, u), radius or 0.1 * length
    ring = [head + 0.2 * d + r * (math.cos(a) * u + math.sin(a) * w) for a in np.arange(4) * math.pi / 2]
    return np.array(
        [p for k in range(4) for p in (head, ring[(k + 1) % 4], ring[k], tail, ring[k], ring[(k + 1) % 4])]
    )


def dumps_gltf(
    motion: Motion, *, clip_name: str = "motionsphere", bones: bool = True, container: str = "glb"
) -> bytes | str:
    """Render a motion as glTF 2.0: a skinned skeleton and one clip.

    Parameters
    ----------
    motion : Motion
    clip_name : str
        Name of the animation.
    bones : bool
        Add the skinned mesh of one octahedron per bone (what viewers show).
    container : {"glb", "gltf"}
        Binary ``.glb`` (bytes, one buffer), or ``.gltf`` JSON text with the buffer as a data URI.

    Returns
    -------
    bytes or str
        Y up, metres, float32 keys; the exact fps is kept in the animation's ``extras``.
    """
    if not isinstance(motion, Motion):
        raise MotionValueError(f"dumps_gltf takes a Motion, got {type(motion).__name__}")
    if container not in ("glb", "gltf"):
        raise MotionValueError(f"container must be 'glb' or 'gltf', got {container!r}")
    g = _lib()
    sk = motion.skeleton
    n_j, n_f = sk.num_joints, motion.num_frames
    blob, views, accessors = bytearray(), [], []

    def add(arr: NDArray, ctype: int, atype: str, target: int | None = None) -> int:
        arr = np.ascontiguousarray(arr, dtype=_TYPES[ctype])
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=arr.nbytes, target=target))
        blob.extend(arr.tobytes() + b"\0" * (-arr.nbytes % 4))
        flat = arr.reshape(len(arr), -1)
        bounds = {"min": flat.min(axis=0).tolist(), "max": flat.max(axis=0).tolist()} if ctype == 5126 else {}
        accessors.append(
            g.Accessor(bufferView=len(views) - 1, componentType=ctype, count=len(arr), type=atype, **bounds)
        )
        return len(accessors) - 1

    nodes = [g.Node(name=name, translation=_y_up(sk.offsets[j]).tolist()) for j, name in enumerate(sk.names)]
    for j, p in enumerate(sk.parents):
        if p >= 0:
            nodes[p].children.append(j)
    used = set(sk.names)
    for e, p in enumerate(sk.end_site_parents):
        name = f"{sk.names[p]}_end"
        while name in used:
            name += "_"
        used.add(name)
        nodes[p].children.append(len(nodes))
        nodes.append(g.Node(name=name, translation=_y_up(sk.end_site_offsets[e]).tolist()))

    t_acc = add(np.arange(n_f) / motion.fps, 5126, "SCALAR")
    samplers, channels = [], []
    rot = canonicalize_hemisphere(motion.local_rotations)
    rot = quat_xyzw_from_wxyz(np.concatenate([rot[..., :1], _y_up(rot[..., 1:])], axis=-1))
    trans = _y_up(motion.local_translations)
    moves = np.abs(motion.local_translations - sk.offsets).max(axis=(0, 2)) > 1e-9
    for j in range(n_j):
        for path, values in [("rotation", rot[:, j])] + [("translation", trans[:, j])] * bool(
            j == 0 or moves[j]
        ):
            target = g.AnimationChannelTarget(node=j, path=path)
            channels.append(g.AnimationChannel(sampler=len(samplers), target=target))
            samplers.append(
                g.AnimationSampler(input=t_acc, output=add(values, 5126, f"VEC{values.shape[1]}"))
            )
    anim = g.Animation(name=str(clip_name), samplers=samplers, channels=channels, extras={"fps": motion.fps})
    roots = [int(r) for r in sk.roots]
    doc = g.GLTF2(
        asset=g.Asset(generator="motionsphere", version="2.0"),
        scene=0,
        nodes=nodes,
        scenes=[g.Scene(name="motionsphere", nodes=roots)],
        animations=[anim],
    )
    if bones:
        rest, tips = _y_up(sk.rest_positions()), _y_up(sk.rest_end_site_positions())
        pieces = [(p, _octahedron(rest[p], rest[j])) for j, p in enumerate(sk.parents) if p >= 0]
        pieces += [(int(p), _octahedron(rest[p], tips[e])) for e, p in enumerate(sk.end_site_parents)]
        owners = {p for p, _ in pieces}
        pieces += [(j, _octahedron(rest[j], rest[j], 0.01)) for j in range(n_j) if j not in owners]
        verts = np.concatenate([v for _, v in pieces])
        tri = verts.reshape(-1, 3, 3)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        joints = np.zeros((len(verts), 4), np.uint16)
        joints[:, 0] = np.repeat([p for p, _ in pieces], 24)
        weights = np.zeros((len(verts), 4))
        weights[:, 0] = 1.0
        attrs = g.Attributes(
            POSITION=add(verts, 5126, "VEC3", 34962),
            JOINTS_0=add(joints, 5123, "VEC4", 34962),
            NORMAL=add(np.repeat(normal, 3, axis=0), 5126, "VEC3", 34962),
            WEIGHTS_0=add(weights, 5126, "VEC4", 34962),
        )
        ibm = np.tile(np.eye(4), (n_j, 1, 1))
        ibm[:, 3, :3] = -rest  # the inverse of each joint's rest transform, column-major
        pbr = g.PbrMetallicRoughness(baseColorFactor=[0.85, 0.62, 0.25, 1.0], metallicFactor=0.0)
        doc.materials = [g.Material(name="bone", doubleSided=True, pbrMetallicRoughness=pbr)]
        doc.meshes = [g.Mesh(name="bones", primitives=[g.Primitive(attributes=attrs, material=0)])]
        doc.skins = [
            g.Skin(
                name="skeleton",
                joints=list(range(n_j)),
                skeleton=roots[0] if len(roots) == 1 else None,
                inverseBindMatrices=add(ibm.reshape(n_j, 16), 5126, "MAT4"),
            )
        ]
        doc.scenes[0].nodes.append(len(nodes))
        nodes.append(g.Node(name="bones", mesh=0, skin=0))
    doc.accessors, doc.bufferViews, doc.buffers = accessors, views, [g.Buffer(byteLength=len(blob))]
    if container == "gltf":
        doc.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
        return doc.gltf_to_json()
    doc.set_binary_blob(bytes(blob))
    return b"".join(doc.save_to_bytes())


def _dumps_gltf_json(motion: Motion, *, clip_name: str = "motionsphere", bones: bool = True) -> str:
    """:func:`dumps_gltf` as a ``.gltf`` (JSON with the buffer embedded)."""
    return dumps_gltf(motion, clip_name=clip_name, bones=bones, container="gltf")


FORMAT = Format(
    name="gltf",
    extensions=(".glb", ".gltf"),
    load=load_gltf,
    dumps=dumps_gltf,
    description="glTF 2.0 skinned animation (reads .glb/.gltf clips; writes binary .glb)",
)
FORMAT_JSON = Format(
    name="gltf-json",
    extensions=(".gltf",),
    dumps=_dumps_gltf_json,
    description="glTF 2.0 as JSON with an embedded buffer (.gltf)",
)
FORMATS = (FORMAT, FORMAT_JSON)

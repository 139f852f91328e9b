"""Motions as bytes: the compressed ``.npz`` blob the library stores, and its content hash.

The blob holds every array a :class:`~motionsphere.Motion` is made of (skeleton, fps, root
positions, local rotations, joint translations when animated) and nothing else; the metadata is
kept beside it as JSON. The content hash is taken over the same arrays in a canonical byte form
(little-endian float64/int64, names as UTF-8), so two files that decode to the same motion get
the same hash whatever their path, format or metadata.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import MotionError
from ..motion import Motion
from ..skeleton import Skeleton

__all__ = ["content_hash", "decode_motion", "encode_motion", "metadata_to_json", "metadata_from_json"]

#: Arrays in a blob, in hashing order; ``joint_translations`` is present only when animated.
_ARRAYS = ("fps", "parents", "offsets", "end_site_parents", "end_site_offsets", "root_positions",
           "local_rotations")  # fmt: skip


class BlobError(MotionError, ValueError):
    """A stored motion blob that cannot be decoded (truncated, wrong arrays, bad shapes)."""


def _arrays(motion: Motion) -> dict[str, np.ndarray]:
    sk = motion.skeleton
    out = {
        "fps": np.asarray([motion.fps], dtype="<f8"),
        "parents": np.asarray(sk.parents, dtype="<i8"),
        "offsets": np.asarray(sk.offsets, dtype="<f8"),
        "end_site_parents": np.asarray(sk.end_site_parents, dtype="<i8"),
        "end_site_offsets": np.asarray(sk.end_site_offsets, dtype="<f8"),
        "root_positions": np.asarray(motion.root_positions, dtype="<f8"),
        "local_rotations": np.asarray(motion.local_rotations, dtype="<f8"),
    }
    if motion.joint_translations is not None:
        out["joint_translations"] = np.asarray(motion.joint_translations, dtype="<f8")
    return out


def content_hash(motion: Motion) -> str:
    """SHA-256 (hex) of the motion's data: names, arrays and fps, not its metadata."""
    h = hashlib.sha256(b"motionsphere-motion/1\0")
    h.update("\0".join(motion.skeleton.names).encode("utf-8") + b"\0\0")
    for name, arr in _arrays(motion).items():
        h.update(f"{name}:{arr.dtype.str}:{arr.shape}\0".encode("ascii"))
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def encode_motion(motion: Motion) -> bytes:
    """The motion's arrays as a compressed ``.npz`` (no pickles)."""
    buf = io.BytesIO()
    names = np.asarray(motion.skeleton.names, dtype=np.str_)
    np.savez_compressed(buf, names=names, **_arrays(motion))
    return buf.getvalue()


def decode_motion(blob: bytes, metadata: Mapping[str, Any] | None = None) -> Motion:
    """The Motion stored in ``blob`` (from :func:`encode_motion`), with ``metadata`` attached.

    Raises
    ------
    BlobError
        When the blob is not a complete motion (the library reports it with the entry's id).
    """
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise BlobError(f"motion data cannot be decoded ({e})") from None
    missing = [k for k in ("names", *_ARRAYS) if k not in arrays]
    if missing:
        raise BlobError(f"motion data lacks {', '.join(missing)}")
    try:
        skeleton = Skeleton(
            tuple(str(n) for n in arrays["names"]),
            arrays["parents"].astype(np.int64),
            arrays["offsets"],
            arrays["end_site_parents"].astype(np.int64),
            arrays["end_site_offsets"],
        )
        return Motion(
            skeleton,
            float(arrays["fps"][0]),
            arrays["root_positions"],
            arrays["local_rotations"],
            arrays.get("joint_translations"),
            metadata or {},
        )
    except MotionError as e:
        raise BlobError(f"motion data is inconsistent: {e}") from None


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)  # a path or another value: kept readable, not lost


def metadata_to_json(metadata: Mapping[str, Any]) -> str:
    """A motion's metadata as JSON text (arrays become lists, other objects their ``str``)."""
    return json.dumps(_jsonable(metadata), sort_keys=True, allow_nan=False)


def metadata_from_json(text: str) -> dict[str, Any]:
    value = json.loads(text)
    return value if isinstance(value, dict) else {}

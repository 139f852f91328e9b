"""Xsens MT Manager text exports: one file per MTw sensor, read alone or several combined.

A file (``<name>-000_<DeviceID>.txt``, e.g. ``MT_012005D6_009-001_00B421EF.txt``) holds ``//`` header
lines (``// Update Rate: 100.0Hz``...), one tab-separated column header line, then one tab-separated
row per packet. Columns are chosen by name, never by position; empty cells (the UTC fields) are kept
by splitting on TAB. The orientation is read from the first complete set of:

* ``Quat_q0..Quat_q3`` — (w, x, y, z), sensor → global;
* ``Mat[i][j]`` — the rotation matrix ``R_GS`` (sensor → global), ``Mat[i][j]`` its row ``i``, column
  ``j``. The file lists it column by column (``Mat[1][1] Mat[2][1] Mat[3][1] Mat[1][2]...``), the
  ``a b c ... i`` output order of the MTi/MTx manual (MT0100P, "rotation matrix output mode"), read the
  same way by OpenSim's ``IMUHelper::readXsensTrial``. Checked on the 8 OpenSense example files: with
  ``R[i-1][j-1] = Mat[i][j]`` every matrix is orthonormal to 1.6e-6 with det +1, and ``R · Acc`` averages
  (0, 0, +9.8) m/s² (gravity's reaction up in the Z-up global frame), which the transpose does not;
* ``Euler_X, Euler_Y, Euler_Z`` — roll φ, pitch θ, yaw ψ [deg], "XYZ Earth fixed type (subsequent
  rotation around global X, Y and Z axis, also known as aerospace sequence)" (MTw Awinda User Manual
  §11.7.2), i.e. ``R_GS = R_Z(ψ) R_Y(θ) R_X(φ)``: scipy's extrinsic ``"xyz"`` of (φ, θ, ψ).

The Xsens global frame is Z up (ENU by default), the project's world; orientations are kept as they
are (``calibration_frame=None``) or taken relative to a calibration frame ``c``:
``G(t) = q(t) ⊗ q(c)⁻¹``, the world-frame rotation of the sensor since frame c.

Time: the rate comes from ``Update Rate`` (else from ``SampleTimeFine``, 1e-4 s ticks, or ``fps=``).
``PacketCounter`` (16 bit: it wraps at 65536) numbers the packets; missing packets (and rows whose
orientation cells are all empty) are filled by SLERP between their neighbours (``gaps="interpolate"``),
held (``"hold"``) or refused (``"error"``); the filled frames are listed in the metadata and a warning.
Several sensors of one recording are aligned on the packet counter over the packets they all hold.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from itertools import chain
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FormatError, InvalidJointName, MotionValueError
from ..humanoid import Humanoid, humanoid
from ..motion import Motion
from ..rotations import (
    quat_apply,
    quat_conjugate,
    quat_from_euler,
    quat_from_matrix,
    quat_multiply,
    quat_slerp,
)
from ..skeleton import Skeleton
from .registry import Format

__all__ = ["FORMAT", "ORIENTATION_COLUMNS", "device_id_from_path", "load_mt", "load_mt_export", "parse_mt"]

#: Column names of each orientation kind, in the order they are read (matrices row by row).
ORIENTATION_COLUMNS: dict[str, tuple[str, ...]] = {
    "quat": ("Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3"),
    "matrix": tuple(f"Mat[{i}][{j}]" for i in (1, 2, 3) for j in (1, 2, 3)),
    "euler": ("Euler_X", "Euler_Y", "Euler_Z"),
}
_FIELD = {"quat": "Quat_q0..Quat_q3", "matrix": "Mat[1][1]..Mat[3][3]", "euler": "Euler_X..Euler_Z"}
GAP_POLICIES = ("interpolate", "hold", "error")
#: Largest accepted deviation of a quaternion norm from 1, or of ``RᵀR`` from the identity.
UNIT_TOLERANCE = 1e-3
TICK = 1e-4  # SampleTimeFine tick [s]
_NOT_NUMERIC = re.compile(r"[^0-9eE+\-.\t]", re.ASCII)
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_RATE = re.compile(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*Hz\s*", re.ASCII | re.IGNORECASE)
_DEVICE = re.compile(r"_([0-9A-Fa-f]{8})$")
Array = NDArray[np.float64]


@dataclass
class _Sensor:
    """One parsed file: orientations on the full packet grid from its first to its last packet."""

    device_id: str
    source: str | None
    fps: float
    start: int  # unwrapped counter of the first packet
    wrap: int
    quats: Array  # (F, 4) raw sensor -> global
    filled: NDArray[np.bool_]  # (F,)
    info: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def device_id_from_path(path: str | Path) -> str:
    """The device ID of an export's file name (``..._00B421EF.txt`` → ``"00B421EF"``), else its stem."""
    stem = Path(path).stem
    m = _DEVICE.search(stem)
    return m[1].upper() if m else stem


def load_mt(
    path: str | Path,
    *,
    calibration_frame: int | None = None,
    gaps: str = "interpolate",
    max_gap: int = 1000,
    orientation: str = "auto",
    fps: float | None = None,
) -> Motion:
    """Read one MT Manager text export as a one-segment Motion named by the device ID.

    Parameters
    ----------
    path : str or Path
    calibration_frame : int, optional
        None (default): the global rotation is the sensor's orientation (sensor → Xsens global,
        Z up). An int ``c``: ``G(t) = q(t) ⊗ q(c)⁻¹`` (identity at frame c).
    gaps : {"interpolate", "hold", "error"}
        What to do with missing packets (counter jumps) and rows without orientation.
    max_gap : int
        Longest gap [packets] that is filled; a longer one raises FormatError.
    orientation : {"auto", "quat", "matrix", "euler"}
        Which columns to read; "auto" takes the first complete set in that order.
    fps : float, optional
        Frame rate [Hz], overriding the ``Update Rate`` header.

    Returns
    -------
    Motion
        One root joint (offset 0, root position 0: IMUs give no translation), ``F`` frames = the
        packets from the first to the last, gaps filled. ``metadata``: format, source, fps,
        device_id, header, columns, orientation columns, packet counters, ``filled_frames``,
        calibration, warnings.

    Raises
    ------
    FormatError
        With the line and column name for anything malformed.
    MotionValueError
        For a bad option.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror or e}", path=p) from None
    return parse_mt(
        data,
        path=p,
        calibration_frame=calibration_frame,
        gaps=gaps,
        max_gap=max_gap,
        orientation=orientation,
        fps=fps,
    )


def parse_mt(
    text: str | bytes,
    *,
    path: str | Path | None = None,
    device_id: str | None = None,
    calibration_frame: int | None = None,
    gaps: str = "interpolate",
    max_gap: int = 1000,
    orientation: str = "auto",
    fps: float | None = None,
) -> Motion:
    """Parse the text of one MT export (pure); ``path`` names it in errors and gives the device ID."""
    _check_options(gaps, max_gap, orientation, fps)
    s = _parse_sensor(text, path, device_id, gaps, max_gap, orientation, fps)
    glob, cal = _calibrate(s.quats[:, None], calibration_frame)
    meta = {
        "format": "xsens_mt",
        "source": s.source,
        "fps": s.fps,
        "device_id": s.device_id,
        **s.info,
        "filled_frames": np.flatnonzero(s.filled).tolist(),
        "calibration": cal,
        "warnings": s.warnings,
    }
    skeleton = Skeleton((s.device_id,), np.array([-1]), np.zeros((1, 3)))
    return Motion(skeleton, s.fps, np.zeros((len(glob), 3)), glob, metadata=meta)


def load_mt_export(
    paths_or_folder: str | Path | Iterable[str | Path],
    mapping: Mapping[str, str] | None = None,
    *,
    skeleton: str | Humanoid | None = None,
    calibration_frame: int | str | None = "auto",
    forward_axis: ArrayLike | None = None,
    gaps: str = "interpolate",
    max_gap: int = 1000,
    orientation: str = "auto",
    fps: float | None = None,
    height: float = 1.75,
    variant: str = "male",
) -> Motion:
    """Combine the exports of several sensors of one recording into one Motion.

    Parameters
    ----------
    paths_or_folder : path or iterable of paths
        The ``.txt`` files, or a folder: every ``.txt`` in it that looks like an MT export.
    mapping : mapping of str to str, optional
        Device ID (case-insensitive) → segment name. Without a skeleton, the segments are named so
        (default: every sensor, named by its device ID) and sensors not in the mapping are left out.
        With ``skeleton="humanoid"`` it is required and names humanoid segments
        (``{"00B42279": "pelvis", ...}``).
    skeleton : None, "humanoid" or Humanoid
        None: one root joint per sensor (offsets 0) whose global rotation is the sensor's
        orientation. "humanoid" (``humanoid(variant, height)``, with a head if one is mapped) or a
        Humanoid: the mapped segments take ``G(t) = H ⊗ q(t) ⊗ q(c)⁻¹ ⊗ H⁻¹`` as global rotations
        (rest pose at the calibration frame, as for OpenIA files); unmapped segments stay rigid on
        their parents; the root stays at the rest pelvis position.
    calibration_frame : "auto", int or None
        Frame ``c`` (of the common frames) taken as the rest pose; "auto": None (raw orientations)
        without a skeleton, 0 with the humanoid (which needs one).
    forward_axis : array-like, shape (3,), optional
        The pelvis sensor's axis (its own frame) that points forward: the yaw ``H`` turns its
        horizontal direction at frame c onto +X. Without it ``H`` is the identity (humanoid: a
        warning says so).
    gaps, max_gap, orientation, fps
        As for :func:`load_mt`, for every file.
    height, variant
        Of the humanoid built when ``skeleton="humanoid"``.

    Returns
    -------
    Motion
        The packets every sensor holds (aligned on ``PacketCounter``, wraps handled), F frames.
        ``metadata["sensors"]``: per sensor its device ID, file, segment, packet range, frames
        dropped to align and the filled frames (indices of the returned motion).
    """
    _check_options(gaps, max_gap, orientation, fps)
    if not (skeleton is None or skeleton == "humanoid" or isinstance(skeleton, Humanoid)):
        raise MotionValueError(f'skeleton must be None, "humanoid" or a Humanoid, got {skeleton!r}')
    files = _collect(paths_or_folder)
    sensors = [_parse_sensor(_read(f), f, None, gaps, max_gap, orientation, fps) for f in files]
    ids = [s.device_id for s in sensors]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise MotionValueError(f"several files for device {', '.join(dup)}: pass each sensor once")
    if mapping is not None:
        mapping = {str(k).upper(): v for k, v in mapping.items()}
        unknown = sorted(set(mapping) - set(ids))
        if unknown:
            raise MotionValueError(
                f"mapping names device(s) {', '.join(unknown)} that no file holds; found {', '.join(ids)}"
            )
    used = [s for s in sensors if mapping is None or s.device_id in mapping]
    if not used:
        raise MotionValueError("the mapping names none of the sensors")
    rates = {round(s.fps, 6) for s in used}
    if len(rates) > 1:
        raise FormatError(
            f"the sensors have different rates: {', '.join(f'{r:g} Hz' for r in sorted(rates))}",
            path=used[0].source,
        )

    # align on the packet counter: shift each start to within half a wrap of the first sensor's
    starts = []
    for s in used:
        starts.append(s.start + round((used[0].start - s.start) / s.wrap) * s.wrap)
    lo = max(starts)
    hi = min(a + len(s.quats) - 1 for a, s in zip(starts, used, strict=True))
    if lo > hi:
        spans = "; ".join(
            f"{s.device_id}: {a % s.wrap}..{(a + len(s.quats) - 1) % s.wrap}"
            for a, s in zip(starts, used, strict=True)
        )
        raise FormatError(f"the sensors share no packets ({spans})", path=used[0].source)
    raw = np.stack([s.quats[lo - a : hi - a + 1] for a, s in zip(starts, used, strict=True)], axis=1)
    n = raw.shape[0]
    names = [s.device_id if mapping is None else mapping[s.device_id] for s in used]
    warnings = [f"{s.device_id}: {w}" for s in used for w in s.warnings]
    per_sensor = []
    for a, s, name in zip(starts, used, names, strict=True):
        filled = np.flatnonzero(s.filled[lo - a : hi - a + 1]).tolist()
        per_sensor.append(
            {
                "device_id": s.device_id,
                "source": s.source,
                "segment": name,
                "frames_dropped_start": lo - a,
                "frames_dropped_end": a + len(s.quats) - 1 - hi,
                "filled_frames": filled,
                **s.info,
            }
        )
    meta: dict[str, Any] = {
        "format": "xsens_mt",
        "source": str(paths_or_folder)
        if isinstance(paths_or_folder, str | Path)
        else [str(f) for f in files],
        "fps": used[0].fps,
        "packet_counter_range": [lo % used[0].wrap, hi % used[0].wrap],
        "sensors": per_sensor,
        "unmapped_sensors": [s.device_id for s in sensors if s not in used],
    }
    if skeleton is None:
        if len(set(names)) != len(names):
            raise MotionValueError(f"the mapping gives several sensors the same name: {names}")
        cal_frame = None if calibration_frame == "auto" else calibration_frame
        glob, cal = _calibrate(raw, cal_frame)
        sk = Skeleton(tuple(names), np.full(len(names), -1), np.zeros((len(names), 3)))
        meta.update(calibration=cal, warnings=warnings)
        return Motion(sk, used[0].fps, np.zeros((n, 3)), glob, metadata=meta)
    return _on_humanoid(
        raw, names, skeleton, mapping, calibration_frame, forward_axis, height, variant, meta, warnings
    )


# --- combining ---------------------------------------------------------------------------------


def _on_humanoid(
    raw, names, skeleton, mapping, calibration_frame, forward_axis, height, variant, meta, warnings
):
    if mapping is None:
        raise MotionValueError('skeleton="humanoid" needs mapping={device ID: humanoid segment}')
    body = skeleton if isinstance(skeleton, Humanoid) else humanoid(variant, height, head="head" in names)
    sk = body.skeleton
    for name in names:
        if name not in sk:
            raise InvalidJointName(name, sk.names, "humanoid segment")
    if len(set(names)) != len(names):
        raise MotionValueError(f"the mapping gives several sensors the same segment: {names}")
    c = 0 if calibration_frame == "auto" else calibration_frame
    if c is None:
        raise MotionValueError("the humanoid needs a calibration frame (its rest pose); pass an int")
    glob_s, cal = _calibrate(raw, c)
    heading = np.array([1.0, 0.0, 0.0, 0.0])
    if forward_axis is not None:
        if "pelvis" not in names:
            raise MotionValueError("forward_axis is the pelvis sensor's axis: map a sensor to the pelvis")
        heading = _heading(raw[cal["frame"], names.index("pelvis")], forward_axis)
    else:
        warnings.append(
            "no forward_axis: the subject is taken to face the Xsens global +X at the "
            "calibration frame (pass forward_axis=, the pelvis sensor's forward axis)"
        )
    glob_s = quat_multiply(quat_multiply(heading, glob_s), quat_conjugate(heading))
    n = raw.shape[0]
    g = np.empty((n, sk.num_joints, 4))
    for i, seg in enumerate(sk.names):
        g[:, i] = (
            glob_s[:, names.index(seg)] if seg in names else (g[:, sk.parents[i]] if i else (1, 0, 0, 0))
        )
    local = g.copy()
    kids = np.flatnonzero(sk.parents >= 0)
    local[:, kids] = quat_multiply(quat_conjugate(g[:, sk.parents[kids]]), g[:, kids])
    cal.update(
        heading_wxyz=heading.tolist(),
        forward_axis=None if forward_axis is None else np.asarray(forward_axis, float).tolist(),
    )
    meta.update(calibration=cal, humanoid={"variant": body.variant, "height": body.height}, warnings=warnings)
    root = np.tile(body.rest_root_position, (n, 1))
    return Motion(sk, meta["fps"], root, local, metadata=meta)


def _calibrate(raw: Array, c: int | None) -> tuple[Array, dict[str, Any]]:
    """``G = q ⊗ q(c)⁻¹`` for (F, S, 4) orientations (or ``q`` itself when c is None)."""
    if c is None:
        return raw.copy(), {"frame": None}
    n = raw.shape[0]
    if isinstance(c, bool) or not isinstance(c, int | np.integer) or not -n <= c < n:
        raise MotionValueError(f"calibration_frame must be None or an int in [-{n}, {n}), got {c!r}")
    c = int(c) % n
    g = quat_multiply(raw, quat_conjugate(raw[c])[None])
    g[c] = (1.0, 0.0, 0.0, 0.0)
    return g, {"frame": c, "raw_wxyz": raw[c].tolist()}


def _heading(q_pelvis: Array, forward_axis: ArrayLike) -> Array:
    """The yaw (4,) that turns the pelvis sensor's forward axis (horizontal part) onto +X."""
    try:
        axis = np.asarray(forward_axis, dtype=np.float64)
    except (TypeError, ValueError):
        axis = np.zeros(0)
    if axis.shape != (3,) or not np.isfinite(axis).all() or np.linalg.norm(axis) < 1e-9:
        raise MotionValueError(f"forward_axis must be a non-zero, finite 3-vector, got {forward_axis!r}")
    f = quat_apply(q_pelvis, axis / np.linalg.norm(axis))
    if math.hypot(f[0], f[1]) < 0.3:
        raise MotionValueError(
            f"the pelvis sensor's forward_axis {axis.tolist()} points nearly vertically "
            "at the calibration frame: it cannot give a heading"
        )
    yaw = -math.atan2(f[1], f[0])
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _collect(paths_or_folder) -> list[Path]:
    if isinstance(paths_or_folder, str | Path):
        p = Path(paths_or_folder)
        if p.is_dir():
            files = sorted(f for f in p.iterdir() if f.suffix.lower() == ".txt" and _sniff(_head(f)))
            if not files:
                raise FormatError(
                    "no MT Manager text exports (.txt with a '//' header) in this folder", path=p
                )
            return files
        items = [p]
    else:
        items = [Path(f) for f in paths_or_folder]
    if not items:
        raise MotionValueError("no files given")
    for f in items:
        if not f.is_file():
            raise FormatError("no such file" if not f.exists() else "not a file", path=f)
    return items


def _read(f: Path) -> bytes:
    try:
        return f.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror or e}", path=f) from None


def _head(f: Path) -> bytes:
    try:
        with open(f, "rb") as h:
            return h.read(4096)
    except OSError:
        return b""


# --- one file ----------------------------------------------------------------------------------


def _check_options(gaps: str, max_gap: int, orientation: str, fps: float | None) -> None:
    if gaps not in GAP_POLICIES:
        raise MotionValueError(f"gaps must be one of {', '.join(GAP_POLICIES)}, got {gaps!r}")
    if isinstance(max_gap, bool) or not isinstance(max_gap, int | np.integer) or max_gap < 1:
        raise MotionValueError(f"max_gap must be a positive int [packets], got {max_gap!r}")
    if orientation != "auto" and orientation not in ORIENTATION_COLUMNS:
        raise MotionValueError(f"orientation must be auto, quat, matrix or euler, got {orientation!r}")
    if fps is not None and (
        isinstance(fps, bool) or not isinstance(fps, int | float) or not fps > 0 or not math.isfinite(fps)
    ):
        raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")


def _parse_sensor(text, path, device_id, gaps, max_gap, orientation, fps) -> _Sensor:
    try:
        return _parse(text, path, device_id, gaps, max_gap, orientation, fps)
    except FormatError as e:
        raise (e.located(path) if path is not None else e) from None


def _decode(data: bytes, warnings: list[str]) -> str:
    nul = data.find(b"\x00")
    if nul >= 0:
        raise FormatError(
            "binary data (a NUL byte), not an MT Manager text export", line=data.count(b"\n", 0, nul) + 1
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        warnings.append(f"not UTF-8 text (byte 0x{data[e.start]:02x} on line {line}); read as Latin-1")
        return data.decode("latin-1")


def _parse(text, path, device_id, gaps, max_gap, orientation, fps) -> _Sensor:
    warnings: list[str] = []
    if isinstance(text, bytes | bytearray):
        text = _decode(bytes(text), warnings)
    text = text.removeprefix("\ufeff")
    sep = "\r" if "\n" not in text and "\r" in text else "\n"
    lines = [ln.rstrip("\r") for ln in text.split(sep)]
    header: dict[str, str] = {}
    rate_line = None
    i = 0
    while i < len(lines) and (lines[i].startswith("//") or not lines[i].strip()):
        key, _, value = lines[i][2:].partition(":")
        if lines[i].strip():
            header[key.strip()] = value.strip()
            rate_line = i + 1 if key.strip().lower() == "update rate" else rate_line
        i += 1
    if i == len(lines):
        raise FormatError(
            "no column header line (PacketCounter, Quat_q0...) after the '//' lines"
            if header
            else "empty file: not an MT Manager text export",
            line=i if header else 1,
        )
    columns = [c.strip() for c in lines[i].split("\t")]
    hline = i + 1
    named = [c for c in columns if c]
    dup = sorted({c for c in named if named.count(c) > 1})
    if dup:
        raise FormatError(f"column {dup[0]!r} appears more than once", line=hline, field=dup[0])
    kind = _orientation_kind(columns, orientation, hline)
    body = [(k + 1, ln) for k, ln in enumerate(lines[i + 1 :], start=i + 1) if ln.strip()]
    if not body:
        raise FormatError("no data rows after the column header line", line=hline + 1)
    line_nos = np.array([k for k, _ in body], dtype=np.int64)
    rows = [ln.split("\t") for _, ln in body]
    lens = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    bad = np.flatnonzero(lens != len(columns))
    if bad.size:
        r = int(bad[0])
        n = int(lens[r])
        if n < len(columns):
            raise FormatError(
                f"truncated line: {n} of {len(columns)} tab-separated fields; it ends before "
                f"column {columns[n]!r}",
                line=int(line_nos[r]),
                field=columns[n] or None,
            )
        raise FormatError(
            f"{n} tab-separated fields, but the header line has {len(columns)} columns", line=int(line_nos[r])
        )

    names = ORIENTATION_COLUMNS[kind]
    vals, empty = _cells(rows, [columns.index(c) for c in names], names, line_nos)
    missing = empty.all(axis=1)
    partial = empty.any(axis=1) & ~missing
    if partial.any():
        r = int(np.argmax(partial))
        raise FormatError(
            "empty cell in an orientation", line=int(line_nos[r]), field=names[int(np.argmax(empty[r]))]
        )
    if missing.all():
        raise FormatError(f"no row has an orientation ({_FIELD[kind]} are all empty)", line=int(line_nos[0]))
    quats = np.zeros((len(rows), 4))
    quats[~missing] = _orientations(vals[~missing], kind, line_nos[~missing])

    counters, wrap = _counters(rows, columns, line_nos)
    ticks = _ticks(rows, columns, line_nos)
    rate, rate_source = _rate(fps, header, rate_line, ticks, counters)
    if counters is None:
        if ticks is not None:
            counters = np.rint((ticks - ticks[0]) * TICK * rate).astype(np.int64)
            step = np.diff(counters)
            if (step < 1).any():
                r = int(np.argmax(step < 1)) + 1
                raise FormatError(
                    "SampleTimeFine does not increase by a sample",
                    line=int(line_nos[r]),
                    field="SampleTimeFine",
                )
        else:
            counters = np.arange(len(rows), dtype=np.int64)
            warnings.append("no PacketCounter or SampleTimeFine column: rows taken as consecutive packets")
        wrap = 1 << 62
    q, filled = _fill(counters, wrap, quats, missing, line_nos, gaps, max_gap, warnings)
    info = {
        "header": header,
        "columns": [c for c in columns if c],
        "orientation_columns": list(names),
        "orientation_kind": kind,
        "fps_source": rate_source,
        "packet_counter_first": int(counters[0] % wrap),
        "packet_counter_last": int(counters[-1] % wrap),
        "packets_in_file": len(rows),
        "frames": len(q),
        "gaps": gaps,
    }
    if ticks is not None:
        info["sample_time_fine_start_s"] = float(ticks[0] * TICK)
    dev = device_id if device_id is not None else device_id_from_path(path) if path is not None else "sensor"
    source = None if path is None else str(path)
    return _Sensor(dev, source, rate, int(counters[0]), wrap, q, filled, info, warnings)


def _orientation_kind(columns: list[str], orientation: str, line: int) -> str:
    kinds = ORIENTATION_COLUMNS if orientation == "auto" else {orientation: ORIENTATION_COLUMNS[orientation]}
    for kind, names in kinds.items():
        if all(n in columns for n in names):
            return kind
    for names in kinds.values():  # a partial set: name the missing column
        have = [n for n in names if n in columns]
        if have:
            miss = next(n for n in names if n not in columns)
            raise FormatError(f"missing column {miss!r} (found {', '.join(have)})", line=line, field=miss)
    wanted = " or ".join(_FIELD[k] for k in kinds)
    shown = ", ".join(c for c in columns if c)[:200]
    raise FormatError(
        f"no orientation columns ({wanted}); the header line has: {shown or 'nothing'}",
        line=line,
        field="columns",
    )


def _cells(rows, idx: list[int], names, line_nos) -> tuple[Array, NDArray[np.bool_]]:
    """Values (R, k) of columns ``idx``, NaN where empty, and the empty mask; FormatError otherwise."""
    if len(idx) == 1:
        flat = [r[idx[0]] for r in rows]
    else:
        flat = list(chain.from_iterable(map(itemgetter(*idx), rows)))
    shape = (len(rows), len(idx))
    if _NOT_NUMERIC.search("\t".join(flat)) is None and "" not in flat:
        try:
            v = np.array(flat, dtype=np.float64).reshape(shape)
        except ValueError:
            v = None
        if v is not None and np.isfinite(v).all():
            return v, np.zeros(shape, bool)
    v = np.full(len(flat), np.nan)
    empty = np.zeros(len(flat), bool)
    for k, cell in enumerate(flat):
        cell = cell.strip()
        if not cell:
            empty[k] = True
            continue
        value = float(cell) if _NUMBER.fullmatch(cell) else None
        if value is None or not math.isfinite(value):
            shown = repr(cell if len(cell) <= 30 else cell[:30] + "...")
            special = value is not None or cell.lower().lstrip("+-") in ("nan", "inf", "infinity")
            what = "not a finite number" if special else "not a number"
            r, j = divmod(k, len(idx))
            raise FormatError(f"{shown} is {what}", line=int(line_nos[r]), field=names[j])
        v[k] = value
    return v.reshape(shape), empty.reshape(shape)


def _orientations(v: Array, kind: str, line_nos) -> Array:
    """Unit quaternions (R, 4) from the orientation columns, checked."""
    if kind == "euler":
        return quat_from_euler(v, "xyz", degrees=True)  # R = Rz(yaw) Ry(pitch) Rx(roll)
    if kind == "quat":
        norm = np.linalg.norm(v, axis=1)
        bad = ~(np.abs(norm - 1.0) <= UNIT_TOLERANCE)
        if bad.any():
            r = int(np.argmax(bad))
            raise FormatError(
                f"the quaternion has norm {norm[r]:.6g}, not 1", line=int(line_nos[r]), field=_FIELD[kind]
            )
        return v / norm[:, None]
    m = v.reshape(-1, 3, 3)  # m[i-1][j-1] = Mat[i][j], sensor -> global
    err = np.abs(np.einsum("rki,rkj->rij", m, m) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(m)
    bad = ~(err <= UNIT_TOLERANCE) | ~(det > 0)
    if bad.any():
        r = int(np.argmax(bad))
        if det[r] <= 0 and err[r] <= UNIT_TOLERANCE:
            raise FormatError(
                "the matrix is a reflection (det -1), not a rotation",
                line=int(line_nos[r]),
                field=_FIELD[kind],
            )
        u, _, vt = np.linalg.svd(m[r])
        i, j = np.unravel_index(int(np.argmax(np.abs(m[r] - u @ vt))), (3, 3))
        raise FormatError(
            f"the matrix is not orthonormal (|RᵀR - I| = {err[r]:.3g} > {UNIT_TOLERANCE:g}); "
            f"most off: Mat[{i + 1}][{j + 1}]",
            line=int(line_nos[r]),
            field=f"Mat[{i + 1}][{j + 1}]",
        )
    for _ in range(2):  # polar iteration to the nearest rotation (error e -> e²): scipy is 5x faster on it
        m = 1.5 * m - 0.5 * (m @ np.swapaxes(m, 1, 2) @ m)
    return quat_from_matrix(m)


def _counters(rows, columns, line_nos) -> tuple[NDArray[np.int64] | None, int]:
    """Unwrapped packet counters (R,) and the wrap (65536, or 2**32 for larger counters)."""
    if "PacketCounter" not in columns:
        return None, 0
    v, empty = (a[:, 0] for a in _cells(rows, [columns.index("PacketCounter")], ["PacketCounter"], line_nos))
    bad = empty | (v != np.floor(v)) | (v < 0) | (v >= 2.0**32)
    if bad.any():
        r = int(np.argmax(bad))
        raise FormatError(
            "PacketCounter must be a whole number from 0 to 2^32-1"
            + (" (the cell is empty)" if empty[r] else ""),
            line=int(line_nos[r]),
            field="PacketCounter",
        )
    c = v.astype(np.int64)
    wrap = 1 << 16 if c.max() < 1 << 16 else 1 << 32
    d = np.diff(c) % wrap
    bad = (d == 0) | (d > wrap // 2)
    if bad.any():
        r = int(np.argmax(bad))
        raise FormatError(
            f"PacketCounter goes from {c[r]} to {c[r + 1]}: a packet repeated or out of order",
            line=int(line_nos[r + 1]),
            field="PacketCounter",
        )
    return c[0] + np.concatenate(([0], np.cumsum(d))), wrap


def _ticks(rows, columns, line_nos) -> NDArray[np.int64] | None:
    """Unwrapped SampleTimeFine [1e-4 s ticks] (R,), or None when absent or all empty."""
    if "SampleTimeFine" not in columns:
        return None
    v, empty = (
        a[:, 0] for a in _cells(rows, [columns.index("SampleTimeFine")], ["SampleTimeFine"], line_nos)
    )
    if empty.all():
        return None
    bad = empty | (v != np.floor(v)) | (v < 0) | (v >= 2.0**32)
    if bad.any():
        r = int(np.argmax(bad))
        raise FormatError(
            "SampleTimeFine must be a whole number of 1e-4 s ticks",
            line=int(line_nos[r]),
            field="SampleTimeFine",
        )
    t = v.astype(np.int64)
    return t[0] + np.concatenate(([0], np.cumsum(np.diff(t) % (1 << 32))))


def _rate(fps, header, rate_line, ticks, counters) -> tuple[float, str]:
    if fps is not None:
        return float(fps), "option"
    if rate_line is not None:
        value = header.get(next(k for k in header if k.lower() == "update rate"), "")
        m = _RATE.fullmatch(value)
        if m is None or not 0 < float(m[1]) < 1e6:
            raise FormatError(
                f"cannot read the rate {value!r} (expected e.g. '100.0Hz'); pass fps=...",
                line=rate_line,
                field="Update Rate",
            )
        return float(m[1]), "Update Rate"
    if ticks is not None and len(ticks) > 1:
        steps = np.diff(counters) if counters is not None else np.ones(len(ticks) - 1)
        dt = float(np.median(np.diff(ticks) / steps)) * TICK
        if dt > 0:
            return 1.0 / dt, "SampleTimeFine"
    raise FormatError("no '// Update Rate:' header and no SampleTimeFine column: pass fps=...", line=1)


def _fill(counters, wrap, quats, missing, line_nos, gaps, max_gap, warnings):
    """Orientations on the full packet grid (F, 4) and the mask (F,) of the filled packets."""
    pos = counters - counters[0]
    n = int(pos[-1]) + 1
    have = pos[~missing]
    jump = np.diff(pos)
    if jump.size and jump.max() - 1 > max_gap:
        r = int(np.argmax(jump))
        raise FormatError(
            f"{int(jump[r]) - 1} packets are missing (more than max_gap={max_gap})",
            line=int(line_nos[r + 1]),
            field="PacketCounter",
        )
    present = np.zeros(n, bool)
    present[have] = True
    q = np.zeros((n, 4))
    q[have] = quats[~missing]
    holes = np.flatnonzero(~present)
    if holes.size:
        if gaps == "error":
            r = int(np.searchsorted(pos, holes[0]))
            raise FormatError(
                f"packet {int((counters[0] + holes[0]) % wrap)} is missing or has no "
                'orientation (gaps="interpolate" or "hold" fills it)',
                line=int(line_nos[min(r, len(line_nos) - 1)]),
                field="PacketCounter",
            )
        k = np.searchsorted(have, holes)
        prev = have[np.maximum(k - 1, 0)]
        nxt = have[np.minimum(k, have.size - 1)]
        if gaps == "hold":
            q[holes] = q[np.where(k > 0, prev, nxt)]
        else:
            span = np.where(nxt > prev, nxt - prev, 1)
            t = np.clip((holes - prev) / span, 0.0, 1.0)
            t = np.where(k == 0, 1.0, np.where(k == have.size, 0.0, t))  # ends: hold the nearest
            q[holes] = quat_slerp(q[prev], q[nxt], t)
        runs = np.split(holes, np.flatnonzero(np.diff(holes) > 1) + 1)
        shown = ", ".join(f"{r[0]}" if len(r) == 1 else f"{r[0]}-{r[-1]}" for r in runs[:5])
        how = "interpolated by SLERP" if gaps == "interpolate" else "held from the previous packet"
        warnings.append(
            f"{holes.size} missing packet{'s' if holes.size > 1 else ''} {how} (frames {shown}"
            f"{', ...' if len(runs) > 5 else ''}); see metadata filled_frames"
        )
    return q, ~present


def _sniff(head: bytes) -> bool:
    """An MT export: a ``//`` header naming the ``Update Rate``, or a ``PacketCounter`` column."""
    text = head.removeprefix(b"\xef\xbb\xbf").lstrip()
    if text.startswith(b"//"):
        return b"Update Rate" in head or b"PacketCounter" in head
    first = text.split(b"\n", 1)[0]
    return first.startswith(b"PacketCounter\t") or b"\tPacketCounter\t" in first


FORMAT = Format(
    name="xsens_mt",
    extensions=(".txt",),
    load=load_mt,
    sniff=_sniff,
    description="Xsens MT Manager text export (one MTw sensor: quaternion, matrix or Euler columns)",
)

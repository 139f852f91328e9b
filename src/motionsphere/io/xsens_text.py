"""The text of one Xsens MT Manager export, read into a sensor's orientations on its packet grid.

:mod:`.xsens_mt` describes the format and reads one file or combines several; this module reads one
file's text (columns by name, the orientation kinds, the packet counter and its wraps, the gaps), every
error naming its line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from itertools import chain
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError, MotionValueError
from ..rotations import quat_from_euler, quat_from_matrix, quat_slerp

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

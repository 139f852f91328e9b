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
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import FormatError, InvalidJointName, MotionValueError
from ..humanoid import Humanoid, humanoid
from ..motion import Motion
from ..rotations import quat_apply, quat_conjugate, quat_multiply
from ..skeleton import Skeleton
from .registry import Format, read_bytes
from .xsens_text import (
    ORIENTATION_COLUMNS,
    Array,
    _check_options,
    _parse_sensor,
    _Sensor,
    _sniff,
    device_id_from_path,
)

__all__ = ["FORMAT", "ORIENTATION_COLUMNS", "device_id_from_path", "load_mt", "load_mt_export", "parse_mt"]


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
    return parse_mt(
        read_bytes(p),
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
    sensors = [_parse_sensor(read_bytes(f), f, None, gaps, max_gap, orientation, fps) for f in files]
    mapping, used = _mapped_sensors(sensors, mapping)
    starts, lo, hi = _common_packets(used)
    raw = np.stack([s.quats[lo - a : hi - a + 1] for a, s in zip(starts, used, strict=True)], axis=1)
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
        return _on_roots(raw, names, calibration_frame, meta, warnings)
    return _on_humanoid(
        raw, names, skeleton, mapping, calibration_frame, forward_axis, height, variant, meta, warnings
    )


# --- combining ---------------------------------------------------------------------------------


def _mapped_sensors(
    sensors: list[_Sensor], mapping: Mapping[str, str] | None
) -> tuple[dict[str, str] | None, list[_Sensor]]:
    """(the mapping by upper-case device ID, the sensors it names): one file a device, every mapped
    device in a file, one rate for all."""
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
    return mapping, used


def _common_packets(used: list[_Sensor]) -> tuple[list[int], int, int]:
    """(each sensor's unwrapped first packet, the first and the last packet all of them hold).

    Each start is shifted by whole wraps to within half a wrap of the first sensor's.
    """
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
    return starts, lo, hi


def _on_roots(raw: Array, names: list[str], calibration_frame, meta: dict, warnings: list[str]) -> Motion:
    """Without a skeleton: one root joint per sensor (offsets 0), its orientation the global rotation."""
    if len(set(names)) != len(names):
        raise MotionValueError(f"the mapping gives several sensors the same name: {names}")
    cal_frame = None if calibration_frame == "auto" else calibration_frame
    glob, cal = _calibrate(raw, cal_frame)
    sk = Skeleton(tuple(names), np.full(len(names), -1), np.zeros((len(names), 3)))
    meta.update(calibration=cal, warnings=warnings)
    return Motion(sk, meta["fps"], np.zeros((raw.shape[0], 3)), glob, metadata=meta)


def _on_humanoid(
    raw, names, skeleton, mapping, calibration_frame, forward_axis, height, variant, meta, warnings
):
    """On the humanoid: the mapped segments turn by ``H ⊗ q(t) ⊗ q(c)⁻¹ ⊗ H⁻¹``, the others stay rigid."""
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


def _head(f: Path) -> bytes:
    try:
        with open(f, "rb") as h:
            return h.read(4096)
    except OSError:
        return b""


FORMAT = Format(
    name="xsens_mt",
    extensions=(".txt",),
    load=load_mt,
    sniff=_sniff,
    description="Xsens MT Manager text export (one MTw sensor: quaternion, matrix or Euler columns)",
)

"""OpenIA unit-motion text: the Motion-Sphere authors' own sensed unit motions (reader and writer).

The files come from the authors' OpenIA tool (``SphereUtility::readAvatarData`` / ``writeAvatarData``).
They hold raw global orientations of 10 Xsens MTw IMUs, one quaternion (w, x, y, z) per sensor and
frame, with no frame rate, no timestamps and no positions::

    FULLBODY<TAB>1              keyword and sub-option: 1 = 10 bones, 2 = upper body, 3 = lower body
    Frames:<TAB>N
    w x y z  w x y z  ...       N rows of 4 * bones numbers, tab separated, bones in the order below

Bones (the sensors' order in the file), named after the humanoid's segments on purpose:

==  ============  ============  =======================
id  name          parent        sub-options holding it
==  ============  ============  =======================
b0  pelvis        (root)        1, 2, 3
b1  chest         pelvis        1
b2  r_upper_arm   chest         1, 2
b3  r_lower_arm   r_upper_arm   1, 2
b4  l_upper_arm   chest         1, 2
b5  l_lower_arm   l_upper_arm   1, 2
b6  r_upper_leg   pelvis        1, 3
b7  r_lower_leg   r_upper_leg   1, 3
b8  l_upper_leg   pelvis        1, 3
b9  l_lower_leg   l_upper_leg   1, 3
==  ============  ============  =======================

Reading calibrates the raw sensor orientations the way the authors do (frame ``c`` is the attention
pose), without their bugs, and turns the world so that the pelvis faces +X (the project's convention):

* ``Q_i(t) = q_i(t) ⊗ q_i(c)⁻¹`` — the world-frame rotation of sensor i since frame c;
* ``H`` — the yaw about world Z that takes the pelvis sensor's ``forward_axis`` (sensor frame), as it
  points at frame c and projected on the horizontal plane, onto +X;
* ``G_i(t) = H ⊗ Q_i(t) ⊗ H⁻¹`` — the bone's global rotation from the (world-aligned) rest pose; local
  rotations are ``G_parent⁻¹ ⊗ G_i``.

The calibration (``q(c)`` and ``H``) is kept in ``Motion.metadata["calibration"]``, so that
:func:`dumps_openia` writes back the raw sensor orientations ``q_i(t) = H⁻¹ ⊗ G_i(t) ⊗ H ⊗ q_i(c)``
and the file opens unchanged in the authors' tool.

The quirk of the real files: each holds one data row more than its ``Frames:`` header says. The
reader returns the header's count by default (as the authors' tool works) and says so in a warning;
``rows="all"`` keeps every row.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FormatError, MotionValueError, OptionHint
from ..humanoid import humanoid
from ..motion import Motion
from ..rotations import check_quaternions, quat_apply, quat_conjugate, quat_multiply
from ..skeleton import Skeleton
from .registry import Format, read_bytes
from .registry import frame_tolerance as frame_tolerance_of

__all__ = [
    "BONE_NAMES",
    "BONE_PARENTS",
    "FORMAT",
    "SUB_OPTIONS",
    "dumps_openia",
    "load_openia",
    "parse_openia",
]

#: The 10 sensor bones b0..b9, in file order (the humanoid's segment names).
BONE_NAMES: tuple[str, ...] = (
    "pelvis",
    "chest",
    "r_upper_arm",
    "r_lower_arm",
    "l_upper_arm",
    "l_lower_arm",
    "r_upper_leg",
    "r_lower_leg",
    "l_upper_leg",
    "l_lower_leg",
)
#: Parent bone id of each bone (-1: root), from the authors' relative-rotation code.
BONE_PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 1, 4, 0, 6, 0, 8)
#: Bone ids held by each sub-option of the ``FULLBODY`` line.
SUB_OPTIONS: dict[int, tuple[int, ...]] = {
    1: tuple(range(10)),
    2: (0, 2, 3, 4, 5),
    3: (0, 6, 7, 8, 9),
}
_SUB_NAMES = {1: "10 bones", 2: "upper body", 3: "lower body"}

KEYWORD = "FULLBODY"
FRAMES_KEY = "Frames:"
#: The frame rate assumed when none is given (the files store none) [Hz].
DEFAULT_FPS = 60.0
#: Largest accepted | |q| - 1 | of a stored quaternion; inside it quaternions are renormalised.
UNIT_TOLERANCE = 1e-3
#: Renormalisations larger than this are reported in a warning.
_RENORM_WARN = 1e-6
#: Smallest horizontal length of the pelvis forward axis from which a heading is taken.
MIN_HEADING = 0.3
#: Humanoid segment whose rest offset is the tip (end site) of each bone.
_TIPS = {"r_lower_arm": "r_hand", "l_lower_arm": "l_hand", "r_lower_leg": "r_foot", "l_lower_leg": "l_foot"}

_COMPONENTS = "wxyz"
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_NOT_NUMERIC = re.compile(r"[^0-9eE+\-. ]", re.ASCII)
_INTEGER = re.compile(r"\+?\d{1,18}", re.ASCII)

Array = NDArray[np.float64]


# --- reading -----------------------------------------------------------------------------------


#: Orientation (sensor -> world) of the virtual sensors written for motions without a stored
#: calibration: sensor +X up, +Z forward (+X of the world), as the real pelvis sensors are worn.
#: The matrix ``[[0, 0, 1], [0, -1, 0], [1, 0, 0]]`` (a half turn about ``(1, 0, 1)/√2``), written out
#: as :func:`~motionsphere.rotations.quat_from_matrix` gives it (a test checks), so that importing
#: the format does not import scipy.
VIRTUAL_SENSOR_WXYZ = np.array([0.0, 0.7071067811865475, 0.0, 0.7071067811865475])
VIRTUAL_SENSOR_WXYZ.setflags(write=False)


def load_openia(
    path: str | Path,
    *,
    fps: float | None = None,
    calibration_frame: int = 0,
    height: float = 1.75,
    variant: str = "male",
    rows: str = "header",
    forward_axis: ArrayLike = (0.0, 0.0, 1.0),
    local: bool = False,
    frame_tolerance: int | str = "auto",
) -> Motion:
    """Read an OpenIA unit-motion file.

    Parameters
    ----------
    path : str or Path
        The ``.txt`` file.
    fps : float, optional
        Frame rate [Hz]. The files store none; by default 60 Hz is assumed and a warning says so.
    calibration_frame : int
        Frame ``c`` (of the returned frames; negative counts from the end) taken as the attention
        pose: every global rotation is the identity there.
    height : float
        Stature [m] of the humanoid whose segment lengths give the skeleton's offsets.
    variant : {"male", "female", "skeletal"}
        The humanoid's proportions.
    rows : {"header", "all"}
        ``"header"`` returns the ``Frames:`` header's count of frames (the real files hold one row
        more, which the authors' tool ignores too); ``"all"`` returns every data row.
    forward_axis : array-like, shape (3,)
        The pelvis sensor's axis (in the sensor's own frame) that points forward; its horizontal
        direction at frame ``c`` becomes +X. The default +Z suits the real files.
    local : bool
        The file holds parent-relative quaternions (the authors' ``startFresh(sf=true)``): they are
        composed to globals first, ``g_child = l_child ⊗ g_parent``.
    frame_tolerance : "auto" or int
        Data rows the file may hold more or fewer than its ``Frames:`` header says (``"auto"``: 1 % of
        the count, at least 1 row; 0: they must match), read with a warning; more than that is an
        error (a surplus too, unless ``rows="all"``).

    Returns
    -------
    Motion
        Skeleton: the file's bones in file order, offsets from ``humanoid(variant, height)``, end
        sites at the wrists, the ankles and the top of the chest; rest frames world-aligned. Root
        positions: the humanoid's rest pelvis position on every frame (IMUs give no translation).
        ``metadata``: format, source, fps, sub-option, bones, calibration, warnings (JSON-ready).

    Raises
    ------
    FormatError
        For a file that is not an OpenIA unit-motion file, naming the line (and the bone component
        for a bad number).
    MotionValueError
        For an impossible option (``rows``, ``fps``, ``calibration_frame``, ``forward_axis``...).
    """
    p = Path(path)
    return parse_openia(
        read_bytes(p),
        path=p,
        fps=fps,
        calibration_frame=calibration_frame,
        height=height,
        variant=variant,
        rows=rows,
        forward_axis=forward_axis,
        local=local,
        frame_tolerance=frame_tolerance,
    )


def parse_openia(
    text: str | bytes,
    *,
    path: str | Path | None = None,
    fps: float | None = None,
    calibration_frame: int = 0,
    height: float = 1.75,
    variant: str = "male",
    rows: str = "header",
    forward_axis: ArrayLike = (0.0, 0.0, 1.0),
    local: bool = False,
    frame_tolerance: int | str = "auto",
) -> Motion:
    """Parse the text of an OpenIA unit-motion file (pure: reads no file).

    ``path`` only names the source in errors and metadata; the other parameters are those of
    :func:`load_openia`. ``bytes`` are decoded as UTF-8 (a BOM is allowed).
    """
    fps_value, fps_assumed = _check_fps(fps)
    if rows not in ("header", "all"):
        raise MotionValueError(f'rows must be "header" or "all", got {rows!r}')
    frame_tolerance_of(1, frame_tolerance)  # raises for an invalid value
    if isinstance(calibration_frame, bool) or not isinstance(calibration_frame, int | np.integer):
        raise MotionValueError(f"calibration_frame must be an int, got {calibration_frame!r}")
    axis = _check_axis(forward_axis)
    body = humanoid(variant, height)  # checks variant and height
    try:
        if isinstance(text, bytes | bytearray):
            text = _decode(bytes(text))
        if not isinstance(text, str):
            raise MotionValueError(f"parse_openia takes str or bytes, got {type(text).__name__}")
        raw, line_nos, sub, n_header, n_rows, warnings = _parse_table(text, rows, frame_tolerance)
        bones = SUB_OPTIONS[sub]
        names = [BONE_NAMES[b] for b in bones]
        if local:
            raw = _compose_locals(raw, bones)
        n = raw.shape[0]
        if not -n <= calibration_frame < n:
            raise MotionValueError(f"calibration_frame {calibration_frame} is out of range for {n} frames")
        c = int(calibration_frame) % n
        heading = _heading(raw[c, 0], axis, c, int(line_nos[c]))
    except FormatError as e:
        raise (e.located(path) if path is not None else e) from None

    q_c = raw[c]
    world = quat_multiply(raw, quat_conjugate(q_c)[None])  # Q_i(t) = q_i(t) ⊗ q_i(c)⁻¹
    glob = quat_multiply(quat_multiply(heading, world), quat_conjugate(heading))  # H ⊗ Q ⊗ H⁻¹
    glob[c] = (1.0, 0.0, 0.0, 0.0)  # exact rest pose (equal to within 1e-16 anyway)

    skeleton = _skeleton(bones, body)
    parents = skeleton.parents
    loc = glob.copy()
    kids = np.flatnonzero(parents >= 0)
    loc[:, kids] = quat_multiply(quat_conjugate(glob[:, parents[kids]]), glob[:, kids])

    if fps_assumed:
        warnings.insert(0, f"OpenIA files store no frame rate; assumed {DEFAULT_FPS:g} Hz (pass fps=...)")
    metadata: dict[str, Any] = {
        "format": "openia",
        "source": None if path is None else str(path),
        "fps": fps_value,
        "fps_assumed": fps_assumed,
        "sub_option": sub,
        "bones": names,
        "frames_header": n_header,
        "rows_in_file": n_rows,
        "rows": rows,
        "local": bool(local),
        "calibration": {
            "frame": c,
            "raw_wxyz": q_c.tolist(),
            "heading_wxyz": heading.tolist(),
            "forward_axis": axis.tolist(),
        },
        "height": float(body.height),
        "variant": str(variant),
        "warnings": warnings,
    }
    root = np.tile(skeleton.offsets[0], (n, 1))
    return Motion(skeleton, fps_value, root, loc, metadata=metadata)


def _check_fps(fps: float | None) -> tuple[float, bool]:
    if fps is None:
        return DEFAULT_FPS, True
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise MotionValueError(f"fps must be a number [Hz], got {fps!r}") from None
    if isinstance(fps, bool) or not math.isfinite(value) or value <= 0:
        raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")
    return value, False


def _check_axis(forward_axis: ArrayLike) -> Array:
    try:
        axis = np.asarray(forward_axis, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionValueError(f"forward_axis must be 3 numbers, got {forward_axis!r}") from None
    if axis.shape != (3,) or not np.isfinite(axis).all() or np.linalg.norm(axis) < 1e-9:
        raise MotionValueError(f"forward_axis must be a non-zero, finite 3-vector, got {forward_axis!r}")
    return axis / np.linalg.norm(axis)


def _decode(data: bytes) -> str:
    """Text of a file's bytes; binary data or bytes that are not UTF-8 raise FormatError with the line."""
    nul = data.find(b"\x00")
    if nul >= 0:
        raise FormatError(
            "binary data (a NUL byte), not an OpenIA unit-motion text file",
            line=data.count(b"\n", 0, nul) + 1,
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise FormatError(
            f"byte 0x{data[e.start]:02x} is not text (UTF-8/ASCII): not an OpenIA unit-motion text file",
            line=data.count(b"\n", 0, e.start) + 1,
        ) from None


def _show(token: str, limit: int = 30) -> str:
    """A token for a message: quoted, and cut if long."""
    return repr(token if len(token) <= limit else token[:limit] + "...")


def _split_lines(text: str) -> list[str]:
    """Lines without their terminators: LF, CRLF, or lone CR (old Mac) files."""
    text = text.removeprefix("\ufeff")
    sep = "\r" if "\n" not in text and "\r" in text else "\n"
    return [line.rstrip("\r") for line in text.split(sep)]


def _next_nonblank(lines: list[str], i: int) -> int:
    while i < len(lines) and not lines[i].strip():
        i += 1
    return i


def _parse_int(token: str) -> int | None:
    return int(token) if _INTEGER.fullmatch(token) else None


def _parse_table(
    text: str, rows: str, tolerance: int | str = "auto"
) -> tuple[Array, NDArray[np.int64], int, int, int, list[str]]:
    """Header and numbers of an OpenIA file.

    Returns
    -------
    raw : ndarray, shape (F, B, 4)
        Unit quaternions (w, x, y, z) of the selected rows.
    line_nos : ndarray of int, shape (F,)
        1-based line number of each selected row.
    sub, n_header, n_rows : int
        Sub-option, the header's frame count, the data rows in the file.
    warnings : list of str
    """
    lines = _split_lines(text)
    sub, n_header, j = _parse_header(lines)
    bones = SUB_OPTIONS[sub]
    names = [BONE_NAMES[b] for b in bones]
    table, line_nos = _data_rows(lines, j + 1, names)
    n_rows = len(table)
    _check_row_count(n_rows, n_header, frame_tolerance_of(n_header, tolerance), rows, line_nos, j + 1)
    q, warnings = _unit_quaternions(table, line_nos, names)
    lines_arr = np.asarray(line_nos, dtype=np.int64)
    warnings.extend(_row_count_warnings(n_rows, n_header, rows))
    if n_rows > n_header and rows == "header":
        q = q[:n_header]
        lines_arr = lines_arr[:n_header]
    return q, lines_arr, int(sub), int(n_header), n_rows, warnings


def _parse_header(lines: list[str]) -> tuple[int, int, int]:
    """(sub-option, the header's frame count, 0-based index of the Frames line) of the two header lines."""
    i = _next_nonblank(lines, 0)
    if i == len(lines):
        raise FormatError(
            f"the file is empty; an OpenIA unit-motion file starts with '{KEYWORD}<TAB>1'", line=1
        )
    tokens = lines[i].split()
    if tokens[0] != KEYWORD:
        raise FormatError(
            f"expected the keyword {KEYWORD!r} of an OpenIA unit-motion file, found {_show(tokens[0])}",
            line=i + 1,
        )
    if len(tokens) < 2:
        raise FormatError(
            f"missing the sub-option after {KEYWORD} (1 = 10 bones, 2 = upper body, 3 = lower body)",
            line=i + 1,
        )
    sub = _parse_int(tokens[1])
    if sub not in SUB_OPTIONS:
        raise FormatError(
            "the sub-option must be 1 (10 bones), 2 (upper body) or 3 (lower body), "
            f"found {_show(tokens[1])}",
            line=i + 1,
        )
    if len(tokens) > 2:
        raise FormatError(f"unexpected text after '{KEYWORD} {sub}': {_show(tokens[2])}", line=i + 1)

    j = _next_nonblank(lines, i + 1)
    if j == len(lines):
        raise FormatError(f"missing the '{FRAMES_KEY}<TAB>N' line after the {KEYWORD} line", line=i + 2)
    tokens = lines[j].split()
    if tokens[0] != FRAMES_KEY:
        raise FormatError(f"expected '{FRAMES_KEY}<TAB>N', found {_show(tokens[0])}", line=j + 1)
    if len(tokens) < 2:
        raise FormatError(f"missing the number of frames after {FRAMES_KEY!r}", line=j + 1)
    n_header = _parse_int(tokens[1])
    if n_header is None:
        raise FormatError(
            f"the number of frames must be a whole number, found {_show(tokens[1])}", line=j + 1
        )
    if n_header == 0:
        raise FormatError(f"{FRAMES_KEY} 0: a motion needs at least one frame", line=j + 1)
    if len(tokens) > 2:
        raise FormatError(f"unexpected text after '{FRAMES_KEY} {n_header}': {_show(tokens[2])}", line=j + 1)
    return sub, n_header, j


def _data_rows(lines: list[str], start: int, names: Sequence[str]) -> tuple[list[list[str]], list[int]]:
    """The data rows from line index ``start`` on (tokens, 4 a bone) and their 1-based line numbers."""
    ncol = 4 * len(names)
    line_nos: list[int] = []
    table: list[list[str]] = []
    for k in range(start, len(lines)):
        row = lines[k].split()
        if not row:
            continue
        if len(row) != ncol:
            raise FormatError(
                f"expected {ncol} numbers ({len(names)} quaternions w x y z: {', '.join(names)}), "
                f"found {len(row)}",
                line=k + 1,
            )
        line_nos.append(k + 1)
        table.append(row)
    return table, line_nos


def _check_row_count(
    n_rows: int, n_header: int, allowed: int, rows: str, line_nos: list[int], frames_line: int
) -> None:
    """Refuse a file with more rows missing, or (``rows="header"``) more extra, than ``allowed``.

    ``frames_line`` (1-based) is the Frames line's, named when the file has no data row.
    """
    if n_rows < n_header and (n_header - n_rows > allowed or n_rows == 0):
        last = line_nos[-1] if line_nos else frames_line
        raise FormatError(
            f"the file is truncated: the header says {FRAMES_KEY} {n_header} but the file holds only "
            f"{n_rows} data row{'s' if n_rows != 1 else ''} (up to {allowed} missing are accepted)",
            line=last + 1,
            hint=OptionHint("frame_tolerance", n_header - n_rows, "to read it anyway") if n_rows else None,
        )
    if n_rows > n_header + allowed and rows == "header":
        raise FormatError(
            f"the header says {FRAMES_KEY} {n_header} but the file holds {n_rows} data rows, more than the "
            f"{allowed} extra accepted",
            line=line_nos[n_header],
            hint=OptionHint("rows", "all", "to read every row"),
        )


def _unit_quaternions(
    table: list[list[str]], line_nos: list[int], names: Sequence[str]
) -> tuple[Array, list[str]]:
    """The rows' quaternions (F, B, 4), renormalised, and a warning if their norms were off.

    A token that is not a number, a value that overflows, a zero quaternion or a norm off 1 by more
    than ``UNIT_TOLERANCE`` is a FormatError naming the line and the bone's field.
    """
    flat = list(chain.from_iterable(table))
    values = None
    if _NOT_NUMERIC.search(" ".join(flat)) is None:
        try:
            values = np.array(flat, dtype=np.float64)
        except ValueError:
            values = None
    if values is None:
        _diagnose(table, line_nos, names)  # raises
    q = values.reshape(len(table), len(names), 4)

    finite = np.isfinite(q)
    if not finite.all():
        f, b, k = (int(x) for x in np.argwhere(~finite)[0])
        raise FormatError(
            f"column {4 * b + k + 1}: the value overflows (not a finite number)",
            line=line_nos[f],
            field=f"{names[b]}.{_COMPONENTS[k]}",
        )
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt(np.einsum("fbk,fbk->fb", q, q))
    zero = norm < 1e-12
    if zero.any():
        f, b = (int(x) for x in np.argwhere(zero)[0])
        raise FormatError(
            f"the quaternion of {names[b]} is all zeros (zero norm): not a rotation",
            line=line_nos[f],
            field=names[b],
        )
    dev = np.abs(norm - 1.0)
    bad = ~(dev <= UNIT_TOLERANCE)
    if bad.any():
        f, b = (int(x) for x in np.argwhere(bad)[0])
        raise FormatError(
            f"the quaternion of {names[b]} has norm {norm[f, b]:.6g}, not 1 "
            f"(accepted within {UNIT_TOLERANCE:g})",
            line=line_nos[f],
            field=names[b],
        )
    q = q / norm[..., None]
    warnings = []
    worst = float(dev.max())
    if worst > _RENORM_WARN:
        f, b = (int(x) for x in np.unravel_index(int(np.argmax(dev)), dev.shape))
        warnings.append(
            f"quaternion norms deviate from 1 by up to {worst:.2g} (line {line_nos[f]}, {names[b]}); "
            "renormalised"
        )
    return q, warnings


def _row_count_warnings(n_rows: int, n_header: int, rows: str) -> list[str]:
    """What is said when the rows are fewer or more than the header's count (the rows read are kept;
    extra rows are dropped with ``rows="header"``)."""
    if n_rows < n_header:
        return [
            f"the header says {FRAMES_KEY} {n_header} but the file holds only {n_rows} data rows; the "
            f"{n_rows} were read (the file may have been cut short)"
        ]
    if n_rows > n_header:
        extra = n_rows - n_header
        rows_word = "the extra row was" if extra == 1 else f"the {extra} extra rows were"
        keeps = "keeps it" if extra == 1 else "keeps them"
        if rows == "header":
            return [
                f"the header says {FRAMES_KEY} {n_header} but the file holds {n_rows} data rows; "
                f'{rows_word} ignored, as the authors\' tool does (rows="all" {keeps})'
            ]
        return [
            f"the header says {FRAMES_KEY} {n_header} but the file holds {n_rows} data rows; "
            f'all {n_rows} were kept (rows="all")'
        ]
    return []


def _diagnose(table: list[list[str]], line_nos: list[int], names: Sequence[str]) -> None:
    """Find the first token that is not a plain decimal number and raise a FormatError for it."""
    for row, line in zip(table, line_nos, strict=True):
        for col, token in enumerate(row):
            if _NUMBER.fullmatch(token):
                continue
            field = f"{names[col // 4]}.{_COMPONENTS[col % 4]}"
            try:
                value = float(token)
            except ValueError:
                value = None
            if value is not None and not math.isfinite(value):
                reason = f"column {col + 1}: {_show(token)} is not a finite number (NaN or infinity)"
            else:
                reason = f"column {col + 1}: {_show(token)} is not a number"
            raise FormatError(reason, line=line, field=field)
    raise FormatError("the numbers cannot be read", line=line_nos[0] if line_nos else None)


def _compose_locals(raw: Array, bones: Sequence[int]) -> Array:
    """Globals from the authors' parent-relative quaternions: ``g_child = l_child ⊗ g_parent``.

    As in the authors' ``startFresh(sf=true)`` (``b1 ← b1·b0``, ``b2 ← b2·b1``...); a parent the file
    does not hold (the chest in sub-option 2) is the identity, as in the authors' tool.
    """
    out = raw.copy()
    column = {b: k for k, b in enumerate(bones)}
    for k, b in enumerate(bones):
        p = BONE_PARENTS[b]
        if p >= 0 and p in column:
            out[:, k] = quat_multiply(raw[:, k], out[:, column[p]])
    return out


def _heading(q_pelvis: Array, axis: Array, frame: int, line: int) -> Array:
    """The yaw quaternion (4,) that turns the pelvis sensor's forward axis (horizontal part) onto +X."""
    forward = quat_apply(q_pelvis, axis)
    horizontal = float(np.hypot(forward[0], forward[1]))
    if horizontal < MIN_HEADING:
        where = "up" if forward[2] > 0 else "down"
        raise FormatError(
            f"cannot find the heading: the pelvis sensor's forward axis {tuple(axis.round(6).tolist())} "
            f"points {where} at calibration frame {frame} (its horizontal part is {horizontal:.2f} < "
            f"{MIN_HEADING:g}); pass forward_axis=... (the pelvis sensor axis that points forward; "
            "(1, 0, 0) for files written from world-frame motions) or a different calibration_frame",
            line=line,
            field="pelvis",
        )
    yaw = -math.atan2(forward[1], forward[0])
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _skeleton(bones: Sequence[int], body) -> Skeleton:
    """The file's bones with the humanoid's joint positions, end sites at wrists, ankles, chest top."""
    hs = body.skeleton
    rest = hs.rest_positions()
    names = [BONE_NAMES[b] for b in bones]
    column = {b: k for k, b in enumerate(bones)}
    parents = []
    for b in bones:
        p = BONE_PARENTS[b]
        while p >= 0 and p not in column:  # a missing chest: the arms hang from the pelvis
            p = BONE_PARENTS[p]
        parents.append(-1 if p < 0 else column[p])
    offsets = np.array(
        [rest[hs.index(n)] if p < 0 else rest[hs.index(n)] - rest[hs.index(names[p])]
         for n, p in zip(names, parents, strict=True)]
    )  # fmt: skip
    tip_parents, tip_offsets = [], []
    for k, n in enumerate(names):
        if n in _TIPS:
            tip_parents.append(k)
            tip_offsets.append(hs.offsets[hs.index(_TIPS[n])])
        elif n == "chest":
            ends = np.flatnonzero(hs.end_site_parents == hs.index("chest"))
            if ends.size:
                tip_parents.append(k)
                tip_offsets.append(hs.end_site_offsets[ends[0]])
    return Skeleton(
        tuple(names),
        np.array(parents, dtype=np.int64),
        offsets,
        np.array(tip_parents, dtype=np.int64),
        np.array(tip_offsets, dtype=np.float64).reshape(-1, 3),
    )


# --- writing -----------------------------------------------------------------------------------


def dumps_openia(
    motion: Motion,
    *,
    calibration: str = "metadata",
    precision: int = 9,
    local: bool = False,
) -> str:
    """Render a motion as OpenIA unit-motion text (readable by the authors' tool).

    Parameters
    ----------
    motion : Motion
        Its skeleton must name the 10 bones (sub-option 1), or the 5 of the upper body (pelvis and
        arms: sub-option 2) or of the lower body (pelvis and legs: 3). Other joints (a 14-segment
        humanoid's hands and feet) are allowed and ignored; the global rotations of the named
        bones are written.
    calibration : {"metadata", "none"}
        ``"metadata"``: undo the calibration that :func:`load_openia` stored in the metadata, so the
        file holds the raw sensor orientations ``q_i(t) = H⁻¹ ⊗ G_i(t) ⊗ H ⊗ q_i(c)``. A motion
        without one (from another format, or ``"none"``) is written as if every bone carried a
        virtual sensor mounted like the real pelvis sensor (:data:`VIRTUAL_SENSOR_WXYZ`: sensor
        +X up and +Z forward at rest), so that reading the file back with the defaults gives
        the same motion when its calibration frame is the rest pose facing +X.
    precision : int
        Significant digits of each value (1..17; 9 keeps a float32 exactly).
    local : bool
        Write parent-relative quaternions, for the authors' ``startFresh(sf=true)``
        (``l_child = q_child ⊗ q_parent⁻¹``, the inverse of the reader's ``local=True``).

    Returns
    -------
    str
        ``FULLBODY<TAB>sub``, ``Frames:<TAB>N``, then N rows of tab-separated w x y z per bone, CRLF
        line endings like the original files.

    Raises
    ------
    MotionValueError
        For a skeleton without the required bones (naming the missing ones), a bad option, or a
        malformed calibration in the metadata.
    """
    if not isinstance(motion, Motion):
        raise MotionValueError(f"dumps_openia takes a Motion, got {type(motion).__name__}")
    if calibration not in ("metadata", "none"):
        raise MotionValueError(f'calibration must be "metadata" or "none", got {calibration!r}')
    if isinstance(precision, bool) or not isinstance(precision, int | np.integer) or not 1 <= precision <= 17:
        raise MotionValueError(f"precision must be an int from 1 to 17 significant digits, got {precision!r}")
    sk = motion.skeleton
    sub = next((s for s in (1, 2, 3) if all(BONE_NAMES[b] in sk for b in SUB_OPTIONS[s])), None)
    if sub is None:
        missing = [n for n in BONE_NAMES if n not in sk]
        upper = ", ".join(BONE_NAMES[b] for b in SUB_OPTIONS[2])
        lower = ", ".join(BONE_NAMES[b] for b in SUB_OPTIONS[3])
        raise MotionValueError(
            f"the OpenIA format needs the bones {', '.join(BONE_NAMES)} (or only {upper}; or only "
            f"{lower}); the motion's skeleton lacks {', '.join(missing)}"
        )
    bones = SUB_OPTIONS[sub]
    names = [BONE_NAMES[b] for b in bones]
    glob = motion.global_rotations[:, sk.indices(names)]

    q_c, heading = _stored_calibration(motion, names) if calibration == "metadata" else (None, None)
    if q_c is None:  # virtual sensors mounted like the real pelvis sensor: +X up, +Z forward
        q_c = np.tile(VIRTUAL_SENSOR_WXYZ, (len(names), 1))
        heading = np.array([1.0, 0.0, 0.0, 0.0])
    h_inv = quat_conjugate(heading)
    raw = quat_multiply(quat_multiply(quat_multiply(h_inv, glob), heading), q_c[None])
    if local:
        raw = _decompose_globals(raw, bones)

    fmt = "\t".join([f"%.{int(precision)}g"] * (4 * len(bones)))
    flat = raw.reshape(raw.shape[0], -1).tolist()
    out = [f"{KEYWORD}\t{sub}", f"{FRAMES_KEY}\t{raw.shape[0]}"]
    out.extend(fmt % tuple(row) for row in flat)
    return "\r\n".join(out) + "\r\n"


def _stored_calibration(motion: Motion, names: Sequence[str]) -> tuple[Array | None, Array | None]:
    """``q(c)`` (B, 4) and ``H`` (4,) from an OpenIA reader's metadata, or ``(None, None)``."""
    meta = motion.metadata
    cal = meta.get("calibration")
    if meta.get("format") != "openia" or cal is None:
        return None, None
    try:
        stored = list(meta["bones"])
        raw = check_quaternions(np.asarray(cal["raw_wxyz"], dtype=np.float64), name="calibration raw_wxyz")
        heading = check_quaternions(
            np.asarray(cal["heading_wxyz"], dtype=np.float64), name="calibration heading_wxyz"
        )
        if raw.shape != (len(stored), 4) or heading.shape != (4,):
            raise ValueError(f"raw_wxyz has shape {raw.shape} for {len(stored)} bones")
    except (KeyError, TypeError, ValueError) as e:
        raise MotionValueError(
            f'the motion\'s OpenIA calibration metadata is malformed ({e}); pass calibration="none"'
        ) from None
    missing = [n for n in names if n not in stored]
    if missing:
        raise MotionValueError(
            f"the motion's OpenIA calibration has no entry for {', '.join(missing)}; "
            'pass calibration="none" to write world-frame rotations'
        )
    return raw[[stored.index(n) for n in names]], heading


def _decompose_globals(raw: Array, bones: Sequence[int]) -> Array:
    """The inverse of :func:`_compose_locals`: ``l_child = g_child ⊗ g_parent⁻¹``."""
    out = raw.copy()
    column = {b: k for k, b in enumerate(bones)}
    for k, b in enumerate(bones):
        p = BONE_PARENTS[b]
        if p >= 0 and p in column:
            out[:, k] = quat_multiply(raw[:, k], quat_conjugate(raw[:, column[p]]))
    return out


def _sniff(head: bytes) -> bool:
    """Does the start of a file look like OpenIA text (``FULLBODY`` after an optional BOM/whitespace)?"""
    return head.removeprefix(b"\xef\xbb\xbf").lstrip().startswith(KEYWORD.encode())


FORMAT = Format(
    name="openia",
    extensions=(".txt",),
    load=load_openia,
    dumps=dumps_openia,
    sniff=_sniff,
    description="OpenIA unit-motion text (the Motion-Sphere authors' 10 Xsens MTw IMU quaternions)",
)

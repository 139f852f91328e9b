"""BVH (Biovision Hierarchy) motion files: reader and writer.

The parts of the format that readers get wrong are listed in FORMATS.md §3; this module handles all of
them:

* the channel order is per joint (files mix ``Zrotation Yrotation Xrotation`` and ``Zrotation Xrotation
  Yrotation``), and position and rotation channels may come in any order within a joint;
* Euler angles are intrinsic, applied in the declared order: ``R = R_first · R_second · R_third`` (scipy's
  upper-case sequence, e.g. ``"ZXY"``), in degrees; partial sets (one or two rotation channels) are fine;
* position channels on a non-root joint replace its OFFSET, per component, frame by frame (they go to
  :attr:`Motion.joint_translations`);
* ``End Site`` blocks (found by the keyword) become :attr:`Skeleton.end_site_offsets`;
* several ``ROOT`` hierarchies may precede ``MOTION``; their columns follow in declaration order;
* CRLF or CR line endings, tabs, blank lines, trailing spaces, variable spacing in ``Frames:`` and ``Frame
  Time:``, motion rows wrapped over several lines (the MOTION block is read as one stream of numbers and
  checked against frames × channels), joint names with ``:`` or spaces, ``{`` on the name's line;
* a ``Frames:`` count off by a few whole rows (``frame_tolerance``: 1 % of the count, at least one row),
  read with a warning naming the rows found; a partial row, or more rows off, is an error;
* the root's position channels replace its OFFSET, unless the clip then sits under the ground by about
  the OFFSET's height (exporters that write the hip height there and displacements in the channels):
  ``root_offset="auto"`` then adds it, with a warning (``"replace"`` / ``"add"`` to choose).

Axes and units are not part of the format. The world of motionsphere is Z up, in metres; a Y-up file is
turned by ``C = Rx(+90°)`` (file y → world z, file z → world −y): offsets and positions become
``C·p·scale`` and rotations ``c ⊗ q ⊗ c⁻¹``. The unit is given, or inferred from the moving body: its
length (the largest distance between two of its tips, median over 64 frames spread over the clip, so
that a rest pose laid along the bones' local X, lying or crouching frames do not mislead) as a stature,
the unit giving an adult's 1.4–2.1 m chosen; the rest pose's height when the frames give none; the
evidence is in ``metadata["units_evidence"]`` and a warning.

Every malformed input raises :class:`~motionsphere.errors.FormatError` with the 1-based line number.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from ..bounds import FPS_RANGE
from ..errors import FormatError, MotionValueError
from ..motion import Motion
from .bvh_build import _build_motion
from .bvh_common import (
    _BINARY,
    _CONTROL_RE,
    _FRAME_TIME_RE,
    _FRAMES_RE,
    _MOTION_RE,
    _NOT_FINITE_RE,
    _NUMBER_RE,
    _TEXT_RE,
    UNITS,
    _clip,
    _EndSite,
    _Joint,
    _Options,
    _parse_channels,
)
from .bvh_numbers import _read_values, _row_count_warning
from .bvh_write import dumps_bvh
from .registry import Format, frame_tolerance

__all__ = ["FORMAT", "UNITS", "dumps_bvh", "load_bvh", "parse_bvh"]

# --- reading ------------------------------------------------------------------------------------------


def load_bvh(
    path: str | Path,
    *,
    up: str = "y",
    units: str | float = "auto",
    root_offset: str = "auto",
    frame_tolerance: int | str = "auto",
) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : str or Path
    up : {"y", "z"}
        The file's up axis. Y-up files (the usual case) are turned to motionsphere's Z-up world by
        ``Rx(+90°)``.
    units : {"auto", "m", "cm", "mm", "inch", "cmu"} or float
        Length unit of the file, or metres per file unit. ``"cmu"`` is 1/0.45 inch (CMU's conversions).
        ``"auto"`` measures the moving body: the named unit that makes it an adult, 1.4–2.1 m tall
        (see :func:`infer_units`), with a warning saying which evidence chose it.
    root_offset : {"auto", "replace", "add"}
        How the root's position channels combine with its OFFSET. ``"replace"``: the channels are the
        position (the usual reading, Blender's and pybvh's); ``"add"``: OFFSET + channels (exporters
        that write the hip height in the OFFSET and small displacements in the channels). ``"auto"``
        replaces, unless that leaves the whole clip under the ground by about the OFFSET's height and
        adding it puts the feet on the ground: then it adds, with a warning.
    frame_tolerance : "auto" or int
        Whole motion rows the file may hold more or fewer than its ``Frames:`` line says, read with a
        warning (``"auto"``: 1 % of the count, at least 1 row; 0: they must match). A partial row is
        always an error.

    Returns
    -------
    Motion
        Rotations (F, J, 4) wxyz relative to the parent, root positions (F, 3) [m], and
        ``joint_translations`` (F, J, 3) [m] when joints other than the first root have position
        channels. ``metadata`` holds ``format``, ``source``, ``channels`` (per joint, as in the file),
        ``up``, ``units``, ``scale`` [m per file unit], ``units_evidence`` (what chose the unit),
        ``root_offset`` (how the root OFFSET was used, and why), ``frame_time`` [s], ``frames_header``
        (the ``Frames:`` count) and ``warnings``.

    Raises
    ------
    FormatError
        For an unreadable or malformed file, with the line number.
    MotionValueError
        For an invalid ``up``, ``units``, ``root_offset`` or ``frame_tolerance``.
    """
    return _parse(Path(path), path, _Options(up, units, root_offset, frame_tolerance))


def _read_split(path: Path) -> tuple[bytes, bytes]:
    """The file as ``(head, tail)``, ``tail`` the MOTION numbers (so they are never copied out of the
    whole text) when the head can be found in its first MiB, else ``(everything, b"")``."""
    with open(path, "rb") as f:
        head = b""
        while len(head) < 1 << 20:
            chunk = f.read(1 << 16)
            if not chunk:
                return head, b""
            head += chunk
            motion = _MOTION_RE.search(head)
            if motion:
                end = _end_of_lines(head, motion.end(), 2)  # after the Frames: and Frame Time: lines
                if end >= 0:
                    f.seek(end)
                    return head[:end], f.read()
        return head + f.read(), b""


def _end_of_lines(buf: bytes, pos: int, n: int) -> int:
    """Index just after the n-th non-blank line that follows the line holding ``pos``, or -1."""
    nl = buf.find(b"\n", pos)
    while nl >= 0:
        start = nl + 1
        nl = buf.find(b"\n", start)
        if nl < 0:
            return -1
        if buf[start:nl].strip():
            n -= 1
            if n == 0:
                return nl + 1
    return -1


def parse_bvh(
    text: str | bytes,
    *,
    path: str | Path | None = None,
    up: str = "y",
    units: str | float = "auto",
    root_offset: str = "auto",
    frame_tolerance: int | str = "auto",
) -> Motion:
    """Parse the contents of a BVH file (see :func:`load_bvh`); ``path`` only names it in messages."""
    options = _Options(up, units, root_offset, frame_tolerance)
    if isinstance(text, str):
        if "\0" in text:
            i = text.index("\0")
            raise FormatError(_BINARY, path=path, line=text.count("\n", 0, i) + 1)
        try:
            raw = text.encode("utf-8")
        except UnicodeEncodeError as e:
            line = text.count("\n", 0, e.start) + 1
            raise FormatError("text that cannot be encoded (lone surrogates)", path=path, line=line) from None
    elif isinstance(text, bytes | bytearray | memoryview):
        raw = bytes(text)
    else:
        raise MotionValueError(f"parse_bvh takes str or bytes, got {type(text).__name__}")
    return _parse(raw, path, options)


def _parse(source: Path | bytes, path: str | Path | None, options: _Options) -> Motion:
    """Parse a file, or the bytes of one. The file is read here, so that no caller keeps its text alive
    while the numbers are converted (its MOTION block is the largest buffer)."""
    if isinstance(source, Path):
        try:
            raw, tail = _read_split(source)
        except OSError as e:
            raise FormatError(f"cannot read: {e.strerror or e}", path=source) from None
    else:
        raw, tail = source, b""
    del source
    start = 3 if raw.startswith(b"\xef\xbb\xbf") else 0
    nul = raw.find(b"\0")
    if nul >= 0:
        raise FormatError(_BINARY, path=path, line=raw.count(b"\n", 0, nul) + 1)
    nul = tail.find(b"\0")
    if nul >= 0:
        raise FormatError(_BINARY, path=path, line=raw.count(b"\n") + tail.count(b"\n", 0, nul) + 1)
    if _TEXT_RE.search(raw, start) is None and _TEXT_RE.search(tail) is None:
        raise FormatError("empty file", path=path, line=1)
    if b"\r" in raw and raw.count(b"\r") != raw.count(b"\r\n"):  # old Mac line ends: count them as lines
        raw = raw.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    if b"\r" in tail and tail.count(b"\r") != tail.count(b"\r\n"):
        tail = tail.replace(b"\r\n", b"\n").replace(b"\r", b"\n")

    motion = _MOTION_RE.search(raw, start)
    header_end = motion.start() if motion else len(raw)
    header = _decode(raw[start:header_end], path, first_line=1)
    bad = _CONTROL_RE.search(header)
    if bad:
        line = header.count("\n", 0, bad.start()) + 1
        raise FormatError(
            f"binary data (byte 0x{ord(bad[0]):02x}), not a BVH text file", path=path, line=line
        )
    lines = header.split("\n")
    motion_line = len(lines) if motion else None
    joints, end_sites, warns = _parse_hierarchy(lines, motion_line, path)

    # Frames: and Frame Time:, in either order, then the numbers
    assert motion is not None and motion_line is not None  # _parse_hierarchy raised otherwise
    pos = raw.find(b"\n", motion.end())  # the end of the current line, -1 at the end of the file
    line_no = motion_line
    n_frames: int | None = None
    frame_time: float | None = None
    while n_frames is None or frame_time is None:
        missing = "Frames:" if n_frames is None else "Frame Time:"
        if pos < 0:
            raise FormatError(f"the file ends before the {missing} line of MOTION", path=path, line=line_no)
        line_no += 1
        nl = raw.find(b"\n", pos + 1)
        text = _decode(raw[pos + 1 : len(raw) if nl < 0 else nl], path, first_line=line_no).strip()
        pos = nl
        if not text:
            continue
        m = _FRAMES_RE.fullmatch(text)
        if m:
            if n_frames is not None:
                raise FormatError("a second Frames: line", path=path, line=line_no)
            n_frames = _frame_count(m[1].strip(), path, line_no)
            continue
        m = _FRAME_TIME_RE.fullmatch(text)
        if m:
            if frame_time is not None:
                raise FormatError("a second Frame Time: line", path=path, line=line_no)
            frame_time = _frame_time(m[1].strip(), path, line_no)
            continue
        raise FormatError(
            f"expected a {missing} line in MOTION, found {_clip(text)!r}", path=path, line=line_no
        )
    data_line = line_no + 1
    data = (raw[pos + 1 :] if pos >= 0 else b"") + tail  # just ``tail`` when it was split there
    del raw, tail

    n_channels = sum(len(j.channels or ()) for j in joints)
    if n_channels == 0 and n_frames > (n_rows := data.count(b"\n") + 1):
        # nothing to check the frame count against but the (empty) rows
        raise FormatError(
            f"Frames: {n_frames}, but a hierarchy without channels has only {n_rows} rows",
            path=path,
            line=data_line - 1,
        )
    tolerance = frame_tolerance(n_frames, options.frame_tolerance)
    values = _read_values(data, n_frames, n_channels, data_line, joints, path, tolerance)
    del data
    if n_channels and len(values) != n_frames:
        warns.append(_row_count_warning(n_frames, len(values)))
    holder = [values]
    del values
    return _build_motion(holder, joints, end_sites, frame_time, options, path, warns, data_line, n_frames)


def _decode(b: bytes, path, first_line: int) -> str:
    try:
        return b.decode("utf-8")
    except UnicodeDecodeError as e:
        line = first_line + b.count(b"\n", 0, e.start)
        raise FormatError(
            f"bytes that are not UTF-8 text (0x{b[e.start]:02x}); binary data?", path=path, line=line
        ) from None


def _number(tok: str, path, line: int, what: str) -> float:
    """A finite float from a hierarchy or header token, or a FormatError naming ``what``."""
    if _NUMBER_RE.match(tok):
        v = float(tok)
        if math.isfinite(v):
            return v
    if _NOT_FINITE_RE.match(tok) or _NUMBER_RE.match(tok):
        raise FormatError(f"{what} is not finite: {tok!r}", path=path, line=line)
    raise FormatError(f"{what} is not a number: {_clip(tok)!r}", path=path, line=line)


def _frame_count(tok: str, path, line: int) -> int:
    if not re.fullmatch(r"[+-]?\d+", tok, re.ASCII):
        raise FormatError(f"Frames must be a whole number, got {_clip(tok)!r}", path=path, line=line)
    if len(tok.lstrip("+-0")) > 18:  # beyond any file; int() of thousands of digits would raise
        raise FormatError(
            f"Frames {_clip(tok)} is not a frame count (more than 18 digits)", path=path, line=line
        )
    n = int(tok)
    if n <= 0:
        raise FormatError(f"Frames must be at least 1, got {n}", path=path, line=line)
    return n


def _frame_time(tok: str, path, line: int) -> float:
    ft = _number(tok, path, line, "Frame Time")
    if not ft > 0 or not math.isfinite(1.0 / ft):
        raise FormatError(f"Frame Time must be a positive number of seconds, got {tok}", path=path, line=line)
    lo, hi = FPS_RANGE
    if not lo <= 1.0 / ft <= hi:
        raise FormatError(
            f"Frame Time {tok} s is outside {1 / hi:g}..{1 / lo:g} s ({lo:g}..{hi:g} Hz): not a recording",
            path=path,
            line=line,
        )
    return ft


def _parse_hierarchy(
    lines: list[str], motion_line: int | None, path
) -> tuple[list[_Joint], list[_EndSite], list[str]]:
    """Joints and end sites of the HIERARCHY section, read line by line with an explicit stack."""
    reader = _HierarchyReader(path)
    for i, raw_line in enumerate(lines, start=1):
        s = raw_line.strip()
        if s:
            reader.read(s, i)
    return reader.result(motion_line)


class _HierarchyReader:
    """One HIERARCHY section, line by line: the joints and end sites so far and the open blocks.

    ``stack`` holds the blocks whose ``{`` is read and ``}`` not yet; ``pending`` a joint or end
    site declared without its ``{`` on the same line, waiting for it.
    """

    def __init__(self, path) -> None:
        self.path = path
        self.joints: list[_Joint] = []
        self.end_sites: list[_EndSite] = []
        self.warns: list[str] = []
        self.names: dict[str, int] = {}
        self.stack: list[_Joint | _EndSite] = []
        self.pending: _Joint | _EndSite | None = None
        self.seen_hierarchy = False
        self.last_line = 0

    def err(self, reason: str, line: int) -> FormatError:
        return FormatError(reason, path=self.path, line=line)

    def describe(self, node: _Joint | _EndSite) -> str:
        """``ROOT 'Hips' (line 3)``, ``the End Site of 'Head' (line 40)``: a block, for messages."""
        if isinstance(node, _EndSite):
            return f"the End Site of {self.joints[node.parent].name!r} (line {node.line})"
        kind = "ROOT" if node.parent < 0 else "JOINT"
        return f"{kind} {node.name!r} (line {node.line})"

    def read(self, s: str, i: int) -> None:
        """Line ``i`` (1-based), stripped and not blank."""
        self.last_line = i
        toks = s.split()
        kw = toks[0].upper()
        if self.pending is not None and not s.startswith("{"):
            raise self.err(f"expected '{{' after {self.describe(self.pending)}, found {_clip(s)!r}", i)
        if not self.seen_hierarchy:
            if kw != "HIERARCHY":
                raise self.err(f"a BVH file starts with HIERARCHY, found {_clip(s)!r}", i)
        if kw == "HIERARCHY":
            if self.seen_hierarchy:
                raise self.err("a second HIERARCHY line", i)
            if len(toks) > 1:
                raise self.err(f"unexpected text after HIERARCHY: {_clip(s)!r}", i)
            self.seen_hierarchy = True
        elif kw in ("ROOT", "JOINT"):
            self.joint(s, toks, kw, i)
        elif kw == "END":
            self.end_site(s, toks, i)
        elif kw == "OFFSET":
            self.offset(toks, i)
        elif kw == "CHANNELS":
            self.channels(toks, i)
        elif set(s) <= set("{} \t\f\v"):
            self.braces(s, i)
        elif not self.stack and self.joints and (kw.startswith("FRAME")):
            raise self.err(f"missing MOTION line before {_clip(s)!r}", i)
        elif not self.stack and self.joints and _NUMBER_RE.match(toks[0]):
            raise self.err("missing MOTION line before the motion data", i)
        else:
            raise self.err(
                f"unexpected {_clip(s)!r}; expected ROOT, JOINT, End Site, OFFSET, CHANNELS, '{{' or '}}'", i
            )

    def open(self, node: _Joint | _EndSite, opens: bool) -> None:
        """A declared block: open now if its ``{`` is on its line, else waiting for it."""
        if opens:
            self.stack.append(node)
        else:
            self.pending = node

    def joint(self, s: str, toks: list[str], kw: str, i: int) -> None:
        """``ROOT name`` or ``JOINT name`` (the name may hold spaces; ``{`` may end the line)."""
        name = s[len(toks[0]) :].strip()
        opens = name.endswith("{")
        if opens:
            name = name[:-1].rstrip()
        if not name:
            raise self.err(f"{kw} without a name", i)
        if kw == "ROOT":
            if self.stack:
                raise self.err(
                    f"ROOT {name!r} inside {self.describe(self.stack[-1])}; ROOTs cannot be nested", i
                )
            parent = -1
        else:
            if not self.stack:
                raise self.err(f"JOINT {name!r} outside of any ROOT block", i)
            top = self.stack[-1]
            if isinstance(top, _EndSite):
                raise self.err(f"JOINT {name!r} inside {self.describe(top)}; an End Site has no children", i)
            parent = top.index
        if name in self.names:
            first = self.joints[self.names[name]].line
            raise self.err(f"duplicate joint name {name!r} (first at line {first})", i)
        node = _Joint(name, len(self.joints), parent, i)
        self.names[name] = len(self.joints)
        self.joints.append(node)
        self.open(node, opens)

    def end_site(self, s: str, toks: list[str], i: int) -> None:
        """``End Site`` (``{`` may end the line): the tip of the joint whose block is open."""
        rest = s[len(toks[0]) :].strip()
        if not rest.lower().startswith("site"):
            raise self.err(f"expected 'End Site', found {_clip(s)!r}", i)
        after = rest[4:].strip()
        if after not in ("", "{"):
            raise self.err(f"unexpected text after End Site: {_clip(after)!r}", i)
        if not self.stack:
            raise self.err("End Site outside of any ROOT block", i)
        top = self.stack[-1]
        if isinstance(top, _EndSite):
            raise self.err(f"End Site inside {self.describe(top)}", i)
        node = _EndSite(top.index, i)
        self.end_sites.append(node)
        self.open(node, after == "{")

    def offset(self, toks: list[str], i: int) -> None:
        """``OFFSET x y z`` of the open block, once."""
        if not self.stack:
            raise self.err("OFFSET outside of any joint block", i)
        top = self.stack[-1]
        if top.offset is not None:
            raise self.err(f"a second OFFSET in {self.describe(top)}", i)
        if len(toks) != 4:
            raise self.err(f"OFFSET needs 3 numbers, got {len(toks) - 1}", i)
        top.offset = tuple(_number(t, self.path, i, f"OFFSET {'xyz'[k]}") for k, t in enumerate(toks[1:]))
        top.offset_line = i

    def channels(self, toks: list[str], i: int) -> None:
        """``CHANNELS n name…`` of the open joint block, once (an End Site has none)."""
        if not self.stack:
            raise self.err("CHANNELS outside of any joint block", i)
        top = self.stack[-1]
        if isinstance(top, _EndSite):
            raise self.err(f"CHANNELS in {self.describe(top)}; an End Site has no channels", i)
        if top.channels is not None:
            raise self.err(f"a second CHANNELS line in {self.describe(top)}", i)
        top.channels = _parse_channels(toks, top.name, self.path, i)

    def braces(self, s: str, i: int) -> None:
        """A line of ``{`` and ``}`` only: open the pending block, close the innermost open one."""
        for ch in s:
            if ch == "{":
                if self.pending is None:
                    raise self.err("'{' without a ROOT, JOINT or End Site before it", i)
                self.stack.append(self.pending)
                self.pending = None
            elif ch == "}":
                if self.pending is not None:
                    raise self.err(f"expected '{{' after {self.describe(self.pending)}, found '}}'", i)
                if not self.stack:
                    raise self.err("unbalanced '}': no block is open", i)
                self.close(self.stack.pop(), i)

    def close(self, node: _Joint | _EndSite, line: int) -> None:
        """A block's ``}``: it must have had its OFFSET; a joint without CHANNELS gets none (warned)."""
        if node.offset is None:
            raise self.err(f"{self.describe(node)} has no OFFSET", line)
        if isinstance(node, _Joint) and node.channels is None:
            node.channels = ()
            self.warns.append(f"{self.describe(node)} has no CHANNELS line; read as 0 channels")

    def result(self, motion_line: int | None) -> tuple[list[_Joint], list[_EndSite], list[str]]:
        """Joints, end sites and warnings, once the lines up to MOTION (``motion_line``) are read."""
        end_line = motion_line if motion_line is not None else max(self.last_line, 1)
        where = "before MOTION" if motion_line is not None else "at the end of the file"
        if not self.seen_hierarchy:
            raise self.err("no HIERARCHY section", end_line)
        if self.pending is not None:
            raise self.err(f"expected '{{' after {self.describe(self.pending)} {where}", end_line)
        if self.stack:
            raise self.err(
                f"unbalanced braces: {self.describe(self.stack[-1])} is not closed {where} "
                f"({len(self.stack)} '}}' missing)",
                end_line,
            )
        if not self.joints:
            raise self.err("the HIERARCHY has no ROOT", end_line)
        if motion_line is None:
            raise self.err("no MOTION section", end_line)
        return self.joints, self.end_sites, self.warns


FORMAT = Format(
    name="bvh",
    extensions=(".bvh",),
    load=load_bvh,
    dumps=dumps_bvh,
    description="Biovision Hierarchy motion capture (reader and writer; Y- or Z-up, any unit)",
)

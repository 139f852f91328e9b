"""Xsens MVN Analyze MVNX (XML) exports: the 23-segment MVN body (reader).

Layout (FORMATS.md §2.3; namespaces and prefixes are ignored, only local names count)::

    <mvnx version><mvn version build/><comment/>
      <subject label frameRate segmentCount ...>
        <segments><segment label id><points><point label><pos_b>x y z</pos_b>...</segments>
        <sensors><sensor label/>...</sensors>
        <joints><joint label><connector1>Pelvis/jL5S1</connector1><connector2>L5/jL5S1</connector2>...
        <frames segmentCount ...><frame time index tc ms type><orientation>q0 q1 q2 q3 ...</orientation>
                                 <position>x y z ...</position>...</frame>...</frames>
      </subject></mvnx>

Some exports are a bare ``<frames>`` root without ``<segments>``: the segments are then the 23 of
:data:`MVN_SEGMENTS`, in that order. Frames are chosen by their ``type``: the calibration frames
(``identity``, ``tpose``, ``tpose-isb``, ``npose``) are kept apart, the ``normal`` ones (or frames
without a type) are the motion. The file is streamed through expat (the parser under ElementTree),
which gives every element's line for the errors and keeps memory to the numbers themselves.

Orientations ``q0..q3`` are (w, x, y, z), segment → global (Z up); positions are metres. MVN segment
frames are anatomically aligned (FORMATS.md §2.3): in MVN's ``identity`` pose every segment frame is
the global frame (x forward, y left, z up, the project's convention; general knowledge of MVN, not
checked on a real file), and the measured T-pose is close to it. The calibration
frame ``C`` (``calibration=``) becomes the rest pose of the returned Motion:

* global rotations ``G_i(t) = q_i(t) ⊗ q_i(C)⁻¹`` (the world-frame rotation since the calibration);
* offsets ``o_i = q_p(C) · d_i``, ``d_i`` the joint's position in the parent segment's frame (from
  the joints' points, ``pos_b``), so that forward kinematics gives back the file's positions;
* local rotations ``G_parent⁻¹ ⊗ G_i``; the root position is the Pelvis position.

``calibration="identity"`` (default; the identity frame, or the identity rotations if the file has
none) and ``None`` keep the MVN orientations as they are; ``"tpose"``/``"npose"``/``"tpose-isb"`` take
that measured pose as the rest pose; an int takes that normal frame.
"""

from __future__ import annotations

import math
import re
import xml.parsers.expat as expat
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError, MotionValueError
from ..motion import Motion
from ..rotations import quat_apply, quat_conjugate, quat_multiply
from ..skeleton import Skeleton
from .registry import Format

__all__ = [
    "CALIBRATION_TYPES",
    "FORMAT",
    "MVN_JOINTS",
    "MVN_PARENTS",
    "MVN_SEGMENTS",
    "load_mvnx",
    "parse_mvnx",
]

#: The 23 MVN segments (ids 0-22), in MVN order.
MVN_SEGMENTS: tuple[str, ...] = (
    "Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head",
    "RightShoulder", "RightUpperArm", "RightForeArm", "RightHand",
    "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand",
    "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToe",
    "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe",
)  # fmt: skip
#: Parent of each MVN segment (the Pelvis is the root): the MVN hierarchy.
MVN_PARENTS: dict[str, str | None] = {
    "Pelvis": None, "L5": "Pelvis", "L3": "L5", "T12": "L3", "T8": "T12", "Neck": "T8", "Head": "Neck",
    "RightShoulder": "T8", "RightUpperArm": "RightShoulder", "RightForeArm": "RightUpperArm",
    "RightHand": "RightForeArm", "LeftShoulder": "T8", "LeftUpperArm": "LeftShoulder",
    "LeftForeArm": "LeftUpperArm", "LeftHand": "LeftForeArm", "RightUpperLeg": "Pelvis",
    "RightLowerLeg": "RightUpperLeg", "RightFoot": "RightLowerLeg", "RightToe": "RightFoot",
    "LeftUpperLeg": "Pelvis", "LeftLowerLeg": "LeftUpperLeg", "LeftFoot": "LeftLowerLeg",
    "LeftToe": "LeftFoot",
}  # fmt: skip
#: The MVN joint (point label) at the proximal end of each non-root segment.
MVN_JOINTS: dict[str, str] = {
    "L5": "jL5S1", "L3": "jL4L3", "T12": "jL1T12", "T8": "jT9T8", "Neck": "jT1C7", "Head": "jC1Head",
    "RightShoulder": "jRightT4Shoulder", "RightUpperArm": "jRightShoulder", "RightForeArm": "jRightElbow",
    "RightHand": "jRightWrist", "LeftShoulder": "jLeftT4Shoulder", "LeftUpperArm": "jLeftShoulder",
    "LeftForeArm": "jLeftElbow", "LeftHand": "jLeftWrist", "RightUpperLeg": "jRightHip",
    "RightLowerLeg": "jRightKnee", "RightFoot": "jRightAnkle", "RightToe": "jRightBallFoot",
    "LeftUpperLeg": "jLeftHip", "LeftLowerLeg": "jLeftKnee", "LeftFoot": "jLeftAnkle",
    "LeftToe": "jLeftBallFoot",
}  # fmt: skip
CALIBRATION_TYPES = ("identity", "tpose", "tpose-isb", "npose")
#: Largest accepted | |q| - 1 | of a stored quaternion; inside it quaternions are renormalised.
UNIT_TOLERANCE = 1e-3
_NOT_NUMERIC = re.compile(r"[^0-9eE+\-. \t\r\n]", re.ASCII)
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_CONNECTORS = ("connector1", "connector2")
_CAPTURED = frozenset(("orientation", "position", "pos_b", "comment", *_CONNECTORS))
_BATCH = 512  # frames converted at once
_CHUNK = 1 << 20  # bytes fed to expat at once
Array = NDArray[np.float64]


def load_mvnx(
    path: str | Path, *, calibration: str | int | None = "identity", fps: float | None = None
) -> Motion:
    """Read an MVNX file.

    Parameters
    ----------
    path : str or Path
    calibration : {"identity", "tpose", "tpose-isb", "npose"}, int or None
        The pose taken as the rest pose (see the module notes): the first frame of that type, the
        normal frame of that index, or None for the MVN orientations as they are.
    fps : float, optional
        Frame rate [Hz], overriding the subject's ``frameRate`` (else the frames' ``time`` [ms]).

    Returns
    -------
    Motion
        One joint per segment (MVN names, MVN hierarchy), F = the normal frames; root positions
        (F, 3) [m] the Pelvis positions. ``metadata``: format, source, fps, mvnx/mvn versions,
        comment, subject attributes, segments, sensors, joints, ``frame_types`` (counts),
        calibration (type, frame, time, orientations), ``offsets_from``, warnings.

    Raises
    ------
    FormatError
        For a file that is not MVNX or is malformed, with the line and the element or field.
    MotionValueError
        For a bad option, or a calibration type the file does not hold.
    """
    p = Path(path)
    try:
        with open(p, "rb") as f:
            return _read(iter(lambda: f.read(_CHUNK), b""), p, calibration, fps)
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror or e}", path=p) from None


def parse_mvnx(
    data: str | bytes,
    *,
    path: str | Path | None = None,
    calibration: str | int | None = "identity",
    fps: float | None = None,
) -> Motion:
    """Parse MVNX text (pure); ``path`` only names the source. Options as for :func:`load_mvnx`."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    return _read([bytes(data)], path, calibration, fps)


def _read(chunks, path, calibration, fps) -> Motion:
    if not (
        calibration is None
        or calibration in CALIBRATION_TYPES
        or (isinstance(calibration, int | np.integer) and not isinstance(calibration, bool))
    ):
        raise MotionValueError(
            f"calibration must be one of {', '.join(CALIBRATION_TYPES)}, an int (a normal "
            f"frame) or None, got {calibration!r}"
        )
    if fps is not None and (
        isinstance(fps, bool) or not isinstance(fps, int | float) or not fps > 0 or not math.isfinite(fps)
    ):
        raise MotionValueError(f"fps must be a positive number [Hz], got {fps!r}")
    r = _Reader()
    try:
        try:
            seen = False
            for chunk in chunks:
                seen = seen or bool(chunk.strip())
                r.parser.Parse(chunk, False)
            r.parser.Parse(b"", True)
        except expat.ExpatError as e:
            if not seen:
                raise FormatError("empty file: not an MVNX file", line=1) from None
            reason = expat.ErrorString(e.code)
            raise FormatError(
                f"not well-formed XML: {reason} (column {e.offset + 1})", line=e.lineno
            ) from None
        except (LookupError, UnicodeError) as e:  # an XML declaration naming an unknown encoding
            raise FormatError(f"cannot decode the file: {e}", line=1) from None
        return _build(r, path, calibration, fps)
    except FormatError as e:
        raise (e.located(path) if path is not None else e) from None


class _Reader:
    """expat handlers collecting what the Motion needs; the frame numbers are converted in batches."""

    def __init__(self) -> None:
        p = expat.ParserCreate(namespace_separator=" ")
        p.buffer_text = True
        p.buffer_size = 1 << 16
        p.StartElementHandler, p.EndElementHandler = self.start, self.end
        self.parser = p
        self.stack: list[str] = []
        self.text: list[str] | None = None
        self.info: dict[str, Any] = {"root": None, "mvnx": {}, "mvn": {}, "subject": {}, "comment": None}
        self.segments: list[tuple[str, int]] = []
        self.points: dict[str, dict[str, Array]] = {}
        self.joints: list[dict[str, Any]] = []
        self.sensors: list[str] = []
        self.has_segments = False
        self.frames_attrs: dict[str, str] = {}
        self.types: Counter[str] = Counter()
        self.cal: dict[str, dict[str, Any]] = {}  # first frame of each calibration type
        self.frame: dict[str, Any] | None = None
        self.point: str | None = None
        self.ori: list[Array] = []
        self.pos: list[Array] = []
        self.lines: list[int] = []
        self.times: list[float] = []
        self.pending: list[tuple[list[str], list[str], int, int]] = []
        self.index = 0  # frames seen, of any type
        self.names: list[str] | None = None

    def fail(self, reason: str, field: str | None = None) -> FormatError:
        return FormatError(reason, line=self.parser.CurrentLineNumber, field=field)

    def capture(self) -> None:
        """Collect the character data of the element just opened (the handler is only set meanwhile)."""
        self.text = []
        self.parser.CharacterDataHandler = self.text.append

    def start(self, tag: str, attrs: dict[str, str]) -> None:
        name = tag[tag.rfind(" ") + 1 :]
        stack = self.stack
        if not stack:
            if name not in ("mvnx", "frames"):
                raise self.fail(f"not an MVNX file: the root element is <{name}>, not <mvnx>")
            self.info["root"] = name
            parent = None
        else:
            parent = stack[-1]
        stack.append(name)
        if parent == "frame":  # the hot path: a frame's children, most of them skipped
            if (name == "orientation" or name == "position") and self.frame is not None:
                self.capture()
                self.frame[name + "_line"] = self.parser.CurrentLineNumber
            return
        local = {k.rpartition(" ")[2]: v for k, v in attrs.items()}
        if name == "frame" and parent == "frames":
            self.frame = {
                "attrs": local,
                "line": self.parser.CurrentLineNumber,
                "orientation": None,
                "position": None,
            }
        elif (
            (name == "pos_b" and parent == "point")
            or (name in _CONNECTORS and parent == "joint")
            or (name == "comment")
        ):
            self.capture()
        elif name == "segment" and parent == "segments":
            label = local.get("label", "").strip()
            if not label:
                raise self.fail("a <segment> without a label", "segment.label")
            if label in self.points:
                raise self.fail(f"segment {label!r} appears twice", "segment.label")
            self.segments.append((label, self.parser.CurrentLineNumber))
            self.points[label] = {}
        elif name == "point" and parent == "points" and self.segments:
            self.point = local.get("label", "").strip()
        elif name == "joint" and parent == "joints":
            self.joints.append({"label": local.get("label", ""), "line": self.parser.CurrentLineNumber})
        elif name == "sensor" and parent == "sensors":
            self.sensors.append(local.get("label", ""))
        elif name in ("subject", "mvn") or (name == "mvnx" and parent is None):
            self.info[name].update(local)
        elif name == "segments":
            self.has_segments = True
        elif name == "frames":
            self.frames_attrs = local

    def end(self, tag: str) -> None:
        name = self.stack.pop()
        if self.text is not None:
            if name not in _CAPTURED:
                return  # an element inside a captured one
            text, self.text = "".join(self.text), None
            self.parser.CharacterDataHandler = None
            if name == "orientation" or name == "position":
                if self.frame is not None:
                    self.frame[name] = text
            elif name == "pos_b":
                if self.point and self.segments:
                    field = f"{self.point}.pos_b"
                    self.points[self.segments[-1][0]][self.point] = _vector(text, self.fail, field)
            elif name == "comment":
                self.info["comment"] = text.strip()
            elif self.joints:
                self.joints[-1][name] = text.strip()
        elif name == "frame" and self.frame is not None and self.stack and self.stack[-1] == "frames":
            self.end_frame(self.frame)
            self.frame = None
        elif name == "frames":
            self.flush()

    def segment_names(self) -> list[str]:
        if self.has_segments:
            if not self.segments:
                raise self.fail("<segments> holds no <segment>", "segments")
            return [s for s, _ in self.segments]
        count = self.frames_attrs.get("segmentCount", "23").strip()
        if count != "23":
            raise self.fail(
                f"no <segments> and segmentCount={count!r}: only the 23 MVN segments can be named",
                "segmentCount",
            )
        return list(MVN_SEGMENTS)

    def end_frame(self, f: dict[str, Any]) -> None:
        kind = f["attrs"].get("type", "normal").strip() or "normal"
        self.types[kind] += 1
        self.index += 1
        if self.names is None:
            self.names = self.segment_names()
        n = len(self.names)
        tokens, lines = {}, {}
        for key, width in (("orientation", 4), ("position", 3)):
            text = f[key]
            line = lines[key] = f.get(key + "_line", f["line"])
            if text is None:
                if key == "position" and kind != "normal":
                    continue
                raise FormatError(f"a {kind} frame without <{key}>", line=f["line"], field=key)
            if _NOT_NUMERIC.search(text):
                _diagnose(text.split(), self.names, width, line, key)
            tok = text.split()
            if len(tok) != width * n:
                raise FormatError(
                    f"<{key}> holds {len(tok)} numbers; {n} segments need {width * n}", line=line, field=key
                )
            tokens[key] = tok
        if kind == "normal":
            self.pending.append(
                (tokens["orientation"], tokens["position"], lines["orientation"], lines["position"])
            )
            try:
                self.times.append(float(f["attrs"].get("time", "nan")))
            except ValueError:
                self.times.append(math.nan)
            if len(self.pending) >= _BATCH:
                self.flush()
        elif kind not in self.cal:
            pos = tokens.get("position")
            self.cal[kind] = {
                "line": lines["orientation"],
                "index": self.index - 1,
                "time": f["attrs"].get("time"),
                "orientation": _numbers([tokens["orientation"]], self.names, 4, [lines["orientation"]]),
                "position": None if pos is None else _numbers([pos], self.names, 3, [lines["position"]]),
            }

    def flush(self) -> None:
        if not self.pending:
            return
        o_tok, p_tok, o_lines, p_lines = zip(*self.pending, strict=True)
        self.ori.append(_numbers(o_tok, self.names, 4, o_lines))
        self.pos.append(_numbers(p_tok, self.names, 3, p_lines))
        self.lines.extend(o_lines)
        self.pending = []


def _vector(text: str, fail, field: str) -> Array:
    tok = text.split()
    if (
        len(tok) != 3
        or not all(_NUMBER.fullmatch(t) for t in tok)
        or not all(math.isfinite(float(t)) for t in tok)
    ):
        raise fail(f"expected 3 finite numbers, found {text.strip()[:40]!r}", field)
    return np.array(tok, dtype=np.float64)


def _numbers(frames: list[list[str]], names, width: int, lines: list[int]) -> Array:
    """(B, S, width) floats from B frames of checked token counts; FormatError naming frame and segment."""
    flat = [t for tok in frames for t in tok]
    try:
        v = np.array(flat, dtype=np.float64)
    except ValueError:
        v = None
    if v is None or not np.isfinite(v).all():
        for tok, line in zip(frames, lines, strict=True):
            _diagnose(tok, names, width, line, "orientation" if width == 4 else "position")
        raise FormatError("the numbers cannot be read", line=lines[0])  # pragma: no cover
    return v.reshape(len(frames), len(names), width)


def _diagnose(tok: list[str], names, width: int, line: int, key: str) -> None:
    comp = "wxyz" if width == 4 else "xyz"
    for k, t in enumerate(tok):
        ok = _NUMBER.fullmatch(t) is not None
        if not ok or not math.isfinite(float(t)):
            seg = names[k // width] if k // width < len(names) else f"value {k + 1}"
            what = "not a finite number" if ok or t.lower().lstrip("+-") in ("nan", "inf") else "not a number"
            raise FormatError(f"{t[:30]!r} is {what}", line=line, field=f"{key}.{seg}.{comp[k % width]}")


# --- from the parsed file to a Motion ----------------------------------------------------------


def _build(r: _Reader, path, calibration, fps) -> Motion:
    if r.info["root"] is None:
        raise FormatError("not an MVNX file (no root element)", line=1)
    r.flush()
    if not r.ori:
        types = ", ".join(f"{k} ({v})" for k, v in r.types.items()) or "none"
        raise FormatError(
            f"no normal (motion) frames; frame types found: {types}",
            line=r.parser.CurrentLineNumber,
            field="frame.type",
        )
    names = r.names
    q = np.concatenate(r.ori)
    pos = np.concatenate(r.pos)
    lines = np.asarray(r.lines)
    warnings: list[str] = []
    q = _unit(q, names, lines, warnings)
    for c in r.cal.values():
        c["orientation"] = _unit(c["orientation"], names, np.array([c["line"]]), warnings)
    n, s = q.shape[:2]

    rate, rate_source = _rate(fps, r, warnings)
    parents, order, where = _hierarchy(names, r, warnings)
    # calibration: q(C) per segment, and the frame whose positions give offsets when no points do
    cal_info: dict[str, Any] = {"type": calibration}
    if calibration is None or (calibration == "identity" and "identity" not in r.cal):
        qc = np.tile([1.0, 0.0, 0.0, 0.0], (s, 1))
        cal_info.update(frame=None, time_ms=None)
    elif isinstance(calibration, str):
        if calibration not in r.cal:
            have = ", ".join(sorted(r.cal)) or "none"
            raise MotionValueError(f"the file has no {calibration!r} frame (calibration frames: {have})")
        c = r.cal[calibration]
        qc = c["orientation"][0]
        cal_info.update(frame=c["index"], time_ms=c["time"])
    else:
        if not -n <= calibration < n:
            raise MotionValueError(f"calibration frame {calibration} is out of range for {n} normal frames")
        qc = q[int(calibration) % n]
        cal_info.update(type="normal", frame=int(calibration) % n)
    cal_info["orientations_wxyz"] = qc.tolist()
    ref = next(
        (
            c
            for k in (calibration, *CALIBRATION_TYPES)
            if isinstance(k, str) and (c := r.cal.get(k)) and c["position"] is not None
        ),
        None,
    )
    ref_q, ref_p = (ref["orientation"][0], ref["position"][0]) if ref else (q[0], pos[0])

    d, sources = _joint_vectors(names, parents, r, ref_q, ref_p)
    offsets = np.zeros((s, 3))
    kids = parents >= 0
    offsets[kids] = quat_apply(qc[parents[kids]], d[kids])
    offsets[~kids] = ref_p[~kids]
    ends_p, ends_o = _end_sites(names, parents, r, qc)

    glob = quat_multiply(q, quat_conjugate(qc)[None])
    local = glob.copy()
    local[:, kids] = quat_multiply(quat_conjugate(glob[:, parents[kids]]), glob[:, kids])
    inv = np.argsort(order)  # file index -> skeleton index
    sk = Skeleton(
        tuple(names[i] for i in order),
        np.where(parents[order] >= 0, inv[parents[order]], -1),
        offsets[order],
        inv[ends_p],
        ends_o,
    )
    meta = {
        "format": "mvnx",
        "source": None if path is None else str(path),
        "fps": rate,
        "fps_source": rate_source,
        "mvnx_version": r.info["mvnx"].get("version"),
        "mvn": dict(r.info["mvn"]),
        "comment": r.info["comment"],
        "subject": dict(r.info["subject"]),
        "segments": list(names),
        "sensors": list(r.sensors),
        "joints": [j["label"] for j in r.joints],
        "frame_types": dict(r.types),
        "calibration": cal_info,
        "offsets_from": {names[i]: sources[i] for i in range(s) if parents[i] >= 0},
        "parents_from": where,
        "time_ms_first": None if not math.isfinite(r.times[0]) else r.times[0],
        "warnings": warnings,
    }
    return Motion(sk, rate, pos[:, order[0]], local[:, order], metadata=meta)


def _unit(q: Array, names, lines, warnings: list[str]) -> Array:
    norm = np.linalg.norm(q, axis=-1)
    bad = ~(np.abs(norm - 1.0) <= UNIT_TOLERANCE)
    if bad.any():
        f, k = (int(i) for i in np.argwhere(bad)[0])
        raise FormatError(
            f"the quaternion of {names[k]} has norm {norm[f, k]:.6g}, not 1",
            line=int(lines[f]),
            field=f"orientation.{names[k]}",
        )
    worst = float(np.abs(norm - 1.0).max())
    if worst > 1e-6:
        warnings.append(f"quaternion norms deviate from 1 by up to {worst:.2g}; renormalised")
    return q / norm[..., None]


def _rate(fps, r: _Reader, warnings: list[str]) -> tuple[float, str]:
    if fps is not None:
        return float(fps), "option"
    value = r.info["subject"].get("frameRate")
    if value is not None:
        try:
            rate = float(value)
        except ValueError:
            rate = math.nan
        if math.isfinite(rate) and rate > 0:
            return rate, "frameRate"
        warnings.append(f"subject frameRate={value!r} is not a rate; taken from the frame times")
    t = np.asarray(r.times)
    dt = np.diff(t[np.isfinite(t)])
    if dt.size and np.median(dt) > 0:
        return 1000.0 / float(np.median(dt)), "time"
    raise FormatError(
        "no frame rate: no subject frameRate and no frame times (ms); pass fps=...", line=1, field="frameRate"
    )


def _hierarchy(names: list[str], r: _Reader, warnings):
    """Parent file index of each segment, a topological order, and where each parent came from."""
    index = {n: i for i, n in enumerate(names)}
    by_child = {}
    for j in r.joints:
        a, b = j.get("connector1", "").partition("/")[0], j.get("connector2", "").partition("/")[0]
        if a in index and b in index:
            by_child.setdefault(b, a)
    parents = np.full(len(names), -1)
    where = {}
    for i, n in enumerate(names):
        p = MVN_PARENTS.get(n, by_child.get(n))
        if n in MVN_PARENTS:
            while p is not None and p not in index:  # a segment the file lacks: its parent's
                p = MVN_PARENTS[p]
            where[n] = "mvn"
        elif p is not None:
            where[n] = "joints"
        else:
            where[n] = "root"
            warnings.append(f"segment {n!r} is not an MVN segment and no joint connects it: made a root")
        parents[i] = -1 if p is None else index[p]
    order: list[int] = []
    placed = np.zeros(len(names), bool)
    for i in sorted(range(len(names)), key=lambda i: (names[i] != "Pelvis", i)):
        chain = []  # i and its ancestors not yet placed, walked up without recursion
        k = i
        while k >= 0 and not placed[k]:
            if k in chain:
                line = r.segments[k][1] if r.segments else 1
                raise FormatError(
                    f"the joints connect segment {names[k]!r} in a loop", line=line, field="joints"
                )
            chain.append(k)
            k = int(parents[k])
        for k in reversed(chain):
            placed[k] = True
            order.append(k)
    return parents, np.array(order), where


def _joint_vectors(names, parents, r: _Reader, ref_q, ref_p) -> tuple[Array, list[str]]:
    """Each joint's position in its parent segment's frame (S, 3), and where it came from."""
    d = np.zeros((len(names), 3))
    sources = [""] * len(names)
    links = {}
    for j in r.joints:
        (a, _, pa), (b, _, pb) = (j.get(k, "").partition("/") for k in ("connector1", "connector2"))
        links[(a, b)] = (pa, pb)
    for i, n in enumerate(names):
        p = int(parents[i])
        if p < 0:
            continue
        pn = names[p]
        pp, cp = r.points.get(pn, {}), r.points.get(n, {})
        pa, pb = links.get((pn, n), (None, None))
        if pa in pp and pb in cp:
            d[i], sources[i] = pp[pa] - cp[pb], "joints"
            continue
        shared = [k for k in (MVN_JOINTS.get(n), *sorted(pp)) if k in pp and k in cp]
        if shared:
            d[i], sources[i] = pp[shared[0]] - cp[shared[0]], "points"
            continue
        d[i] = quat_apply(quat_conjugate(ref_q[p]), ref_p[i] - ref_p[p])
        sources[i] = "positions"
    return d, sources


def _end_sites(names, parents, r: _Reader, qc) -> tuple[NDArray[np.int64], Array]:
    """End sites of leaf segments: their point farthest from the origin (over 1 cm), as at rest."""
    ep, eo = [], []
    for i, n in enumerate(names):
        if (parents == i).any() or not r.points.get(n):
            continue
        pts = np.array(list(r.points[n].values()))
        far = int(np.argmax(np.linalg.norm(pts, axis=1)))
        if np.linalg.norm(pts[far]) > 0.01:
            ep.append(i)
            eo.append(quat_apply(qc[i], pts[far]))
    return np.array(ep, dtype=np.int64), np.array(eo, dtype=np.float64).reshape(-1, 3)


def _sniff(head: bytes) -> bool:
    return b"<mvnx" in head or (b"<frames" in head and b"<frame " in head)


FORMAT = Format(
    name="mvnx",
    extensions=(".mvnx",),
    load=load_mvnx,
    sniff=_sniff,
    description="Xsens MVN Analyze MVNX (XML): 23-segment orientations and positions",
)

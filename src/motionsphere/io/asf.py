"""ASF files (Acclaim skeletons; the CMU motion-capture database) as written: :func:`parse_asf`.

The text is read line by line into an :class:`AsfFile` that keeps the file's units, axes and angle
unit; :mod:`.asfamc` turns it into a skeleton and reads the AMC motions on it. Every malformed line
raises a FormatError naming its line (and the field where there is one); entries the reader does not
know are ignored with a warning.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import FormatError

__all__ = ["AsfBone", "AsfFile", "parse_asf"]

_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z", re.ASCII)
_INF = re.compile(r"[+-]?inf(?:inity)?\Z", re.IGNORECASE)
_LIMIT = re.compile(r"\(\s*(\S+)\s+(\S+)\s*\)")
_ROT_DOF = ("rx", "ry", "rz")
_ROOT_CHANNELS = {"TX", "TY", "TZ", "RX", "RY", "RZ"}
_BONE_KEYS = {"id", "name", "direction", "length", "axis", "dof", "limits", "bodymass", "cofmass"}


@dataclass(frozen=True)
class AsfBone:
    """One ``begin … end`` block of ``:bonedata``, as in the file (its units, axes and angle unit)."""

    name: str
    id: str | None
    direction: tuple[float, float, float]
    length: float
    axis: tuple[float, float, float]
    axis_order: str
    dof: tuple[str, ...]
    limits: tuple[tuple[float, float], ...]
    line: int


@dataclass(frozen=True)
class AsfFile:
    """A parsed ASF: units, root, bones, ``hierarchy`` (parent -> children, file order), warnings."""

    name: str
    length_scale: float
    angle_unit: str
    root_order: tuple[str, ...]
    root_axis: str
    root_position: tuple[float, float, float]
    root_orientation: tuple[float, float, float]
    bones: tuple[AsfBone, ...]
    hierarchy: Mapping[str, tuple[str, ...]]
    warnings: tuple[str, ...]
    path: str | None = None


def parse_asf(text: str, *, path: str | Path | None = None) -> AsfFile:
    """Parse the text of an ASF file; ``path`` only names it in messages. Raises FormatError."""
    lines = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n").split("\n")
    reader = _AsfReader(path)
    for i, raw in enumerate(lines, start=1):
        s = raw.split("#", 1)[0].strip()
        if s:
            reader.line = i
            reader.read(s)
    reader.line = len(lines)
    return reader.result()


class _AsfReader:
    """One ASF parse, line by line: the section being read, the open bone block, what is read so far.

    ``line`` is the 1-based number of the line being read; every error names it.
    """

    def __init__(self, path: str | Path | None) -> None:
        self.path = path
        self.line = 0
        self.warns: list[str] = []
        self.info: dict[str, Any] = {"name": "", "length": 1.0, "angle": "deg", "order": None, "axis": "XYZ",
                                     "position": (0.0, 0.0, 0.0), "orientation": (0.0, 0.0, 0.0)}  # fmt: skip
        self.bones: list[dict[str, Any]] = []
        self.hierarchy: dict[str, tuple[str, ...]] = {}
        self.hier_lines: dict[str, int] = {}
        self.section: str | None = None
        self.bone: dict[str, Any] | None = None  # the open begin … end block
        self.hier = "none"  # the :hierarchy block: "none", "open" or "closed"
        self.seen: set[str] = set()

    def err(self, reason: str, field: str | None = None) -> FormatError:
        return FormatError(reason, path=self.path, line=self.line, field=field)

    def num(self, tok: str, what: str, allow_inf: bool = False) -> float:
        if (_NUM.match(tok) and math.isfinite(float(tok))) or (allow_inf and _INF.match(tok)):
            return float(tok)
        raise self.err(f"{what} is not a finite number: {tok[:40]!r}", what)

    def nums(self, toks: list[str], n: int, what: str) -> tuple[float, ...]:
        if len(toks) != n:
            raise self.err(f"{what} needs {n} numbers, got {len(toks)}", what)
        return tuple(self.num(t, what) for t in toks)

    def read(self, s: str) -> None:
        """One line without its comment (not blank): a section keyword or an entry of the section."""
        if "\0" in s:
            raise self.err("binary data (NUL byte), not an ASF text file")
        toks = s.split()
        key = toks[0].lower()
        if key.startswith(":"):
            self.start_section(s, toks, key)
        elif self.section is None:
            raise self.err(f"an ASF file starts with a ':' section keyword, found {s[:40]!r}")
        elif self.section == ":units":
            self.units_entry(s, toks, key)
        elif self.section == ":root":
            self.root_entry(s, toks, key)
        elif self.section == ":bonedata":
            self.bonedata_entry(s, toks, key)
        elif self.section == ":hierarchy":
            self.hierarchy_entry(s, toks, key)

    def start_section(self, s: str, toks: list[str], key: str) -> None:
        """A ``:keyword`` line: the section that the next lines belong to."""
        if self.bone is not None:
            raise self.err(f"{toks[0]} inside the bone block of line {self.bone['line']} ('end' missing)")
        if key in self.seen and key != ":documentation":
            raise self.err(f"a second {toks[0]} section")
        self.section = key
        self.seen.add(key)
        if key == ":name":
            self.info["name"] = s[len(toks[0]) :].strip()
        elif key not in (":version", ":units", ":documentation", ":root", ":bonedata", ":hierarchy"):
            self.warns.append(f"line {self.line}: unknown section {toks[0]} ignored")

    def units_entry(self, s: str, toks: list[str], key: str) -> None:
        """``length`` (a positive scale: inches = value / length) and ``angle`` (deg or rad) of ``:units``."""
        if key == "length" and len(toks) == 2:
            self.info["length"] = self.num(toks[1], "length")
            if self.info["length"] <= 0:
                raise self.err("units length must be positive", "length")
        elif key == "angle" and len(toks) == 2 and toks[1].lower() in ("deg", "rad"):
            self.info["angle"] = toks[1].lower()
        elif key == "angle":
            raise self.err(f"angle unit must be deg or rad, got {s[5:].strip()[:20]!r}", "angle")
        elif key != "mass":
            self.warns.append(f"line {self.line}: unknown :units entry {s[:40]!r} ignored")

    def root_entry(self, s: str, toks: list[str], key: str) -> None:
        """``order``, ``axis``, ``position`` and ``orientation`` of ``:root``."""
        if key == "order":
            order = tuple(t.upper() for t in toks[1:])
            if not order or not set(order) <= _ROOT_CHANNELS or len(set(order)) != len(order):
                raise self.err(f"root order must list distinct TX TY TZ RX RY RZ, got {s[6:].strip()!r}", key)
            self.info["order"] = order
        elif key == "axis":
            self.info["axis"] = _order(toks[1:], self.path, self.line)
        elif key in ("position", "orientation"):
            self.info[key] = self.nums(toks[1:], 3, key)
        else:
            self.warns.append(f"line {self.line}: unknown :root entry {s[:40]!r} ignored")

    def bonedata_entry(self, s: str, toks: list[str], key: str) -> None:
        """A line of ``:bonedata``: ``begin``/``end`` of a bone block, or one of the block's entries."""
        bone = self.bone
        if key in ("begin", "end") and len(toks) == 1:
            if (bone is None) == (key == "end"):
                raise self.err(f"'{key}' " + ("without 'begin'" if key == "end" else
                               f"inside the bone block of line {bone['line']}"))  # fmt: skip
            if key == "end":
                self.bones.append(_finish_bone(bone, self.line, self.path, self.warns))
            self.bone = {"line": self.line, "limits": []} if key == "begin" else None
        elif bone is None:
            raise self.err(f"bone data outside a begin … end block: {s[:40]!r}")
        elif key == "limits" or key.startswith("("):
            self.limits_entry(s, key, bone)
        elif key in _BONE_KEYS and key in bone:
            raise self.err(f"a second '{key}' in the bone block of line {bone['line']}", key)
        elif key == "name" or key == "id":
            if len(toks) != 2:
                raise self.err(f"{key} is one word", key)
            bone[key] = toks[1]
        elif key == "direction":
            bone[key] = self.nums(toks[1:], 3, key)
        elif key == "axis":
            bone[key] = self.nums(toks[1:4], 3, key)
            bone["axis_order"] = _order(toks[4:], self.path, self.line)
        elif key == "length":
            bone["length"] = self.nums(toks[1:], 1, key)[0]
            if bone["length"] < 0:
                raise self.err("length must not be negative", key)
        elif key == "dof":
            dof = tuple(t.lower() for t in toks[1:])
            if not set(dof) <= set(_ROT_DOF) or len(set(dof)) != len(dof):
                raise self.err(f"dof must be distinct rx ry rz (translation and length dof tx ty tz l are "
                               f"not supported), got {s[3:].strip()[:40]!r}", key)  # fmt: skip
            bone["dof"] = dof
        elif key not in _BONE_KEYS:
            self.warns.append(f"line {self.line}: unknown bone entry {s[:40]!r} ignored")

    def limits_entry(self, s: str, key: str, bone: dict[str, Any]) -> None:
        """``limits (lo hi) …`` or a continuation line ``(lo hi)``: the dof's bounds, in the file's unit."""
        rest = s[6:] if key == "limits" else s
        pairs = _LIMIT.findall(rest)
        if not pairs or _LIMIT.sub("", rest).strip():
            raise self.err(f"limits are '(lo hi)' pairs, got {rest.strip()[:40]!r}", "limits")
        for lo, hi in pairs:
            if self.num(lo, "limits", True) > self.num(hi, "limits", True):
                raise self.err(f"limit ({lo} {hi}) has lo > hi", "limits")
            bone["limits"].append((float(lo), float(hi), self.line))

    def hierarchy_entry(self, s: str, toks: list[str], key: str) -> None:
        """A line of ``:hierarchy``: ``begin``, ``end``, or a parent followed by its children."""
        if (key, self.hier) in (("begin", "none"), ("end", "open")):
            self.hier = "open" if key == "begin" else "closed"
        elif self.hier != "open":
            raise self.err(f"hierarchy lines go between 'begin' and 'end', found {s[:40]!r}")
        elif toks[0] in self.hierarchy:
            first = self.hier_lines[toks[0]]
            raise self.err(f"{toks[0]!r} is listed as a parent twice (first at line {first})")
        else:
            self.hierarchy[toks[0]], self.hier_lines[toks[0]] = tuple(toks[1:]), self.line

    def result(self) -> AsfFile:
        """The AsfFile, once the last line is read (``line`` is then the file's last line)."""
        if self.bone is not None:
            raise self.err(f"the file ends inside the bone block of line {self.bone['line']} ('end' missing)")
        if self.hier != "closed":
            raise self.err("no :hierarchy section" if self.hier == "none" else
                           "the :hierarchy section has no 'end'")  # fmt: skip
        info, path = self.info, self.path
        if info["order"] is None:
            info["order"] = ("TX", "TY", "TZ", "RX", "RY", "RZ")
            self.warns.append("the :root section has no order; assumed TX TY TZ RX RY RZ")
        parsed = tuple(
            AsfBone(b["name"], b.get("id"), b["direction"], b["length"], b["axis"], b["axis_order"], b["dof"],
                    tuple(b["limits"]), b["line"])
            for b in self.bones
        )  # fmt: skip
        _check_hierarchy(parsed, self.hierarchy, self.hier_lines, path)
        return AsfFile(info["name"], info["length"], info["angle"], info["order"], info["axis"],
                       info["position"], info["orientation"], parsed, self.hierarchy, tuple(self.warns),
                       None if path is None else str(path))  # fmt: skip


def _order(toks: list[str], path, i: int) -> str:
    if len(toks) != 1 or sorted(toks[0].upper()) != ["X", "Y", "Z"]:
        raise FormatError(f"expected an axis order such as XYZ, got {' '.join(toks)!r}", path=path, line=i)
    return toks[0].upper()


def _finish_bone(b: dict[str, Any], i: int, path, warns: list[str]) -> dict[str, Any]:
    for key in ("name", "direction", "length"):
        if key not in b:
            raise FormatError(f"the bone block of line {b['line']} has no {key}", path=path, line=i,
                              field=key)  # fmt: skip
    name, norm = b["name"], math.sqrt(sum(c * c for c in b["direction"]))
    if name.lower() == "root" or norm < 1e-12:
        what = "cannot be called 'root'" if norm >= 1e-12 else f"{name!r} has a zero direction"
        raise FormatError(f"a bone {what}", path=path, line=b["line"])
    if abs(norm - 1.0) > 1e-3:
        warns.append(f"bone {name!r}: direction of length {norm:.6g} normalised")
    b["direction"] = tuple(c / norm for c in b["direction"])
    if "axis" not in b:
        b["axis"], b["axis_order"] = (0.0, 0.0, 0.0), "XYZ"
        warns.append(f"bone {name!r} has no axis; assumed 0 0 0 XYZ")
    b.setdefault("dof", ())
    if not b["limits"]:
        b["limits"] = [(-math.inf, math.inf, i)] * len(b["dof"])
    if len(b["limits"]) != len(b["dof"]):
        raise FormatError(f"bone {name!r} has {len(b['dof'])} dof but {len(b['limits'])} limits",
                          path=path, line=b["limits"][-1][2], field="limits")  # fmt: skip
    b["limits"] = [(lo, hi) for lo, hi, _ in b["limits"]]
    return b


def _check_hierarchy(bones, hierarchy, hier_lines, path) -> None:
    names: dict[str, AsfBone] = {}
    for b in bones:
        if b.name in names:
            raise FormatError(f"bone {b.name!r} is defined twice", path=path, line=b.line, field="name")
        names[b.name] = b
    parent_of: dict[str, str] = {}
    for parent, kids in hierarchy.items():
        if parent in kids:
            raise FormatError(f"bone {parent!r} is listed as its own child in :hierarchy", path=path,
                              line=hier_lines[parent])  # fmt: skip
        for k in (parent, *kids):
            if k not in names and (k != "root" or k in kids):
                raise FormatError(f"unknown bone {k!r} in :hierarchy", path=path, line=hier_lines[parent])
            if k in parent_of and k != parent:
                raise FormatError(f"bone {k!r} has two parents ({parent_of[k]!r} and {parent!r})",
                                  path=path, line=hier_lines[parent])  # fmt: skip
        parent_of.update((k, parent) for k in kids)
    missing = set(names) - set(_dfs(hierarchy))
    if missing:
        b = min((names[n] for n in missing), key=lambda b: b.line)
        raise FormatError(f"bone {b.name!r} is not connected to the root in :hierarchy", path=path,
                          line=b.line)  # fmt: skip


def _dfs(hierarchy: Mapping[str, tuple[str, ...]]) -> list[str]:
    """Bones depth first from the root, each once (a cycle cannot make it loop)."""
    order, stack, seen = [], ["root"], set()
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        order.append(n)
        stack.extend(reversed(hierarchy.get(n, ())))
    return order

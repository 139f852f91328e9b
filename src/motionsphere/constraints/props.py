"""External props: target spheres, bars, boxes and the ground, as frozen, validated, serialisable values.

A prop is a rigid shape fixed in the world (Z up, metres). Every prop has an ``id`` (unique within
a scene: reports and the editor key on it) and a ``kind``. ``to_dict()`` gives the JSON/YAML form that
scenario files and the editor store; :func:`prop_from_dict` reads it back, validated: a negative
radius, a NaN centre or an unknown kind raise :class:`~motionsphere.errors.MotionValueError`.

Shapes
------
* :class:`Sphere` — a target: centre and radius.
* :class:`Bar` — a capsule of any orientation (a bar, a pole, a rail): two end points and a radius.
* :class:`Box` — an oriented box: centre, half extents along its local axes, and its orientation
  (a unit quaternion, wxyz).
* :class:`Ground` — the horizontal plane ``z = height``; the body stays above it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import MISSING, dataclass, fields
from typing import Any, ClassVar

from ..errors import MotionValueError

__all__ = ["PROP_KINDS", "Bar", "Box", "Ground", "Prop", "Sphere", "check_props", "prop_from_dict"]

Vec3 = tuple[float, float, float]


def _id(value: Any, kind: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise MotionValueError(f"a {kind}'s id must be a non-empty string, got {value!r}")
    return value


def _vec(value: Any, n: int, what: str) -> tuple[float, ...]:
    try:
        items = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise MotionValueError(f"{what} must be {n} numbers, got {value!r}") from None
    if len(items) != n:
        raise MotionValueError(f"{what} must be {n} numbers, got {len(items)}: {value!r}")
    if not all(math.isfinite(x) for x in items):
        raise MotionValueError(f"{what} must be finite, got {list(items)}")
    return items


def _positive(value: Any, what: str, *, zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MotionValueError(f"{what} must be a number [m], got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero):
        raise MotionValueError(f"{what} must be a finite number {'>=' if zero else '>'} 0 [m], got {value!r}")
    return v


class _PropBase:
    kind: ClassVar[str]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: ``{"kind": ..., "id": ..., <fields>}``, tuples as lists."""
        out: dict[str, Any] = {"kind": self.kind}
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class Sphere(_PropBase):
    """A target sphere.

    Parameters
    ----------
    id : str
    center : (3,) floats [m]
    radius : float [m], > 0
    """

    id: str
    center: Vec3
    radius: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _id(self.id, "sphere"))
        object.__setattr__(self, "center", _vec(self.center, 3, f"sphere {self.id!r} center"))
        object.__setattr__(self, "radius", _positive(self.radius, f"sphere {self.id!r} radius"))


@dataclass(frozen=True)
class Bar(_PropBase):
    """A bar: a capsule from ``start`` to ``end`` (any orientation; equal ends make a sphere).

    Parameters
    ----------
    id : str
    start, end : (3,) floats [m]
    radius : float [m], > 0
    """

    id: str
    start: Vec3
    end: Vec3
    radius: float
    kind: ClassVar[str] = "bar"

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _id(self.id, "bar"))
        object.__setattr__(self, "start", _vec(self.start, 3, f"bar {self.id!r} start"))
        object.__setattr__(self, "end", _vec(self.end, 3, f"bar {self.id!r} end"))
        object.__setattr__(self, "radius", _positive(self.radius, f"bar {self.id!r} radius"))

    @classmethod
    def vertical(cls, id: str, x: float, y: float, z0: float, z1: float, radius: float) -> Bar:
        """A vertical bar at ``(x, y)`` from height ``z0`` to ``z1`` [m]."""
        return cls(id, (x, y, z0), (x, y, z1), radius)


@dataclass(frozen=True)
class Box(_PropBase):
    """An oriented box.

    Parameters
    ----------
    id : str
    center : (3,) floats [m]
    half_extents : (3,) floats [m], each >= 0 (half the size along the box's local x, y, z)
    rotation_wxyz : (4,) floats
        Orientation of the box's axes in the world; normalised here (zero or NaN rejected).
    """

    id: str
    center: Vec3
    half_extents: Vec3
    rotation_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _id(self.id, "box"))
        object.__setattr__(self, "center", _vec(self.center, 3, f"box {self.id!r} center"))
        h = _vec(self.half_extents, 3, f"box {self.id!r} half_extents")
        for x in h:
            _positive(x, f"box {self.id!r} half_extents", zero=True)
        if max(h) <= 0:
            raise MotionValueError(f"box {self.id!r} has no size: half_extents {list(h)}")
        object.__setattr__(self, "half_extents", h)
        q = _vec(self.rotation_wxyz, 4, f"box {self.id!r} rotation_wxyz")
        n = math.sqrt(sum(x * x for x in q))
        if n < 1e-9:
            raise MotionValueError(
                f"box {self.id!r} rotation_wxyz must be a non-zero quaternion, got {list(q)}"
            )
        object.__setattr__(self, "rotation_wxyz", tuple(x / n for x in q))


@dataclass(frozen=True)
class Ground(_PropBase):
    """The ground: the horizontal plane ``z = height`` [m]; bodies belong above it."""

    id: str = "ground"
    height: float = 0.0
    kind: ClassVar[str] = "ground"

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _id(self.id, "ground"))
        try:
            h = float(self.height)
        except (TypeError, ValueError):
            raise MotionValueError(f"ground height must be a number [m], got {self.height!r}") from None
        if not math.isfinite(h):
            raise MotionValueError(f"ground height must be finite, got {self.height!r}")
        object.__setattr__(self, "height", h)


Prop = Sphere | Bar | Box | Ground

#: kind name -> class, for :func:`prop_from_dict`.
PROP_KINDS: Mapping[str, type] = {c.kind: c for c in (Sphere, Bar, Box, Ground)}


def prop_from_dict(data: Mapping[str, Any]) -> Prop:
    """A prop from its :meth:`to_dict` form (scenario files, the editor).

    Raises
    ------
    MotionValueError
        Not a mapping, an unknown ``kind`` (the message lists the valid ones), missing or unknown
        fields, or invalid values.
    """
    if not isinstance(data, Mapping):
        raise MotionValueError(f"a prop must be a mapping with a 'kind', got {type(data).__name__}")
    kind = data.get("kind")
    cls = PROP_KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise MotionValueError(f"unknown prop kind {kind!r}; valid kinds: {', '.join(PROP_KINDS)}")
    names = [f.name for f in fields(cls)]
    kw = {k: v for k, v in data.items() if k != "kind"}
    unknown = set(kw) - set(names)
    if unknown:
        raise MotionValueError(f"unknown field(s) {sorted(unknown)} for a {kind}; valid: {', '.join(names)}")
    try:
        return cls(**kw)
    except TypeError:
        required = [f.name for f in fields(cls) if f.default is MISSING]
        missing = [n for n in required if n not in kw]
        raise MotionValueError(f"a {kind} needs the field(s) {', '.join(missing or required)}") from None


def check_props(props: Iterable[Any]) -> tuple[Prop, ...]:
    """Props as a tuple, dicts converted; MotionValueError on anything else or on a repeated id.

    At most one :class:`Ground` is allowed.
    """
    if isinstance(props, Mapping | Sphere | Bar | Box | Ground):
        props = (props,)
    try:
        items = list(props)
    except TypeError:
        raise MotionValueError(f"props must be a sequence of props, got {type(props).__name__}") from None
    out = []
    for p in items:
        if isinstance(p, Mapping):
            p = prop_from_dict(p)
        if not isinstance(p, Sphere | Bar | Box | Ground):
            raise MotionValueError(f"not a prop: {p!r} (use Sphere, Bar, Box, Ground or their dicts)")
        out.append(p)
    ids = [p.id for p in out]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise MotionValueError(f"prop ids must be unique; repeated: {', '.join(dup)}")
    if sum(isinstance(p, Ground) for p in out) > 1:
        raise MotionValueError("at most one Ground prop is allowed")
    return tuple(out)

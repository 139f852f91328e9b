"""The Skeleton value: joint names, parents in topological order, rest offsets, end sites."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._cache import Memoizing
from .errors import InvalidJointName, SkeletonError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__all__ = ["Skeleton", "frozen_array"]


def frozen_array(a: ArrayLike, dtype=np.float64) -> NDArray:
    """``a`` as a read-only array of ``dtype``, copied unless nothing can write to its memory.

    A read-only view of a writable array is copied too, so the caller keeps no handle on it.
    """
    arr = np.asarray(a, dtype=dtype)
    if not arr.flags.c_contiguous or _writable_somewhere(arr):
        arr = np.array(arr, dtype=dtype, order="C", copy=True)
    arr.setflags(write=False)
    return arr


def _writable_somewhere(arr: np.ndarray) -> bool:
    while isinstance(arr, np.ndarray):
        if arr.flags.writeable:
            return True
        arr = arr.base
    return arr is not None  # memory owned by another object (a buffer, bytes, mmap)


@dataclass(frozen=True, eq=False)
class Skeleton(Memoizing):
    """A joint hierarchy in topological order.

    Every joint's rest frame is given by its translation from its parent; rest rotations are the
    identity, so a motion's global rotation of a joint is its rotation *from the rest pose*.

    Parameters
    ----------
    names : sequence of str, length J
        Unique joint names, as the source file spells them.
    parents : array-like of int, shape (J,)
        Parent index of each joint; ``-1`` for a root. ``parents[0] == -1`` and
        ``parents[i] < i`` (topological order). Several roots are allowed.
    offsets : array-like, shape (J, 3)
        Rest translation of each joint from its parent's origin, in the parent's frame [m]. For a
        root it is the rest position in the world.
    end_site_parents : array-like of int, shape (E,)
        Joint carrying each end site (a bone tip without a joint, BVH ``End Site``).
    end_site_offsets : array-like, shape (E, 3)
        Translation of each end site from its joint [m].
    """

    names: tuple[str, ...]
    parents: NDArray[np.int64]
    offsets: NDArray[np.float64]
    end_site_parents: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    end_site_offsets: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        names = tuple(self.names)
        for i, n in enumerate(names):
            if not isinstance(n, str) or not n.strip():
                raise SkeletonError(f"joint {i} has an empty or non-text name: {n!r}")
        seen: set[str] = set()
        for n in names:
            if n in seen:
                raise SkeletonError(f"joint name {n!r} appears more than once")
            seen.add(n)
        object.__setattr__(self, "names", names)
        j = len(names)
        if j == 0:
            raise SkeletonError("a skeleton needs at least one joint")
        parents = np.asarray(self.parents)
        if parents.shape != (j,) or not np.issubdtype(parents.dtype, np.integer):
            raise SkeletonError(f"parents must be {j} integers, got shape {parents.shape}")
        if (parents < -1).any():
            i = int(np.argmax(parents < -1))
            raise SkeletonError(
                f"joint {names[i]!r} (index {i}) has parent {int(parents[i])}: use -1 for a root"
            )
        if parents[0] != -1:
            raise SkeletonError(f"the first joint {names[0]!r} must be a root (parent -1)")
        order = np.arange(j)
        bad = (parents >= order) | (parents < -1)
        if bad.any():
            i = int(np.argmax(bad))
            raise SkeletonError(
                f"joint {names[i]!r} (index {i}) has parent {int(parents[i])}: parents must come "
                "before their children"
            )
        object.__setattr__(self, "parents", frozen_array(parents, np.int64))
        offsets = np.asarray(self.offsets, dtype=np.float64)
        if offsets.shape != (j, 3):
            raise SkeletonError(f"offsets must have shape ({j}, 3), got {offsets.shape}")
        if not np.isfinite(offsets).all():
            i = int(np.argmax(~np.isfinite(offsets).all(axis=1)))
            raise SkeletonError(f"offset of joint {names[i]!r} is not finite: {offsets[i]}")
        object.__setattr__(self, "offsets", frozen_array(offsets))
        ep = np.asarray(self.end_site_parents)
        eo = np.asarray(self.end_site_offsets, dtype=np.float64)
        if ep.size == 0 and eo.size == 0:
            ep, eo = np.zeros(0, np.int64), np.zeros((0, 3))
        if ep.ndim != 1 or (ep.size and not np.issubdtype(ep.dtype, np.integer)):
            raise SkeletonError(f"end_site_parents must be a 1-D array of joint indices, got {ep!r}")
        bad = (ep < 0) | (ep >= j)
        if bad.any():
            k = int(np.argmax(bad))
            raise SkeletonError(f"end_site_parents[{k}] is {int(ep[k])}, not a joint index (0..{j - 1})")
        if eo.ndim == 2 and eo.shape[1] == 3 and len(eo) != len(ep):
            raise SkeletonError(f"{len(ep)} end sites but {len(eo)} end-site offsets")
        if eo.shape != (len(ep), 3):
            raise SkeletonError(f"end_site_offsets must have shape ({len(ep)}, 3), got {eo.shape}")
        if not np.isfinite(eo).all():
            raise SkeletonError("end-site offsets must be finite")
        object.__setattr__(self, "end_site_parents", frozen_array(ep, np.int64))
        object.__setattr__(self, "end_site_offsets", frozen_array(eo))

    # --- look-ups -------------------------------------------------------------------------------

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @cached_property
    def _index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    def index(self, name: str | int) -> int:
        """Index of a joint by name (an int passes through, checked). Raises :class:`InvalidJointName`."""
        if isinstance(name, bool | np.bool_):
            raise InvalidJointName(str(name), self.names)
        if isinstance(name, int | np.integer):
            if not -self.num_joints <= name < self.num_joints:
                raise InvalidJointName(str(name), self.names)
            return int(name) % self.num_joints
        try:
            return self._index[name]
        except KeyError:
            raise InvalidJointName(name, self.names) from None

    def indices(self, names: Iterable[str | int]) -> NDArray[np.int64]:
        """Indices of several joints."""
        return np.array([self.index(n) for n in names], dtype=np.int64)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def parent_of(self, name: str | int) -> str | None:
        p = int(self.parents[self.index(name)])
        return None if p < 0 else self.names[p]

    def children(self, name: str | int) -> tuple[str, ...]:
        i = self.index(name)
        return tuple(self.names[k] for k in np.flatnonzero(self.parents == i))

    def descendants(self, name: str | int, *, include_self: bool = False) -> NDArray[np.int64]:
        """Indices of every joint below ``name`` (topological order makes this one pass)."""
        i = self.index(name)
        inside = np.zeros(self.num_joints, bool)
        inside[i] = True
        for k in range(i + 1, self.num_joints):
            p = self.parents[k]
            if p >= 0 and inside[p]:
                inside[k] = True
        inside[i] = include_self
        return np.flatnonzero(inside)

    @property
    def roots(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.parents < 0)

    @property
    def bone_lengths(self) -> NDArray[np.float64]:
        """Length of each joint's offset from its parent (J,) [m]; 0 for roots."""
        lengths = np.linalg.norm(self.offsets, axis=1)
        lengths[self.parents < 0] = 0.0
        return lengths

    def rest_positions(self) -> NDArray[np.float64]:
        """World positions (J, 3) [m] of the joints in the rest pose."""
        pos = np.zeros((self.num_joints, 3))
        for i, p in enumerate(self.parents):
            pos[i] = self.offsets[i] if p < 0 else pos[p] + self.offsets[i]
        return pos

    def rest_end_site_positions(self) -> NDArray[np.float64]:
        """World positions (E, 3) [m] of the end sites in the rest pose."""
        return self.rest_positions()[self.end_site_parents] + self.end_site_offsets

    # --- value semantics ------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Skeleton):
            return NotImplemented
        return (
            self.names == other.names
            and np.array_equal(self.parents, other.parents)
            and np.array_equal(self.offsets, other.offsets)
            and np.array_equal(self.end_site_parents, other.end_site_parents)
            and np.array_equal(self.end_site_offsets, other.end_site_offsets)
        )

    def __hash__(self) -> int:
        return hash((self.names, self.parents.tobytes(), self.offsets.tobytes()))

    def same_hierarchy(self, other: Skeleton) -> bool:
        """Same names and parents (offsets may differ)."""
        return self.names == other.names and np.array_equal(self.parents, other.parents)

    def __repr__(self) -> str:
        more = "..." if self.num_joints > 6 else ""
        return f"Skeleton({self.num_joints} joints: {', '.join(self.names[:6])}{more})"

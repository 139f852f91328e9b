"""The Motion value: a skeleton, a frame rate, root positions and local rotations per frame."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from ._cache import Memoizing
from .errors import MotionValueError, QuaternionError
from .forward import forward_kinematics, rotate_component_major
from .rotations import check_quaternions
from .skeleton import Skeleton, frozen_array

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__all__ = ["Motion"]

#: Accepted deviation of a stored quaternion's norm from 1; inside it quaternions are renormalised.
UNIT_TOLERANCE = 1e-3


def _freeze_mapping(m: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType({} if m is None else dict(m))


@dataclass(frozen=True, eq=False)
class Motion(Memoizing):
    """An animated skeleton: immutable, array-backed, vectorised over frames.

    Parameters
    ----------
    skeleton : Skeleton
    fps : float
        Frame rate [Hz].
    root_positions : array-like, shape (F, 3)
        World position of the first root joint per frame [m].
    local_rotations : array-like, shape (F, J, 4)
        Rotation of each joint relative to its parent, (w, x, y, z). Norms within 1e-3 of 1 are
        renormalised; anything else (NaN, zero, far from unit) raises :class:`QuaternionError`
        naming the frame and joint.
    joint_translations : array-like, shape (F, J, 3), optional
        Animated translation of every joint from its parent [m], replacing the skeleton's offsets
        (BVH files with position channels on non-root joints, or extra roots). Column 0 is ignored:
        ``root_positions`` holds the first root.
    metadata : mapping, optional
        Facts about the source (format, path, warnings, calibration) that writers may use to
        reproduce it. Read-only.

    Every edit returns a new Motion (:meth:`replace`); global rotations and positions are computed
    once, on first use, and cached.
    """

    skeleton: Skeleton
    fps: float
    root_positions: NDArray[np.float64]
    local_rotations: NDArray[np.float64]
    joint_translations: NDArray[np.float64] | None = None
    metadata: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        if not isinstance(self.skeleton, Skeleton):
            raise MotionValueError(f"skeleton must be a Skeleton, got {type(self.skeleton).__name__}")
        if isinstance(self.fps, bool) or not isinstance(self.fps, int | float | np.integer | np.floating):
            raise MotionValueError(f"fps must be a number, got {self.fps!r}")
        fps = float(self.fps)
        if not np.isfinite(fps) or fps <= 0:
            raise MotionValueError(f"fps must be a positive number [Hz], got {self.fps!r}")
        object.__setattr__(self, "fps", fps)
        j = self.skeleton.num_joints

        rot = np.asarray(self.local_rotations, dtype=np.float64)
        if rot.ndim != 3 or rot.shape[1:] != (j, 4):
            raise MotionValueError(f"local_rotations must have shape (frames, {j}, 4), got {rot.shape}")
        n = rot.shape[0]
        if n == 0:
            raise MotionValueError("a motion needs at least one frame")
        if not _is_unit(rot):  # unit quaternions are kept bit for bit
            try:
                rot = check_quaternions(rot, name="local_rotations", unit_tol=UNIT_TOLERANCE)
            except QuaternionError as e:
                raise QuaternionError(self._locate(str(e))) from None
        object.__setattr__(self, "local_rotations", frozen_array(rot))

        root = np.asarray(self.root_positions, dtype=np.float64)
        if root.shape != (n, 3):
            raise MotionValueError(f"root_positions must have shape ({n}, 3), got {root.shape}")
        if not np.isfinite(root).all():
            f = int(np.argmax(~np.isfinite(root).all(axis=1)))
            raise MotionValueError(f"root_positions[{f}] is not finite: {root[f].tolist()}")
        object.__setattr__(self, "root_positions", frozen_array(root))

        if self.joint_translations is not None:
            tr = np.asarray(self.joint_translations, dtype=np.float64)
            if tr.shape != (n, j, 3):
                raise MotionValueError(f"joint_translations must have shape ({n}, {j}, 3), got {tr.shape}")
            if not np.isfinite(tr).all():
                f, k = (int(i) for i in np.argwhere(~np.isfinite(tr).all(axis=2))[0])
                raise MotionValueError(
                    f"joint_translations[frame {f}, {self.skeleton.names[k]!r}] is not finite"
                )
            object.__setattr__(self, "joint_translations", frozen_array(tr))
        object.__setattr__(self, "metadata", _freeze_mapping(self.metadata))

    def _locate(self, message: str) -> str:
        """Rewrite ``local_rotations[f, j]`` in a message as frame and joint name."""
        m = re.match(r"local_rotations\[(\d+), (\d+)\](.*)", message)
        if not m:
            return message
        f, k, rest = int(m[1]), int(m[2]), m[3]
        return f"local_rotations[frame {f}, joint {self.skeleton.names[k]!r}]{rest}"

    # --- sizes and time -------------------------------------------------------------------------

    @property
    def num_frames(self) -> int:
        return self.local_rotations.shape[0]

    @property
    def num_joints(self) -> int:
        return self.skeleton.num_joints

    @property
    def duration(self) -> float:
        """Time from the first to the last frame [s]."""
        return (self.num_frames - 1) / self.fps

    @property
    def times(self) -> NDArray[np.float64]:
        """Time of each frame (F,) [s], starting at 0."""
        return np.arange(self.num_frames) / self.fps

    def __len__(self) -> int:
        return self.num_frames

    # --- kinematics -----------------------------------------------------------------------------

    @cached_property
    def local_translations(self) -> NDArray[np.float64]:
        """Translation of each joint from its parent per frame (F, J, 3) [m]; roots: world position."""
        if self.joint_translations is not None:
            t = np.array(self.joint_translations)
        else:
            t = np.broadcast_to(self.skeleton.offsets, (self.num_frames, self.num_joints, 3)).copy()
        t[:, 0] = self.root_positions
        t.setflags(write=False)
        return t

    @cached_property
    def _fk(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        g_rot, g_pos = forward_kinematics(
            self.skeleton.parents,
            self.local_rotations,
            self.skeleton.offsets,
            self.root_positions,
            self.joint_translations,
        )
        g_rot.setflags(write=False)
        g_pos.setflags(write=False)
        return g_rot, g_pos

    @property
    def global_rotations(self) -> NDArray[np.float64]:
        """World rotation of every joint per frame (F, J, 4), wxyz; computed once and cached."""
        return self._fk[0]

    @property
    def global_positions(self) -> NDArray[np.float64]:
        """World position of every joint per frame (F, J, 3) [m]; computed once and cached."""
        return self._fk[1]

    @cached_property
    def end_site_positions(self) -> NDArray[np.float64]:
        """World position of every end site per frame (F, E, 3) [m]."""
        sk = self.skeleton
        # component-major (J, ·, F), the layout FK computes in: each component a contiguous row
        g_pos = self.global_positions.transpose(1, 2, 0)
        g_rot = self.global_rotations.transpose(1, 2, 0)
        out = np.empty((sk.end_site_parents.size, 3, self.num_frames))
        for e, (p, offset) in enumerate(zip(sk.end_site_parents, sk.end_site_offsets, strict=True)):
            rotate_component_major(g_rot[p], offset[:, None], out[e])
            out[e] += g_pos[p]
        out = out.transpose(2, 0, 1)
        out.setflags(write=False)
        return out

    # --- access ---------------------------------------------------------------------------------

    def joint_index(self, name: str | int) -> int:
        return self.skeleton.index(name)

    def __getitem__(self, key: int | slice | ArrayLike) -> Motion:
        """Frames as a new Motion: ``motion[10:50]``, ``motion[::2]``, ``motion[[0, 5, 9]]``.

        A single integer gives a one-frame Motion. Cached kinematics are sliced, not recomputed.
        """
        if isinstance(key, bool | np.bool_):
            raise IndexError("frames are selected by an int, a slice, or an array of ints or bools")
        if isinstance(key, int | np.integer):
            n = self.num_frames
            if not -n <= key < n:
                raise IndexError(f"frame {key} is out of range for a motion of {n} frames")
            key = slice(int(key) % n, int(key) % n + 1)
        elif not isinstance(key, slice):
            key = np.asarray(key)
            if key.dtype == bool:
                if key.shape != (self.num_frames,):
                    raise IndexError(f"a frame mask needs {self.num_frames} entries, got shape {key.shape}")
                key = np.flatnonzero(key)
            elif key.size == 0:
                raise MotionValueError("frame selection is empty")
            if key.ndim != 1 or not np.issubdtype(key.dtype, np.integer):
                raise IndexError("frames are selected by an int, a slice, or a 1-D array of ints")
            if key.size and (key.max() >= self.num_frames or key.min() < -self.num_frames):
                raise IndexError(f"frame index out of range for a motion of {self.num_frames} frames")
        rot = self.local_rotations[key]
        if rot.shape[0] == 0:
            raise MotionValueError(f"frame selection {key!r} is empty")
        # frames of a valid motion are valid: no second validation, only read-only arrays
        out = object.__new__(Motion)
        fields = {
            "skeleton": self.skeleton,
            "fps": self.fps,
            "root_positions": frozen_array(self.root_positions[key]),
            "local_rotations": frozen_array(rot),
            "joint_translations": None
            if self.joint_translations is None
            else frozen_array(self.joint_translations[key]),
            "metadata": self.metadata,
        }
        for name, value in fields.items():
            object.__setattr__(out, name, value)
        if "_fk" in self.__dict__:
            g_rot, g_pos = self._fk
            sliced = (g_rot[key], g_pos[key])
            for a in sliced:
                a.setflags(write=False)
            out.__dict__["_fk"] = sliced
        return out

    def replace(self, **changes: Any) -> Motion:
        """A new Motion with some fields changed (``dataclasses.replace``), revalidated."""
        return dataclasses.replace(self, **changes)

    def _with_joint_rotations(self, rotations: NDArray[np.float64], joints: Any) -> Motion:
        """This motion with new local rotations (F, J, 4) whose joints other than ``joints`` are
        its own or unit by construction (|q|² within a few ulp of 1, which the caller vouches for).

        For edits of a few joints over the whole motion (IK): only the rotations of ``joints`` are
        checked, the rest is this motion's, already valid, or needs no check, so the result is what
        :meth:`replace` gives, bit for bit, without revalidating every joint of every frame.
        ``rotations`` must be a read-only array no one else holds.
        """
        if rotations.shape != self.local_rotations.shape or rotations.flags.writeable:
            return self.replace(local_rotations=rotations)
        if not all(_is_unit(rotations[:, int(j)]) for j in joints):  # views, no gathers
            return self.replace(local_rotations=rotations)  # renormalises, as replace() does
        new = object.__new__(Motion)
        for f in dataclasses.fields(self):
            object.__setattr__(new, f.name, getattr(self, f.name))
        object.__setattr__(new, "local_rotations", rotations)
        return new

    def with_metadata(self, **entries: Any) -> Motion:
        """A new Motion whose metadata has these entries added or changed."""
        return self.replace(metadata={**self.metadata, **entries})

    @property
    def warnings(self) -> tuple[str, ...]:
        """Warnings a reader recorded about the source (shown by ``motionsphere info``)."""
        return tuple(self.metadata.get("warnings", ()))

    def summary(self) -> dict[str, Any]:
        """A JSON-ready description: frames, rate, duration, joints with parents, bounds, warnings."""
        pos = self.global_positions.reshape(-1, 3)
        if self.skeleton.end_site_parents.size:
            pos = np.concatenate((pos, self.end_site_positions.reshape(-1, 3)))
        sk = self.skeleton
        return {
            "format": self.metadata.get("format"),
            "source": self.metadata.get("source"),
            "frames": self.num_frames,
            "fps": self.fps,
            "duration_s": self.duration,
            "joints": [
                {"name": n, "parent": None if p < 0 else sk.names[p]}
                for n, p in zip(sk.names, sk.parents, strict=True)
            ],
            "end_sites": int(sk.end_site_parents.size),
            "bounding_box_m": {"min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()},
            "warnings": list(self.warnings),
        }

    def __repr__(self) -> str:
        return (
            f"Motion({self.num_frames} frames at {self.fps:g} Hz, {self.num_joints} joints, "
            f"{self.duration:.3f} s)"
        )


def _is_unit(rot: NDArray[np.float64]) -> bool:
    """All finite and of unit norm to rounding (|q|² within 1e-12 of 1); NaN fails."""
    norm = np.einsum("...i,...i->...", rot, rot)
    return bool(np.all(np.abs(norm - 1.0) < 1e-12))

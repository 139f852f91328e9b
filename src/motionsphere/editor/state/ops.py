"""Whole-motion operations of the Ops tab: trim, duplicate, mirror a limb, speed, join, blend.

:class:`OpsPart` is the part of :class:`~.EditorState` that records each as one registered
operation, keeping the keys on the poses they were on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ...errors import MotionValueError
from ...motion import Motion
from ..choices import BLEND_MASKS, RESAMPLE_SPEEDS

__all__ = ["OpsPart"]


class OpsPart:
    """The Ops tab's operations, each one undoable session step."""

    def _op(
        self, op: str, message: str, remap: Callable[[int, int], int | None] | None = None, **params: Any
    ) -> Motion:
        """Record ``op`` as one step and say what it did (errors change nothing: they come first).

        ``remap(key, frames_after)`` says where a key frame's pose went (``None``: cut away); by
        default keys stay where they are, and those past the new end are dropped.
        """
        with self.lock:
            before = self.session.motion.num_frames
            motion = self.apply(op, **params)
            n = motion.num_frames
            self.message = f"{message}: {before} → {n} frames"
            moved = [remap(k, n) if remap is not None else k for k in self.keys]
            kept = sorted({k for k in moved if k is not None and 0 <= k < n})
            if len(kept) < len(self.keys):
                self.message += f" ({len(self.keys) - len(kept)} key(s) cut away)"
            if len(kept) != len(self.keys):
                self.speeds = {}
            self.keys = kept
            self.history.amend(self.snapshot())
            self.save_settings()
            return motion

    def trim(self, start: int, stop: int) -> Motion:
        """Keep frames ``[start, stop)`` (0-based, ``stop`` excluded)."""
        a, b = int(start), int(stop)
        return self._op(
            "trim", f"trimmed to [{a}, {b})", lambda k, n: k - a if a <= k < b else None, start=a, stop=b
        )

    def duplicate(self, start: int, stop: int, times: int = 1, pingpong: bool = False) -> Motion:
        """Play the chunk ``[start, stop)`` ``times`` more times right after itself (``pingpong``:
        back and forth)."""
        how = " back and forth" if pingpong else ""
        a, b, t = int(start), int(stop), int(times)
        return self._op(
            "duplicate",
            f"repeated [{a}, {b}) {t}×{how}",
            lambda k, n: k if k < b else k + (b - a) * t,  # keys after the chunk move with their poses
            start=int(start),
            stop=int(stop),
            times=int(times),
            pingpong=bool(pingpong),
        )

    def mirror_limb(self, limb: str) -> Motion:
        """Copy ``limb``'s motion (``r_arm``, ``l_arm``, ``r_leg``, ``l_leg``) mirrored onto the other."""
        return self._op("mirror_limb", f"mirrored {limb} onto the other side", limb=limb)

    def change_speed(self, speed: str | float) -> Motion:
        """Play faster or slower: ``fast``/``medium``/``slow`` (:data:`RESAMPLE_SPEEDS`) or a factor
        (2 = twice as fast, half the frames); a ``resample`` step at the same frame rate."""
        if isinstance(speed, str) and speed not in RESAMPLE_SPEEDS:
            try:
                speed = float(speed)
            except ValueError:
                raise MotionValueError(
                    f"speed must be {', '.join(RESAMPLE_SPEEDS)} or a positive factor, got {speed!r}"
                ) from None
        if not isinstance(speed, str):
            speed = float(speed)  # checked by the operation: a positive factor
        before = self.num_frames
        return self._op(
            "resample",
            f"speed {speed}",
            lambda k, n: round(k * (n - 1) / max(before - 1, 1)),  # the same instant of the movement
            speed=speed,
        )

    def join_library(self, id: str, blend_frames: int = 0) -> Motion:
        """Append the library's motion ``id``, placed where this one ends, blended over
        ``blend_frames`` frames at the seam."""
        ref = self._library_ref(id)
        return self._op(
            "join",
            f"joined {ref} ({int(blend_frames)} blend frames)",
            other=ref,
            blend_frames=int(blend_frames),
        )

    def blend_library(self, id: str, weight: float, mask: str = "whole body") -> Motion:
        """Blend with the library's motion ``id`` (resampled to this length): ``weight`` in [0, 1]
        of it on the segments of ``mask`` (:data:`BLEND_MASKS`), the rest unchanged."""
        if mask not in BLEND_MASKS:
            raise MotionValueError(f"unknown blend mask {mask!r}; valid: {', '.join(BLEND_MASKS)}")
        w = float(weight)  # checked by the operation: in [0, 1]
        ref = self._library_ref(id)
        group = BLEND_MASKS[mask]
        params: dict[str, Any] = {"other": ref, "match_length": True}
        if group is None:
            params["weight"] = w
        else:
            params["weight"], params["joints"] = 0.0, {group: w}
        return self._op("blend", f"blended {w:g} of {ref} on the {mask}", **params)

"""Keyframes: captured poses, the speeds of the intervals between them, the SLERP rebuild.

:class:`KeysPart` is the part of :class:`~.EditorState` that owns ``keys`` (frames) and ``speeds``
(interval index -> speed); their changes are undoable steps of the editor's history.
"""

from __future__ import annotations

import numpy as np

from ...errors import MotionValueError
from ...motion import Motion
from ..choices import KEY_SPEEDS

__all__ = ["KeysPart", "remap_frame"]


def remap_frame(frame: int, keys: list[int], new_keys: list[int]) -> int:
    """Where ``frame`` of a motion keyed at ``keys`` is once the keys are at ``new_keys`` (a
    SLERP rebuild): the same fraction of the way between its two keys, clamped to the keys."""
    k, n = np.asarray(keys, dtype=float), np.asarray(new_keys, dtype=float)
    return int(round(float(np.interp(frame, k, n))))


class KeysPart:
    """Capturing and deleting keys, setting interval speeds, rebuilding between the keys."""

    # --- keyframes -------------------------------------------------------------------------------------

    def capture_key(self, frame: int | None = None) -> int:
        """Capture the pose at ``frame`` (default the current one) as a keyframe; returns its frame
        (one undoable step)."""
        with self.lock:
            self.commit()
            f = self.frame if frame is None else int(frame)
            if not 0 <= f < self.num_frames:
                raise MotionValueError(f"frame {f} is outside the motion (0..{self.num_frames - 1})")
            if f not in self.keys:
                with self._editor_step(f"key at {f}"):
                    self.keys = sorted({*self.keys, f})
                    self.speeds = {}
            self.message = f"key captured at frame {f} ({len(self.keys)} keys)"
            self.save_settings()
            return f

    def delete_key(self, frame: int) -> None:
        """Remove the key at ``frame`` (one undoable step)."""
        with self.lock:
            self.commit()
            if frame not in self.keys:
                raise MotionValueError(f"no key at frame {frame}; keys: {self.keys}")
            with self._editor_step(f"key at {frame} removed"):
                self.keys = [k for k in self.keys if k != frame]
                self.speeds = {}
            self.message = f"key at frame {frame} removed ({len(self.keys)} keys)"
            self.save_settings()

    def set_speed(self, interval: int, speed: str) -> None:
        """Speed of key interval ``interval`` (between keys ``interval`` and ``interval + 1``)."""
        if speed not in KEY_SPEEDS:
            raise MotionValueError(f"unknown speed {speed!r}; valid: {', '.join(KEY_SPEEDS)}")
        if not 0 <= interval < len(self.keys) - 1:
            raise MotionValueError(f"no key interval {interval}; there are {max(0, len(self.keys) - 1)}")
        with self.lock:
            self.commit()
            if self.speeds.get(int(interval), "keep") == speed:
                return
            with self._editor_step(f"interval {interval} {speed}"):
                self.speeds = {**self.speeds, int(interval): speed}
            self.save_settings()

    def rebuild(self) -> Motion:
        """Keep the poses at the keys and fill between them by SLERP, each interval at its speed.

        The keys move to where their poses are in the rebuilt motion, and so does the current
        frame: a frame between two keys goes to the same fraction of the way between them (at a
        key, the key's own pose; before the first key, the first; after the last, the last).
        """
        with self.lock:
            self.commit()
            keys = sorted(self.keys)
            if len(keys) < 2:
                raise MotionValueError("capture at least two keys to rebuild the motion between them")
            counts: list[str | int] = []
            for i in range(len(keys) - 1):
                s = self.speeds.get(i, "keep")
                counts.append(keys[i + 1] - keys[i] - 1 if s == "keep" else s)
            old = self.frame
            motion = self.apply("rekey", key_frames=keys, intermediate=counts)
            from ...edit.keyframes import intermediate_counts

            n = intermediate_counts(counts, len(keys) - 1, motion.fps)
            new_keys = [0, *np.cumsum(np.add(n, 1)).astype(int).tolist()]
            self.keys = new_keys
            self.speeds = {}
            self.history.amend(self.snapshot())
            self.frame = remap_frame(old, keys, new_keys)
            self.message = f"rebuilt through {len(keys)} keys: {motion.num_frames} frames"
            self.save_settings()
            return motion

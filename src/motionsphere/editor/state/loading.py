"""How a tab gets its motion: a file, an upload, a library entry, a new body, or from scratch.

:class:`LoadingPart` is the part of :class:`~.EditorState` that starts a new session
(:meth:`LoadingPart._start`: new history, no keys) on a motion mapped onto the humanoid.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ...edit.fk import humanoid_of
from ...edit.session import EditSession
from ...errors import FormatError, MotionError, MotionValueError
from ...humanoid import SEGMENTS, VARIANTS, humanoid
from ...io import load
from ...motion import Motion
from ..history import EditorHistory
from .library import LIBRARY_PREFIX

__all__ = ["MAX_NEW_FRAMES", "MAX_UPLOAD_BYTES", "LoadingPart", "on_humanoid"]

#: Largest file the browser may upload [bytes].
MAX_UPLOAD_BYTES = 50 * 1024 * 1024
#: Longest motion "New from attention pose" makes [frames].
MAX_NEW_FRAMES = 6000


def on_humanoid(motion: Motion) -> Motion:
    """``motion`` itself if it is on the humanoid, else mapped onto it (:func:`motionsphere.to_humanoid`)."""
    if motion.skeleton.names[: len(SEGMENTS)] == SEGMENTS:
        return motion
    from ...kinematics.retarget import to_humanoid

    return to_humanoid(motion)


class LoadingPart:
    """Loading a motion into the tab: each load is a fresh session, history and keys."""

    def _start(self, motion: Motion, source: str | Path | None) -> None:
        """A fresh session on ``motion`` (a load, a new body, authoring from scratch)."""
        old = getattr(self, "session", None)
        if old is not None:
            old.remove_autosave()
        side = self.side_file
        if side is not None:
            side.parent.mkdir(parents=True, exist_ok=True)
            for p in (side, side.with_suffix(".npz")):
                p.unlink(missing_ok=True)
        session = EditSession(motion, source=source, autosave=side, sources=self._sources())
        self._pending = None
        self.history = EditorHistory()
        self.keys = []
        self.speeds = {}
        self.frame = min(self.frame, motion.num_frames - 1)
        self.play_range = None
        self.last_reach = None
        # the new motion last, once what belonged to the old one is gone
        self.model = humanoid_of(motion)
        self.session = session
        self.save_settings()

    def load_motion(self, motion: Motion, source: str | Path | None = None) -> None:
        """Edit another motion (mapped onto the humanoid); a new session, new undo history, no
        props (they were placed for the previous motion), nothing said about the previous one."""
        with self.lock:
            self.props = []  # before the new session, whose settings file then holds none
            self.last_info = None
            self.frame = 0
            self._start(on_humanoid(motion), source)
            self.message = f"loaded {Path(source).name if source else 'motion'} ({motion.num_frames} frames)"

    def load_library(self, id: str) -> None:
        """Edit the library's motion ``id`` (a new session; its source is ``library:<id>``)."""
        ref = self._library_ref(id)
        id = ref[len(LIBRARY_PREFIX) :]
        motion = self._need_library().get(id)
        self.load_motion(motion, ref)
        self.message = f"loaded library:{id} ({motion.num_frames} frames)"

    def load_upload(self, name: str, content: bytes) -> None:
        """Read an uploaded file with the normal readers (size-limited); errors name the file.

        Raises
        ------
        FormatError
            Too large, an unknown ending, or whatever the reader found (the message starts with
            the uploaded file's name, not the temporary copy).
        """
        base = Path(str(name)).name or "upload"
        if len(content) > MAX_UPLOAD_BYTES:
            raise FormatError(
                f"the file is {len(content) / 2**20:.1f} MB; uploads are limited to "
                f"{MAX_UPLOAD_BYTES / 2**20:.0f} MB",
                path=base,
            )
        suffix = Path(base).suffix.lower()
        with tempfile.TemporaryDirectory(prefix="motionsphere-upload-") as tmp:
            path = Path(tmp) / f"upload{suffix}"
            path.write_bytes(content)
            try:
                # an uploaded .gltf has no folder of its own: its buffers must be embedded
                motion = load(path, **({"external_buffers": False} if suffix == ".gltf" else {}))
                motion = on_humanoid(motion)
            except MotionError as e:
                text = str(e).replace(str(path), base)
                raise FormatError(text.removeprefix(base + ":").strip(), path=base) from None
        self.load_motion(motion, base)

    def new_from_attention(self, num_frames: int = 61, fps: float = 60.0) -> None:
        """Author from scratch: the attention pose for ``num_frames`` frames, a key on the first."""
        if (
            isinstance(num_frames, bool)
            or not isinstance(num_frames, int)
            or not 2 <= num_frames <= MAX_NEW_FRAMES
        ):
            raise MotionValueError(f"a new motion has 2 to {MAX_NEW_FRAMES} frames, got {num_frames!r}")
        with self.lock:
            motion = self.model.rest_motion(num_frames, fps)
            motion = motion.replace(
                metadata={**motion.metadata, "source": "motionsphere editor: from scratch"}
            )
            self._start(motion, None)
            self.frame = 0
            self.keys = [0]
            self.scope = "this frame"
            self.message = "new motion in the attention pose: pose a frame, capture a key, rebuild"
            self.save_settings()

    def set_body(self, variant: str, height: float) -> None:
        """Show and edit the motion on another body (variant, height [m]); restarts the history."""
        if variant not in VARIANTS:
            raise MotionValueError(f"unknown body variant {variant!r}; valid: {', '.join(VARIANTS)}")
        with self.lock:
            self.commit()
            old = self.model
            if variant == old.variant and abs(float(height) - old.height) < 1e-9:
                return
            model = humanoid(variant, float(height))
            m = self.session.motion
            root = np.array(m.root_positions) * (model.height / old.height)
            moved = model.motion(root, m.local_rotations, m.fps)
            moved = moved.replace(
                metadata={**m.metadata, "humanoid": {"variant": variant, "height": model.height}}
            )
            frame, keys, speeds, play = self.frame, list(self.keys), dict(self.speeds), self.play_range
            self._start(moved, self.session.source)
            self.frame, self.keys, self.speeds, self.play_range = frame, keys, speeds, play
            self.message = f"body: {variant}, {model.height:.2f} m"
            self.save_settings()

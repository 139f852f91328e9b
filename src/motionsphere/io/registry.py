"""The format registry: what each format module offers, atomic writes, and the readers' shared rules."""

from __future__ import annotations

import inspect
import math
import os
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import FileExists, FormatError, MotionValueError

if TYPE_CHECKING:
    from ..motion import Motion

__all__ = [
    "FRAME_TOLERANCE_FRACTION",
    "Format",
    "atomic_write",
    "check_options",
    "frame_tolerance",
    "read_bytes",
    "sweep_stale_temps",
]

#: Whole rows a file may hold more or fewer than its header's frame count says, as a fraction of that
#: count (at least one row): BVH ``Frames:`` and OpenIA ``Frames:`` are often off by one.
FRAME_TOLERANCE_FRACTION = 0.01



@dataclass(frozen=True)
class Format:
    """One file format.

    Attributes
    ----------
    name : str
        Short name (``"bvh"``), accepted by ``load(..., format=name)``.
    extensions : tuple of str
        Lower-case file endings with the dot (``(".bvh",)``).
    load : callable ``(path, **options) -> Motion`` or None
    dumps : callable ``(motion, **options) -> str | bytes`` or None
        Renders a motion; :func:`motionsphere.save` writes the result atomically.
    sniff : callable ``(head: bytes) -> bool`` or None
        For endings several formats share (``.txt``): does the start of the file look like this
        format?
    description : str
    """

    name: str
    extensions: tuple[str, ...]
    load: Callable[..., Motion] | None = None
    dumps: Callable[..., str | bytes] | None = None
    sniff: Callable[[bytes], bool] | None = None
    description: str = ""


def check_options(func: Callable[..., Any], options: dict[str, Any], what: str) -> None:
    """Raise a clear error for keyword options ``func`` does not take (instead of a TypeError)."""
    params = inspect.signature(func).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    valid = [n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise MotionValueError(
            f"{what} does not take option(s) {', '.join(unknown)}; "
            f"valid options: {', '.join(valid) or 'none'}"
        )


def frame_tolerance(n_header: int, option: Any = "auto") -> int:
    """How many whole rows a file may hold more or fewer than the ``n_header`` frames its header says.

    ``option`` is the readers' ``frame_tolerance=``: ``"auto"`` (the default) is 1 % of the header's
    count, at least one row (``max(1, n_header // 100)``: 1 row up to 199 frames, 30 for 3,069); an
    integer >= 0 is that many rows (0: the count must match).
    """
    if isinstance(option, str) and option == "auto":
        return max(1, int(n_header * FRAME_TOLERANCE_FRACTION))
    if isinstance(option, int) and not isinstance(option, bool) and option >= 0:
        return option
    raise MotionValueError(f"frame_tolerance must be 'auto' or a whole number of rows >= 0, got {option!r}")


#: Temporary files of :func:`atomic_write`: ``.<name>.<8 random characters>.tmp``.
TEMP_PATTERN = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")
#: A temporary file this old [s] that no writer holds is left over from a killed write.
STALE_TEMP_SECONDS = 60.0
_SWEEP_EVERY = 60.0  # [s] between sweeps of one folder by one process
_swept: dict[str, float] = {}
_swept_lock = threading.Lock()


def read_bytes(path: Path) -> bytes:
    """The bytes of the file at ``path``; a FormatError ``cannot read: <reason>`` naming it."""
    try:
        return path.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror or e}", path=path) from None


def atomic_write(path: str | Path, data: str | bytes, *, overwrite: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    A reader never sees a half-written file and a crash leaves the old file intact. Text is
    written as UTF-8 exactly as given (no newline translation). Without ``overwrite`` the file is
    created without replacing (a hard link of the finished temporary file, or
    ``renameat2(RENAME_NOREPLACE)``), so of two writers racing to make the same new file exactly
    one wins and the other gets :class:`FileExists`. Temporary files that killed writes left in
    the folder (our naming pattern, :data:`STALE_TEMP_SECONDS` old, held by no writer) are removed.

    Raises
    ------
    FileExists
        If ``path`` exists and ``overwrite`` is false.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExists(_exists(path))
    if path.is_dir():
        raise FileExists(f"{path} is a folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    sweep_stale_temps(path.parent)
    import tempfile  # on use: it costs more to import than reading a small motion file takes

    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        _lock(fd)  # held until the file is in place: a sweeper never takes a live writer's file
        # mkstemp makes the file private (0600); give it the mode a plain open() would, or keep
        # the mode of the file it replaces
        umask = os.umask(0)
        os.umask(umask)
        mode = path.stat().st_mode & 0o7777 if path.exists() else 0o666 & ~umask
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
            if overwrite:
                os.replace(tmp, path)
            else:
                _create(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _exists(path: Path) -> str:
    return f"{path} exists; pass overwrite=True (CLI: --overwrite) to replace it"


def _lock(fd: int) -> None:
    try:
        import fcntl

        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except (ImportError, OSError):  # no flock here (another OS, some network file systems)
        pass


def _create(tmp: str, path: Path) -> None:
    """Put the finished ``tmp`` at ``path`` only if nothing is there (atomically)."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise FileExists(_exists(path)) from None
    except OSError:  # no hard links on this file system (FAT, some network file systems)
        if not _rename_noreplace(tmp, path):
            if path.exists():  # the last resort: check, then rename (not atomic together)
                raise FileExists(_exists(path)) from None
            os.replace(tmp, path)
        return
    os.unlink(tmp)


def _rename_noreplace(tmp: str, path: Path) -> bool:
    """``renameat2(tmp, path, RENAME_NOREPLACE)`` (Linux); False where it is not available."""
    import ctypes
    import errno

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_noreplace = -100, 1
    if renameat2(at_fdcwd, os.fsencode(tmp), at_fdcwd, os.fsencode(str(path)), rename_noreplace) == 0:
        return True
    err = ctypes.get_errno()
    if err == errno.EEXIST:
        raise FileExists(_exists(path))
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(path))


def sweep_stale_temps(folder: str | Path) -> list[Path]:
    """Remove the temporary files killed writes left in ``folder`` (see :func:`atomic_write`).

    Only files of :data:`TEMP_PATTERN` that are :data:`STALE_TEMP_SECONDS` old and that no writer
    holds locked are removed; a folder is swept at most once a minute per process. Returns the
    removed files.
    """
    folder = Path(folder)
    key, now = str(folder.resolve()), time.time()
    with _swept_lock:
        if now - _swept.get(key, -math.inf) < _SWEEP_EVERY:
            return []
        if len(_swept) > 1000:
            _swept.clear()
        _swept[key] = now
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return []
    for entry in entries:
        if not (entry.name.endswith(".tmp") and TEMP_PATTERN.match(entry.name)):
            continue
        try:
            if not entry.is_file(follow_symlinks=False) or now - entry.stat().st_mtime < STALE_TEMP_SECONDS:
                continue
            fd = os.open(entry.path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
        except OSError:
            continue
        try:
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # a live writer holds it: keep it
        except ImportError:
            pass
        except OSError:
            os.close(fd)
            continue
        try:
            os.unlink(entry.path)
            removed.append(Path(entry.path))
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed

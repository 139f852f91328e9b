"""The one error hierarchy of motionsphere.

Every error a user can cause (a bad file, a bad argument, a joint name that does not exist) is a
:class:`MotionError`. The CLI turns these into a one-line message and exit code 2; anything else is a
bug and keeps its traceback.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


class MotionError(Exception):
    """Root of every error motionsphere raises on purpose."""


class FormatError(MotionError, ValueError):
    """A file that cannot be read (or written) as the format it claims to be.

    The message starts with ``path:line:`` when the line is known, like a compiler error, so that
    editors and terminals can jump to it.

    Attributes
    ----------
    path : pathlib.Path or None
        The file.
    line : int or None
        1-based line number of the offending line.
    field : str or None
        The field (channel, column, attribute) that is wrong, when known.
    reason : str
        The message without its location prefix.
    """

    def __init__(
        self,
        reason: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = Path(path) if path is not None else None
        self.line = line
        self.field = field
        self.reason = reason
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.path is not None:
            where = str(self.path)
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        elif self.line is not None:
            where = f"line {self.line}: "
        field = f"{self.field}: " if self.field else ""
        return f"{where}{field}{self.reason}"

    def located(self, path: str | Path) -> FormatError:
        """The same error, naming ``path`` (for readers that parse text before they know the file)."""
        return FormatError(self.reason, path=path, line=self.line, field=self.field)


class InvalidJointName(MotionError, KeyError):
    """A joint or segment name that the skeleton does not have. The message lists the valid names."""

    def __init__(self, name: str, valid: Iterable[str], what: str = "joint") -> None:
        self.name = name
        self.valid = tuple(valid)
        super().__init__(f"unknown {what} {name!r}; valid names: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class SkeletonError(MotionError, ValueError):
    """An inconsistent skeleton (parents out of order, duplicate names, non-finite offsets...)."""


class SkeletonMismatch(MotionError, ValueError):
    """Two motions (or a motion and an operation) that need the same skeleton but do not share it."""


class QuaternionError(MotionError, ValueError):
    """Quaternions that are not usable rotations: wrong shape, NaN or infinite, zero or far from unit."""


class MotionValueError(MotionError, ValueError):
    """An impossible parameter or array for a Motion (wrong shape, fps <= 0, NaN positions...)."""


class FileExists(MotionError, FileExistsError):
    """A write that would replace an existing file without being asked to."""

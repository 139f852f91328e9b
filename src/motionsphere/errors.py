"""The one error hierarchy of motionsphere.

Every error a user can cause (a bad file, a bad argument, a joint name that does not exist) is a
:class:`MotionError`. The CLI turns these into a one-line message and exit code 2; anything else is a
bug and keeps its traceback.

An error may name the file it is about (:attr:`MotionError.path`, set by whoever knows it:
:meth:`MotionError.located`) and an option that would resolve it (:class:`OptionHint`). The hint is
kept as data, not text, so that each caller shows it in its own language: ``str(error)`` says
``pass asf='skeleton.asf'`` (Python), the command line says ``-O asf=skeleton.asf``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Self

if TYPE_CHECKING:
    from pathlib import Path


@dataclass(frozen=True)
class OptionHint:
    """A keyword option that would resolve an error: ``option``, an example ``value``, and what it does.

    ``purpose`` completes the sentence (``"to choose"``). :meth:`as_python` renders it for the API;
    the CLI renders the same hint as its own flag (``-O option=value``).
    """

    option: str
    value: Any
    purpose: str = ""

    def as_python(self) -> str:
        """``pass asf='skeleton.asf' to choose``."""
        return self._sentence(f"{self.option}={self.value!r}")

    def as_flag(self, flag: str) -> str:
        """The sentence for the command line: ``give -O asf=skeleton.asf to choose``."""
        return self._sentence(flag, verb="give")

    def _sentence(self, spelled: str, verb: str = "pass") -> str:
        return f"{verb} {spelled}" + (f" {self.purpose}" if self.purpose else "")


class MotionError(Exception):
    """Root of every error motionsphere raises on purpose.

    Parameters
    ----------
    *args
        The message (the first argument), as for any exception.
    path : str or Path, optional
        The file the error is about; the message then starts with ``path: ``.
    hint : OptionHint, optional
        An option that would resolve the error, appended to the message.
    """

    path: Path | None = None
    hint: OptionHint | None = None

    def __init__(self, *args: Any, path: str | Path | None = None, hint: OptionHint | None = None) -> None:
        super().__init__(*args)
        if path is not None:
            from pathlib import Path  # on use: import motionsphere does not need pathlib

            self.path = Path(path)
        if hint is not None:
            self.hint = hint

    @property
    def reason(self) -> str:
        """The message without its location prefix and hint."""
        return str(self.args[0]) if self.args else ""

    def _where(self) -> str:
        return f"{self.path}: " if self.path is not None else ""

    def render(self, hint: Callable[[OptionHint], str] = OptionHint.as_python) -> str:
        """The message, its hint rendered by ``hint`` (the API's keyword form by default)."""
        tail = f"; {hint(self.hint)}" if self.hint is not None else ""
        return f"{self._where()}{self.reason}{tail}"

    def __str__(self) -> str:
        return self.render()

    def located(self, path: str | Path | None) -> Self:
        """The same error naming ``path``, unless it names a file already (or ``path`` is None).

        For errors raised where the file is not known: a reader parsing text, the retargeting of a
        motion loaded from a file (``motion.metadata["source"]``).
        """
        if path is None or self.path is not None:
            return self
        out = type(self).__new__(type(self), *self.args)
        out.args = self.args
        out.__dict__.update(self.__dict__)
        from pathlib import Path

        out.path = Path(path)
        out.__cause__, out.__suppress_context__ = self.__cause__, self.__suppress_context__
        return out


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
    hint : OptionHint or None
        An option that would resolve it.
    """

    line: int | None = None
    field: str | None = None

    def __init__(
        self,
        reason: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
        hint: OptionHint | None = None,
    ) -> None:
        super().__init__(reason, path=path, hint=hint)
        self.line = line
        self.field = field

    def _where(self) -> str:
        where = ""
        if self.path is not None:
            where = str(self.path)
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        elif self.line is not None:
            where = f"line {self.line}: "
        return where + (f"{self.field}: " if self.field else "")


class InvalidJointName(MotionError, KeyError):
    """A joint or segment name that the skeleton does not have. The message lists the valid names."""

    def __init__(self, name: str, valid: Iterable[str] = (), what: str = "joint") -> None:
        self.name = name
        self.valid = tuple(valid)
        super().__init__(f"unknown {what} {name!r}; valid names: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.render()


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


class NotOnHumanoid(SkeletonMismatch, MotionValueError):
    """A motion given where the humanoid is needed (editing, IK, collisions, the Motion-Sphere) whose
    joints are not the humanoid's segments: a skeleton mismatch and a bad argument alike, so code
    that catches either catches it. Map the motion first with ``motionsphere.to_humanoid``."""

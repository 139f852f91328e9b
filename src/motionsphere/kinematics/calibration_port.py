"""How the kinematics layer reaches calibration files and session folders, which it does not read itself.

``kinematics`` is below ``io`` in the layer order: :mod:`motionsphere.io.calibration_files` installs a
:class:`CalibrationFiles` here when :mod:`motionsphere.io` is imported (until then, ``import
motionsphere`` installs functions that import it on their first call), and the calibration calls it.
This module imports nothing heavy, so that the installation costs ``import motionsphere`` nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..errors import MotionError

if TYPE_CHECKING:
    from pathlib import Path

    from .calibration_value import Calibration

__all__ = ["CalibrationFiles", "calibration_files", "install_calibration_files"]


@dataclass(frozen=True)
class CalibrationFiles:
    """How session folders and calibration files are read and written.

    ``kinematics`` is below ``io`` in the layer order, so it does not read files:
    :mod:`motionsphere.io.calibration_files` installs these when :mod:`motionsphere.io` is imported
    (until then, ``import motionsphere`` installs functions that import it on their first call).

    Attributes
    ----------
    members : callable (folder, fmt=None) -> list of Path
        The recordings of a session folder.
    session : callable (folder, *, fmt=None) -> Calibration
        The calibration of a session folder, fitted once per state of the folder.
    load : callable (path) -> Calibration
        A calibration file (JSON); FormatError naming the file, line and field.
    save : callable (calibration, path, *, overwrite=False) -> Path
        Writes a calibration file, atomically; FileExists unless ``overwrite``.
    """

    members: Callable[..., list[Path]]
    session: Callable[..., Calibration]
    load: Callable[[str | Path], Calibration]
    save: Callable[..., Path]


_FILES: list[CalibrationFiles] = []


def install_calibration_files(files: CalibrationFiles) -> None:
    """Make ``files`` the way session folders and calibration files are read (the io layer calls it)."""
    _FILES[:] = [files]


def calibration_files() -> CalibrationFiles:
    """The installed :class:`CalibrationFiles`; MotionError when none is (motionsphere.io not imported)."""
    if not _FILES:
        raise MotionError("no calibration file reader: import motionsphere.io (it installs it)")
    return _FILES[0]

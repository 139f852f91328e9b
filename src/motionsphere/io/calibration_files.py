"""Calibration files and session folders: reading and writing what the hinge calibration
(:mod:`motionsphere.kinematics.calibration`) fits and applies.

A **session** is a folder of recordings with the same sensor mounting: :func:`session_calibration`
fits one :class:`~motionsphere.kinematics.calibration.Calibration` over every recording of a format
in it (cached per state of the folder). A **calibration file** is the JSON form of a Calibration
(:func:`save_calibration`, written atomically; :func:`load_calibration`). Importing this module (which
:mod:`motionsphere.io` does) installs these as the kinematics layer's
:func:`~motionsphere.kinematics.calibration_port.calibration_files`.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from .._cache import memoized
from ..errors import FileExists, FormatError, MotionValueError
from ..kinematics.calibration_port import CalibrationFiles, install_calibration_files
from .registry import atomic_write

if TYPE_CHECKING:
    from ..kinematics.calibration_value import Calibration

__all__ = ["load_calibration", "save_calibration", "session_calibration", "session_members"]


def session_members(folder: str | Path, fmt: str | None = None) -> list[Path]:
    """The recordings of a session folder: its files of format ``fmt`` (default: any readable)."""
    from . import format_for

    p = Path(folder)
    if not p.is_dir():
        raise MotionValueError(f"{p} is not a folder of recordings")
    out = []
    for f in sorted(p.iterdir()):
        if not f.is_file():
            continue
        try:
            found = format_for(f)
        except Exception:  # noqa: BLE001 - not a motion file: not a member
            continue
        if fmt is None or found.name == fmt:
            out.append(f)
    return out


def session_calibration(folder: str | Path, *, fmt: str | None = None) -> Calibration:
    """The calibration of a session folder (every recording of format ``fmt`` in it, read with the
    readers' defaults), fitted once per state of the folder (names, sizes, modification times)."""
    members = session_members(folder, fmt)
    if not members:
        raise MotionValueError(f"{folder} holds no motion files{'' if fmt is None else f' of format {fmt}'}")
    key = tuple((str(f.resolve()), f.stat().st_size, f.stat().st_mtime_ns) for f in members)
    return _session_calibration(str(Path(folder)), key)


@memoized(16)
def _session_calibration(folder: str, key: tuple) -> Calibration:
    from ..kinematics.calibration import calibrate  # on use: reading a file does not load the fit
    from . import load

    motions = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for path, _, _ in key:
            motions[Path(path).stem] = load(path)
    return calibrate(motions, session=folder)


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration written by :meth:`Calibration.save` (JSON); FormatError naming the file,
    line and field on bad input."""
    import json  # on use, as the Calibration value: installing these costs the import nothing

    from ..kinematics.calibration_value import Calibration

    p = Path(path)
    try:
        text = p.read_text("utf-8")
    except OSError as e:
        raise FormatError(f"cannot read the calibration: {e.strerror or e}", path=p) from None
    except UnicodeDecodeError:
        raise FormatError("not a text (UTF-8) file: not a calibration", path=p) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise FormatError(f"not valid JSON: {e.msg}", path=p, line=e.lineno) from None
    try:
        return Calibration.from_dict(data, where="calibration")
    except MotionValueError as e:
        raise FormatError(str(e), path=p, field=str(e).split(":")[0]) from None


def save_calibration(calibration: Calibration, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write a calibration as JSON (atomically; an existing file only with ``overwrite``)."""
    import json

    p = Path(path)
    if p.exists() and not overwrite:
        raise FileExists(f"{p} exists; pass overwrite=True (--overwrite) to replace it")
    atomic_write(p, (json.dumps(calibration.to_dict(), indent=2) + "\n").encode("utf-8"))
    return p


install_calibration_files(
    CalibrationFiles(
        members=session_members, session=session_calibration, load=load_calibration, save=save_calibration
    )
)

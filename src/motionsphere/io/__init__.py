"""Reading and writing motion files: one module per format, dispatched by file ending.

``load(path)`` and ``save(motion, path)`` are the only entry points the rest of the project uses;
every other module takes and returns values.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from .._cache import memoized
from ..errors import FormatError, MotionValueError, OptionHint
from ..motion import Motion
from . import calibration_files  # noqa: F401 - installs the hinge calibration's files (kinematics reads none)
from .registry import Format, atomic_write, check_options

__all__ = ["Format", "formats", "load", "save", "format_for"]

@memoized(1)
def formats() -> tuple[Format, ...]:
    """Every registered format: each module of this package that defines a ``FORMAT`` (or a tuple
    ``FORMATS`` when it serves several endings with different writers).

    Format modules import their optional dependencies (ufbx, pygltflib...) only when used, so
    listing the formats never fails for a missing extra.
    """
    import pkgutil

    found = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not (info.name.startswith("_") or info.name == "registry"):
            found.extend(_module_formats(info.name))
    return tuple(found)


def _module_formats(name: str) -> tuple[Format, ...]:
    """The formats module ``name`` of this package registers (none if it defines no ``FORMAT``)."""
    module = importlib.import_module(f"{__name__}.{name}")
    entries = getattr(module, "FORMATS", None) or (getattr(module, "FORMAT", None),)
    return tuple(f for f in entries if isinstance(f, Format))


#: The modules registering each file ending, in :func:`formats`' order: a file is read or written
#: importing only those (the others cost ~25 ms on a first ``load``). ``tests/test_io_registry.py``
#: checks that this is exactly what :func:`formats` gives.
_MODULES_BY_ENDING = {
    ".amc": ("asfamc",), ".asf": ("asfamc",), ".bvh": ("bvh",), ".csv": ("text",), ".fbx": ("fbx",),
    ".glb": ("gltf",), ".gltf": ("gltf",), ".mvnx": ("mvnx",), ".tsv": ("text",),
    ".txt": ("openia", "xsens_mt"),
}  # fmt: skip


def _formats_for(ext: str) -> tuple[Format, ...]:
    """The formats serving the ending ``ext`` (lower case, with its dot), in :func:`formats`' order."""
    modules = _MODULES_BY_ENDING.get(ext)
    found = formats() if modules is None else (f for m in modules for f in _module_formats(m))
    return tuple(f for f in found if ext in f.extensions)


def _by_name(name: str) -> Format:
    for f in formats():
        if f.name == name.lower():
            return f
    raise MotionValueError(f"unknown format {name!r}; known formats: {', '.join(f.name for f in formats())}")


def format_for(path: str | Path, format: str | None = None, *, writing: bool = False) -> Format:
    """The format for ``path``: by name if given, else by ending (sniffing the content if shared)."""
    path = Path(path)
    if format is not None:
        fmt = _by_name(format)
    else:
        ext = path.suffix.lower()
        candidates = list(_formats_for(ext))
        if not writing:
            candidates = [f for f in candidates if f.load is not None]
        else:
            # a format whose main ending this is writes it (".gltf": JSON, not the binary glb)
            writers = [f for f in candidates if f.dumps is not None]
            candidates = sorted(writers, key=lambda f: f.extensions[0] != ext)
        if not candidates:
            verb = "write" if writing else "read"
            exts = sorted({e for f in formats() if (f.dumps if writing else f.load) for e in f.extensions})
            raise FormatError(
                f"no format to {verb} files ending in {ext or '(none)'!r}; known endings: "
                f"{', '.join(exts)} (or pass format=...)",
                path=path,
            )
        fmt = candidates[0]
        if len(candidates) > 1 and not writing:
            head = _head(path)
            sniffed = [f for f in candidates if f.sniff is not None and f.sniff(head)]
            if not sniffed:
                names = ", ".join(f.name for f in candidates)
                raise FormatError(
                    f"cannot tell which format this {ext} file is (tried {names})",
                    path=path,
                    line=1,
                    hint=OptionHint("format", candidates[0].name, "to choose"),
                )
            fmt = sniffed[0]
    if (fmt.dumps if writing else fmt.load) is None:
        raise MotionValueError(f"the {fmt.name} format cannot be {'written' if writing else 'read'}")
    return fmt


def _head(path: Path, size: int = 4096) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(size)
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror}", path=path) from None


def load(path: str | Path, *, format: str | None = None, **options: Any) -> Motion:
    """Read a motion file of any registered format.

    Parameters
    ----------
    path : str or Path
    format : str, optional
        Format name (``"bvh"``, ``"openia"``...); by default chosen from the file ending.
    **options
        The format's own options (e.g. ``units=`` for BVH, ``fps=`` for OpenIA); an unknown one
        raises an error listing the valid ones.

    Raises
    ------
    FormatError
        Naming the file and, where known, the line and field; also for a motion no body can
        have (a frame rate or positions beyond :mod:`motionsphere.bounds`).
    """
    from ..bounds import check_physical

    path = Path(path)
    if not path.is_file():
        raise FormatError("no such file" if not path.exists() else "not a file", path=path)
    fmt = format_for(path, format)
    check_options(fmt.load, options, f"the {fmt.name} reader")
    motion = fmt.load(path, **options)
    check_physical(motion, path)
    return motion


def save(
    motion: Motion,
    path: str | Path,
    *,
    format: str | None = None,
    overwrite: bool = False,
    **options: Any,
) -> Path:
    """Write ``motion`` to ``path`` atomically (temporary file + rename).

    An existing file is replaced only with ``overwrite=True``, so a source file is never lost by
    accident.

    Returns
    -------
    Path
        The written file.
    """
    if not isinstance(motion, Motion):
        raise MotionValueError(f"save() takes a Motion, got {type(motion).__name__}")
    path = Path(path)
    fmt = format_for(path, format, writing=True)
    check_options(fmt.dumps, options, f"the {fmt.name} writer")
    data = fmt.dumps(motion, **options)
    return atomic_write(path, data, overwrite=overwrite)

"""The editor's motion library and what goes out of a tab: library entries, scenarios, files.

:class:`EditorLibrary` opens the app's :class:`motionsphere.Library` lazily, one connection per
thread. :class:`LibraryPart` is the part of :class:`~.EditorState` that owns the tab's library
(``_library``) and the session's motion sources: it resolves ``library:<id>`` references (join,
blend, open), stores the edited motion with its provenance (:meth:`LibraryPart.save_to_library`),
writes the session as a replayable scenario (:meth:`LibraryPart.save_scenario`) and exports the
motion to a file (:meth:`LibraryPart.export`, :meth:`LibraryPart.export_bytes`).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...edit.session import MotionSources
from ...errors import FileExists, MotionError, MotionValueError
from ...io import format_for, formats, save
from ...motion import Motion

__all__ = ["LIBRARY_PREFIX", "EditorLibrary", "LibraryPart", "parse_tag_text", "writable_extensions"]

#: How a session names a library motion: ``library:<id>``.
LIBRARY_PREFIX = "library:"


class EditorLibrary:
    """The editor's motion library: a :class:`motionsphere.Library` file opened lazily, one
    connection per thread (an SQLite connection may not cross threads; viser calls back from many).

    Reading a library file that does not exist yet gives no motions (it is made on the first save).

    Parameters
    ----------
    path : path or Library, optional
        The library file (a :class:`~motionsphere.Library` gives its file); default
        :func:`motionsphere.library.default_library_path`.
    """

    def __init__(self, path: Any = None) -> None:
        from ...library import Library, default_library_path

        if isinstance(path, Library):
            path = path.path
        self.path = Path(path).expanduser() if path is not None else default_library_path()
        self._local = threading.local()

    def open(self, *, create: bool = False) -> Any:
        """This thread's :class:`~motionsphere.Library`, or ``None`` when the file does not exist
        and ``create`` is false."""
        from ...library import Library

        lib = getattr(self._local, "library", None)
        if lib is None:
            if not create and not self.path.exists():
                return None
            lib = self._local.library = Library(self.path)
        return lib

    def ids(self) -> list[str]:
        """Every motion id, sorted (none when there is no library file yet)."""
        lib = self.open()
        return [] if lib is None else lib.ids()

    def get(self, id: str) -> Motion:
        """The stored motion ``id`` (:meth:`motionsphere.Library.get`); errors name the library."""
        lib = self.open()
        if lib is None:
            from ...library import UnknownMotion

            raise UnknownMotion(f"{self.path}: no motion with id {id!r} (there is no library file yet)")
        return lib.get(id)

    def close(self) -> None:
        """Close this thread's connection (others close with their threads)."""
        lib = getattr(self._local, "library", None)
        if lib is not None:
            lib.close()
            self._local.library = None

    def __repr__(self) -> str:
        return f"EditorLibrary({str(self.path)!r})"


def parse_tag_text(text: str) -> dict[str, str]:
    """``"action=hook, speed=fast"`` -> ``{"action": "hook", "speed": "fast"}`` (empty text: none).

    Raises
    ------
    MotionValueError
        For an item that is not ``key=value`` or a key that is not a lower-case name.
    """
    from ...library.tags import parse_tags

    items = (item.strip() for item in str(text).replace(";", ",").split(","))
    return parse_tags([item for item in items if item], where="tag")  # it strips keys and values


def writable_extensions() -> tuple[str, ...]:
    """File endings the editor can export to (one per writable format, its main ending)."""
    out: list[str] = []
    for f in formats():
        if f.dumps is not None and f.extensions[0] not in out:
            out.append(f.extensions[0])
    return tuple(out)


def _same_motion(a: Motion, b: Motion, atol: float = 1e-9) -> bool:
    """Same skeleton, frame rate and frames (local rotations, root positions) within ``atol``."""
    return (
        a.skeleton.names == b.skeleton.names
        and a.num_frames == b.num_frames
        and a.fps == b.fps
        and np.allclose(a.skeleton.offsets, b.skeleton.offsets, atol=atol, rtol=0)
        and np.allclose(a.local_rotations, b.local_rotations, atol=atol, rtol=0)
        and np.allclose(a.root_positions, b.root_positions, atol=atol, rtol=0)
    )


class LibraryPart:
    """The tab's motion library (``_library``), library entries, scenarios and exports."""

    @property
    def library(self) -> EditorLibrary | None:
        """The motion library of ``library:<id>`` references (setting it re-points the session)."""
        return self._library

    @library.setter
    def library(self, library: EditorLibrary | None) -> None:
        with self.lock:
            self._library = library
            self.session.sources = self._sources()
            self.save_settings()

    def _sources(self) -> MotionSources:
        return MotionSources(library=self._library)

    def _need_library(self) -> EditorLibrary:
        if self._library is None:
            raise MotionValueError("this editor has no motion library (start it with --library PATH)")
        return self._library

    def _library_ref(self, id: str) -> str:
        id = str(id).removeprefix(LIBRARY_PREFIX).strip()
        if not id or id == "(none)":
            raise MotionValueError("choose a library motion first (the library list is empty?)")
        self._need_library().get(id)  # an unknown id fails here, naming the library and close ids
        return LIBRARY_PREFIX + id

    # --- the library and scenarios -------------------------------------------------------------------

    def base_library_id(self) -> str | None:
        """The library id of the session's base motion when it is that entry exactly, else None."""
        lib = None if self._library is None else self._library.open()
        base = self.session.base
        src = str(self.session.source or "")
        from_source = src.removeprefix(LIBRARY_PREFIX) if src.startswith(LIBRARY_PREFIX) else None
        lid = base.metadata.get("library_id") or from_source
        if lib is None or not isinstance(lid, str) or lid not in lib:
            return None
        return lid if lib.id_of(base) == lid else None

    def save_to_library(self, id: str, tags: str | Mapping[str, str] = "", note: str | None = None) -> str:
        """Store the current motion in the library as ``id`` with its provenance; returns the id.

        Parents: the base motion's library id when it came from the library unchanged, otherwise
        the base motion first stored as an imported ``<id>-base`` (or the entry that already holds
        it), then every library motion the steps join or blend. Steps: the session history;
        tool: ``"editor"``. With no steps the motion is stored as an imported entry.

        Raises
        ------
        LibraryError
            ``id`` is taken, or the motion is stored already (the message names that entry).
        MotionValueError
            A bad id or tag text.
        """
        from ...library import LibraryError

        tag_map = parse_tag_text(tags) if isinstance(tags, str) else dict(tags)
        lib = self._need_library().open(create=True)
        with self.lock:
            self.commit()
            id = str(id).strip()
            motion, steps = self.session.motion, self.session.history
            if id in lib:
                raise LibraryError(f"{lib.path}: id {id!r} is taken; choose another id")
            same = lib.id_of(motion)  # checked before the base entry below is stored
            if same is not None:
                raise LibraryError(f"this motion is already in the library as {same!r}; nothing saved")
            if not steps:
                lib.add_motion(motion, id, tags=tag_map, note=note)
                self.history.mark_saved()
                self.message = f"saved library:{id} (no edits: stored as imported)"
                return id
            parent = self.base_library_id()
            if parent is None:
                what = str(self.session.source or self.session.base.metadata.get("source") or "editor")
                parent = lib.add_motion(
                    self.session.base, f"{id}-base", note=f"base of {id!r} ({what})", on_duplicate="skip"
                )
            refs = (str(r["params"].get(name, "")) for name in ("other", "chunk") for r in steps)
            used = [ref.removeprefix(LIBRARY_PREFIX) for ref in refs if ref.startswith(LIBRARY_PREFIX)]
            parents = list(dict.fromkeys([parent, *used]))
            lib.add_motion(motion, id, tags=tag_map, parents=parents, steps=steps, tool="editor", note=note)
            self.history.mark_saved()
            self.message = f"saved library:{id} ({len(steps)} steps from {parent})"
            return id

    def save_scenario(self, path: str | Path, *, overwrite: bool = False, name: str | None = None) -> Path:
        """Write the session as a scenario file (YAML, atomic): the base motion, the steps, the
        props and the body; :func:`motionsphere.run_scenario` (with this library) replays it to
        the current motion.

        The base motion is referenced as ``library:<id>`` or by its source file's absolute path
        when either gives it exactly; otherwise it is written beside the scenario as
        ``<stem>.base.csv`` (the lossless text format) and referenced relatively.

        Raises
        ------
        FileExists
            The scenario (or its base file) exists and ``overwrite`` is false.
        """
        from ...scenario.session import scenario_from_session

        path = Path(path)
        with self.lock:
            self.commit()
            base_file = path.with_name(path.name.split(".")[0] + ".base.csv")
            if not overwrite and path.exists():
                raise FileExists(f"{path} exists; tick Overwrite to replace it")
            ref = self._base_reference()
            if ref is None:
                if not overwrite and base_file.exists():
                    raise FileExists(f"{base_file} (the base motion) exists; tick Overwrite to replace it")
                save(self.session.base, base_file, overwrite=overwrite)
                ref = base_file.name
            hm = {"variant": self.model.variant, "height": self.model.height}
            in_library = ref.startswith(LIBRARY_PREFIX)
            motions = {} if in_library else {"base": {"path": ref, "fps": self.session.base.fps}}
            scenario_from_session(
                self.session,
                "base" if motions else ref,
                name=name or path.name.split(".")[0],
                humanoid=hm,
                motions=motions,
                props=self.props,
                path=path,
                overwrite=overwrite,
            )
            self.history.mark_saved()
            self.message = f"saved scenario {path.name} ({len(self.session.history)} steps)"
            return path

    def _base_reference(self) -> str | None:
        """``library:<id>`` or the source's absolute path if the runner would load the base from
        it exactly (within 1e-9), else None."""
        from ...humanoid import humanoid as make_humanoid

        base = self.session.base
        probe = make_humanoid(self.model.variant, self.model.height).rest_motion(1)
        refs = []
        lid = self.base_library_id()
        if lid is not None:
            refs.append(LIBRARY_PREFIX + lid)
        src = self.session.source
        if src is not None and not str(src).startswith(LIBRARY_PREFIX) and Path(src).is_file():
            refs.append(str(Path(src).resolve()))
        for ref in refs:
            opts = {} if ref.startswith(LIBRARY_PREFIX) else {"fps": base.fps}
            try:
                m = MotionSources(library=self._library, load_options=opts).resolve(ref, probe)
            except MotionError:
                continue
            if _same_motion(m, base):
                return ref
        return None

    # --- export -----------------------------------------------------------------------------------------

    def export(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the current motion to ``path`` (format by ending), atomically."""
        with self.lock:
            self.commit()
            written = save(self.session.motion, path, overwrite=overwrite)
            self.history.mark_saved()
            self.save_settings()
            return written

    def export_bytes(self, extension: str) -> tuple[str, bytes]:
        """The current motion as a file of the format with this ending: ``(file name, content)``."""
        with self.lock:
            self.commit()
            fmt = format_for(Path("x" + extension), writing=True)
            assert fmt.dumps is not None
            data = fmt.dumps(self.session.motion)
            stem = Path(str(self.session.source or "motion")).stem or "motion"
            self.history.mark_saved()
            self.save_settings()
            return f"{stem}-edited{extension}", data.encode("utf-8") if isinstance(data, str) else data

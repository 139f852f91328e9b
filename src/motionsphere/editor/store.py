"""The editor states by browser tab: created on first sight, kept across reloads, recovered from disk.

A tab is told apart by an id the page keeps in its ``sessionStorage`` (it survives a reload and is
distinct per tab), so a reloaded page gets its own state back, and two tabs never share one. A
duplicated tab (which copies ``sessionStorage``) asking for an id already connected gets a copy
under a new id instead. States live in memory while the server runs and on disk in the autosave
folder, so a restarted server (the page reconnects by itself) brings the tab's work back.
"""

from __future__ import annotations

import re
import secrets
import threading
from collections.abc import Callable
from pathlib import Path

from ..motion import Motion
from .state import EditorState

__all__ = ["TabStore", "default_autosave_dir"]

_TAB_ID = re.compile(r"^[A-Za-z0-9_-]{6,64}$")


def default_autosave_dir() -> Path:
    """``$XDG_CACHE_HOME/motionsphere/editor`` (default ``~/.cache/motionsphere/editor``)."""
    import os

    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "motionsphere" / "editor"


def new_tab_id() -> str:
    return secrets.token_urlsafe(9).replace("-", "x").replace("_", "y")


class TabStore:
    """Editor states by tab id.

    Parameters
    ----------
    initial : callable ``() -> (Motion, source or None)``
        The motion a new tab starts with (the file given on the command line, or the default).
    autosave_dir : path or None
        Where states are autosaved (``None``: memory only).
    """

    def __init__(
        self, initial: Callable[[], tuple[Motion, str | None]], autosave_dir: str | Path | None
    ) -> None:
        self._initial = initial
        self.autosave_dir = None if autosave_dir is None else Path(autosave_dir)
        self._states: dict[str, EditorState] = {}
        self._attached: dict[str, int] = {}  # tab id -> client id
        self._lock = threading.Lock()

    def attach(self, tab: str | None, client_id: int) -> tuple[str, EditorState, bool]:
        """The state of tab ``tab`` for client ``client_id``: ``(tab id, state, restored)``.

        A missing or malformed id, or one another live client holds, gets a new id (the latter a
        copy of that tab's motion, so a duplicated tab starts where its original was).
        """
        with self._lock:
            source: EditorState | None = None
            if tab is None or not _TAB_ID.match(tab):
                tab = new_tab_id()
            elif tab in self._attached and self._attached[tab] != client_id:
                source = self._states.get(tab)
                tab = new_tab_id()
            restored = False
            state = self._states.get(tab)
            if state is not None:
                restored = True
            elif self.autosave_dir is not None and source is None:
                state = EditorState.recover(self.autosave_dir, tab)
                restored = state is not None
            if state is None:
                if source is not None:
                    motion, src = source.session.motion, source.session.source
                else:
                    motion, src = self._initial()
                state = EditorState(motion, source=src, autosave_dir=self.autosave_dir, tab=tab)
            self._states[tab] = state
            self._attached[tab] = client_id
            return tab, state, restored

    def detach(self, tab: str, client_id: int) -> None:
        """The client left (closed or reloading): commit its drag, keep its state for a reload."""
        with self._lock:
            if self._attached.get(tab) == client_id:
                del self._attached[tab]
            state = self._states.get(tab)
        if state is not None:
            state.close()

    def state(self, tab: str) -> EditorState:
        return self._states[tab]

    @property
    def tabs(self) -> tuple[str, ...]:
        return tuple(self._states)

"""The ``motionsphere editor`` command: the browser editor (viser)."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import click

from ._common import PATH, parse_options


@contextmanager
def _stop_signals() -> Iterator[None]:
    """SIGTERM (``kill``, a service manager) stops the editor the way Ctrl-C (SIGINT) does: the
    server loop ends, the tabs' work is saved, the command exits 0. A second signal while it stops
    ends the process at once (exit code 130).

    SIGINT is handled only where it was not ignored when the command started: a job started in the
    background by a non-interactive shell (``cmd &``, ``nohup``) ignores it, and keeps doing so.
    """

    def stop(signum: int, frame: object) -> None:
        for s in handled:
            signal.signal(s, lambda *_: os._exit(130))
        raise KeyboardInterrupt

    handled = [signal.SIGTERM]
    if signal.getsignal(signal.SIGINT) != signal.SIG_IGN:
        handled.append(signal.SIGINT)
    before = {s: signal.signal(s, stop) for s in handled}
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


def register(app: click.Group) -> None:
    """Add this module's commands to ``app``."""

    @app.command("editor")
    @click.argument(
        "file",
        required=False,
        help="A motion file (any readable format) or library:<id> (an entry of --library); "
        "default: the embedded boxing hook.",
    )
    @click.option("--host", default="127.0.0.1", help="Address to listen on (127.0.0.1: this machine only).")
    @click.option("--port", type=int, default=8080, help="Port to listen on (the next free one if taken).")
    @click.option(
        "--autosave-dir",
        type=PATH,
        help="Where each tab's work is autosaved (default ~/.cache/motionsphere/editor).",
    )
    @click.option("--no-autosave", is_flag=True, help="Keep edits in memory only.")
    @click.option(
        "--out-dir",
        type=PATH,
        help="Folder that 'Save on server' and 'Save as scenario' write to (default: here).",
    )
    @click.option(
        "--library",
        type=PATH,
        help="The motion library (join/blend with its motions, 'Save to library'); default "
        "$MOTIONSPHERE_LIBRARY or the user's data folder.",
    )
    @click.option(
        "--option",
        "-O",
        multiple=True,
        metavar="KEY=VALUE",
        help="Reader option (repeatable), e.g. -O fps=100.",
    )
    @click.option(
        "--allow-origin",
        multiple=True,
        help="A web origin (http://host:port) allowed to connect besides the editor's own page "
        "(repeatable; '*' allows any). By default pages of other sites are refused.",
    )
    def editor(
        file: str | None,
        host: str,
        port: int,
        autosave_dir: Path | None,
        no_autosave: bool,
        out_dir: Path | None,
        library: Path | None,
        option: tuple[str, ...],
        allow_origin: tuple[str, ...],
    ) -> None:
        """Open the editor in the browser: pose (FK/IK), keyframes, ops, props, Motion-Sphere, export."""
        try:
            import viser  # noqa: F401
        except ImportError:
            from ..errors import MotionError

            raise MotionError("the editor needs viser: pip install 'motionsphere[editor]'") from None
        from ..editor.app import serve
        from ..editor.origin import normalise_origin
        from ..editor.state import EditorLibrary, on_humanoid

        origins = [normalise_origin(o) for o in allow_origin or ()]  # a bad one fails before loading

        lib = EditorLibrary(library)
        motion, source = None, None
        if file is not None and file.startswith("library:"):
            motion, source = on_humanoid(lib.get(file.removeprefix("library:"))), file
        elif file is not None:
            from .. import load

            motion, source = on_humanoid(load(file, **parse_options(option))), str(Path(file).resolve())
        with _stop_signals():
            serve(
                motion,
                source=source,
                host=host,
                port=port,
                autosave_dir=False if no_autosave else autosave_dir,
                export_dir=out_dir,
                library=lib,
                allow_origins=origins,
            )

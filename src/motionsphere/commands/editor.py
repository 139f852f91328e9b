"""The ``motionsphere editor`` command: the browser editor (viser)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app``."""

    @app.command()
    def editor(
        file: Annotated[
            Path | None,
            typer.Argument(help="A motion file (any readable format); default: the embedded boxing hook."),
        ] = None,
        host: Annotated[str, typer.Option(help="Address to listen on (127.0.0.1: this machine only).")] = (
            "127.0.0.1"
        ),
        port: Annotated[int, typer.Option(help="Port to listen on (the next free one if taken).")] = 8080,
        autosave_dir: Annotated[
            Path | None,
            typer.Option(help="Where each tab's work is autosaved (default ~/.cache/motionsphere/editor)."),
        ] = None,
        no_autosave: Annotated[
            bool, typer.Option("--no-autosave", help="Keep edits in memory only.")
        ] = False,
        out_dir: Annotated[
            Path | None, typer.Option(help="Folder that 'Save on server' exports to (default: here).")
        ] = None,
    ) -> None:
        """Open the editor in the browser: pose (FK/IK), keyframes, props, Motion-Sphere, export."""
        try:
            import viser  # noqa: F401
        except ImportError:
            from ..errors import MotionError

            raise MotionError("the editor needs viser: pip install 'motionsphere[editor]'") from None
        from ..editor.app import serve

        motion, source = None, None
        if file is not None:
            from .. import load
            from ..editor.state import on_humanoid

            motion, source = on_humanoid(load(file)), str(file)
        serve(
            motion,
            source=source,
            host=host,
            port=port,
            autosave_dir=False if no_autosave else autosave_dir,
            export_dir=out_dir,
        )

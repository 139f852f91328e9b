"""The browser editor (viser): load, pose, key, constrain, validate and export a motion.

* :mod:`.state` — :class:`EditorState`, one tab's model over an ``EditSession`` (no viser), one
  part per concern; :mod:`.choices` — the dropdowns' choices, from the operations registry;
* :mod:`.store` — :class:`TabStore`, the states by browser tab, autosaved and recovered;
* :mod:`.body`, :mod:`.props_view` — the humanoid and the props in the 3D scene;
* :mod:`.panels` — the GUI panels (timeline, pose, keys, props, Motion-Sphere, file);
* :mod:`.app` — :class:`EditorApp`, the server that ties them together (``motionsphere editor``).

viser is imported only by the scene and app modules (``pip install motionsphere[editor]``).
"""

from .state import EditorState

__all__ = ["EditorApp", "EditorState", "TabStore", "serve"]


def __getattr__(name: str):
    if name in ("EditorApp", "serve"):
        from . import app

        return getattr(app, name)
    if name == "TabStore":
        from .store import TabStore

        return TabStore
    raise AttributeError(f"module 'motionsphere.editor' has no attribute {name!r}")

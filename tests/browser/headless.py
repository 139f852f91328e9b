"""How the editor is served and shown in Debian's headless chromium, by the browser tests and by
``scripts/editor_gallery.py`` (which puts ``tests/`` on its path to import this)."""

from __future__ import annotations

import socket
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
VIEWPORT = {"width": 1280, "height": 800}

# viser tells a page rendering WebGL in software (SwiftShader here) so in a notification that stays
# until closed, over the control panel; it reads the renderer's name from this extension, so
# without it the page draws the same and says nothing
NO_RENDERER_NAME = """(() => {
  for (const C of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (!C) continue;
    const get = C.prototype.getExtension;
    C.prototype.getExtension = function (name) {
      return name === "WEBGL_debug_renderer_info" ? null : get.call(this, name);
    };
  }
})();"""


def free_port() -> int:
    """A TCP port of 127.0.0.1 that nothing listens on now (for the editor's server)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])

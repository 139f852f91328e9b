#!/usr/bin/env bash
# Install everything the test suite needs into .venv and run it (lint, then pytest).
# Used by the README and by CI (.ci/run); safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

# the editor's browser tests drive Debian's chromium (never a downloaded browser)
if ! [ -x /usr/bin/chromium ]; then
    SUDO=$([ "$(id -u)" = 0 ] || echo sudo)
    $SUDO apt-get update -qq && $SUDO apt-get install -y -qq chromium >/dev/null
fi

python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
# every optional format and renderer is tested, so every extra is installed (pufbx builds from source)
.venv/bin/python -m pip install --quiet -e ".[test,gltf,fbx,plots,editor,distributed]"

.venv/bin/ruff check src tests benchmarks scripts examples
.venv/bin/python -m pytest "$@"

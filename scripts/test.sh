#!/usr/bin/env bash
# Install everything the test suite needs into .venv and run it (lint, then pytest).
# Used by the README and by CI (.ci/run); safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
# every optional format and renderer is tested, so every extra is installed (pufbx builds from source)
.venv/bin/python -m pip install --quiet -e ".[test,gltf,fbx,plots,editor]"

.venv/bin/ruff check src tests benchmarks
.venv/bin/python -m pytest "$@"

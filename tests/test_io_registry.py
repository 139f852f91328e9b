"""The readers' and writers' registry: the endings table that lets a load import only its own format."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import motionsphere as ms
from motionsphere import io

DATA = Path(__file__).parent / "data"


def test_the_endings_table_is_what_the_format_modules_register():
    every = io.formats()
    endings = {e for f in every for e in f.extensions}
    assert set(io._MODULES_BY_ENDING) == endings
    for ext in endings:
        assert io._formats_for(ext) == tuple(f for f in every if ext in f.extensions), ext


def test_an_unknown_ending_still_lists_every_known_one(tmp_path):
    path = tmp_path / "take.xyz"
    path.write_text("1 2 3\n")
    with pytest.raises(ms.FormatError, match=r"known endings: .*\.bvh.*\.mvnx"):
        ms.load(path)


def test_loading_a_bvh_file_imports_no_other_reader():
    code = (
        "import sys, motionsphere as ms\n"
        "ms.load(sys.argv[1])\n"
        "others = {'asfamc', 'fbx', 'gltf', 'mvnx', 'openia', 'text', 'xsens_mt'}\n"
        "print(sorted(m for m in others if 'motionsphere.io.' + m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(DATA / "arm.bvh")], capture_output=True, text=True,
                         check=True)  # fmt: skip
    assert out.stdout.strip() == "[]"

"""What ``import motionsphere`` (and reading a file) imports: heavy libraries only where they are used.

Each check runs in a fresh interpreter and looks at ``sys.modules``, so it is a statement about the
import graph, not a timing.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms

#: Libraries that cost more to import than reading a small motion file takes.
HEAVY = ("scipy", "matplotlib", "plotly", "viser", "polars", "pyarrow", "pandas", "yaml", "sqlite3",
         "typer", "pydantic", "rich", "click", "dask")  # fmt: skip


def _modules_after(code: str) -> set[str]:
    """Every module in ``sys.modules`` after running ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def _imported_after(code: str) -> list[str]:
    """The top-level packages of :data:`HEAVY` in ``sys.modules`` after running ``code``."""
    return sorted({m.split(".")[0] for m in _modules_after(code)} & set(HEAVY))


def test_import_motionsphere_imports_no_heavy_library():
    assert _imported_after("import motionsphere") == []


def test_reading_a_bvh_file_and_its_fk_import_no_heavy_library():
    path = require_shared_data("bvh-cmu", "01_01.bvh")
    code = f"import motionsphere as ms\nm = ms.load({str(path)!r})\nm.global_positions, m.end_site_positions"
    assert _imported_after(code) == []


def test_mapping_a_bvh_file_onto_the_humanoid_imports_no_heavy_library():
    """What ``motionsphere info`` does besides parsing its arguments: read, calibrate, map."""
    path = require_shared_data("bvh-cmu", "01_01.bvh")
    assert _imported_after(f"import motionsphere as ms\nms.to_humanoid(ms.load({str(path)!r}))") == []


@pytest.mark.parametrize("words", [["--help"], ["info", "--help"], ["info"], ["info", "--json"]])
def test_the_commands_start_up_for_info_imports_click_alone(words):
    """``motionsphere info 01_01.bvh`` (and the help) through ``cli.main``, the entry point: the
    command line is parsed by click, never typer or pydantic, and no scipy, editor or plotting."""
    args = [*words, str(require_shared_data("bvh-cmu", "01_01.bvh"))] if words[-1] != "--help" else words
    code = f"import sys\nfrom motionsphere.cli import main\nassert main({args!r}) == 0, 'the command failed'"
    loaded = _modules_after(code)
    assert sorted({m.split(".")[0] for m in loaded} & set(HEAVY)) == ["click"]
    assert not {m for m in loaded if m.startswith(("motionsphere.editor", "motionsphere.sphere.render"))}


def test_the_public_names_still_resolve_lazily():
    code = "import motionsphere as ms\nprint(all(hasattr(ms, n) for n in ms.__all__))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "True"
    assert set(ms.__all__) <= set(dir(ms))
    from motionsphere import JointLimits, reach, validate  # noqa: F401 - names imported on first use


@pytest.mark.parametrize("order", ["ZXY", "xyz", "ZYX"])
def test_scipy_is_imported_on_first_use_of_the_euler_helpers(order):
    from motionsphere.rotations import euler_from_quat, quat_from_euler

    angles = np.array([[0.3, -0.2, 1.1], [0.0, 0.0, 0.0]])
    assert np.allclose(euler_from_quat(quat_from_euler(angles, order), order), angles)


def test_the_virtual_sensor_constant_is_the_matrix_it_names():
    from motionsphere.io.openia import VIRTUAL_SENSOR_WXYZ
    from motionsphere.rotations import quat_from_matrix

    m = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    assert np.array_equal(VIRTUAL_SENSOR_WXYZ, quat_from_matrix(m))  # bit for bit

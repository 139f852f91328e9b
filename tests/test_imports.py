"""What ``import motionsphere`` (and reading a file) imports: heavy libraries only where they are used.

Each check runs in a fresh interpreter and looks at ``sys.modules``, so it is a statement about the
import graph, not a timing.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms

#: Modules that cost more to import than reading a small motion file takes: each with its submodules.
#: ``numpy.ma`` is what ``np.median``, ``np.percentile`` and ``np.unique`` import on their first call.
HEAVY = ("scipy", "matplotlib", "plotly", "viser", "polars", "pyarrow", "pandas", "yaml", "sqlite3",
         "typer", "pydantic", "rich", "click", "dask", "numpy.ma", "numpy.random")  # fmt: skip
#: What ``import motionsphere`` runs of the package: the values (a Motion, its FK), the humanoid, and
#: the seam through which the calibration reaches its files; ``load`` and ``save`` import the formats.
CORE = ("motionsphere", "motionsphere._cache", "motionsphere.errors", "motionsphere.forward",
        "motionsphere.rotations", "motionsphere.skeleton", "motionsphere.motion", "motionsphere.humanoid",
        "motionsphere.kinematics", "motionsphere.kinematics.calibration_port")  # fmt: skip
#: Standard modules ``import numpy`` does not import and ``import motionsphere`` needs not: each costs
#: a few milliseconds (pathlib: urllib.parse, ipaddress; tempfile: random, shutil, bz2, lzma,
#: hashlib), imported where used.
SLOW_STDLIB = ("pathlib", "tempfile", "shutil", "random", "hashlib", "pkgutil", "json", "xml", "logging",
               "subprocess", "asyncio", "zipfile", "tomllib", "importlib.resources")  # fmt: skip


def _modules_after(code: str) -> set[str]:
    """Every module in ``sys.modules`` after running ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport sys\nprint(' '.join(['--modules--', *sys.modules]))"  # the probe imports nothing
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return set(out.strip().splitlines()[-1].split()[1:])


def _among(modules: set[str], names: tuple[str, ...]) -> list[str]:
    """The entries of ``names`` that ``modules`` holds, or a submodule of."""
    return sorted(n for n in names if any(m == n or m.startswith(n + ".") for m in modules))


def _imported_after(code: str) -> list[str]:
    """The entries of :data:`HEAVY` in ``sys.modules`` after running ``code``."""
    return _among(_modules_after(code), HEAVY)


def test_import_motionsphere_imports_no_heavy_library():
    assert _imported_after("import motionsphere") == []


def test_import_motionsphere_runs_the_core_modules_alone():
    """Everything else (the Motion-Sphere, editing, kinematics beyond FK, each file format) is
    imported on first use; standard modules that numpy does not import are imported where used."""
    loaded = _modules_after("import motionsphere")
    ours = sorted(m for m in loaded if m.split(".")[0] == "motionsphere")
    assert ours == sorted(CORE), f"imported besides the core: {sorted(set(ours) - set(CORE))}"
    assert _among(loaded, SLOW_STDLIB) == []


def test_reading_a_bvh_file_and_its_fk_import_no_heavy_library():
    """Not numpy.ma either: the reader's medians and distinct frames go without np.median / np.unique."""
    path = require_shared_data("bvh-cmu", "01_01.bvh")
    code = f"import motionsphere as ms\nm = ms.load({str(path)!r})\nm.global_positions, m.end_site_positions"
    assert _imported_after(code) == []


#: What mapping onto the humanoid imports besides: the hinge calibration's and the standing test's
#: medians and percentiles (np.median, np.percentile) import numpy.ma.
MAPPING_IMPORTS = ["numpy.ma"]


def test_mapping_a_bvh_file_onto_the_humanoid_imports_no_heavy_library():
    """What ``motionsphere info`` does besides parsing its arguments: read, calibrate, map."""
    path = require_shared_data("bvh-cmu", "01_01.bvh")
    code = f"import motionsphere as ms\nms.to_humanoid(ms.load({str(path)!r}))"
    assert _imported_after(code) == MAPPING_IMPORTS


@pytest.mark.parametrize("words", [["--help"], ["info", "--help"], ["info"], ["info", "--json"]])
def test_the_commands_start_up_for_info_imports_click_alone(words):
    """``motionsphere info 01_01.bvh`` (and the help) through ``cli.main``, the entry point: the
    command line is parsed by click, never typer or pydantic, and no scipy, editor or plotting."""
    args = [*words, str(require_shared_data("bvh-cmu", "01_01.bvh"))] if words[-1] != "--help" else words
    code = f"import sys\nfrom motionsphere.cli import main\nassert main({args!r}) == 0, 'the command failed'"
    loaded = _modules_after(code)
    expected = ["click"] if words[-1] == "--help" else sorted(["click", *MAPPING_IMPORTS])
    assert _among(loaded, HEAVY) == expected
    assert not {m for m in loaded if m.startswith(("motionsphere.editor", "motionsphere.sphere.render"))}


def test_the_public_names_still_resolve_lazily():
    code = "import motionsphere as ms\nprint(all(hasattr(ms, n) for n in ms.__all__))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "True"
    assert set(ms.__all__) <= set(dir(ms))
    from motionsphere import JointLimits, reach, validate  # noqa: F401 - names imported on first use


def test_the_formats_are_imported_by_their_first_use():
    code = ("import sys\nimport motionsphere as ms\nassert 'motionsphere.io' not in sys.modules\n"
            "print(ms.load.__module__, ms.save.__module__, len(ms.io.formats()) > 5)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["motionsphere.io", "motionsphere.io", "True"]


def test_the_calibration_reaches_its_files_before_the_formats_are_imported():
    """The kinematics layer reads session folders and calibration files through the seam the io layer
    fills; ``import motionsphere`` fills it with functions that import io on their first call."""
    folder = require_shared_data("bvh-cmu")
    code = f"""import sys
import motionsphere
from motionsphere.kinematics.calibration_port import calibration_files
assert "motionsphere.io" not in sys.modules
found = calibration_files().members({str(folder)!r})
from motionsphere.io import calibration_files as io_files
assert calibration_files().members is io_files.session_members, "io installs its own on import"
print(" ".join(p.name for p in found))"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == sorted(p.name for p in folder.glob("*.bvh"))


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

"""The package's shape: imports point down the layer order, modules and functions stay small.

Every import of every module is read from its syntax tree — at module level, inside functions and
under ``if TYPE_CHECKING`` — so an import hidden in a function body counts as much as one at the
top. The layer order is the one ``docs/architecture.md`` states.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "motionsphere"

#: The layers, lowest first. A module may import its own layer and the layers before it. The core
#: modules are layers of their own, in this order; ``_cache`` is below everything.
LAYERS = (
    "_cache", "errors", "rotations", "forward", "skeleton", "motion", "bounds", "testing", "humanoid",
    "kinematics", "io", "constraints", "edit", "evaluate", "sphere", "report", "library", "scenario", "demo",
    "motionsphere",  # the package root: the public API, which re-exports the layers up to scenario
    "editor", "commands", "cli", "__main__",
)  # fmt: skip

MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 120

#: Modules and functions other issues are reworking now, over the limits until their work lands
#: (each entry must still be over its limit: the list cannot go stale).
PENDING_MODULES: dict[str, str] = {}
PENDING_FUNCTIONS: dict[str, str] = {}


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _name(path: Path) -> str:
    parts = ("motionsphere", *path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


@cache
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text("utf-8"), str(path))


def _imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every import of the package in ``path``, relative ones resolved."""
    name = _name(path)
    return _imports_in(_tree(path), name if path.name == "__init__.py" else name.rpartition(".")[0])


def _imports_in(tree: ast.Module, package: str) -> list[tuple[int, str]]:
    """The imports of the package in ``tree``, a module of ``package`` (anywhere in the tree)."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                stem = ".".join(parts[: len(parts) - node.level + 1])
                if node.module:
                    found.append((node.lineno, f"{stem}.{node.module}"))
                else:  # from . import x: x is a module, or a name of the package ``stem``
                    found += [(node.lineno, _module_or_package(f"{stem}.{a.name}")) for a in node.names]
            else:
                found.append((node.lineno, node.module or ""))
    return [(line, m) for line, m in found if m == "motionsphere" or m.startswith("motionsphere.")]


def _module_or_package(name: str) -> str:
    """``name`` if it is a module of the package, else the package that holds the name."""
    path = PACKAGE.joinpath(*name.split(".")[1:])
    return name if path.with_suffix(".py").is_file() or path.is_dir() else name.rpartition(".")[0]


def _rank(module: str) -> int:
    layer = _layer(module)
    if layer not in LAYERS:
        raise AssertionError(f"{module}: its layer {layer!r} is not in LAYERS (docs/architecture.md)")
    return LAYERS.index(layer)


def test_every_module_has_a_layer():
    for path in _modules():
        _rank(_name(path))


#: Modules other issues are reworking now that still import upward until their work lands.
PENDING_UPWARD: dict[str, str] = {}


def test_imports_point_down_the_layer_order():
    upward = []
    for path in _modules():
        me = _name(path)
        if me == "motionsphere":  # the root re-exports the layers
            continue
        for line, target in _imports(path):
            if _rank(target) > _rank(me) and path.relative_to(PACKAGE).as_posix() not in PENDING_UPWARD:
                upward.append(f"{path.relative_to(PACKAGE)}:{line}: {me} imports {target}")
    assert not upward, "upward imports:\n" + "\n".join(upward)
    for pending in PENDING_UPWARD:  # the list cannot go stale
        path = PACKAGE / pending
        assert any(_rank(t) > _rank(_name(path)) for _, t in _imports(path)), f"{pending} imports down now"


def test_the_import_reader_sees_imports_inside_functions():
    """The reader is not blind to the imports the layer test is about (a test that can fail)."""
    text = "def f():\n    from ..editor import app\n    if True:\n        import motionsphere.cli\n"
    found = [m for _, m in _imports_in(ast.parse(text), "motionsphere.kinematics")]
    assert found == ["motionsphere.editor", "motionsphere.cli"]
    assert all(_rank(m) > _rank("motionsphere.kinematics.ik") for m in found)


def _long_functions() -> dict[str, int]:
    out = {}
    for path in _modules():
        rel = path.relative_to(PACKAGE).as_posix()
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    out[f"{rel}:{node.name}"] = length
    return out


def test_no_module_is_over_the_limit():
    long = {}
    for path in _modules():
        rel = path.relative_to(PACKAGE).as_posix()
        lines = len(path.read_text("utf-8").splitlines())
        if lines > MAX_MODULE_LINES:
            long[rel] = lines
    over = {k: v for k, v in long.items() if k not in PENDING_MODULES}
    assert not over, f"modules over {MAX_MODULE_LINES} lines: {over}"
    stale = sorted(set(PENDING_MODULES) - set(long))
    assert not stale, f"no longer over the limit, drop from PENDING_MODULES: {stale}"


def test_no_function_is_over_the_limit():
    long = _long_functions()
    over = {k: v for k, v in long.items() if k not in PENDING_FUNCTIONS}
    assert not over, f"functions over {MAX_FUNCTION_LINES} lines: {over}"
    stale = sorted(set(PENDING_FUNCTIONS) - set(long))
    assert not stale, f"no longer over the limit, drop from PENDING_FUNCTIONS: {stale}"


@pytest.mark.parametrize("doc", ["docs/architecture.md"])
def test_the_architecture_doc_states_the_layer_order(doc):
    text = (PACKAGE.parents[1] / doc).read_text("utf-8")
    order = [layer for layer in LAYERS if layer not in ("_cache", "testing", "motionsphere", "__main__")]
    start = text.find("\nLayer order:")
    paragraph = text[start:].split("\n\n")[0] if start >= 0 else ""
    flat = [w.strip("` ,.\n") for w in paragraph.removeprefix("\nLayer order:").split("→")]
    assert flat == order, f"{doc}: 'Layer order:' line says {flat}, the test holds {order}"

"""The README: exactly the two set-up commands (the editor; the test suite, which CI runs), and
Python examples that run as written."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_main_command_opens_the_editor():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2, "the README shows exactly two set-up commands"
    main, tests = (b.strip() for b in blocks)
    assert main.endswith("motionsphere editor") and "[editor]" in main
    assert tests == "bash scripts/test.sh"
    assert "scripts/test.sh" in (ROOT / ".ci" / "run").read_text()


def test_readme_python_examples_run(tmp_path, monkeypatch):
    """Every Python block of the README runs as written (from the project folder's point of view)."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    code = "\n".join(blocks)
    code = code.replace('"../shared/', f'"{ROOT.parent}/shared/').replace('"examples/', f'"{ROOT}/examples/')
    exec(compile(code, "README.md", "exec"), {})

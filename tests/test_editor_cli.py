"""`motionsphere editor` through the real entry point: it serves the page and stops on Ctrl-C."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _editor(*args: str) -> subprocess.Popen:
    exe = Path(sys.executable).parent / "motionsphere"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "motionsphere"]
    return subprocess.Popen(
        [*cmd, "editor", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
    )


def _address(proc: subprocess.Popen, timeout: float = 60.0) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                pytest.fail(f"the editor exited ({proc.returncode}): {proc.stderr.read()}")
            continue
        found = re.search(r"motionsphere editor: (http://\S+)", line)
        if found:
            return found.group(1)
    pytest.fail("the editor printed no address")


@pytest.mark.parametrize("file", [None, DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"])
def test_editor_serves_the_page_and_stops_on_ctrl_c(tmp_path, file):
    port = _free_port()
    args = ["--port", str(port), "--autosave-dir", str(tmp_path / "autosave"), "--out-dir", str(tmp_path)]
    proc = _editor(*([str(file)] if file else []), *args)
    try:
        url = _address(proc)
        assert url == f"http://127.0.0.1:{port}"  # this machine only, unless told otherwise
        with urllib.request.urlopen(url, timeout=30) as r:
            assert r.status == 200 and b"<html" in r.read().lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_editor_reader_options(tmp_path):
    file = DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"
    proc = _editor(str(file), "-O", "fps=100", "--no-autosave", "--port", str(_free_port()))
    try:
        _address(proc)
    finally:
        proc.kill()
    bad = _editor(str(file), "-O", "speed=3", "--port", str(_free_port()))
    out, err = bad.communicate(timeout=60)
    assert bad.returncode == 2 and "speed" in err and "Traceback" not in err


def test_editor_on_a_missing_file_is_a_one_line_error(tmp_path):
    proc = _editor(str(tmp_path / "nope.bvh"), "--port", str(_free_port()))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "Traceback" not in err
    assert "nope.bvh" in err and len([x for x in err.splitlines() if x.strip()]) == 1

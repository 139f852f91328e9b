"""The study examples/study_validation.py, run as a user would, into a temporary folder: the figures
docs/study_validation.md states, among them the CMU hands' neutral variants of its §6."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import require_shared_data

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "study_validation.py"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    require_shared_data("openia-unit-motions")
    require_shared_data("bvh-cmu", "131_01.bvh")
    out = tmp_path_factory.mktemp("study-validation")
    cmd = [sys.executable, str(EXAMPLE), "-o", str(out), "--no-pictures"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return out, r.stdout, json.loads((out / "results.json").read_text())


def test_the_study_writes_its_tables_and_figures(study):
    out, stdout, res = study
    assert "sensed: 38 / 52 files pass, 0.52 %" in stdout and "mocap: 0.18 % flagged" in stdout
    tables = (out / "tables.md").read_text()
    assert "## Optical mocap (CMU): verdicts" in tables and "## CMU hands' neutral: variants" in tables
    assert res["mocap"]["131_02.bvh"]["ok"] and not res["mocap"]["131_01.bvh"]["ok"]
    assert set(res["mocap"]["131_01.bvh"]["violations"]) == {"r_hand", "l_hand"}


def test_no_hands_neutral_passes_131_01_and_taking_the_hanging_bend_off_flags_more_right_hand(study):
    """§6, a third look: the hanging right hand's bend (~32-34°) taken off, whole or in part, never
    clears CMU 131_01's right hand, and the whole of it flags more of it and some of 131_02's."""
    hands = study[2]["hands"]
    assert hands["131_01.bvh"]["bend_deg"]["r_hand"] > 30 and hands["131_02.bvh"]["bend_deg"]["r_hand"] > 30
    assert hands["131_01.bvh"]["bend_deg"]["l_hand"] < 12 and hands["01_01.bvh"]["bend_deg"]["r_hand"] == 0
    v01, v02 = hands["131_01.bvh"]["variants"], hands["131_02.bvh"]["variants"]
    default = v01["its twist (the default)"]["hands"]
    assert default == {"r_hand": 224, "l_hand": 115}
    assert all(not v["ok"] and v["hands"]["r_hand"] >= 200 for v in v01.values())
    assert v01["twist and swing (the full neutral)"]["hands"]["r_hand"] > default["r_hand"]
    assert v02["its twist (the default)"]["ok"]
    assert v02["twist and swing (the full neutral)"]["hands"]["r_hand"] > 0
    # the rig's own frames read the same radial deviation as the validator (AAOS: 20°)
    rig = hands["131_01.bvh"]["rig_wrist_deg"]
    assert all(rig[h]["flagged_radial_median_max"][0] > 40 for h in ("r_hand", "l_hand"))

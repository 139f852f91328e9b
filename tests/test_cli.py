"""The motionsphere command, run through its real entry point in a subprocess."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import motionsphere as ms

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
BVH = DATA / "bvh-cmu" / "01_01.bvh"
OPENIA = DATA / "openia-unit-motions" / "chest" / "CH_UM01.txt"


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).parent / "motionsphere"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "motionsphere"]
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([*cmd, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=120)


@pytest.fixture(scope="module", autouse=True)
def _data_present():
    if not BVH.exists() or not OPENIA.exists():
        pytest.fail(f"shared test data missing under {DATA}")


def assert_user_error(r: subprocess.CompletedProcess, *fragments: str) -> None:
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def test_help():
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("info", "convert", "demo"):
        assert cmd in r.stdout


def test_info_bvh_text_and_json():
    r = run("info", str(BVH))
    assert r.returncode == 0, r.stderr
    assert "format    bvh" in r.stdout
    assert "frames    2752 at 120 Hz (22.925 s)" in r.stdout
    assert "Hips (root)" in r.stdout and "      LeftUpLeg" in r.stdout
    assert "bounds" in r.stdout
    j = json.loads(run("info", str(BVH), "--json").stdout)
    assert j["frames"] == 2752 and j["fps"] == 120 and j["format"] == "bvh"
    assert {"name": "LeftUpLeg", "parent": "LHipJoint"} in j["joints"]
    assert any("cmu" in w for w in j["warnings"])  # the inferred unit is stated


def test_info_openia_states_frame_rate_and_extra_row():
    r = run("info", str(OPENIA), "--json")
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    assert j["format"] == "openia" and j["fps"] == 60 and j["frames"] == 195
    text = " ".join(j["warnings"])
    assert "60" in text and "196" in text
    r = run("info", str(OPENIA), "-O", "fps=100")
    assert "at 100 Hz" in r.stdout


def test_convert_to_humanoid_and_back(tmp_path: Path):
    out = tmp_path / "jump.txt"
    r = run("convert", str(BVH), str(out), "--humanoid")
    assert r.returncode == 0, r.stderr
    assert out.exists() and "wrote" in r.stdout
    m = ms.load(out)
    assert m.num_frames == 2752
    bvh_out = tmp_path / "jump.bvh"
    assert run("convert", str(BVH), str(bvh_out), "--humanoid").returncode == 0
    h = ms.load(bvh_out)
    assert set(ms.SEGMENTS) <= set(h.skeleton.names)


def test_convert_never_overwrites_unless_asked(tmp_path: Path):
    target = tmp_path / "x.bvh"
    target.write_text("precious")
    r = run("convert", str(BVH), str(target))
    assert_user_error(r, str(target), "overwrite")
    assert target.read_text() == "precious"
    assert run("convert", str(BVH), str(target), "--overwrite").returncode == 0
    assert ms.load(target).num_frames == 2752
    r = run("convert", str(target), str(target), "--overwrite")
    assert_user_error(r, "source")


def test_demo_writes_bvh_and_openia(tmp_path: Path):
    r = run("demo", "--out", str(tmp_path / "d"))
    assert r.returncode == 0, r.stderr
    assert "boxing hook" in r.stdout
    bvh = ms.load(tmp_path / "d" / "hook.bvh")
    txt = ms.load(tmp_path / "d" / "hook.txt")
    assert bvh.num_frames == txt.num_frames == 81
    assert run("demo", "--out", str(tmp_path / "d"), "--variant", "female", "--height", "1.6").returncode == 0
    assert_user_error(run("demo", "--out", str(tmp_path / "e"), "--variant", "giant"), "variant")


def test_bad_inputs_give_one_line_and_exit_2(tmp_path: Path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n}\n"
                   "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 x 0\n")  # fmt: skip
    assert_user_error(run("info", str(bad)), f"{bad}:11")
    assert_user_error(run("info", str(tmp_path / "missing.bvh")), "no such file")
    (tmp_path / "x.xyz").write_text("1 2 3")
    assert_user_error(run("info", str(tmp_path / "x.xyz")), "known endings")
    assert_user_error(run("info", str(BVH), "-O", "colour=red"), "valid options")
    assert_user_error(run("info", str(BVH), "-O", "nonsense"), "KEY=VALUE")
    junk = tmp_path / "junk.bvh"
    junk.write_bytes(os.urandom(2000))
    assert_user_error(run("info", str(junk)), str(junk))


def test_validate_and_repair_exit_codes(tmp_path: Path):
    unit = DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"
    r = run("validate", str(unit), "--json")
    assert r.returncode == 1, r.stderr  # the sensed forearm leaves its hinge: a violation
    report = json.loads(r.stdout)
    assert report["ok"] is False and report["bones"]["r_lower_arm"]["frames"]
    out = tmp_path / "fixed.bvh"
    r = run("repair", str(unit), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "after: OK" in r.stdout and out.exists()
    r = run("validate", str(out), "--json")
    fixed = json.loads(r.stdout)
    assert all(not b["frames"] for b in fixed["bones"].values())
    assert_user_error(run("validate", str(tmp_path / "none.bvh")), "no such file")


def test_contacts_with_props(tmp_path: Path):
    props = tmp_path / "props.json"
    target = {"kind": "sphere", "id": "target", "center": [0.5, -0.2, 1.3], "radius": 0.1}
    props.write_text(json.dumps([target, {"kind": "ground"}]))
    unit = DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"
    r = run("contacts", str(unit), "--props", str(props), "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert "target" in json.dumps(report)
    props.write_text("[{")
    assert_user_error(run("contacts", str(unit), "--props", str(props)), str(props))


def test_sphere_pictures(tmp_path: Path):
    unit = DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"
    cases = ((["--bone", "r_lower_arm"], "a.png"), (["--limb", "right_arm"], "b.html"), ([], "c.pdf"))
    for args, name in cases:
        r = run("sphere", str(unit), *args, "-o", str(tmp_path / name))
        assert r.returncode == 0, r.stderr
        assert (tmp_path / name).stat().st_size > 10_000
        assert (tmp_path / name).stat().st_mode & 0o044  # readable by others, like any plain file
    assert_user_error(run("sphere", str(unit), "--bone", "tail", "-o", str(tmp_path / "x.png")), "tail")

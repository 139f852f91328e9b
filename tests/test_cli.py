"""The motionsphere command, run through its real entry point in a subprocess."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import motionsphere as ms

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
BVH = DATA / "bvh-cmu" / "01_01.bvh"
OPENIA = DATA / "openia-unit-motions" / "chest" / "CH_UM01.txt"


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).parent / "motionsphere"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "motionsphere"]
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([*cmd, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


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


# --- for newcomers: help, usage errors, messages in the command line's words ------------------------


def _commands() -> list[list[str]]:
    """Every command and subcommand, as the words that run it."""
    from motionsphere.cli import app

    out: list[list[str]] = []

    def walk(cmd, words):
        out.append(words)
        for name, sub in sorted(getattr(cmd, "commands", {}).items()):
            walk(sub, [*words, name])

    walk(app, [])
    return out


def test_help_is_plain_text_with_units_and_no_metavar_on_flags():
    r = run("validate", "--help")
    assert r.returncode == 0
    assert "Allowed excursion outside a joint's area [deg]; default 5 (IMU)" in " ".join(r.stdout.split())
    assert "-O, --option KEY=VALUE" in r.stdout
    assert r.stdout.startswith("Usage: motionsphere validate [OPTIONS] FILE\n")
    assert "  FILE  A motion file (mapped onto the humanoid first)." in r.stdout  # arguments have help
    assert "Distance that counts as touching [m]." in " ".join(run("contacts", "--help").stdout.split())
    for words in _commands():
        text = run(*words, "--help").stdout
        assert text.startswith("Usage: motionsphere"), words
        assert "<bool>" not in text and "╭" not in text, (words, text)


def test_every_argument_has_its_help_and_the_commands_come_in_a_sessions_order():
    import click

    from motionsphere.cli import app

    def walk(cmd, words):
        for p in cmd.params:
            assert not isinstance(p, click.Argument) or p.help, (words, p.name)
        for name, sub in getattr(cmd, "commands", {}).items():
            walk(sub, [*words, name])

    walk(app, [])
    text = run("--help").stdout
    listed = [line.split()[0] for line in text.split("Commands:")[1].splitlines() if line.strip()]
    assert listed[:4] == ["info", "convert", "validate", "repair"] and listed[-2:] == ["library", "scenario"]
    assert "Positional arguments:\n  FILE  A motion file.\n" in run("info", "--help").stdout
    text = run("library", "--help").stdout
    assert [line.split()[0] for line in text.split("Commands:")[1].splitlines() if line.strip()][:3] == [
        "init", "add", "list"
    ]  # fmt: skip


def test_usage_errors_are_one_line_and_exit_2():
    unit = str(DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt")
    assert_user_error(run("validate"), "Missing argument 'FILE'", "motionsphere validate --help")
    assert_user_error(run("validate", unit, "--tol", "3"), "--tol", "--tolerance")
    assert_user_error(run("nosuch"), "No such command 'nosuch'")
    assert_user_error(run("validate", unit, "--tolerance", "-3"), "'--tolerance'", "[0, 180) deg", "-3")
    assert_user_error(run("validate", unit, "--tolerance", "abc"), "'--tolerance'")
    assert_user_error(run("sphere", unit, "--tolerance", "95", "-o", "x.png"), "'--tolerance'", "[0, 90) deg")
    assert_user_error(run("demo", "--fps", "0"), "'--fps'")
    r = run("sphere", unit, "--bone", "r_lower_arm", "--body", "-o", "x.png")
    assert_user_error(r, "--bone", "--body")
    r = run()  # no command: the help, as asked
    assert r.returncode == 0 and "Usage: motionsphere" in r.stdout and "Commands" in r.stdout


def test_hints_name_the_commands_flags_not_python_arguments(tmp_path: Path):
    ambiguous = tmp_path / "take.txt"  # .txt: OpenIA or Xsens MT export
    ambiguous.write_text("HIERARCHY\n")
    assert_user_error(run("info", str(ambiguous)), str(ambiguous), "give --format")
    r = run("validate", str(ambiguous))
    assert_user_error(r, "give -O format=")
    assert "pass " not in r.stderr
    amc = tmp_path / "01_01.amc"  # an AMC file without its ASF skeleton beside it
    amc.write_bytes((DATA / "asfamc-cmu" / "01_01.amc").read_bytes())
    r = run("info", str(amc))
    assert_user_error(r, str(amc), "-O asf=")
    assert "pass " not in r.stderr
    r = run("info", str(OPENIA))
    assert r.returncode == 0 and "-O fps=" in r.stdout and "pass fps" not in r.stdout  # the warnings too


def test_errors_name_their_file(tmp_path: Path):
    unit = str(DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt")
    props = tmp_path / "props.json"
    cases = {
        '{"kind": "sphere"}': "got an object",
        '[{"kind": "sphere", "center": [0, 0, 1]}]': "prop 1: a sphere needs",
        "[null]": "prop 1: null, not an object",
        '[{"kind": "ground"}, 3]': "prop 2: a number, not an object",
    }
    for text, fragment in cases.items():
        props.write_text(text)
        r = run("contacts", unit, "--props", str(props))
        assert_user_error(r, f"{props}: ", fragment)
        assert "NoneType" not in r.stderr and "got int" not in r.stderr
    assert_user_error(run("contacts", unit, "--props", str(tmp_path / "missing.json")),
                      f"{tmp_path / 'missing.json'}: No such file or directory")  # fmt: skip
    assert "Errno" not in run("contacts", unit, "--props", str(tmp_path / "missing.json")).stderr
    afile = tmp_path / "a-file"
    afile.write_text("")
    r = run("demo", "--out", str(afile))
    assert_user_error(r, str(afile), "folder")
    assert "Errno" not in r.stderr
    scenario = tmp_path / "nohook.yaml"
    text = (ROOT / "examples" / "scenarios" / "double_tap_hook.yaml").read_text()
    scenario.write_text(text.replace("\nmotion: hook\n", "\nmotion: nohook\n"))
    root = str(DATA / "openia-unit-motions")
    assert_user_error(run("scenario", "run", str(scenario), "--data-root", root), f"{scenario}: ", "'nohook'")
    scenario.write_text(text.replace("humanoid: {variant: male, height: 1.75}", "humanoid: [male, 1.75]"))
    r = run("scenario", "run", str(scenario), "--data-root", root)
    assert_user_error(r, f"{scenario}:", "humanoid: must be a mapping, got a list")
    assert "LineList" not in r.stderr


def test_convert_refuses_a_folder_or_an_unwritable_ending_before_reading(tmp_path: Path):
    missing = tmp_path / "not-read.bvh"  # never read: the target is refused first
    assert_user_error(run("convert", str(missing), str(tmp_path)), f"{tmp_path}: is a folder", "not-read.bvh")
    r = run("convert", str(missing), str(tmp_path / "out.xyz"))
    assert_user_error(r, "out.xyz", "'.xyz'", ".bvh")
    assert "pass format" not in r.stderr


def test_outputs_that_exist_are_refused_before_any_work(tmp_path: Path):
    unit = str(DATA / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt")
    existing = tmp_path / "report.html"
    existing.write_text("precious")
    r = run("compare", unit, unit, "-o", str(existing))
    assert_user_error(r, str(existing), "--overwrite")
    assert r.stdout == "" and existing.read_text() == "precious"  # no table printed, nothing written
    for args in (["repair", unit, "-o"], ["sphere", unit, "-o"]):
        r = run(*args, str(existing))
        assert_user_error(r, str(existing), "--overwrite")
        assert r.stdout == "" and "overwrite=True" not in r.stderr


def test_a_sweep_file_alone_needs_no_format_line(tmp_path: Path):
    sweeps = ROOT / "tests" / "data" / "variations"
    (tmp_path / "hook_200.yaml").write_bytes((sweeps / "hook_200.yaml").read_bytes())
    text = (sweeps / "hook_200.sweep.yaml").read_text().replace("format: motionsphere-sweep\n", "")
    assert "format:" not in text
    plain = tmp_path / "plain.sweep.yaml"
    plain.write_text(text)
    section = tmp_path / "section.yaml"  # docs/variations.md: a top level of variations: {...}
    section.write_text("variations:\n" + "".join(f"  {line}\n" for line in text.splitlines()))
    for sweep in (plain, section):
        out = tmp_path / sweep.stem
        r = run("variations", str(sweep), "-n", "1", "-o", str(out), "--serial", "--data-root",
                str(DATA / "openia-unit-motions"))  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert "1 computed" in r.stdout and len(list((out / "motions").iterdir())) == 1
    r = run("variations", str(tmp_path / "hook_200.yaml"), "-n", "1", "-o", str(tmp_path / "x"))
    assert_user_error(r, "hook_200.yaml: ", "--sweep")


def test_info_names_the_clip_it_read_and_the_others():
    glb = DATA / "gltf" / "RobotExpressive.glb"
    r = run("info", str(glb))
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("clip"))
    assert "Dance (1 of 14" in line and "-O clip=NAME" in line and "Wave" in line and "Idle" in line
    r = run("info", str(glb), "-O", "clip=Wave", "--json")
    j = json.loads(r.stdout)
    assert j["clip"] == "Wave" and len(j["clips"]) == 14
    r = run("info", str(BVH))  # a file of one motion says nothing of clips
    assert "clip" not in r.stdout


def test_a_set_override_that_is_not_key_value_is_one_line():
    scenario = ROOT / "examples" / "scenarios" / "double_tap_hook.yaml"
    assert_user_error(run("scenario", "check", str(scenario), "--set", "humanoid.height"),
                      "override 'humanoid.height' is not KEY=VALUE")  # fmt: skip

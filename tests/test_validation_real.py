"""Validation that tells valid from invalid on real data: figures with margins, injected errors found,
the anatomical ranges against the editing limits, and the CLI as a user runs it."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms
from motionsphere.cli import main
from motionsphere.demo import boxing_hook
from motionsphere.evaluate.inject import INJECTIONS, inject
from motionsphere.kinematics.limits import JointLimits, _humanoid_limits
from motionsphere.rotations import quat_exp, quat_multiply
from motionsphere.sphere.validate import data_source

ROT = ("sphere", "twist")


def flagged_share(motions) -> float:
    n = total = 0
    for m in motions:
        r = ms.validate(m, checks=ROT)
        n += sum(int(np.union1d(b.frames, b.twist_frames).size) for b in r.bones.values())
        total += m.num_frames * len(r.bones)
    return n / total


@pytest.fixture(scope="module")
def sensed():
    folder = require_shared_data("openia-unit-motions")
    return {p.stem: ms.to_humanoid(ms.load(p)) for p in sorted(folder.rglob("*.txt"))}


@pytest.fixture(scope="module")
def cmu():
    files = sorted(require_shared_data("bvh-cmu").glob("*.bvh")) + [
        require_shared_data("asfamc-cmu", "01_01.amc")
    ]
    return {p.name: ms.to_humanoid(ms.load(p)) for p in files}


def test_the_sensed_unit_motions_are_judged_not_rejected(sensed):
    """Measured: 0.52 % of bone-frames flagged, 38 of 52 files pass (before: 16.5 %, none)."""
    assert len(sensed) == 52
    assert flagged_share(sensed.values()) <= 0.05  # the bar
    assert flagged_share(sensed.values()) <= 0.01  # and what it is now, with a margin
    passing = sum(ms.validate(m, checks=ROT).ok for m in sensed.values())
    assert passing >= 30
    for m in sensed.values():
        meta = m.metadata["hinge_calibration"]
        assert meta["scope"] == "session" and set(meta["soft_tissue"]) <= {"r_arm", "l_arm"}


def test_clean_optical_mocap_is_clean(cmu):
    """Measured: 0.18 % of bone-frames flagged over the CMU takes (before #12: 41.8 %; its first
    pass 0.90 %); every take <= 1 % but 131_01 (2.27 %, its poorly measured raised hands)."""
    assert flagged_share(cmu.values()) <= 0.005
    for name, m in cmu.items():
        assert flagged_share([m]) <= (0.03 if name == "131_01.bvh" else 0.01), name
    # the feet (tibial rotation; 131_02's high steps point 70.0°, the ankle's range 68.4°) and the head
    for name in ("01_01.bvh", "01_01.amc", "131_02.bvh"):
        assert ms.validate(cmu[name]).ok, name
    assert ms.validate(cmu["01_03.bvh"], checks=ROT + ("jumps",)).ok  # looks 90° to its right
    for name, m in cmu.items():
        assert data_source(m) == "mocap", name
        r = ms.validate(m, checks=ROT)
        for bone in (
            "r_lower_arm",
            "l_lower_arm",
            "r_lower_leg",
            "l_lower_leg",
            "r_upper_arm",
            "l_upper_arm",
        ):
            assert r.bones[bone].ok, (name, bone)  # the elbows and knees bend about their hinges


def test_walking_and_jumping_mocap_pass_the_position_checks(cmu):
    for name in ("01_01.bvh", "131_01.bvh", "131_02.bvh", "01_01.amc"):
        r = ms.validate(cmu[name], checks=("ground", "floating", "skating", "self", "bones"))
        assert r.ok, (name, r.failed_checks)
    jumps = ms.validate(cmu["01_01.bvh"], checks=("floating",)).position["floating"]
    assert len(jumps["flights"]) >= 8 and not jumps["runs"]  # the jumps are flights, not floating


def test_injected_errors_are_found_on_the_right_bone_and_clean_frames_stay_clean(sensed, cmu):
    rng = np.random.default_rng(7)
    clips = [
        cmu["01_01.bvh"][:600],
        cmu["131_02.bvh"],
        sensed["RHS_UM05"],
        sensed["RF_UM05"],
        sensed["CH_UM02"],
    ]
    for kind in INJECTIONS:
        found = total = false = clean_cells = 0
        for m in clips:
            base = ms.validate(m, checks=ROT)
            bad, truth, affected = inject(m, kind, rng, windows=(5, 12), per_clip=4)
            rep = ms.validate(bad, checks=ROT)
            names = m.skeleton.names
            for j, b in enumerate(names):
                r = rep.bones[b]
                flag = np.zeros(m.num_frames, bool)
                flag[np.union1d(r.frames, r.twist_frames)] = True
                was = np.zeros(m.num_frames, bool)
                was[np.union1d(base.bones[b].frames, base.bones[b].twist_frames)] = True
                hit = np.zeros(m.num_frames, bool)
                hit[truth.get(b, [])] = True
                side = np.zeros(m.num_frames, bool)
                side[affected.get(b, [])] = True
                seen = flag.copy()
                if kind == "flipped":  # a flip is found on the bone or on the child it breaks
                    for c in np.flatnonzero(m.skeleton.parents == j):
                        rc = rep.bones[names[c]]
                        seen[np.union1d(rc.frames, rc.twist_frames)] = True
                found += int((seen & hit).sum())
                total += int(hit.sum())
                clean = ~(hit | side)
                false += int((flag & clean & ~was).sum())  # newly flagged clean frames
                clean_cells += int(clean.sum())
        assert found / total >= 0.95, (kind, found, total)
        assert false / clean_cells <= 0.002, (kind, false)


def test_every_rotation_the_editor_allows_the_body_allows():
    """Editing limits ⊂ anatomical ranges: an edit within the editor's limits never fails validation."""
    model = ms.humanoid(head=True)
    editing = JointLimits.from_humanoid(model)
    anatomy = _humanoid_limits(model.skeleton.names, model.anatomy)
    rng = np.random.default_rng(3)
    for spec in model.joints:
        if spec.free:
            continue
        q = quat_exp(rng.normal(size=(4000, 3)))
        inside = editing[spec.name].project(q)  # allowed by the editor
        assert anatomy[spec.name].violation(inside).max() <= 1e-9, spec.name


def test_a_sideways_elbow_is_a_violation_and_wrist_motion_is_unmodelled():
    model = ms.humanoid()
    hook = boxing_hook(model)
    rot = np.array(hook.local_rotations)
    j, k = model.skeleton.index("r_lower_arm"), model.skeleton.index("r_hand")
    rot[30:40, j] = quat_multiply(
        quat_exp(np.array([[0.0, 0.0, 0.44]])), rot[30:40, j]
    )  # the forearm swung sideways
    rot[10:60, k] = model.anatomical_joint("r_hand").rotation(np.radians([[30.0, 10.0, 0.0]]))
    r = ms.validate(hook.replace(local_rotations=rot))
    assert r.violations == ["r_lower_arm"] and r.bones["r_lower_arm"].frames.tolist() == list(range(30, 40))
    assert "r_hand" in r.unmodelled and r.unmodelled["r_hand"].frames.size == 50
    assert set(r.unmodelled["r_hand"].dof) == {"flexion", "deviation"}
    text = str(r)
    assert "VIOLATION r_lower_arm: outside its area in frames 30-39, up to" in text
    assert "unmodelled DoF" in text and "r_hand" in text


def test_the_ankle_points_as_far_as_healthy_men_do_and_no_further():
    """Plantarflexion's range is 68.4° (Boone & Azen 1979: 56.2 ± 6.1°, mean + 2 SD); dorsiflexion
    30° (AAOS 20 + 10). With the 2° tolerance of mocap data: 66° passes, 72° is flagged and named."""
    model = ms.humanoid()
    hook = boxing_hook(model)
    foot = model.anatomical_joint("r_foot")
    assert foot.dof[0] == "dorsiflexion"
    assert np.degrees(foot.limits[0]).round(1).tolist() == [-68.4, 30.0]
    j = model.skeleton.index("r_foot")
    for angle, ok in ((-66.0, True), (-72.0, False), (28.0, True), (34.0, False)):
        rot = np.array(hook.local_rotations)
        rot[20:30, j] = foot.rotation(np.radians([[angle, 0.0, 0.0]]))
        r = ms.validate(hook.replace(local_rotations=rot), checks=ROT, tolerance_deg=2.0)
        assert r.bones["r_foot"].ok is ok, angle
        if not ok:
            assert r.bones["r_foot"].frames.tolist() == list(range(20, 30))
            assert abs(r.bones["r_foot"].max_excursion_deg - (abs(angle) - (68.4 if angle < 0 else 30))) < 0.2


# --- the CLI -----------------------------------------------------------------------------------------


def test_cli_validate_exit_codes_and_what_they_name(tmp_path, capsys):
    sensed = require_shared_data("openia-unit-motions", "right-arm", "RJS_UM01.txt")
    assert main(["validate", str(sensed)]) in (0, 1)
    out = capsys.readouterr().out
    assert "hinge calibration: session" in out and "tolerance 5° (imu data)" in out
    demo = tmp_path / "demo"
    assert main(["demo", "--out", str(demo)]) == 0
    capsys.readouterr()
    assert main(["validate", str(demo / "hook.bvh")]) == 0, capsys.readouterr().out
    # a real error: the demo's elbow bent 25° sideways for 10 frames
    hook = ms.load(demo / "hook.bvh")
    rot = np.array(hook.local_rotations)
    j = hook.skeleton.index("r_lower_arm")
    rot[40:50, j] = quat_multiply(quat_exp(np.array([[0.0, 0.0, 0.6]])), rot[40:50, j])  # swung sideways
    bad = ms.save(hook.replace(local_rotations=rot), tmp_path / "bad.bvh")
    capsys.readouterr()
    assert main(["validate", str(bad), "--calibration", "none"]) == 1
    out = capsys.readouterr().out
    assert "VIOLATION r_lower_arm: outside its area in frames 40-49, up to " in out


def test_cli_calibration_option_and_calibrate_command(tmp_path, capsys):
    folder = require_shared_data("openia-unit-motions", "right-arm")
    cal = tmp_path / "cal.json"
    assert main(["calibrate", str(folder), "-o", str(cal)]) == 0
    out = capsys.readouterr().out
    assert "hinge calibration: session" in out and "8 recordings" in out and cal.exists()
    assert json.loads(cal.read_text())["format"] == "motionsphere-hinge-calibration"
    f = folder / "RHS_UM05.txt"
    runs = {}
    for spec in (str(cal), "none", str(folder), "recording"):
        capsys.readouterr()
        main(["validate", str(f), "--json", "--calibration", spec])
        runs[spec] = json.loads(capsys.readouterr().out)
    assert runs["none"]["calibration"] is None
    a, b = runs[str(cal)]["calibration"]["limbs"], runs[str(folder)]["calibration"]["limbs"]
    assert a.keys() == b.keys() and all(
        a[k]["turn_deg"] == pytest.approx(b[k]["turn_deg"], abs=1e-3) for k in a
    )
    assert runs["recording"]["calibration"]["scope"] == "recording"
    assert runs[str(cal)]["bones"]["r_lower_arm"]["frames"] != runs["none"]["bones"]["r_lower_arm"]["frames"]
    assert main(["info", str(f)]) == 0
    assert "r_arm  turned" in capsys.readouterr().out
    assert main(["info", str(f), "--calibration", "none"]) == 0
    assert "hinge calibration: none" in capsys.readouterr().out
    assert main(["validate", str(f), "--calibration", str(tmp_path / "missing.json")]) == 2
    assert "neither" in capsys.readouterr().err
    out_bvh = tmp_path / "turned.bvh"
    assert main(["convert", str(f), str(out_bvh), "--calibration", str(cal)]) == 0
    assert ms.load(out_bvh).skeleton.names[:14] == ms.SEGMENTS
    for cmd in (["sphere", str(f), "--limb", "right_arm", "-o", str(tmp_path / "s.png")],):
        assert main([*cmd, "--calibration", "none"]) == 0


def test_cli_repair_output_passes_validate(tmp_path, capsys):
    for src, name in ((require_shared_data("openia-unit-motions", "right-arm", "RSL_UM04.txt"), "fixed.txt"),
                      (require_shared_data("bvh-cmu", "131_02.bvh"), "fixed.bvh")):  # fmt: skip
        out = tmp_path / name
        code = main(["repair", str(src), "-o", str(out)])
        report = capsys.readouterr().out
        assert code == 0, report
        assert "after: OK" in report
        # the repaired file, read back and judged as a new file of its kind (its own calibration)
        assert main(["validate", str(out)]) == 0, capsys.readouterr().out


def test_sensed_self_contact_threshold_passes_the_recordings_and_fails_a_forearm_through_the_chest(sensed):
    """Measured on the 52 files: deepest pair 10.9 cm (RF_UM04, legs in a kick); the sensed
    threshold is 12 cm (SOURCE_THRESHOLDS["imu"]); a forearm through the chest is 15.6 cm deep."""
    from motionsphere.rotations import quat_from_axis_angle

    for name in ("RF_UM04", "LF_UM10", "RHS_UM05", "LJL_UM02"):  # the deepest legs and arms
        v = ms.validate(sensed[name], checks=("self",)).position["self"]
        assert v["ok"] and v["threshold_m"] == 0.12 and v["max_depth_m"] > 0.02, (name, v)
    m = sensed["RHS_UM05"]
    sk = m.skeleton
    local = np.array(m.local_rotations)
    frames = np.arange(10, 30)
    local[frames, sk.index("r_upper_arm")] = [1.0, 0.0, 0.0, 0.0]  # the arm hanging, the forearm
    local[frames, sk.index("r_lower_arm")] = quat_from_axis_angle([1, 0, 0], np.radians(90))  # across
    v = ms.validate(m.replace(local_rotations=local), checks=("self",)).position["self"]
    assert not v["ok"]
    worst = max(v["pairs"], key=lambda p: p["max_depth_m"])
    assert {worst["a"], worst["b"]} == {"chest", "r_lower_arm"} and worst["max_depth_m"] > 0.12
    assert (worst["first"], worst["last"]) == (10, 29)


def test_no_clean_real_frame_is_a_jump(sensed, cmu):
    """Measured: 0 bone-frames of the 52 sensed files and the CMU takes flagged by 'jumps' (the
    largest frame-to-frame turn is 0.50 of its bound in the sensed files; in CMU, single marker
    swaps of a hand or forearm, 37-51° in 1/120 s, and 01_01's T-pose frame 0 are one-frame spikes)."""
    for name, m in {**sensed, **cmu}.items():
        rep = ms.validate(m, checks=("jumps",))
        assert all(b.jump_frames.size == 0 for b in rep.bones.values()), name


def test_a_sensed_segment_turns_slower_than_its_sensor_can_report(sensed):
    """Measured: the fastest segment of the 52 sensed files turns at 1650 °/s in the world (a kick's
    shank), 0.38 of the sensors' bound (MTw Awinda ±2000 °/s per axis, × √3, + 25 %); the ten
    segments with a sensor are judged, the hands and feet that ride on them are not."""
    from motionsphere.humanoid import humanoid_of
    from motionsphere.rotations import quat_conjugate, quat_multiply
    from motionsphere.sphere.jumps import SENSOR_SPEED_DPS
    from motionsphere.sphere.validate import sensed_segments

    fastest = 0.0
    for name, m in sensed.items():
        judged = sensed_segments(m, humanoid_of(m))
        assert set(judged) == {"pelvis", "chest", "r_upper_arm", "r_lower_arm", "l_upper_arm", "l_lower_arm",
                               "r_upper_leg", "r_lower_leg", "l_upper_leg", "l_lower_leg"}, name  # fmt: skip
        g = np.asarray(m.global_rotations)[:, [m.skeleton.index(b) for b in judged]]
        d = quat_multiply(quat_conjugate(g[:-1]), g[1:])
        turn = 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))
        fastest = max(fastest, float(np.degrees(turn.max())) * m.fps)
    assert 1000.0 < fastest < 0.5 * SENSOR_SPEED_DPS

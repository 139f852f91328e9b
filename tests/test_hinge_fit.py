"""Fitting the elbow and knee hinge planes when mapping onto the humanoid (``fit_hinges``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms
from motionsphere.demo import boxing_hook
from motionsphere.kinematics.retarget import hinge_twists
from motionsphere.rotations import quat_from_axis_angle, quat_multiply

ELBOWS_KNEES = ("r_lower_arm", "l_lower_arm", "r_lower_leg", "l_lower_leg")


def test_a_known_turn_of_the_arm_about_its_bone_is_found():
    hook = boxing_hook()  # authored on the humanoid: its elbows are exact hinges
    model = ms.humanoid(hook.metadata["humanoid"]["variant"], hook.metadata["humanoid"]["height"])
    assert all(abs(phi) < 1e-9 for phi, _ in hinge_twists(hook.global_rotations, model).values())
    g = hook.global_rotations.copy()
    sk = hook.skeleton
    turn = quat_from_axis_angle(model.joint("r_lower_arm").bone_axis, np.radians(25.0))
    for seg in ("r_upper_arm", "r_lower_arm", "r_hand"):
        g[:, sk.index(seg)] = quat_multiply(g[:, sk.index(seg)], turn)
    phi, rms = hinge_twists(g, model)["r_arm"]
    assert np.degrees(phi) == pytest.approx(-25.0, abs=1e-6) and rms < 1e-9


def test_cmu_elbows_and_knees_become_hinges_and_positions_do_not_move():
    src = ms.load(require_shared_data("bvh-cmu") / "01_01.bvh")
    plain = ms.to_humanoid(src)
    fitted = ms.to_humanoid(src, fit_hinges=True)
    before, after = ms.validate(plain), ms.validate(fitted)
    assert len(before.bones["r_lower_arm"].frames) > 2000  # the rest frames alone miss the elbow axis
    for bone in ELBOWS_KNEES:
        assert len(after.bones[bone].frames) == 0, bone
    np.testing.assert_allclose(fitted.global_positions, plain.global_positions, atol=1e-12)
    twists = fitted.metadata["retargeted_from"]["hinge_twists_deg"]
    assert twists["r_arm"] == pytest.approx(-twists["l_arm"], abs=0.1)  # left and right mirror
    assert 15 < abs(twists["r_arm"]) < 25


def test_sensed_unit_motions_are_not_hinges_and_are_left_as_they_are():
    path = require_shared_data("openia-unit-motions") / "right-arm" / "RHS_UM05.txt"
    src = ms.load(path, fps=60)
    fitted = ms.to_humanoid(src, fit_hinges=True)
    assert fitted.metadata["retargeted_from"]["hinge_twists_deg"] == {}
    np.testing.assert_array_equal(fitted.local_rotations, ms.to_humanoid(src).local_rotations)


def test_a_limb_that_barely_bends_is_left_as_it_is():
    hook = boxing_hook()
    model = ms.humanoid(hook.metadata["humanoid"]["variant"], hook.metadata["humanoid"]["height"])
    still = np.repeat(hook.global_rotations[40:41], 50, axis=0)  # one bent pose held: no plane
    assert hinge_twists(still, model) == {}


def test_cli_validate_and_convert_take_fit_hinges(tmp_path, capsys):
    from motionsphere.cli import main

    bvh = require_shared_data("bvh-cmu") / "01_01.bvh"
    main(["validate", str(bvh), "--json", "--fit-hinges"])
    bones = json.loads(capsys.readouterr().out)["bones"]
    assert all(bones[b]["frames"] == [] for b in ELBOWS_KNEES)
    out = tmp_path / "fitted.bvh"
    assert main(["convert", str(bvh), str(out), "--fit-hinges"]) == 0
    back = ms.to_humanoid(ms.load(out))
    assert all(len(ms.validate(back).bones[b].frames) == 0 for b in ("r_lower_arm", "l_lower_arm"))

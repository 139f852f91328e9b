"""The editor and the operations registry: one definition per operation.

The editor's dropdowns offer what the registry declares, every value the editor hands an operation
is checked against that operation's declared parameters (through the gate) before it runs, and the
editor runs operations the way a session or a scenario does (``run_operation``). On the embedded
boxing hook (``motionsphere.demo.boxing_hook``, 81 frames at 60 Hz).
"""

from __future__ import annotations

import numpy as np
import pytest

import motionsphere as ms
import motionsphere.editor.state as state_module
from motionsphere.demo import boxing_hook
from motionsphere.edit import keyframes, layers, ops
from motionsphere.edit.operations import OPERATIONS, operation_named
from motionsphere.editor import choices
from motionsphere.editor.gate import RefusedValue, check_operation
from motionsphere.editor.state import EditorState
from motionsphere.errors import MotionValueError
from motionsphere.kinematics.ik import EFFECTORS

HAND = 4  # r_hand in the humanoid's joint order


@pytest.fixture
def state(tmp_path) -> EditorState:
    """A tab on the boxing hook at frame 38 (its base motion, ``state.session.base``, is the hook)."""
    s = EditorState(boxing_hook(), autosave_dir=tmp_path, tab="ops")
    s.frame = 38
    return s


@pytest.fixture
def hook(state) -> ms.Motion:
    return state.session.base


def test_every_dropdown_offers_exactly_what_the_registry_declares():
    for op in ("reach_layer", "set_dofs_layer", "rotate_joint_layer", "displace"):
        scopes = operation_named(op).param("scope").choices
        assert set(choices.SCOPES.values()) == set(layers.SCOPES) == set(scopes)
        assert choices.FALLOFFS == tuple(layers.FALLOFFS) == operation_named(op).param("falloff").choices
    assert choices.EFFECTORS == tuple(EFFECTORS)
    assert choices.LIMBS == tuple(ops.LIMBS)
    assert choices.RESAMPLE_SPEEDS == tuple(ops.SPEEDS)
    assert choices.KEY_SPEEDS == (*keyframes.INTERMEDIATE, "keep")
    masks = [g for g in choices.BLEND_MASKS.values() if g is not None]
    assert sorted(masks) == sorted(ops.GROUPS) and list(choices.BLEND_MASKS)[0] == "whole body"
    assert "torso" in choices.BLEND_MASKS  # a group the editor's own copy of the masks did not offer


def test_the_editor_keeps_no_copies_of_the_registrys_choices():
    for name in ("LIMBS", "RESAMPLE_SPEEDS", "SPEEDS", "FALLOFFS", "BLEND_MASKS", "SCOPES", "EFFECTORS"):
        assert not hasattr(state_module, name), f"motionsphere.editor.state still defines {name}"


def test_the_registry_declares_the_names_a_structured_parameter_takes():
    blend = operation_named("blend").describe()["params"]["joints"]
    assert blend["names"] == list(ops.GROUPS)
    rekey = operation_named("rekey").describe()["params"]["intermediate"]
    assert rekey["names"] == list(keyframes.INTERMEDIATE)
    assert "names" not in operation_named("project_limits").describe()["params"]["joints"]  # no groups there


@pytest.mark.parametrize("op", sorted(OPERATIONS))
def test_the_gate_refuses_a_choice_no_declaration_has(op):
    declared = operation_named(op).declared()
    picked = [(n, p) for n, p in declared.items() if p.kind == "choice"]
    for name, p in picked:
        good = next(c for c in p.choices)
        assert check_operation(op, {name: good}) is operation_named(op)
        with pytest.raises(RefusedValue, match=f"^{op}: {name} must be one of"):
            check_operation(op, {name: "bogus"})


def test_the_gate_refuses_numbers_outside_a_declared_range():
    with pytest.raises(RefusedValue, match=r"blend: weight must be in \[0, 1\]"):
        check_operation("blend", {"weight": 1.5})
    with pytest.raises(RefusedValue, match="finite"):
        check_operation("resample", {"speed": float("nan")})
    with pytest.raises(RefusedValue, match="true or false"):
        check_operation("duplicate", {"pingpong": "yes"})
    with pytest.raises(MotionValueError, match="unknown operation"):
        check_operation("explode", {})


def test_a_drag_with_a_value_outside_its_declaration_is_refused_and_changes_nothing(state, hook):
    target = (hook.global_positions[38, HAND] + [0.05, 0.0, 0.0]).tolist()
    with pytest.raises(RefusedValue, match="reach_layer: falloff must be one of smooth"):
        state.preview("reach_layer", effector="r_hand", target=target, frame=38, falloff="bouncy")
    with pytest.raises(RefusedValue, match="reach_layer: effector must be one of"):
        state.apply("reach_layer", effector="r_head", target=target, frame=38)
    with pytest.raises(RefusedValue, match="mirror_limb: limb must be one of r_arm, l_arm"):
        state.mirror_limb("tail")
    assert state.motion is hook and state.session_step == 0 and not state.unsaved


def test_a_preview_runs_the_operation_as_the_registry_does(state, hook):
    """The same errors as a session's (not a TypeError from inside the function), and the same result."""
    pose = np.asarray(hook.local_rotations[38]).tolist()
    with pytest.raises(MotionValueError, match="operation 'displace': unknown parameter"):
        state.preview("displace", frame=38, rotations=pose, bogus=1)
    target = (hook.global_positions[38, HAND] + [0.05, -0.03, 0.02]).tolist()
    shown = state.preview("reach_layer", effector="r_hand", target=target, frame=38, window=[23, 53])
    session = ms.edit.EditSession(hook)
    recorded = session.apply("reach_layer", effector="r_hand", target=target, frame=38, window=[23, 53])
    assert np.array_equal(shown.local_rotations, recorded.local_rotations)


def test_a_scope_shown_by_the_editor_is_a_scope_the_registry_runs(state, hook):
    for label, scope in choices.SCOPES.items():
        state.scope = label
        assert state.scope_params()["scope"] == scope
        state.selected = "r_lower_arm"
        state.set_dofs({"flexion": 20.0})
        assert state.session.history[-1]["params"]["scope"] == scope

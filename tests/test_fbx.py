"""The FBX reader (motionsphere.io.fbx): the assimp test file, small ASCII files with known answers,
isolation of the native reader, a stress test, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from conftest import require_shared_data
from scipy.spatial.transform import Rotation

import motionsphere as ms
import motionsphere.io.fbx as fbx
from motionsphere.errors import FormatError, MotionError, MotionValueError
from motionsphere.io.bvh import load_bvh
from motionsphere.io.fbx import clip_names, fbx_settings, load_fbx
from motionsphere.io.gltf import load_gltf
from motionsphere.rotations import quat_multiply
from motionsphere.testing import assert_quats_close

TICKS = 46186158000  # FBX time units per second
C = Rotation.from_euler("x", 90, degrees=True)  # Y up -> Z up


def assimp_file() -> Path:
    return require_shared_data("fbx", "animation_with_skeleton.fbx")


@pytest.fixture(scope="module")
def motion() -> ms.Motion:
    return load_fbx(assimp_file())


def run_child(code: str, timeout: float = 300) -> str:
    """Run ``code`` in a fresh interpreter of this venv; its stdout."""
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    return proc.stdout


# --- small ASCII FBX files with known answers --------------------------------------------------------


def ascii_fbx(
    path: Path,
    *,
    up: int = 1,
    unit: float = 1.0,
    time_mode: int = 6,
    empty_first: bool = True,
    kind: str = "LimbNode",
) -> Path:
    """Hips -> Spine -> Head (100, 50, 30 units up), Spine turning 0 -> 90° about the file's z in 1 s; with
    ``empty_first`` a first, empty stack "Take 001" (as Mixamo writes)."""
    up_vec = [0, 0, 0]
    up_vec[up] = 1
    models = [(2001, "Hips", 0, 100), (2002, "Spine", 2001, 50), (2003, "Head", 2002, 30)]
    objs, conns = [], []
    for i, (mid, name, parent, h) in enumerate(models):
        t = ",".join(str(h * c) for c in up_vec)
        objs.append(
            f'NodeAttribute: {1001 + i}, "NodeAttribute::{name}", "{kind}" {{\n TypeFlags: "Skeleton"\n}}'
        )
        objs.append(
            f'Model: {mid}, "Model::{name}", "{kind}" {{\n Version: 232\n Properties70:  {{\n'
            f'  P: "Lcl Translation", "Lcl Translation", "", "A",{t}\n }}\n}}'
        )
        conns += [f'C: "OO",{mid},{parent}', f'C: "OO",{1001 + i},{mid}']
    if empty_first:
        objs += [
            'AnimationStack: 3001, "AnimStack::Take 001", "" {\n}',
            'AnimationLayer: 3002, "AnimLayer::BaseLayer", "" {\n}',
        ]
        conns.append('C: "OO",3002,3001')
    objs += [
        f'AnimationStack: 3003, "AnimStack::Clip", "" {{\n Properties70:  {{\n'
        f'  P: "LocalStop", "KTime", "Time", "",{TICKS}\n }}\n}}',
        'AnimationLayer: 3004, "AnimLayer::BaseLayer", "" {\n}',
        'AnimationCurveNode: 4001, "AnimCurveNode::R", "" {\n Properties70:  {\n'
        + "".join(f'  P: "d|{a}", "Number", "", "A",0\n' for a in "XYZ")
        + " }\n}",
        'AnimationCurve: 5001, "AnimCurve::", "" {\n Default: 0\n KeyVer: 4008\n'
        f" KeyTime: *2 {{\n  a: 0,{TICKS}\n }}\n"
        " KeyValueFloat: *2 {\n  a: 0,90\n }\n KeyAttrFlags: *1 {\n  a: 4\n }\n"
        " KeyAttrDataFloat: *4 {\n  a: 0,0,0,0\n }\n KeyAttrRefCount: *1 {\n  a: 2\n }\n}",
    ]
    conns += [
        'C: "OO",3004,3003',
        'C: "OO",4001,3004',
        'C: "OP",4001,2002, "Lcl Rotation"',
        'C: "OP",5001,4001, "d|Z"',
    ]
    coord = 0
    settings = {
        "UpAxis": up,
        "UpAxisSign": 1,
        "FrontAxis": 3 - up - coord,
        "FrontAxisSign": 1,
        "CoordAxis": coord,
        "CoordAxisSign": 1,
        "UnitScaleFactor": unit,
        "TimeMode": time_mode,
    }
    props = "\n".join(f'  P: "{k}", "int", "Integer", "",{v}' for k, v in settings.items())
    path.write_text(
        "; FBX 7.4.0 project file\nFBXHeaderExtension:  {\n FBXHeaderVersion: 1003\n FBXVersion: 7400\n}\n"
        f"GlobalSettings:  {{\n Version: 1000\n Properties70:  {{\n{props}\n }}\n}}\n"
        "Objects:  {\n" + "\n".join(objs) + "\n}\nConnections:  {\n" + "\n".join(conns) + "\n}\n"
    )
    return path


def expected_head(angle_deg):
    """The Head's world position [m] for a Y-up file in cm (the Spine turns about file z = world -y)."""
    a = np.radians(angle_deg)
    return np.stack([-0.3 * np.sin(a), 0 * a, 1.5 + 0.3 * np.cos(a)], axis=-1)


def test_ascii_file_known_answer_and_mixamo_like_empty_first_stack(tmp_path):
    p = ascii_fbx(tmp_path / "a.fbx")
    assert clip_names(p) == ("Take 001", "Clip")
    m = load_fbx(p)  # "Take 001" has no curves: skipped
    assert m.metadata["clip"] == "Clip" and m.fps == 30 and m.num_frames == 31
    assert m.skeleton.names == ("Hips", "Spine", "Head") and m.metadata["units"] == 0.01
    np.testing.assert_allclose(m.skeleton.offsets, [[0, 0, 1], [0, 0, 0.5], [0, 0, 0.3]], atol=1e-12)
    np.testing.assert_allclose(m.global_positions[:, 2], expected_head(np.linspace(0, 90, 31)), atol=1e-6)
    turn = Rotation.from_euler("y", -np.linspace(0, 90, 31)[:, None], degrees=True).as_quat(scalar_first=True)
    assert_quats_close(m.local_rotations[:, 1], turn, atol=1e-6)
    assert_quats_close(load_fbx(p, clip="Clip").local_rotations, m.local_rotations, atol=0)
    assert_quats_close(load_fbx(p, clip=1, isolate=False).local_rotations, m.local_rotations, atol=0)
    rest = load_fbx(p, clip="Take 001")  # an empty stack chosen by name: the rest pose
    assert rest.num_frames == 1 and rest.metadata["clip"] == "Take 001"
    assert load_fbx(p, fps=10).num_frames == 11


def test_units_up_axis_and_frame_rate_from_global_settings(tmp_path):
    m = load_fbx(ascii_fbx(tmp_path / "z.fbx", up=2, unit=100.0, time_mode=11))  # Z up, in metres, 24 Hz
    assert m.fps == 24 and m.metadata["up"] == "z" and m.metadata["units"] == 1.0
    np.testing.assert_allclose(m.global_positions[0], [[0, 0, 100], [0, 0, 150], [0, 0, 180]], atol=1e-9)
    np.testing.assert_allclose(m.global_positions[-1, 2], [0, 0, 180], atol=1e-5)  # a turn about the bone
    assert_quats_close(m.local_rotations[-1, 1], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=1e-6)  # Rz(90°)
    m = load_fbx(ascii_fbx(tmp_path / "y.fbx"), units=1.0, up="y")
    np.testing.assert_allclose(m.global_positions[0, 2], [0, 0, 180], atol=1e-9)
    with pytest.raises(MotionValueError, match="units"):
        load_fbx(tmp_path / "y.fbx", units="furlong")
    with pytest.raises(MotionValueError, match="up"):
        load_fbx(tmp_path / "y.fbx", up="w")
    assert fbx_settings(tmp_path / "z.fbx")["UpAxis"] == 2


def test_unknown_stack_lists_the_stacks_and_no_bones_is_explained(tmp_path):
    p = ascii_fbx(tmp_path / "a.fbx")
    with pytest.raises(
        FormatError, match=r"no clip 'Walk'; the stacks are: 'Take 001' \(empty\), 'Clip'"
    ) as e:
        load_fbx(p, clip="Walk")
    assert e.value.path == p and e.value.field == "clip"
    with pytest.raises(FormatError, match="no animation stack with curves"):
        p2 = tmp_path / "c.fbx"
        p2.write_text(p.read_text().replace('C: "OO",4001,3004', ""))
        load_fbx(p2)
    with pytest.raises(FormatError, match="no skeleton"):
        load_fbx(ascii_fbx(tmp_path / "n.fbx", kind="Null"))
    with pytest.raises(MotionValueError, match="clip"):
        load_fbx(p, clip=1.5)


# --- the assimp test file -------------------------------------------------------------------------------


def test_assimp_file_loads(motion):
    m = motion
    assert m.metadata["clip"] == "Armature|ArmatureAction" and m.metadata["fbx_version"] == 7400
    assert m.fps == 24 and m.num_frames == 21 and m.num_joints == 14 and m.warnings == ()
    assert m.skeleton.names[:2] == ("Bone", "Bone.001") and list(m.skeleton.roots) == [0, 7]
    assert [m.skeleton.names[p] for p in m.skeleton.end_site_parents] == ["Bone.006", "Bone.013"]
    assert m.joint_translations is not None  # the second chain's root moves
    assert clip_names(assimp_file()) == ("Armature|ArmatureAction",)


def test_assimp_rest_pose_matches_ufbx_node_to_world(motion):
    """ufbx's own world matrices (its whole transform chain) against our offsets, in a child process."""
    out = run_child(f"""
        import json, pufbx
        s = pufbx.load_fbx({str(assimp_file())!r})
        print(json.dumps({{n.name: n.node_to_world["cols"][3]["v"] for n in s.nodes if n.name}}))
    """)
    world = json.loads(out)
    rest = motion.skeleton.rest_positions()
    for j, name in enumerate(motion.skeleton.names):
        np.testing.assert_allclose(rest[j], C.apply(np.array(world[name]) * 0.01), atol=1e-9)
    tips = motion.skeleton.rest_end_site_positions()
    np.testing.assert_allclose(tips[0], C.apply(np.array(world["Bone.006_end"]) * 0.01), atol=1e-9)


def test_assimp_animation_matches_the_baked_transforms_composed_frame_by_frame(motion):
    """The baked local TRS of every node, composed with plain 4x4 products per frame (in a child)."""
    out = run_child(f"""
        import json, numpy as np, pufbx
        from pufbx.animation.bake_anim import bake_anim
        from scipy.spatial.transform import Rotation
        s = pufbx.load_fbx({str(assimp_file())!r})
        nodes = s.nodes
        baked = bake_anim(s, s.anim_stacks[0].anim, resample_rate=24.0).modified_nodes
        baked = {{b.typed_id: b for b in baked}}
        def trs(i, f):
            n, b = nodes[i], baked.get(i)
            lt = n.local_transform
            t, r, sc = [lt.translation.x, lt.translation.y, lt.translation.z], [lt.rotation.x, lt.rotation.y,
                lt.rotation.z, lt.rotation.w], [lt.scale.x, lt.scale.y, lt.scale.z]
            if b is not None:
                for keys, cols, which in ((b.translation_keys, "xyz", 0), (b.rotation_keys, "xyzw", 1),
                                          (b.scale_keys, "xyz", 2)):
                    v = [float(np.interp(f / 24, keys["time"], keys["value"][c])) for c in cols]
                    t, r, sc = [v if k == which else x for k, x in enumerate((t, r, sc))]
            m = np.eye(4)
            m[:3, :3] = Rotation.from_quat(r).as_matrix() * sc
            m[:3, 3] = t
            return m
        out = {{}}
        for f in range(0, 21, 5):
            world = {{}}
            for i, n in enumerate(nodes):
                p = n.parent
                world[i] = (np.eye(4) if p is None else world[[k for k, x in enumerate(nodes)
                            if x.element_id == p.element_id][0]]) @ trs(i, f)
                out.setdefault(n.name, []).append(world[i][:3, 3].tolist())
        print(json.dumps(out))
    """)
    ref = json.loads(out)
    for j, name in enumerate(motion.skeleton.names):
        want = C.apply(np.array(ref[name]) * 0.01)
        np.testing.assert_allclose(motion.global_positions[::5, j], want, atol=1e-6)


def test_assimp_file_is_not_a_humanoid_but_what_fits_maps(motion):
    with pytest.raises(MotionValueError, match="Bone.007"):  # no built-in map: it names the joints
        ms.to_humanoid(motion)
    # Two 7-bone chains (a rope, not a body): map its joints onto the humanoid where a chain fits.
    mapping = {
        "pelvis": "Bone.007",
        "chest": "Bone.008",
        "l_upper_arm": "Bone.010",
        "l_lower_arm": "Bone.011",
        "l_hand": "Bone.012",
        "r_upper_arm": "Bone.004",
        "r_lower_arm": "Bone.005",
        "r_hand": "Bone.006",
        "r_upper_leg": "Bone",
        "r_lower_leg": "Bone.001",
        "r_foot": "Bone.002",
        "l_upper_leg": "Bone.013",
        "l_lower_leg": "Bone.003",
        "l_foot": "Bone.009",
    }
    h = ms.to_humanoid(motion, mapping)
    assert np.isfinite(h.global_positions).all()
    for seg, joint in mapping.items():
        gs, gh = (
            motion.global_rotations[:, motion.joint_index(joint)],
            h.global_rotations[:, h.joint_index(seg)],
        )
        inv = [1, -1, -1, -1]
        assert_quats_close(quat_multiply(gh, gh[:1] * inv), quat_multiply(gs, gs[:1] * inv), atol=1e-9)


def test_assimp_file_exports_to_bvh_and_gltf(motion, tmp_path):
    bvh = load_bvh(ms.save(motion, tmp_path / "a.bvh"), units="cm")
    idx = bvh.skeleton.indices(motion.skeleton.names)
    np.testing.assert_allclose(bvh.global_positions[:, idx], motion.global_positions, atol=1e-4)
    assert_quats_close(bvh.global_rotations[:, idx], motion.global_rotations, atol=1e-6)
    glb = load_gltf(ms.save(motion, tmp_path / "a.glb"))
    assert glb.skeleton.names == motion.skeleton.names
    assert_quats_close(glb.local_rotations, motion.local_rotations, atol=1e-6)
    np.testing.assert_allclose(glb.global_positions, motion.global_positions, atol=1e-5)  # float32 at 36 m


# --- isolation of the native reader ----------------------------------------------------------------------


def test_isolated_and_in_process_reads_agree(motion):
    m = load_fbx(assimp_file(), isolate=False)
    np.testing.assert_array_equal(m.local_rotations, motion.local_rotations)
    np.testing.assert_array_equal(m.global_positions, motion.global_positions)


def test_a_crash_in_the_native_reader_is_a_format_error(monkeypatch):
    monkeypatch.setattr(fbx, "_child_code", lambda: "import ctypes; ctypes.string_at(0)")
    with pytest.raises(FormatError, match=r"crashed on this file \(SIGSEGV\); this process is unharmed") as e:
        load_fbx(assimp_file())
    assert e.value.path == assimp_file()
    monkeypatch.setattr(fbx, "_child_code", lambda: "import time; time.sleep(30)")
    with pytest.raises(FormatError, match="did not finish within 0.5 s"):
        load_fbx(assimp_file(), timeout=0.5)
    monkeypatch.setattr(fbx, "_child_code", lambda: "raise SystemExit(7)")
    with pytest.raises(FormatError, match="exit code 7"):
        load_fbx(assimp_file())


@pytest.mark.slow
def test_stress_many_native_loads_in_one_process_do_not_crash(tmp_path):
    """FORMATS.md asks for it: 100 loads and bakes in one process (the pattern that crashed ufbx 0.0.5)."""
    a = ascii_fbx(tmp_path / "a.fbx")
    out = run_child(f"""
        import motionsphere.io.fbx as fbx
        for i in range(100):
            total = 0
            for path, fps in (({str(assimp_file())!r}, 24.0), ({str(a)!r}, 30.0)):
                r = fbx._extract(path, None, fps, True)
                total += r["r_keys"].shape[0]
                del r
            print(total)
    """)
    counts = [int(c) for c in out.split()]
    assert len(counts) == 100 and len(set(counts)) == 1 and counts[0] > 0  # the same keys every time
    for _ in range(5):  # and isolated loads, one after another
        load_fbx(assimp_file())


def test_missing_pufbx_names_the_extra(monkeypatch):
    monkeypatch.setattr(fbx.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(MotionError, match=r"pip install motionsphere\[fbx\]"):
        load_fbx(assimp_file())


# --- bad input ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cut", [0, 10, 27, 200, 5000, 100_000, -5000])
def test_truncated_binary_fbx_is_a_format_error(tmp_path, cut):
    data = assimp_file().read_bytes()
    p = tmp_path / "cut.fbx"
    p.write_bytes(data[:cut])
    with pytest.raises(FormatError) as e:
        load_fbx(p)
    assert e.value.path == p


@pytest.mark.parametrize(
    "content",
    [
        b"",
        b"hello world\n",
        b"\x00" * 64,
        b"Kaydara FBX Binary  \x00\x1a\x00",
        b"; FBX 7.4.0 project file\nObjects: {\n",
    ],
)
def test_garbage_fbx_is_a_format_error(tmp_path, content):
    p = tmp_path / "bad.fbx"
    p.write_bytes(content)
    with pytest.raises(FormatError):
        load_fbx(p)
    with pytest.raises(FormatError):
        ms.load(p)


def test_damaged_bytes_never_escape_as_anything_but_format_error_or_motion(tmp_path):
    data = bytearray(assimp_file().read_bytes())
    rng = np.random.default_rng(7)
    outcomes = set()
    for k in range(12):
        raw = bytearray(data)
        for i in rng.integers(27, len(raw), 40):
            raw[i] = int(rng.integers(0, 256))
        p = tmp_path / f"d{k}.fbx"
        p.write_bytes(bytes(raw))
        try:
            outcomes.add(type(load_fbx(p)).__name__)
        except FormatError:
            outcomes.add("FormatError")
    assert outcomes <= {"Motion", "FormatError"}

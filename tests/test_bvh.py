"""The BVH reader and writer (motionsphere.io.bvh) against FORMATS.md §3, real CMU files and fuzzing."""

from __future__ import annotations

import math
import re
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import motionsphere as ms
from motionsphere.errors import FileExists, FormatError, MotionError, MotionValueError
from motionsphere.io.bvh import UNITS, dumps_bvh, load_bvh, parse_bvh
from motionsphere.io.bvh_build import _euler_quat_deg
from motionsphere.io.bvh_numbers import _parse_decimals
from motionsphere.testing import assert_motions_close, assert_quats_close

DATA = Path(__file__).resolve().parent / "data"
CMU_FILES = ("01_01.bvh", "01_03.bvh", "131_01.bvh", "131_02.bvh")


@pytest.fixture
def cmu(shared_data):
    """``cmu("01_01.bvh")``: a CMU file of ../shared/data/bvh-cmu (the test fails if it is missing)."""

    def path(name: str) -> Path:
        p = shared_data / "bvh-cmu" / name
        if not p.is_file():
            pytest.fail(f"test data not found: {p} (see ../shared/data/PROVENANCE.md)", pytrace=False)
        return p

    return path


# --- an independent reference: the simplest possible reading and forward kinematics -----------------


def reference_positions(text: str, frames, *, up: str = "y", scale: float) -> dict[str, np.ndarray]:
    """World positions {joint name or "<parent>/end": (len(frames), 3)} [m], the slow, obvious way.

    Lines are stripped and read one by one; the MOTION numbers are split on whitespace; each joint's
    4x4 transform is ``T(offset with position channels substituted) · R`` with ``R`` from scipy's
    ``from_euler`` (upper case = intrinsic, in the listed order), composed in a plain loop.
    """
    lines = [s.strip() for s in text.replace("\r\n", "\n").replace("\r", "\n").split("\n")]
    joints: list[dict] = []
    ends: list[dict] = []
    stack: list[tuple[str, int]] = []
    pending = None
    for k, s in enumerate(lines):
        if s == "MOTION":
            motion_at = k
            break
        if s.startswith(("ROOT", "JOINT")):
            name = s.split(None, 1)[1].rstrip("{").strip()
            parent = -1
            if s.startswith("JOINT"):
                parent = next(i for kind, i in reversed(stack) if kind == "j")
            joints.append({"name": name, "parent": parent, "channels": []})
            pending = ("j", len(joints) - 1)
        elif s.startswith("End Site"):
            ends.append({"parent": stack[-1][1]})
            pending = ("e", len(ends) - 1)
        elif s.startswith("OFFSET"):
            kind, i = stack[-1]
            (joints if kind == "j" else ends)[i]["offset"] = np.array([float(x) for x in s.split()[1:]])
        elif s.startswith("CHANNELS"):
            joints[stack[-1][1]]["channels"] = s.split()[2:]
        if s.endswith("{"):
            stack.append(pending)
        elif s == "}":
            stack.pop()
    numbers = [float(x) for x in " ".join(lines[motion_at + 3 :]).split()]
    n_channels = sum(len(j["channels"]) for j in joints)
    c = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]) if up == "y" else np.eye(3)  # Rx(+90°)
    out: dict[str, list] = {j["name"]: [] for j in joints} | {
        f"{joints[e['parent']]['name']}/end": [] for e in ends
    }
    for f in frames:
        row = numbers[f * n_channels : (f + 1) * n_channels]
        col = 0
        world = []
        for j in joints:
            t = j["offset"].copy()
            order, angles = "", []
            for ch in j["channels"]:
                if ch.endswith("position"):
                    t["XYZ".index(ch[0])] = row[col]
                else:
                    order += ch[0]
                    angles.append(row[col])
                col += 1
            m = np.eye(4)
            if order:
                m[:3, :3] = Rotation.from_euler(order, angles, degrees=True).as_matrix()
            m[:3, 3] = t
            world.append(m if j["parent"] < 0 else world[j["parent"]] @ m)
            out[j["name"]].append(c @ world[-1][:3, 3] * scale)
        for e in ends:
            p = world[e["parent"]] @ np.append(e["offset"], 1.0)
            out[f"{joints[e['parent']]['name']}/end"].append(c @ p[:3] * scale)
    return {k: np.array(v) for k, v in out.items()}


def assert_same(a: ms.Motion, b: ms.Motion) -> None:
    """Bit-identical readings."""
    assert a.skeleton == b.skeleton and a.fps == b.fps
    np.testing.assert_array_equal(a.local_rotations, b.local_rotations)
    np.testing.assert_array_equal(a.root_positions, b.root_positions)
    np.testing.assert_array_equal(a.local_translations, b.local_translations)


def positions_by_name(m: ms.Motion, frames) -> dict[str, np.ndarray]:
    g = m.global_positions[frames]
    out = {n: g[:, i] for i, n in enumerate(m.skeleton.names)}
    e = m.end_site_positions[frames]
    for k, p in enumerate(m.skeleton.end_site_parents):
        out[f"{m.skeleton.names[p]}/end"] = e[:, k]
    return out


# --- real files --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", CMU_FILES)
def test_every_cmu_file_loads(name, cmu):
    m = ms.load(cmu(name))
    assert m.num_joints == 31
    assert m.fps == 120.0
    assert m.metadata["frame_time"] == 0.0083333
    assert m.metadata["format"] == "bvh"
    assert m.metadata["source"] == str(cmu(name))
    assert m.metadata["units"] == "cmu"
    assert m.metadata["scale"] == pytest.approx(0.0254 / 0.45)
    assert len(m.skeleton.end_site_parents) == 5 or len(m.skeleton.end_site_parents) == 7
    assert np.isfinite(m.global_positions).all()


def test_cmu_frame_counts_and_crlf(cmu):
    assert ms.load(cmu("01_01.bvh")).num_frames == 2752
    assert ms.load(cmu("01_03.bvh")).num_frames == 4511
    raw = cmu("131_01.bvh").read_bytes()
    assert b"\r\n" in raw and raw.count(b"\r\n") < raw.count(b"\n")  # CRLF and LF mixed
    assert ms.load(cmu("131_01.bvh")).num_frames == 994
    assert ms.load(cmu("131_02.bvh")).num_frames == 1247


def test_cmu_auto_units_is_cmu_with_a_warning(cmu):
    m = ms.load(cmu("01_01.bvh"))
    assert m.metadata["units"] == "cmu"
    (w,) = [w for w in m.warnings if w.startswith("units")]
    assert "'cmu'" in w and "units=" in w  # says what was inferred and how to override it
    height = np.ptp(m.skeleton.rest_positions()[:, 2])
    assert 1.2 < height < 2.0  # a person, in metres, Z up


def test_cmu_world_positions_match_a_reference_computation(cmu):
    path = cmu("01_01.bvh")
    frames = [0, 1, 500, 2751]
    m = load_bvh(path)
    ref = reference_positions(path.read_text(), frames, scale=0.0254 / 0.45)
    got = positions_by_name(m, frames)
    for name in ("LeftHand", "RightFoot", "Head"):
        np.testing.assert_allclose(got[name], ref[name], rtol=0, atol=1e-9)
    for name in ref:  # every joint and end site, while we are at it
        np.testing.assert_allclose(got[name], ref[name], rtol=0, atol=1e-9, err_msg=name)


def test_cmu_bone_lengths_are_constant(cmu):
    """|p_joint - p_parent| over all frames equals the offset length, to 1e-12 m (absolute)."""
    m = ms.load(cmu("01_01.bvh"))
    sk = m.skeleton
    g = m.global_positions
    child = np.flatnonzero(sk.parents >= 0)
    lengths = np.linalg.norm(g[:, child] - g[:, sk.parents[child]], axis=-1)
    np.testing.assert_allclose(
        lengths, np.broadcast_to(sk.bone_lengths[child], lengths.shape), rtol=0, atol=1e-12
    )
    e = m.end_site_positions
    tips = np.linalg.norm(e - g[:, sk.end_site_parents], axis=-1)
    np.testing.assert_allclose(tips - np.linalg.norm(sk.end_site_offsets, axis=1), 0.0, atol=1e-12)


@pytest.mark.parametrize("name", CMU_FILES)
def test_cmu_round_trip(name, tmp_path, cmu):
    m = ms.load(cmu(name))
    text = dumps_bvh(m)
    assert "\r" not in text
    back = parse_bvh(text, units=m.metadata["units"])
    assert back.skeleton.names == m.skeleton.names
    np.testing.assert_array_equal(back.skeleton.parents, m.skeleton.parents)
    assert back.metadata["channels"] == m.metadata["channels"]
    assert back.metadata["frame_time"] == m.metadata["frame_time"]
    assert_motions_close(back, m, atol_rad=1e-6, atol_m=1e-6)
    np.testing.assert_allclose(back.end_site_positions, m.end_site_positions, atol=1e-6)
    # and through the public API, with the atomic write
    out = ms.save(m, tmp_path / name)
    assert_motions_close(ms.load(out), m, atol_rad=1e-6, atol_m=1e-6)


def test_cmu_round_trip_with_other_axes_units_and_order(cmu):
    m = ms.load(cmu("131_01.bvh"))[:50]
    text = dumps_bvh(m, up="z", units="m", rotation_order="ZXY", precision=8)
    assert "Zrotation Xrotation Yrotation" in text
    back = parse_bvh(text, up="z", units="m")
    assert_motions_close(back, m, atol_rad=1e-6, atol_m=1e-6)


# --- small synthetic files ---------------------------------------------------------------------------


def test_arm_fixture_has_the_analytic_positions():
    """A 3-joint arm along x (Y-up, cm): frame 1 turns it 90° about the file's Z, frame 2 moves the
    root by (1, 2, 3) cm and bends the elbow 90° about Y."""
    m = load_bvh(DATA / "arm.bvh", units="cm")
    assert m.skeleton.names == ("Shoulder", "Elbow", "Wrist")
    assert m.fps == 30.0
    expected = np.array(
        [
            [[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.25, 0, 0]],
            # file x -> file y -> world z
            [[0, 0, 0], [0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.25]],
            # file (1, 2, 3) cm -> world (0.01, -0.03, 0.02) m; Ry(90°) takes file x to file -z = world +y
            [[0.01, -0.03, 0.02], [0.11, -0.03, 0.02], [0.11, 0.07, 0.02], [0.11, 0.12, 0.02]],
        ]
    )
    got = np.concatenate([m.global_positions, m.end_site_positions], axis=1)
    np.testing.assert_allclose(got, expected, atol=1e-15)
    # 90° about file Z is 90° about world -Y
    s = math.sqrt(0.5)
    assert_quats_close(m.local_rotations[1, 0], [s, 0, -s, 0], atol=1e-15)
    assert_quats_close(m.local_rotations[2, 1], [s, 0, 0, s], atol=1e-15)  # file Y = world Z


def test_arm_fixture_auto_units_without_height_assume_cm():
    m = load_bvh(DATA / "arm.bvh")
    assert m.metadata["units"] == "cm"
    assert any("cannot be inferred" in w for w in m.warnings)


def test_up_z_and_explicit_units():
    m = load_bvh(DATA / "arm.bvh", up="z", units="mm")
    np.testing.assert_allclose(m.global_positions[1, 2], [0, 0.02, 0], atol=1e-15)  # no axis change
    m = load_bvh(DATA / "arm.bvh", units=0.5)
    np.testing.assert_allclose(m.global_positions[0, 2], [10.0, 0, 0])
    assert m.metadata["units"] == 0.5 and m.metadata["scale"] == 0.5


def test_mixed_fixture_matches_the_reference():
    """Mixed Euler orders, 1- and 2-channel joints, a 6-channel non-root joint, channels in any order,
    two ROOTs, names with ':' and spaces, '{' on the name's line, wrapped MOTION rows."""
    text = (DATA / "mixed.bvh").read_text()
    m = parse_bvh(text, units="cm")
    assert m.skeleton.names == (
        "mixamorig:Hips",
        "Left Up Leg",
        "mixamorig:Left Knee",
        "Spine",
        "Head",
        "Prop",
    )
    np.testing.assert_array_equal(m.skeleton.parents, [-1, 0, 1, 0, 3, -1])
    assert m.metadata["channels"]["mixamorig:Left Knee"] == ("Zrotation", "Xrotation")
    assert m.metadata["channels"]["Head"] == ("Yrotation",)
    assert m.joint_translations is not None
    ref = reference_positions(text, range(3), scale=0.01)
    got = positions_by_name(m, slice(None))
    assert set(got) == set(ref)
    for name in ref:
        np.testing.assert_allclose(got[name], ref[name], rtol=0, atol=1e-12, err_msg=name)


def test_six_channel_joint_replaces_its_offset():
    m = parse_bvh((DATA / "mixed.bvh").read_text(), units="cm")
    spine = m.skeleton.index("Spine")
    # frame 0: Spine's Xposition Yposition Zposition are -30, 45, 0.5 cm in the file (Y up)
    np.testing.assert_allclose(m.joint_translations[0, spine], [-0.30, -0.005, 0.45], atol=1e-15)
    # joints without position channels keep their offsets
    knee = m.skeleton.index("mixamorig:Left Knee")
    np.testing.assert_allclose(
        m.joint_translations[:, knee], np.broadcast_to(m.skeleton.offsets[knee], (3, 3))
    )
    # the second root's positions (Xposition Yposition Zposition = 0 30 40 at frame 0) go there too
    prop = m.skeleton.index("Prop")
    np.testing.assert_allclose(m.joint_translations[0, prop], [0.0, -0.40, 0.30], atol=1e-15)
    # the first root: Xposition 1.5, Yposition 91, Zposition -2 (channels in any order)
    np.testing.assert_allclose(m.root_positions[0], [0.015, 0.02, 0.91], atol=1e-15)


def test_partial_and_mixed_rotation_orders():
    m = parse_bvh((DATA / "mixed.bvh").read_text(), units="cm")
    c = Rotation.from_euler("x", 90, degrees=True)  # Y-up file -> Z-up world

    def world(order, angles):
        r = c * Rotation.from_euler(order, angles, degrees=True) * c.inv()
        return r.as_quat(scalar_first=True)

    # frame 0: Hips Zrotation 10, Yrotation -20, Xrotation 30 -> "ZYX"; Left Up Leg X 15, Y -25, Z 35;
    # frame 1: Knee Z -30, X 40; frame 2: Head Y 179; Prop Y -40, X 1
    assert_quats_close(m.local_rotations[0, 0], world("ZYX", [10, -20, 30]), atol=1e-14)
    assert_quats_close(m.local_rotations[0, 1], world("XYZ", [15, -25, 35]), atol=1e-14)
    assert_quats_close(m.local_rotations[1, 2], world("ZX", [-30, 40]), atol=1e-14)
    assert_quats_close(m.local_rotations[2, 4], world("Y", [179]), atol=1e-14)
    assert_quats_close(m.local_rotations[1, 5], world("YX", [-40, 1]), atol=1e-14)


@pytest.mark.parametrize(
    "order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "ZXZ", "XYX", "YZY", "ZX", "XY", "Y", "Z"]
)
def test_euler_kernel_agrees_with_scipy(order):
    """The vectorised Euler kernel of the reader is scipy's from_euler (upper case: intrinsic)."""
    rng = np.random.default_rng(len(order) * 7 + ord(order[0]))
    a = rng.uniform(-400.0, 400.0, (2000, len(order)))
    a[:64] = rng.choice([0.0, 90.0, -90.0, 180.0, -180.0, 360.0, 720.0, 45.0], (64, len(order)))
    w, v = _euler_quat_deg([a[:, k] for k in range(len(order))], ["XYZ".index(x) for x in order])
    q = np.stack([w] + [np.zeros(len(a)) if x is None else x for x in v], axis=-1)
    assert_quats_close(q, Rotation.from_euler(order, a, degrees=True).as_quat(scalar_first=True), atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=4e-16 * 4)


def test_crlf_tabs_spacing_and_blank_lines():
    lf = (DATA / "mixed.bvh").read_text()
    messy = (
        lf.replace("\n", " \t\r\n")  # CRLF with trailing blanks
        .replace("  ", "\t")
        .replace("Frames: 3", "Frames:\t 3")
        .replace("Frame Time: 0.04", "Frame   Time  :0.04")
        .replace("MOTION", "\r\n\r\nMOTION")
    )
    m = parse_bvh(messy, units="cm")
    assert_same(m, parse_bvh(lf, units="cm"))
    # old Mac line ends (CR only) too
    m = parse_bvh(lf.replace("\n", "\r"), units="cm")
    assert m.num_frames == 3


def test_wrapped_rows_equal_one_row_per_frame():
    m = parse_bvh((DATA / "mixed.bvh").read_text(), units="cm")
    text = dumps_bvh(m)
    rows = text.split("Frame Time: 0.04\n")[1].splitlines()
    assert len(rows) == 3 and all(len(r.split()) == 23 for r in rows)
    assert_motions_close(parse_bvh(text, units="cm"), m, atol_rad=1e-9, atol_m=1e-9)


def test_brace_on_the_name_line_and_end_site_keyword():
    text = (
        "HIERARCHY\nROOT End Effector{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
        "JOINT EndSite {\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\nEnd Site{\nOFFSET 0 2 0\n}\n}\n}\n"
        "MOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0 45\n"
    )
    m = parse_bvh(text, units="m")
    assert m.skeleton.names == ("End Effector", "EndSite")  # joints, whatever their names say
    assert len(m.skeleton.end_site_parents) == 1  # found by the keyword


def test_frame_time_to_fps():
    def fps(ft: str) -> ms.Motion:
        return parse_bvh((DATA / "arm.bvh").read_text().replace("0.0333333", ft), units="cm")

    assert fps("0.0083333").fps == 120.0
    assert fps("0.008333").fps == 120.0  # 120.0048 Hz, within 0.1 %
    assert fps("0.04").fps == 25.0
    assert fps("0.0417083").fps == 24.0  # 23.976 Hz is within 0.1 % of 24 Hz
    m = fps("0.03")  # 33.33 Hz is not rounded
    assert m.fps == pytest.approx(1 / 0.03, rel=1e-15)
    assert m.metadata["frame_time"] == 0.03


def test_writer_keeps_the_frame_time_and_writes_seven_digits(cmu):
    m = load_bvh(cmu("01_01.bvh"))[:3]
    assert "Frame Time: 0.0083333\n" in dumps_bvh(m)
    m30 = m.replace(fps=30.0)
    (ft,) = re.findall(r"Frame Time: (\S+)", dumps_bvh(m30))
    assert len(ft.lstrip("0.")) >= 7 and parse_bvh(dumps_bvh(m30)).fps == 30.0
    m2 = m.replace(fps=100 / 3)
    assert parse_bvh(dumps_bvh(m2)).fps == pytest.approx(100 / 3, rel=1e-12)


def test_writer_channels_end_sites_and_roots():
    m = parse_bvh((DATA / "mixed.bvh").read_text(), units="cm")
    text = dumps_bvh(m)
    assert text.count("ROOT ") == 2 and text.count("End Site") == 3
    assert "JOINT mixamorig:Left Knee\n" in text
    assert "CHANNELS 2 Zrotation Xrotation" in text and "CHANNELS 1 Yrotation" in text  # layout kept
    back = parse_bvh(text, units="cm")
    assert back.metadata["channels"] == m.metadata["channels"]
    assert_motions_close(back, m, atol_rad=1e-7, atol_m=1e-7)
    np.testing.assert_allclose(back.end_site_positions, m.end_site_positions, atol=1e-7)


def test_writer_default_layout_and_six_channels_when_translations_move():
    m = parse_bvh((DATA / "mixed.bvh").read_text(), units="cm")
    plain = m.with_metadata(channels=None)
    text = dumps_bvh(plain)
    lines = text.splitlines()
    channels = {
        lines[i - 3].split(None, 1)[1]: lines[i].split()[2:] for i, s in enumerate(lines) if "CHANNELS" in s
    }
    assert channels["mixamorig:Hips"] == "Xposition Yposition Zposition Zrotation Yrotation Xrotation".split()
    assert channels["Spine"][:3] == ["Xposition", "Yposition", "Zposition"]  # translation varies
    assert channels["Head"] == ["Zrotation", "Yrotation", "Xrotation"]
    assert_motions_close(parse_bvh(text, units="cm"), m, atol_rad=1e-7, atol_m=1e-7)
    # a partial layout that cannot hold an edited rotation is widened
    q = np.array(m.local_rotations)
    q[:, 4] = [math.sqrt(0.5), math.sqrt(0.5), 0, 0]  # Head: 90° about world X, not about file Y
    edited = m.replace(local_rotations=q)
    text = dumps_bvh(edited)
    assert "CHANNELS 1 Yrotation" not in text
    assert_motions_close(parse_bvh(text, units="cm"), edited, atol_rad=1e-7, atol_m=1e-7)


def test_writer_reorders_joints_depth_first():
    m = load_bvh(DATA / "arm.bvh", units="cm")
    sk = m.skeleton
    # topological but not depth-first order: a second child of the root comes before the Wrist
    sk2 = ms.Skeleton(
        names=("Shoulder", "Elbow", "Other", "Wrist"),
        parents=np.array([-1, 0, 0, 1]),
        offsets=np.vstack([sk.offsets, [[0, 0.1, 0]]])[[0, 1, 3, 2]],
        end_site_parents=np.array([3]),
        end_site_offsets=sk.end_site_offsets,
    )
    q = m.local_rotations[:, [0, 1, 0, 2]].copy()
    q[:, 2] = [1, 0, 0, 0]
    m2 = ms.Motion(sk2, m.fps, m.root_positions, q)
    back = parse_bvh(dumps_bvh(m2), units="cm")
    assert back.skeleton.names == ("Shoulder", "Elbow", "Wrist", "Other")
    assert_motions_close(back, m2, atol_rad=1e-7, atol_m=1e-7)


def test_deep_nesting_is_fine():
    depth = 3000
    lines = ["HIERARCHY"]
    for i in range(depth):
        kw = "ROOT" if i == 0 else "JOINT"
        lines += [f"{kw} j{i}", "{", "OFFSET 0 1 0", "CHANNELS 1 Zrotation"]
    lines += ["}"] * depth + [
        "MOTION",
        "Frames: 2",
        "Frame Time: 0.1",
        " ".join(["1"] * depth),
        "0 " * depth,
    ]
    m = parse_bvh("\n".join(lines), units="m")
    assert m.num_joints == depth
    back = parse_bvh(dumps_bvh(m), units="m")
    assert back.skeleton.names == m.skeleton.names


def test_str_and_bytes_and_bom():
    text = (DATA / "arm.bvh").read_text()
    a = parse_bvh(text, units="cm")
    b = parse_bvh(b"\xef\xbb\xbf" + text.encode(), units="cm")
    assert_same(a, b)


def test_exponent_numbers_take_the_general_path():
    text = (DATA / "arm.bvh").read_text().replace("1 2 3 0 0 0 0 90", "1e0 2.0E+00 3 0 0 0 0 9e1")
    m = parse_bvh(text, units="cm")
    np.testing.assert_allclose(m.root_positions[2], [0.01, -0.03, 0.02], atol=1e-15)


# --- malformed input: FormatError with the right line ------------------------------------------------

BASE = [
    "HIERARCHY",  # 1
    "ROOT Hips",  # 2
    "{",  # 3
    "\tOFFSET 0 0 0",  # 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",  # 5
    "\tJOINT Chest",  # 6
    "\t{",  # 7
    "\t\tOFFSET 0 10 0",  # 8
    "\t\tCHANNELS 3 Zrotation Xrotation Yrotation",  # 9
    "\t\tEnd Site",  # 10
    "\t\t{",  # 11
    "\t\t\tOFFSET 0 5 0",  # 12
    "\t\t}",  # 13
    "\t}",  # 14
    "}",  # 15
    "MOTION",  # 16
    "Frames: 2",  # 17
    "Frame Time: 0.0333333",  # 18
    "1 2 3 4 5 6 7 8 9",  # 19
    "10 11 12 13 14 15 16 17 18",  # 20
]


def edit(line: int, new: str | None = None, *, insert: bool = False) -> str:
    """BASE with line ``line`` (1-based) replaced, deleted (new=None) or ``new`` inserted before it."""
    lines = list(BASE)
    if insert:
        lines.insert(line - 1, new)
    elif new is None:
        del lines[line - 1]
    else:
        lines[line - 1] = new
    return "\n".join(lines) + "\n"


def test_base_is_valid():
    m = parse_bvh(edit(1, "HIERARCHY"), units="cm")
    assert m.num_frames == 2 and m.num_joints == 2


MALFORMED = {
    # name: (text, line, words the message must contain)
    "truncated row": (edit(20, "10 11 12 13 14"), 20, ["expected 18", "found 14", "frame 1", "incomplete"]),
    "truncated frames": (  # two of three frames missing: more than the one row a short file may lack
        "\n".join([*BASE[:16], "Frames: 3", *BASE[17:19]]) + "\n",
        19,
        ["expected 27", "found 9", "frame 1", "missing", "up to 1 missing"],
    ),
    "channel count": (edit(9, "\t\tCHANNELS 3 Zrotation Xrotation"), 9, ["3 channels", "names 2"]),
    "unknown channel": (
        edit(9, "\t\tCHANNELS 3 Zrotation Wrotation Yrotation"),
        9,
        ["unknown channel", "Wrotation"],
    ),
    "repeated rotation": (edit(9, "\t\tCHANNELS 3 Zrotation Zrotation Yrotation"), 9, ["consecutive"]),
    "nan value": (edit(20, "10 11 12 13 nan 15 16 17 18"), 20, ["not finite", "frame 1"]),
    "inf value": (edit(19, "1 2 3 4 5 6 7 8 -inf"), 19, ["not finite"]),
    "huge value": (edit(19, "1 2 3 4 5 6 7 1e999 9"), 19, ["not finite"]),
    "text value": (edit(19, "1 2 3 4 5 6 7 abc 9"), 19, ["'abc' is not a number", "frame 0"]),
    "lone minus": (edit(19, "1 2 3 4 5 6 7 - 9"), 19, ["not a number"]),
    "two dots": (edit(20, "10 11 12 13 14 15 16 1.7.0 18"), 20, ["not a number"]),
    "missing HIERARCHY": (edit(1), 1, ["HIERARCHY"]),
    "missing MOTION": (edit(16), 16, ["missing MOTION"]),
    "missing Frames": (edit(17), 18, ["Frames:"]),
    "missing Frame Time": (edit(18), 18, ["Frame Time:"]),
    "ends after MOTION": ("\n".join(BASE[:16]), 16, ["Frames:"]),
    "extra brace": (edit(16, "}", insert=True), 16, ["unbalanced", "'}'"]),
    "missing brace": (edit(14), 15, ["unbalanced", "not closed"]),
    "missing open brace": (edit(7), 7, ["expected '{'", "Chest"]),
    "duplicate joint": (edit(6, "\tJOINT Hips"), 6, ["duplicate joint name", "'Hips'", "line 2"]),
    "more values": (edit(20, "10 11 12 13 14 15 16 17 18 19"), 20, ["more values", "expected 18"]),
    "more rows": (edit(21, "1 2", insert=True), 21, ["more values"]),
    "frames zero": (edit(17, "Frames: 0"), 17, ["at least 1"]),
    "frames negative": (edit(17, "Frames: -2"), 17, ["at least 1"]),
    "frames not integer": (edit(17, "Frames: 2.5"), 17, ["whole number"]),
    "frames text": (edit(17, "Frames: two"), 17, ["whole number"]),
    "frame time zero": (edit(18, "Frame Time: 0"), 18, ["positive"]),
    "frame time negative": (edit(18, "Frame Time: -0.1"), 18, ["positive"]),
    "frame time text": (edit(18, "Frame Time: fast"), 18, ["not a number"]),
    "frame time nan": (edit(18, "Frame Time: nan"), 18, ["not finite"]),
    "offset two numbers": (edit(8, "\t\tOFFSET 0 10"), 8, ["3 numbers"]),
    "offset text": (edit(8, "\t\tOFFSET 0 ten 0"), 8, ["OFFSET y", "not a number"]),
    "end site channels": (edit(12, "\t\t\tCHANNELS 1 Xrotation", insert=True), 12, ["End Site"]),
    "joint outside root": (edit(16, "JOINT Stray", insert=True), 16, ["outside"]),
    "unknown keyword": (edit(8, "\t\tOFSET 0 10 0"), 8, ["unexpected"]),
    "no name": (edit(6, "\tJOINT"), 6, ["without a name"]),
    "nested root": (edit(6, "\tROOT Chest"), 6, ["nested"]),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_input_raises_format_error_with_the_line(case):
    text, line, words = MALFORMED[case]
    with pytest.raises(FormatError) as info:
        parse_bvh(text, path="x.bvh", units="cm")
    err = info.value
    assert err.line == line, (case, err)
    assert str(err).startswith(f"x.bvh:{line}: ")
    for w in words:
        assert w in err.reason, (case, err.reason)


def test_number_errors_name_the_channel():
    with pytest.raises(FormatError) as info:
        parse_bvh(edit(19, "1 2 3 4 5 6 7 abc 9"), units="cm")
    assert info.value.field == "Chest.Xrotation"
    with pytest.raises(FormatError) as info:
        parse_bvh(edit(20, "10 11 12 13 nan 15 16 17 18"), units="cm")
    assert info.value.field == "Hips.Yrotation"
    with pytest.raises(FormatError) as info:
        parse_bvh(edit(9, "\t\tCHANNELS 3 Zrotation Wrotation Yrotation"), units="cm")
    assert info.value.field == "Chest"


@pytest.mark.parametrize("text", ["", "   \n\n\t\r\n"])
def test_empty_file(text):
    with pytest.raises(FormatError, match="empty") as info:
        parse_bvh(text)
    assert info.value.line == 1


def test_binary_junk():
    raw = edit(1, "HIERARCHY").encode()
    lines = raw.split(b"\n")
    for line, junk in ((8, b"\x00"), (6, b"\xff\xfe"), (19, b"\x00"), (20, b"\xff"), (3, b"\x01")):
        bad = list(lines)
        bad[line - 1] = bad[line - 1][:2] + junk + bad[line - 1][2:]
        with pytest.raises(FormatError) as info:
            parse_bvh(b"\n".join(bad), units="cm")
        assert info.value.line == line, (line, junk, info.value)
        assert "binary" in info.value.reason or "not UTF-8" in info.value.reason
    with pytest.raises(FormatError, match="binary"):
        parse_bvh(bytes(range(256)) * 4)


def test_hostile_frame_count_does_not_allocate():
    tracemalloc.start()  # numpy reports its arrays to tracemalloc
    try:
        with pytest.raises(FormatError, match="truncated") as info:
            parse_bvh(edit(17, "Frames: 999999999999"), units="cm")
        assert info.value.line == 20
        # without channels there is nothing to check the count against but the rows
        no_channels = (
            "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 999999999999\nFrame Time: 1\n"
        )
        with pytest.raises(FormatError, match="rows"):
            parse_bvh(no_channels, units="m")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20, f"{peak / 2**20:.0f} MiB for a file of a few lines"


def test_missing_file_and_bad_options(tmp_path):
    with pytest.raises(FormatError, match="no such file"):
        ms.load(tmp_path / "nope.bvh")
    with pytest.raises(MotionValueError, match="up must be"):
        load_bvh(DATA / "arm.bvh", up="x")
    with pytest.raises(MotionValueError, match="units must be"):
        load_bvh(DATA / "arm.bvh", units="feet")
    with pytest.raises(MotionValueError, match="units must be"):
        load_bvh(DATA / "arm.bvh", units=-1.0)


def test_load_with_an_unknown_option_lists_the_valid_ones(tmp_path):
    with pytest.raises(MotionError) as info:
        ms.load(DATA / "arm.bvh", unit="cm")
    assert "unit" in str(info.value) and "up" in str(info.value) and "units" in str(info.value)
    with pytest.raises(MotionError, match="rotation_order"):
        ms.save(load_bvh(DATA / "arm.bvh", units="cm"), tmp_path / "x.bvh", order="ZXY")
    assert not (tmp_path / "x.bvh").exists()


def test_save_does_not_replace_an_existing_file(tmp_path):
    m = load_bvh(DATA / "arm.bvh", units="cm")
    target = tmp_path / "arm.bvh"
    target.write_bytes(b"precious")
    with pytest.raises(FileExists):
        ms.save(m, target)
    assert target.read_bytes() == b"precious"
    assert list(tmp_path.iterdir()) == [target]  # no temporary left behind
    ms.save(m, target, overwrite=True)
    assert_motions_close(ms.load(target, units="cm"), m, atol_rad=1e-7, atol_m=1e-7)


def test_writer_rejects_names_it_cannot_write_back():
    m = load_bvh(DATA / "arm.bvh", units="cm")
    sk = m.skeleton
    bad = ms.Skeleton(
        ("Shoulder", "Elbow ", "Wrist"), sk.parents, sk.offsets, sk.end_site_parents, sk.end_site_offsets
    )
    with pytest.raises(FormatError, match="cannot be written"):
        dumps_bvh(m.replace(skeleton=bad))


# --- fuzzing ---------------------------------------------------------------------------------------------

FUZZ_BASES = [
    (DATA / "arm.bvh").read_bytes(),
    (DATA / "mixed.bvh").read_bytes(),
    edit(1, "HIERARCHY").encode(),
]
VOCAB = [
    b"{", b"}", b"ROOT", b"JOINT", b"End", b"Site", b"OFFSET", b"CHANNELS", b"MOTION", b"HIERARCHY",
    b"Frames:", b"Frame", b"Time:", b"nan", b"inf", b"-", b"+", b".", b"-.", b"1e999", b"-0.5", b"3", b"0",
    b"6", b"Xrotation", b"Yposition", b"999999999999", b"-1", b"\x00", b"\xff", b"\r", b"\t", b"1.2.3",
]  # fmt: skip


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_parse_returns_a_motion_or_raises_format_error(data):
    b = bytearray(data.draw(st.sampled_from(FUZZ_BASES)))
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["token", "char", "truncate", "junk"]))
        if op == "token":
            toks = [m.span() for m in re.finditer(rb"\S+", bytes(b))]
            if not toks:
                continue
            i0, i1 = toks[data.draw(st.integers(0, len(toks) - 1))]
            how = data.draw(st.sampled_from(["delete", "duplicate", "replace"]))
            new = {
                "delete": b"",
                "duplicate": b[i0:i1] + b" " + b[i0:i1],
                "replace": data.draw(st.sampled_from(VOCAB) | st.binary(min_size=1, max_size=4)),
            }[how]
            b[i0:i1] = new
        elif op == "char" and b:
            i = data.draw(st.integers(0, len(b) - 1))
            how = data.draw(st.sampled_from(["delete", "duplicate", "replace"]))
            if how == "delete":
                del b[i]
            elif how == "duplicate":
                b.insert(i, b[i])
            else:
                b[i] = data.draw(st.integers(0, 255))
        elif op == "truncate":
            del b[data.draw(st.integers(0, len(b))) :]
        else:
            i = data.draw(st.integers(0, len(b)))
            b[i:i] = data.draw(st.binary(min_size=1, max_size=8))
    units = data.draw(st.sampled_from(["auto", "cm", 1.0]))
    up = data.draw(st.sampled_from(["y", "z"]))
    try:
        m = parse_bvh(bytes(b), units=units, up=up)
    except FormatError as e:
        assert e.line is None or e.line >= 1
        return
    assert isinstance(m, ms.Motion)
    assert np.isfinite(m.local_rotations).all()


DECIMAL = st.builds(
    lambda sign, whole, frac: sign + whole + frac,
    st.sampled_from(["", "-", "+"]),
    st.from_regex(r"[0-9]{0,7}", fullmatch=True),
    st.one_of(st.just(""), st.from_regex(r"\.[0-9]{0,8}", fullmatch=True)),
).filter(lambda t: any(c.isdigit() for c in t))
SPACE = st.sampled_from([" ", "  ", "\t", "\n", " \r\n"])


@settings(max_examples=150, deadline=None)
@given(tokens=st.lists(st.tuples(DECIMAL, SPACE), min_size=1, max_size=60), cut=st.integers(0, 3))
def test_fast_decimal_reader_is_exact(tokens, cut):
    """The integer-based reader of the MOTION block gives exactly Python's float() of each token."""
    text = "".join(t + sp for t, sp in tokens)
    got = _parse_decimals(text.encode())
    assert got is not None
    want = np.array([float(t) for t, _ in tokens])
    np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64))  # bit for bit: -0.0 too


@settings(max_examples=150, deadline=None)
@given(tokens=st.lists(st.tuples(DECIMAL, SPACE), min_size=1, max_size=30), edits=st.data())
def test_fast_decimal_reader_rejects_what_is_not_a_number(tokens, edits):
    """After random insertions of '.', '-', '+', spaces and digits, the reader either gives exactly the
    floats of the whitespace-separated tokens or gives up (None): never a wrong number."""
    b = bytearray("".join(t + sp for t, sp in tokens).encode())
    for _ in range(edits.draw(st.integers(1, 3))):
        i = edits.draw(st.integers(0, len(b)))
        b[i:i] = edits.draw(st.sampled_from([b".", b"-", b"+", b" ", b"0", b"\n", b"-."]))
    got = _parse_decimals(bytes(b))
    if got is not None:
        want = np.array([float(t) for t in bytes(b).split()])
        np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64))


def test_units_table():
    assert UNITS["cmu"] == pytest.approx(0.0254 / 0.45)
    assert set(UNITS) == {"m", "cm", "mm", "inch", "cmu"}


# --- the body's medians, without np.median (whose NaN check imports numpy.ma) ---------------------------

_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(deadline=None, max_examples=300)
@given(st.lists(st.one_of(_FLOATS, st.sampled_from([0.0, -0.0, 1.0, 1.0, 2.5])), min_size=1, max_size=80))
def test_the_body_median_is_np_median_bit_for_bit(values):
    from motionsphere.io.bvh_units import _median

    a = np.array(values)
    with np.errstate(all="ignore"):
        expected = float(np.median(a))
    got = _median(a)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert np.float64(got).tobytes() == np.float64(expected).tobytes()  # -0.0 and 0.0 told apart


@pytest.mark.parametrize("n_frames", [1, 2, 63, 64, 65, 127, 128, 2752, 50_000])
def test_the_body_sampled_frames_are_np_unique(n_frames):
    from motionsphere.io.bvh_units import _SAMPLE_FRAMES, _distinct

    picked = np.linspace(0, n_frames - 1, min(n_frames, _SAMPLE_FRAMES)).round().astype(np.int64)
    np.testing.assert_array_equal(_distinct(picked), np.unique(picked))
    np.testing.assert_array_equal(_distinct(np.array([0, 0, 1, 3, 3, 3, 7])), [0, 1, 3, 7])

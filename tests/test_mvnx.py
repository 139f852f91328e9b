"""MVNX (Xsens MVN Analyze XML) reader: motionsphere.io.mvnx.

No public MVNX sample exists (FORMATS.md §2.3), so the tests write small files with the real layout:
a namespace, <segments> with their points, <sensors>, <joints>, then <frames> with two leading
calibration frames (identity, tpose) and normal frames whose rotations are known in closed form.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionsphere
from motionsphere.errors import FormatError, MotionValueError
from motionsphere.io.mvnx import FORMAT, MVN_JOINTS, MVN_PARENTS, MVN_SEGMENTS, load_mvnx, parse_mvnx
from motionsphere.kinematics.retarget import to_humanoid
from motionsphere.motion import Motion
from motionsphere.rotations import quat_apply, quat_conjugate, quat_from_axis_angle, quat_multiply
from motionsphere.testing import assert_quats_close

NS = "http://www.xsens.com/mvn/mvnx"
FIXTURES = Path(__file__).resolve().parent / "data"

#: Each segment's proximal joint in its parent's frame at the identity pose (a T-pose facing +X) [m].
JOINT_VECTORS = {
    "L5": (0, 0, 0.10), "L3": (0, 0, 0.10), "T12": (0, 0, 0.10), "T8": (0, 0, 0.10), "Neck": (0, 0, 0.20),
    "Head": (0, 0, 0.10), "RightShoulder": (0, -0.03, 0.15), "RightUpperArm": (0, -0.15, 0),
    "RightForeArm": (0, -0.28, 0), "RightHand": (0, -0.25, 0), "LeftShoulder": (0, 0.03, 0.15),
    "LeftUpperArm": (0, 0.15, 0), "LeftForeArm": (0, 0.28, 0), "LeftHand": (0, 0.25, 0),
    "RightUpperLeg": (0, -0.09, 0), "RightLowerLeg": (0, 0, -0.42), "RightFoot": (0, 0, -0.40),
    "RightToe": (0.15, 0, -0.08), "LeftUpperLeg": (0, 0.09, 0), "LeftLowerLeg": (0, 0, -0.42),
    "LeftFoot": (0, 0, -0.40), "LeftToe": (0.15, 0, -0.08),
}  # fmt: skip
TIPS = {
    "Head": ("pTopOfHead", (0, 0, 0.2)),
    "RightHand": ("pRightTopOfHand", (0, -0.18, 0)),
    "LeftHand": ("pLeftTopOfHand", (0, 0.18, 0)),
    "RightToe": ("pRightToe", (0.07, 0, 0)),
    "LeftToe": ("pLeftToe", (0.07, 0, 0)),
}
PELVIS = np.array([0.1, 0.2, 0.95])
YAW, ELBOW = 0.1, 0.25  # rad per frame: pelvis yaw, right elbow about +Z


def rz(angle) -> np.ndarray:
    return quat_from_axis_angle([0.0, 0.0, 1.0], np.asarray(angle, dtype=float))


def fk(local: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Globals (F, 23, 4) and segment origins (F, 23, 3) of the MVN body from local rotations."""
    g = np.empty_like(local)
    p = np.empty(local.shape[:2] + (3,))
    for i, n in enumerate(MVN_SEGMENTS):
        par = MVN_PARENTS[n]
        if par is None:
            g[:, i], p[:, i] = local[:, i], root
            continue
        k = MVN_SEGMENTS.index(par)
        g[:, i] = quat_multiply(g[:, k], local[:, i])
        p[:, i] = p[:, k] + quat_apply(g[:, k], np.array(JOINT_VECTORS[n], float))
    return g, p


def analytic_frames(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Normal frames: the pelvis yaws by YAW·k, the right forearm turns by ELBOW·k about +Z on it."""
    k = np.arange(n)
    local = np.tile([1.0, 0, 0, 0], (n, 23, 1))
    local[:, 0] = rz(YAW * k)
    local[:, MVN_SEGMENTS.index("RightForeArm")] = rz(ELBOW * k)
    return fk(local, PELVIS + np.outer(k, [0.01, 0.0, 0.0]))


def random_frames(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    rv = rng.normal(scale=0.4, size=(n, 23, 3))
    ang = np.linalg.norm(rv, axis=-1)
    local = quat_from_axis_angle(rv, ang)
    return fk(local, PELVIS + rng.normal(scale=0.1, size=(n, 3)))


def fmt(values: np.ndarray) -> str:
    return " ".join(f"{v:.12g}" for v in np.asarray(values).ravel())


def mvnx_text(
    q: np.ndarray,
    p: np.ndarray,
    *,
    ns: str | None = "default",
    calibration=("identity", "tpose"),
    segments=True,
    points=True,
    joints=True,
    frame_rate: str | None = "60",
    tpose_yaw: float = 0.3,
    times=True,
) -> str:
    """An MVNX file in the layout of FORMATS.md §2.3 (namespace: "default", "prefix" or None)."""
    pre = "mvn:" if ns == "prefix" else ""
    decl = {"default": f' xmlns="{NS}"', "prefix": f' xmlns:mvn="{NS}"', None: ""}[ns]

    def tag(name: str) -> str:
        return pre + name

    out = ['<?xml version="1.0" encoding="UTF-8" standalone="yes"?>']
    frames_open = f'<{tag("frames")} segmentCount="23" sensorCount="17" jointCount="22">'
    if segments:
        out.append(f'<{tag("mvnx")}{decl} version="4">')
        out.append(f'<{tag("mvn")} version="2019.2.1" build="1234"/>')
        out.append(f"<{tag('comment')}>synthetic test file</{tag('comment')}>")
        rate = f' frameRate="{frame_rate}"' if frame_rate is not None else ""
        out.append(
            f'<{tag("subject")} label="tester"{rate} segmentCount="23" recDate="2024" '
            'configuration="FullBody" userScenario="noLevel">'
        )
        out.append(f"<{tag('segments')}>")
        for i, n in enumerate(MVN_SEGMENTS):
            out.append(f'<{tag("segment")} label="{n}" id="{i + 1}">')
            if points:
                out.append(f"<{tag('points')}>")
                pts = [(MVN_JOINTS.get(n, "pHipOrigin"), (0, 0, 0))]
                pts += [(MVN_JOINTS[c], JOINT_VECTORS[c]) for c in MVN_SEGMENTS if MVN_PARENTS[c] == n]
                if n in TIPS:
                    pts.append(TIPS[n])
                for label, v in pts:
                    out.append(
                        f'<{tag("point")} label="{label}"><{tag("pos_b")}>{fmt(v)}</{tag("pos_b")}>'
                        f"</{tag('point')}>"
                    )
                out.append(f"</{tag('points')}>")
            out.append(f"</{tag('segment')}>")
        out.append(f"</{tag('segments')}>")
        out.append(
            f"<{tag('sensors')}>"
            + "".join(f'<{tag("sensor")} label="{s}"/>' for s in ("Pelvis", "T8"))
            + f"</{tag('sensors')}>"
        )
        if joints:
            out.append(f"<{tag('joints')}>")
            for c in MVN_SEGMENTS[1:]:
                j = MVN_JOINTS[c]
                out.append(
                    f'<{tag("joint")} label="{j}"><{tag("connector1")}>{MVN_PARENTS[c]}/{j}'
                    f"</{tag('connector1')}><{tag('connector2')}>{c}/{j}</{tag('connector2')}>"
                    f"</{tag('joint')}>"
                )
            out.append(f"</{tag('joints')}>")
        out.append(frames_open)
    else:
        out.append(f'<{tag("frames")}{decl} segmentCount="23">')

    def frame(kind: str, qq: np.ndarray, pp: np.ndarray, time: str, index: str) -> None:
        t = f' time="{time}"' if times else ""
        out.append(f'<{tag("frame")}{t} index="{index}" tc="" ms="" type="{kind}">')
        out.append(f"<{tag('orientation')}>{fmt(qq)}</{tag('orientation')}>")
        out.append(f"<{tag('position')}>{fmt(pp)}</{tag('position')}>")
        out.append(f"<{tag('jointAngle')}>{fmt(np.zeros(66))}</{tag('jointAngle')}>")
        out.append(f"</{tag('frame')}>")

    for kind in calibration:
        yaw = 0.0 if kind == "identity" else tpose_yaw
        qc, pc = fk(np.tile([1.0, 0, 0, 0], (1, 23, 1)), PELVIS[None])  # the identity pose
        qc = quat_multiply(rz(yaw), qc)  # every segment turned by the same yaw about Z
        pc = PELVIS + quat_apply(rz(yaw), pc - PELVIS)
        frame(kind, qc[0], pc[0], "0", "")
    for k in range(len(q)):
        frame("normal", q[k], p[k], f"{k * 1000 / 60:.3f}", str(k))
    out.append(f"</{tag('frames')}>")
    if segments:
        out.append(f"</{tag('subject')}>")
        out.append(f'<{tag("securityCode")} code="0"/>')
        out.append(f"</{tag('mvnx')}>")
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def analytic() -> tuple[str, np.ndarray, np.ndarray]:
    q, p = analytic_frames(8)
    return mvnx_text(q, p), q, p


def test_analytic_file(analytic):
    text, q, p = analytic
    m = parse_mvnx(text)
    assert m.skeleton.names == MVN_SEGMENTS
    for child, parent in (
        ("L5", "Pelvis"),
        ("Head", "Neck"),
        ("RightShoulder", "T8"),
        ("RightHand", "RightForeArm"),
        ("LeftUpperLeg", "Pelvis"),
        ("RightToe", "RightFoot"),
    ):
        assert m.skeleton.parent_of(child) == parent
    assert m.fps == 60 and m.num_frames == 8  # the 2 calibration frames are not motion
    assert m.metadata["frame_types"] == {"identity": 1, "tpose": 1, "normal": 8}
    assert m.metadata["calibration"]["type"] == "identity" and m.metadata["calibration"]["frame"] == 0
    assert set(m.metadata["offsets_from"].values()) == {"joints"}
    k = np.arange(8)
    assert_quats_close(m.global_rotations[:, 0], rz(YAW * k), atol=1e-9)
    assert_quats_close(
        m.global_rotations[:, MVN_SEGMENTS.index("RightForeArm")], rz((YAW + ELBOW) * k), atol=1e-9
    )
    assert_quats_close(
        m.global_rotations[:, MVN_SEGMENTS.index("RightHand")], rz((YAW + ELBOW) * k), atol=1e-9
    )
    assert_quats_close(m.global_rotations[:, MVN_SEGMENTS.index("LeftHand")], rz(YAW * k), atol=1e-9)
    np.testing.assert_allclose(m.root_positions, p[:, 0], atol=1e-12)
    np.testing.assert_allclose(m.global_positions, p, atol=1e-9)  # offsets reproduce the file's positions
    np.testing.assert_allclose(
        m.skeleton.offsets[MVN_SEGMENTS.index("RightForeArm")], [0, -0.28, 0], atol=1e-12
    )
    # end sites at the head top, hand tips and toe tips
    tips = {m.skeleton.names[i] for i in m.skeleton.end_site_parents}
    assert tips == set(TIPS)
    meta = m.metadata
    assert meta["subject"]["label"] == "tester" and meta["mvn"]["build"] == "1234"
    assert meta["comment"] == "synthetic test file" and meta["mvnx_version"] == "4"
    assert meta["sensors"] == ["Pelvis", "T8"] and len(meta["joints"]) == 22


@pytest.mark.parametrize("ns", ["default", "prefix", None])
def test_namespace_agnostic(analytic, ns):
    text, q, p = analytic
    m = parse_mvnx(mvnx_text(q, p, ns=ns))
    ref = parse_mvnx(text)
    np.testing.assert_array_equal(m.local_rotations, ref.local_rotations)
    assert m.skeleton == ref.skeleton


def test_random_motion_round_trips_through_fk():
    q, p = random_frames(20)
    m = parse_mvnx(mvnx_text(q, p))
    assert_quats_close(m.global_rotations, q, atol=1e-9)
    np.testing.assert_allclose(m.global_positions, p, atol=1e-9)


def test_calibration_choices():
    q, p = random_frames(6, seed=3)
    text = mvnx_text(q, p, tpose_yaw=0.3)
    m = parse_mvnx(text, calibration="tpose")
    qt = quat_multiply(rz(0.3), np.tile([1.0, 0, 0, 0], (23, 1)))
    assert_quats_close(m.global_rotations, quat_multiply(q, quat_conjugate(qt)[None]), atol=1e-9)
    np.testing.assert_allclose(m.global_positions, p, atol=1e-9)  # positions never depend on the rest pose
    assert m.metadata["calibration"]["type"] == "tpose" and m.metadata["calibration"]["frame"] == 1
    # the rest pose is the T-pose: offsets turned by its yaw
    np.testing.assert_allclose(
        m.skeleton.offsets[MVN_SEGMENTS.index("RightForeArm")], quat_apply(rz(0.3), [0, -0.28, 0]), atol=1e-12
    )
    raw = parse_mvnx(text, calibration=None)
    assert_quats_close(raw.global_rotations, q, atol=1e-9)
    m3 = parse_mvnx(text, calibration=3)
    assert_quats_close(m3.global_rotations[3], np.tile([1.0, 0, 0, 0], (23, 1)), atol=1e-12)
    np.testing.assert_allclose(m3.global_positions, p, atol=1e-9)
    with pytest.raises(MotionValueError, match="no 'npose' frame"):
        parse_mvnx(text, calibration="npose")
    with pytest.raises(MotionValueError, match="out of range"):
        parse_mvnx(text, calibration=6)
    with pytest.raises(MotionValueError, match="calibration must be"):
        parse_mvnx(text, calibration="skip3")
    # no identity frame: the identity rotations are the identity pose
    m = parse_mvnx(mvnx_text(q, p, calibration=("tpose",)))
    assert m.metadata["calibration"]["frame"] is None
    assert_quats_close(m.global_rotations, q, atol=1e-9)


def test_npose_and_isb_frames_are_calibration_not_motion():
    q, p = random_frames(4)
    m = parse_mvnx(mvnx_text(q, p, calibration=("identity", "npose", "tpose-isb")), calibration="npose")
    assert m.num_frames == 4 and m.metadata["frame_types"] == {
        "identity": 1,
        "npose": 1,
        "tpose-isb": 1,
        "normal": 4,
    }


@pytest.mark.parametrize("what", ["points", "joints"])
def test_offsets_without_joints_or_points(analytic, what):
    text, q, p = analytic
    ref = parse_mvnx(text)
    m = parse_mvnx(mvnx_text(q, p, joints=False, points=what == "points"))
    expected = "points" if what == "points" else "positions"
    assert set(m.metadata["offsets_from"].values()) == {expected}
    np.testing.assert_allclose(m.skeleton.offsets[1:], ref.skeleton.offsets[1:], atol=1e-9)
    np.testing.assert_allclose(m.global_positions, p, atol=1e-9)


def test_bare_frames_root():
    q, p = random_frames(5)
    m = parse_mvnx(mvnx_text(q, p, segments=False))
    assert m.skeleton.names == MVN_SEGMENTS
    assert m.fps == pytest.approx(60.0, rel=1e-4)  # from the frames' time [ms]
    assert m.metadata["fps_source"] == "time"
    assert_quats_close(m.global_rotations, q, atol=1e-9)
    np.testing.assert_allclose(m.global_positions, p, atol=1e-9)


def test_frame_rate_sources():
    q, p = random_frames(3)
    assert parse_mvnx(mvnx_text(q, p, frame_rate=None)).fps == pytest.approx(60.0, rel=1e-4)
    assert parse_mvnx(mvnx_text(q, p), fps=120).fps == 120
    with pytest.raises(FormatError, match="no frame rate"):
        parse_mvnx(mvnx_text(q, p, frame_rate=None, times=False))
    with pytest.raises(MotionValueError, match="fps"):
        parse_mvnx(mvnx_text(q, p), fps=-1)


def test_load_streams_a_large_file(tmp_path):
    q, p = random_frames(1500, seed=7)
    text = mvnx_text(q, p)
    assert len(text) > 2 * (1 << 20)  # more than two chunks of 1 MiB
    path = tmp_path / "mvnx_large.mvnx"
    path.write_text(text)
    m = load_mvnx(path)
    assert m.metadata["source"] == str(path) and m.num_frames == 1500
    assert_quats_close(m.global_rotations, q, atol=1e-9)


def test_fixture_and_registry(tmp_path):
    m = motionsphere.load(FIXTURES / "mvnx_small.mvnx")
    assert isinstance(m, Motion) and m.metadata["format"] == "mvnx" and m.num_frames == 4
    assert FORMAT.extensions == (".mvnx",) and FORMAT.sniff(b'<?xml?><mvnx version="4">')
    assert not FORMAT.sniff(b"// Update Rate: 100Hz")


def test_to_humanoid_keeps_the_arm_direction(analytic):
    """The T-pose rest (arms along ±Y) maps onto the humanoid: the right forearm still points where it did."""
    text, q, p = analytic
    m = parse_mvnx(text)
    mapping = {
        "pelvis": "Pelvis",
        "chest": "T8",
        "head": "Head",
        "r_upper_arm": "RightUpperArm",
        "r_lower_arm": "RightForeArm",
        "r_hand": "RightHand",
        "l_upper_arm": "LeftUpperArm",
        "l_lower_arm": "LeftForeArm",
        "l_hand": "LeftHand",
        "r_upper_leg": "RightUpperLeg",
        "r_lower_leg": "RightLowerLeg",
        "r_foot": "RightFoot",
        "l_upper_leg": "LeftUpperLeg",
        "l_lower_leg": "LeftLowerLeg",
        "l_foot": "LeftFoot",
    }
    h = to_humanoid(m, mapping)
    sk = h.skeleton
    elbow, wrist = sk.index("r_lower_arm"), sk.index("r_hand")
    d = h.global_positions[:, wrist] - h.global_positions[:, elbow]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    src = (
        m.global_positions[:, MVN_SEGMENTS.index("RightHand")]
        - m.global_positions[:, MVN_SEGMENTS.index("RightForeArm")]
    )
    src /= np.linalg.norm(src, axis=1, keepdims=True)
    np.testing.assert_allclose(d, src, atol=1e-9)


def mini(labels, links, n_frames=1) -> str:
    """A minimal MVNX: segments without points, joints ``(parent, child)``, identity frames."""
    segs = "".join(f'<segment label="{n}"/>' for n in labels)
    joints = "".join(
        f'<joint label="j{k}"><connector1>{a}/p</connector1><connector2>{b}/p</connector2></joint>'
        for k, (a, b) in enumerate(links)
    )
    o, p = " ".join(["1 0 0 0"] * len(labels)), " ".join(f"{k} 0 1" for k in range(len(labels)))
    frame = f'<frame type="normal"><orientation>{o}</orientation><position>{p}</position></frame>'
    return (
        f'<mvnx><subject frameRate="60"><segments>{segs}</segments><joints>{joints}</joints>'
        f"<frames>{frame * n_frames}</frames></subject></mvnx>"
    )


def test_segments_outside_mvn_follow_the_joints():
    labels = ["Prop1", "Pelvis", "Orphan", "Chain1", "Chain2"]
    m = parse_mvnx(mini(labels, [("Pelvis", "Prop1"), ("Chain1", "Chain2"), ("Prop1", "Chain1")]))
    sk = m.skeleton
    assert (
        sk.names[0] == "Pelvis" and sk.parent_of("Prop1") == "Pelvis" and sk.parent_of("Chain2") == "Chain1"
    )
    assert sk.parent_of("Orphan") is None and any("'Orphan'" in w for w in m.warnings)
    assert m.metadata["parents_from"]["Prop1"] == "joints"
    np.testing.assert_allclose(m.global_positions[0, sk.index("Chain2")], [4, 0, 1])  # offsets from positions
    long = parse_mvnx(mini([f"S{k}" for k in range(2000)], [(f"S{k}", f"S{k + 1}") for k in range(1999)]))
    assert long.skeleton.parents[-1] == 1998  # a 2000-segment chain, no recursion limit
    with pytest.raises(FormatError, match="in a loop") as e:
        parse_mvnx(mini(["A", "B", "C"], [("A", "B"), ("B", "C"), ("C", "A")]))
    assert e.value.field == "joints"


# --- malformed files -----------------------------------------------------------------------------


def _bad(text: str, *, match: str, line: int | None = None, field: str | None = None) -> FormatError:
    with pytest.raises(FormatError, match=match) as info:
        parse_mvnx(text, path="bad.mvnx")
    e = info.value
    assert str(e).startswith("bad.mvnx")
    if line is not None:
        assert e.line == line, str(e)
    if field is not None:
        assert e.field == field, str(e)
    return e


def _line_of(text: str, needle: str, nth: int = 0) -> int:
    starts = [m.start() for m in re.finditer(re.escape(needle), text)]
    return text.count("\n", 0, starts[nth]) + 1


def test_malformed_xml_names_the_line(analytic):
    text = analytic[0]
    cut = text.replace("</orientation>", "</orientatio>", 3)
    _bad(cut, match="not well-formed XML: mismatched tag", line=_line_of(text, "</orientation>"))
    _bad(text[: len(text) // 2], match="not well-formed XML", line=None)
    _bad("", match="empty file", line=1)
    _bad("   \n", match="empty file", line=1)
    _bad("\x00\x01binary\xff junk", match="not well-formed XML", line=1)
    _bad('<?xml version="1.0"?>\n<bvh><frames/></bvh>', match="root element is <bvh>", line=2)
    _bad("<mvnx><subject></subject></mvnx>", match="no normal", field="frame.type")


def test_bad_numbers_name_frame_and_segment(analytic):
    text = analytic[0]
    line = _line_of(text, "<orientation>", 4)  # the third normal frame
    values = re.findall(r"<orientation>([^<]*)</orientation>", text)[4].split()
    for token, what in (
        ("abc", "not a number"),
        ("nan", "not a finite number"),
        ("1_0", "not a number"),
        ("1e999", "not a finite number"),
    ):
        bad = list(values)
        bad[4 * 9 + 2] = token  # RightForeArm (id 9), y
        e = _bad(text.replace(" ".join(values), " ".join(bad)), match=what, line=line)
        assert e.field == "orientation.RightForeArm.y"
    short = text.replace(" ".join(values), " ".join(values[:-1]))
    _bad(short, match="holds 91 numbers; 23 segments need 92", line=line, field="orientation")
    zero = list(values)
    zero[4 * 5 : 4 * 6] = ["0", "0", "0", "0"]
    _bad(
        text.replace(" ".join(values), " ".join(zero)),
        match="Neck has norm 0",
        line=line,
        field="orientation.Neck",
    )
    pos = re.findall(r"<position>([^<]*)</position>", text)[3]
    _bad(
        text.replace(pos, pos.replace(pos.split()[0], "x1", 1)),
        match="not a number",
        field="position.Pelvis.x",
    )
    no_pos = re.sub(r"<position>[^<]*</position>", "", text, count=3)
    _bad(no_pos, match="a normal frame without <position>", field="position")


def test_bad_segments(analytic):
    text = analytic[0]
    dup = text.replace('label="L3"', 'label="L5"', 1)
    _bad(dup, match="segment 'L5' appears twice", line=_line_of(text, 'label="L3"'))
    _bad(
        text.replace("<pos_b>0 -0.28 0</pos_b>", "<pos_b>0 -0.28</pos_b>", 1),
        match="expected 3 finite numbers",
        field="jRightElbow.pos_b",
    )
    q, p = random_frames(2)
    bare = mvnx_text(q, p, segments=False).replace('segmentCount="23"', 'segmentCount="22"')
    _bad(bare, match="only the 23 MVN segments", field="segmentCount")


# --- fuzzing ---------------------------------------------------------------------------------------

FUZZ_BASE = (FIXTURES / "mvnx_small.mvnx").read_bytes()
VOCAB = [
    b"<",
    b">",
    b"</frame>",
    b'<frame type="normal">',
    b'type="tpose"',
    b"nan",
    b"1e999",
    b"-",
    b"0",
    b"&",
    b"<!--",
    b"]]>",
    b'xmlns:a="x"',
    b"<segments/>",
    b"\x00",
    b"\xff",
    b'label=""',
]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_parse_returns_a_motion_or_raises_format_error(data):
    b = bytearray(FUZZ_BASE)
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["token", "char", "truncate", "junk"]))
        if op == "token":
            toks = [m.span() for m in re.finditer(rb"[^\s<>\"]+", bytes(b))]
            if not toks:
                continue
            i0, i1 = toks[data.draw(st.integers(0, len(toks) - 1))]
            new = data.draw(
                st.sampled_from([b"", b[i0:i1] + b" " + b[i0:i1]] + VOCAB) | st.binary(max_size=4)
            )
            b[i0:i1] = new
        elif op == "char" and b:
            i = data.draw(st.integers(0, len(b) - 1))
            b[i] = data.draw(st.integers(0, 255))
        elif op == "truncate":
            del b[data.draw(st.integers(0, len(b))) :]
        else:
            i = data.draw(st.integers(0, len(b)))
            b[i:i] = data.draw(st.binary(min_size=1, max_size=8))
    calibration = data.draw(st.sampled_from(["identity", None, 0]))
    try:
        m = parse_mvnx(bytes(b), calibration=calibration)
    except FormatError as e:
        assert e.line is None or e.line >= 1
        return
    except MotionValueError:  # a calibration frame the mutated file no longer has
        return
    assert isinstance(m, Motion)
    assert np.isfinite(m.local_rotations).all() and np.isfinite(m.global_positions).all()

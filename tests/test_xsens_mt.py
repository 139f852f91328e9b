"""Xsens MT Manager text exports (motionsphere.io.xsens_mt): the 8 real OpenSense files and synthetic ones."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import require_shared_data
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import motionsphere
from motionsphere.errors import FormatError, InvalidJointName, MotionValueError
from motionsphere.humanoid import humanoid
from motionsphere.io import format_for
from motionsphere.io.xsens_mt import (
    FORMAT,
    ORIENTATION_COLUMNS,
    device_id_from_path,
    load_mt,
    load_mt_export,
    parse_mt,
)
from motionsphere.motion import Motion
from motionsphere.rotations import (
    matrix_from_quat,
    quat_apply,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
)
from motionsphere.testing import assert_quats_close

FIXTURES = Path(__file__).resolve().parent / "data"
WRAP_FIXTURE = FIXTURES / "mt_wrap-000_00B40001.txt"  # quaternions, counter wraps, one gap, empty UTC cells
EULER_FIXTURE = FIXTURES / "mt_euler-000_00B40002.txt"
#: Sensor placement of the OpenSense example trial (OpenSim's IMUHelper test: back, pelvis, tibias...).
OPENSENSE = {
    "00B42268": "chest",
    "00B42279": "pelvis",
    "00B4227D": "r_lower_leg",
    "00B4227C": "r_upper_leg",
    "00B421ED": "l_lower_leg",
    "00B421EE": "l_upper_leg",
    "00B421EF": "r_foot",
    "00B421E6": "l_foot",
}


def real_dir() -> Path:
    folder = require_shared_data("xsens-mt")
    if len(list(folder.glob("*.txt"))) != 8:
        pytest.fail(f"expected the 8 MT Manager exports in {folder}", pytrace=False)
    return folder


def read_plain(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(PacketCounter (N,), R (N, 3, 3) with R[i-1][j-1] = Mat[i][j], Acc (N, 3)), read without the reader."""
    lines = path.read_text().splitlines()
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("//"))
    cols = lines[head].split("\t")
    rows = [ln.split("\t") for ln in lines[head + 1 :] if ln.strip()]
    counter = np.array([int(r[cols.index("PacketCounter")]) for r in rows])
    mat = np.array(
        [[float(r[cols.index(f"Mat[{i}][{j}]")]) for i in (1, 2, 3) for j in (1, 2, 3)] for r in rows]
    )
    acc = np.array([[float(r[cols.index(f"Acc_{a}")]) for a in "XYZ"] for r in rows])
    return counter, mat.reshape(-1, 3, 3), acc


# --- synthetic files ---------------------------------------------------------------------------


def spin(n: int, rate: float = 0.05, axis=(1.0, 2.0, 3.0), start=0.3) -> np.ndarray:
    """Rotations about one fixed axis at a constant rate per packet: SLERP fills gaps exactly."""
    base = quat_from_axis_angle([0.2, -1.0, 0.4], 1.1)
    return quat_multiply(quat_from_axis_angle(axis, start + rate * np.arange(n)), base)


def euler_xyz(q: np.ndarray) -> np.ndarray:
    """Xsens roll, pitch, yaw [deg] with R = Rz(yaw) Ry(pitch) Rx(roll), from explicit matrices."""
    r = matrix_from_quat(q)
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1, 1))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.degrees(np.stack((roll, pitch, yaw), axis=-1))


def mt_text(
    counters, quats, *, kind: str = "quat", rate: str | None = "100.0Hz", ticks=None, newline: str = "\r\n"
) -> str:
    """An MT Manager export: `//` header, tab-separated columns (UTC cells empty), CRLF."""
    head = ["// Start Time: Unknown"]
    if rate is not None:
        head.append(f"// Update Rate: {rate}")
    head += [
        "// Filter Profile: human (46.1)",
        "// Option Flags: AHS Disabled ICC Disabled ",
        "// Firmware Version: 4.0.2",
    ]
    orient = {
        "quat": list(ORIENTATION_COLUMNS["quat"]),
        "matrix": [f"Mat[{i}][{j}]" for j in (1, 2, 3) for i in (1, 2, 3)],  # column-major, as MT Manager
        "euler": list(ORIENTATION_COLUMNS["euler"]),
    }[kind]
    cols = ["PacketCounter", "SampleTimeFine", "UTC_Year", "UTC_Valid", "Acc_X", "Acc_Y", "Acc_Z", *orient]
    out = [*head, "\t".join(cols)]
    for k, (c, q) in enumerate(zip(counters, quats, strict=True)):
        if kind == "quat":
            values = list(q)
        elif kind == "matrix":
            values = list(matrix_from_quat(q).T.ravel())  # column by column
        else:
            values = list(euler_xyz(q))
        stf = "" if ticks is None else str(int(ticks[k]))
        acc = ["0.1", "-0.2", "9.81"]
        out.append("\t".join([f"{int(c):05d}", stf, "", "", *acc, *(f"{v:.9f}" for v in values)]))
    return newline.join(out) + newline


WRAP_COUNTERS = [65531, 65532, 65533, 65534, 65535, 0, 1, 4, 5, 6]  # wraps after 65535, packets 2-3 missing


def wrap_expected() -> np.ndarray:
    return spin(12)  # packets 65531 .. 6 (unwrapped: 12 of them)


def write_fixtures() -> None:
    """(Re)write the mt_* fixtures in tests/data (run by hand; the tests check they match)."""
    q = wrap_expected()
    keep = [0, 1, 2, 3, 4, 5, 6, 9, 10, 11]
    ticks = 123_456 + 100 * np.array(keep)
    WRAP_FIXTURE.write_text(mt_text(WRAP_COUNTERS, q[keep], ticks=ticks), newline="")
    EULER_FIXTURE.write_text(mt_text(range(100, 106), spin(6, rate=0.4), kind="euler"), newline="")


def test_fixtures_are_current():
    q = wrap_expected()
    keep = [0, 1, 2, 3, 4, 5, 6, 9, 10, 11]
    assert WRAP_FIXTURE.read_bytes().decode() == mt_text(
        WRAP_COUNTERS, q[keep], ticks=123_456 + 100 * np.array(keep)
    )
    assert EULER_FIXTURE.read_bytes().decode() == mt_text(range(100, 106), spin(6, rate=0.4), kind="euler")


# --- the real files ----------------------------------------------------------------------------


def test_real_matrices_are_sensor_to_global_rows_by_index():
    """Mat[i][j] is row i, column j of R_GS: orthonormal, det +1, and R·Acc points up (gravity's reaction)."""
    for path in sorted(real_dir().glob("*.txt")):
        _, r, acc = read_plain(path)
        assert np.abs(np.einsum("nki,nkj->nij", r, r) - np.eye(3)).max() < 2e-6
        assert np.abs(np.linalg.det(r) - 1).max() < 3e-6
        up = np.einsum("nij,nj->ni", r, acc).mean(axis=0)
        assert abs(up[2] - 9.8) < 0.15 and np.hypot(up[0], up[1]) < 0.15, path.name
        wrong = np.einsum("nji,nj->ni", r, acc).mean(axis=0)  # the transpose does not
        assert abs(wrong[2] - 9.8) > 2, path.name


@pytest.mark.parametrize("name", ["00B421EF", "00B42268"])
def test_real_file_loads(name):
    path = next(real_dir().glob(f"*_{name}.txt"))
    counter, r, _ = read_plain(path)
    m = load_mt(path)
    assert m.skeleton.names == (name,) and m.fps == 100.0 and m.num_frames == len(counter)
    meta = m.metadata
    assert meta["format"] == "xsens_mt" and meta["device_id"] == name and meta["orientation_kind"] == "matrix"
    assert meta["packet_counter_first"] == counter[0] and meta["packet_counter_last"] == counter[-1]
    assert (
        meta["filled_frames"] == []
        and meta["warnings"] == []
        and meta["header"]["Firmware Version"] == "4.0.2"
    )
    np.testing.assert_allclose(matrix_from_quat(m.global_rotations[:, 0]), r, atol=3e-6)
    assert_quats_close(
        m.global_rotations[:, 0], Rotation.from_matrix(r).as_quat(scalar_first=True), atol=1e-6
    )
    # through the registry: .txt is shared with OpenIA and told apart by sniffing
    assert format_for(path).name == "xsens_mt"
    via = motionsphere.load(path)
    np.testing.assert_array_equal(via.local_rotations, m.local_rotations)


def test_real_files_combine_aligned_on_the_packet_counter():
    folder = real_dir()
    m = load_mt_export(folder)
    plain = {device_id_from_path(p): read_plain(p) for p in folder.glob("*.txt")}
    assert sorted(m.skeleton.names) == sorted(plain) and (m.skeleton.parents == -1).all()
    first = max(c[0] for c, _, _ in plain.values())
    last = min(c[-1] for c, _, _ in plain.values())
    assert m.metadata["packet_counter_range"] == [first, last] and m.num_frames == last - first + 1
    for k, name in enumerate(m.skeleton.names):
        counter, r, _ = plain[name]
        rows = np.searchsorted(counter, np.arange(first, last + 1))
        assert (counter[rows] == np.arange(first, last + 1)).all()
        np.testing.assert_allclose(matrix_from_quat(m.global_rotations[:, k]), r[rows], atol=3e-6)
        sensor = m.metadata["sensors"][k]
        assert sensor["device_id"] == name and sensor["frames_dropped_start"] == first - counter[0]
        assert sensor["frames_dropped_end"] == counter[-1] - last
    # calibrated: G(t) = R(t) R(c)ᵀ, identity at c
    c = 100
    cal = load_mt_export(sorted(folder.glob("*.txt")), calibration_frame=c)
    for k, name in enumerate(cal.skeleton.names):
        counter, r, _ = plain[name]
        rows = np.searchsorted(counter, np.arange(first, last + 1))
        expected = r[rows] @ r[rows[c]].T
        np.testing.assert_allclose(matrix_from_quat(cal.global_rotations[:, k]), expected, atol=1e-5)
        qr = Rotation.from_matrix(r[rows]).as_quat(scalar_first=True)
        assert_quats_close(cal.global_rotations[:, k], quat_multiply(qr, quat_conjugate(qr[c])), atol=1e-6)
    assert_quats_close(cal.global_rotations[c], np.tile([1.0, 0, 0, 0], (8, 1)), atol=1e-12)
    assert cal.metadata["calibration"]["frame"] == c


def test_real_files_on_the_humanoid():
    folder = real_dir()
    m = load_mt_export(folder, OPENSENSE, skeleton="humanoid", forward_axis=(0.0, 0.0, -1.0))
    raw = load_mt_export(folder)
    sk = m.skeleton
    assert sk.names == humanoid().skeleton.names and m.num_frames == raw.num_frames
    heading = np.array(m.metadata["calibration"]["heading_wxyz"])
    assert heading[1] == heading[2] == 0.0
    q_c = raw.global_rotations[0]
    for device, seg in OPENSENSE.items():
        q = raw.global_rotations[:, raw.skeleton.index(device)]
        expected = quat_multiply(
            quat_multiply(heading, quat_multiply(q, quat_conjugate(q_c[raw.skeleton.index(device)]))),
            quat_conjugate(heading),
        )
        assert_quats_close(m.global_rotations[:, sk.index(seg)], expected, atol=1e-9)
    # unmapped segments are rigid on their parents: the arms follow the chest
    for seg in ("r_upper_arm", "r_lower_arm", "r_hand", "l_hand"):
        assert_quats_close(
            m.global_rotations[:, sk.index(seg)], m.global_rotations[:, sk.index("chest")], atol=1e-12
        )
    assert_quats_close(m.global_rotations[0], np.tile([1.0, 0, 0, 0], (sk.num_joints, 1)), atol=1e-12)
    # the pelvis sensor's forward axis points to +X at the calibration frame
    forward = quat_apply(heading, quat_apply(q_c[raw.skeleton.index("00B42279")], [0.0, 0.0, -1.0]))
    assert abs(forward[1]) < 1e-9 and forward[0] > 0
    np.testing.assert_allclose(m.root_positions, np.tile(humanoid().rest_root_position, (m.num_frames, 1)))
    # without a forward axis: a warning, and no heading
    plain = load_mt_export(folder, OPENSENSE, skeleton="humanoid")
    assert any("forward_axis" in w for w in plain.warnings)
    assert plain.metadata["calibration"]["heading_wxyz"] == [1.0, 0.0, 0.0, 0.0]


def test_real_mapping_names_segments_and_drops_the_rest():
    folder = real_dir()
    m = load_mt_export(folder, {"00b42279": "pelvis_imu", "00B42268": "torso_imu"})
    assert set(m.skeleton.names) == {"pelvis_imu", "torso_imu"}
    assert len(m.metadata["unmapped_sensors"]) == 6
    with pytest.raises(MotionValueError, match="no file holds"):
        load_mt_export(folder, {"00B40000": "x"})
    with pytest.raises(MotionValueError, match="needs mapping"):
        load_mt_export(folder, skeleton="humanoid")
    with pytest.raises(InvalidJointName, match="humanoid segment"):
        load_mt_export(folder, {"00B42279": "hips"}, skeleton="humanoid")
    with pytest.raises(MotionValueError, match="calibration frame"):
        load_mt_export(folder, OPENSENSE, skeleton="humanoid", calibration_frame=None)


# --- synthetic files: conventions --------------------------------------------------------------


def test_wrap_gap_and_interpolation():
    m = load_mt(WRAP_FIXTURE)
    expected = wrap_expected()
    assert m.skeleton.names == ("00B40001",) and m.num_frames == 12
    assert m.metadata["filled_frames"] == [7, 8]
    assert any("2 missing packets interpolated" in w for w in m.warnings)
    assert_quats_close(m.global_rotations[:, 0], expected, atol=1e-8)  # SLERP is exact for a steady spin
    assert m.metadata["packet_counter_first"] == 65531 and m.metadata["packet_counter_last"] == 6
    assert m.metadata["sample_time_fine_start_s"] == pytest.approx(12.3456)
    held = load_mt(WRAP_FIXTURE, gaps="hold")
    assert_quats_close(held.global_rotations[7:9, 0], np.stack([expected[6]] * 2), atol=1e-8)
    with pytest.raises(FormatError, match="packet 2 is missing") as e:
        load_mt(WRAP_FIXTURE, gaps="error")
    assert e.value.field == "PacketCounter" and e.value.line == 6 + 1 + 7
    with pytest.raises(FormatError, match="more than max_gap=1"):
        load_mt(WRAP_FIXTURE, max_gap=1)


def test_quat_matrix_and_euler_agree():
    q = spin(8, rate=0.3)
    for kind in ("quat", "matrix", "euler"):
        m = parse_mt(mt_text(range(8), q, kind=kind))
        assert m.metadata["orientation_kind"] == kind
        assert_quats_close(m.global_rotations[:, 0], q, atol=1e-8)
    m = load_mt(EULER_FIXTURE)
    assert_quats_close(m.global_rotations[:, 0], spin(6, rate=0.4), atol=1e-8)


def test_euler_convention_is_extrinsic_xyz():
    """Euler_X, Y, Z = roll, pitch, yaw [deg], R = Rz(yaw)·Ry(pitch)·Rx(roll) (MTw manual §11.7.2)."""
    text = mt_text([0], [[1.0, 0, 0, 0]], kind="euler")
    lines = text.split("\r\n")
    lines[6] = "\t".join(lines[6].split("\t")[:-3] + ["10.0", "20.0", "30.0"])
    text = "\r\n".join(lines)
    m = parse_mt(text)
    rx, ry, rz = (quat_from_axis_angle(np.eye(3)[i], np.radians(a)) for i, a in enumerate((10, 20, 30)))
    assert_quats_close(m.global_rotations[0, 0], quat_multiply(rz, quat_multiply(ry, rx)), atol=1e-12)


def test_matrix_columns_are_read_by_name():
    """The same matrix with the nine columns shuffled gives the same rotation."""
    q = spin(3, rate=0.7)
    text = mt_text(range(3), q, kind="matrix")
    lines = text.split("\r\n")
    hdr = lines[5].split("\t")
    perm = list(range(7)) + list(np.random.default_rng(0).permutation(np.arange(7, 16)))
    shuffled = (
        "\r\n".join(lines[:5] + ["\t".join(np.array(r.split("\t"))[perm]) for r in lines[5:-1]]) + "\r\n"
    )
    assert shuffled.split("\r\n")[5].split("\t") != hdr
    assert_quats_close(parse_mt(shuffled).global_rotations[:, 0], q, atol=1e-8)


def test_rate_sources_and_line_endings():
    q = spin(5)
    assert parse_mt(mt_text(range(5), q, rate="60Hz")).fps == 60
    ticks = 1000 + 50 * np.arange(5)  # 5 ms per packet: 200 Hz
    m = parse_mt(mt_text(range(5), q, rate=None, ticks=ticks))
    assert m.fps == pytest.approx(200) and m.metadata["fps_source"] == "SampleTimeFine"
    assert parse_mt(mt_text(range(5), q, rate=None), fps=50).fps == 50
    with pytest.raises(FormatError, match="pass fps"):
        parse_mt(mt_text(range(5), q, rate=None))
    with pytest.raises(FormatError, match="cannot read the rate") as e:
        parse_mt(mt_text(range(5), q, rate="fast"))
    assert e.value.line == 2 and e.value.field == "Update Rate"
    for nl in ("\n", "\r"):
        assert_quats_close(parse_mt(mt_text(range(5), q, newline=nl)).global_rotations[:, 0], q, atol=1e-8)


def test_alignment_of_synthetic_sensors_across_a_wrap(tmp_path):
    q = spin(20)
    a = tmp_path / "mt-000_00B40010.txt"
    b = tmp_path / "mt-000_00B40011.txt"
    a.write_text(mt_text([(65530 + k) % 65536 for k in range(12)], q[:12]))  # 65530 .. 5
    b.write_text(mt_text([(65534 + k) % 65536 for k in range(16)], q[4:20]))  # 65534 .. 13
    m = load_mt_export([a, b])
    assert m.metadata["packet_counter_range"] == [65534, 5] and m.num_frames == 8
    assert_quats_close(m.global_rotations[:, 0], q[4:12], atol=1e-8)
    assert_quats_close(m.global_rotations[:, 1], q[4:12], atol=1e-8)
    c = tmp_path / "mt-000_00B40012.txt"
    c.write_text(mt_text(range(100, 110), q[:10]))
    with pytest.raises(FormatError, match="share no packets"):
        load_mt_export([a, c])
    d = tmp_path / "mt-000_00B40013.txt"
    d.write_text(mt_text(range(0, 10), q[:10], rate="50Hz"))
    with pytest.raises(FormatError, match="different rates"):
        load_mt_export([a, d])
    with pytest.raises(MotionValueError, match="several files for device"):
        load_mt_export([a, a])


def test_registry_and_sniff(tmp_path):
    assert FORMAT.sniff(WRAP_FIXTURE.read_bytes()[:4096])
    assert FORMAT.sniff(b"PacketCounter\tSampleTimeFine\tQuat_q0\n")
    assert not FORMAT.sniff(b"FULLBODY\t1\r\nFrames:\t3\r\n")
    assert not FORMAT.sniff(b"HIERARCHY\nROOT Hips")
    assert format_for(WRAP_FIXTURE).name == "xsens_mt"
    assert format_for(FIXTURES / "openia_full.txt").name == "openia"
    assert motionsphere.load(EULER_FIXTURE).metadata["device_id"] == "00B40002"
    with pytest.raises(MotionValueError, match="does not take"):
        motionsphere.load(EULER_FIXTURE, frames=3)
    assert device_id_from_path("x/MT_012005D6_009-001_00b421ef.txt") == "00B421EF"
    assert device_id_from_path("pelvis.txt") == "pelvis"
    folder = tmp_path / "trial"
    folder.mkdir()
    (folder / "notes.txt").write_text("not an export\n")
    (folder / "a-000_00B40001.txt").write_bytes(WRAP_FIXTURE.read_bytes())
    assert load_mt_export(folder).skeleton.names == ("00B40001",)
    with pytest.raises(FormatError, match="no MT Manager text exports"):
        load_mt_export(tmp_path)


def test_bad_options():
    text = WRAP_FIXTURE.read_text()
    for kw, match in (
        (dict(gaps="skip"), "gaps"),
        (dict(orientation="dcm"), "orientation"),
        (dict(fps=0), "fps"),
        (dict(max_gap=0), "max_gap"),
        (dict(calibration_frame=12), "calibration_frame"),
        (dict(calibration_frame=True), "calibration_frame"),
    ):
        with pytest.raises(MotionValueError, match=match):
            parse_mt(text, **kw)
    with pytest.raises(FormatError, match="no orientation columns \\(Mat"):
        parse_mt(text, orientation="matrix")


# --- malformed files -----------------------------------------------------------------------------


def _bad(text: str | bytes, match: str, line: int | None = None, field: str | None = None) -> FormatError:
    with pytest.raises(FormatError, match=match) as info:
        parse_mt(text, path="bad-000_00B40009.txt")
    e = info.value
    assert str(e).startswith("bad-000_00B40009.txt")
    if line is not None:
        assert e.line == line, str(e)
    if field is not None:
        assert e.field == field, str(e)
    return e


def _edit(text: str, row: int, column: str, value: str) -> str:
    """Replace one cell (data row 0-based, column by name)."""
    lines = text.split("\r\n")
    cols = lines[5].split("\t")
    cells = lines[6 + row].split("\t")
    cells[cols.index(column)] = value
    lines[6 + row] = "\t".join(cells)
    return "\r\n".join(lines)


def test_malformed_inputs_name_line_and_column():
    q = spin(6)
    text = mt_text(range(6), q)
    mat = mt_text(range(6), q, kind="matrix")
    _bad(text.replace("\tQuat_q2", "\tQuat_x"), "missing column 'Quat_q2'", line=6, field="Quat_q2")
    _bad(
        mat.replace("\tMat[2][3]", "\tMat[2][4]"),
        "missing column 'Mat\\[2\\]\\[3\\]'",
        line=6,
        field="Mat[2][3]",
    )
    _bad(
        text.replace("\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3", "\tGyr_X\tGyr_Y\tGyr_Z\tMag_X"),
        "no orientation columns",
        line=6,
        field="columns",
    )
    _bad(_edit(text, 2, "Quat_q1", "0.5x"), "'0.5x' is not a number", line=9, field="Quat_q1")
    _bad(_edit(text, 3, "Quat_q3", "NaN"), "'NaN' is not a finite number", line=10, field="Quat_q3")
    _bad(_edit(text, 3, "Quat_q3", "1e999"), "not a finite number", line=10, field="Quat_q3")
    _bad(_edit(text, 1, "Quat_q0", ""), "empty cell", line=8, field="Quat_q0")
    _bad(_edit(text, 1, "Quat_q0", "3"), "norm", line=8, field="Quat_q0..Quat_q3")
    _bad(_edit(mat, 4, "Mat[2][2]", "0.25"), "not orthonormal.*Mat\\[2\\]\\[2\\]", line=11, field="Mat[2][2]")
    flip = mat
    for c in ("Mat[1][3]", "Mat[2][3]", "Mat[3][3]"):
        cell = flip.split("\r\n")[7].split("\t")[flip.split("\r\n")[5].split("\t").index(c)]
        flip = _edit(flip, 1, c, f"{-float(cell):.9f}")
    _bad(flip, "reflection", line=8, field="Mat[1][1]..Mat[3][3]")
    _bad(_edit(text, 2, "PacketCounter", "00001"), "goes from 1 to 1", line=9, field="PacketCounter")
    _bad(_edit(text, 2, "PacketCounter", "1.5"), "whole number", line=9, field="PacketCounter")
    truncated = text[: text.rindex("\t", 0, len(text) - 40)]
    e = _bad(truncated, "truncated line", line=12)
    assert e.field in ORIENTATION_COLUMNS["quat"]
    _bad(
        text.replace("\r\n", "\t\r\n").replace("\t\r\n", "\r\n", 6), "fields, but the header line has", line=7
    )
    _bad("", "empty file", line=1)
    _bad("// Update Rate: 100.0Hz\r\n", "no column header line", line=2)
    _bad(text.split("\r\n", 6)[0] + "\r\n" + "\r\n".join(text.split("\r\n")[1:6]) + "\r\n", "no data rows")
    _bad(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary data", line=3)
    _bad(bytes(range(1, 256)) * 3, "no column header line|no orientation columns")


# --- fuzzing ---------------------------------------------------------------------------------------

VOCAB = [
    "\t",
    "\r\n",
    "//",
    "nan",
    "inf",
    "-",
    ".",
    "1e999",
    "65535",
    "0",
    "",
    "Quat_q0",
    "Mat[1][1]",
    "Euler_X",
    "PacketCounter",
    "Update Rate: x",
    "\x00",
    "1.2.3",
    " ",
]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    edits=st.lists(
        st.tuples(st.floats(0, 1), st.integers(0, 12), st.sampled_from(VOCAB) | st.text(max_size=4)),
        min_size=1,
        max_size=6,
    ),
    which=st.sampled_from([WRAP_FIXTURE, EULER_FIXTURE]),
    gaps=st.sampled_from(["interpolate", "hold", "error"]),
)
def test_fuzz_mutated_files_give_a_motion_or_a_format_error(edits, which, gaps):
    text = which.read_bytes().decode()
    for where, length, insert in edits:
        i = int(where * len(text))
        text = text[:i] + insert + text[i + length :]
    try:
        m = parse_mt(text, gaps=gaps)
    except FormatError as e:
        assert e.line is None or e.line >= 1
        return
    assert isinstance(m, Motion) and m.num_frames >= 1
    assert np.isfinite(m.local_rotations).all()


def test_fuzz_keeps_messages_located():
    """Every FormatError from a one-cell mutation names a line and (for cells) the column."""
    text = mt_text(range(6), spin(6), kind="matrix")
    for row in range(6):
        for col in ORIENTATION_COLUMNS["matrix"]:
            e = _bad(_edit(text, row, col, "x"), "not a number", line=7 + row, field=col)
            assert re.match(r"bad-000_00B40009\.txt:\d+: Mat\[\d\]\[\d\]: ", str(e))

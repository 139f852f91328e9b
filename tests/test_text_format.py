"""Position + quaternion text (CSV/TSV): exact round trips, columns by name, errors, fuzz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import require_shared_data
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.demo import boxing_hook
from motionsphere.io import formats
from motionsphere.io.text import FORMATS, MAGIC, dumps_text, load_text, parse_text
from motionsphere.testing import assert_motions_close

HERE = Path(__file__).parent / "data"


def two_roots() -> ms.Motion:
    """Two roots, an end site, and a joint whose translation moves (BVH position channels)."""
    sk = ms.Skeleton(("a", "b", "c"), [-1, 0, -1], [[0, 0, 1], [0, 0.5, 0], [2, 0, 0]], [1], [[0, 0, 0.3]])
    rng = np.random.default_rng(3)
    q = rng.normal(size=(4, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    tr = np.broadcast_to(sk.offsets, (4, 3, 3)).copy()
    tr[:, 1, 1] += np.linspace(0, 0.1, 4)
    tr[:, 2] += rng.normal(size=(4, 3))
    return ms.Motion(sk, 25.0, rng.normal(size=(4, 3)), q, tr)


def sample_motions() -> list[ms.Motion]:
    return [boxing_hook(), two_roots(), ms.load(require_shared_data("bvh-cmu", "01_01.bvh"))[:200]]


@pytest.mark.parametrize("delimiter", [",", "\t"])
def test_local_round_trip_is_bit_identical(delimiter):
    for m in sample_motions():
        text = dumps_text(m, space="local", delimiter=delimiter)
        a = parse_text(text)
        assert a.skeleton == m.skeleton and a.fps == m.fps
        assert np.array_equal(a.local_rotations, m.local_rotations)
        assert np.array_equal(a.root_positions, m.root_positions)
        assert np.array_equal(a.local_translations, m.local_translations)
        assert dumps_text(a, space="local", delimiter=delimiter) == text  # load -> save -> same bytes
        assert not a.warnings


def test_global_round_trip_within_1e_12():
    for m in sample_motions():
        a = parse_text(dumps_text(m))
        b = parse_text(dumps_text(a))
        assert a.skeleton == m.skeleton
        assert np.abs(a.local_rotations - m.local_rotations).max() < 1e-12
        assert np.abs(b.local_rotations - a.local_rotations).max() < 1e-12
        np.testing.assert_allclose(b.global_positions, m.global_positions, atol=1e-12)
        assert (a.joint_translations is None) == (m.joint_translations is None)


def test_header_and_metadata():
    m = boxing_hook()
    text = dumps_text(m, space="local")
    lines = text.split("\n")
    assert lines[0] == MAGIC and lines[1] == f"# fps: {m.fps!r}" and lines[2] == "# space: local"
    assert lines[3].startswith("# parents: pelvis=;chest=pelvis;")
    header = lines[7].split(",")
    assert header[:9] == ["frame", "time_s", "pelvis.px", "pelvis.py", "pelvis.pz", "pelvis.qw", "pelvis.qx",
                          "pelvis.qy", "pelvis.qz"]  # fmt: skip
    a = parse_text(text, path="x.csv")
    assert a.metadata["humanoid"] == m.metadata["humanoid"] and a.metadata["space"] == "local"
    h = ms.to_humanoid(a)  # the humanoid's own names, with its height recorded
    np.testing.assert_allclose(h.global_positions, m.global_positions, atol=1e-12)


def test_csv_through_the_registry(tmp_path):
    m = boxing_hook()
    p = ms.save(m, tmp_path / "hook.csv", space="local")
    assert_motions_close(ms.load(p), m, atol_rad=1e-12, atol_m=0)
    assert ms.io.format_for(p).name == "text"


def test_tsv_format_saves_tabs_and_loads(tmp_path, monkeypatch):
    import motionsphere.io as io

    registered = io.formats()
    monkeypatch.setattr(io, "formats", lambda: tuple(f for f in registered if f.name != "text") + FORMATS)
    m = boxing_hook()
    p = ms.save(m, tmp_path / "hook.tsv")
    assert "\t" in p.read_text().split("\n")[7] and "," not in p.read_text().split("\n")[8]
    assert_motions_close(ms.load(p), m, atol_rad=1e-12, atol_m=1e-12)


def test_registry_lists_the_tsv_format():
    """``io/__init__.formats()`` must register a module's ``FORMATS`` too (text.py has CSV and TSV)."""
    names = {f.name for f in formats()}
    if not {f.name for f in FORMATS} <= names:
        pytest.fail("the format registry does not register motionsphere.io.text.FORMATS (the .tsv format): "
                    "io/__init__.formats() must add a module's FORMATS as well as its FORMAT")  # fmt: skip


def test_columns_are_chosen_by_name():
    m = two_roots()
    text = dumps_text(m, space="local")
    lines = text.rstrip("\n").split("\n")
    head = [i for i, ln in enumerate(lines) if not ln.startswith("#")][0]
    table = [ln.split(",") for ln in lines[head:]]
    order = np.random.default_rng(0).permutation(len(table[0]))
    shuffled = [[row[k] for k in order] + ["7"] for row in table]
    shuffled[0][-1] = "note"
    text2 = "\n".join(lines[:head] + [",".join(r) for r in shuffled]) + "\n"
    a = parse_text(text2)
    assert np.array_equal(a.local_rotations, m.local_rotations)
    assert np.array_equal(a.local_translations, m.local_translations)
    assert any("ignored: note" in w for w in a.warnings)


def test_plain_table_without_skeleton_lines():
    """A hand-made file (tests/data/text_plain.csv): one root per segment, global poses kept."""
    m = load_text(HERE / "text_plain.csv")
    assert m.skeleton.names == ("pelvis", "r_upper_arm") and (m.skeleton.parents == -1).all()
    assert m.fps == 50.0 and any("time_s" in w for w in m.warnings)
    np.testing.assert_allclose(m.global_positions[1], [[0, 0, 1], [0.1, -0.2, 1.4]])
    np.testing.assert_allclose(m.global_rotations[1, 1], [np.cos(0.25), np.sin(0.25), 0, 0], atol=1e-12)


def _case(edit) -> str:
    lines = dumps_text(two_roots(), space="local").rstrip("\n").split("\n")
    edit(lines)
    return "\n".join(lines) + "\n"


def _set(row: int, col: int, value: str):
    def edit(lines):
        cells = lines[row].split(",")
        cells[col] = value
        lines[row] = ",".join(cells)

    return edit


BAD = [
    (_set(7, 4, "abc"), 8, "not a number", "a.pz"),
    (_set(8, 9, "nan"), 9, "not finite", "b.px"),
    (_set(8, 5, "2"), 9, "not a rotation", "a.qw..qz"),
    (_set(8, 5, "1e300"), 9, "norm inf, not a rotation", "a.qw..qz"),  # no overflow warning either
    (_set(6, 3, "a.qx"), 7, "column named twice", "a.qx"),
    (_set(6, 3, "a.zz"), 7, "missing column", "a.py"),
    (lambda ls: ls.__setitem__(7, ls[7] + ",1"), 8, "header names 23 columns", None),
    (lambda ls: ls.__setitem__(0, "# motionsphere text v2"), 1, "unsupported version", None),
    (lambda ls: ls.__setitem__(3, "# parents: a=;b=zz;c="), 4, "parent 'zz'", "parents"),
    (lambda ls: ls.__setitem__(3, "# parents: b=a;a=;c="), 4, "after their parents", "parents"),
    (lambda ls: ls.__setitem__(4, "# offsets: a=0 0;b=0 0 0;c=0 0 0"), 5, "3 finite numbers", "offsets"),
    (lambda ls: ls.__setitem__(2, "# space: world"), 3, "space must be", "space"),
    (lambda ls: ls.__setitem__(1, "# fps: -3"), 2, "fps must be", "fps"),
    (lambda ls: ls.__delitem__(slice(7, None)), 7, "no data rows", None),
    (lambda ls: ls.__delitem__(slice(6, None)), 6, "no header row", None),
]  # fmt: skip


@pytest.mark.filterwarnings("error::RuntimeWarning")
@pytest.mark.parametrize("edit, line, message, field", BAD)
def test_errors_name_the_line_and_column(edit, line, message, field):
    with pytest.raises(ms.FormatError, match=message) as e:
        parse_text(_case(edit), path="bad.csv")
    assert e.value.line == line, str(e.value)
    assert e.value.field == field
    assert str(e.value).startswith(f"bad.csv:{line}: ")


def test_writer_refuses_names_it_cannot_write_back_and_bad_options():
    sk = ms.Skeleton(("a,b",), [-1], [[0, 0, 0]])
    m = ms.Motion(sk, 30, np.zeros((1, 3)), np.tile([1.0, 0, 0, 0], (1, 1, 1)))
    with pytest.raises(ms.FormatError, match="cannot be a text column"):
        dumps_text(m)
    with pytest.raises(ms.MotionValueError, match="space"):
        dumps_text(boxing_hook(), space="world")
    with pytest.raises(ms.FormatError, match="binary"):
        parse_text(b"# motionsphere text v1\n\0")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_parse_gives_a_motion_or_a_format_error(data):
    text = dumps_text(two_roots(), space=data.draw(st.sampled_from(["local", "global"])))
    chars = list(text)
    for _ in range(data.draw(st.integers(1, 5))):
        k = data.draw(st.integers(0, len(chars) - 1))
        op = data.draw(st.sampled_from(["del", "ins", "rep"]))
        s = data.draw(st.sampled_from([",", "\n", "#", "=", ";", " ", "-", "e", "9", ".", "x", "\t", "\0"]))
        if op == "del":
            del chars[k]
        elif op == "ins":
            chars.insert(k, s)
        else:
            chars[k] = s
    try:
        m = parse_text("".join(chars), path="f.csv")
    except ms.FormatError as e:
        assert str(e).startswith("f.csv")
        return
    assert np.isfinite(m.global_positions).all()

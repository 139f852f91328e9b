"""The unit-motion library: import, tags, queries, duplicates, errors, provenance, export, CLI."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from conftest import require_shared_data
from hypothesis import given, settings
from hypothesis import strategies as st

import motionsphere as ms
from motionsphere.cli import main
from motionsphere.demo import boxing_hook
from motionsphere.errors import FormatError, MotionValueError
from motionsphere.library import (
    Library,
    LibraryError,
    UnknownMotion,
    content_hash,
    decode_motion,
    default_library_path,
    encode_motion,
    infer_tags,
    parse_tags,
)

OPENIA = "openia-unit-motions"


def _copy(src: Path, dst: Path) -> Path:
    """A copy of a library file through SQLite's backup API (consistent, WAL included)."""
    with sqlite3.connect(src) as a, sqlite3.connect(dst) as b:
        a.backup(b)
    return dst


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> Path:
    """A library holding the whole OpenIA folder (imported once per module; copy before changing)."""
    path = tmp_path_factory.mktemp("lib") / "openia.sqlite"
    with Library(path) as lib:
        lib.add(require_shared_data(OPENIA))
    return path


@pytest.fixture
def lib(imported, tmp_path) -> Library:
    with Library(_copy(imported, tmp_path / "lib.sqlite"), create=False) as library:
        yield library


# --- import ------------------------------------------------------------------------------------------


def test_import_whole_openia_folder_stores_every_file_exactly(tmp_path):
    folder = require_shared_data(OPENIA)
    files = sorted(folder.rglob("*.txt"))
    assert len(files) == 52
    seen = []
    with Library(tmp_path / "lib.sqlite") as lib:
        report = lib.add(folder, progress=lambda done, total, path: seen.append((done, total, path.name)))
        assert [p for _, p in report.added] == files
        assert report.ignored == [folder / "LICENSE.md"]
        assert seen[-1] == (52, 52, files[-1].name) and [d for d, _, _ in seen] == list(range(1, 53))
        assert len(lib) == 52 and lib.ids() == sorted(f.stem for f in files)
        for f in files:
            original, stored = ms.load(f), lib.get(f.stem)
            np.testing.assert_array_equal(stored.local_rotations, original.local_rotations)
            np.testing.assert_array_equal(stored.root_positions, original.root_positions)
            assert stored.skeleton.names == original.skeleton.names and stored.fps == original.fps
            assert stored.metadata["calibration"] == original.metadata["calibration"]
            assert stored.metadata["library_id"] == f.stem
            assert lib.entry(f.stem).source_path == str(f.resolve())
        assert lib.check() == []
    counts = {}
    with Library(tmp_path / "lib.sqlite", create=False) as again:  # reopened: it is all on disk
        for e in again.find():
            counts[e.tags["body_part"]] = counts.get(e.tags["body_part"], 0) + 1
    assert counts == {"chest": 4, "right_arm": 8, "left_arm": 8, "right_leg": 16, "left_leg": 16}


def test_tags_inferred_from_openia_names(lib):
    assert dict(lib.entry("RHS_UM05").tags) == {
        "action": "hook", "body_part": "right_arm", "format": "openia", "range": "short",
        "side": "right", "source": "openia", "unit": "UM05",
    }  # fmt: skip
    assert lib.entry("LUHL_UM08").tags["action"] == "upper_hook"
    assert lib.entry("LUHL_UM08").tags["range"] == "long"
    assert lib.entry("CH_UM01").tags["action"] == "flexion"
    assert lib.entry("RF_UM12").tags["body_part"] == "right_leg"
    assert infer_tags("walk.bvh", "bvh") == {"format": "bvh"}  # nothing made up for other names


def test_find_by_tags(lib):
    assert [e.id for e in lib.find(body_part="right_arm", action="hook")] == ["RHL_UM06", "RHS_UM05"]
    assert [e.id for e in lib.find({"action": "jab"}, side="left")] == ["LJL_UM02", "LJS_UM01"]
    assert len(lib.find(range="*")) == 16 and len(lib.find()) == 52
    assert lib.find(action="kick") == []
    with pytest.raises(MotionValueError, match="lower-case"):
        lib.find(**{"Body Part": "x"})


def test_duplicates_are_found_by_content_not_path(lib, tmp_path):
    src = require_shared_data(OPENIA, "right-arm", "RHS_UM05.txt")
    renamed = tmp_path / "my_hook.txt"
    renamed.write_bytes(src.read_bytes())
    report = lib.add(renamed)
    assert report.added == [] and report.skipped == [(renamed, "RHS_UM05")]
    with pytest.raises(LibraryError, match=r"my_hook\.txt is already in the library as 'RHS_UM05'"):
        lib.add(renamed, on_duplicate="error")
    again = lib.add(require_shared_data(OPENIA))
    assert (len(again.added), len(again.skipped)) == (0, 52) and len(lib) == 52


def test_id_of_finds_an_entry_by_its_content(lib):
    hook = lib.get("RHS_UM05")
    assert lib.id_of(hook) == "RHS_UM05"
    assert lib.id_of(ms.reverse(hook)) is None


def test_id_taken_by_another_motion(lib, tmp_path):
    other = tmp_path / "RHS_UM05.bvh"
    ms.save(boxing_hook(), other)
    with pytest.raises(LibraryError, match="id 'RHS_UM05' already names another motion"):
        lib.add(other)
    assert lib.add(other, prefix="demo_").ids == ["demo_RHS_UM05"]
    tags = lib.entry("demo_RHS_UM05").tags  # named like an OpenIA file, but not from OpenIA
    assert tags["format"] == "bvh" and tags["action"] == "hook" and "source" not in tags


def test_unreadable_file_is_named_and_a_single_transaction_stores_nothing(tmp_path):
    folder = tmp_path / "motions"
    folder.mkdir()
    ms.save(boxing_hook(), folder / "a_good.bvh")
    (folder / "b_broken.bvh").write_text("HIERARCHY\nROOT hips\n{\n")
    ms.save(boxing_hook()[:20], folder / "c_good.bvh")
    with Library(tmp_path / "lib.sqlite") as lib:
        with pytest.raises(FormatError, match=r"b_broken\.bvh"):
            lib.add(folder)
        assert len(lib) == 0  # the first file was rolled back with the rest
        report = lib.add(folder, on_error="skip")
        assert report.ids == ["a_good", "c_good"]
        assert [p.name for p, _ in report.failed] == ["b_broken.bvh"]
        assert "b_broken.bvh" in report.failed[0][1]
        with pytest.raises(FormatError, match="no such file"):
            lib.add(folder / "missing.bvh")


def test_files_that_are_not_libraries(tmp_path):
    text = tmp_path / "notes.sqlite"
    text.write_text("hello, not a database\n" * 100)
    with pytest.raises(LibraryError, match="not an SQLite database"):
        Library(text)
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as db:
        db.execute("CREATE TABLE t (x)")
    with pytest.raises(LibraryError, match="another application"):
        Library(other)
    with pytest.raises(LibraryError, match="no library at"):
        Library(tmp_path / "missing.sqlite", create=False)
    with pytest.raises(LibraryError, match="is a folder"):
        Library(tmp_path)
    newer = tmp_path / "newer.sqlite"
    Library(newer).close()
    with sqlite3.connect(newer) as db:
        db.execute("PRAGMA user_version = 99")
    with pytest.raises(LibraryError, match="newer motionsphere .*schema 99"):
        Library(newer)
    assert text.read_text().startswith("hello")  # never changed


def test_public_names():
    assert ms.Library is Library and "Library" in dir(ms)


def test_new_library_file_settings(tmp_path):
    path = tmp_path / "deep" / "folder" / "lib.sqlite"
    Library(path).close()
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert db.execute("PRAGMA application_id").fetchone()[0] == ms.library.APPLICATION_ID
        assert db.execute("PRAGMA user_version").fetchone()[0] == ms.library.SCHEMA_VERSION
    with Library(path, create=False) as lib:
        assert lib._conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1


def test_unknown_ids_suggest_close_ones(lib, tmp_path):
    for call in (lambda: lib.get("RHS_UM5"), lambda: lib.entry("RHS_UM5"), lambda: lib.remove("RHS_UM5"),
                 lambda: lib.tag("RHS_UM5", {"a": "b"}), lambda: lib.export("RHS_UM5", tmp_path / "x.bvh"),
                 lambda: lib.provenance("RHS_UM5")):  # fmt: skip
        with pytest.raises(UnknownMotion, match="no motion with id 'RHS_UM5'; did you mean RHS_UM05"):
            call()
    assert "RHS_UM05" in lib and "RHS_UM5" not in lib


def test_tags_set_change_remove(lib):
    e = lib.tag("RHS_UM05", {"speed": "fast", "range": "mid"}, remove=["unit"])
    assert e.tags["speed"] == "fast" and e.tags["range"] == "mid" and "unit" not in e.tags
    assert [x.id for x in lib.find(speed="fast")] == ["RHS_UM05"]
    with pytest.raises(MotionValueError, match="empty value"):
        lib.tag("RHS_UM05", {"speed": " "})
    assert parse_tags(["a=b=c"]) == {"a": "b=c"}
    with pytest.raises(MotionValueError, match="not KEY=VALUE"):
        parse_tags(["speed"])


# --- derived motions and provenance --------------------------------------------------------------------


def _derive_chain(lib: Library):
    """RHS_UM05 -> hook_h (to_humanoid) -> hook_edit (EditSession) ; hook_edit + jab_h -> combo (join)."""
    hook_h = ms.to_humanoid(lib.get("RHS_UM05"))
    lib.add_motion(hook_h, "hook_h", parents=["RHS_UM05"], steps=[{"op": "to_humanoid"}], tool="to_humanoid")
    jab_h = ms.to_humanoid(lib.get("RJS_UM01"))
    lib.add_motion(jab_h, "jab_h", parents=["RJS_UM01"], steps=[{"op": "to_humanoid"}], tool="to_humanoid")
    session = ms.EditSession(lib.get("hook_h"))
    session.apply("rotate_joint", joint="chest", dof="flexion", angle=0.15, frames=[40, 60])
    session.apply("rotate_joint", joint="r_upper_arm", dof="abduction", angle=-0.1)
    lib.add_motion(session.motion, "hook_edit", parents=["hook_h"], steps=session.history,
                   tool="EditSession", tags={"action": "hook", "speed": "medium"})  # fmt: skip
    combo = ms.join(lib.get("hook_edit"), lib.get("jab_h"), blend_frames=6)
    lib.add_motion(combo, "combo", parents=["hook_edit", "jab_h"],
                   steps=[{"op": "join", "params": {"blend_frames": 6}}], tool="ops")  # fmt: skip
    return session


def test_derive_a_motion_and_show_its_provenance_chain(lib):
    session = _derive_chain(lib)
    chain = lib.provenance("combo")
    assert [(r.id, r.depth) for r in chain.records] == [
        ("combo", 0),
        ("hook_edit", 1),
        ("jab_h", 1),
        ("RJS_UM01", 2),
        ("hook_h", 2),
        ("RHS_UM05", 3),
    ]
    assert chain.roots == ("RJS_UM01", "RHS_UM05")
    assert chain["combo"].parents == ("hook_edit", "jab_h")
    hashes = (lib.entry("hook_edit").content_hash, lib.entry("jab_h").content_hash)
    assert chain["combo"].parent_hashes == hashes
    assert chain["hook_edit"].steps == session.history and chain["hook_edit"].tool == "EditSession"
    assert chain["RHS_UM05"].parents == () and chain["RHS_UM05"].steps is None
    assert lib.entry("combo").kind == "derived" and lib.entry("combo").parents == ("hook_edit", "jab_h")
    assert lib.children("hook_edit") == ["combo"] and lib.children("RHS_UM05") == ["hook_h"]
    text = str(chain)
    assert text.splitlines()[0] == "combo  (derived by ops: 1 step)"
    assert "<- hook_edit  (derived by EditSession: 2 steps)" in text and "RHS_UM05.txt" in text
    # the stored steps are exact: replaying them on the stored parent gives the stored child
    replayed = ms.EditSession.replay(lib.get("hook_h"), chain["hook_edit"].steps)
    assert content_hash(replayed) == lib.entry("hook_edit").content_hash
    assert json.loads(json.dumps(chain.to_dict()))["chain"][0]["parents"][1]["id"] == "jab_h"
    assert lib.check() == []


def test_derivation_needs_known_parents_and_json_steps(lib):
    m = ms.to_humanoid(lib.get("RHS_UM05"))
    with pytest.raises(UnknownMotion, match="'nope'"):
        lib.add_motion(m, "x", parents=["nope"], steps=[])
    with pytest.raises(MotionValueError, match="JSON"):
        lib.add_motion(m, "x", parents=["RHS_UM05"], steps=[object()])
    with pytest.raises(MotionValueError, match="give the parents"):
        lib.add_motion(m, "x", steps=[{"op": "trim"}])
    assert "x" not in lib
    lib.add_motion(m, "x", parents=["RHS_UM05"], steps=[])
    assert lib.add_motion(m, "y", on_duplicate="skip") == "x"
    with pytest.raises(LibraryError, match="already in the library as 'x'"):
        lib.add_motion(m, "y")


def test_remove_refuses_a_parent_unless_forced(lib):
    _derive_chain(lib)
    with pytest.raises(LibraryError, match="'hook_h' is a parent of hook_edit"):
        lib.remove("hook_h")
    assert "hook_h" in lib
    parent_hash = lib.entry("hook_h").content_hash
    lib.remove("hook_h", force=True)
    assert "hook_h" not in lib and lib.entry("hook_edit").parents == (None,)
    chain = lib.provenance("combo")
    assert chain["hook_edit"].parents == (None,) and chain["hook_edit"].parent_hashes == (parent_hash,)
    assert f"(removed motion {parent_hash[:12]})" in str(chain)
    assert "RHS_UM05" not in [r.id for r in chain.records]  # the link went with the removed motion
    lib.remove("combo")  # a leaf goes without force, with its tags and provenance
    assert "combo" not in lib and lib.children("jab_h") == []
    n_tags = lib._conn.execute("SELECT count(*) FROM tags WHERE motion_id = 'combo'").fetchone()[0]
    n_prov = lib._conn.execute("SELECT count(*) FROM provenance WHERE motion_id = 'combo'").fetchone()[0]
    assert n_tags == n_prov == 0 and lib.check() == []


# --- export and the stored bytes --------------------------------------------------------------------


def _writable():
    from motionsphere.io import formats

    return sorted({f.extensions[0] for f in formats() if f.dumps is not None})


@pytest.mark.parametrize("ending", _writable())
def test_export_to_every_writable_format(lib, tmp_path, ending):
    out = lib.export("RHS_UM05", tmp_path / f"hook{ending}")
    back = ms.load(out)
    assert back.num_frames == 104
    with pytest.raises(ms.FileExists):
        lib.export("RHS_UM05", out)


def test_export_openia_reproduces_the_source_values(lib, tmp_path):
    src = require_shared_data(OPENIA, "right-arm", "RHS_UM05.txt")
    out = lib.export("RHS_UM05", tmp_path / "hook.txt", format="openia")
    np.testing.assert_allclose(ms.load(out).local_rotations, ms.load(src).local_rotations, atol=1e-6)


@st.composite
def motions(draw):
    j = draw(st.integers(1, 5))
    f = draw(st.integers(1, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    parents = [-1] + [int(rng.integers(0, i)) for i in range(1, j)]
    q = rng.normal(size=(f, j, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    sk = ms.Skeleton(tuple(f"joint {i} é" for i in range(j)), parents, rng.normal(size=(j, 3)),
                     [0], rng.normal(size=(1, 3)))  # fmt: skip
    jt = rng.normal(size=(f, j, 3)) if draw(st.booleans()) else None
    return ms.Motion(sk, draw(st.sampled_from([24.0, 60.0, 119.88])), rng.normal(size=(f, 3)), q, jt)


@settings(max_examples=40, deadline=None)
@given(motions())
def test_blob_round_trip_is_exact_and_the_hash_sees_every_value(m):
    back = decode_motion(encode_motion(m))
    for name in ("root_positions", "local_rotations", "joint_translations"):
        a, b = getattr(m, name), getattr(back, name)
        assert (a is None and b is None) or np.array_equal(a, b)
    assert back.skeleton.names == m.skeleton.names and back.fps == m.fps
    assert content_hash(back) == content_hash(m)
    moved = m.root_positions.copy()
    moved[-1, 2] = np.nextafter(moved[-1, 2], np.inf)
    assert content_hash(m.replace(root_positions=moved)) != content_hash(m)
    assert content_hash(m.with_metadata(note="metadata is not content")) == content_hash(m)


def test_damaged_blob_is_reported_with_its_id(lib):
    lib._conn.execute("UPDATE motions SET data = substr(data, 1, 100) WHERE id = 'RHS_UM05'")
    with pytest.raises(LibraryError, match="motion 'RHS_UM05': motion data cannot be decoded"):
        lib.get("RHS_UM05")
    problems = lib.check()
    assert len(problems) == 1 and problems[0].startswith("motion 'RHS_UM05': motion data cannot be decoded")


def test_default_location(monkeypatch, tmp_path):
    monkeypatch.delenv("MOTIONSPHERE_LIBRARY", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert default_library_path() == tmp_path / "xdg" / "motionsphere" / "library.sqlite"
    monkeypatch.setenv("XDG_DATA_HOME", "")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    home = tmp_path / "home"
    assert default_library_path() == home / ".local" / "share" / "motionsphere" / "library.sqlite"
    monkeypatch.setenv("MOTIONSPHERE_LIBRARY", str(tmp_path / "mine.sqlite"))
    with Library() as lib:
        assert lib.path == tmp_path / "mine.sqlite"
    assert (tmp_path / "mine.sqlite").exists()


# --- the CLI ---------------------------------------------------------------------------------------


def test_cli_library_commands(tmp_path, capsys, monkeypatch):
    path = tmp_path / "cli.sqlite"
    folder = require_shared_data(OPENIA)
    run = lambda *args: main(["library", *args, "--library", str(path)])  # noqa: E731

    assert run("list") == 2 and "no library at" in capsys.readouterr().err
    assert run("init") == 0 and "0 motions" in capsys.readouterr().out
    assert run("add", str(folder / "right-arm"), "--tag", "session=s1") == 0
    assert "added 8, skipped 0" in capsys.readouterr().out
    assert run("list", "action=hook") == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out[:-1]] == ["RHL_UM06", "RHS_UM05"] and out[-1] == "2 motions"
    assert "session=s1" in out[0]
    assert run("tag", "RHS_UM05", "speed=fast", "--remove", "unit") == 0
    assert "speed=fast" in capsys.readouterr().out
    assert run("list", "speed=fast", "--json") == 0
    assert [e["id"] for e in json.loads(capsys.readouterr().out)] == ["RHS_UM05"]

    with Library(path, create=False) as lib:
        h = ms.to_humanoid(lib.get("RHS_UM05"))
        s = ms.EditSession(h)
        s.apply("rotate_joint", joint="chest", dof="flexion", angle=0.1)
        lib.add_motion(h, "hook_h", parents=["RHS_UM05"], steps=[{"op": "to_humanoid"}], tool="to_humanoid")
        lib.add_motion(s.motion, "hook_bent", parents=["hook_h"], steps=s.history, tool="EditSession")
    assert run("show", "hook_bent") == 0
    out = capsys.readouterr().out
    assert "hook_bent  (derived by EditSession: 1 step)" in out and "    <- RHS_UM05  (imported from" in out
    assert '1. {"op":"rotate_joint"' in out
    assert run("show", "hook_bent", "--json") == 0
    shown = json.loads(capsys.readouterr().out)
    assert [r["id"] for r in shown["provenance"]] == ["hook_bent", "hook_h", "RHS_UM05"]

    assert run("export", "hook_bent", str(tmp_path / "bent.bvh")) == 0
    assert ms.load(tmp_path / "bent.bvh").num_frames == 104
    capsys.readouterr()
    assert run("remove", "hook_h") == 2
    assert "is a parent of hook_bent" in capsys.readouterr().err
    assert run("remove", "hook_h", "--force") == 0 and run("check") == 0
    assert "ok: 9 motions" in capsys.readouterr().out
    assert run("show", "nope") == 2
    err = capsys.readouterr().err
    assert err.startswith("motionsphere: error:") and "no motion with id 'nope'" in err
    assert len(err.splitlines()) == 1

    monkeypatch.setenv("MOTIONSPHERE_LIBRARY", str(path))  # the environment names the library too
    assert main(["library", "list", "side=right", "range=long"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "4 motions"

"""Variations at scale: sweep files, deterministic plans, executors, the index, resuming."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import require_shared_data

import motionsphere as ms
from motionsphere.cli import main
from motionsphere.errors import MotionValueError
from motionsphere.scenario.variations import (
    SweepError,
    generate_variations,
    load_sweep,
    parse_sweep,
    plan_variations,
)

DATA = Path(__file__).parent / "data" / "variations"
SCENARIO = DATA / "hook_200.yaml"
SWEEP = DATA / "hook_200.sweep.yaml"


def _root() -> Path:
    return require_shared_data("openia-unit-motions")


def _read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "motions").iterdir())}


# --- a tiny runner: the machinery on its own, fast (importable by spawned workers) --------------------


def tiny_runner(scenario, overrides, options):
    """A 3-frame two-joint motion whose root sits at ``x``; ``fail`` makes the variation fail."""
    if overrides.get("fail"):
        raise MotionValueError("this variation was asked to fail")
    sk = ms.Skeleton(("root", "tip"), [-1, 0], [[0, 0, 0], [0, 0, float(overrides.get("size", 1.0))]])
    root = np.zeros((3, 3))
    root[:, 0] = overrides["x"]
    q = np.tile([1.0, 0, 0, 0], (3, 2, 1))
    return ms.Motion(sk, 30.0, root, q), {"reach": {"x": overrides["x"]}, "ok": True}


TINY_SWEEP = {"seed": 5, "parameters": {"x": {"uniform": [0.0, 1.0]}, "size": {"values": [1.0, 2.0]}}}


# --- sweep files ---------------------------------------------------------------------------------------


def test_public_name():
    assert ms.generate_variations is generate_variations


def test_sweep_file_is_read_and_validated():
    sweep = load_sweep(SWEEP)
    assert sweep.seed == 2024 and sweep.mode == "random" and sweep.scenario == SCENARIO
    assert [p.kind for p in sweep.parameters] == ["uniform", "jitter", "normal", "values", "values", "one_of"]


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("parameters:\n  a.b: {gauss: [0, 1]}\n", 2, "parameters.a.b: unknown kind 'gauss'"),
        ("parameters:\n  a.b:\n    uniform: [1, 0]\n", 3, "low <= high"),
        ("parameters:\n  a: {normal: {mean: 0, std: -1}}\n", 2, "std must be >= 0"),
        ("mode: grid\nparameters:\n  a: {values: [1]}\n  b: {uniform: [0, 1]}\n", 4, "needs discrete"),
        ("seed: -3\nparameters:\n  a: {values: [1]}\n", 1, "seed must be a whole number"),
        ("parameter:\n  a: {values: [1]}\n", 1, "unknown key"),
        ("parameters:\n  a: {values: [1], uniform: [0, 1]}\n", 2, "exactly one of"),
        ("parameters:\n  arm: {one_of: {left: [1, 2]}}\n", 2, "must map dotted paths"),
    ],
)
def test_bad_sweeps_name_the_line_and_field(tmp_path, text, line, message):
    path = tmp_path / "bad.sweep.yaml"
    path.write_text(text)
    with pytest.raises(SweepError, match=message) as e:
        load_sweep(path)
    assert str(e.value).startswith(f"{path}:{line}:")


def test_plans_are_deterministic_and_do_not_depend_on_the_count():
    sweep = load_sweep(SWEEP)
    base = ms.load_scenario(SCENARIO).to_dict()
    a, b = plan_variations(sweep, 12, base), plan_variations(sweep, 5, base)
    assert [v.params for v in a[:5]] == [v.params for v in b]
    assert [v.params for v in plan_variations(sweep, 12, base)] == [v.params for v in a]
    other = plan_variations(sweep.with_seed(1), 12, base)
    assert [v.params for v in other] != [v.params for v in a]
    for v in a:
        p = v.params
        assert 0.80 <= p["props.target.center.0"] <= 0.88
        assert abs(p["props.target.center.2"] - 1.256) <= 0.04  # jitter about the scenario's value
        assert 1.60 <= p["humanoid.height"] <= 1.90 and p["steps.3.num_frames"] in (150, 200, 250)
        if p["arm"] == "left":
            assert v.overrides["steps.2.effector"] == "l_hand"
            assert v.overrides["props.target.center.1"] == -0.155
        else:
            assert "steps.2.effector" not in v.overrides
    assert {v.params["arm"] for v in a} == {"left", "right"}


def test_grid_plans_enumerate_the_product_in_order():
    sweep = parse_sweep({"mode": "grid", "parameters": {
        "a": {"values": ["x", "y"]}, "b": {"linspace": [0, 1, 3]}}})  # fmt: skip
    assert sweep.grid_size == 6
    plan = plan_variations(sweep)
    assert [(v.params["a"], v.params["b"]) for v in plan] == [
        ("x", 0.0), ("x", 0.5), ("x", 1.0), ("y", 0.0), ("y", 0.5), ("y", 1.0)]  # fmt: skip
    assert len(plan_variations(sweep, 4)) == 4
    with pytest.raises(MotionValueError, match="the grid has 6 variations; asked for 7"):
        plan_variations(sweep, 7)
    with pytest.raises(MotionValueError, match="needs the number of variations"):
        plan_variations(parse_sweep(TINY_SWEEP))


# --- the machinery, with the tiny runner ------------------------------------------------------------------


def test_writes_motions_and_an_index_then_resumes_only_what_is_missing(tmp_path):
    out = tmp_path / "out"
    args = dict(n=10, out_dir=out, runner=tiny_runner, executor="serial", format="csv")
    first = generate_variations(SCENARIO, TINY_SWEEP, **args)
    assert first.computed == list(range(10)) and first.resumed == [] and not first.failed
    files = _files(out)
    assert sorted(files) == [f"v{i:06d}.csv" for i in range(10)]
    rows = _read_csv(out / "index.csv")
    assert [r["name"] for r in rows] == [f"v{i:06d}" for i in range(10)]
    plan = plan_variations(parse_sweep(TINY_SWEEP), 10)
    for r, v in zip(rows, plan, strict=True):
        assert float(r["param.x"]) == v.params["x"] == float(r["summary.reach.x"])
        assert ms.load(out / r["file"]).root_positions[0, 0] == pytest.approx(v.params["x"])

    # a crash: two motion files lost, the journal's last line torn, the index gone
    journal = out / "journal.jsonl"
    torn = json.loads(journal.read_text().splitlines()[-1])["variation"]
    journal.write_bytes(journal.read_bytes()[:-25])  # the last variation's line is cut
    lost = [i for i in (3, 7, 8) if i != torn][:2]
    for i in lost:
        (out / "motions" / f"v{i:06d}.csv").unlink()
    (out / "index.csv").unlink()
    again = generate_variations(SCENARIO, TINY_SWEEP, **args)
    assert again.computed == sorted([*lost, torn]) and len(again.resumed) == 7
    assert _files(out) == files  # the same bytes as before
    assert len(_read_csv(out / "index.csv")) == 10
    lines = journal.read_text().splitlines()
    assert all(json.loads(line) for line in lines) and len(lines) == 12  # 9 whole + 3 new

    more = generate_variations(SCENARIO, TINY_SWEEP, **{**args, "n": 12})  # asking for more adds new ones
    assert more.computed == [10, 11] and len(_read_csv(out / "index.csv")) == 12
    with pytest.raises(MotionValueError, match="holds variations of another sweep"):
        generate_variations(SCENARIO, TINY_SWEEP, **{**args, "seed": 6})


def test_failed_variations_are_reported_indexed_and_retried(tmp_path):
    sweep = {"seed": 1, "parameters": {"x": {"values": [0.5]}, "fail": {"values": [True, False]}}}
    out = tmp_path / "out"
    report = generate_variations(SCENARIO, sweep, n=8, out_dir=out, runner=tiny_runner, executor="serial")
    failing = [v.index for v in plan_variations(parse_sweep(sweep), 8) if v.params["fail"]]
    assert failing and sorted(report.failed) == failing
    assert "asked to fail" in report.failed[failing[0]]
    rows = {int(r["variation"]): r for r in _read_csv(out / "index.csv")}
    assert rows[failing[0]]["status"] == "failed" and rows[failing[0]]["file"] == ""
    assert len(_files(out)) == 8 - len(failing)
    again = generate_variations(SCENARIO, sweep, n=8, out_dir=out, runner=tiny_runner, executor="serial")
    assert again.computed == failing  # a failure is not "finished": it is tried again


def test_process_pool_gives_the_same_files_as_serial(tmp_path):
    a = generate_variations(SCENARIO, TINY_SWEEP, n=12, out_dir=tmp_path / "a", runner=tiny_runner,
                            executor="serial")  # fmt: skip
    b = generate_variations(SCENARIO, TINY_SWEEP, n=12, out_dir=tmp_path / "b", runner=tiny_runner,
                            workers=2, batch_size=2)  # fmt: skip
    assert b.executor == "process" and b.computed == a.computed == list(range(12))
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_bad_inputs(tmp_path):
    with pytest.raises(MotionValueError, match="give a sweep"):
        generate_variations(SCENARIO, None, n=2, out_dir=tmp_path)
    with pytest.raises(MotionValueError, match="workers must be"):
        generate_variations(SCENARIO, TINY_SWEEP, n=2, out_dir=tmp_path, workers=0)
    with pytest.raises(ms.FormatError, match="no format to write"):
        generate_variations(SCENARIO, TINY_SWEEP, n=2, out_dir=tmp_path, format="xyz")
    with pytest.raises(MotionValueError, match="needs a scheduler"):
        generate_variations(SCENARIO, TINY_SWEEP, n=2, out_dir=tmp_path, executor="dask")


# --- real scenarios ----------------------------------------------------------------------------------


def test_real_scenario_variations_reach_their_targets_and_resume(tmp_path):
    out = tmp_path / "real"
    report = generate_variations(SWEEP, n=6, out_dir=out, data_root=_root(), executor="serial")
    assert report.computed == list(range(6)) and not report.failed
    rows = _read_csv(out / "index.csv")
    plan = plan_variations(load_sweep(SWEEP), 6, ms.load_scenario(SCENARIO).to_dict())
    for r, v in zip(rows, plan, strict=True):
        motion = ms.load(out / r["file"])
        assert motion.num_frames == v.params["steps.3.num_frames"] == int(r["summary.motion.frames"])
        assert r["param.arm"] == v.params["arm"]
        assert float(r["param.humanoid.height"]) == v.params["humanoid.height"]
        assert float(r["summary.targets.target.distance_m"]) <= 0.01  # the hand touches the moved target
        assert r["summary.limits.inside"] == "True"
        assert r["summary.validation.ok"] in ("True", "False")
    before = _files(out)
    for name in ("v000001.bvh", "v000004.bvh"):
        (out / "motions" / name).unlink()
    again = generate_variations(SWEEP, n=6, out_dir=out, data_root=_root(), executor="serial")
    assert again.computed == [1, 4] and again.resumed == [0, 2, 3, 5]
    assert _files(out) == before

    import pyarrow.parquet as pq

    table = pq.read_table(out / "index.parquet").to_pylist()
    assert [t["name"] for t in table] == [r["name"] for r in rows]
    assert table[0]["param.props.target.center.0"] == plan[0].params["props.target.center.0"]


def test_dask_local_cluster_gives_the_same_motions_as_a_local_pool(tmp_path):
    from distributed import LocalCluster

    lib_path = tmp_path / "lib.sqlite"
    with ms.Library(lib_path) as lib:
        lib.add(_root() / "right-arm" / "RHS_UM05.txt")
        lib.add(_root() / "left-arm" / "LHS_UM05.txt")
    sweep = load_sweep(SWEEP).to_dict()  # the same sweep, the unit motions from the library
    params = sweep["parameters"]
    params["motions.hook"] = {"values": ["library:RHS_UM05"]}
    left = params["arm"]["one_of"]["left"]
    del left["motions.hook.path"]
    left["motions.hook"] = "library:LHS_UM05"
    common = dict(n=6, library=lib_path, batch_size=2)
    pool = generate_variations(SCENARIO, sweep, out_dir=tmp_path / "pool", workers=2, **common)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        dask = generate_variations(SCENARIO, sweep, out_dir=tmp_path / "dask", scheduler=cluster, **common)
    assert pool.executor == "process" and dask.executor == "dask"
    assert not pool.failed and not dask.failed and dask.computed == pool.computed == list(range(6))
    assert _files(tmp_path / "pool") == _files(tmp_path / "dask")
    rows = _read_csv(tmp_path / "dask" / "index.csv")
    assert {r["param.arm"] for r in rows} == {"left", "right"}
    assert all(float(r["summary.targets.target.distance_m"]) <= 0.01 for r in rows)


def test_cli_variations(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["variations", str(SCENARIO), "--sweep", str(SWEEP), "-n", "3", "-o", str(out),
                 "--data-root", str(_root()), "--serial", "--json"])  # fmt: skip
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["computed"] == 3 and report["total"] == 3 and report["executor"] == "serial"
    assert len(_read_csv(out / "index.csv")) == 3 and len(_files(out)) == 3
    assert main(["variations", str(SWEEP), "-n", "3", "-o", str(out), "--data-root", str(_root()),
                 "--serial"]) == 0  # fmt: skip
    text = capsys.readouterr().out  # the sweep file alone names its scenario; all three are done
    assert "0 computed" in text and "3 already finished" in text
    bad = tmp_path / "bad.sweep.yaml"
    bad.write_text("parameters:\n  a: {uniform: [1]}\n")
    assert main(["variations", str(SCENARIO), "--sweep", str(bad), "-n", "2", "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2: parameters.a: uniform: give [low, high]" in err

"""Running a sweep: executors (this process, a local process pool, Dask), the journal, the index.

Workers only compute: each takes a batch of variations, runs the scenario with each one's
overrides and returns the encoded motion file and the summary. The driver alone writes files
(so a Dask cluster needs no shared file system): the motion file atomically first, then one
fsynced line in ``journal.jsonl``. A variation is finished when its journal line is whole and its
motion file is there; that is what a resumed run skips.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import os
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..._cache import Memo
from ...errors import MotionError, MotionValueError
from ...io.registry import atomic_write
from .sweep import Sweep, Variation, VariationPlan, is_sweep, load_sweep, parse_sweep, variation_plan

__all__ = ["VariationsReport", "generate_variations", "run_variation"]

#: ``runner(scenario, overrides, options) -> (motion, summary)``; :func:`run_variation` by default.
#: ``scenario`` is what :func:`generate_variations` was given, made picklable (a path or plain data).
Runner = Callable[[Any, Mapping[str, Any], Mapping[str, Any]], tuple[Any, Mapping[str, Any]]]
#: ``progress(done, total)``: variations finished so far (resumed ones included) of all asked for.
Progress = Callable[[int, int], None]

JOURNAL = "journal.jsonl"
MANIFEST = "sweep.json"
MOTIONS = "motions"


# --- the worker side ---------------------------------------------------------------------------------


class _SharedLibrary:
    """A picklable stand-in for a :class:`~motionsphere.Library`: opens the file lazily, one
    connection per thread, and keeps the motions it handed out (they are immutable values)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._local = threading.local()
        self._motions: Memo[Any] = Memo(32)

    def __getstate__(self) -> dict[str, Any]:
        return {"path": self.path}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["path"])

    def get(self, id: str) -> Any:
        return self._motions.get(id, lambda: self._library().get(id))

    def _library(self) -> Any:
        """This thread's connection to the library."""
        lib = getattr(self._local, "lib", None)
        if lib is None:
            from ...library import Library

            lib = self._local.lib = Library(self.path, create=False)
        return lib


@dataclass(frozen=True)
class _Job:
    """What every batch needs (small and picklable)."""

    scenario: Any  # a scenario file path (str) or (plain data, source path)
    ending: str
    runner: Runner | None
    options: Mapping[str, Any]


#: Per process: the scenarios workers vary (parsed once) and the libraries they read.
_BASES: Memo[Any] = Memo(8)
_LIBRARIES: Memo[_SharedLibrary] = Memo(8)


def _base_scenario(ref: Any) -> Any:
    """The scenario a worker varies, parsed once per process."""
    from .. import load_scenario, parse_scenario

    key = ref if isinstance(ref, str) else json.dumps(ref, sort_keys=True, default=str)
    if isinstance(ref, str):
        return _BASES.get(key, lambda: load_scenario(ref))
    data, source = ref
    return _BASES.get(key, lambda: parse_scenario(data, source=source))


def _shared_library(path: str | None) -> _SharedLibrary | None:
    if path is None:
        return None
    return _LIBRARIES.get(path, lambda: _SharedLibrary(path))


def run_variation(scenario: Any, overrides: Mapping[str, Any], options: Mapping[str, Any]) -> tuple[Any, Any]:
    """The default runner: the scenario with ``overrides`` applied, run by ``run_scenario``.

    Returns the motion and ``ScenarioResult.to_dict()`` (target distances, bar crossings, limit
    violations, validation).
    """
    from .. import run_scenario

    base = _base_scenario(scenario)
    varied = base.with_overrides(dict(overrides)) if overrides else base
    library = _shared_library(options.get("library"))
    result = run_scenario(varied, data_root=options.get("data_root"), library=library)
    return result.motion, result.to_dict()


def _run_batch(job: _Job, batch: list[tuple[int, dict[str, Any]]]) -> list[dict[str, Any]]:
    """Run some variations; one result per variation (failures included, as data)."""
    from ...io import format_for

    dumps = format_for(Path("variation" + job.ending), writing=True).dumps
    runner = job.runner or run_variation
    out = []
    for index, overrides in batch:
        t0 = time.perf_counter()
        try:
            motion, summary = runner(job.scenario, overrides, job.options)
            data = dumps(motion)
            raw = data.encode("utf-8") if isinstance(data, str) else data
            out.append({"variation": index, "data": raw, "summary": _jsonable(summary), "error": None,
                        "frames": int(motion.num_frames), "seconds": time.perf_counter() - t0})  # fmt: skip
        except MotionError as e:  # this variation cannot be made (a bad override, an impossible reach)
            out.append({"variation": index, "data": None, "summary": {}, "error": str(e),
                        "frames": None, "seconds": time.perf_counter() - t0})  # fmt: skip
    return out


#: How often a pool worker checks that its driver is still there [s].
DRIVER_CHECK_SECONDS = 0.5


def _watch_driver(driver: int) -> None:
    """In a pool worker: a daemon thread that ends this process once the driver ``driver`` (its
    parent) has died, so a killed ``variations`` run leaves no workers computing."""

    def watch() -> None:
        while os.getppid() == driver:
            time.sleep(DRIVER_CHECK_SECONDS)
        os._exit(3)

    threading.Thread(target=watch, name="motionsphere-driver-watch", daemon=True).start()


def _jsonable(value: Any) -> Any:
    from ...library.codec import _jsonable as plain

    return plain(value if isinstance(value, Mapping) else {"value": value})


# --- executors -----------------------------------------------------------------------------------------


class _SerialExecutor:
    """Runs each batch when submitted, in this process (the baseline, and for debugging)."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args))
        except BaseException as e:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(e)
        return future

    def shutdown(self) -> None:
        pass


def _first_done(futures: set) -> set:
    """Wait until at least one of ``futures`` (concurrent.futures) has finished; the finished ones."""
    from concurrent.futures import FIRST_COMPLETED, wait

    return wait(futures, return_when=FIRST_COMPLETED).done


@contextmanager
def _executor(kind: Any, workers: int, scheduler: Any) -> Iterator[tuple[Any, Callable[[set], set], int]]:
    """``(executor with .submit, first_done, slots)`` for ``serial``, ``process`` or ``dask``, or a
    ``concurrent.futures.Executor`` the caller made (kept running: it may serve several sweeps).

    ``slots`` is how many workers compute at once (the driver keeps a few batches per slot in
    flight, so memory stays bounded however many variations are asked for).
    """
    if isinstance(kind, Executor):
        yield kind, _first_done, getattr(kind, "_max_workers", workers)
    elif kind == "serial":
        yield _SerialExecutor(), _first_done, 1
    elif kind == "process":
        import multiprocessing

        # spawn: workers inherit no threads, locks or open database handles of the driver; each
        # watches the driver and exits when it is gone (killed), instead of finishing its batch
        pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_watch_driver,
            initargs=(os.getpid(),),
        )
        try:
            yield pool, _first_done, workers
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    elif kind == "dask":
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise MotionValueError(
                "--scheduler needs dask.distributed: pip install 'motionsphere[distributed]'"
            ) from None

        def waiter(client: Any) -> Callable[[set], set]:
            def first_done(futures: set) -> set:  # on this client's loop, not a default client
                first = next(as_completed(list(futures), loop=client.loop))
                return {first} | {f for f in futures if f.done()}

            return first_done

        if isinstance(scheduler, Client):
            yield _DaskSubmitter(scheduler), waiter(scheduler), max(1, sum(scheduler.nthreads().values()))
        else:
            address = getattr(scheduler, "scheduler_address", scheduler)  # a LocalCluster, or an address
            try:
                client = Client(address, timeout="20s", set_as_default=False)
            except OSError as e:
                raise MotionValueError(f"cannot reach the Dask scheduler at {address}: {e}") from None
            try:
                yield _DaskSubmitter(client), waiter(client), max(1, sum(client.nthreads().values()))
            finally:
                client.close()
    else:
        raise MotionValueError(f"executor must be serial, process or dask, got {kind!r}")


class _DaskSubmitter:
    def __init__(self, client: Any) -> None:
        self.client = client

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)


# --- the journal and the index ---------------------------------------------------------------------------


def _read_journal(path: Path) -> dict[int, dict[str, Any]]:
    """Finished records by variation (the last record of each wins); a torn last line is cut off."""
    if not path.exists():
        return {}
    raw = path.read_bytes()
    end = raw.rfind(b"\n") + 1
    if end < len(raw):  # a line the crash interrupted: drop it so appends start on a new line
        with open(path, "r+b") as f:
            f.truncate(end)
    records: dict[int, dict[str, Any]] = {}
    for line in raw[:end].splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict) and isinstance(rec.get("variation"), int):
            records[rec["variation"]] = rec
    return records


def _finished(rec: dict[str, Any], out: Path) -> bool:
    """A variation whose motion file is there, byte for byte as the journal recorded it (its size
    and sha256; failed ones are retried: the cause may have been fixed, such as a missing data
    root)."""
    f = out / str(rec.get("file", ""))
    if rec.get("status") != "ok" or not f.is_file() or f.stat().st_size != rec.get("bytes"):
        return False
    digest = hashlib.sha256()
    with open(f, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest() == rec.get("sha256")


def _flatten(prefix: str, value: Any, row: dict[str, Any]) -> None:
    if isinstance(value, Mapping):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, row)
    else:
        row[prefix] = value


def _rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for rec in records:
        row = {k: rec.get(k) for k in ("variation", "name", "status", "file", "frames", "bytes", "sha256",
                                       "seconds", "error")}  # fmt: skip
        for name, value in rec.get("params", {}).items():
            row[f"param.{name}"] = value
        _flatten("summary", rec.get("summary") or {}, row)
        rows.append(row)
    return rows


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    cols: dict[str, None] = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    return list(cols)


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, list | dict):
        return json.dumps(value, separators=(",", ":"))
    return value


def _write_index(out: Path, records: list[dict[str, Any]]) -> list[Path]:
    """``index.csv`` always, ``index.parquet`` when pyarrow is importable; both written atomically."""
    rows = _rows(records)
    cols = _columns(rows)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({c: _csv_cell(r.get(c)) for c in cols})
    written = [atomic_write(out / "index.csv", buf.getvalue(), overwrite=True)]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    arrays = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds <= {int, float} and float in kinds:
            values = [None if v is None else float(v) for v in values]
        elif len(kinds) > 1 and not kinds <= {int, bool}:
            values = [None if v is None else _csv_cell(v) if isinstance(v, list | dict) else str(v)
                      for v in values]  # fmt: skip
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[c] = pa.array([None if v is None else json.dumps(v) for v in values])
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(arrays), sink)
    written.append(atomic_write(out / "index.parquet", sink.getvalue().to_pybytes(), overwrite=True))
    return written


# --- the driver -----------------------------------------------------------------------------------------


@dataclass
class VariationsReport:
    """What :func:`generate_variations` did."""

    out_dir: Path
    total: int
    computed: list[int] = field(default_factory=list)
    resumed: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)
    index_files: list[Path] = field(default_factory=list)
    seconds: float = 0.0
    executor: str = "process"

    @property
    def rate(self) -> float:
        """Variations computed per second in this run (resumed ones do not count) [1/s]."""
        return len(self.computed) / self.seconds if self.seconds > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "out_dir": str(self.out_dir),
            "total": self.total,
            "computed": len(self.computed),
            "resumed": len(self.resumed),
            "failed": {str(k): v for k, v in self.failed.items()},
            "index": [str(p) for p in self.index_files],
            "seconds": self.seconds,
            "variations_per_second": self.rate,
            "executor": self.executor,
        }

    def __str__(self) -> str:
        lines = [
            f"{self.total} variations in {self.out_dir}: {len(self.computed)} computed "
            f"({self.rate:.1f}/s, {self.executor}), {len(self.resumed)} already finished, "
            f"{len(self.failed)} failed"
        ]
        lines += [f"  {Variation(i, {}, {}).name}: {msg}" for i, msg in sorted(self.failed.items())[:10]]
        lines += [f"index: {p}" for p in self.index_files]
        return "\n".join(lines)


def _ending(format: str) -> str:
    from ...io import formats

    for f in formats():
        if f.name == format.lower() and f.dumps is not None:
            return f.extensions[0]
    ending = format.lower() if format.startswith(".") else "." + format.lower()
    from ...io import format_for

    format_for(Path("variation" + ending), writing=True)  # raises, listing the endings, if unknown
    return ending


def _resolve_inputs(scenario: Any, sweep: Any) -> tuple[Any, Any, Sweep]:
    """(scenario object, picklable reference, Sweep) from paths, objects or a sweep file alone."""
    from .. import Scenario, load_scenario
    from ..yamlio import read_yaml

    if sweep is None and isinstance(scenario, str | Path):
        data = read_yaml(scenario)
        if is_sweep(data):  # given the sweep file itself
            sweep = parse_sweep(data, source=scenario)
            if sweep.scenario is None:
                raise MotionValueError(f"{scenario}: a sweep file given alone must name its scenario")
            scenario = sweep.scenario
    if sweep is None:
        raise MotionValueError("give a sweep (a sweep file, --sweep FILE) saying which parameters to vary")
    if isinstance(sweep, str | Path):
        sweep = load_sweep(sweep)
    elif isinstance(sweep, Mapping):
        sweep = parse_sweep(dict(sweep))
    if not isinstance(sweep, Sweep):
        raise MotionValueError(f"sweep must be a path, a mapping or a Sweep, got {type(sweep).__name__}")
    if isinstance(scenario, str | Path):
        scenario = load_scenario(Path(scenario).resolve())
    if not isinstance(scenario, Scenario):
        raise MotionValueError(f"scenario must be a path or a Scenario, got {type(scenario).__name__}")
    # workers get the validated data, not the file: a cluster's workers need not see the scenario
    ref = (scenario.to_dict(), None if scenario.source is None else str(scenario.source))
    return scenario, ref, sweep


def generate_variations(
    scenario: Any,
    sweep: Any = None,
    n: int | None = None,
    out_dir: str | Path = "variations",
    *,
    format: str = "bvh",
    executor: str | Executor | None = None,
    scheduler: Any = None,
    workers: int = 2,
    seed: int | None = None,
    data_root: str | Path | None = None,
    library: Any = None,
    batch_size: int | None = None,
    progress: Progress | None = None,
    runner: Runner | None = None,
) -> VariationsReport:
    """Run a scenario once per variation of a sweep and write the motions plus an index.

    Parameters
    ----------
    scenario : path or Scenario
        The scenario to vary, or a sweep file that names its scenario (then ``sweep`` is None).
    sweep : path, mapping or Sweep
        Which parameters vary and how (``docs/variations.md``).
    n : int, optional
        Number of variations (required for a random sweep; a grid defaults to all of it).
    out_dir : path
        Folder for ``motions/``, ``journal.jsonl``, ``index.csv``/``.parquet`` and ``sweep.json``.
        Running again into the same folder resumes: finished variations are skipped. A folder
        holding another sweep or scenario is refused.
    format : str
        Format name or file ending of the motion files (``bvh``, ``openia``, ``csv``, ``glb``...).
    executor : {"process", "serial", "dask"} or concurrent.futures.Executor, optional
        Default ``"dask"`` when ``scheduler`` is given, else ``"process"``; a running executor
        (a ``ProcessPoolExecutor`` kept for several sweeps) is used and left running.
    scheduler : str, LocalCluster or Client, optional
        A Dask scheduler address (``tcp://host:8786``), a cluster or a client.
    workers : int
        Processes of the local pool.
    seed : int, optional
        Replaces the sweep's seed.
    data_root : path, optional
        Where the scenario's relative motion paths are looked up too.
    library : path or Library, optional
        The unit-motion library that ``library:<id>`` references come from.
    batch_size : int, optional
        Variations per task (default: enough tasks for every worker to get about four).
    progress : callable, optional
        ``progress(done, total)`` after each finished variation.
    runner : callable, optional
        Replaces :func:`run_variation` (must be importable by the workers).
    """
    t_start = time.perf_counter()
    kind = executor or ("dask" if scheduler is not None else "process")
    if kind == "dask" and scheduler is None:
        raise MotionValueError("the dask executor needs a scheduler address (--scheduler)")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise MotionValueError(f"workers must be a whole number >= 1, got {workers!r}")
    base, ref, sweep = _resolve_inputs(scenario, sweep)
    sweep = sweep.with_seed(seed)
    plan = variation_plan(sweep, n, base.to_dict())  # made one at a time as the run goes
    ending = _ending(format)
    lib_path = None
    if library is not None:
        lib_path = str(Path(getattr(library, "path", library)).resolve())
    root = None if data_root is None else str(Path(data_root).resolve())
    options = {"data_root": root, "library": lib_path}

    out = Path(out_dir)
    _open_folder(out, {"sweep": sweep.to_dict(), "scenario": _fingerprint(base.to_dict()), "ending": ending})
    journal = out / JOURNAL
    records = _read_journal(journal)
    report = VariationsReport(out, len(plan), executor=kind if isinstance(kind, str) else type(kind).__name__)
    tally = _Tally(progress, len(plan))
    remaining = _unfinished(plan, records, out, report, tally)
    first = next(remaining, None)
    if first is not None:
        job = _Job(ref, ending, runner, options)
        with _executor(kind, workers, scheduler) as (pool, first_done, slots), open(journal, "ab") as jf:
            size = batch_size or max(1, min(32, (len(plan) - len(report.resumed)) // (4 * slots)))
            chunks = itertools.chain([first], remaining)
            in_flight: dict[Any, dict[int, Variation]] = {}  # future -> its variations by index
            while True:
                while len(in_flight) < 2 * slots and (chunk := list(itertools.islice(chunks, size))):
                    batch = [(v.index, dict(v.overrides)) for v in chunk]
                    in_flight[pool.submit(_run_batch, job, batch)] = {v.index: v for v in chunk}
                if not in_flight:
                    break
                for future in first_done(set(in_flight)):
                    by_index = in_flight.pop(future)
                    for res in future.result():
                        v = by_index[res["variation"]]
                        records[v.index] = _store(out, jf, v, res, ending)
                        report.computed.append(v.index)
                        if res["error"] is not None:
                            report.failed[v.index] = res["error"]
                        tally.add()
    report.index_files = _write_index(out, [records[v.index] for v in plan])
    report.computed.sort()
    report.seconds = time.perf_counter() - t_start
    return report


def _open_folder(out: Path, manifest: dict[str, Any]) -> None:
    """Make ``out/motions``; write the run's manifest (sweep, scenario fingerprint, file ending) to
    ``out/sweep.json``, or refuse a folder whose manifest is another run's."""
    (out / MOTIONS).mkdir(parents=True, exist_ok=True)
    previous = out / MANIFEST
    if previous.exists():
        try:
            old = json.loads(previous.read_text("utf-8"))
        except (OSError, json.JSONDecodeError):
            old = None
        if old != manifest:
            raise MotionValueError(
                f"{out} holds variations of another sweep, scenario or format ({previous}); "
                "write to another folder (or delete it)"
            )
    else:
        atomic_write(previous, json.dumps(manifest, indent=1, sort_keys=True) + "\n")


class _Tally:
    """The variations finished so far, said to ``progress(done, total)`` at the start and after each."""

    def __init__(self, progress: Progress | None, total: int) -> None:
        self.progress, self.total, self.done = progress, total, 0
        if progress is not None:
            progress(0, total)

    def add(self) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total)


def _unfinished(
    plan: VariationPlan,
    records: dict[int, dict[str, Any]],
    out: Path,
    report: VariationsReport,
    tally: _Tally,
) -> Iterator[Variation]:
    """The plan without the variations a previous run finished (same parameters, file there), lazily;
    those are counted as resumed as the plan is walked."""
    for v in plan:
        rec = records.get(v.index)
        if rec is not None and rec.get("params") == _jsonable(dict(v.params)) and _finished(rec, out):
            report.resumed.append(v.index)
            tally.add()
        else:
            yield v


def _fingerprint(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode("utf-8")).hexdigest()


def _store(out: Path, journal: Any, v: Variation, res: dict[str, Any], ending: str) -> dict[str, Any]:
    """Write one variation's file (atomically), then its journal line (fsynced); returns the record."""
    rec: dict[str, Any] = {"variation": v.index, "name": v.name, "params": _jsonable(dict(v.params)),
                           "overrides": _jsonable(dict(v.overrides)), "frames": res["frames"],
                           "seconds": res["seconds"], "summary": res["summary"]}  # fmt: skip
    if res["error"] is None:
        rel = f"{MOTIONS}/{v.name}{ending}"
        atomic_write(out / rel, res["data"], overwrite=True)
        digest = hashlib.sha256(res["data"]).hexdigest()
        rec.update(status="ok", file=rel, bytes=len(res["data"]), sha256=digest)
    else:
        rec.update(status="failed", error=res["error"], file=None, bytes=None, sha256=None)
    journal.write(json.dumps(rec, separators=(",", ":"), allow_nan=False).encode("utf-8") + b"\n")
    journal.flush()
    os.fsync(journal.fileno())
    return rec

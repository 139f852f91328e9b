"""Wall-clock timing the benchmarks share: the best, or the median and the best, of repeated calls.

The benchmarks run as scripts (``.venv/bin/python benchmarks/bench_x.py``), so this folder is first
on ``sys.path`` and they import it as ``timing``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def best_of(fn: Callable[[], object], repeat: int, *, warmups: int = 1) -> float:
    """Best wall time [s] of ``repeat`` calls of ``fn``, after ``warmups`` calls that are not timed."""
    for _ in range(warmups):
        fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def median_and_best_ms(fn: Callable[[], object], repeats: int, *, warmups: int = 1) -> tuple[float, float]:
    """Median and best wall time [ms] of ``repeats`` calls of ``fn``, after ``warmups`` untimed calls."""
    for _ in range(warmups):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), min(times)

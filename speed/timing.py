"""Timing helpers of the speed scripts: medians of repeated runs, and runs timed in turns."""
from __future__ import annotations

import statistics
import time


def median_time(fn, repeats: int) -> float:
    """Median seconds of ``repeats`` calls of fn, after one warm-up call (which compiles)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def per_call(fn, calls: int):
    """A runner for :func:`interleaved`: one batch of ``calls`` calls of fn → seconds per call."""
    def run():
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        return (time.perf_counter() - t0) / calls
    return run


def interleaved(runners: dict, repeats: int) -> dict:
    """The median of what each runner returns (a rate or a time), timed in turns (one run of each per
    round, after a warm-up round) so that a slow minute of a shared machine hits every row alike."""
    for run in runners.values():
        run()
    results = {k: [] for k in runners}
    for _ in range(repeats):
        for k, run in runners.items():
            results[k].append(run())
    return {k: statistics.median(v) for k, v in results.items()}

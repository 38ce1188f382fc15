"""Helpers of the speed scripts: medians of repeated runs, runs timed in turns, and the marked sections of
docs/performance.md that a script rewrites on its own."""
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


def marks(name: str) -> tuple[str, str]:
    """The comments around a page's section ``name``."""
    return f"<!-- {name} -->", f"<!-- /{name} -->"


def check_section(out, name: str) -> None:
    """SystemExit unless the page ``out`` has section ``name`` (checked before a run that would fill it)."""
    from pathlib import Path

    page = Path(out).read_text()
    if not all(m in page for m in marks(name)):
        raise SystemExit(f"{out} has no {name} section (run speed/bench_env.py --out first)")


def replace_section(out, name: str, text: str) -> None:
    """Section ``name`` of the page ``out`` (marks included) becomes ``text``, which carries the marks; the
    rest of the page stays byte for byte (written atomically)."""
    from pathlib import Path

    from bearing_env.io import write_text

    check_section(out, name)
    begin, end = marks(name)
    head, rest = Path(out).read_text().split(begin, 1)
    write_text(out, head + text + rest.split(end, 1)[1])

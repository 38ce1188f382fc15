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


def paired_args(doc: str, default: int, argv=None):
    """The command line of a paired A/B script: ``--repeats`` (paired runs per case, at least 2)."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=default, help=f"paired runs per case (default {default})")
    args = ap.parse_args(argv)
    if args.repeats < 2:
        ap.error(f"--repeats must be at least 2 (quartiles of the paired ratios), got {args.repeats}")
    return args


def paired_ratio(first, second, repeats: int) -> str:
    """``median | q1–q3`` of the seconds of first() over those of second() (each returns (seconds, result),
    as the A/B scripts' ``timed_rollout``) over ``repeats`` pairs, run in alternating order so that a slow
    minute of a shared machine hits both alike."""
    ratios = []
    for k in range(repeats):
        if k % 2 == 0:
            a = first()[0]
            b = second()[0]
        else:
            b = second()[0]
            a = first()[0]
        ratios.append(a / b)
    q = statistics.quantiles(ratios, n=4)
    return f"{statistics.median(ratios):.3f} | {q[0]:.3f}–{q[2]:.3f}"

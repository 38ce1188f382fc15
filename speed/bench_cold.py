"""`make leaderboard` cold against warm, install excluded, into docs/performance.md.

A fresh clone has an empty numba cache. make's install step ends with `bearing warmup`; this times
that warmup, then the default leaderboard on the cache it left (what a new user's first `make
leaderboard` does after installing), then the same leaderboard again (warm), and for comparison the
leaderboard on an empty cache without the warmup. One run each (each takes minutes); the ratio is
of the same run. Replaces the section between the bench_cold markers of --out.

    python speed/bench_cold.py --out docs/performance.md
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from timing import check_section, replace_section

from bearing_env.io import machine


def timed(args, env) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "benchmark.cli", *args],
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="default", help="the leaderboard suite (make leaderboard: default)")
    ap.add_argument("--out", default=None, help="the performance page whose bench_cold section to replace")
    args = ap.parse_args(argv)
    if args.out:
        check_section(args.out, "bench_cold")
    board = ["leaderboard", "--suite", args.suite, "--no-progress", "--out"]
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=f"{tmp}/cache")
        warmup = timed(["warmup"], env)
        first = timed([*board, f"{tmp}/a"], env)
        warm = timed([*board, f"{tmp}/b"], env)
        env = dict(os.environ, NUMBA_CACHE_DIR=f"{tmp}/empty")
        bare = timed([*board, f"{tmp}/c"], env)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    text = (
        f"<!-- bench_cold -->\n`make leaderboard` (`bearing leaderboard --suite {args.suite}`), install excluded, "
        f"one run each (`python speed/bench_cold.py --out docs/performance.md`, {os.cpu_count()} cores of "
        f"{machine()['cpu']}, {time.strftime('%Y-%m-%d')}, commit {commit or 'unknown'}):\n\n"
        "| run | wall time |\n|---|---:|\n"
        f"| `bearing warmup` on an empty cache (the last install step) | {warmup:.0f} s |\n"
        f"| first leaderboard after the install (fresh clone) | {first:.0f} s |\n"
        f"| the same leaderboard again (warm) | {warm:.0f} s |\n"
        f"| leaderboard on an empty cache without the warmup | {bare:.0f} s |\n\n"
        f"Cold / warm: **{first / warm:.2f}×** (target ≤ 1.5×); without the warmup {bare / warm:.2f}×.\n"
        "<!-- /bench_cold -->"
    )
    print(text)
    if args.out:
        replace_section(args.out, "bench_cold", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

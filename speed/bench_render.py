"""Frame rate of ``render()`` (rgb_array, 480 x 480) and of video export, one row per scenario.

Each row: the median over --repeats runs of the frames/s of 60 consecutive frames (one env step
between frames, the step excluded from the time), after a warm-up frame.

    python speed/bench_render.py            (prints a markdown table)
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import bearing_env

SCENARIOS = ("paper_case1", "rand2d_f10", "gravity3d_f6")


def frame_rate(name: str, frames: int = 60) -> float:
    env = bearing_env.parallel_env(name, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    spent = 0.0
    for _ in range(frames):
        env.step({a: np.full(env.scenario.d, 5.0) for a in env.agents})
        t0 = time.perf_counter()
        env.render()
        spent += time.perf_counter() - t0
    return frames / spent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per row (default %(default)s)")
    args = ap.parse_args(argv)
    print("| scenario | d | followers | render frames/s (median of %d) |" % args.repeats)
    print("|---|---:|---:|---:|")
    for name in SCENARIOS:
        s = bearing_env.make_scenario(name)
        fps = statistics.median(frame_rate(name) for _ in range(args.repeats))
        print(f"| {name} | {s.d} | {s.n_f} | {fps:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

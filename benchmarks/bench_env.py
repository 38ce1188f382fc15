"""Speed of the environment: ParallelEnv.step, VectorBearingEnv.step and the bare simulator.

Prints a table (median of --repeats timed runs, after a warm-up that also compiles) and, with
--out, writes it as markdown. World-steps/s = B × control steps per second.

    python benchmarks/bench_env.py --out docs/performance.md
"""
from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import bearing_env
from bearing_env.io import write_text


def timed(fn, steps: int, repeats: int) -> float:
    """Median steps/s of fn() called ``steps`` times, over ``repeats`` runs."""
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates)


def bench_parallel(steps, repeats, scenario="paper_case1"):
    env = bearing_env.parallel_env(scenario)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step():
        if not env.agents:
            env.reset()
        env.step({a: rng.uniform(-1, 1, env.scenario.d) for a in env.agents})

    timed(step, 100, 1)
    return timed(step, steps, repeats)


def bench_vector(B, steps, repeats, scenario="paper_case1", physics_only=False, **overrides):
    env = bearing_env.VectorBearingEnv(scenario, num_envs=B, **overrides)
    env.reset(seed=0)
    u = np.random.default_rng(0).uniform(-1, 1, (B, env.n_f, env.d))

    def step():
        if physics_only:
            if env.sim.step_count[0] >= env.max_cycles:
                env.reset()
            env.sim.step(u)
        else:
            if env.done.any():
                env.reset_worlds(env.done)
            env.step(u)

    timed(step, 10, 1)
    return B * timed(step, steps, repeats)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per row (median reported)")
    ap.add_argument("--out", help="write the table as markdown to this file")
    args = ap.parse_args(argv)
    rows = [("ParallelEnv.step, paper_case1, 100 Hz (10 substeps)", "1", bench_parallel(3000, args.repeats))]
    for B in (1, 64, 1024):
        steps = max(20, 20000 // B)
        rows.append(("VectorBearingEnv.step, paper_case1, 100 Hz", str(B), bench_vector(B, steps, args.repeats)))
        rows.append(("Simulator.step (physics only), paper_case1, 100 Hz", str(B),
                     bench_vector(B, steps, args.repeats, physics_only=True)))
    lines = ["| what | B | world-steps/s |", "|---|---:|---:|"]
    lines += [f"| {w} | {b} | {r:,.0f} |" for w, b, r in rows]
    table = "\n".join(lines)
    print(table)
    if args.out:
        header = (f"# Performance\n\nMachine: {platform.machine()}, {platform.processor() or 'cpu'}, "
                  f"Python {platform.python_version()}, numpy {np.__version__}; median of "
                  f"{args.repeats} runs after a warm-up.\nCommand: `python benchmarks/bench_env.py "
                  f"--out docs/performance.md` (or `make bench`).\n\n")
        write_text(args.out, header + table + "\n")


if __name__ == "__main__":
    main()

"""Training throughput: PPO steps/s of `bearing train`'s pipeline and where the time goes.

For each (policy, rows) it builds the same Trainer `bearing train` builds (paper Case 1, 3 followers per
world, so 24 rows = 8 worlds, 192 rows = 64 worlds), trains for --steps environment steps (counted per
row) and splits the wall time into the env (the VecEnv's step_wait: physics, sensing, reward, resets),
the update (PPO.train: the gradient epochs) and the rest of collection (policy inference, buffers).
Evaluation is off (its cost is separate: `--eval-every` in `bearing train`). Median of --repeats runs.
`make bench` puts this table in docs/performance.md (speed/bench_env.py calls :func:`table`).

    python speed/bench_train.py
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import torch

from agents.train import Trainer

CONFIGS = [("mlp", 24), ("mlp", 192), ("deepsets", 24), ("deepsets", 192)]


def once(policy: str, rows: int, steps: int) -> dict:
    kw = dict(policy=policy, normalize=policy == "mlp", features="no_position" if policy == "deepsets" else "all",
              decision_period=0.05, gamma_horizon=2.0, n_steps=128, n_epochs=5, reward="log", horizon=30.0)
    tr = Trainer("ppo", "paper_case1", num_worlds=rows // 3, out="/tmp/bench_train_unused", **kw)
    env, model = tr.env, tr.model
    spent = {"env": 0.0, "update": 0.0}
    calls = {"env": 0, "update": 0}

    def timed(fn, key):
        def wrapper(*a, **k):
            calls[key] += 1
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[key] += time.perf_counter() - t0
        return wrapper

    env.step_wait = timed(env.step_wait, "env")
    model.train = timed(model.train, "update")
    chunk = model.n_envs * model.n_steps
    t0 = time.perf_counter()
    model.learn(-(-steps // chunk) * chunk, progress_bar=False)
    wall = time.perf_counter() - t0
    done = model.num_timesteps
    return {"steps_per_s": done / wall, "env": spent["env"] / wall, "update": spent["update"] / wall,
            "other": 1 - (spent["env"] + spent["update"]) / wall, "calls": calls, "n_steps": model.n_steps}


def table(steps: int, repeats: int) -> list[str]:
    """The markdown table (a heading line, then one row per configuration), printed as it goes."""
    torch.set_num_threads(1)  # as `bearing train --seeds` runs each seed
    lines = [f"Machine: {platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores, torch "
             f"{torch.__version__} on 1 thread; PPO (n_steps 128 per row, 5 epochs, batch rows × 128 / 4), "
             "paper Case 1, "
             f"0.05 s decisions, evaluation off; {steps} steps per run, median of {repeats} runs (the shares "
             "are of the median run's wall time).", "",
             "| policy | rows | PPO steps/s | env | update (gradient epochs) | inference + buffers |",
             "|---|---:|---:|---:|---:|---:|"]
    for policy, rows in CONFIGS:
        runs = sorted((once(policy, rows, steps) for _ in range(repeats)), key=lambda r: r["steps_per_s"])
        m = runs[len(runs) // 2]
        rate = statistics.median(r["steps_per_s"] for r in runs)
        lines.append(f"| {policy} | {rows} | {rate:.3g} | {m['env']:.0%} | "
                     f"{m['update']:.0%} | {m['other']:.0%} |")
        print(lines[-1], flush=True)
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=50_000,
                    help="environment steps per run (rounded up to whole rollouts)")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    table(args.steps, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

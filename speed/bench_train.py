"""Training throughput: PPO steps/s of `bearing train`'s pipeline and where the time goes.

For each configuration it builds the Trainer `bearing train` builds (paper Case 1, 3 followers per world,
so 24 rows = 8 worlds, 192 rows = 64 worlds; and the shipped recipe itself, `make train`'s 2-D and 3-D
train splits), trains for --steps environment steps (counted per row, rounded up to whole rollouts) and
splits the wall time into the env (the VecEnv's step_wait: physics, sensing, reward, resets), the update
(PPO.train: the gradient epochs) and the rest of collection (policy inference, buffers). Evaluation is
off (its cost is separate: `--eval-every` in `bearing train`). A shipped-recipe row runs one rollout and its
update, timed twice in turns: with the encoder as it is and with its formula computed in full
(`agents.features.plain_features`, the encoder before it skipped padded slots and shared its centring
terms). Median of --repeats runs.
`make bench-full` puts this table in docs/performance.md (speed/bench_env.py calls :func:`table`).

    python speed/bench_train.py
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from typing import NamedTuple

import torch

from agents.features import BearingSetExtractor, plain_features
from agents.train import Trainer, training_scenarios


class Config(NamedTuple):
    policy: str
    label: str
    suite: str | None  # a train split (the shipped recipe), or None: paper Case 1
    num_worlds: int


CONFIGS = [
    Config("mlp", "Case 1", None, 8),
    Config("mlp", "Case 1", None, 64),
    Config("deepsets", "Case 1", None, 8),
    Config("deepsets", "Case 1", None, 64),
    Config("deepsets", "shipped 2-D recipe (`make train`)", "default+2d+sampled", 2),
    Config("deepsets", "shipped 3-D recipe (`make train`)", "default+3d", 4),
]


def once(config: Config, steps: int, plain: bool = False) -> dict:
    """One timed training run; ``plain``: the deep-sets encoder computes its formula in full."""
    kw = dict(
        policy=config.policy,
        normalize=config.policy == "mlp",
        features="no_position" if config.policy == "deepsets" else "all",
        decision_period=0.05,
        gamma_horizon=2.0,
        n_steps=128,
        n_epochs=5,
        reward="log",
    )
    if config.suite is None:
        tr = Trainer(
            "ppo", "paper_case1", num_worlds=config.num_worlds, out="/tmp/bench_train_unused", horizon=30.0, **kw
        )
    else:
        tr = Trainer(
            "ppo",
            training_scenarios(suite=config.suite),
            num_worlds=config.num_worlds,
            out="/tmp/bench_train_unused",
            horizon=None,
            action_scale=20.0,
            **kw,
        )
    if plain:
        for fx in tr.model.policy.modules():  # each module once, a shared extractor too
            if isinstance(fx, BearingSetExtractor):
                fx.forward = lambda obs, fx=fx: plain_features(fx, obs)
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
    return {
        "steps_per_s": done / wall,
        "env": spent["env"] / wall,
        "update": spent["update"] / wall,
        "other": 1 - (spent["env"] + spent["update"]) / wall,
        "calls": calls,
        "n_steps": model.n_steps,
        "rows": model.n_envs,
    }


def table(steps: int, repeats: int, configs=CONFIGS) -> list[str]:
    """The markdown table (a heading line, then one row per configuration), printed as it goes."""
    torch.set_num_threads(1)  # as `bearing train --seeds` runs each seed
    lines = [
        f"Machine: {platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores, torch "
        f"{torch.__version__} on 1 thread; PPO (n_steps 128 per row, 5 epochs, batch rows × 128 / 4), "
        f"0.05 s decisions, evaluation off; {steps} steps per Case 1 run, one rollout and its update per "
        f"shipped-recipe run; median of {repeats} runs (the shares are of the median run's wall time). The "
        "shipped-recipe rows also with the encoder's formula computed in full (`plain_features`, what the "
        "encoder computed before it skipped padded slots and shared its centring terms), timed in turns.",
        "",
        "| policy | scenarios | rows | PPO steps/s | env | update (gradient epochs) | inference + buffers "
        "| steps/s, encoder in full | speed-up |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    print("\n".join(lines), flush=True)
    for config in configs:
        runs, plain = [], []
        n = steps if config.suite is None else 1  # a shipped-recipe run: one rollout (43 776 or 78 848 steps)
        for _ in range(repeats):
            runs.append(once(config, n))
            if config.suite is not None:
                plain.append(once(config, n, plain=True))
        runs.sort(key=lambda r: r["steps_per_s"])
        m = runs[len(runs) // 2]
        rate = statistics.median(r["steps_per_s"] for r in runs)
        before = statistics.median(r["steps_per_s"] for r in plain) if plain else None
        tail = f"{before:.3g} | {rate / before:.1f}×" if before else " | "
        lines.append(
            f"| {config.policy} | {config.label} | {m['rows']} | {rate:.3g} | {m['env']:.0%} | "
            f"{m['update']:.0%} | {m['other']:.0%} | {tail} |"
        )
        print(lines[-1], flush=True)
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--steps", type=int, default=50_000, help="environment steps per run (rounded up to whole rollouts)"
    )
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    table(args.steps, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""TorchRL collection speed: the batched ``BearingTorchEnv`` (VMAS route) against TorchRL's
``PettingZooWrapper`` over the ParallelEnv (one world per env), in the same run.

World-steps/s of ``env.rollout(steps)`` with random actions (TorchRL's own rand_step), median of
--repeats runs after a warm-up, paper Case 1 (two-link, 10 substeps).

    python speed/bench_torchrl.py
"""

from __future__ import annotations

import argparse
import statistics
import time

import bearing_env
from bearing_env.integrations.torchrl import BearingTorchEnv


def rate(env, steps: int, worlds: int, repeats: int) -> float:
    env.rollout(5, break_when_any_done=False)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        env.rollout(steps, break_when_any_done=False)
        times.append(time.perf_counter() - t0)
    return steps * worlds / statistics.median(times)


def main(argv=None) -> int:
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per row (default %(default)s)")
    args = ap.parse_args(argv)
    wrapped = PettingZooWrapper(env=bearing_env.parallel_env("paper_case1"), use_mask=False)
    rows = [("PettingZooWrapper(parallel_env)", 1, rate(wrapped, 200, 1, args.repeats))]
    for B in (64, 1024):
        rows.append(
            (
                f"BearingTorchEnv(num_worlds={B})",
                B,
                rate(BearingTorchEnv("paper_case1", num_worlds=B), 100, B, args.repeats),
            )
        )
    print(f"| TorchRL route | worlds | world-steps/s (median of {args.repeats}) |\n|---|---:|---:|")
    for name, B, r in rows:
        print(f"| {name} | {B} | {r:.3g} |")
    print(f"\nbatched B = 1024 / PettingZoo route: {rows[-1][2] / rows[0][2]:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

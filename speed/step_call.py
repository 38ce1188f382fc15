"""A fused-rollout driver that calls the step (``env_step``, as the shipped drivers do) against one that
inlines it into the driver (``inline="always"``, as they did before): the seconds numba takes to compile
each (neither cached: both compiled in this process, the step's own kernel loaded from the cache), and
the rollout time of each on the same episodes, run in alternating order (paired ratios: a slow minute
of a shared machine hits both alike). The laws and the episodes are the same bits either way.

    python speed/step_call.py [--repeats 40]
"""

from __future__ import annotations

import functools
import time

from numba import njit
from timing import paired_args, paired_ratio

import bearing_env
from baselines import make_baseline
from baselines.pid import pid_law
from bearing_env.core.step import env_step, fused_rollout, step_world
from bearing_env.rollout import rollout

CASES = (
    ("case2_8khz", 10, 3000),
    ("case2_8khz", 1, 20000),
    ("gen2d@1000000", 1, 3000),
    ("gen3d@1000000", 1, 3000),
    ("case2", 50, 600),
)  # (scenario, worlds, control steps): the faithful track's batches and one world, the
#                               distribution tracks' single episodes, case2's 50 seeds


@njit(inline="always", error_model="numpy")
def _inlined_step(active, u, state, phys, sens, task, out, work):
    for b in range(state.p.shape[0]):
        if active[b]:
            step_world(b, u, state, phys, sens, task, out, work)


@njit(error_model="numpy", _nrt=False)
def inlined(args):
    return fused_rollout(pid_law, _inlined_step, args)


@njit(error_model="numpy", _nrt=False)
def called(args):
    return fused_rollout(pid_law, env_step, args)


def timed_rollout(driver, scenario: str, worlds: int, steps: int):
    """(wall time, result) of one ``pd-tuned`` rollout of ``steps`` control periods run by ``driver``."""
    policy = make_baseline("pd-tuned")
    policy.rollout_driver = driver
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=worlds)
    t0 = time.perf_counter()
    result = rollout(policy, env, seed=0, max_steps=steps, record_every=100)
    return time.perf_counter() - t0, result


def main(argv=None) -> None:
    args = paired_args(__doc__, 40, argv)
    drivers = {"called": called, "inlined": inlined}
    for name, driver in drivers.items():
        print(f"compile {name}: {timed_rollout(driver, 'paper_case1', 1, 2)[0]:.1f} s", flush=True)
    print("\n| scenario | worlds | called / inlined, median of paired ratios | quartiles |\n|---|---:|---:|---|")
    for scenario, worlds, steps in CASES:
        ratio = paired_ratio(
            functools.partial(timed_rollout, called, scenario, worlds, steps),
            functools.partial(timed_rollout, inlined, scenario, worlds, steps),
            args.repeats,
        )
        print(f"| {scenario} | {worlds} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()

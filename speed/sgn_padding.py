"""The smooth variants' boundary layer on the first d components (``baselines.adaptive._sgn3``, shipped)
against the same law computing tanh(x/ε) on all three components of each 3-tuple (before: a 2-D vector's
third is padding, and tanh(0) costs a whole evaluation). The "before" law is the shipped law's source with
the old ``_sgn3``, compiled in this process. Both run the same episodes (checked: the same error curves),
timed in alternating order (paired ratios: a slow minute of a shared machine hits both alike).

    python speed/sgn_padding.py [--repeats 8]
"""

from __future__ import annotations

import functools
import inspect
import time

import numpy as np
from numba import njit
from timing import paired_args, paired_ratio

import baselines.adaptive as adaptive
import bearing_env
from baselines import make_baseline
from bearing_env.core.step import env_step, fused_rollout
from bearing_env.rollout import rollout

CASES = (
    ("sampled-tuned", "case2_8khz", 10, None),
    ("sampled-tuned", "case2", 50, None),
    ("smooth+projection-tuned", "rand2d_f3_8khz", 10, None),
)  # (entry, scenario, worlds, control steps
#                                                                     or None: whole episodes)


@njit(inline="always", error_model="numpy")
def _sgn3_all(x, eps):
    """Before: _sgn of all three components, the padding included."""
    return adaptive._sgn(x[0], eps), adaptive._sgn(x[1], eps), adaptive._sgn(x[2], eps)


def _before_law():
    """adaptive_law with _sgn3_all in place of _sgn3, compiled here."""
    src = inspect.getsource(adaptive.adaptive_law.py_func)
    src = src[src.index("def ") :]
    calls = {"_sgn3(g_dot, prm.eps, d)": "_sgn3_all(g_dot, prm.eps)", "_sgn3(s, prm.eps, d)": "_sgn3_all(s, prm.eps)"}
    for new, old in calls.items():
        if src.count(new) != 1:
            raise SystemExit(f"adaptive_law no longer calls {new} once: update speed/sgn_padding.py")
        src = src.replace(new, old)
    scope = dict(vars(adaptive), _sgn3_all=_sgn3_all)
    exec(src, scope)  # noqa: S102 (the shipped law's own source, one call changed)
    return njit(error_model="numpy")(scope["adaptive_law"])


before_law = _before_law()


@njit(error_model="numpy", _nrt=False)
def before(args):
    return fused_rollout(before_law, env_step, args)


def timed_rollout(driver, entry: str, scenario: str, worlds: int, steps):
    """(wall time, result) of one rollout of ``entry`` on ``worlds`` seeds, run by ``driver`` (None: the
    shipped law's cached driver)."""
    policy = make_baseline(entry)
    if driver is not None:
        policy.rollout_driver = driver
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=worlds)
    t0 = time.perf_counter()
    result = rollout(policy, env, seed=list(range(worlds)), max_steps=steps, record_every=80)
    return time.perf_counter() - t0, result


def main(argv=None) -> None:
    args = paired_args(__doc__, 8, argv)
    print(
        "| entry | scenario | worlds | shipped / before, median of paired ratios | quartiles |\n|---|---|---:|---:|---|"
    )
    for entry, scenario, worlds, steps in CASES:
        runs = [timed_rollout(d, entry, scenario, worlds, steps) for d in (None, before)]  # also the warm-up
        if not np.array_equal(runs[0][1].position_error, runs[1][1].position_error):
            raise SystemExit(f"{entry} on {scenario}: the two laws ran different episodes")
        ratio = paired_ratio(
            functools.partial(timed_rollout, None, entry, scenario, worlds, steps),
            functools.partial(timed_rollout, before, entry, scenario, worlds, steps),
            args.repeats,
        )
        print(f"| {entry} | {scenario} | {worlds} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()

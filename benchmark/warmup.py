"""Compile every kernel once per machine, into numba's on-disk cache (``bearing warmup``).

The step kernels, the reset kernels and the cached fused-rollout driver of every compiled
baseline kernel (``baselines.base.CompiledPolicy``) and of the shipped RL entries' laws
(``agents.compiled``) are compiled for the one set of argument types the package uses;
afterwards every process (a fresh ``parallel_env()``, a leaderboard worker, a test) loads them from
the cache instead of compiling (docs/performance.md: cold and warm starts). ``make`` runs this right
after installing; a user of ``pip install`` runs ``bearing warmup`` once (or pays the same
compilation on first use).

The work is split over processes so that no two compile the same function: the serial and the
parallel step first (one process each), then the law drivers, which link those two, and the RL
entries' drivers, grouped by the driver they compile (:func:`rl_groups`).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

WARM_SCENARIO = "paper_case1"


def _steps(parallel: bool) -> str:
    """One reset and step of the serial (ParallelEnv, B = 1) or the parallel (B = 64) kernel."""
    import bearing_env
    from bearing_env.core.step import PARALLEL_MIN_WORLDS_FUSED

    if parallel:
        env = bearing_env.VectorBearingEnv(WARM_SCENARIO, num_worlds=PARALLEL_MIN_WORLDS_FUSED)
        env.reset(seed=0)
        env.step(np.zeros((env.num_worlds, env.n_f, env.d)))
        env.reset_worlds([0], copy=False)  # the views' time (core.simulator._times)
        return "parallel step"
    par = bearing_env.parallel_env(WARM_SCENARIO)
    par.reset(seed=0)
    par.step({a: np.zeros(par.vec.d) for a in par.agents})
    return "serial step, reset"


def _laws(names: tuple[str, ...]) -> str:
    """A two-step fused rollout (the cached serial driver) and one ``act`` of each named baseline
    (fused rollouts of 64 worlds or more compile per process: core.step.fused_rollout)."""
    from baselines import make_baseline

    for name in names:
        _both_loops(make_baseline(name))
    return "laws " + ", ".join(names)


def _both_loops(policy) -> None:
    """Two steps of ``policy`` in the compiled loop and two step by step (its ``act``)."""
    import bearing_env
    from bearing_env.rollout import Uncompiled, rollout

    for p in (policy, Uncompiled(policy)):
        rollout(p, bearing_env.VectorBearingEnv(WARM_SCENARIO), seed=0, max_steps=2)


def _rl_laws(paths: tuple[str, ...]) -> str:
    """The same for the compiled laws of shipped RL checkpoints (agents.compiled), if torch is installed."""
    from pathlib import Path

    try:
        from agents.checkpoint import RLPolicy
    except ImportError:
        return "no RL laws (torch is not installed)"
    from agents.foreign import ForeignActor

    if not paths:
        return "no RL laws (no shipped checkpoints)"
    for path in map(Path, paths):  # a .pt actor's law is agents.foreign.mlp_law, its driver mlp_rollout
        _both_loops(RLPolicy.load(path) if path.suffix == ".zip" else ForeignActor.load(path))
    return "RL laws of " + ", ".join(Path(path).parent.name for path in paths)


def rl_groups() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The shipped RL entries' first checkpoints in two groups: those whose drivers link no baseline law
    (a set network from scratch, the .pt actors' kernels) and the residuals, whose drivers link their
    base's law (compiled by :func:`law_groups`' processes first). Read from the configs, without torch."""
    from agents.ship import CHECKPOINTS
    from bearing_env.io import load_json

    alone, residual = [], []
    for path in sorted(CHECKPOINTS.glob("*/d2_seed0.zip")) + sorted(CHECKPOINTS.glob("*/d2_seed0.pt")):
        base = path.suffix == ".zip" and load_json(path.with_suffix(".json"), what="checkpoint config").get("base")
        (residual if base else alone).append(str(path))
    return tuple(alone), tuple(residual)


def law_groups(groups: int) -> list[tuple[str, ...]]:
    """One registered baseline per compiled kernel (the ``law`` each class declares; the others
    share it), dealt into ``groups`` groups: what the processes of :func:`warmup` compile."""
    from baselines import BASELINES, make_baseline

    first = {}
    for r in BASELINES:
        law = getattr(type(make_baseline(r.name)), "law", None)  # the class attribute: a dispatcher binds
        if law is not None:
            first.setdefault(law, r.name)
    names = list(first.values())
    return [tuple(names[k::groups]) for k in range(min(groups, len(names)))]


def _shipped_rl_groups() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """:func:`rl_groups`; without the rl extra an empty group (whose task says so) and none."""
    from importlib.util import find_spec

    if find_spec("torch") is None or find_spec("stable_baselines3") is None:
        return (), ()
    return rl_groups()


def warmup(workers: int | None = None, progress: bool = True) -> float:
    """Compile everything (see the module docstring); returns the wall time in seconds."""
    t0 = time.perf_counter()
    workers = max(1, min(workers or os.cpu_count() or 1, 2))
    say = print if progress else (lambda *a, **k: None)
    alone, residual = _shipped_rl_groups()
    with ProcessPoolExecutor(workers) as pool:  # a fresh interpreter per task group

        def done(futures):
            for f in futures:
                say(f"warmup: {f.result()} compiled ({time.perf_counter() - t0:.0f} s)", flush=True)

        done([pool.submit(_steps, p) for p in (False, True)])
        laws = [pool.submit(_laws, g) for g in law_groups(workers)]
        rest = [pool.submit(_rl_laws, alone)]  # beside the laws: it links none of them
        done(laws)
        done(rest + ([pool.submit(_rl_laws, residual)] if residual else []))
    return time.perf_counter() - t0

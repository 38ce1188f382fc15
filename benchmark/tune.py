"""`bearing tune`: one tuning procedure, the same budget, for every analytic entry.

An entry's gains are searched on the **train** split of a suite only (test scenarios are never
built), with optuna's TPE sampler (seeded, so a seed gives the same gains twice) for a fixed number
of trials. Each trial runs the entry on every train scenario with the first ``seeds`` train seeds (on a
distribution: its first ``formations`` formations, one episode each; the train split mixes every
control rate the test tracks use, 8 kHz, 100 Hz and 20 Hz, so tuned gains are tuned on that mix)
and scores it by the leaderboard's own primary metric: the mean over episodes of
log10(RMS position error), a collided or diverged episode counting as ``FAILED_RMS``
(:func:`benchmark.evaluate.log_rms_error`). The search space is the one the entry declared at its
registration (``baselines.register_baseline(..., space=...)``), log-uniform in each gain. The result
is written as ``baselines/tuned/NAME.json`` (or ``--out``), from which ``NAME-tuned`` is registered.

    bearing tune --entry pd --suite default --trials 40 --out baselines/tuned/pd.json
    bearing tune --all      # every entry with a tuning space, one after another
"""
from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from baselines import make_baseline, tuned_path, tuning_space
from bearing_env import VectorBearingEnv
from bearing_env.io import ensure_file_writable, write_json
from bearing_env.registry import members, suite as suite_items
from bearing_env.rollout import rollout
from bearing_env.scenarios import Scenario

from .evaluate import FAILED_RMS, log_rms_error

TRIALS = 40
SEEDS_PER_SCENARIO = 5
FORMATIONS_PER_DISTRIBUTION = 16  # a train distribution's first formations, one episode each


def evaluate(entry: str, gains: dict, scenario: Scenario, seeds: tuple[int, ...]) -> list[float]:
    """log10 RMS position error (worst follower) per episode, failures at FAILED_RMS."""
    env = VectorBearingEnv(scenario, num_worlds=len(seeds))
    r = rollout(make_baseline(entry, **gains), env, seed=list(seeds), record_every=max(1, scenario.max_cycles // 1000))
    return log_rms_error(r).tolist()


def _evaluate(args):
    return evaluate(*args)


def _init_worker():
    import numba

    numba.set_num_threads(1)


def tune(entry: str, suite: str = "default", trials: int = TRIALS, seed: int = 0,
         seeds_per_scenario: int = SEEDS_PER_SCENARIO, formations: int = FORMATIONS_PER_DISTRIBUTION,
         workers: int | None = None, progress: bool = True) -> dict:
    """Search the entry's gains on the suite's train split; returns the record that is written."""
    import optuna

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials must be an integer >= 1, got {trials!r}")
    space = tuning_space(entry)
    scenarios = [m for it in suite_items(suite, "train")
                 for m in members(it, formations if it.distribution is not None else seeds_per_scenario)]
    workers = workers or min(len(scenarios), os.cpu_count() or 1)
    t0 = time.perf_counter()
    history = []
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({k: _default(entry, k) for k in space})  # the paper's gains are trial 0
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=trials, desc=f"tune {entry}", unit="trial")
    pool = (ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker)
            if workers > 1 else None)
    try:
        for _ in range(trials):
            trial = study.ask()
            gains = {k: trial.suggest_float(k, lo, hi, log=True) for k, (lo, hi) in space.items()}
            jobs = [(entry, gains, s, seeds) for _, s, seeds in scenarios]
            scores = list(pool.map(_evaluate, jobs)) if pool else [_evaluate(j) for j in jobs]
            value = float(np.mean([x for sc in scores for x in sc]))
            study.tell(trial, value)
            history.append({"trial": trial.number, "gains": gains, "objective": value,
                            "per_scenario": {name: float(np.mean(sc)) for (name, _, _), sc in zip(scenarios, scores)}})
            if bar is not None:
                bar.update(1)
                bar.set_postfix(best=f"{study.best_value:.3f}")
    finally:
        if pool is not None:
            pool.shutdown()
        if bar is not None:
            bar.close()
    best = history[study.best_trial.number]
    return {"entry": entry, "suite": suite, "split": "train", "scenarios": [n for n, _, _ in scenarios],
            "seeds_per_scenario": seeds_per_scenario, "formations_per_distribution": formations,
            "episodes": sum(len(seeds) for _, _, seeds in scenarios), "budget": trials, "seed": seed,
            "sampler": f"optuna {optuna.__version__} TPESampler(seed={seed}), trial 0 = the default gains",
            "objective": "mean over train episodes of log10(RMS position error), failures at "
                         f"{FAILED_RMS:g} m", "space": {k: list(v) for k, v in space.items()},
            "gains": best["gains"], "best_objective": best["objective"], "default_objective": history[0]["objective"],
            "wall_time_s": round(time.perf_counter() - t0, 1), "trials": history}


def _default(entry: str, gain: str) -> float:
    """The entry's default value of a gain (the paper's where it has one), clipped into the space."""
    policy = make_baseline(entry)
    val = getattr(policy, gain, None)
    if val is None:
        val = getattr(policy.gains, gain)
    lo, hi = tuning_space(entry)[gain]
    return float(min(max(val, lo), hi))


def tune_and_write(entry: str, suite: str = "default", out=None, command: str = "", **options):
    """:func:`tune`, then write its record (default: ``baselines/tuned/ENTRY.json``, checked writable
    before the first trial); returns (record, path)."""
    path = ensure_file_writable(Path(out) if out else tuned_path(entry))
    res = tune(entry, suite, **options)
    write_json(path, res | {"command": command or f"bearing tune --entry {entry} --suite {suite}"})
    return res, path

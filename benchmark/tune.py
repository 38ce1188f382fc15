"""`bearing tune`: one tuning procedure, the same rule for the budget, for every analytic entry.

An entry's gains are searched on the **train** split of a suite only (test scenarios are never
built), once per dimension (2-D and 3-D formations differ: a gain good for one need not be for the
other), with optuna's TPE sampler (seeded, so a seed gives the same gains twice). The budget is
raised until it has plateaued: from :data:`TRIALS` trials, doubled while the doubling still improves
the best objective by :data:`PLATEAU` decade or more (one study: a seeded TPE's first n trials are
those of an n-trial run, so the best after n trials is what a budget of n gives), at most
:data:`MAX_TRIALS`; ``trials=N`` fixes it instead. Each trial runs the entry on every train scenario
of the dimension with the first ``seeds`` train seeds (on a distribution: its first ``formations``
formations, one episode each; the train split mixes every control rate the test tracks use, 8 kHz,
100 Hz and 20 Hz, so tuned gains are tuned on that mix)
and scores it by the leaderboard's own primary metric: the mean over episodes of
log10(RMS position error), a collided or diverged episode counting as ``FAILED_RMS``
(:func:`benchmark.evaluate.log_rms_error`). The search space is the one the entry declared at its
registration (``baselines.register_baseline(..., space=...)``), log-uniform in each gain; a tuned
gain in the outer :data:`EDGE` of its box (log scale) is reported (``at_edge``): the box, not the
search, chose it; a gain whose space is (0, low, high) may also be switched off (0), a choice the
search makes like any other. The result is written as ``baselines/tuned/NAME.json`` (or ``--out``), one record
per dimension, from which ``NAME-tuned`` is registered (its gains chosen by the scenario's dimension).

    bearing tune --entry pd --suite default --out baselines/tuned/pd.json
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
from bearing_env.registry import members
from bearing_env.registry import suite as suite_items
from bearing_env.rollout import rollout
from bearing_env.scenarios import Scenario
from bearing_env.suite import FIT_FORMATIONS

from .evaluate import FAILED_RMS, log_rms_error

TRIALS = 40  # the first budget (doubled until PLATEAU)
PLATEAU = 0.01  # decade: a doubling that gains less than this ends the search
MAX_TRIALS = 640
EDGE = 0.10  # the outer share of a box (log scale) where a tuned gain is reported as at its edge
SEEDS_PER_SCENARIO = 5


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


def tune(
    entry: str,
    suite: str = "default",
    trials: int | None = None,
    seed: int = 0,
    seeds_per_scenario: int = SEEDS_PER_SCENARIO,
    formations: int = FIT_FORMATIONS,
    workers: int | None = None,
    progress: bool = True,
) -> dict:
    """Search the entry's gains on the suite's train split, per dimension; returns the record that is
    written: ``dimensions`` maps "2"/"3" to that dimension's search (:func:`tune_dimension`)."""
    items = suite_items(suite, "train")
    scenarios = [
        m for it in items for m in members(it, formations if it.distribution is not None else seeds_per_scenario)
    ]
    dims = sorted({sc.d for _, sc, _ in scenarios})
    t0 = time.perf_counter()
    records = {
        str(d): tune_dimension(
            entry, [m for m in scenarios if m[1].d == d], trials, seed, workers, progress, label=f"{entry} {d}-D"
        )
        for d in dims
    }
    return {
        "entry": entry,
        "suite": suite,
        "split": "train",
        "seeds_per_scenario": seeds_per_scenario,
        "formations_per_distribution": formations,
        "budget_rule": (
            f"{trials} trials"
            if trials
            else f"from {TRIALS} trials, doubled while a doubling gains >= {PLATEAU:g} decade (at most {MAX_TRIALS})"
        ),
        "objective": f"mean over train episodes of log10(RMS position error), failures at {FAILED_RMS:g} m",
        "space": {k: list(v) for k, v in tuning_space(entry).items()},
        "dimensions": records,
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }


def tune_dimension(
    entry: str,
    scenarios: list,
    trials: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    progress: bool = True,
    label: str = "",
) -> dict:
    """One study on ``scenarios`` ((name, Scenario, seeds) of one dimension): the gains, the budget
    spent, the best objective after each doubling (``plateau``), and the gains at the edge of the box."""
    import optuna

    if trials is not None and (isinstance(trials, bool) or not isinstance(trials, int) or trials < 1):
        raise ValueError(f"trials must be an integer >= 1, got {trials!r}")
    space = tuning_space(entry)
    workers = workers or min(len(scenarios), os.cpu_count() or 1)
    t0 = time.perf_counter()
    history: list[dict] = []
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(_params({k: _default(entry, k) for k in space}, space))  # the paper's gains are trial 0
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=trials or TRIALS, desc=f"tune {label or entry}", unit="trial")
    pool = (
        ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker)
        if workers > 1
        else None
    )
    budget, plateau = trials or TRIALS, []
    try:
        while True:
            while len(history) < budget:
                trial = study.ask()
                gains = {k: _suggest(trial, k, bounds) for k, bounds in space.items()}
                jobs = [(entry, gains, s, seeds) for _, s, seeds in scenarios]
                scores = list(pool.map(_evaluate, jobs)) if pool else [_evaluate(j) for j in jobs]
                value = float(np.mean([x for sc in scores for x in sc]))
                study.tell(trial, value)
                history.append(
                    {
                        "trial": trial.number,
                        "gains": gains,
                        "objective": value,
                        "per_scenario": {name: float(np.mean(sc)) for (name, _, _), sc in zip(scenarios, scores)},
                    }
                )
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(best=f"{study.best_value:.3f}")
            plateau.append({"trials": budget, "best_objective": study.best_value})
            gained = plateau[-2]["best_objective"] - study.best_value if len(plateau) > 1 else np.inf
            if trials or gained < PLATEAU or budget >= MAX_TRIALS:
                break
            budget *= 2
            if bar is not None:
                bar.total = budget
                bar.refresh()
    finally:
        if pool is not None:
            pool.shutdown()
        if bar is not None:
            bar.close()
    best = history[study.best_trial.number]
    return {
        "scenarios": [n for n, _, _ in scenarios],
        "episodes": sum(len(seeds) for _, _, seeds in scenarios),
        "budget": len(history),
        "plateau": plateau,
        "seed": seed,
        "sampler": f"optuna {optuna.__version__} TPESampler(seed={seed}), trial 0 = the default gains",
        "gains": best["gains"],
        "best_objective": best["objective"],
        "default_objective": history[0]["objective"],
        "at_edge": at_edge(best["gains"], space),
        "wall_time_s": round(time.perf_counter() - t0, 1),
        **compact(history, best),
    }


def compact(history: list[dict], best: dict) -> dict:
    """The trials as a record keeps them: gains and objective of each, the per-scenario objectives of
    the best and of trial 0 only (a record of hundreds of trials stays well below the files' read bound)."""
    return {
        "trials": [{k: v for k, v in t.items() if k != "per_scenario"} for t in history],
        "per_scenario": {"best": best["per_scenario"], "default": history[0]["per_scenario"]},
    }


def _suggest(trial, gain: str, bounds: tuple) -> float:
    """A trial's value of one gain: log-uniform in (low, high); with (0, low, high) first off or on
    (``GAIN_on``), then log-uniform when on."""
    if len(bounds) == 3 and not trial.suggest_categorical(f"{gain}_on", [True, False]):
        return 0.0
    return trial.suggest_float(gain, *bounds[-2:], log=True)


def _params(gains: dict, space: dict) -> dict:
    """The study parameters that give ``gains`` (an enqueued trial): a 0 is the gain switched off."""
    out = {}
    for k, v in gains.items():
        if len(space[k]) == 3:
            out[f"{k}_on"] = v != 0
        if v != 0 or len(space[k]) == 2:
            out[k] = v
    return out


def at_edge(gains: dict, space: dict) -> list[str]:
    """The gains in the outer :data:`EDGE` of their box, on the log scale of the search. A gain whose
    space allows it to be off, (0, low, high), has no lower edge: 0, or a value near ``low`` (as good as
    off: its term does next to nothing), is a choice the search made, not a limit the box set."""
    out = []
    for k, v in gains.items():
        lo, hi = space[k][-2:]
        if len(space[k]) == 3 and v < lo * (hi / lo) ** EDGE:
            continue
        x = np.log(v / lo) / np.log(hi / lo)
        if x < EDGE or x > 1 - EDGE:
            out.append(k)
    return out


def _default(entry: str, gain: str) -> float:
    """The entry's default value of a gain (the paper's where it has one), clipped into the space."""
    policy = make_baseline(entry)
    val = getattr(policy, gain, None)
    if val is None:
        val = getattr(policy.gains, gain)
    bounds = tuning_space(entry)[gain]
    if val == 0 and len(bounds) == 3:
        return 0.0  # off, as the paper's law
    return float(min(max(val, bounds[-2]), bounds[-1]))


def tune_and_write(entry: str, suite: str = "default", out=None, command: str = "", **options):
    """:func:`tune`, then write its record (default: ``baselines/tuned/ENTRY.json``, checked writable
    before the first trial); returns (record, path)."""
    path = ensure_file_writable(Path(out) if out else tuned_path(entry))
    res = tune(entry, suite, **options)
    res["command"] = command or f"bearing tune --entry {entry} --suite {suite}"
    write_json(path, res)
    return res, path

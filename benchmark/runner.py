"""Evaluate policies on suite scenarios: all seeds of a scenario in one batch, jobs spread over
processes, per-episode metrics (SPEC §7) and mean error curves. Deterministic: results depend
only on the entry, the scenario and its seeds."""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines import VARIANTS, make_baseline
from bearing_env import VectorBearingEnv
from bearing_env.policy import rollout

from .metrics import episode_metrics
from .suite import SUITES, SuiteEntry

ANALYTIC = tuple(VARIANTS) + ("pd", "zero")
CHECKPOINT_DIR = Path(__file__).resolve().parent.parent / "agents" / "checkpoints"
CURVE_POINTS = 300


@dataclass(frozen=True)
class Entry:
    """A leaderboard entry: an analytic baseline by name, or an RL checkpoint by path."""

    name: str
    kind: str            # "analytic" or "rl"
    source: str          # baseline name or checkpoint path

    def load(self):
        if self.kind == "analytic":
            return make_baseline(self.source)
        from agents.policy import RLPolicy

        return RLPolicy.load(self.source)


def analytic_entries() -> list[Entry]:
    return [Entry(n, "analytic", n) for n in ANALYTIC]


def rl_entries(paths=()) -> list[Entry]:
    """Shipped checkpoints (agents/checkpoints/*.zip) plus user paths; empty without the rl extra."""
    found = sorted(CHECKPOINT_DIR.glob("*.zip")) + [Path(p) for p in paths]
    if not found:
        return []
    import json

    out = []
    for p in found:
        if not p.exists():
            raise ValueError(f"--policy {p}: no such checkpoint")
        cfg = p.with_suffix(".json")
        if not cfg.exists():
            raise ValueError(f"--policy {p}: missing config {cfg.name} beside it")
        name = json.loads(cfg.read_text()).get("name", p.stem)
        out.append(Entry(f"rl:{name}", "rl", str(p)))
    return out


def _env_kwargs(policy, scenario):
    """obs_max_degree for an RL layout, or None if the policy cannot act on this scenario."""
    cfg = getattr(policy, "config", None)
    if cfg is None:
        return {}
    layout = cfg["layout"]
    if layout["d"] != scenario.d or layout["max_degree"] < scenario.max_degree:
        return None
    return {"obs_max_degree": layout["max_degree"]}


def run_job(entry: Entry, item: SuiteEntry, seeds=None) -> dict:
    """Evaluate one entry on one suite scenario; rows of per-episode metrics and a mean curve."""
    if entry.kind == "rl":
        import torch

        torch.set_num_threads(1)
    scenario = item.scenario()
    seeds = list(seeds or item.seeds)
    policy = entry.load()
    kwargs = _env_kwargs(policy, scenario)
    base = {"entry": entry.name, "kind": entry.kind, "scenario": item.name, "track": item.track}
    if kwargs is None:
        return {**base, "applicable": False, "rows": [], "curve": None}
    env = VectorBearingEnv(scenario, num_envs=len(seeds), **kwargs)
    r = rollout(policy, env, seed=seeds, record_every=max(1, scenario.max_cycles // 3000))
    rows = [{**base, "seed": s, **m} for s, m in zip(seeds, episode_metrics(r))]
    idx = np.unique(np.linspace(0, len(r.t) - 1, CURVE_POINTS).astype(int))
    curve = {"t": r.t[idx].tolist(), "position_error": r.position_error[idx].max(axis=2).mean(axis=1).tolist()}
    return {**base, "applicable": True, "rows": rows, "curve": curve}


def _init_worker():
    """One thread per worker process: the pool already spreads jobs over the cores."""
    import numba

    numba.set_num_threads(1)


def _job(args):
    entry, suite_name, item_name, seeds = args  # names travel to worker processes, not builders
    item = next(it for it in SUITES[suite_name] if it.name == item_name)
    return run_job(entry, item, seeds)


def run(entries: list[Entry], suite: str = "default", split: str = "test", workers: int | None = None,
        seeds_per_scenario: int | None = None, progress: bool = True) -> list[dict]:
    """Every entry on every scenario of the suite's split, over ``workers`` processes."""
    from .suite import suite as get_suite

    items = get_suite(suite, split)
    jobs = [(e, suite, it.name, it.seeds[:seeds_per_scenario] if seeds_per_scenario else None)
            for e in entries for it in items]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(jobs), desc=f"{suite} suite", unit="job")
    results = []
    if workers <= 1:
        for j in jobs:
            results.append(_job(j))
            if bar is not None:
                bar.update(1)
    else:
        # spawn, not fork: the parent may already run numba's OpenMP threads, which do not survive a fork
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=_init_worker) as pool:
            for res in pool.map(_job, jobs):
                results.append(res)
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    return results


__all__ = ["ANALYTIC", "Entry", "SUITES", "analytic_entries", "rl_entries", "run", "run_job"]

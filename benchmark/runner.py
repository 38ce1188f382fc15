"""Evaluate policies on suite scenarios: all seeds of a scenario in one batch, jobs spread over
processes, per-episode metrics (SPEC §7) and mean error curves. Deterministic: results depend
only on the entry, the scenario and its seeds."""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines import BASELINES, make_baseline
from bearing_env import VectorBearingEnv
from bearing_env.audit import audit_decentralisation
from bearing_env.io import write_json
from bearing_env.registry import make_scenario
from bearing_env.registry import suite as suite_items
from bearing_env.rollout import rollout
from bearing_env.scenarios import Scenario

from .metrics import episode_metrics

CHECKPOINT_DIR = Path(__file__).resolve().parent.parent / "agents" / "checkpoints"
CURVE_POINTS = 300
KINDS = ("analytic", "external", "rl")  # registered baseline, module:factory, SB3 checkpoint


@dataclass(frozen=True)
class Entry:
    """A leaderboard entry: a registered baseline, a ``module:factory`` controller, or RL
    checkpoints (a checkpoint path, or a folder of checkpoints: one per training seed and d)."""

    name: str
    kind: str            # one of KINDS
    source: str          # baseline name, module:factory, checkpoint path or folder
    trust: bool = False  # an RL checkpoint that may be unpickled (--trust-checkpoint)

    def checkpoints(self) -> list[Path]:
        p = Path(self.source)
        return sorted(p.glob("*.zip")) if p.is_dir() else [p]

    def load(self, checkpoint=None):
        if self.kind == "rl":
            from agents.checkpoint import RLPolicy

            return RLPolicy.load(checkpoint or self.checkpoints()[0], trust=self.trust)
        return make_baseline(self.source)

    def factories(self) -> list:
        """One policy factory per training run (RL: per checkpoint; otherwise the entry itself)."""
        if self.kind != "rl":
            return [self.load]
        return [functools.partial(self.load, c) for c in self.checkpoints()]


@dataclass(frozen=True)
class Job:
    """One entry on one scenario (built in the parent, so any registered scenario travels)."""

    entry: Entry
    scenario: Scenario
    track: str
    seeds: tuple[int, ...]


def analytic_entries() -> list[Entry]:
    """Every registered baseline (baselines.BASELINES)."""
    return [Entry(r.name, "analytic", r.name) for r in BASELINES]


def entries_from(policies=(), trust: bool = False) -> list[Entry]:
    """Entries for ``--policy`` values: registered names, ``module:factory`` or checkpoint paths
    (``trust``: user checkpoints may be unpickled)."""
    out = []
    for p in policies:
        if ":" in p and not Path(p).exists():
            make_baseline(p)  # fails now, with a clear message, rather than in a worker
            out.append(Entry(p, "external", p))
        elif p in BASELINES:
            out.append(Entry(p, "analytic", p))
        else:
            out += rl_entries([p], shipped=False, trust=trust)
    return out


def rl_entries(paths=(), shipped: bool = True, trust: bool = False) -> list[Entry]:
    """Shipped checkpoints (agents/checkpoints/: a *.zip, or a folder of them, one per training seed
    and d; skipped without the rl extra) plus user paths (a checkpoint or such a folder)."""
    import importlib.util

    user = [Path(p) for p in paths]
    shipped = shipped and importlib.util.find_spec("stable_baselines3") is not None
    found = ((sorted(CHECKPOINT_DIR.glob("*.zip")) + sorted(p for p in CHECKPOINT_DIR.iterdir() if p.is_dir()))
             if shipped and CHECKPOINT_DIR.is_dir() else []) + user
    out = []
    for p in found:
        if not p.exists():
            raise ValueError(f"--policy {p}: unknown baseline and no such checkpoint (a registered baseline, "
                             "module:factory, a checkpoint .zip or a folder of them)")
        zips = sorted(p.glob("*.zip")) if p.is_dir() else [p]
        if not zips:
            raise ValueError(f"--policy {p}: a folder with no checkpoint (*.zip) in it")
        names = set()
        for z in zips:
            cfg = z.with_suffix(".json")
            if not cfg.exists():
                raise ValueError(f"--policy {z}: missing config {cfg.name} beside it")
            try:
                names.add(json.loads(cfg.read_text()).get("name", z.stem))
            except (ValueError, AttributeError) as e:
                raise ValueError(f"--policy {z}: config {cfg.name} is not a JSON object ({e})") from None
        name = p.name if p.is_dir() else names.pop()
        out.append(Entry(f"rl:{name}", "rl", str(p), trust=trust and p in user))
    return out


def validate(entries: list[Entry]) -> None:
    """Load every entry once, before any job runs: a corrupt checkpoint or a broken factory is
    reported now, naming the entry, not after the other jobs."""
    for e in entries:
        try:
            for make in e.factories():
                make()
        except (ValueError, ImportError, OSError, KeyError, TypeError) as err:
            raise ValueError(f"entry {e.name} ({e.source}): {err}") from None


def _env_kwargs(policy, scenario):
    """obs_max_degree for an RL layout, or None if the policy cannot act on this scenario."""
    if not hasattr(policy, "obs_max_degree"):
        return {}
    try:
        return {"obs_max_degree": policy.obs_max_degree(scenario)}
    except ValueError:
        return None


def run_job(job: Job) -> dict:
    """Evaluate one entry on one scenario: rows of per-episode metrics (an RL entry's rows: every
    training seed's checkpoint on every episode, ``train_seed`` naming it) and a mean curve."""
    entry, scenario, seeds = job.entry, job.scenario, list(job.seeds)
    if entry.kind == "rl":
        import torch

        torch.set_num_threads(1)
    base = {"entry": entry.name, "kind": entry.kind, "scenario": scenario.name, "track": job.track}
    rows, curves, audits = [], [], []
    for make in entry.factories():
        policy = make()
        kwargs = _env_kwargs(policy, scenario)
        if kwargs is None:
            continue
        # checked, not trusted: follower i's actions must not move when follower j's observations do
        audits.append(audit_decentralisation(make, scenario, env_kwargs=kwargs).as_dict())
        env = VectorBearingEnv(scenario, num_worlds=len(seeds), **kwargs)
        r = rollout(policy, env, seed=seeds, record_every=max(1, scenario.max_cycles // 3000))
        run = {"train_seed": policy.config.get("seed")} if entry.kind == "rl" else {}
        rows += [{**base, "seed": s, **run, **m} for s, m in zip(seeds, episode_metrics(r))]
        idx = np.unique(np.linspace(0, len(r.t) - 1, CURVE_POINTS).astype(int))
        curves.append((r.t[idx], r.position_error[idx].max(axis=2).mean(axis=1)))
    if not rows:
        return {**base, "applicable": False, "rows": [], "curve": None}
    base["audit"] = next((a for a in audits if not a["decentralised"]), audits[0])
    curve = {"t": curves[0][0].tolist(), "position_error": np.mean([c[1] for c in curves], axis=0).tolist()}
    return {**base, "applicable": True, "rows": rows, "curve": curve}


def _exit_with_parent(parent: int, every: float = 1.0) -> None:
    """A daemon thread that ends this worker when the process that spawned it is gone (a SIGKILLed
    leaderboard would otherwise leave its pool, and so the resource tracker, running)."""
    import threading
    import time

    def watch():
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def _init_worker(modules=(), parent: int | None = None):
    """One thread per worker process (the pool already spreads jobs over the cores); exit with the
    parent; import the user's plugin modules so their baselines resolve by name."""
    import importlib

    import numba

    if parent is not None:
        _exit_with_parent(parent)
    numba.set_num_threads(1)
    for m in modules:
        importlib.import_module(m)


def jobs_for(entries: list[Entry], suite: str = "default", split: str = "test",
             seeds_per_scenario: int | None = None) -> list[Job]:
    items = suite_items(suite, split)
    built = [make_scenario(it.name) for it in items]
    return [Job(e, s, it.track or "other", it.seeds[:seeds_per_scenario] if seeds_per_scenario else it.seeds)
            for e in entries for it, s in zip(items, built)]


def run(entries: list[Entry], suite: str = "default", split: str = "test", workers: int | None = None,
        seeds_per_scenario: int | None = None, progress: bool = True, imports=(), executor: str = "local",
        address: str | None = None, shards=None) -> list[dict]:
    """Every entry on every scenario of the suite's split (every entry is loaded once first: see
    :func:`validate`); see :func:`run_jobs` for ``executor``, ``address`` and ``shards``."""
    validate(entries)
    return run_jobs(jobs_for(entries, suite, split, seeds_per_scenario), workers, progress, imports,
                    desc=f"{suite} suite", executor=executor, address=address, shards=shards)


EXECUTORS = ("local", "ray")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the package sources and the shipped tuned gains: a shard from other code never matches."""
    from bearing_env._numba_cache import _source_hash

    from baselines import TUNED_DIR

    h = hashlib.sha256(_source_hash().encode())
    for f in sorted(TUNED_DIR.glob("*.json")):
        h.update(f.read_bytes())
    return h.hexdigest()


def job_key(job: Job) -> str:
    """The shard name of a job: the entry, every field of the scenario, the track, the seeds, the
    code version and, for a checkpoint, the checkpoint's bytes (a value whose repr is not stable,
    such as a user's leader-velocity function, only ever makes a shard miss, never match wrongly)."""
    fields = tuple((f.name, getattr(job.scenario, f.name)) for f in dataclasses.fields(job.scenario))
    h = hashlib.sha256(repr((job.entry, fields, job.track, tuple(job.seeds))).encode())
    h.update(code_version().encode())
    if job.entry.kind == "rl":
        for c in job.entry.checkpoints():
            h.update(c.read_bytes())
            h.update(c.with_suffix(".json").read_bytes())
    return h.hexdigest()[:24]


def _ray_job(job: Job, imports=()) -> dict:
    """run_job inside a Ray worker (one numba thread, the user's plugin modules imported)."""
    _init_worker(imports)
    return run_job(job)


def run_jobs(jobs: list[Job], workers: int | None = None, progress: bool = True, imports=(),
             desc: str = "jobs", executor: str = "local", address: str | None = None, shards=None) -> list[dict]:
    """run_job for every job, results in job order.

    ``executor="local"``: ``workers`` spawned processes (1: in this one). ``executor="ray"``: Ray
    tasks, on a local Ray with ``workers`` CPUs or on the cluster at ``address`` (``ray.init``'s).
    With ``shards`` (a folder), each finished job is written there as one JSON file named by
    :func:`job_key`, and jobs whose shard exists are not run again: an interrupted sweep resumes
    where it stopped, on either executor, with the same numbers."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {EXECUTORS}")
    results: list[dict | None] = [None] * len(jobs)
    keys = [job_key(j) for j in jobs] if shards is not None else None
    if shards is not None:
        shards = Path(shards)
        shards.mkdir(parents=True, exist_ok=True)
        for i, k in enumerate(keys):
            f = shards / f"{k}.json"
            if f.exists():
                results[i] = json.loads(f.read_text())
    todo = [(i, j) for i, j in enumerate(jobs) if results[i] is None]
    workers = workers or min(max(len(todo), 1), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc, unit="job")

    def finished(i: int, res: dict) -> None:
        results[i] = res
        if shards is not None:
            write_json(shards / f"{keys[i]}.json", res)
        if bar is not None:
            bar.update(1)

    if executor == "ray":
        _run_on_ray(todo, workers, address, imports, finished)
    elif workers <= 1:
        for i, j in todo:
            finished(i, run_job(j))
    else:
        # spawn, not fork: the parent may already run numba's OpenMP threads, which do not survive a fork
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=_init_worker, initargs=(tuple(imports), os.getpid())) as pool:
            for (i, _), res in zip(todo, pool.map(run_job, [j for _, j in todo])):
                finished(i, res)
    if bar is not None:
        bar.close()
    return results


def _run_on_ray(todo, workers: int, address: str | None, imports, finished) -> None:
    from bearing_env.integrations.ray import ray_session

    with ray_session(address, workers) as ray:
        task = ray.remote(num_cpus=1)(_ray_job)
        pending = {task.remote(j, tuple(imports)): i for i, j in todo}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                finished(pending.pop(ref), ray.get(ref))


__all__ = ["EXECUTORS", "Entry", "Job", "KINDS", "analytic_entries", "code_version", "entries_from", "job_key",
           "jobs_for", "rl_entries", "run", "run_job", "run_jobs", "validate"]

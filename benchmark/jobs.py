"""Stage 2 of the pipeline, jobs: every entry on every scenario of a suite's split. Scenarios are
built here, once, in the parent process, so a scenario registered by a plugin travels with its job;
a job's key names its result (the resumable shards of :mod:`benchmark.execute`)."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from dataclasses import dataclass

import numpy as np

from bearing_env.io import LARGE_FILE, read_bounded
from bearing_env.registry import members, rate_of
from bearing_env.registry import suite as suite_items
from bearing_env.scenarios import Scenario

from .entries import Entry


@dataclass(frozen=True)
class Job:
    """One entry on one scenario's seeds, ranked on ``track``; ``group`` names the registered scenario
    a job belongs to (a distribution's name for one of its formations; default the scenario's)."""

    entry: Entry
    scenario: Scenario
    track: str
    seeds: tuple[int, ...]
    group: str = ""
    refined: bool = False  # the step-halving check: the scenario at half its control period (not ranked)
    replay: bool = False  # an episode the HTML page replays (every agent's position recorded; not scored)

    @property
    def label(self) -> str:
        """The registered scenario the job's rows count for."""
        return self.group or self.scenario.name

    @property
    def cost(self) -> int:
        """A rough work estimate (physics steps × followers × episodes × training runs), for scheduling
        the longest jobs first; results never depend on it."""
        s = self.scenario
        runs = len(self.entry.checkpoints()) if self.entry.kind == "rl" else 1
        return s.max_cycles * s.substeps * s.n_f * len(self.seeds) * runs


SECOND_DRAW = 1_000_000  # added to every test seed for the second draw: seeds 2_000_000 and up, used nowhere else
PRIVATE_BASE = 1 << 32  # private draws shift every test seed by PRIVATE_BASE + a secret below 2**40: disjoint from the
#                          registered seeds and the second draw, unknown to anyone until the run has ended
PRIVATE_EPISODES = 20  # formations per distribution (episodes per scenario) of the private draw


def private_offset(secret: int) -> int:
    """The seed offset of the private draw ``secret`` (0 <= secret < 2**40)."""
    if not 0 <= int(secret) < 1 << 40:
        raise ValueError(f"private seed {secret} outside 0..2**40-1")
    return PRIVATE_BASE + int(secret)


FORMATIONS = 50  # formations per distribution a leaderboard runs (each one episode): 100 per track
TRACK_KINDS = {"faithful": ("analytic", "external")}  # the continuous-time track: scripted entries (RL decides
#                                                       every 0.05 s, sampled time by construction)
CHECKED_TRACKS = ("faithful",)  # tracks whose jobs also run at half the step (the step-halving check)
STEP_CHECK_SEEDS = 3  # a board's step-halving check: each checked job's first seeds (None: every seed)


def refined(job: Job, seeds: int | None = None) -> Job:
    """The job at half its control period (physics step halved too) on its first ``seeds`` seeds
    (None: all): the step-halving check."""
    s = job.scenario
    return dataclasses.replace(
        job, scenario=s.replace(control_dt=s.control_dt / 2), seeds=job.seeds[:seeds], refined=True
    )


def jobs_for(
    entries: list[Entry],
    suite: str = "default",
    split: str = "test",
    seeds_per_scenario: int | None = None,
    draw: int = 0,
    formations: int | None = FORMATIONS,
    check_seeds: int | None = STEP_CHECK_SEEDS,
    offset: int = 0,
) -> list[Job]:
    """Entries × the suite query's scenarios of ``split``: a scenario on its first ``seeds_per_scenario``
    seeds, a distribution as one job per formation (its first ``formations``); ``draw`` 1 shifts every
    seed by SECOND_DRAW: as many episodes (and formations), disjoint from the registered ones; with an
    ``offset`` the seeds are ``offset``, ``offset + 1``, ... as many as asked (the private draw:
    :func:`private_offset`), however many the registration lists. A track
    in TRACK_KINDS runs those entry kinds only; every job of CHECKED_TRACKS runs its first ``check_seeds``
    seeds (None: every seed, 0: none) a second time at half the step (:func:`refined`), for the
    step-halving check, not for the ranking."""
    built = []
    for it in suite_items(suite, split):
        limit = formations if it.distribution is not None else seeds_per_scenario
        seeds = tuple(offset + k for k in range(limit or len(it.seeds))) if offset else it.seeds
        shifted = dataclasses.replace(it, seeds=tuple(s + draw * SECOND_DRAW for s in seeds))
        built += [(it, scenario, seeds) for _, scenario, seeds in members(shifted, limit)]
    jobs = [
        Job(e, s, it.track or "other", seeds, it.name)
        for e in entries
        for it, s, seeds in built
        if e.kind in TRACK_KINDS.get(it.track or "", (e.kind,))
    ]
    return jobs + [refined(j, check_seeds) for j in jobs if check_seeds != 0 and j.track in CHECKED_TRACKS]


def scenario_cards(jobs) -> dict[str, dict]:
    """Per registered scenario of ``jobs``: size, rate, conditioning, the
    certificate (paper gains, Θ̂(0) = 0) and whether its seeds are distinct episodes; for a
    distribution, the ranges over its formations (one episode each) and its declaration."""
    from bearing_env.certify import certified_fraction
    from bearing_env.core.geometry import lambda_min_Bff
    from bearing_env.registry import SCENARIOS

    groups: dict[str, dict] = {}
    for job in (j for j in jobs if not j.refined):
        groups.setdefault(job.label, {"track": job.track, "scenarios": {}})["scenarios"].setdefault(
            job.scenario.name, (job.scenario, job.seeds)
        )
    cards = {}
    for label, g in groups.items():
        members = list(g["scenarios"].values())
        s, seeds = members[0]
        card = {
            "track": g["track"],
            "d": s.d,
            "model": s.model.name,
            "control_hz": 1 / s.control_dt,
            "rate": rate_of(s),
        }
        dist = SCENARIOS.get(label).distribution if label in SCENARIOS else None
        if dist is not None:
            lam = [lambda_min_Bff(m.p_star_array, m.edges, m.n_l) for m, _ in members]
            cards[label] = card | {
                "n_f": [min(m.n_f for m, _ in members), max(m.n_f for m, _ in members)],
                "lambda_min_Bff": [float(min(lam)), float(np.median(lam))],
                "formations": len(members),
                "distinct_episodes": True,
                "seeds": len(members),
                "distribution": dist.describe(),
            }
            continue
        cert = certified_fraction(s)
        noisy = s.bearing_noise > 0 or s.rate_noise > 0
        cards[label] = card | {
            "n_f": s.n_f,
            "lambda_min_Bff": cert.lambda_min_Bff,
            "mu_bar": cert.mu_bar,
            "certified_fraction": cert.fraction,
            "certified_starts": cert.starts,
            "distinct_episodes": cert.distinct or noisy,
            "seeds": len(seeds),
        }
    return cards


def fixed_episodes(cards: dict) -> set[str]:
    """The scenarios whose seeds are one episode repeated (aggregate counts each once)."""
    return {name for name, c in cards.items() if not c["distinct_episodes"]}


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the package sources and the shipped tuned gains: a shard from other code never matches."""
    from baselines import TUNED_DIR
    from bearing_env._numba_cache import _source_hash

    h = hashlib.sha256(_source_hash(("bearing_env", "baselines", "agents", "benchmark"), kernels_only=False).encode())
    for f in sorted(TUNED_DIR.glob("*.json")):
        h.update(f.read_bytes())
    return h.hexdigest()


def _module_sources(name: str) -> bytes:
    """The source bytes of module ``name`` (all of its package, for a package), found without importing
    it; empty if it cannot be found."""
    import importlib.util
    from pathlib import Path

    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return b""
    if spec is None or not spec.origin or not Path(spec.origin).is_file():
        return b""
    origin = Path(spec.origin)
    files = sorted(origin.parent.rglob("*.py")) if origin.name == "__init__.py" else [origin]
    return b"".join(f.as_posix().encode() + f.read_bytes() for f in files)


@functools.lru_cache(maxsize=1)
def installed_versions() -> str:
    """Every installed distribution and its version: what a foreign entry's imports may be."""
    from importlib.metadata import distributions

    return repr(sorted((d.metadata["Name"] or "", d.version) for d in distributions()))


def job_key(job: Job) -> str:
    """The shard name of a job: the entry, every field of the scenario, the track, the seeds, the
    code version and, for a checkpoint, the checkpoint's bytes; for code the project does not ship, the
    sources of its module and of the plugin modules it imports, and the installed packages' versions
    (a value whose repr is not stable, such as a user's leader-velocity function, only ever makes a
    shard miss, never match wrongly)."""
    fields = tuple((f.name, getattr(job.scenario, f.name)) for f in dataclasses.fields(job.scenario))
    h = hashlib.sha256(
        repr(
            (job.entry, fields, job.track, tuple(job.seeds), job.label, job.refined)
            + (("replay",) if job.replay else ())
        ).encode()
    )
    h.update(code_version().encode())
    if job.entry.kind == "rl":
        from agents import foreign

        for c in job.entry.checkpoints():
            for f in foreign.files(c) if foreign.is_foreign(c) else (c, c.with_suffix(".json")):
                h.update(read_bounded(f, LARGE_FILE, "checkpoint"))
    if job.entry.kind == "external":
        for module in (job.entry.source.partition(":")[0], *job.entry.imports):
            h.update(_module_sources(module))
        h.update(installed_versions().encode())
    return h.hexdigest()[:24]


__all__ = [
    "CHECKED_TRACKS",
    "STEP_CHECK_SEEDS",
    "FORMATIONS",
    "Job",
    "PRIVATE_BASE",
    "PRIVATE_EPISODES",
    "SECOND_DRAW",
    "TRACK_KINDS",
    "code_version",
    "fixed_episodes",
    "job_key",
    "jobs_for",
    "private_offset",
    "refined",
    "scenario_cards",
]

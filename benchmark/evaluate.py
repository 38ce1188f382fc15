"""Stage 3 of the pipeline, evaluate: one job (an entry on a scenario's seeds) is audited, rolled
out and scored by :mod:`bearing_env.scoring` (what counts as success, failure and the ranking
metric, re-exported here for the later stages); a replay job (``Job.replay``) is rolled out with every
agent's position recorded, for the HTML page. Imports ``bearing_env`` only.
"""

from __future__ import annotations

from typing import TypedDict, cast

import numpy as np

from bearing_env import VectorBearingEnv
from bearing_env.audit import Shadowed, audit_decentralisation
from bearing_env.policy import PolicyRefused
from bearing_env.rollout import rollout
from bearing_env.scoring import (
    FAILED_RMS,
    FAILURES,
    METRICS,
    PRIMARY,
    SETTLING_THRESHOLD,
    SUCCESS_THRESHOLD,
    EpisodeMetrics,
    episode_metrics,
    failed,
    log_rms,
    log_rms_error,
    rms,
    row_failed,
    settling_time,
    succeeded,
)

CURVE_POINTS = 300  # samples of the mean error curve a job returns
REPLAY_FRAMES = 240  # frames of a replay job's episode
AUDIT_STEPS = 20  # steps of the side-episode audit of the project's own entries (foreign ones: audited
#                             on their scored episodes)


class _Episode(EpisodeMetrics):
    entry: str
    kind: str
    scenario: str
    track: str
    seed: int


class EpisodeRow(_Episode, total=False):
    """One scored episode, the unit every later stage counts once: whose (``entry``, its ``kind``), where
    (the registered ``scenario`` it counts for, its ``track``, the episode's ``seed``), its metrics; an RL
    entry's ``train_seed``, and ``refined`` on the step-halving check's rows (not ranked)."""

    train_seed: int | None
    refined: bool


class JobResult(TypedDict, total=False):
    """What :func:`evaluate` returns for one job: its rows, whether the entry could act there, the audit, the
    mean error curve; a residual's base and base-law runs; a replay job's ``replay`` only."""

    entry: str
    kind: str
    scenario: str
    track: str
    refined: bool
    applicable: bool
    rows: list[EpisodeRow]
    audit: dict
    curve: dict | None
    residual_of: str
    base_law_runs: list
    base_as_trained: bool
    replay: dict | None


def env_kwargs(policy, scenario) -> dict | None:
    """The env options a policy needs on ``scenario`` (an RL layout's ``obs_max_degree``), or None
    if it cannot act there."""
    if not hasattr(policy, "obs_max_degree"):
        return {}
    try:
        return {"obs_max_degree": policy.obs_max_degree(scenario)}
    except ValueError:
        return None


def policy_and_env(make, scenario, num_worlds: int = 1, **options):
    """(the policy ``make()`` builds, the env it acts in on ``scenario`` with ``num_worlds`` worlds and the env
    ``options``), or None if it cannot act there: how every caller (a job, a replay, ``bearing rollout``)
    builds an entry's policy and its env."""
    policy = make()
    kwargs = env_kwargs(policy, scenario)
    if kwargs is None:
        getattr(policy, "close", lambda: None)()
        return None
    return policy, VectorBearingEnv(scenario, num_worlds=num_worlds, **kwargs, **options)


def first_policy_and_env(entry, scenario, **options):
    """:func:`policy_and_env` of the entry's first factory (an RL entry: the lowest training seed) whose policy
    can act on ``scenario``, or None if none can."""
    return next((b for make in entry.factories() if (b := policy_and_env(make, scenario, **options)) is not None), None)


def mean_curve(curves: list[tuple[np.ndarray, np.ndarray]]) -> dict:
    """The mean of (t, error) curves, one per training run: on the longest run's times, each curve
    holding its last value after its episodes ended (their worlds stay frozen)."""
    t = max((c[0] for c in curves), key=len)
    mean = np.mean(
        [c[1] if len(c[0]) == len(t) and np.array_equal(c[0], t) else np.interp(t, c[0], c[1]) for c in curves], axis=0
    )
    return {"t": t.tolist(), "position_error": mean.tolist()}


def evaluate(job) -> JobResult:
    """Audit and roll out one job (``benchmark.jobs.Job``): rows of per-episode metrics (an RL
    entry's rows: every training seed's checkpoint on every episode, ``train_seed`` naming it), the
    audit, and a mean error curve. Deterministic: the result depends on the job only."""
    entry, scenario, seeds = job.entry, job.scenario, list(job.seeds)
    if job.replay:
        return replay(job)
    if entry.kind == "rl":
        import torch

        torch.set_num_threads(1)
    base = {
        "entry": entry.name,
        "kind": entry.kind,
        "scenario": job.label,
        "track": job.track,
        **({"refined": True} if job.refined else {}),
    }
    rows, curves, audits, base_law = [], [], [], []
    residual_of, stale = None, False
    foreign = entry.kind == "external"  # one follower per sandboxed process (benchmark.harness), audited in play
    for make in entry.factories():
        built = policy_and_env(make, scenario, len(seeds))
        if built is None:
            continue
        policy, env = built
        every = max(1, scenario.max_cycles // 3000)
        # checked, not trusted: follower i's actions must not move when follower j's observations do
        if foreign:  # on the scored episodes themselves: nothing to tell the audit from the score by
            played = Shadowed(policy, make(), seed=seeds[0])
            for p in (played.truth, played.shadow):
                p.job_budget = p.budget(env.max_cycles)
            try:
                r = rollout(played, env, seed=seeds, record_every=every)
            except PolicyRefused as e:
                return _result(
                    base,
                    applicable=False,
                    rows=[],
                    curve=None,
                    audit=played.audit().as_dict()
                    | {"decentralised": False, "refused": str(e), "isolation": policy.isolation},
                )
            finally:
                played.close()
            audits.append(played.audit().as_dict() | {"isolation": policy.isolation, "on": "scored episodes"})
        else:
            audit = audit_decentralisation(make, scenario, steps=AUDIT_STEPS, env_kwargs=env_kwargs(policy, scenario))
            audits.append(audit.as_dict() | {"on": f"side episode, {AUDIT_STEPS} steps"})
            r = rollout(policy, env, seed=seeds, record_every=every)
        run = {"train_seed": policy.config.get("seed")} if entry.kind == "rl" else {}
        if entry.kind == "rl" and policy.config.get("base"):  # a residual: on its base, from a zero correction
            from baselines import tuned_gains

            residual_of = policy.config["base"]
            recorded = policy.config.get("base_gains")
            stale |= bool(recorded) and recorded != tuned_gains(residual_of)  # trained on other gains than the board's
            if policy.config.get("timesteps") == 0:  # selected at its initialisation: exactly its base's law
                base_law.append(policy.config.get("seed"))
        rows += [{**base, "seed": s, **run, **m} for s, m in zip(seeds, episode_metrics(r))]
        idx = np.unique(np.linspace(0, len(r.t) - 1, CURVE_POINTS).astype(int))
        curves.append((r.t[idx], r.position_error[idx].max(axis=2).mean(axis=1)))
    if not rows:
        return _result(base, applicable=False, rows=[], curve=None)
    base["audit"] = next((a for a in audits if not a["decentralised"]), audits[0])
    if residual_of:
        base |= {"residual_of": residual_of, "base_law_runs": base_law, "base_as_trained": stale}
    return _result(base, applicable=True, rows=rows, curve=mean_curve(curves))


def _result(base: dict, **fields) -> JobResult:
    return cast(JobResult, {**base, **fields})


def replay(job) -> JobResult:
    """A replay job: the entry's first policy that can act on the job's scenario, rolled out from its first
    seed with every agent's position recorded; ``{"replay": replay_record(...)}`` (None if none can act)."""
    s, seed = job.scenario, job.seeds[0]
    built = first_policy_and_env(job.entry, s)
    if built is None:
        return {"replay": None}
    policy, env = built
    try:
        r = rollout(policy, env, seed=[seed], record_every=max(1, s.max_cycles // REPLAY_FRAMES))
    finally:
        getattr(policy, "close", lambda: None)()
    return {"replay": replay_record(job.track, job.entry.name, s.name, seed, r, s.n_l, s.edges)}


def replay_record(track: str, entry: str, scenario, seed: int, r, n_l: int, edges) -> dict:
    """What the page draws of one episode (a Rollout ``r`` of one world): REPLAY_FRAMES frames of
    every agent's position and target (x, y), the worst follower's error, the graph, the outcome."""
    idx = np.unique(np.linspace(0, len(r.t) - 1, REPLAY_FRAMES).astype(int))
    p, target = r.p[idx, 0, :, :2], r.target[idx, 0, :, :2]
    both = np.concatenate([p.reshape(-1, 2), target[:, n_l:].reshape(-1, 2)])
    lo, hi = both.min(axis=0), both.max(axis=0)
    pad = 0.08 * max(float(np.max(hi - lo)), 1e-3)
    return {
        "track": track,
        "entry": entry,
        "scenario": scenario,
        "seed": int(seed),
        "outcome": r.outcome(0),
        "t": np.round(r.t[idx], 4).tolist(),
        "p": np.round(p, 4).tolist(),
        "target": np.round(target, 4).tolist(),
        "error": np.round(r.position_error[idx, 0].max(axis=1), 6).tolist(),
        "n_l": int(n_l),
        "edges": [[int(i), int(j)] for i, j in edges],
        "box": [float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad)],
    }


__all__ = [
    "AUDIT_STEPS",
    "CURVE_POINTS",
    "EpisodeMetrics",
    "EpisodeRow",
    "JobResult",
    "FAILED_RMS",
    "FAILURES",
    "METRICS",
    "PRIMARY",
    "REPLAY_FRAMES",
    "SETTLING_THRESHOLD",
    "SUCCESS_THRESHOLD",
    "env_kwargs",
    "episode_metrics",
    "evaluate",
    "failed",
    "first_policy_and_env",
    "log_rms",
    "log_rms_error",
    "mean_curve",
    "policy_and_env",
    "replay",
    "replay_record",
    "rms",
    "row_failed",
    "settling_time",
    "succeeded",
]

"""Stage 3 of the pipeline, evaluate: one job (an entry on a scenario's seeds) is audited, rolled
out and scored. The one home of what counts as success, failure and the ranking metric.

Scoring (docs/spec.md §7), per episode, worst follower for errors, mean over followers for effort:

- success: final position error < :data:`SUCCESS_THRESHOLD`, no collision, no divergence;
- failure: a collided or diverged episode; in :func:`log_rms_error` it counts as :data:`FAILED_RMS`;
- :data:`PRIMARY`: the metric every ranking, tuning and checkpoint selection uses (RMS position error;
  tuning and selection minimise its mean log10, :func:`log_rms_error`).

This module imports ``bearing_env`` only, so ``agents`` (checkpoint selection) and ``benchmark.tune``
score episodes with the same functions as the leaderboard.
"""
from __future__ import annotations

import numpy as np

from bearing_env import VectorBearingEnv
from bearing_env.audit import Shadowed, audit_decentralisation
from bearing_env.policy import PolicyRefused
from bearing_env.rollout import SUCCESS_THRESHOLD, Rollout, rollout

SETTLING_THRESHOLD = 0.05   # m: position error below which a follower counts as settled
FAILED_RMS = 10.0           # m: the RMS error a collided or diverged episode counts as in log_rms_error
PRIMARY = "rms_position_error"
FAILURES = ("collision", "diverged")
CURVE_POINTS = 300          # samples of the mean error curve a job returns
AUDIT_STEPS = 20            # steps of the side-episode audit of the project's own entries (foreign ones: audited
#                             on their scored episodes)

METRICS = ("rms_position_error", "final_position_error", "max_position_error_last_half", "rms_velocity_error",
           "final_velocity_error", "rms_bearing_error", "settling_time", "control_effort", "chattering",
           "min_distance", "collided", "diverged", "success")


def rms(x: np.ndarray, axis: int = 0) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def settling_time(t: np.ndarray, err: np.ndarray, threshold: float = SETTLING_THRESHOLD) -> np.ndarray:
    """First time after which err (T, ...) stays below threshold; inf if it never settles."""
    above = err >= threshold
    last_above = np.where(above.any(axis=0), len(t) - 1 - np.argmax(above[::-1], axis=0), -1)
    out = np.full(err.shape[1:], np.inf)
    settled = last_above < len(t) - 1
    out[settled] = t[last_above[settled] + 1]
    return out


def failed(r: Rollout) -> np.ndarray:
    """(B,) whether each episode collided or diverged."""
    return np.isin(r.reason, FAILURES)


def succeeded(r: Rollout) -> np.ndarray:
    """(B,) final worst-follower position error below SUCCESS_THRESHOLD and no failure."""
    return (r.position_error[-1].max(axis=1) < SUCCESS_THRESHOLD) & ~failed(r)


def log_rms(err, failure) -> np.ndarray:
    """log10 of an RMS position error clipped to [1e-4, FAILED_RMS] m, a failure counting as FAILED_RMS."""
    return np.log10(np.where(failure, FAILED_RMS, np.clip(err, 1e-4, FAILED_RMS)))


def log_rms_error(r: Rollout) -> np.ndarray:
    """Per episode :func:`log_rms` of the worst follower's RMS position error: the objective of tuning,
    of RL checkpoint selection and of the leaderboard's paired comparisons."""
    return log_rms(rms(r.position_error).max(axis=1), failed(r))


def episode_metrics(r: Rollout) -> list[dict]:
    """One dict of :data:`METRICS` (plus steps and reason) per world of the Rollout ``r``."""
    half = len(r.t) // 2
    pos, vel, bear = r.position_error, r.velocity_error, r.bearing_error
    settle = settling_time(r.t, pos).max(axis=1)
    rows = []
    for b in range(pos.shape[1]):
        collided, diverged = r.reason[b] == "collision", r.reason[b] == "diverged"
        final = float(pos[-1, b].max())
        rows.append({
            "rms_position_error": float(rms(pos[:, b]).max()),
            "final_position_error": final,
            "max_position_error_last_half": float(pos[half:, b].max()),
            "rms_velocity_error": float(rms(vel[:, b]).max()),
            "final_velocity_error": float(vel[-1, b].max()),
            "rms_bearing_error": float(rms(bear[:, b]).max()),
            "settling_time": float(settle[b]),
            "control_effort": float(r.effort[b].mean()),
            "chattering": float(r.chattering[b].mean()),
            "min_distance": float(r.min_distance[:, b].min()),
            "collided": bool(collided), "diverged": bool(diverged),
            "success": bool(final < SUCCESS_THRESHOLD and not collided and not diverged),
            "steps": int(r.steps[b]), "reason": str(r.reason[b]),
        })
    return rows


def env_kwargs(policy, scenario) -> dict | None:
    """The env options a policy needs on ``scenario`` (an RL layout's ``obs_max_degree``), or None
    if it cannot act there."""
    if not hasattr(policy, "obs_max_degree"):
        return {}
    try:
        return {"obs_max_degree": policy.obs_max_degree(scenario)}
    except ValueError:
        return None


def mean_curve(curves: list[tuple[np.ndarray, np.ndarray]]) -> dict:
    """The mean of (t, error) curves, one per training run: on the longest run's times, each curve
    holding its last value after its episodes ended (their worlds stay frozen)."""
    t = max((c[0] for c in curves), key=len)
    mean = np.mean([c[1] if len(c[0]) == len(t) and np.array_equal(c[0], t) else np.interp(t, c[0], c[1])
                    for c in curves], axis=0)
    return {"t": t.tolist(), "position_error": mean.tolist()}


def evaluate(job) -> dict:
    """Audit and roll out one job (``benchmark.jobs.Job``): rows of per-episode metrics (an RL
    entry's rows: every training seed's checkpoint on every episode, ``train_seed`` naming it), the
    audit, and a mean error curve. Deterministic: the result depends on the job only."""
    entry, scenario, seeds = job.entry, job.scenario, list(job.seeds)
    if entry.kind == "rl":
        import torch

        torch.set_num_threads(1)
    base = {"entry": entry.name, "kind": entry.kind, "scenario": job.label, "track": job.track,
            **({"refined": True} if job.refined else {})}
    rows, curves, audits, base_law = [], [], [], []
    residual_of, stale = None, False
    foreign = entry.kind == "external"  # one follower per sandboxed process (benchmark.harness), audited in play
    for make in entry.factories():
        policy = make()
        kwargs = env_kwargs(policy, scenario)
        if kwargs is None:
            continue
        env = VectorBearingEnv(scenario, num_worlds=len(seeds), **kwargs)
        every = max(1, scenario.max_cycles // 3000)
        # checked, not trusted: follower i's actions must not move when follower j's observations do
        if foreign:  # on the scored episodes themselves: nothing to tell the audit from the score by
            played = Shadowed(policy, make(), seed=seeds[0])
            for p in (played.truth, played.shadow):
                p.job_budget = p.budget(env.max_cycles)
            try:
                r = rollout(played, env, seed=seeds, record_every=every)
            except PolicyRefused as e:
                return {**base, "applicable": False, "rows": [], "curve": None,
                        "audit": played.audit().as_dict() | {"decentralised": False, "refused": str(e),
                                                             "isolation": policy.isolation}}
            finally:
                played.close()
            audits.append(played.audit().as_dict() | {"isolation": policy.isolation, "on": "scored episodes"})
        else:
            audit = audit_decentralisation(make, scenario, steps=AUDIT_STEPS, env_kwargs=kwargs)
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
        return {**base, "applicable": False, "rows": [], "curve": None}
    base["audit"] = next((a for a in audits if not a["decentralised"]), audits[0])
    if residual_of:
        base |= {"residual_of": residual_of, "base_law_runs": base_law, "base_as_trained": stale}
    curve = mean_curve(curves)
    return {**base, "applicable": True, "rows": rows, "curve": curve}


__all__ = ["CURVE_POINTS", "FAILED_RMS", "FAILURES", "METRICS", "PRIMARY", "SETTLING_THRESHOLD", "SUCCESS_THRESHOLD",
           "env_kwargs", "episode_metrics", "evaluate", "failed", "log_rms", "log_rms_error", "mean_curve", "rms",
           "settling_time", "succeeded"]

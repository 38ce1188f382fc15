"""The decentralisation audit: a follower's action may depend on its own observation history only.

``Policy.act`` receives every follower's row of every world at once, so nothing in the interface
stops a submitted policy from coordinating through the batch (from all rows of a world the
distance between two followers is exact and a leader's position follows by triangulation). The
audit checks it instead of trusting it: two fresh copies of the policy act on the same closed-loop
episode, one on the true observations and one where, in world w, follower w's observation (every
entry but the neighbour mask) is perturbed from the first step on. Every other row — the other
followers of world w and all rows of the other worlds — must get bit-identical actions at every
step; one differing bit makes the entry centralised. Stateful policies (η, Θ̂, integrals, frame
stacks, LSTM state) are covered because the perturbation runs through the whole history.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .policy import spec_of


@dataclass(frozen=True)
class Audit:
    """Outcome of :func:`audit_decentralisation`."""

    decentralised: bool
    steps: int
    worst: float                     # largest |Δu| on a row that must not change
    first_violation: tuple | None    # (step, world, follower) of the first changed row

    def as_dict(self) -> dict:
        return {"decentralised": self.decentralised, "steps": self.steps, "worst": self.worst,
                "first_violation": self.first_violation}


def audit_decentralisation(make_policy, scenario, steps: int | None = 20, seed: int = 0, scale: float = 0.05,
                           env_kwargs=None) -> Audit:
    """Audit the policy ``make_policy()`` builds on ``scenario`` (see the module docstring) for
    ``steps`` control steps (None: the whole episode). ``make_policy`` is called twice: the two
    copies must not share state. Both are reset as a scored rollout resets a policy (a list of
    per-world seeds). ``env_kwargs`` are VectorBearingEnv's own options (obs_max_degree, reward,
    max_cycles). Copies with a ``close()`` method are closed afterwards."""
    from .registry import make_scenario
    from .vector import VectorBearingEnv

    scenario = make_scenario(scenario)
    n_f = scenario.n_f
    env = VectorBearingEnv(scenario, num_worlds=n_f, **(env_kwargs or {}))
    steps = env.max_cycles if steps is None else int(min(steps, env.max_cycles))
    truth, perturbed = make_policy(), make_policy()
    if truth is perturbed:
        raise ValueError("make_policy must build a fresh policy on each call")
    try:
        return _audit(truth, perturbed, env, steps, seed, scale)
    finally:
        for p in (truth, perturbed):
            if callable(getattr(p, "close", None)):
                p.close()


def _audit(truth, perturbed, env, steps: int, seed: int, scale: float) -> Audit:
    n_f = env.n_f
    seeds = [seed + w for w in range(n_f)]
    spec = spec_of(env)
    for p in (truth, perturbed):
        p.reset(spec, n_f, seeds)
    obs, _ = env.reset(seed=seeds)
    rng = np.random.default_rng(seed)
    mask = np.zeros(env.layout.size, dtype=bool)
    mask[[env.layout.slot(k).start for k in range(env.layout.max_degree)]] = True
    w = np.arange(n_f)
    keep = np.ones((n_f, n_f), dtype=bool)
    keep[w, w] = False                                     # rows allowed to change: (w, follower w)
    start = np.ones(n_f, dtype=bool)
    worst, first = 0.0, None
    for k in range(steps):
        noisy = obs.copy()
        noisy[w, w] += np.where(mask, 0.0, scale * rng.standard_normal((n_f, env.layout.size)))
        u = np.array(truth.act(obs, start), dtype=np.float64)  # copies: one array returned twice is no proof
        u_noisy = np.array(perturbed.act(noisy, start), dtype=np.float64)
        diff = np.abs(u - u_noisy).max(axis=-1)
        changed = (u != u_noisy).any(axis=-1) & keep
        if changed.any():
            worst = max(worst, float(diff[keep].max()))
            if first is None:
                ww, ii = np.argwhere(changed)[0]
                first = (k, int(ww), int(ii))
        start = np.zeros(n_f, dtype=bool)
        obs, _, term, trunc, _ = env.step(np.clip(u, -env.scenario.u_max, env.scenario.u_max))
        if np.any(term | trunc):
            steps = k + 1
            break
    return Audit(first is None, steps, worst, first)


__all__ = ["Audit", "audit_decentralisation"]

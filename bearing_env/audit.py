"""The decentralisation audit: a follower's action may depend on its own observation history only.

``Policy.act`` receives every follower's row of every world at once, so nothing in the interface
stops a submitted policy from coordinating through the batch (from all rows of a world the
distance between two followers is exact and a leader's position follows by triangulation). The
audit checks it instead of trusting it: two fresh copies of the policy act on the same closed-loop
episode, one on the true observations and one where, in world w, follower w mod n_f's observation
(every entry but the neighbour mask) is perturbed from the first step on (:class:`Shadowed`; the
leaderboard runs it on the scored episodes of code the project does not ship, and on a side episode
of n_f worlds for its own entries). Every other row — the other
followers of world w and all rows of the other worlds — must get bit-identical actions at every
step; one differing bit makes the entry centralised. Stateful policies (η, Θ̂, integrals, frame
stacks, LSTM state) are covered because the perturbation runs through the whole history.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np

from .policy import spec_of

_ORDER = random.SystemRandom()  # the order of the two copies' acts: not derived from anything a policy sees
AUDIT_SCALE = 0.05  # standard deviation of the perturbation added to the audited follower's observation


@dataclass(frozen=True)
class Audit:
    """Outcome of :func:`audit_decentralisation`."""

    decentralised: bool
    steps: int
    worst: float  # largest |Δu| on a row that must not change
    first_violation: tuple | None  # (step, world, follower) of the first changed row

    def as_dict(self) -> dict:
        return {
            "decentralised": self.decentralised,
            "steps": self.steps,
            "worst": self.worst,
            "first_violation": self.first_violation,
        }


def audit_decentralisation(
    make_policy, scenario, steps: int | None = 20, seed: int = 0, scale: float = AUDIT_SCALE, env_kwargs=None
) -> Audit:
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
    policy = Shadowed(make_policy(), make_policy(), seed, scale)
    try:
        return _audit(policy, env, steps, seed)
    finally:
        policy.close()


class Shadowed:
    """A policy that acts as ``truth`` and audits itself on the episode it plays: at every act, the
    fresh copy ``shadow`` acts on the same observations but with follower ``w % n_f``'s row of world
    w perturbed (every entry but the neighbour mask, from the first step on); every other row's
    action must be bit-identical. The episode, its seeds, its world count and its length are the
    scored job's own, so a policy has nothing to tell an audit from a scored run by. ``audit()``
    says what was seen so far."""

    def __init__(self, truth, shadow, seed: int = 0, scale: float = AUDIT_SCALE):
        if truth is shadow:
            raise ValueError("make_policy must build a fresh policy on each call (the audit needs two copies)")
        self.truth, self.shadow, self.scale, self._seed = truth, shadow, float(scale), seed
        self.steps, self.worst, self.first = 0, 0.0, None

    def reset(self, spec, num_worlds, seed=None) -> None:
        for p in (self.truth, self.shadow):
            p.reset(spec, num_worlds, seed)
        layout, self._n_f = spec.layout, spec.n_f
        self._mask = np.zeros(layout.size, dtype=bool)
        self._mask[[layout.slot(k).start for k in range(layout.max_degree)]] = True
        self._w = np.arange(num_worlds)
        self._keep = np.ones((num_worlds, spec.n_f), dtype=bool)
        self._keep[self._w, self._w % spec.n_f] = False  # rows allowed to change
        self._rng = np.random.default_rng(self._seed)
        self.steps, self.worst, self.first = 0, 0.0, None

    def act(self, obs, episode_start):
        noisy = np.array(obs, dtype=np.float64)
        rows = noisy[self._w, self._w % self._n_f]
        noisy[self._w, self._w % self._n_f] = rows + np.where(
            self._mask, 0.0, self.scale * self._rng.standard_normal(rows.shape)
        )
        # which copy acts first is a secret coin per step: a shadow follower cannot count on reading what its
        # truth twin left in shared state this step (copies: one array returned twice is no proof)
        if _ORDER.random() < 0.5:
            u = np.array(self.truth.act(obs, episode_start), dtype=np.float64)
            u_shadow = np.array(self.shadow.act(noisy, episode_start), dtype=np.float64)
        else:
            u_shadow = np.array(self.shadow.act(noisy, episode_start), dtype=np.float64)
            u = np.array(self.truth.act(obs, episode_start), dtype=np.float64)
        changed = (u != u_shadow).any(axis=-1) & self._keep
        if changed.any():
            self.worst = max(self.worst, float(np.abs(u - u_shadow).max(axis=-1)[changed].max()))
            if self.first is None:
                ww, ii = np.argwhere(changed)[0]
                self.first = (self.steps, int(ww), int(ii))
        self.steps += 1
        return u

    def audit(self) -> Audit:
        return Audit(self.first is None, self.steps, self.worst, self.first)

    def close(self) -> None:
        for p in (self.truth, self.shadow):
            if callable(getattr(p, "close", None)):
                p.close()


def _audit(policy: Shadowed, env, steps: int, seed: int) -> Audit:
    n_f = env.n_f
    seeds = [seed + w for w in range(n_f)]
    policy.reset(spec_of(env), n_f, seeds)
    obs, _ = env.reset(seed=seeds)
    start = np.ones(n_f, dtype=bool)
    for _ in range(steps):
        u = policy.act(obs, start)
        start = np.zeros(n_f, dtype=bool)
        obs, _, term, trunc, _ = env.step(np.clip(u, -env.scenario.u_max, env.scenario.u_max))
        if np.any(term | trunc):
            break
    return policy.audit()


__all__ = ["AUDIT_SCALE", "Audit", "Shadowed", "audit_decentralisation"]

"""Non-adaptive baselines: bearing PD u_i = k_p Σ(g_ij - g*_ij) + k_v Σ ġ_ij, and zero action."""
from __future__ import annotations

import numpy as np

from bearing_env.policy import PolicySpec


class BearingPD:
    """The bearing-only PD law without η, Θ̂ or sign terms: an ablation of what adaptation buys."""

    name = "pd"

    def __init__(self, k_p: float = 40.0, k_v: float = 30.0):
        self.k_p, self.k_v = float(k_p), float(k_v)
        self.spec: PolicySpec | None = None

    def reset(self, spec: PolicySpec, num_envs: int, seed: int | None = None) -> None:
        self.spec = spec

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        o = self.spec.layout.unpack(np.asarray(obs, dtype=np.float64))
        m = o.mask[..., None]
        return self.k_p * np.sum(m * (o.g - o.g_star), axis=-2) + self.k_v * np.sum(m * o.g_dot, axis=-2)


class ZeroPolicy:
    """u = 0: the floor every controller must beat."""

    name = "zero"

    def reset(self, spec: PolicySpec, num_envs: int, seed: int | None = None) -> None:
        self.spec = spec

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        return np.zeros((*np.shape(obs)[:-1], self.spec.d))

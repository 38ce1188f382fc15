"""Non-adaptive baselines: bearing PD u_i = k_p Σ(g_ij - g*_ij) + k_v Σ ġ_ij, and zero action."""
from __future__ import annotations

import numpy as np
from numba import njit

from bearing_env.policy import PolicySpec


@njit(cache=True, error_model="numpy")
def pd_law(obs, u, D, k_p, k_v):
    """u = k_p Σ_j (g_ij - g*_ij) + k_v Σ_j ġ_ij over the real neighbour slots."""
    B, n_f, _ = obs.shape
    d = u.shape[2]
    slot = 1 + 3 * d
    for b in range(B):
        for f in range(n_f):
            o = obs[b, f]
            for a in range(d):
                acc = 0.0
                for k in range(D):
                    base = k * slot
                    if o[base] != 0.0:
                        acc += k_p * (o[base + 1 + a] - o[base + 1 + 2 * d + a]) + k_v * o[base + 1 + d + a]
                u[b, f, a] = acc


@njit(cache=True, error_model="numpy")
def zero_law(obs, u):
    u[:] = 0.0


class _Memoryless:
    """Shared plumbing of memoryless compiled policies."""

    spec: PolicySpec | None = None

    def reset(self, spec: PolicySpec, num_envs: int, seed: int | None = None) -> None:
        self.spec = spec
        self._u = np.zeros((num_envs, spec.n_f, spec.d))

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_envs) before act()")
        fn, args = self.compiled(episode_start)
        fn(np.ascontiguousarray(obs, dtype=np.float64), self._u, *args)
        return self._u.copy()


class BearingPD(_Memoryless):
    """The bearing-only PD law without η, Θ̂ or sign terms: an ablation of what adaptation buys."""

    name = "pd"

    def __init__(self, k_p: float = 40.0, k_v: float = 30.0):
        self.k_p, self.k_v = float(k_p), float(k_v)

    def compiled(self, episode_start):
        return pd_law, (self.spec.layout.max_degree, self.k_p, self.k_v)


class ZeroPolicy(_Memoryless):
    """u = 0: the floor every controller must beat."""

    name = "zero"

    def compiled(self, episode_start):
        return zero_law, ()

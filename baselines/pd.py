"""Non-adaptive baselines: bearing PD u_i = k_p Σ(g_ij - g*_ij) + k_v Σ ġ_ij, and zero action."""
from __future__ import annotations

import numpy as np
from numba import njit

from bearing_env.core.sensing import slot_offsets
from bearing_env.paper import PAPER_GAINS, Gains
from bearing_env.policy import PolicySpec, check_observation


@njit(cache=True, error_model="numpy")
def pd_law(obs, u, D, k_p, k_v):
    """u = k_p Σ_j (g_ij - g*_ij) + k_v Σ_j ġ_ij over the real neighbour slots."""
    B, n_f, _ = obs.shape
    d = u.shape[2]
    for b in range(B):
        for f in range(n_f):
            o = obs[b, f]
            for a in range(d):
                acc = 0.0
                for k in range(D):
                    m, g, g_dot, g_star = slot_offsets(k, d)
                    if o[m] != 0.0:
                        acc += k_p * (o[g + a] - o[g_star + a]) + k_v * o[g_dot + a]
                u[b, f, a] = acc


@njit(cache=True, error_model="numpy")
def zero_law(obs, u):
    u[:] = 0.0


class _Memoryless:
    """Shared plumbing of memoryless compiled policies."""

    spec: PolicySpec | None = None

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None:
        self.spec = spec
        self._u = np.zeros((num_worlds, spec.n_f, spec.d))

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        obs = check_observation(obs, self.spec, self._u.shape[0])
        fn, args = self.compiled(episode_start)
        fn(obs, self._u, *args)
        return self._u.copy()


class BearingPD(_Memoryless):
    """The bearing-only PD law without η, Θ̂ or sign terms: an ablation of what adaptation buys.
    k_p and k_v default to the paper's (``gains``); keywords change them (``BearingPD(k_v=10)``)."""

    name = "pd"

    def __init__(self, gains: Gains = PAPER_GAINS, **gain_changes):
        self.gains = gains.replace(**gain_changes) if gain_changes else gains

    def compiled(self, episode_start):
        return pd_law, (self.spec.layout.max_degree, self.gains.k_p, self.gains.k_v)


class ZeroPolicy(_Memoryless):
    """u = 0: the floor every controller must beat."""

    name = "zero"

    def compiled(self, episode_start):
        return zero_law, ()

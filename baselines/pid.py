"""Bearing PID: the textbook rival of adaptation for an unknown constant load.

    ξ̇_i = Σ_j (g_ij - g*_ij)                                  (integral of the bearing error)
    u_i  = k_p Σ_j (g_ij - g*_ij) + k_v Σ_j ġ_ij + k_i ξ_i      with |k_i ξ_i| ≤ windup · u_max

Anti-windup by clamping: the integral force is kept within ``windup`` of the actuator bound per
component, and ξ advances by explicit Euler at the control period. Observations only; ξ is the
policy's memory, cleared where ``episode_start`` is true.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from bearing_env.core.sensing import bearing_sums
from bearing_env.core.step import env_step, fused_rollout
from bearing_env.paper import PAPER_GAINS, Gains
from bearing_env.policy import PolicySpec

from .base import CompiledPolicy


@njit(cache=True, error_model="numpy")
def pid_law(obs, u, xi, D, k_p, k_v, k_i, i_max, dt):
    """One step for every follower of every world: writes u, advances ξ in place."""
    B, n_f, _ = obs.shape
    d = u.shape[2]
    for b in range(B):
        for f in range(n_f):
            o = obs[b, f]
            for a in range(d):
                e, rate = bearing_sums(o, D, d, a)
                u[b, f, a] = k_p * e + k_v * rate + k_i * xi[b, f, a]
                if k_i > 0.0:  # clamped integration (anti-windup)
                    nxt = xi[b, f, a] + dt * e
                    xi[b, f, a] = min(max(nxt, -i_max / k_i), i_max / k_i)


@njit(cache=True, error_model="numpy", _nrt=False)
def pid_rollout(args):  # the fused rollout of pid_law, cached on disk (baselines.base.CompiledPolicy)
    return fused_rollout(pid_law, env_step, args)


PD_SPACE = {"k_p": (2.0, 200.0), "k_v": (0.5, 100.0)}   # bearing tune: gain -> (low, high), log-uniform
PID_SPACE = PD_SPACE | {"k_i": (0.1, 100.0)}


class BearingPID(CompiledPolicy):
    """Bearing PD plus a clamped integral of the bearing error; k_p and k_v default to the paper's
    gains, ``k_i`` to 10 (``bearing tune`` chooses all three on the train split)."""

    name = "pid"
    law, rollout_driver = pid_law, staticmethod(pid_rollout)

    def __init__(self, gains: Gains = PAPER_GAINS, *, k_i: float = 10.0, windup: float = 0.5, **gain_changes):
        for key, val in dict(k_i=k_i, windup=windup).items():
            if isinstance(val, bool) or not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{key} must be finite and >= 0, got {val}")
        self.gains = gains.replace(**gain_changes) if gain_changes else gains
        self.k_i, self.windup = float(k_i), float(windup)

    def reset_memory(self, spec: PolicySpec, num_worlds: int) -> None:
        self.xi = np.zeros((num_worlds, spec.n_f, spec.d))

    def compiled(self, episode_start: np.ndarray):
        """(kernel, args) for the compiled loop; clears ξ where ``episode_start`` is true."""
        self.xi[np.asarray(episode_start, dtype=bool)] = 0.0
        return pid_law, (self.xi, self.spec.layout.max_degree, self.gains.k_p, self.gains.k_v, self.k_i,
                         self.windup * self.spec.u_max, float(self.spec.control_dt))

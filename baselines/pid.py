"""Bearing PID: the textbook rival of adaptation for an unknown constant load.

    s_i  = Σ_j (g_ij - g*_ij)                                     (the summed bearing error)
    ξ̇_i = s_i,  or  ξ̇_i = ε s_i / (ε² + ‖s_i‖²) with ``gated``   (eq. integral / eq. gated integral)
    u_i  = k_p s_i + k_v Σ_j ġ_ij + k_i ξ_i - k_w v_i             with |k_i ξ_i| ≤ windup · u_max

The gated integral is the memory of the from-scratch RL policy (``agents.features``): it integrates
near the target only (conditional integration: the approach winds nothing up). Anti-windup by
clamping: the integral force is kept within ``windup`` of the actuator bound per component, and ξ
advances by explicit Euler at the control period. k_w feeds back the follower's own velocity v_i (an
observation like the rest; 0 by default, the paper's law has none). ξ is the policy's memory, cleared
where ``episode_start`` is true.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bearing_env.core.sensing import bearing_sums, own_offsets
from bearing_env.core.step import env_step, fused_rollout
from bearing_env.paper import PAPER_GAINS, Gains
from bearing_env.policy import PolicySpec

from .base import CompiledPolicy

GATE_EPS = 0.02  # rad-ish: the gated integral's ε (its weight is 1/(2ε) at ‖s‖ = ε), the RL memory's too


@njit(cache=True, inline="always", error_model="numpy")
def gate_weight(sq, eps, gated):
    """The integral's weight at ‖s‖² = sq: 1 (eq. integral) or ε / (ε² + ‖s‖²) (eq. gated integral)."""
    return eps / (eps * eps + sq) if gated else 1.0


@njit(cache=True, inline="always", error_model="numpy")
def clamped(z, step, limit):
    """clip(z + step, ±limit): one component of the integral's Euler step (anti-windup)."""
    return min(max(z + step, -limit), limit)


@njit(cache=True, error_model="numpy")
def integrate(z, s, period, eps, limit, gated):
    """z ← clip(z + Δ w s, ±Z) in place for each row of z and s (rows, d), w = :func:`gate_weight`:
    s is a follower's summed bearing error Σ_j e_ij."""
    for r in range(z.shape[0]):
        sq = 0.0
        for c in range(z.shape[1]):
            sq += s[r, c] * s[r, c]
        w = gate_weight(sq, eps, gated)
        for c in range(z.shape[1]):
            z[r, c] = clamped(z[r, c], period * (w * s[r, c]), limit)


@njit(cache=True, error_model="numpy")
def pid_law(obs, u, xi, D, k_p, k_v, k_i, i_max, dt, k_w, gated):
    """One step for every follower of every world: writes u, advances ξ in place."""
    B, n_f, _ = obs.shape
    d = u.shape[2]
    v_at = own_offsets(D, d)[1]
    for b in range(B):
        for f in range(n_f):
            o = obs[b, f]
            e0, r0 = bearing_sums(o, D, d, 0)
            e1, r1 = bearing_sums(o, D, d, 1) if d > 1 else (0.0, 0.0)
            e2, r2 = bearing_sums(o, D, d, 2) if d > 2 else (0.0, 0.0)
            w = gate_weight(e0 * e0 + e1 * e1 + e2 * e2, GATE_EPS, gated)
            for a in range(d):
                e, rate = (e0, r0) if a == 0 else (e1, r1) if a == 1 else (e2, r2)
                u[b, f, a] = k_p * e + k_v * rate + k_i * xi[b, f, a]
                if k_w != 0.0:
                    u[b, f, a] -= k_w * o[v_at + a]
                if k_i > 0.0:  # clamped integration (anti-windup)
                    xi[b, f, a] = clamped(xi[b, f, a], dt * (w * e), i_max / k_i)


@njit(cache=True, error_model="numpy", _nrt=False)
def pid_rollout(args):  # the fused rollout of pid_law, cached on disk (baselines.base.CompiledPolicy)
    return fused_rollout(pid_law, env_step, args)


# bearing tune: gain -> (low, high), log-uniform, or (0, low, high): off or log-uniform (the own-velocity feedback,
# which the paper's law has not); wide enough that no tuned gain lies in the outer 10 %
PD_SPACE = {"k_p": (2.0, 2e4), "k_v": (0.1, 200.0), "k_w": (0.0, 1e-3, 100.0)}
# the integral may be off (the PD law); in 3-D the search pushed k_i and k_w to the top of 200 and 100, then of
# 2000 and 100 (gravity wants an integral as stiff as the actuator allows): the boxes were widened twice
PID_SPACE = PD_SPACE | {"k_w": (0.0, 1e-3, 1e3), "k_i": (0.0, 0.01, 2e4)}


class BearingPID(CompiledPolicy):
    """Bearing PD plus a clamped integral of the bearing error (``gated``: the gated integral); k_p
    and k_v default to the paper's gains, ``k_i`` to 10, ``k_w`` to 0 (``bearing tune`` chooses them
    on the train split)."""

    name = "pid"
    law, rollout_driver = pid_law, staticmethod(pid_rollout)

    def __init__(
        self,
        gains: Gains = PAPER_GAINS,
        *,
        k_i: float = 10.0,
        windup: float = 0.5,
        k_w: float = 0.0,
        gated: bool = False,
        **gain_changes,
    ):
        for key, val in dict(k_i=k_i, windup=windup, k_w=k_w).items():
            if isinstance(val, bool) or not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{key} must be finite and >= 0, got {val}")
        self.gains = gains.replace(**gain_changes) if gain_changes else gains
        self.k_i, self.windup, self.k_w, self.gated = float(k_i), float(windup), float(k_w), bool(gated)
        if self.gated:
            self.name = "pid-gated"

    def reset_memory(self, spec: PolicySpec, num_worlds: int) -> None:
        self.xi = np.zeros((num_worlds, spec.n_f, spec.d))

    def compiled(self, episode_start: np.ndarray):
        """(kernel, args) for the compiled loop; clears ξ where ``episode_start`` is true."""
        self.xi[np.asarray(episode_start, dtype=bool)] = 0.0
        return pid_law, (
            self.xi,
            self.spec.layout.max_degree,
            self.gains.k_p,
            self.gains.k_v,
            self.k_i,
            self.windup * self.spec.u_max,
            float(self.spec.control_dt),
            self.k_w,
            self.gated,
        )

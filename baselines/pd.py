"""Non-adaptive baselines: bearing PD u_i = k_p Σ(g_ij - g*_ij) + k_v Σ ġ_ij (the PID law without
its integral), and the zero action."""

from __future__ import annotations

from numba import njit

from bearing_env.core.step import env_step, fused_rollout
from bearing_env.paper import PAPER_GAINS, Gains

from .base import CompiledPolicy
from .pid import BearingPID


class BearingPD(BearingPID):
    """The bearing-only PD law without η, Θ̂ or sign terms: an ablation of what adaptation buys.
    k_p and k_v default to the paper's (``gains``); keywords change them (``BearingPD(k_v=10)``)."""

    name = "pd"

    def __init__(self, gains: Gains = PAPER_GAINS, **gain_changes):
        super().__init__(gains, k_i=0.0, **gain_changes)


@njit(cache=True, error_model="numpy")
def zero_law(obs, u):
    u[:] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def zero_rollout(args):  # the fused rollout of zero_law, cached on disk (baselines.base.CompiledPolicy)
    return fused_rollout(zero_law, env_step, args)


class ZeroPolicy(CompiledPolicy):
    """u = 0: the floor every controller must beat."""

    name = "zero"
    law, rollout_driver = zero_law, staticmethod(zero_rollout)

    def compiled(self, episode_start):
        return zero_law, ()

"""A follower's memory, torch-free: the integral z_i of its summed bearing error over its own decisions,
which a deep-sets policy with ``integral`` reads as an input (``agents.features``) and the compiled loop
keeps in its buffers (``agents.compiled``):

    z_i ← clip(z_i + Δ Σ_j e_ij, ±Z)   after each decision (Δ: the decision period, Z: anti-windup)    (integral)

or, with ``integral="gated"``, only near the target (conditional integration: the approach winds
nothing up), in units of ε·s so that z_i is of order 1 where it matters,

    z_i ← clip(z_i + Δ ε s_i / (ε² + ‖s_i‖²), ±Z),   s_i = Σ_j e_ij                        (gated integral)

(ε: GATE_EPS, the gate ``baselines.pid`` integrates with too).
"""

from __future__ import annotations

import numpy as np

from baselines.pid import GATE_EPS, integrate
from bearing_env.core.sensing import ObservationLayout

INTEGRAL_LIMIT = 10.0  # rad·s: the integral's anti-windup bound per axis (eq. integral)
INTEGRALS = ("plain", "gated")  # eq. (integral), eq. (gated integral)


def integral_mode(value) -> str | None:
    """The memory a config or option names: None (memoryless, also False), "plain" (also True) or "gated"."""
    if value is None or value is False:
        return None
    if value is True:
        return "plain"
    if value not in INTEGRALS:
        raise ValueError(f"unknown integral {value!r}; known: {list(INTEGRALS)} (or True / False)")
    return value


def error_sum(obs: np.ndarray, layout: ObservationLayout) -> np.ndarray:
    """Σ_j (g_ij - g*_ij) over a follower's real neighbour slots: (..., size) -> (..., d)."""
    o = layout.unpack(obs)
    return np.where(o.mask[..., None] != 0, o.g - o.g_star, 0.0).sum(-2)


class BearingIntegral:
    """Each follower's memory z_i of eq. (integral), (num_worlds, n_f, d), for one batch of worlds.
    ``step(obs, restart, due)`` zeroes the worlds that restart and returns z as this decision reads it,
    then integrates the worlds due for a decision from their observation (B, n_f, size). Training
    (agents.vec_env) and evaluation (agents.checkpoint) both keep it with this class."""

    def __init__(
        self,
        layout: ObservationLayout,
        num_worlds: int,
        n_f: int,
        period: float,
        limit: float = INTEGRAL_LIMIT,
        mode: str = "plain",
    ):
        self.layout, self.period, self.limit = layout, float(period), float(limit)
        self.gated = integral_mode(mode) == "gated"
        self.z = np.zeros((num_worlds, n_f, layout.d))

    def step(self, obs: np.ndarray, restart: np.ndarray, due: np.ndarray) -> np.ndarray:
        self.z[restart] = 0.0
        read = self.z.copy()
        z, d = self.z[due], self.layout.d
        integrate(
            z.reshape(-1, d),
            error_sum(obs[due], self.layout).reshape(-1, d),
            self.period,
            GATE_EPS,
            self.limit,
            self.gated,
        )  # the compiled loop's update (agents.compiled.decide)
        self.z[due] = z
        return read


__all__ = ["GATE_EPS", "INTEGRALS", "INTEGRAL_LIMIT", "BearingIntegral", "error_sum", "integral_mode"]

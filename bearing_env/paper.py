"""The paper in one place (Song, Liu, Feng; docs/spec.md §3 and §5): the gains of eq:local_control_law with
their Section IV values, and the Section IV formation and its two cases.

:class:`Gains` is shared by the adaptive law (``baselines.adaptive``), bearing PD, the certificate
(``bearing_env.certify``) and the ``bearing`` CLI, so the paper's numbers are written once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .core.leaders import ConstantVelocity, TanhSine
from .scenarios import Scenario


@dataclass(frozen=True)
class Gains:
    """Design gains of eq:local_control_law; the defaults are the paper's (Section IV)."""

    k_p: float = 40.0  # bearing-error gain
    k_v: float = 30.0  # bearing-rate gain
    beta: float = 0.1  # sign gain on v_i - η_i
    gamma: float | None = None  # sign gain on ġ_ij; None: 1 if the leaders accelerate, else 0
    adaptation_gain: float = 45.0  # Λ_i = adaptation_gain · I

    def __post_init__(self):
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if val is None and f.name == "gamma":
                continue
            if isinstance(val, bool) or not isinstance(val, (int, float, np.integer, np.floating)):
                raise ValueError(f"gain {f.name} must be a number, got {val!r}")
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"gain {f.name} must be finite and >= 0, got {val}")
            object.__setattr__(self, f.name, float(val))

    def gamma_for(self, delta_a: float) -> float:
        """γ in force: the given one, else the paper's choice (Case 1: γ = 1 with δ_a > 0; Case 2: 0)."""
        if self.gamma is not None:
            return self.gamma
        if not np.isfinite(delta_a):
            raise ValueError(f"the leader acceleration bound delta_a must be finite, got {delta_a!r}")
        return 1.0 if delta_a > 0 else 0.0

    def replace(self, **changes) -> "Gains":
        """A copy with some gains changed; unknown names raise ValueError."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            known = [f.name for f in dataclasses.fields(self)]
            raise ValueError(f"unknown gain(s) {sorted(unknown)}; gains are {known}")
        return dataclasses.replace(self, **changes)


PAPER_GAINS = Gains()

# Section IV: targets at t = 0 (paper agents 1..6 are indices 0..5; 0..2 are leaders) and edges
PAPER_TARGET = ((0.0, 3.0), (-2.6, -1.5), (2.6, -1.5), (-3.83, 1.32), (0.77, -3.98), (3.06, 2.66))
PAPER_EDGES = ((0, 3), (1, 4), (2, 5), (1, 3), (2, 4), (0, 5), (3, 4), (4, 5), (3, 5))
CASE1_FOLLOWER_STARTS = ((-3.85, 1.5), (0.94, -3.97), (3.41, 2.89))


def paper_case1() -> Scenario:
    """Section IV, Case 1: tanh–sine leader velocity, fixed follower starts."""
    return Scenario(
        name="paper_case1",
        p_star=PAPER_TARGET,
        n_l=3,
        edges=PAPER_EDGES,
        leader_motion=TanhSine(),
        p_f0=CASE1_FOLLOWER_STARTS,
    )


def paper_case2() -> Scenario:
    """Section IV, Case 2: constant leader velocity, followers uniform in discs of radius 4."""
    return Scenario(
        name="paper_case2",
        p_star=PAPER_TARGET,
        n_l=3,
        edges=PAPER_EDGES,
        leader_motion=ConstantVelocity((0.3, 0.08)),
        init_radius=4.0,
    )

"""The benchmark suite: named tracks of scenarios with train and test splits and fixed seeds.

- ``nominal``: the paper's Case 1 and Case 2 at 100 Hz.
- ``generalisation``: random bearing-rigid formations (2-D two-link followers, 3-D point masses with
  gravity, n_f from 3 to 10), other leader motions (tanh–sine variants, piecewise-constant
  acceleration) and other model parameters.
- ``stress``: bearing noise (1° and 3° on the line of sight, with rate noise), control at 20 Hz,
  actuator saturation, leaders accelerating beyond the designed δ_a, unmodelled payload and
  friction.

RL trains on ``train`` entries only; ``test`` scenarios and their seeds are never seen in training.
Horizons are 30 s (Case 1: 60 s) to keep the default suite within minutes.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bearing_env import FollowerModel, PiecewiseAcceleration, Scenario, TanhSine, make_scenario, random_formation

TEST_SEEDS = tuple(range(1_000_000, 1_000_010))
TRAIN_SEEDS = tuple(range(10))


@dataclass(frozen=True)
class SuiteEntry:
    """One scenario of a track: a name, the split, a builder and evaluation seeds."""

    name: str
    track: str
    split: str
    build: Callable[[], Scenario]
    seeds: tuple[int, ...] = TEST_SEEDS

    def scenario(self) -> Scenario:
        return self.build().replace(name=self.name)


def _paper(case: str, **kw) -> Callable[[], Scenario]:
    return lambda: make_scenario(case, **kw)


def _random(n_f: int, d: int, seed: int, **kw) -> Callable[[], Scenario]:
    return lambda: random_formation(n_l=3, n_f=n_f, d=d, seed=seed, horizon=30.0, **kw)


_ZIGZAG = PiecewiseAcceleration(times=(0.0, 8.0, 16.0, 24.0), accelerations=((0.03, 0.02), (0.0, -0.04),
                                                                          (-0.02, 0.03), (0.02, -0.02)),
                                v0=(0.1, 0.0))
_FAST = PiecewiseAcceleration(times=(0.0, 5.0, 10.0, 15.0, 20.0),
                              accelerations=((0.2, 0.0), (0.0, 0.2), (-0.2, 0.0), (0.0, -0.2), (0.1, 0.1)),
                              v0=(0.0, 0.0))
_HEAVY = FollowerModel("two_link", (1.8, 0.09, 0.4))

ENTRIES: tuple[SuiteEntry, ...] = (
    # nominal
    SuiteEntry("case1", "nominal", "test", _paper("paper_case1", horizon=60.0)),
    SuiteEntry("case2", "nominal", "test", _paper("paper_case2", horizon=30.0)),
    SuiteEntry("case1_random_start", "nominal", "train", _paper("paper_case1", p_f0=None, init_radius=1.0,
                                                               horizon=30.0), TRAIN_SEEDS),
    SuiteEntry("case2_train", "nominal", "train", _paper("paper_case2", horizon=30.0), TRAIN_SEEDS),
    # generalisation
    SuiteEntry("rand2d_f3", "generalisation", "test", _random(3, 2, 11)),
    SuiteEntry("rand2d_f6", "generalisation", "test", _random(6, 2, 12)),
    SuiteEntry("rand2d_f10", "generalisation", "test", _random(10, 2, 13)),
    SuiteEntry("rand3d_f4", "generalisation", "test", _random(4, 3, 14)),
    SuiteEntry("rand3d_f8", "generalisation", "test", _random(8, 3, 15)),
    SuiteEntry("case1_slow_wide", "generalisation", "test",
               _paper("paper_case1", horizon=30.0, leader_motion=TanhSine(v0=0.15, kappa=1.2, omega=2 * np.pi / 40,
                                                                        tau=10.0))),
    SuiteEntry("case1_zigzag", "generalisation", "test", _paper("paper_case1", horizon=30.0, leader_motion=_ZIGZAG)),
    SuiteEntry("case1_heavy", "generalisation", "test", _paper("paper_case1", horizon=30.0, model=_HEAVY)),
    SuiteEntry("rand2d_f5_train", "generalisation", "train", _random(5, 2, 101), TRAIN_SEEDS),
    SuiteEntry("case1_tanh_train", "generalisation", "train",
               _paper("paper_case1", horizon=30.0, leader_motion=TanhSine(v0=0.25, kappa=0.5, omega=2 * np.pi / 60,
                                                                        tau=15.0)), TRAIN_SEEDS),
    # stress
    SuiteEntry("noise_1deg", "stress", "test",
               _paper("paper_case1", horizon=30.0, bearing_noise=np.deg2rad(1.0), rate_noise=0.01)),
    SuiteEntry("noise_3deg", "stress", "test",
               _paper("paper_case1", horizon=30.0, bearing_noise=np.deg2rad(3.0), rate_noise=0.03)),
    SuiteEntry("control_20hz", "stress", "test", _paper("paper_case1", horizon=30.0, control_dt=0.05, substeps=50)),
    SuiteEntry("saturation", "stress", "test", _paper("paper_case2", horizon=30.0, u_max=5.0)),
    SuiteEntry("fast_leaders", "stress", "test",
               _paper("paper_case1", horizon=30.0, leader_motion=_FAST, design_delta_a=0.0105)),
    SuiteEntry("payload_friction", "stress", "test", _paper("paper_case1", horizon=30.0, payload=0.5, friction=0.3)),
    SuiteEntry("noise_2deg_train", "stress", "train",
               _paper("paper_case1", horizon=30.0, bearing_noise=np.deg2rad(2.0), rate_noise=0.02), TRAIN_SEEDS),
)

_SMOKE = (SuiteEntry("smoke_case1", "nominal", "test", _paper("paper_case1", horizon=1.0), TEST_SEEDS[:3]),
          SuiteEntry("smoke_noise", "stress", "test", _paper("paper_case2", horizon=1.0, bearing_noise=0.02),
                     TEST_SEEDS[:3]))

SUITES = {
    "default": ENTRIES,
    "smoke": _SMOKE,  # seconds: for tests and for checking an install
    "quick": tuple(e for e in ENTRIES if e.name in ("case1", "case2", "rand2d_f3", "rand3d_f4", "noise_1deg",
                                                   "saturation")),
}
TRACKS = ("nominal", "generalisation", "stress")


def suite(name: str = "default", split: str = "test") -> tuple[SuiteEntry, ...]:
    """The entries of a suite's split (``test`` for evaluation, ``train`` for RL)."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; known: {sorted(SUITES)}")
    if split not in ("train", "test"):
        raise ValueError(f"split must be 'train' or 'test', got {split!r}")
    return tuple(e for e in SUITES[name] if e.split == split)

"""Every named scenario, registered with its tags (see :mod:`bearing_env.registry` for the tags).

- The paper's two cases (``paper_case1``, ``paper_case2``) and two generated formations
  (``random_2d``, ``random_3d``), untagged by suite.
- The ``default`` suite, per track:
  ``faithful``: the paper's cases and a random formation at 8 kHz (0.125 ms), the coarsest step at
  which the paper's exact sgn law agrees with itself at half the step (docs/faithful_step/);
  ``nominal``: the paper's Case 1 and Case 2 at 100 Hz (sampled time);
  ``generalisation``: a fresh formation per episode from ``gen2d`` / ``gen3d`` (2-D two-link
  followers, 3-D point masses under gravity, 3-8 followers, 2-3 leaders, parameters within ±25 %
  of nominal, tanh-sine or constant leader velocities);
  ``adaptation``: a fresh formation per episode from ``adapt2d`` / ``adapt3d`` (per-follower
  parameter factors in [0.5, 3], accelerating leaders too), where unknown parameters decide;
  ``shift``: ``shift2d`` / ``shift3d``, wider than any train split (9-12 followers, 2-4 leaders,
  factors in [0.35, 0.5] ∪ [3, 4], faster and accelerating leaders, larger starts);
  ``stress``: bearing noise, 20 Hz control, saturation, leaders accelerating beyond the designed
  δ_a, unmodelled payload and friction.
  Each track but shift has ``train`` scenarios (tuning and RL) and ``test`` scenarios (ranking
  only) with disjoint seeds; a distribution's train registration is the same declaration on other
  seeds. The train split covers every control rate the tests use (8 kHz, 100 Hz, 20 Hz). Every
  fixed scenario but the paper's own ``case1`` draws its starts per seed. Horizons are 30 s
  (Case 1: 60 s) to keep the suite within minutes.
- ``fixed``: the formations of the earlier fixed-case generalisation and adaptation tracks.
- ``quick`` (a subset of ``default``) and ``smoke`` (1 s episodes, for tests).
"""

from __future__ import annotations

import numpy as np

from .core.leaders import PiecewiseAcceleration, TanhSine
from .core.models import FollowerModel
from .distributions import MOTIONS, FormationDistribution
from .paper import paper_case1, paper_case2
from .registry import TEST_SEEDS, register_distribution, register_scenario
from .scenarios import random_formation


def _paper(case, **fields):
    return lambda: case().replace(**fields)


def _case1_variant(**fields):
    """Case 1's formation and gains with starts drawn per seed (uniform within 0.5 m of the
    targets, the size of Case 1's own offsets, 0.17–0.42 m), so seeds are distinct episodes."""
    return _paper(paper_case1, p_f0=None, init_radius=0.5, horizon=30.0, **fields)


FAITHFUL = dict(control_dt=1.25e-4, substeps=1)  # the coarsest step at which the paper's exact law passes the
#                                                step-halving check (docs/faithful_step/, make faithful-step)


def _random(n_f: int, d: int, seed: int, **fields):
    return lambda: random_formation(n_l=3, n_f=n_f, d=d, seed=seed, horizon=30.0, **fields)


_ZIGZAG = PiecewiseAcceleration(
    times=(0.0, 8.0, 16.0, 24.0),
    accelerations=((0.03, 0.02), (0.0, -0.04), (-0.02, 0.03), (0.02, -0.02)),
    v0=(0.1, 0.0),
)
_FAST = PiecewiseAcceleration(
    times=(0.0, 5.0, 10.0, 15.0, 20.0),
    accelerations=((0.2, 0.0), (0.0, 0.2), (-0.2, 0.0), (0.0, -0.2), (0.1, 0.1)),
    v0=(0.0, 0.0),
)
_HEAVY = FollowerModel("two_link", (1.8, 0.09, 0.4))
_BRISK = PiecewiseAcceleration(
    times=(0.0, 5.0, 10.0, 15.0, 20.0, 25.0),
    accelerations=((0.12, 0.0), (0.0, 0.12), (-0.12, 0.0), (0.0, -0.12), (0.08, 0.08), (-0.08, 0.0)),
    v0=(0.0, 0.0),
)
_QUICK = {"case2_8khz", "case1", "case2", "gen2d", "gen3d", "shift2d", "noise_1deg", "saturation"}

register_scenario("paper_case1", paper_case1, tags=("2d", "sampled"))
register_scenario("paper_case2", paper_case2, tags=("2d", "sampled"))
register_scenario("random_2d", lambda: random_formation(3, 5, 2, seed=0, name="random_2d"), tags=("2d", "sampled"))
register_scenario("random_3d", lambda: random_formation(3, 5, 3, seed=0, name="random_3d"), tags=("3d", "sampled"))

DEFAULT = [  # (name, track, split, dimension, factory): the fixed cases
    ("case1_8khz", "faithful", "test", "2d", _case1_variant(**FAITHFUL)),
    ("case2_8khz", "faithful", "test", "2d", _paper(paper_case2, horizon=30.0, **FAITHFUL)),
    ("rand2d_f3_8khz", "faithful", "test", "2d", _random(3, 2, 11, **FAITHFUL)),
    ("case2_8khz_train", "faithful", "train", "2d", _paper(paper_case2, horizon=30.0, **FAITHFUL)),
    ("case1", "nominal", "test", "2d", _paper(paper_case1, horizon=60.0)),
    ("case2", "nominal", "test", "2d", _paper(paper_case2, horizon=30.0)),
    ("case1_random_start", "nominal", "train", "2d", _paper(paper_case1, p_f0=None, init_radius=1.0, horizon=30.0)),
    ("case2_train", "nominal", "train", "2d", _paper(paper_case2, horizon=30.0)),
    ("noise_1deg", "stress", "test", "2d", _case1_variant(bearing_noise=np.deg2rad(1.0), rate_noise=0.01)),
    ("noise_3deg", "stress", "test", "2d", _case1_variant(bearing_noise=np.deg2rad(3.0), rate_noise=0.03)),
    ("control_20hz", "stress", "test", "2d", _case1_variant(control_dt=0.05, substeps=50)),
    ("saturation", "stress", "test", "2d", _paper(paper_case2, horizon=30.0, u_max=5.0)),
    ("fast_leaders", "stress", "test", "2d", _case1_variant(leader_motion=_FAST, design_delta_a=0.0105)),
    ("payload_friction", "stress", "test", "2d", _case1_variant(payload=0.5, friction=0.3)),
    ("noise_2deg_train", "stress", "train", "2d", _case1_variant(bearing_noise=np.deg2rad(2.0), rate_noise=0.02)),
    (
        "control_20hz_train",
        "stress",
        "train",
        "2d",
        _paper(paper_case2, p_f0=None, init_radius=0.5, horizon=30.0, control_dt=0.05, substeps=50),
    ),
]

FIXED = [  # formations of the earlier fixed-case tracks, kept as named scenarios (suite ``fixed``)
    ("rand2d_f3", "generalisation", "test", "2d", _random(3, 2, 11)),
    ("rand2d_f6", "generalisation", "test", "2d", _random(6, 2, 12)),
    ("rand2d_f10", "generalisation", "test", "2d", _random(10, 2, 13)),
    ("rand3d_f4", "generalisation", "test", "3d", _random(4, 3, 14)),
    ("rand3d_f8", "generalisation", "test", "3d", _random(8, 3, 15)),
    (
        "case1_slow_wide",
        "generalisation",
        "test",
        "2d",
        _case1_variant(leader_motion=TanhSine(v0=0.15, kappa=1.2, omega=2 * np.pi / 40, tau=10.0)),
    ),
    ("case1_zigzag", "generalisation", "test", "2d", _case1_variant(leader_motion=_ZIGZAG)),
    ("case1_heavy", "generalisation", "test", "2d", _case1_variant(model=_HEAVY)),
    ("rand2d_f5_train", "generalisation", "train", "2d", _random(5, 2, 101)),
    ("rand2d_f8_train", "generalisation", "train", "2d", _random(8, 2, 102)),
    ("rand2d_f10_train", "generalisation", "train", "2d", _random(10, 2, 104)),
    ("rand3d_f6_train", "generalisation", "train", "3d", _random(6, 3, 103)),
    (
        "case1_tanh_train",
        "generalisation",
        "train",
        "2d",
        _case1_variant(leader_motion=TanhSine(v0=0.25, kappa=0.5, omega=2 * np.pi / 60, tau=15.0)),
    ),
    # adaptation: the followers' parameters differ from the nominal model and from each other
    ("unequal_arms", "adaptation", "test", "2d", _case1_variant(theta_scale=(1.8, 0.6, 2.5))),
    (
        "unequal_arms_brisk",
        "adaptation",
        "test",
        "2d",
        _case1_variant(theta_scale=(2.0, 1.0, 3.0), leader_motion=_BRISK),
    ),
    ("gravity3d_f4", "adaptation", "test", "3d", _random(4, 3, 21, theta_scale=(0.6, 1.0, 1.5, 2.0), init_radius=0.5)),
    (
        "gravity3d_f6",
        "adaptation",
        "test",
        "3d",
        _random(6, 3, 22, theta_scale=(1.8, 0.7, 1.2, 2.2, 0.9, 1.5), init_radius=0.5),
    ),
    ("unequal_arms_train", "adaptation", "train", "2d", _case1_variant(theta_scale=(1.4, 2.2, 0.8))),
    (
        "gravity3d_f5_train",
        "adaptation",
        "train",
        "3d",
        _random(5, 3, 121, theta_scale=(1.3, 0.8, 2.0, 1.1, 1.6), init_radius=0.5),
    ),
]

# Case 2 stands for the nominal track (Case 1 is one fixed episode): 50 seeds, so that the track's ranking
# holds on a second draw (docs/stability/); every other scenario runs the registry's 10 test seeds
_SEEDS = {"case2": tuple(range(TEST_SEEDS[0], TEST_SEEDS[0] + 50))}
for name, track, split, dim, factory in DEFAULT:
    rate = "faithful" if track == "faithful" else "sampled"
    register_scenario(
        name,
        factory,
        seeds=_SEEDS.get(name),
        tags=("default", track, split, dim, rate) + (("quick",) if name in _QUICK else ()),
    )
for name, track, split, dim, factory in FIXED:
    register_scenario(name, factory, tags=("fixed", track, split, dim, "sampled"))

# The distribution tracks: one fresh formation per episode. generalisation and adaptation share their
# distributions with the train split (other seeds); shift is wider than anything trained on.
REGISTERED_TEST_FORMATIONS = 1000  # test formations per distribution (a leaderboard runs the first 50: --formations)
REGISTERED_TRAIN_FORMATIONS = 1000  # train formations per distribution
FIT_FORMATIONS = 16  # the train formations tuning and RL fit on: each train distribution's first 16
_TRAIN_SEEDS = tuple(range(REGISTERED_TRAIN_FORMATIONS))
_TEST_SEEDS = tuple(range(TEST_SEEDS[0], TEST_SEEDS[0] + REGISTERED_TEST_FORMATIONS))
_SPACING = dict(min_separation=1.5, init_radius=(0.3, 0.6))  # targets 1.5 m apart, starts within 0.3-0.6 m
_ADAPT = dict(
    n_f=(3, 6),
    theta_factor=((0.5, 3.0),),
    motions=MOTIONS,
    acceleration=(0.01, 0.03),
    init_radius=(0.5, 0.5),
    min_separation=1.5,
)  # unequal, unknown parameters decide
_SHIFT = dict(
    n_f=(9, 12),
    n_l=(2, 4),
    theta_factor=((0.35, 0.5), (3.0, 4.0)),
    motions=MOTIONS,
    speed=(0.2, 0.4),
    acceleration=(0.03, 0.06),
    init_radius=(0.5, 0.8),
    min_separation=1.5,
)  # wider than any train split
DISTRIBUTIONS = {  # name: (track, distribution, has a train split)
    "gen2d": ("generalisation", FormationDistribution("gen2d", d=2, theta_factor=((0.8, 1.25),), **_SPACING), True),
    "gen3d": ("generalisation", FormationDistribution("gen3d", d=3, theta_factor=((0.8, 1.25),), **_SPACING), True),
    "adapt2d": ("adaptation", FormationDistribution("adapt2d", d=2, **_ADAPT), True),
    "adapt3d": ("adaptation", FormationDistribution("adapt3d", d=3, **_ADAPT), True),
    "shift2d": ("shift", FormationDistribution("shift2d", d=2, **_SHIFT), False),
    "shift3d": ("shift", FormationDistribution("shift3d", d=3, **_SHIFT), False),
}
for name, (track, dist, trained) in DISTRIBUTIONS.items():
    dim = f"{dist.d}d"
    register_distribution(
        name,
        dist,
        seeds=_TEST_SEEDS,
        tags=("default", track, "test", dim, "sampled") + (("quick",) if name in _QUICK else ()),
    )
    if trained:
        register_distribution(
            f"{name}_train", dist, seeds=_TRAIN_SEEDS, tags=("default", track, "train", dim, "sampled")
        )

register_scenario(
    "smoke_case1",
    _paper(paper_case1, horizon=1.0),
    seeds=TEST_SEEDS[:3],
    tags=("smoke", "nominal", "test", "2d", "sampled"),
)
register_scenario(
    "smoke_noise",
    _paper(paper_case2, horizon=1.0, bearing_noise=0.02),
    seeds=TEST_SEEDS[:3],
    tags=("smoke", "stress", "test", "2d", "sampled"),
)

"""bearing_env: bearing-only leader–follower formation tracking as a PettingZoo ParallelEnv.

>>> import bearing_env
>>> env = bearing_env.parallel_env()            # the paper's Case 1 at 100 Hz
>>> obs, info = env.reset(seed=0)

``bearing_env.env()`` is the AEC form, ``bearing_env.raw_env()`` the unwrapped env,
``bearing_env.VectorBearingEnv`` the batched arrays-in/arrays-out form every consumer builds on,
``bearing_env.rollout`` runs a policy. Every registered scenario name works everywhere:
``bearing_env.list_scenarios()`` (or ``list_scenarios("3d", "test")``), ``bearing scenarios``.
"""

from ._numba_cache import configure_numba_cache

configure_numba_cache()  # before any kernel is compiled

from . import suite as _suite  # noqa: E402,F401  (registers the named scenarios)
from .core.leaders import CallableMotion, ConstantVelocity, LeaderMotion, PiecewiseAcceleration, TanhSine
from .core.models import MODELS, FollowerModel
from .core.sensing import Observation, ObservationLayout
from .distributions import FormationDistribution
from .env import BearingFormationEnv, env, parallel_env, raw_env
from .paper import PAPER_GAINS, Gains
from .registry import SCENARIOS, list_scenarios, make_scenario, register_distribution, register_scenario
from .rollout import Rollout, rollout
from .scenarios import Scenario, random_formation
from .vector import INFO_KEYS, PRIVILEGED, REASONS, RewardConfig, VectorBearingEnv

__version__ = "0.1.0"

__all__ = [
    "BearingFormationEnv",
    "CallableMotion",
    "ConstantVelocity",
    "FollowerModel",
    "FormationDistribution",
    "Gains",
    "INFO_KEYS",
    "LeaderMotion",
    "MODELS",
    "PAPER_GAINS",
    "PRIVILEGED",
    "PiecewiseAcceleration",
    "Observation",
    "ObservationLayout",
    "REASONS",
    "RewardConfig",
    "Rollout",
    "SCENARIOS",
    "Scenario",
    "TanhSine",
    "VectorBearingEnv",
    "env",
    "list_scenarios",
    "make_scenario",
    "parallel_env",
    "random_formation",
    "raw_env",
    "register_distribution",
    "register_scenario",
    "rollout",
]


def _register_with_pettingzoo() -> None:
    try:
        from pettingzoo import register
    except ImportError:  # PettingZoo versions without a registry
        return
    register("parallel", "bearing_formation-v0", "bearing_env.env:parallel_env")
    register("aec", "bearing_formation-v0", "bearing_env.env:env")


_register_with_pettingzoo()

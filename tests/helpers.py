"""Small shared helpers for the tests."""

import numpy as np

from baselines import BearingPD
from bearing_env.policy import spec_of


def bearing_pd(env, obs: np.ndarray) -> np.ndarray:
    """The bearing PD baseline's action for a VectorBearingEnv's observations (memoryless)."""
    pd = BearingPD()
    pd.reset(spec_of(env), env.num_worlds)
    return pd.act(obs, np.zeros(env.num_worlds, bool))

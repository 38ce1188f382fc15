"""The whole pettingzoo.test suite, for every registered scenario."""
import functools
import pickle
import types

import numpy as np
import pytest
from pettingzoo.test import (api_test, max_cycles_test, parallel_api_test, parallel_seed_test,
                             render_test, state_test)

import bearing_env

SCENARIOS = bearing_env.list_scenarios()


def module_for(name):
    """A module-like namespace with the factories, as pettingzoo.test expects of an env module."""
    return types.SimpleNamespace(parallel_env=functools.partial(bearing_env.parallel_env, name),
                                 env=functools.partial(bearing_env.env, name),
                                 raw_env=functools.partial(bearing_env.raw_env, name))


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_api(name):
    parallel_api_test(bearing_env.parallel_env(name), num_cycles=1000)


@pytest.mark.parametrize("name", SCENARIOS)
def test_aec_api(name):
    api_test(bearing_env.env(name), num_cycles=200)


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_seed(name):
    parallel_seed_test(module_for(name).parallel_env, num_cycles=200)


@pytest.mark.parametrize("name", SCENARIOS)
def test_max_cycles(name):
    max_cycles_test(module_for(name))


@pytest.mark.parametrize("name", SCENARIOS)
def test_state(name):
    m = module_for(name)
    state_test(m.env(), m.parallel_env(), num_cycles=20)


@pytest.mark.parametrize("name", ["paper_case1", "random_3d"])
def test_render(name):
    render_test(module_for(name).env)


def test_rgb_array_shows_the_formation():
    env = bearing_env.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 5  # not a blank canvas
    env.close()


def test_registered_with_pettingzoo():
    import pettingzoo

    par = pettingzoo.make("parallel", "bearing_formation-v0")
    assert isinstance(par.unwrapped, bearing_env.BearingFormationEnv)
    aec = pettingzoo.make("aec", "bearing_formation-v0")
    aec.reset(seed=0)
    assert aec.agent_selection == "follower_3"


def test_pickle_roundtrip_preserves_the_episode():
    env = bearing_env.parallel_env("paper_case2", render_mode="rgb_array")
    env.reset(seed=3)
    env.render()
    act = {a: np.full(2, 0.5) for a in env.agents}
    env.step(act)
    clone = pickle.loads(pickle.dumps(env))
    o1 = env.step(act)[0]
    o2 = clone.step(act)[0]
    for a in o1:
        np.testing.assert_array_equal(o1[a], o2[a])

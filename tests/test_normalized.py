"""normalized=True: float32 spaces in [-1, 1] for learners, the same physics as the default spaces."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import bearing_env


@pytest.mark.parametrize("scenario", ["case2", "gravity3d_f4"])
def test_normalized_spaces_are_a_rescaling_of_the_default_ones(scenario):
    raw = bearing_env.VectorBearingEnv(scenario, num_worlds=3, horizon=1.0)
    norm = bearing_env.VectorBearingEnv(scenario, num_worlds=3, horizon=1.0, normalized=True)
    assert norm.observation_space.dtype == norm.action_space.dtype == np.float32
    assert norm.observation_space.low.min() == -1 and norm.observation_space.high.max() == 1
    assert norm.action_space.high.tolist() == [1.0] * raw.d and raw.action_space.high[0] == raw.scenario.u_max
    x, _ = raw.reset(seed=2)
    y, _ = norm.reset(seed=2)
    rng = np.random.default_rng(0)
    L = raw.layout
    for _ in range(60):
        a = rng.uniform(-1.2, 1.2, (3, raw.n_f, raw.d))  # beyond 1: clipped and counted in both
        x, rx, tx, _, ix = raw.step(a * raw.scenario.u_max, only_running=True)
        y, ry, ty, _, iy = norm.step(a, only_running=True)
        np.testing.assert_array_equal(rx, ry)
        np.testing.assert_array_equal(ix["clipped"], iy["clipped"])
        assert y.dtype == np.float32 and norm.observation_space.contains(y[0, 0])
        r, n = L.unpack(x), L.unpack(y)
        np.testing.assert_allclose(n.g, r.g, atol=1e-7)
        np.testing.assert_allclose(n.g_dot, np.tanh(r.g_dot / 1.0), atol=1e-6)
        np.testing.assert_allclose(n.v, np.tanh(r.v / 2.0), atol=1e-6)
        box = raw.observation_space
        np.testing.assert_allclose(
            n.p, (2 * r.p - box.low[L.p] - box.high[L.p]) / (box.high[L.p] - box.low[L.p]), atol=1e-6
        )
    assert ix["clipped"].sum() > 0


def test_the_normalized_parallel_env_passes_pettingzoos_api_test_and_reaches_u_max():
    env = bearing_env.parallel_env("case2", normalized=True, max_cycles=40)
    parallel_api_test(env, num_cycles=40)
    env.reset(seed=0)
    agent = env.possible_agents[0]
    _, _, _, _, info = env.step({a: np.ones(2, np.float32) for a in env.agents})
    assert info[agent]["clipped"] == 0  # 1.0 is u_max itself, not beyond it
    with pytest.raises(ValueError, match="normalized must be True or False"):
        bearing_env.parallel_env("case2", normalized="yes")

"""The observation carries only what the paper allows (feature F2)."""

import numpy as np
import pytest

import bearing_env
from bearing_env.core.leaders import CallableMotion, ConstantVelocity


def env_at(p, v, scenario="paper_case1", **kw):
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=1, **kw)
    env.reset(seed=0)
    env.sim.p[0], env.sim.v[0] = p, v
    return env


@pytest.fixture
def state():
    s = bearing_env.make_scenario("paper_case1")
    rng = np.random.default_rng(0)
    return s, s.p_star_array + rng.normal(scale=0.3, size=(6, 2)), rng.normal(size=(6, 2))


def test_moving_a_neighbour_along_line_of_sight_changes_nothing(state):
    s, p, _ = state
    v = np.zeros_like(p)
    base = env_at(p, v).observe()[0]
    for f, i in enumerate(range(s.n_l, s.n)):
        for j in s.neighbours[i]:
            q = p.copy()
            q[j] = p[i] + 2.7 * (p[j] - p[i])
            np.testing.assert_allclose(env_at(q, v).observe()[0, f], base[f], atol=1e-6)


def test_scaling_about_a_follower_changes_nothing(state):
    """No entry carries a distance: scaling every relative position (and velocity) about follower
    i by any factor leaves i's observation unchanged."""
    s, p, v = state
    for f, i in enumerate(range(s.n_l, s.n)):
        base = env_at(p, v).observe()[0, f]
        for c in (0.3, 4.0):
            q, w = p[i] + c * (p - p[i]), v[i] + c * (v - v[i])
            np.testing.assert_allclose(env_at(q, w).observe()[0, f], base, atol=1e-5)


def test_non_neighbours_are_invisible(state):
    s, p, v = state
    base = env_at(p, v).observe()[0]
    rng = np.random.default_rng(1)
    for f, i in enumerate(range(s.n_l, s.n)):
        others = [k for k in range(s.n) if k != i and k not in s.neighbours[i]]
        q, w = p.copy(), v.copy()
        q[others] += rng.normal(size=(len(others), 2))
        w[others] += rng.normal(size=(len(others), 2))
        np.testing.assert_array_equal(env_at(q, w).observe()[0, f], base[f])


def test_leader_velocity_history_is_invisible(state):
    """Two worlds with different leader motions, at the same (p, v), observe the same."""
    s, p, v = state
    tanh = env_at(p, v).observe()
    other = CallableMotion(lambda t: np.stack([np.cos(t), np.sin(3 * t)], axis=1), d=2)
    for motion in (ConstantVelocity((1.0, -2.0)), other):
        env = env_at(p, v, leader_motion=motion)
        for _ in range(3):  # a different time and history, then the same state again
            env.step(np.zeros((1, 3, 2)))
        env.sim.p[0], env.sim.v[0] = p, v
        np.testing.assert_array_equal(env.observe(), tanh)


def test_observation_entries_are_bearings_rates_and_own_state(state):
    s, p, v = state
    env = env_at(p, v)
    o = env.layout.unpack(env.observe()[0])
    for f, i in enumerate(range(s.n_l, s.n)):
        deg = len(s.neighbours[i])
        assert o.mask[f].tolist() == [1.0] * deg + [0.0] * (env.layout.max_degree - deg)
        np.testing.assert_allclose(np.linalg.norm(o.g[f, :deg], axis=-1), 1, atol=1e-6)
        np.testing.assert_allclose(o.p[f], p[i], rtol=1e-6)
        np.testing.assert_allclose(o.v[f], v[i], rtol=1e-6)
        for k, j in enumerate(s.neighbours[i]):
            e = p[j] - p[i]
            g = e / np.linalg.norm(e)
            g_dot = (np.eye(2) - np.outer(g, g)) @ (v[j] - v[i]) / np.linalg.norm(e)
            np.testing.assert_allclose(o.g[f, k], g, atol=1e-6)
            np.testing.assert_allclose(o.g_dot[f, k], g_dot, atol=1e-5)
    assert env.layout.names()[:2] == ["slot0.mask", "slot0.g[0]"]


def test_every_adapter_observation_is_the_sensing_function_of_the_state():
    """The PettingZoo env and the SB3 VecEnv hand policies exactly observe(p, v) (core.sensing),
    which takes no diagnostics: privileged values (info) cannot reach a policy's input."""
    import bearing_env
    from bearing_env.core.sensing import observe

    def sensed(vec):
        out = np.zeros_like(vec._out.obs)
        observe(vec.sim.p, vec.sim.v, vec._sens, out, np.zeros(out.shape[:2]))
        return out

    par = bearing_env.parallel_env("rand2d_f6", max_cycles=30)
    obs, info = par.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        ref = sensed(par.vec)[0]
        for f, a in enumerate(par.possible_agents):
            np.testing.assert_array_equal(obs[a], ref[f].astype(np.float32))  # emitted as float32 (obs_dtype)
            assert set(info[a]) == {"reason", "clipped", *bearing_env.PRIVILEGED}
            assert all(isinstance(v, (int, float)) for v in info[a].values())
        obs, _, term, trunc, info = par.step({a: rng.normal(size=2) for a in par.agents})
        if not par.agents:
            break
    pytest.importorskip("stable_baselines3")
    from agents.vec_env import FollowerVecEnv

    venv = FollowerVecEnv("rand2d_f6", num_worlds=2)
    venv.seed(1)
    rows = venv.reset()
    for _ in range(10):
        np.testing.assert_array_equal(rows, sensed(venv.parts[0]).reshape(len(rows), -1).astype(np.float32))
        rows, *_ = venv.step(rng.uniform(-1, 1, (len(rows), 2)).astype(np.float32))

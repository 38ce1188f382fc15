"""Same seed, same episode: a full episode, batched and unbatched."""
import numpy as np
import pytest

import bearing_env
from helpers import bearing_pd


def rollout(scenario, seed, num_worlds=3, **kw):
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=num_worlds, **kw)
    obs, _ = env.reset(seed=seed)
    noise = np.random.default_rng(seed)
    traj, rewards, steps = [env.state()], [], 0
    while True:
        u = bearing_pd(env, obs) + noise.normal(scale=0.5, size=(num_worlds, env.n_f, env.d))
        obs, r, term, trunc, info = env.step(u)
        traj.append(env.state())
        rewards.append(r)
        steps += 1
        if np.any(term | trunc):
            break
    return np.asarray(traj), np.asarray(rewards), steps, info


@pytest.mark.parametrize("scenario", ["paper_case2", "random_3d"])
def test_full_episode_is_deterministic(scenario):
    a = rollout(scenario, seed=7, horizon=20.0)
    b = rollout(scenario, seed=7, horizon=20.0)
    assert a[2] == b[2] == 2000, "the episode should run to the horizon"
    assert a[3]["reason"].tolist() == ["horizon"] * 3
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = rollout(scenario, seed=8, horizon=20.0)
    assert not np.array_equal(a[0][0], c[0][0]), "a different seed must give different starts"


def test_world_seed_matches_single_env():
    """World b of a batch reset with seed s is the ParallelEnv reset with seed s + b."""
    vec = bearing_env.VectorBearingEnv("paper_case2", num_worlds=4)
    vec.reset(seed=100)
    for b in range(4):
        par = bearing_env.parallel_env("paper_case2")
        par.reset(seed=100 + b)
        np.testing.assert_array_equal(par.state(), vec.state()[b])


def test_worlds_are_independent():
    """Stepping a world inside a batch gives the same result as stepping it alone."""
    big = bearing_env.VectorBearingEnv("paper_case2", num_worlds=5, init_radius=1.0)
    obs, _ = big.reset(seed=0)
    one = bearing_env.VectorBearingEnv("paper_case2", num_worlds=1, init_radius=1.0)
    obs1, _ = one.reset(seed=2)
    for _ in range(50):
        obs = big.step(bearing_pd(big, obs))[0]
        obs1 = one.step(bearing_pd(one, obs1))[0]
    np.testing.assert_array_equal(obs[2], obs1[0])


def test_reset_without_seed_continues_stream():
    env = bearing_env.parallel_env("paper_case2")
    env.reset(seed=1)
    s1 = env.state()
    env.reset()
    assert not np.array_equal(s1, env.state())

"""Same seed, same episode: a full episode, batched and unbatched."""

import numpy as np
import pytest
from helpers import bearing_pd
from hypothesis import given, settings
from hypothesis import strategies as st

import bearing_env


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
    assert np.take(bearing_env.REASONS, a[3]["reason"]).tolist() == ["horizon"] * 3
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


def test_a_start_is_a_function_of_seed_and_episode_only():
    """core.starts: world b's episode e starts where Scenario.draw_start(seed_b, e) says, whatever
    the batch, the world's slot or the order of resets; unseeded resets go on to the next episode."""
    s = bearing_env.make_scenario("gen2d@1000003")
    env = bearing_env.VectorBearingEnv(s, num_worlds=4)
    env.reset(seed=[9, 40, 7, 40])
    p = env.positions()[:, s.n_l :]
    np.testing.assert_array_equal(p[1], p[3])
    np.testing.assert_array_equal(p[0], s.draw_start(9)[0])
    env.reset_worlds([2])
    env.reset_worlds([2, 3])
    np.testing.assert_array_equal(env.positions()[2, s.n_l :], s.draw_start(7, 2)[0])
    np.testing.assert_array_equal(env.positions()[3, s.n_l :], s.draw_start(40, 1)[0])
    np.testing.assert_array_equal(env.positions()[1, s.n_l :], p[1])  # not reset: unchanged
    one = bearing_env.VectorBearingEnv(s, num_worlds=1)
    one.reset(seed=7)
    one.reset(seed=[None])
    one.reset()
    np.testing.assert_array_equal(one.state()[0], env.state()[2])
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=2**64 - 2)  # world 1's seed would pass 2**64 - 1


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**64 - 1), st.integers(0, 50))
def test_drawn_starts_lie_in_their_balls_apart(seed, episode):
    s = bearing_env.make_scenario("shift3d@1000001")
    p, v = s.draw_start(seed, episode)
    targets = s.p_star_array[s.n_l :]
    assert np.all(np.linalg.norm(p - targets, axis=1) <= s.init_radius * (1 + 1e-12))
    agents = np.vstack([s.p_star_array[: s.n_l], p])
    gaps = np.linalg.norm(agents[:, None] - agents[None], axis=-1)[np.triu_indices(len(agents), 1)]
    assert gaps.min() > 2 * s.collision_distance and not v.any()


def test_reset_views_are_read_only_and_equal_the_copies():
    """Views and copies agree after a few steps (the unreset worlds' time and errors included), and
    an unseeded reset of worlds 0 and 2 continues their episodes in both."""
    envs = [bearing_env.VectorBearingEnv("paper_case2", num_worlds=3) for _ in range(2)]
    got = []
    for env, copy in zip(envs, (False, True)):
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.full((3, 3, 2), 0.5))
        env.reset_worlds([0, 2], copy=copy)
        env.step(np.full((3, 3, 2), 0.5))
        got.append(env.reset_worlds([1], seed=5, copy=copy))
        assert not env.done.any()
    (view, info), (copy, info_copy) = got
    np.testing.assert_array_equal(view, copy)
    assert info["reason"].tolist() == info_copy["reason"].tolist() == [0] * 3
    np.testing.assert_allclose(info["privileged_time"], [0.01, 0.0, 0.01])
    for k in bearing_env.INFO_KEYS:  # the views hold what the copies do
        np.testing.assert_array_equal(info[k], info_copy[k], err_msg=k)
    with pytest.raises(ValueError, match="read-only"):
        view[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        info["privileged_position_error"][0] = 1.0

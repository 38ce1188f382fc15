"""bearing_env.integrations.gymnasium.SingleFollowerEnv: one follower as a Gymnasium env, as a user's
script trains it."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bearing_env
from baselines import make_baseline
from bearing_env.integrations.gymnasium import SingleFollowerEnv
from bearing_env.rollout import rollout


def test_one_follower_passes_gymnasiums_checks_and_is_its_row_of_the_batched_env():
    env = SingleFollowerEnv("case2", follower=1, others=make_baseline("pd"))
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=5)
    vec = bearing_env.VectorBearingEnv("case2")
    rows, _ = vec.reset(seed=5)
    np.testing.assert_array_equal(obs, rows[0, 1].astype(np.float32))  # float32 by default (obs_dtype)
    assert obs.dtype == env.observation_space.dtype == np.float32 and set(info) == set(bearing_env.INFO_KEYS)
    exact = SingleFollowerEnv("case2", follower=1, obs_dtype="float64")
    np.testing.assert_array_equal(exact.reset(seed=5)[0], rows[0, 1])


def test_the_scripted_followers_act_as_their_policy_and_the_learner_as_its_actions():
    """With the learner applying PD's own force, the episode is PD's on every follower (the same as
    rolling PD out on the batched env); with no others, the other followers apply no force."""
    env = SingleFollowerEnv("case2", follower=0, others=make_baseline("pd"), horizon=1.0)
    pd = make_baseline("pd")
    obs, _ = env.reset(seed=2)
    vec = env.vec
    pd.reset(bearing_env.policy.spec_of(vec), 1)
    full = vec.observe()
    done, k = False, 0
    while not done:
        force = pd.act(full, np.array([k == 0]))[0, 0]
        obs, reward, terminated, truncated, info = env.step(force)
        full, done, k = vec.observe(), terminated or truncated, k + 1
    want = rollout(make_baseline("pd"), bearing_env.VectorBearingEnv("case2", horizon=1.0), seed=[2])
    np.testing.assert_allclose(vec.diagnostics()["position_error"][0], want.position_error[-1, 0], rtol=1e-12)
    alone = SingleFollowerEnv("case2", follower=2)
    alone.reset(seed=2)
    alone.step(np.array([3.0, -1.0]))
    ref = bearing_env.VectorBearingEnv("case2")
    ref.reset(seed=2)
    u = np.zeros((1, 3, 2))
    u[0, 2] = [3.0, -1.0]
    np.testing.assert_array_equal(alone.vec.observe(), ref.step(u)[0])  # the others at zero force
    with pytest.raises(ValueError, match=r"follower must be 0\.\.2 \(the scenario's followers\), got 3"):
        SingleFollowerEnv("case2", follower=3)
    with pytest.raises(ValueError, match="others must be a Policy"):
        SingleFollowerEnv("case2", others="pd")


def test_the_vector_form_is_a_gymnasium_vector_env_with_next_step_autoreset():
    """FollowerVectorEnv: one row per follower of every world, single_* spaces, batched spaces of
    num_envs rows; a world's rows end together, and the next step starts the world's next episode (the
    batched env's reset_worlds) with reward 0 and no termination flags."""
    from gymnasium.vector import AutoresetMode, VectorEnv

    from bearing_env.integrations.gymnasium import FollowerVectorEnv

    env = FollowerVectorEnv("case2", num_worlds=2, horizon=0.05)
    n_f, steps = 3, 5
    assert isinstance(env, VectorEnv) and env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.num_envs == 2 * n_f and env.observation_space.shape == (6, *env.single_observation_space.shape)
    ref = bearing_env.VectorBearingEnv("case2", num_worlds=2, horizon=0.05)
    obs, info = env.reset(seed=7)
    np.testing.assert_array_equal(obs, ref.reset(seed=7)[0].reshape(6, -1).astype(np.float32))
    assert set(info) == set(bearing_env.INFO_KEYS) and info["reason"].shape == (6,)
    zero = np.zeros((6, 2))
    for _ in range(steps):
        obs, rew, term, trunc, info = env.step(zero)
        want = ref.step(zero.reshape(2, 3, 2))
        np.testing.assert_array_equal(obs, want[0].reshape(6, -1).astype(np.float32))
        np.testing.assert_array_equal(rew, want[1].reshape(-1))
    assert trunc.all() and not term.any()  # the horizon: every row of both worlds
    obs, rew, term, trunc, info = env.step(np.full((6, 2), 50.0))  # ignored: the autoreset step
    np.testing.assert_array_equal(obs, ref.reset_worlds([0, 1])[0].reshape(6, -1).astype(np.float32))
    assert not (term.any() or trunc.any()) and np.all(rew == 0.0)
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros((5, 2)))

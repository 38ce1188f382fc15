"""Reward: the documented formula on the privileged errors, the failure penalty, the variants."""

import numpy as np
import pytest

import bearing_env
from bearing_env.vector import REWARD_KINDS


def _decades_left(e):
    return np.clip(1 - np.log10(np.maximum(e, 1e-3) / 1e-3) / 4, 0, 1)


@pytest.mark.parametrize("kind", sorted(REWARD_KINDS))
def test_reward_formula(kind):
    cfg = bearing_env.RewardConfig(kind, w_position=0.7, w_velocity=0.2, w_effort=1e-3)
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=3, reward=cfg)
    env.reset(seed=0)
    u = np.random.default_rng(0).uniform(-5, 5, (3, 3, 2))
    _, rew, _, _, info = env.step(u)
    pv = {k: info[f"privileged_{k}"] for k in ("position_error", "velocity_error", "bearing_error")}
    formulas = {  # every kind of REWARD_KINDS: a new one needs its formula here
        "tracking": lambda: np.exp(-(0.7 * pv["position_error"] + 0.2 * pv["velocity_error"])),
        "bearing": lambda: np.exp(-0.7 * pv["bearing_error"]),
        "log": lambda: (_decades_left(pv["position_error"]) + 0.2 * _decades_left(pv["velocity_error"])) / 1.2,
    }
    np.testing.assert_allclose(rew, formulas[kind]() - 1e-3 * np.sum(u**2, -1), rtol=1e-12)


def test_closer_is_better_and_failure_is_penalised():
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=2, collision_distance=0.5)
    near = np.asarray(bearing_env.paper.PAPER_TARGET)[3:] + 0.01
    env.reset(seed=0, options={"follower_positions": np.stack([near, near + 0.5])})
    _, rew, *_ = env.step(np.zeros((2, 3, 2)))
    assert np.all(rew[0] > rew[1]) and np.all(rew[0] <= 1)
    crash = near.copy()
    crash[0] = np.asarray(bearing_env.paper.PAPER_TARGET[0]) + [0.51, 0.0]
    env.reset(
        seed=0,
        options={
            "follower_positions": np.stack([crash, near]),
            "follower_velocities": np.stack([[[-5.0, 0], [0, 0], [0, 0]], np.zeros((3, 2))]),
        },
    )
    _, rew, term, *_ = env.step(np.zeros((2, 3, 2)))
    assert term.tolist() == [True, False]
    assert np.all(rew[0] < -env.reward_config.failure_penalty + 1)


def test_unknown_reward_kind():
    with pytest.raises(ValueError, match="unknown reward kind"):
        bearing_env.VectorBearingEnv(reward="distance")


def test_log_reward_counts_decades_between_10_m_and_1_mm():
    env = bearing_env.VectorBearingEnv(
        "paper_case1",
        num_worlds=4,
        reward=bearing_env.RewardConfig("log", w_velocity=0.0, w_effort=0.0),
        divergence_distance=100.0,
    )
    target = np.asarray(bearing_env.paper.PAPER_TARGET)[3:]
    offsets = np.array([1e-4, 1e-2, 1.0, 20.0])  # m, along x: below the floor, 2 decades, 4 decades, past 10 m
    starts = np.stack([target + [o, 0.0] for o in offsets])
    env.reset(seed=0, options={"follower_positions": starts, "follower_velocities": np.zeros((4, 3, 2))})
    env.set_max_cycles(10)
    _, rew, *_ = env.step(np.zeros((4, 3, 2)))
    err = env.diagnostics()["position_error"]
    np.testing.assert_allclose(rew, _decades_left(err), rtol=1e-12)
    assert rew[0].min() > 0.99 and abs(rew[1].mean() - 0.75) < 0.05 and abs(rew[2].mean() - 0.25) < 0.05
    assert np.all(rew[3] == 0.0)

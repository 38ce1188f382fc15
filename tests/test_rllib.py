"""RLlib's own PettingZoo adapter and multi-agent PPO with parameter sharing (examples/rllib_ppo.py)."""

import math
import runpy
from pathlib import Path

import pytest

pytest.importorskip("ray.rllib")

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "rllib_ppo.py"


@pytest.mark.slow
@pytest.mark.alone
def test_rllib_trains_shared_ppo_and_its_policy_is_scored_by_the_benchmark():
    main = runpy.run_path(str(EXAMPLE))["main"]
    res = main(["--scenario", "case2", "--iterations", "2", "--horizon", "1", "--batch", "400"])
    assert res["iterations"] == 2
    assert math.isfinite(res["episode_return_mean"])  # episodes of 1 s end within the first batch
    assert math.isfinite(res["final_position_error"])


def test_rllib_wraps_the_env_and_renders_as_rllib_calls_it():
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    import bearing_env

    env = ParallelPettingZooEnv(bearing_env.parallel_env("case2", horizon=0.1, render_mode="rgb_array"))
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(env.get_agent_ids())
    obs, rew, term, trunc, infos = env.step({a: env.action_space[a].sample() for a in obs})
    assert set(rew) == set(obs) and "__all__" in term
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3

"""TorchRL: the batched EnvBase (the VMAS route) and PettingZoo's wrapper over the ParallelEnv,
both with TorchRL's own spec checks; privileged diagnostics never in a policy's input keys."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

import bearing_env  # noqa: E402
from bearing_env.integrations.torchrl import GROUP, BearingTorchEnv  # noqa: E402


@pytest.mark.parametrize("scenario", ["paper_case1", "gravity3d_f4"])
def test_batched_env_passes_torchrls_spec_check(scenario):
    env = BearingTorchEnv(scenario, num_worlds=3, max_cycles=8)
    check_env_specs(env)
    td = env.rollout(20, break_when_any_done=False)  # crosses two auto-resets
    s = env.vec.scenario
    assert td[GROUP, "observation"].shape == (3, 20, s.n_f, env.vec.layout.size)
    assert td["next", GROUP, "reward"].shape == (3, 20, s.n_f, 1)
    assert td["next", "truncated"].sum() == 3 * 2 and not td["next", "terminated"].any()


def test_batched_env_matches_the_vector_env_and_resets_only_masked_worlds():
    env = BearingTorchEnv("case1_random_start", num_worlds=2, seed=5)
    ref = bearing_env.VectorBearingEnv("case1_random_start", num_worlds=2)
    td = env.reset()
    ref_obs, _ = ref.reset(seed=5)
    np.testing.assert_array_equal(td[GROUP, "observation"].numpy(), ref_obs.astype(np.float32))
    u = np.random.default_rng(0).uniform(-5, 5, (2, 3, 2)).astype(np.float32)
    td[GROUP, "action"] = torch.as_tensor(u)
    out = env.step(td)["next"]
    ref_obs, ref_rew, *_ = ref.step(u.astype(np.float64))
    np.testing.assert_array_equal(out[GROUP, "observation"].numpy(), ref_obs.astype(np.float32))
    np.testing.assert_allclose(out[GROUP, "reward"].numpy()[..., 0], ref_rew, rtol=1e-6)
    before = env.vec.state().copy()
    mask = torch.tensor([[True], [False]])
    env.reset(out.select().set("_reset", mask))
    after = env.vec.state()
    assert not np.array_equal(after[0], before[0]) and np.array_equal(after[1], before[1])


def test_pettingzoo_wrapper_takes_the_env_as_is_with_the_batched_envs_info_keys():
    """One info convention: TorchRL's PettingZooWrapper over the ParallelEnv finds the batched env's
    info keys (it casts them to float32, its own choice); policies read the observation only."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    env = PettingZooWrapper(env=bearing_env.parallel_env("paper_case1", max_cycles=5), use_mask=False)
    check_env_specs(env)
    obs_keys = [k for k in env.observation_spec.keys(True, True) if k[-1] == "observation"]
    assert obs_keys == [("follower", "observation")]
    wrapped = {k[-1] for k in env.observation_spec.keys(True, True) if "info" in k}
    batched = BearingTorchEnv("paper_case1", num_worlds=1)
    ours = {k[-1] for k in batched.observation_spec.keys(True, True) if "info" in k}
    assert wrapped == ours == set(bearing_env.INFO_KEYS)


def test_a_stock_float32_actor_acts_through_pettingzoo_wrapper_without_a_cast():
    """The ParallelEnv's observations are float32 (obs_dtype), so TorchRL's own MultiAgentMLP actor runs on
    PettingZooWrapper as it is (float64 ones raised 'mat1 and mat2 must have the same dtype' without
    DoubleToFloat); obs_dtype="float64" gives float64 specs."""
    from tensordict.nn import TensorDictModule
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.modules import MultiAgentMLP

    env = PettingZooWrapper(env=bearing_env.parallel_env("case2", max_cycles=4), use_mask=False)
    assert env.observation_spec["follower", "observation"].dtype == torch.float32
    n_f, size = env.observation_spec["follower", "observation"].shape
    net = MultiAgentMLP(size, 2, n_agents=n_f, centralised=False, share_params=True, depth=1, num_cells=8)
    actor = TensorDictModule(lambda x: torch.tanh(net(x)), [("follower", "observation")], [("follower", "action")])
    td = env.rollout(4, actor)
    assert td["follower", "action"].shape == (4, n_f, 2) and td["next", "follower", "reward"].isfinite().all()
    wide = PettingZooWrapper(env=bearing_env.parallel_env("case2", max_cycles=4, obs_dtype="float64"), use_mask=False)
    assert wide.observation_spec["follower", "observation"].dtype == torch.float64


def test_info_done_and_vmas_names_per_follower():
    """The tensordict's info equals the ParallelEnv's info of the same episode, key by key; done,
    terminated and truncated are per follower as well as per world; n_agents and render as in VmasEnv."""
    env = BearingTorchEnv("paper_case2", num_worlds=2, seed=4, max_cycles=3, group="agents")
    par = bearing_env.parallel_env("paper_case2", max_cycles=3)
    td = env.reset()
    _, info = par.reset(seed=4)
    u = np.random.default_rng(1).uniform(-200, 200, (2, 3, 2)).astype(np.float32)  # beyond u_max: clipped
    for _ in range(3):
        td["agents", "action"] = torch.as_tensor(u)
        td = env.step(td)["next"]
        _, _, term, trunc, info = par.step({a: u[0, f] for f, a in enumerate(par.possible_agents)})
    assert env.n_agents == 3 and env.agent_names == par.possible_agents
    for k in bearing_env.INFO_KEYS:
        got = td["agents", "info", k][0].numpy()
        np.testing.assert_allclose(got, [info[a][k] for a in par.possible_agents], rtol=1e-12, err_msg=k)
        assert got.dtype == (np.int64 if k in ("reason", "clipped") else np.float64)
    assert bearing_env.REASONS[int(td["agents", "info", "reason"][0, 0])] == "horizon"
    assert td["agents", "info", "clipped"].max() > 0
    for k in ("done", "truncated", "terminated"):
        assert td["agents", k].shape == (2, 3, 1)
        assert td["agents", k].all() == td[k].all() == (k != "terminated")
    frame = env.render(mode="rgb_array", env_index=1)
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8 and frame.std() > 0
    with pytest.raises(ValueError, match="world must be in 0..1"):
        env.render(env_index=2)
    with pytest.raises(TypeError, match="visualize_when_rgb"):
        env.render(visualize_when_rgb=True)


def test_torchrls_multiagent_ppo_tutorial_runs_with_the_group_name_as_the_only_change(tmp_path, monkeypatch):
    """TorchRL's own MAPPO tutorial (v0.11.1, tests/data), written for VmasEnv: the env built here, its
    ("agents", ...) keys renamed ("followers", ...), and smaller sizes; then its render recipe."""
    import re
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    source = (Path(__file__).parent / "data" / "torchrl_multiagent_ppo.py").read_text()
    env_call = re.search(r"\nenv = VmasEnv\(.*?\n\)\n", source, re.S)
    assert env_call and '"agents"' in source
    source = source.replace(
        env_call.group(0), "\nenv = BearingTorchEnv('case2', num_worlds=num_vmas_envs, max_cycles=max_steps, seed=0)\n"
    ).replace('"agents"', '"followers"')
    sizes = {"frames_per_batch": "600", "n_iters": "2", "num_epochs": "2", "minibatch_size": "200"}
    for name, value in sizes.items():
        source, n = re.subn(rf"^{name} = [\d_]+", f"{name} = {value}", source, flags=re.M)
        assert n == 1, name
    monkeypatch.chdir(tmp_path)
    scope = {"BearingTorchEnv": BearingTorchEnv, "__name__": "tutorial"}
    exec(compile(source, "torchrl_multiagent_ppo.py", "exec"), scope)
    rewards = scope["episode_reward_mean_list"]
    assert len(rewards) == 2 and np.all(np.isfinite(rewards))
    env, policy = scope["env"], scope["policy"]
    env.frames = []
    with torch.no_grad():  # the tutorial's Colab render recipe, PIL aside
        env.rollout(
            max_steps=5,
            policy=policy,
            callback=lambda e, td: e.frames.append(e.render(mode="rgb_array")),
            auto_cast_to_device=True,
            break_when_any_done=False,
        )
    assert len(env.frames) >= 4 and env.frames[0].shape == (480, 480, 3)  # TorchRL calls it between steps
    assert not np.array_equal(env.frames[0], env.frames[-1])  # the followers moved


def test_the_mappo_example_trains_through_torchrls_collector_and_loss():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "torchrl_mappo.py"
    spec = importlib.util.spec_from_file_location("torchrl_mappo", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    history = example.train("paper_case2", iterations=2, num_worlds=4, steps_per_batch=16, epochs=1)
    assert len(history) == 2 and all(np.isfinite(history))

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


def test_pettingzoo_wrapper_takes_the_env_as_is_and_privileged_values_stay_out_of_the_observation():
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    env = PettingZooWrapper(env=bearing_env.parallel_env("paper_case1", max_cycles=5), use_mask=False)
    check_env_specs(env)
    obs_keys = [k for k in env.observation_spec.keys(True, True) if k[-1] == "observation"]
    assert obs_keys == [("follower", "observation")]
    info = [k for k in env.observation_spec.keys(True, True) if "info" in k]
    assert {k[-1] for k in info} == {"reason", "clipped", *bearing_env.PRIVILEGED}
    batched = BearingTorchEnv("paper_case1", num_worlds=1)
    assert not any("privileged" in "/".join(map(str, k)) for k in batched.observation_spec.keys(True, True))


def test_the_mappo_example_trains_through_torchrls_collector_and_loss():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "torchrl_mappo.py"
    spec = importlib.util.spec_from_file_location("torchrl_mappo", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    history = example.train("paper_case2", iterations=2, num_worlds=4, steps_per_batch=16, epochs=1)
    assert len(history) == 2 and all(np.isfinite(history))

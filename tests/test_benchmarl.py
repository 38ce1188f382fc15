"""BenchMARL's own experiment runner on a bearing-formation task (examples/benchmarl_mappo.py)."""
import runpy
from pathlib import Path

import pytest

pytest.importorskip("benchmarl")

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "benchmarl_mappo.py"


def test_every_scenario_is_a_benchmarl_task_of_the_batched_env():
    import bearing_env
    from bearing_env.integrations.benchmarl import BearingTask
    from bearing_env.integrations.torchrl import GROUP

    assert {t.name.lower() for t in BearingTask} == set(bearing_env.list_scenarios())
    task = BearingTask.RAND2D_F6.get_task(config={"horizon": 0.5})
    env = task.get_env_fun(num_envs=4, continuous_actions=True, seed=0, device="cpu")()
    assert env.batch_size == (4,) and task.max_steps(env) == 50
    assert task.group_map(env) == {GROUP: [f"follower_{i}" for i in range(3, 9)]}
    assert set(task.observation_spec(env).keys(True, True)) == {(GROUP, "observation")}  # no state, no diagnostics
    assert set(task.state_spec(env).keys()) == {"state"}


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["mappo", "ippo", "masac"])
def test_benchmarl_trains_on_a_bearing_task_with_its_own_runner(algorithm, tmp_path):
    from bearing_env.integrations.torchrl import GROUP

    exp = runpy.run_path(str(EXAMPLE))["experiment"](algorithm, "case2", iterations=1, envs=8, frames=800,
                                                     horizon=1.0, folder=str(tmp_path))
    exp.run()
    assert exp.n_iters_performed == 1 and exp.total_frames == 800
    assert set(exp.policy.in_keys) == {(GROUP, "observation")}  # the policy reads observations only

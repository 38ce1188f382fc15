"""BenchMARL: the task class, its typed config and shipped YAMLs, rendering, and BenchMARL's own
experiment runner on a bearing-formation task (examples/benchmarl_mappo.py)."""

import runpy
from pathlib import Path

import pytest

pytest.importorskip("benchmarl")

import bearing_env  # noqa: E402
from bearing_env.integrations import benchmarl as bm  # noqa: E402
from bearing_env.integrations.benchmarl import BearingTask  # noqa: E402
from bearing_env.integrations.torchrl import GROUP  # noqa: E402
from bearing_env.registry import SCENARIOS  # noqa: E402

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "benchmarl_mappo.py"


def test_every_scenario_is_a_benchmarl_task_of_the_batched_env():
    assert set(bearing_env.list_scenarios()) <= {t.name.lower() for t in BearingTask}
    task = BearingTask.RAND2D_F6.get_task(config={"horizon": 0.5})
    env = task.get_env_fun(num_envs=4, continuous_actions=True, seed=0, device="cpu")()
    assert env.batch_size == (4,) and task.max_steps(env) == 50
    assert task.group_map(env) == {GROUP: [f"follower_{i}" for i in range(3, 9)]}
    assert set(task.observation_spec(env).keys(True, True)) == {(GROUP, "observation")}  # no state, no diagnostics
    assert set(task.state_spec(env).keys()) == {"state"}
    assert {k[-1] for k in task.info_spec(env).keys(True, True)} == set(bearing_env.INFO_KEYS)


def test_every_scenario_has_its_yaml_generated_and_get_from_yaml_reads_it(tmp_path):
    """get_from_yaml() reads the YAML task_yaml generates for the scenario (none is stored, so none can
    be stale); `python -m bearing_env.integrations.benchmarl DIR` writes one file per scenario, which
    get_from_yaml(path) reads back to the same task."""
    import subprocess
    import sys

    subprocess.run([sys.executable, "-m", "bearing_env.integrations.benchmarl", str(tmp_path)], check=True)
    written = {p.stem for p in (tmp_path / "bearing_formation").glob("*.yaml")}
    assert written == set(bearing_env.list_scenarios())
    assert (tmp_path / "bearing_formation" / "case2.yaml").read_text() == bm.task_yaml("case2")
    assert (
        BearingTask.CASE2.get_from_yaml(str(tmp_path / "bearing_formation" / "case2.yaml")).config
        == BearingTask.CASE2.get_from_yaml().config
    )
    task = BearingTask.GRAVITY3D_F6.get_from_yaml()
    assert task.config == {
        "horizon": None,
        "reward": "log",
        "max_cycles": None,
        "overrides": {},
        "features": "all",
        "normalized": False,
    }


@pytest.mark.parametrize(
    "config, message",
    [
        ({"horizn": 5.0}, r"unknown config key\(s\) \['horizn'\]"),
        ({"u_max": 50.0}, r"Scenario fields such as \['u_max'\] go under overrides"),
        ({"reward": "trackng"}, "unknown reward 'trackng'"),
        ({"horizon": -1.0}, "horizon must be a positive number"),
        ({"overrides": {"umax": 1.0}}, r"overrides \['umax'\] are not Scenario fields"),
        ({"overrides": {"u_max": -1.0}}, "u_max"),
        ({"max_cycles": 0}, "max_cycles must be a positive integer"),
        ({"features": "no_pos"}, "unknown features 'no_pos'"),
    ],
)
def test_a_bad_task_config_fails_when_the_task_is_built(config, message):
    with pytest.raises(ValueError, match=message):
        BearingTask.CASE2.get_task(config=config)


def test_overrides_reach_the_env():
    task = BearingTask.CASE2.get_task(config={"max_cycles": 7, "reward": "log", "overrides": {"u_max": 40.0}})
    env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=0, device="cpu")()
    assert env.vec.max_cycles == 7 and env.vec.scenario.u_max == 40.0 and env.vec.reward_config.kind == "log"


def test_a_scenario_registered_after_import_is_a_task():
    name = "benchmarl_late_triangle"
    bearing_env.register_scenario(name, lambda: bearing_env.random_formation(3, 2, 2, seed=4, horizon=0.3))
    try:
        task = BearingTask[name.upper()].get_from_yaml()  # no YAML ships for it: the defaults
        env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=0, device="cpu")()
        assert getattr(BearingTask, name.upper()) is BearingTask[name.upper()] and env.vec.scenario.n_f == 2
        assert len(env.rollout(3)) == 2
    finally:
        SCENARIOS._items.pop(name)


def test_render_says_once_that_benchmarls_video_path_is_missing(monkeypatch):
    task = BearingTask.CASE2.get_task(config={"max_cycles": 6})
    env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=0, device="cpu")()
    monkeypatch.setattr(bm, "_WARNED", False)
    monkeypatch.setattr(bm.importlib.util, "find_spec", lambda name: None)
    with pytest.warns(RuntimeWarning, match="VideoCallback"):
        assert not task.has_render(env)
    frame = type(task).render_callback(None, env, None)  # BenchMARL's own callback: env.render(mode="rgb_array")
    assert frame.shape == (480, 480, 3)


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["mappo", "ippo", "masac"])
def test_benchmarl_trains_on_a_bearing_task_with_its_own_runner(algorithm, tmp_path):
    folder = tmp_path / "not" / "there"  # the example creates it
    exp = runpy.run_path(str(EXAMPLE))["experiment"](
        algorithm,
        "case2",
        iterations=1,
        envs=8,
        frames=800,
        horizon=1.0,
        folder=str(folder),
        video=algorithm == "mappo",
    )
    exp.run()
    assert exp.n_iters_performed == 1 and exp.total_frames == 800
    assert set(exp.policy.in_keys) == {(GROUP, "observation")}  # the policy reads observations only
    videos = list(Path(exp.folder_name).glob("videos/*.mp4"))
    assert len(videos) == (algorithm == "mappo") and all(v.stat().st_size > 0 for v in videos)

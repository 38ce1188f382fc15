"""dm_control's suite test: every registered baseline acts on every kind of scenario; registries,
plugins and the CLI listing."""

import json

import numba
import numpy as np
import pytest

import bearing_env
from baselines import BASELINES, load_factory, make_baseline, register_baseline
from baselines.base import CompiledPolicy
from bearing_env.policy import spec_of
from bearing_env.registry import SCENARIOS, Registry, suite
from bearing_env.rollout import rollout
from benchmark.cli import main


@pytest.mark.parametrize("name", BASELINES.names())
@pytest.mark.parametrize("scenario", ["paper_case2", "random_3d"])
def test_every_baseline_runs_an_episode_from_observations_alone(name, scenario):
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=3, horizon=0.5)
    r = rollout(make_baseline(name), env, seed=0)
    assert np.all(np.isfinite(r.u)) and np.all(np.isfinite(r.position_error))
    assert r.u.shape[1:] == (3, env.n_f, env.d)
    # world 0's actions depend on world 0's observations only
    policy = make_baseline(name)
    policy.reset(spec_of(env), 3)
    obs, _ = env.reset(seed=1)
    other = obs.copy()
    other[1:] += np.random.default_rng(0).normal(size=other[1:].shape)
    start = np.ones(3, bool)
    a = policy.act(obs, start)
    policy.reset(spec_of(env), 3)
    b = policy.act(other, start)
    np.testing.assert_array_equal(a[0], b[0])
    with pytest.raises(ValueError, match="expected shape"):
        policy.act(obs[:, :, :-1], start)


def test_registry_refuses_bad_registrations():
    reg = Registry("thing")
    reg.register("a", dict, tags=("train", "2d"))
    with pytest.raises(ValueError, match="already registered"):
        reg.register("a", dict)
    with pytest.raises(ValueError, match="at most one of"):
        reg.register("b", dict, tags=("train", "test"))
    with pytest.raises(ValueError, match="callable"):
        reg.register("c", 3)
    with pytest.raises(ValueError, match="unknown thing 'zz'"):
        reg.get("zz")
    assert reg.names("2d") == ["a"] and reg.get("a").split == "train"


def test_every_name_works_everywhere():
    """A suite scenario is a name like any other: env factories, certify, make_scenario."""
    from bearing_env.certify import certify

    for name in ("case1_heavy", "rand3d_f4", "paper_case2"):
        env = bearing_env.parallel_env(name)
        assert env.scenario.name == name
        assert certify(name).lambda_min_Bff > 0
    assert [e.name for e in suite("quick+3d")] == ["gen3d"]


def test_external_controller_by_module_factory(tmp_path, monkeypatch):
    (tmp_path / "my_controllers.py").write_text(
        "from baselines import BearingPD\ndef stiff(**kw):\n    return BearingPD(k_p=60.0, k_v=20.0)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    policy = make_baseline("my_controllers:stiff")
    assert policy.gains.k_p == 60.0
    with pytest.raises(ValueError, match="has no attribute"):
        load_factory("my_controllers:missing")
    with pytest.raises(ValueError, match="expected module:factory"):
        load_factory("my_controllers")
    register_baseline("stiff_pd_test", load_factory("my_controllers:stiff"))
    try:
        assert make_baseline("stiff_pd_test").gains.k_v == 20.0
    finally:
        BASELINES._items.pop("stiff_pd_test")


@pytest.mark.slow
def test_plugin_module_reaches_the_leaderboard_through_the_cli(tmp_path, monkeypatch, capsys):
    """One module registering a scenario and a baseline; --import makes both known to every command."""
    (tmp_path / "my_plugin.py").write_text(
        "import bearing_env, baselines\n"
        "bearing_env.register_scenario('plugin_triangle', lambda: bearing_env.random_formation("
        "3, 2, 2, seed=3, horizon=0.5), tags=('plugin', 'nominal', 'test', '2d', 'sampled'), seeds=(1, 2))\n"
        "baselines.register_baseline('plugin_pd', lambda: baselines.BearingPD(k_v=12.0))\n"
    )
    tmp_path.chmod(0o755)  # its followers run as other uids (benchmark.sandbox)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        assert main(["--import", "my_plugin", "scenarios", "--tags", "plugin"]) == 0
        listing = capsys.readouterr().out
        assert "plugin_triangle" in listing and "plugin_pd" in listing
        out = tmp_path / "lb"
        assert (
            main(["--import", "my_plugin", "leaderboard", "--suite", "plugin", "--out", str(out), "--workers", "1"])
            == 0
        )
        board = json.loads((out / "leaderboard.json").read_text())
        assert "plugin_pd" in board["isolation"] and not board["centralised"]  # ranked, not set aside
        assert board["meta"]["private_draw"]["submitted"] == ["plugin_pd"]  # a plugin's baseline is a submission
    finally:
        SCENARIOS._items.pop("plugin_triangle", None)
        BASELINES._items.pop("plugin_pd", None)
    assert main(["--import", "no_such_module_here", "scenarios"]) == 2


@numba.njit
def _damping_law(obs, u, k):
    B, n_f, d = u.shape
    size = obs.shape[2]
    for b in range(B):
        for f in range(n_f):
            for a in range(d):
                u[b, f, a] = -k * obs[b, f, size - d + a]  # damp the own velocity


class _Damping(CompiledPolicy):
    """A baseline written as a user would: a compiled law, its class, one registration."""

    law = _damping_law

    def __init__(self, k: float = 1.0):
        self.k = k

    def compiled(self, episode_start):
        return _damping_law, (self.k,)


def test_a_baseline_is_one_file_and_one_registration():
    """The registration declares what the rest reads: bearing tune's space (and --all), warmup's
    kernel groups, the leaderboard's entries and the CLI's list; nothing else is edited."""
    from baselines import tunable, tuning_space
    from benchmark.entries import analytic_entries
    from benchmark.warmup import law_groups

    register_baseline("damping_test", _Damping, tags=("test",), space={"k": (0.1, 10.0)})
    try:
        assert "damping_test" in tunable() and tuning_space("damping_test") == {"k": (0.1, 10.0)}
        assert "damping_test" in [n for g in law_groups(2) for n in g]
        assert [n for g in law_groups(2) for n in g].count("damping_test") == 1
        assert "damping_test" in [e.name for e in analytic_entries()]
        r = rollout(
            make_baseline("damping_test", k=2.0), bearing_env.VectorBearingEnv("paper_case2"), seed=0, max_steps=20
        )
        assert r.steps.tolist() == [20]
        with pytest.raises(ValueError, match="no tuning space; tunable entries: .*damping_test"):
            tuning_space("zero")
        with pytest.raises(ValueError, match=r"space\['k'\] must be \(low, high\)"):
            register_baseline("damping_bad", _Damping, space={"k": (1.0, 0.5)})
    finally:
        BASELINES._items.pop("damping_test")


def test_a_rate_tag_must_match_the_control_period():
    """One definition of faithful (registry.rate_of: control period <= FAITHFUL_MAX_DT): every registered
    scenario's rate tag agrees with it, and a scenario tagged faithful at 100 Hz is refused by name."""
    from bearing_env.registry import RATES, SCENARIOS, make_scenario, rate_of, register_scenario

    for item in SCENARIOS:
        if item.distribution is None and item._one_of(RATES):
            assert item._one_of(RATES) == rate_of(make_scenario(item.name)), item.name
    register_scenario("mislabelled_rate", lambda: make_scenario("paper_case1"), tags=("faithful", "test", "2d"))
    try:
        with pytest.raises(ValueError, match="'mislabelled_rate' is tagged 'faithful' but its control period 0.01 s"):
            make_scenario("mislabelled_rate")
    finally:
        SCENARIOS._items.pop("mislabelled_rate")


def test_a_scenario_file_works_wherever_a_name_does(tmp_path, capsys):
    """examples/my_formation.toml as a scenario name: make_scenario, the ParallelEnv and bearing rollout
    (not only certify) take the file's path."""
    import json
    from pathlib import Path

    import bearing_env
    from bearing_env.registry import make_scenario
    from benchmark.cli import main

    path = Path(__file__).resolve().parents[1] / "examples" / "my_formation.toml"
    s = make_scenario(str(path), horizon=1.0)
    assert (s.n_l, s.n_f, s.horizon) == (2, 1, 1.0)
    env = bearing_env.parallel_env(str(path))
    obs, _ = env.reset(seed=0)
    assert list(obs) == env.possible_agents and env.scenario.n_f == 1
    assert main(["rollout", "--scenario", str(path), "--policy", "pd", "--horizon", "1", "--out", str(tmp_path)]) == 0
    (record,) = tmp_path.glob("*.json")
    assert json.loads(record.read_text())["scenario"] == "my_formation"

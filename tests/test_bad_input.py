"""Bad input gets a ValueError that names the problem; the env never emits NaN or inf."""

import badinput
import numpy as np
import pytest

import bearing_env
from bearing_env.paper import PAPER_TARGET


@pytest.fixture
def env():
    e = bearing_env.parallel_env()
    e.reset(seed=0)
    return e


def zeros(env):
    return {a: np.zeros(2, np.float32) for a in env.agents}


@pytest.mark.parametrize(
    "bad,match",
    [
        (np.array([np.nan, 0.0]), "follower_4.*NaN"),
        (np.array([np.inf, 0.0]), "follower_4.*inf"),
        (np.zeros(3), r"follower_4.*shape \(2,\)"),
        (np.array(["a", "b"]), "follower_4.*dtype"),
        (np.array([1 + 1j, 0]), "follower_4.*dtype"),
    ],
)
def test_bad_action_names_agent_and_problem(env, bad, match):
    before = env.state().copy()
    act = zeros(env)
    act["follower_4"] = bad
    with pytest.raises(ValueError, match=match):
        env.step(act)
    np.testing.assert_array_equal(env.state(), before)  # nothing was advanced
    env.step(zeros(env))  # and the env still works


def test_missing_and_unknown_agents(env):
    act = zeros(env)
    del act["follower_5"]
    with pytest.raises(ValueError, match="no action for agent.*follower_5"):
        env.step(act)
    act = zeros(env)
    act["leader_0"] = np.zeros(2)
    with pytest.raises(ValueError, match="unknown agent.*leader_0"):
        env.step(act)
    with pytest.raises(ValueError, match="unknown agent"):
        env.observation_space("follower_0")


def test_step_after_end_is_an_error():
    env = bearing_env.parallel_env(max_cycles=2)
    env.reset(seed=0)
    env.step(zeros(env))
    _, _, _, trunc, info = env.step(zeros(env))
    assert all(trunc.values()) and bearing_env.REASONS[info["follower_3"]["reason"]] == "horizon"
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step({})


def test_vector_step_before_reset_is_an_error():
    env = bearing_env.VectorBearingEnv(num_worlds=2)
    with pytest.raises(RuntimeError, match="never reset"):
        env.step(np.zeros((2, 3, 2)))


def test_unknown_scenario_and_options():
    with pytest.raises(ValueError, match="unknown scenario 'nope'.*paper_case1"):
        bearing_env.parallel_env("nope")
    env = bearing_env.parallel_env()
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"leader_positions": np.zeros((3, 2))})
    with pytest.raises(ValueError, match="follower_positions.*shape"):
        env.reset(options={"follower_positions": np.zeros((2, 2))})
    with pytest.raises(ValueError, match="follower_positions.*NaN"):
        env.reset(options={"follower_positions": np.full((3, 2), np.nan)})
    with pytest.raises(ValueError, match="coincide"):
        env.reset(options={"follower_positions": np.zeros((3, 2))})
    with pytest.raises(ValueError, match="render_mode"):
        bearing_env.parallel_env(render_mode="ascii")


def test_reset_options_set_initial_conditions():
    env = bearing_env.parallel_env("paper_case2")
    p0 = np.array([[-3.0, 1.0], [1.0, -3.0], [3.0, 3.0]])
    v0 = np.array([[0.1, 0.0], [0.0, 0.2], [-0.1, 0.1]])
    obs, _ = env.reset(seed=0, options={"follower_positions": p0, "follower_velocities": v0})
    for f, a in enumerate(env.agents):
        o = env.layout.unpack(obs[a])
        np.testing.assert_allclose(o.p, p0[f], rtol=1e-6)
        np.testing.assert_allclose(o.v, v0[f], rtol=1e-6)


def test_divergence_ends_with_reason_and_finite_output():
    """Full-force pushes apart: the episode ends as diverged, never emitting NaN or inf."""
    env = bearing_env.parallel_env(u_max=1e6, divergence_distance=20.0)
    env.reset(seed=0)
    for _ in range(1000):
        acts = {a: np.array([1e6, -1e6]) for a in env.agents}
        obs, rew, term, trunc, info = env.step(acts)
        for a in obs:
            assert np.all(np.isfinite(obs[a])) and np.isfinite(rew[a])
        if not env.agents:
            break
    assert all(term.values())
    assert bearing_env.REASONS[info["follower_3"]["reason"]] == "diverged"


def test_non_finite_state_is_caught(monkeypatch):
    """A plant that produces NaN (huge forces on a tiny payload-free mass) ends the episode
    with the last finite state kept."""
    env = bearing_env.parallel_env(
        model=bearing_env.FollowerModel("double_integrator", (1e-300,)), u_max=1e30, divergence_distance=1e300
    )
    env.reset(seed=0)
    obs, rew, term, _, info = env.step({a: np.array([1e30, 1e30]) for a in env.agents})
    assert all(term.values()) and bearing_env.REASONS[info["follower_3"]["reason"]] == "diverged"
    assert np.all(np.isfinite(env.state()))
    assert all(np.all(np.isfinite(o)) for o in obs.values())


def test_collision_ends_with_reason():
    env = bearing_env.parallel_env(collision_distance=0.5)
    p = np.asarray(PAPER_TARGET)[3:].copy()
    p[0] = np.asarray(PAPER_TARGET[0]) + [0.6, 0.0]  # follower 3 next to leader 0
    env.reset(seed=0, options={"follower_positions": p, "follower_velocities": [[-1.0, 0], [0, 0], [0, 0]]})
    for _ in range(100):
        _, _, term, _, info = env.step(zeros(env))
        if not env.agents:
            break
    assert all(term.values()) and bearing_env.REASONS[info["follower_3"]["reason"]] == "collision"
    assert info["follower_3"]["privileged_min_distance"] < 0.5


def test_clipped_actions_are_counted():
    env = bearing_env.parallel_env(u_max=1.0)
    env.reset(seed=0)
    act = zeros(env)
    act["follower_3"] = np.array([5.0, 0.0])
    _, _, _, _, info = env.step(act)
    assert info["follower_3"]["clipped"] == 1 and info["follower_4"]["clipped"] == 0


# ---------------------------------------------------------------- the bad-input table (tests/badinput.py)


def _case_id(c):
    return f"{c.entry}:{c.code[:60]}"


@pytest.mark.parametrize("case", badinput.CASES, ids=_case_id)
def test_every_bad_input_is_refused_with_a_named_error(case, tmp_path):
    if case.needs:
        pytest.importorskip(case.needs)
    with pytest.raises((ValueError, RuntimeError), match=case.match):
        badinput.run_case(case, tmp_path)
    assert not (tmp_path / "pwned").exists()


@pytest.mark.parametrize("argv,match", badinput.CLI_CASES, ids=lambda x: " ".join(x) if isinstance(x, list) else "")
def test_every_bad_cli_input_is_one_clear_error(argv, match, tmp_path, capsys):
    from benchmark.cli import main

    try:
        rc = main([a.format(tmp=tmp_path) for a in argv])
    except SystemExit as e:  # argparse's own refusal
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and match in err and "Traceback" not in err, err

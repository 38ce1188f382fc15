"""The whole pettingzoo.test suite, for every registered scenario (make check: one per track and dimension)."""

import functools
import pickle
import types

import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test, state_test

import bearing_env

SCENARIOS = bearing_env.list_scenarios()


def _families() -> set[str]:
    """One scenario per (track, dimension): the part of the suite make check runs (make test runs all)."""
    from bearing_env.registry import SCENARIOS as REGISTERED
    from bearing_env.registry import TRACKS

    first: dict = {}
    for name in SCENARIOS:
        tags = REGISTERED.get(name).tags
        first.setdefault(
            (next((t for t in tags if t in TRACKS), ""), next((t for t in tags if t in ("2d", "3d")), "")), name
        )
    return set(first.values())


FAMILIES = _families()
CASES = [n if n in FAMILIES else pytest.param(n, marks=pytest.mark.integration) for n in SCENARIOS]


def module_for(name):
    """A module-like namespace with the factories, as pettingzoo.test expects of an env module."""
    return types.SimpleNamespace(
        parallel_env=functools.partial(bearing_env.parallel_env, name),
        env=functools.partial(bearing_env.env, name),
        raw_env=functools.partial(bearing_env.raw_env, name),
    )


@pytest.mark.parametrize("name", CASES)
def test_parallel_api(name):
    parallel_api_test(bearing_env.parallel_env(name), num_cycles=1000)


@pytest.mark.parametrize("name", CASES)
def test_aec_api(name):
    api_test(bearing_env.env(name), num_cycles=200)


@pytest.mark.parametrize("name", CASES)
def test_parallel_seed(name):
    parallel_seed_test(module_for(name).parallel_env, num_cycles=200)


def _seeded(factory):
    """factory(**kw) with its starts and its action spaces' samples seeded."""

    def make(**kw):
        env = factory(**kw)
        base = env.unwrapped
        base.vec.reset(seed=0)  # later unseeded resets continue these streams
        for k, a in enumerate(base.possible_agents):
            base.action_space(a).seed(k)
        return env

    return make


@pytest.mark.parametrize("name", CASES)
def test_max_cycles(name):
    """max_cycles_test draws random actions from random starts and assumes no agent ends early; on
    smoke_noise 6 of 20 000 such 4-step episodes collide (measured), which failed a run: seeded here."""
    m = module_for(name)
    max_cycles_test(types.SimpleNamespace(parallel_env=_seeded(m.parallel_env), env=_seeded(m.env)))


@pytest.mark.parametrize("name", CASES)
def test_state(name):
    m = module_for(name)
    state_test(m.env(), m.parallel_env(), num_cycles=20)


@pytest.mark.parametrize("name", ["paper_case1", "random_3d"])
def test_render(name):
    render_test(module_for(name).env)


def test_rgb_array_shows_the_formation():
    env = bearing_env.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 5  # not a blank canvas
    env.close()


def test_registered_with_pettingzoo():
    import pettingzoo

    par = pettingzoo.make("parallel", "bearing_formation-v0")
    assert isinstance(par.unwrapped, bearing_env.BearingFormationEnv)
    aec = pettingzoo.make("aec", "bearing_formation-v0")
    aec.reset(seed=0)
    assert aec.agent_selection == "follower_3"


def test_pickle_roundtrip_preserves_the_episode():
    env = bearing_env.parallel_env("paper_case2", render_mode="rgb_array")
    env.reset(seed=3)
    env.render()
    act = {a: np.full(2, 0.5) for a in env.agents}
    env.step(act)
    clone = pickle.loads(pickle.dumps(env))
    o1 = env.step(act)[0]
    o2 = clone.step(act)[0]
    for a in o1:
        np.testing.assert_array_equal(o1[a], o2[a])


def test_supersuit_normalize_obs_and_frame_skip_wrap_the_env():
    """SuperSuit's own wrappers: normalize_obs_v0 needs finite bounds (given where the scenario sets
    them: collision and divergence distances, max_speed) and maps observations into [0, 1];
    frame_skip_v0 needs np_random; each agent has its own space objects."""
    ss = pytest.importorskip("supersuit")
    env = ss.normalize_obs_v0(bearing_env.parallel_env("case2"))
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    for o in obs.values():
        assert 0.0 <= o.min() and o.max() <= 1.0
    skip = ss.frame_skip_v0(bearing_env.parallel_env("case2"), 4)
    skip.reset(seed=0)
    _, rew, *_ = skip.step({a: np.zeros(2, np.float32) for a in skip.agents})
    base = bearing_env.parallel_env("case2")
    base.reset(seed=0)
    total = dict.fromkeys(base.agents, 0.0)
    for _ in range(4):
        _, r, *_ = base.step({a: np.zeros(2, np.float32) for a in base.agents})
        total = {a: total[a] + r[a] for a in total}
    assert rew == pytest.approx(total)
    spaces_ = [base.action_space(a) for a in base.possible_agents]
    assert len({id(s) for s in spaces_}) == len(spaces_)


@pytest.mark.parametrize("name", ["case2", "rand3d_f4", "noise_3deg"])
def test_every_observation_lies_in_the_finite_observation_space(name):
    """Bounds are finite (the scenario ends episodes past them) and hold for every observation,
    the last one of a diverging episode and noisy ones included; a new horizon moves the position
    bounds in place (the same space objects)."""
    env = bearing_env.parallel_env(name)
    box = env.observation_space(env.possible_agents[0])
    assert np.isfinite(box.low).all() and np.isfinite(box.high).all()
    env.max_cycles = 50
    assert env.observation_space(env.possible_agents[0]) is box
    np.testing.assert_array_equal(box.high, env.vec.observation_space.high.astype(np.float32))
    assert box.dtype == np.float32  # the kernels' float64 values, emitted as float32 (obs_dtype)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    ended = None
    for _ in range(50):
        assert all(box.contains(o) for o in obs.values())
        push = {a: rng.choice([-1, 1], size=env.scenario.d).astype(np.float32) * 1e4 for a in env.agents}
        obs, _, term, trunc, info = env.step(push)
        if any(term.values()) or any(trunc.values()):
            ended = info
            break
    assert all(box.contains(o) for o in obs.values())
    assert ended is not None


def test_a_follower_faster_than_max_speed_ends_the_episode_as_diverged():
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=2, max_speed=2.0, u_max=1e4)
    env.reset(seed=0, options={"follower_velocities": np.stack([np.zeros((3, 2)), np.full((3, 2), 3.0)])})
    _, _, term, _, info = env.step(np.zeros((2, 3, 2)))
    assert term.tolist() == [False, True]
    assert np.take(bearing_env.REASONS, info["reason"]).tolist() == ["running", "diverged"]
    with pytest.raises(ValueError, match="max_speed must be positive"):
        bearing_env.make_scenario("paper_case2", max_speed=0.0)


def test_follower_index_maps_agent_names_to_the_rows_of_every_array():
    """Agents are named by their index in the scenario (follower_{n_l}, ...); env.follower_index gives
    their row among the followers, from 0: the row of the batched env's per-follower arrays."""
    env = bearing_env.parallel_env("case2")
    n_l = env.scenario.n_l
    assert env.follower_index == {f"follower_{n_l + f}": f for f in range(env.scenario.n_f)}
    obs, info = env.reset(seed=3)
    rows, errors = env.vec.observe(), env.vec.diagnostics()["position_error"][0]
    assert len(set(errors.tolist())) == env.scenario.n_f  # rows that can be told apart
    for agent, f in env.follower_index.items():
        np.testing.assert_array_equal(obs[agent], rows[0, f].astype(np.float32))  # obs_dtype float32
        assert info[agent]["privileged_position_error"] == errors[f]


def test_float32_observations_limit_an_analytic_laws_steady_state_and_float64_ones_do_not():
    """docs/integrations.md (obs_dtype): the default float32 observations round the bearings an adaptive
    law converges on; obs_dtype="float64" gives the batched env's own episode, float32 a coarser steady state."""
    from baselines import make_baseline
    from bearing_env.rollout import rollout

    final = {}
    for dtype in ("float32", "float64"):
        r = rollout(make_baseline("sampled+prior-tuned"), bearing_env.parallel_env("case2", obs_dtype=dtype), seed=5)
        assert r.reason.tolist() == ["horizon"]
        final[dtype] = float(r.position_error[-1].max())
    vec = rollout(make_baseline("sampled+prior-tuned"), bearing_env.VectorBearingEnv("case2"), seed=5)
    assert final["float64"] == float(vec.position_error[-1].max())
    assert final["float64"] < final["float32"] / 10 and final["float32"] < 1e-5

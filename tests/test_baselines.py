"""The paper's law and the ablations, pinned with margins against docs/spec.md §6."""

import pickle

import numpy as np
import pytest

import bearing_env
from baselines import VARIANTS, AdaptiveBearingLaw, BearingPD, ZeroPolicy, make_baseline
from bearing_env.core.sensing import ObservationLayout
from bearing_env.policy import Policy, PolicySpec, spec_of
from bearing_env.rollout import rollout

FAITHFUL = dict(control_dt=1e-4, substeps=1)


def at(r, t):
    return np.searchsorted(r.t, t - 1e-9)


@pytest.mark.slow
def test_case2_paper_law_at_1e4():
    """Case 2, exact sgn at 1e-4 s, seeds 0..9 (random starts up to 4 m off target). The law is
    local: one draw collides in the first second; the rest track. docs/spec.md §6 saw < 1e-3 by 6–9 s;
    some seeds show bounded bumps from Θ̂ drift, so position is checked with a margin."""
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=10, horizon=15.0, **FAITHFUL)
    r = rollout(AdaptiveBearingLaw("paper"), env, seed=0, record_every=500)
    ok = r.reason == "horizon"
    assert ok.sum() >= 9 and not np.any(r.reason == "diverged")
    pos, vel = r.position_error[-1][ok].max(axis=1), r.velocity_error[-1][ok].max(axis=1)
    assert np.all(vel < 1e-3)
    assert np.sum(pos < 1e-3) >= 5 and np.all(pos < 1e-2)
    assert np.all(r.position_error[0][ok].max(axis=1) > 1.0)  # they really started far off


@pytest.mark.slow
def test_case1_smooth_projection_at_100hz():
    env = bearing_env.VectorBearingEnv("paper_case1")
    r = rollout(AdaptiveBearingLaw("smooth+projection"), env, seed=0)
    assert r.reason.tolist() == ["horizon"] and r.t[-1] == pytest.approx(100.0)
    assert r.velocity_error[at(r, 10.0) :].max() < 0.01
    assert r.position_error[-1].max() < 0.01


def test_case1_paper_law_at_1e4_over_10s():
    env = bearing_env.VectorBearingEnv("paper_case1", horizon=10.0, **FAITHFUL)
    r = rollout(AdaptiveBearingLaw("paper"), env, seed=0, record_every=100)
    assert r.reason.tolist() == ["horizon"]
    assert r.velocity_error[at(r, 5.0) :].max() < 0.01
    # docs/spec.md §6: the sign term stalls the position error at 0.08–0.22 (0.0849, 0.1018, 0.2042 at 10 s)
    np.testing.assert_allclose(r.position_error[-1, 0], [0.0849, 0.1018, 0.2042], atol=5e-3)


def test_paper_law_at_5e4_diverges_unclipped_before_10s():
    """docs/spec.md §6: the sgn law at >= 5e-4 s diverges within 10 s; a 100 N clip hides it (reaches 12 s)."""
    from bearing_env.scenarios import NO_SATURATION

    kw = dict(control_dt=5e-4, substeps=1, horizon=12.0)
    free = rollout(
        AdaptiveBearingLaw("paper"),
        bearing_env.VectorBearingEnv("paper_case1", u_max=NO_SATURATION, **kw),
        seed=0,
        record_every=20,
    )
    assert free.reason.tolist() == ["diverged"] and free.steps[0] * 5e-4 < 10.0
    clipped = rollout(
        AdaptiveBearingLaw("paper"), bearing_env.VectorBearingEnv("paper_case1", **kw), seed=0, record_every=20
    )
    assert clipped.reason.tolist() == ["horizon"]


@pytest.mark.slow
def test_pd_on_case1(record_property):
    env = bearing_env.VectorBearingEnv("paper_case1")
    r = rollout(BearingPD(), env, seed=0)
    assert np.all(np.isfinite(r.position_error)) and r.reason.tolist() == ["horizon"]
    record_property("pd_case1_final_position_error", float(r.position_error[-1].max()))


@pytest.mark.slow
def test_zero_policy_loses_the_formation():
    env = bearing_env.VectorBearingEnv("paper_case1", horizon=30.0)
    r = rollout(ZeroPolicy(), env, seed=0)
    assert r.position_error[-1].max() > 1.0


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_variant_runs_on_every_scenario_family(variant):
    for name in ("paper_case1", "random_3d"):
        env = bearing_env.VectorBearingEnv(name, num_worlds=2, horizon=2.0)
        r = rollout(AdaptiveBearingLaw(variant), env, seed=1)
        assert np.all(np.isfinite(r.u))


def test_policy_sees_only_observations():
    """Built from a hand-made spec (no scenario, no Θ) and fed copies of observation arrays, the
    law produces exactly what it produces inside the env; its state holds nothing of the world."""
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=2)
    spec = PolicySpec(
        layout=ObservationLayout(env.layout.max_degree, 2),
        d=2,
        n_f=3,
        control_dt=0.01,
        u_max=100.0,
        delta_a=0.01,
        model_name="two_link",
    )
    a, b = AdaptiveBearingLaw("smooth"), AdaptiveBearingLaw("smooth")
    a.reset(spec, 2)
    b.reset(spec_of(env), 2)
    assert isinstance(a, Policy)
    obs, _ = env.reset(seed=0)
    start = np.ones(2, bool)
    for _ in range(200):
        ua, ub = a.act(obs.copy(), start), b.act(obs, start)
        np.testing.assert_array_equal(ua, ub)
        obs = env.step(ub)[0]
        start[:] = False
    blob = pickle.dumps(a)
    for forbidden in (b"Scenario", b"Simulator", b"VectorBearingEnv", b"FollowerModel", b"LeaderMotion"):
        assert forbidden not in blob
    assert not any("theta" == f for f in PolicySpec.__dataclass_fields__)


def test_episode_start_clears_memory():
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=2)
    used, fresh = AdaptiveBearingLaw("paper"), AdaptiveBearingLaw("paper")
    used.reset(spec_of(env), 2)
    fresh.reset(spec_of(env), 2)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        obs = env.step(used.act(obs, np.zeros(2, bool)))[0]
    start = np.array([True, False])
    u_used, u_fresh = used.act(obs, start), fresh.act(obs, np.ones(2, bool))
    np.testing.assert_array_equal(u_used[0], u_fresh[0])
    assert not np.array_equal(u_used[1], u_fresh[1])


def test_same_loop_for_parallel_and_vector_env():
    par = rollout(
        AdaptiveBearingLaw("smooth"), bearing_env.parallel_env("paper_case2", horizon=3.0, obs_dtype="float64"), seed=4
    )  # the kernels' values unrounded (the default emits float32)
    vec = rollout(AdaptiveBearingLaw("smooth"), bearing_env.VectorBearingEnv("paper_case2", horizon=3.0), seed=4)
    np.testing.assert_array_equal(par.p, vec.p)
    np.testing.assert_array_equal(par.effort, vec.effort)


def test_bad_baseline_arguments():
    with pytest.raises(ValueError, match="unknown variant"):
        AdaptiveBearingLaw("fast")
    with pytest.raises(ValueError, match="k_p must be finite"):
        AdaptiveBearingLaw(k_p=np.nan)
    with pytest.raises(ValueError, match="unknown baseline"):
        make_baseline("lqr")
    law = AdaptiveBearingLaw()
    with pytest.raises(RuntimeError, match="reset"):
        law.act(np.zeros((1, 3, 32)), np.ones(1, bool))
    law.reset(spec_of(bearing_env.VectorBearingEnv()), 1)
    with pytest.raises(ValueError, match="obs: expected shape"):
        law.act(np.zeros((1, 3, 31)), np.ones(1, bool))


def _one_step(law, scenario="rand2d_f10", seed=0):
    env = bearing_env.VectorBearingEnv(scenario)
    obs, _ = env.reset(seed=seed)
    law.reset(spec_of(env), 1)
    theta0 = law.theta_hat.copy()
    law.act(obs, np.ones(1, bool))
    return env, obs, theta0


def test_sampled_eta_dot_bound_is_per_neighbour():
    """‖η̇_i‖ ≤ η̇_max |N_i|, reached by every follower when the bound is tiny: η(dt) = dt η̇."""
    law = AdaptiveBearingLaw("sampled", eta_dot_max=1e-3, k_p=100.0)
    env, obs, _ = _one_step(law)
    degree = env.layout.unpack(obs).mask[0].sum(axis=-1)
    speed = np.linalg.norm(law.eta[0], axis=-1) / env.scenario.control_dt
    assert len(set(degree.tolist())) > 1  # followers of different degree
    np.testing.assert_allclose(speed, 1e-3 * degree, rtol=1e-9)


def test_sampled_dead_zone_stops_adaptation_only_below_the_floor():
    """With a dead zone above every ‖v - η‖ Θ̂ stays at Θ̂(0); without one it moves."""
    for dead_zone, moves in ((1e9, False), (0.0, True)):
        law = AdaptiveBearingLaw("sampled", theta_hat0="nominal", dead_zone=dead_zone)
        env, obs, _ = _one_step(law)
        for _ in range(3):
            obs, *_ = env.step(law.act(obs, np.zeros(1, bool)))
        nominal = np.asarray(spec_of(env).theta_nominal)
        assert bool(np.abs(law.theta_hat - nominal).max() > 0) is moves


def test_saturation_aware_adaptation_holds_theta_while_the_force_saturates():
    """smooth+projection and sampled hold Θ̂ while |u| exceeds u_max on an axis (a scenario whose
    u_max is below every first-step force); with a bound no force reaches, and for the paper's
    variant (no saturation handling), Θ̂ moves."""
    import dataclasses

    for variant, u_max, moves in (
        ("sampled", 1e-9, False),
        ("smooth+projection", 1e-9, False),
        ("sampled", 1e9, True),
        ("paper", 1e-9, True),
    ):
        law = AdaptiveBearingLaw(variant, theta_hat0="nominal", dead_zone=0.0)
        env = bearing_env.VectorBearingEnv("rand2d_f10")
        obs, _ = env.reset(seed=0)
        law.reset(dataclasses.replace(spec_of(env), u_max=u_max), 1)
        for k in range(3):
            law.act(obs, np.array([k == 0]))
            obs, *_ = env.step(np.zeros_like(law._u))
        nominal = np.asarray(spec_of(env).theta_nominal)
        assert bool(np.abs(law.theta_hat - nominal).max() > 0) is moves, (variant, u_max)


def test_pd_feeds_back_the_own_velocity_with_k_w():
    """u(k_w) - u(0) = -k_w v_i for every follower (the bearing terms unchanged), whatever the state."""
    env = bearing_env.VectorBearingEnv("rand2d_f10")
    obs, _ = env.reset(seed=3)
    obs, *_ = env.step(np.random.default_rng(0).uniform(-5, 5, (1, env.scenario.n_f, 2)))
    forces = []
    for k_w in (0.0, 2.5):
        law = BearingPD(k_w=k_w)
        law.reset(spec_of(env), 1)
        forces.append(law.act(obs, np.ones(1, bool)))
    v = env.layout.unpack(obs).v
    assert np.abs(v).max() > 0
    np.testing.assert_allclose(forces[1] - forces[0], -2.5 * v, rtol=1e-12, atol=1e-12)


def test_gated_pid_integrates_near_the_target_only():
    """One step of pid-gated: ξ = Δ ε s / (ε² + ‖s‖²) (eq. gated integral) per follower; the plain
    PID's ξ = Δ s; far from the target the gated one is smaller by (ε² + ‖s‖²) / ε."""
    from baselines.pid import GATE_EPS

    env = bearing_env.VectorBearingEnv("rand2d_f10")
    obs, _ = env.reset(seed=1)
    o = env.layout.unpack(obs)
    s = ((o.g - o.g_star) * o.mask[..., None]).sum(axis=-2)[0]
    dt = env.scenario.control_dt
    for gated, weight in ((False, np.ones(len(s))), (True, GATE_EPS / (GATE_EPS**2 + (s**2).sum(-1)))):
        law = make_baseline("pid-gated" if gated else "pid", k_i=1.0, windup=1e9)
        law.reset(spec_of(env), 1)
        law.act(obs, np.ones(1, bool))
        np.testing.assert_allclose(law.xi[0], dt * weight[:, None] * s, rtol=1e-12)


def test_a_tuned_entry_takes_the_gains_of_its_scenario_dimension():
    """pd-tuned holds one set of gains per dimension (baselines/tuned/pd.json): reset on a 2-D and a
    3-D scenario gives each its own; a dimension it was not tuned for is refused by name."""
    import dataclasses
    import json

    from baselines import tuned_path

    record = json.loads(tuned_path("pd").read_text())["dimensions"]
    law = make_baseline("pd-tuned")
    for scenario, d in (("rand2d_f10", "2"), ("rand3d_f4", "3"), ("rand2d_f10", "2")):
        law.reset(spec_of(bearing_env.VectorBearingEnv(scenario)), 1)
        assert (law.gains.k_p, law.gains.k_v, law.k_w) == tuple(record[d]["gains"][k] for k in ("k_p", "k_v", "k_w"))
    assert record["2"]["gains"] != record["3"]["gains"]
    with pytest.raises(ValueError, match="tuned for \\[2, 3\\]-D formations only, not 1-D"):
        law.reset(dataclasses.replace(spec_of(bearing_env.VectorBearingEnv("rand2d_f10")), d=1), 1)

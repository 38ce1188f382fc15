"""Simulator settings: paper-faithful and 100 Hz timing, integrators, exact leader motion."""

import numpy as np
import pytest
from helpers import bearing_pd

import bearing_env
from bearing_env.core.leaders import CallableMotion, TanhSine


def run(env, seconds):
    obs, _ = env.reset(seed=0)
    for _ in range(int(round(seconds / env.scenario.control_dt))):
        obs, _, term, trunc, info = env.step(bearing_pd(env, obs))
        assert not np.any(term | trunc)
    return info


@pytest.mark.parametrize(
    "control_dt,substeps,integrator",
    [(1e-4, 1, "semi_implicit_euler"), (0.01, 10, "semi_implicit_euler"), (0.01, 2, "rk4")],
)
def test_timing_settings_agree(control_dt, substeps, integrator):
    """The paper-faithful 1e-4 s control, the 100 Hz default and RK4 all give the same physics
    (to discretisation error) over the first second of bearing PD on Case 1."""
    env = bearing_env.VectorBearingEnv("paper_case1", control_dt=control_dt, substeps=substeps, integrator=integrator)
    info = run(env, 1.0)
    ref = run(bearing_env.VectorBearingEnv("paper_case1", control_dt=0.001, substeps=10, integrator="rk4"), 1.0)
    np.testing.assert_allclose(info["privileged_time"], 1.0)
    err = np.abs(info["privileged_position_error"] - ref["privileged_position_error"]).max()
    assert err < (2e-3 if control_dt == 0.01 else 2e-4)


def test_leaders_follow_the_integral_of_v_r():
    motion = TanhSine()
    env = bearing_env.VectorBearingEnv("paper_case1")
    env.reset(seed=0)
    for _ in range(1500):
        env.step(np.zeros((1, 3, 2)))
    # x displacement in closed form: ∫ v0 tanh(t/τ) = v0 τ log cosh(t/τ)
    t = 15.0
    dx = motion.v0 * motion.tau * np.log(np.cosh(t / motion.tau))
    np.testing.assert_allclose(env.sim.p[0, :3, 0] - env.scenario.p_star_array[:3, 0], dx, rtol=1e-8)
    np.testing.assert_allclose(env.sim.v[0, :3], np.repeat(motion.velocity([t]), 3, axis=0), atol=1e-12)
    np.testing.assert_allclose(
        env.sim.target()[0] - env.scenario.p_star_array,
        np.broadcast_to(env.sim.p[0, 0] - env.scenario.p_star_array[0], (6, 2)),
    )


def test_tanh_sine_acceleration_and_bound():
    m = TanhSine()
    t = np.linspace(0, 200, 2001)
    h = 1e-5
    np.testing.assert_allclose(m.acceleration(t), (m.velocity(t + h) - m.velocity(t - h)) / (2 * h), atol=1e-8)
    assert m.delta_a >= np.linalg.norm(m.acceleration(t), axis=1).max() - 1e-12
    assert m.delta_a == pytest.approx(m.v0 * m.kappa * m.omega, rel=0.3)


def test_callable_leader_motion_is_used():
    motion = CallableMotion(lambda t: np.stack([0.5 * np.ones_like(t), np.zeros_like(t)], axis=1), d=2)
    env = bearing_env.VectorBearingEnv("paper_case1", leader_motion=motion)
    env.reset(seed=0)
    for _ in range(100):
        env.step(np.zeros((1, 3, 2)))
    np.testing.assert_allclose(env.sim.p[0, :3] - env.scenario.p_star_array[:3], [[0.5, 0]] * 3, atol=1e-12)
    assert motion.delta_a == pytest.approx(0.0, abs=1e-6)


def test_gravity_model_falls_without_input():
    """point_mass_gravity: with u = 0 the follower accelerates at -g0 along z."""
    env = bearing_env.VectorBearingEnv("random_3d", integrator="rk4")
    env.reset(seed=0)
    z0 = env.sim.p[0, 3:, 2].copy()
    env.step(np.zeros((1, env.n_f, 3)))
    np.testing.assert_allclose(env.sim.p[0, 3:, 2] - z0, -0.5 * 9.81 * 0.01**2, rtol=1e-9)


def test_piecewise_acceleration_profile():
    from bearing_env import PiecewiseAcceleration

    m = PiecewiseAcceleration()
    t = np.linspace(0, 45, 4501)
    h = 1e-6
    inner = np.all(np.abs(t[:, None] - np.asarray(m.times)[None]) > 1e-3, axis=1)
    fd = (m.velocity(t + h) - m.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(fd[inner], m.acceleration(t)[inner], atol=1e-6)
    np.testing.assert_allclose(m.velocity([0.0])[0], m.v0)
    assert m.delta_a == pytest.approx(0.02)
    with pytest.raises(ValueError, match="times must start at 0"):
        PiecewiseAcceleration(times=(1.0, 2.0), accelerations=((0, 0), (0, 0)))


@pytest.mark.parametrize(
    "scenario,kw",
    [
        ("paper_case1", {}),
        ("random_3d", dict(integrator="rk4")),
        ("paper_case2", dict(bearing_noise=0.05, rate_noise=0.05)),
    ],
)
def test_parallel_step_equals_serial_step(scenario, kw):
    """env_step_parallel (B >= PARALLEL_MIN_WORLDS) and env_step give bit-identical outputs, including
    for worlds that end early and stay ended (an inlined world step inside the prange body once gave
    wrong states)."""
    from bearing_env.core.step import env_step, env_step_parallel

    runs = []
    for kernel in (env_step, env_step_parallel):
        env = bearing_env.VectorBearingEnv(scenario, num_worlds=12, horizon=1.0, **kw)
        env.reset(seed=3)
        env._step_fn = kernel
        u = np.random.default_rng(0).uniform(-60, 60, (12, env.n_f, env.d))  # large: some worlds fail
        out = []
        for _ in range(60):
            obs, rew, term, trunc, info = env.step(u, only_running=True)
            out.append((env.positions(), obs, rew, term, info["privileged_min_distance"]))
        runs.append(out)
    for a, b in zip(*runs):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("num_worlds", [3, 40])  # the serial and the parallel step
def test_what_a_step_returns_is_the_callers(num_worlds):
    """Arrays a step or reset returns are never written by later calls, and writing into them changes
    nothing the env returns later: an env whose caller scribbles NaN over everything it gets back
    returns what an untouched twin does, including the repeated outputs of ended worlds and the
    worlds a partial reset leaves alone."""

    def run(scribble):
        env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=num_worlds, horizon=0.5)
        returned, at_the_time = [], []

        def got(*arrays):
            returned.append(arrays)
            at_the_time.append([x.copy() for x in arrays])
            if scribble:
                for x in arrays:
                    x[...] = np.nan if x.dtype.kind == "f" else 7

        obs, info = env.reset(seed=3)
        got(obs, info["privileged_min_distance"])
        rng = np.random.default_rng(0)
        for t in range(60):
            u = rng.uniform(-80, 80, (num_worlds, env.n_f, env.d))  # large: some worlds end
            obs, rew, term, _, info = env.step(u, only_running=True)
            got(obs, rew, term, info["reason"], info["privileged_position_error"])
            if t == 30 and env.done.any():
                obs, info = env.reset_worlds(env.done)
                got(obs, info["privileged_bearing_error"])
        assert env.done.any(), "no world ended: the repeated outputs were not exercised"
        return returned, at_the_time

    _, scribbled_on = run(scribble=True)
    twin, twin_at_the_time = run(scribble=False)
    for mine, theirs, theirs_now in zip(scribbled_on, twin_at_the_time, twin, strict=True):
        for a, b, c in zip(mine, theirs, theirs_now, strict=True):
            np.testing.assert_array_equal(a, b)  # scribbling changed nothing later
            np.testing.assert_array_equal(c, b)  # later calls did not write what was returned

"""Sensor noise: the documented size, deterministic per world seed, diagnostics stay true."""

import numpy as np

import bearing_env


def angles(obs, env):
    o = env.layout.unpack(obs)
    return o.mask.astype(bool), np.arctan2(o.g[..., 1], o.g[..., 0])


def test_bearing_noise_has_the_documented_size():
    sigma = np.deg2rad(3.0)
    clean = bearing_env.VectorBearingEnv("paper_case1", num_worlds=200)
    noisy = bearing_env.VectorBearingEnv("paper_case1", num_worlds=200, bearing_noise=sigma, rate_noise=0.02)
    m, a0 = angles(clean.reset(seed=0)[0], clean)
    obs, _ = noisy.reset(seed=0)
    _, a1 = angles(obs, noisy)
    err = np.angle(np.exp(1j * (a1 - a0)))[m]
    assert abs(err.std() / sigma - 1) < 0.05 and abs(err.mean()) < 0.1 * sigma
    o = noisy.layout.unpack(obs)
    np.testing.assert_allclose(np.linalg.norm(o.g, axis=-1)[m], 1.0)
    rate_err = (o.g_dot - clean.layout.unpack(clean.observe()).g_dot)[m]
    assert 0.01 < rate_err.std() < 0.03
    # diagnostics measure the true bearings, not the noisy ones
    np.testing.assert_allclose(noisy.diagnostics()["bearing_error"], clean.diagnostics()["bearing_error"])


def test_noise_depends_on_world_seed_and_time_only():
    a = bearing_env.VectorBearingEnv("paper_case2", num_worlds=4, bearing_noise=0.02)
    b = bearing_env.VectorBearingEnv("paper_case2", num_worlds=1, bearing_noise=0.02)
    oa, _ = a.reset(seed=10)
    ob, _ = b.reset(seed=12)
    np.testing.assert_array_equal(oa[2], ob[0])
    u = np.zeros((4, 3, 2))
    oa1 = a.step(u)[0]
    ob1 = b.step(u[:1])[0]
    np.testing.assert_array_equal(oa1[2], ob1[0])
    assert not np.array_equal(oa1[2], oa[2])  # fresh noise every step

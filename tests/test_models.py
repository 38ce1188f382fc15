"""Property tests for the follower models (Properties 1–2) and the integrators."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bearing_env import FollowerModel, Scenario, VectorBearingEnv
from bearing_env.core.models import MODELS as REGISTERED
from bearing_env.core.models import acceleration, coriolis, gravity, mass_matrix, regressor_rows
from bearing_env.paper import PAPER_EDGES, PAPER_TARGET

# every registered model in every dimension it is defined for, at Θ away from its nominal (inside its box)
MODELS = [
    (FollowerModel(name, tuple(lo + 0.37 * (hi - lo) for lo, hi in info.theta_bounds)), d)
    for name, info in REGISTERED.items()
    for d in info.dims
]
vec = lambda d: arrays(np.float64, d, elements=st.floats(-5, 5))  # noqa: E731


@pytest.mark.parametrize("model,d", MODELS, ids=lambda x: getattr(x, "name", str(x)))
@given(data=st.data())
def test_regressor_reproduces_dynamics(model, d, data):
    """Y(p, v, x, ẋ) Θ = M ẋ + C x + G (eq:linear_para)."""
    p, v, x, xd = (data.draw(vec(d)) for _ in range(4))
    lhs = model.Y(p, v, x, xd) @ np.asarray(model.theta)
    rhs = model.M(p) @ xd + model.C(p, v) @ x + model.G(p)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("model,d", MODELS, ids=lambda x: getattr(x, "name", str(x)))
@given(data=st.data(), payload=st.floats(0, 2), friction=st.floats(0, 3))
def test_simulator_acceleration_solves_the_dynamics(model, d, data, payload, friction):
    """The simulator's scalar p̈ satisfies (M + payload I) p̈ + C ṗ + G + friction ṗ = u (eq:dym), with
    M, C, G the model's own matrices."""
    p, v, u = (data.draw(vec(d)) for _ in range(3))
    pad = lambda x: tuple(np.concatenate([x, np.zeros(3 - len(x))]))  # noqa: E731 (3-tuples, zero past the end)
    acc = acceleration(model.kind, pad(np.asarray(model.theta)), payload, friction, pad(p), pad(v), pad(u))
    assert acc[d:] == (0.0,) * (3 - d)
    acc = np.array(acc[:d])
    lhs = (model.M(p) + payload * np.eye(d)) @ acc + model.C(p, v) @ v + model.G(p) + friction * v
    np.testing.assert_allclose(lhs, u, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("model,d", MODELS, ids=lambda x: getattr(x, "name", str(x)))
@given(data=st.data())
def test_mdot_minus_2c_is_skew(model, d, data):
    """Property 1: xᵀ(Ṁ - 2C)x = 0, with Ṁ = (∂M/∂p) ṗ by central differences."""
    p, v, x = (data.draw(vec(d)) for _ in range(3))
    h = 1e-6
    M_dot = (model.M(p + h * v) - model.M(p - h * v)) / (2 * h)
    S = M_dot - 2 * model.C(p, v)
    np.testing.assert_allclose(S + S.T, 0, atol=1e-6)
    assert abs(x @ S @ x) < 1e-6 * (1 + x @ x)


@given(q2=st.floats(-10, 10))
def test_paper_inertia_positive_definite(q2):
    M = FollowerModel().M(np.array([0.3, q2]))
    t1, t2, t3 = FollowerModel().theta
    np.testing.assert_allclose(np.linalg.det(M), t1 * t3 - t3**2 - t2**2 * np.cos(q2) ** 2, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_model_rejects_bad_parameters():
    with pytest.raises(ValueError, match="positive definite"):
        FollowerModel("two_link", (0.1, 1.0, 0.3))
    with pytest.raises(ValueError, match="takes 3 parameters"):
        FollowerModel("two_link", (1.0,))
    with pytest.raises(ValueError, match="unknown follower model"):
        FollowerModel("quadrotor", (1.0,))
    with pytest.raises(ValueError, match="finite"):
        FollowerModel("double_integrator", (np.nan,))


def _free_flight(integrator: str, substeps: int, model: FollowerModel | None = None, steps=200):
    """Followers with u = 0 from random velocities; returns kinetic energy per step (B, T, n_f)."""
    model = model or FollowerModel()
    s = Scenario(
        "free",
        PAPER_TARGET,
        3,
        PAPER_EDGES,
        model=model,
        integrator=integrator,
        substeps=substeps,
        control_dt=0.01,
        collision_distance=0.0,
        divergence_distance=1e6,
    )
    env = VectorBearingEnv(s, num_worlds=4)
    sim = env.sim
    rng = np.random.default_rng(0)
    env.reset(
        options={
            "follower_positions": s.p_star_array[3:] + rng.normal(size=(4, 3, 2)),
            "follower_velocities": rng.normal(size=(4, 3, 2)),
        }
    )
    u = np.zeros((4, 3, 2))
    energy = []
    for _ in range(steps):
        env.step(u)
        ke = [[0.5 * sim.v[b, i] @ model.M(sim.p[b, i]) @ sim.v[b, i] for i in range(3, 6)] for b in range(4)]
        energy.append(ke)
    return np.asarray(energy).transpose(1, 0, 2)


@pytest.mark.parametrize(
    "integrator,substeps,tol",
    [("rk4", 10, 1e-8), ("semi_implicit_euler", 10, 2e-2), ("semi_implicit_euler", 100, 2e-3)],
)
def test_kinetic_energy_conserved_without_input(integrator, substeps, tol):
    """With u = 0 and G = 0, ½ vᵀ M v is constant (Property 1), up to the integrator's error."""
    ke = _free_flight(integrator, substeps)
    rel = np.abs(ke - ke[:, :1]) / ke[:, :1]
    assert rel.max() < tol
    assert rel.max() > 0 or integrator == "rk4"


def test_energy_drift_shrinks_with_step():
    """Semi-implicit Euler is first order: 10x smaller steps give a clearly smaller energy error."""
    coarse = np.abs(np.diff(_free_flight("semi_implicit_euler", 2)[..., [0, -1], :], axis=1)).max()
    fine = np.abs(np.diff(_free_flight("semi_implicit_euler", 20)[..., [0, -1], :], axis=1)).max()
    assert fine < coarse / 3


@pytest.mark.parametrize(
    "change,match",
    [
        (dict(params=("a", "b", "c", "d"), nominal=(1.0,) * 4, theta_bounds=((0.0, 2.0),) * 4), "4 parameters"),
        (dict(params=(), nominal=(), theta_bounds=()), "0 parameters"),
        (dict(dims=(4,)), "dims"),
        (dict(nominal=(1.0,)), "one entry per parameter"),
        (dict(nominal=(20.0, 9.81)), "outside theta_bounds"),
    ],
)
def test_a_model_the_kernels_cannot_carry_is_refused_where_it_is_declared(change, match):
    """A fourth parameter or a fourth dimension would be dropped by the 3-tuples of core.vec3."""
    import dataclasses

    from bearing_env.core.models import MODELS, ModelInfo

    fields = {f.name: getattr(MODELS["point_mass_gravity"], f.name) for f in dataclasses.fields(ModelInfo)}
    with pytest.raises(ValueError, match=match):
        ModelInfo(**(fields | change))
    assert ModelInfo(**fields) == MODELS["point_mass_gravity"]


def _kernels(kind, d):
    """Each of the five model kernels called once with ``kind`` in dimension ``d``: name -> its call."""
    t3, z3 = (1.0, 0.5, 0.5), (0.0,) * 3
    return {
        "mass_matrix": lambda: mass_matrix(kind, np.ones(3), np.zeros(d), np.zeros((d, d))),
        "coriolis": lambda: coriolis(kind, np.ones(3), np.zeros(d), np.zeros(d), np.zeros((d, d))),
        "gravity": lambda: gravity(kind, np.ones(3), np.zeros(d), np.zeros(d)),
        "regressor_rows": lambda: regressor_rows(kind, z3, z3, z3, z3),
        "acceleration": lambda: acceleration(kind, t3, 0.0, 0.0, z3, z3, (1.0, 0.0, 0.0)),
    }


def test_every_model_has_kernel_branches_and_an_unknown_kind_is_refused():
    """Every kernel has a branch for every MODELS row (a row without one raises here); a kind without
    branches raises in every kernel, which names itself (never silently the point-mass dynamics)."""
    for info in REGISTERED.values():
        for call in _kernels(info.kind, max(info.dims)).values():
            call()  # raises for a kind without its branch in this kernel
    unknown = max(info.kind for info in REGISTERED.values()) + 1
    for kernel, call in _kernels(unknown, 3).items():
        with pytest.raises(ValueError, match=f"{kernel}: a follower model kind without its branch"):
            call()

"""Property tests for the bearing geometry of Section II-B."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bearing_env.core import geometry
from bearing_env.core.sensing import ObservationLayout, observe_world
from bearing_env.core.types import Sensing
from bearing_env.paper import PAPER_EDGES, PAPER_TARGET
from bearing_env.scenarios import random_formation

configs = st.sampled_from([2, 3]).flatmap(lambda d: arrays(np.float64, (6, d), elements=st.floats(-5, 5)))


@given(e=arrays(np.float64, (3,), elements=st.floats(-5, 5)), e_dot=arrays(np.float64, (3,), elements=st.floats(-5, 5)))
def test_sensed_bearing_rate_is_derivative_of_bearing(e, e_dot):
    """The sensor's ġ = P_g ė/‖e‖ (observe_world) equals d/dt (e/‖e‖) by central differences."""
    assume(np.linalg.norm(e) > 0.5)
    sens = Sensing(
        followers=np.array([1]),
        neighbours=np.array([[0]]),
        degree=np.array([1]),
        g_star=np.zeros((1, 1, 3)),
        bearing_noise=0.0,
        rate_noise=0.0,
        noise_keys=np.zeros(1, np.uint64),
        obs_low=np.full(13, -np.inf),
        obs_high=np.full(13, np.inf),
    )
    p, v = np.stack([e, np.zeros(3)]), np.stack([e_dot, np.zeros(3)])  # neighbour 0 at e from follower 1
    out = np.zeros((1, 1, ObservationLayout(1, 3).size))  # world 0 of a batch of one
    observe_world(0, p[None], v[None], sens, out, np.zeros((1, 1)))
    obs = ObservationLayout(1, 3).unpack(out[0])
    h = 1e-6
    fd = (geometry.bearing(e + h * e_dot) - geometry.bearing(e - h * e_dot)) / (2 * h)
    np.testing.assert_allclose(obs.g[0, 0], geometry.bearing(e), atol=1e-12)
    np.testing.assert_allclose(obs.g_dot[0, 0], fd, atol=1e-6)


@given(d=st.integers(1, 3), data=st.data())
def test_sensed_bearing_components_never_leave_the_unit_interval(d, data):
    """observe_world writes g unclipped: every component of e/‖e‖ as computed lies in [-1, 1] for any
    finite positions (tiny, huge, subnormal, coincident), and is never NaN (g is 0 where ‖e‖ overflows)."""
    coords = st.floats(allow_nan=False, allow_infinity=False) | st.floats(-1e-300, 1e-300)
    p = np.array([[data.draw(coords) for _ in range(d)] for _ in range(2)])
    size = ObservationLayout(1, d).size
    sens = Sensing(
        followers=np.array([1]),
        neighbours=np.array([[0]]),
        degree=np.array([1]),
        g_star=np.zeros((1, 1, d)),
        bearing_noise=0.0,
        rate_noise=0.0,
        noise_keys=np.zeros(1, np.uint64),
        obs_low=np.full(size, -np.inf),
        obs_high=np.full(size, np.inf),
    )
    out = np.zeros((1, 1, size))
    observe_world(0, p[None], np.zeros((1, 2, d)), sens, out, np.zeros((1, 1)))
    g = ObservationLayout(1, d).unpack(out[0]).g
    assert np.all(np.abs(g) <= 1.0), (p, g)


@given(g=arrays(np.float64, (3,), elements=st.floats(-5, 5)))
def test_projection_is_orthogonal_projector(g):
    assume(np.linalg.norm(g) > 1e-3)
    P = geometry.projection(geometry.bearing(g))
    np.testing.assert_allclose(P @ P, P, atol=1e-12)
    np.testing.assert_allclose(P, P.T)
    np.testing.assert_allclose(P @ geometry.bearing(g), 0, atol=1e-12)


@given(p=configs)
def test_bff_equals_rbar_diag_p_rbar(p):
    """B_ff = R̄ᵀ diag(P_g_k) R̄ with R the follower columns of the incidence matrix."""
    edges = PAPER_EDGES
    assume(min(np.linalg.norm(p[j] - p[i]) for i, j in edges) > 1e-2)
    n, d, n_l = 6, p.shape[1], 3
    R_bar = np.kron(geometry.incidence_matrix(edges, n)[:, n_l:], np.eye(d))
    blocks = [geometry.projection(geometry.bearing(p[j] - p[i])) for i, j in edges]
    D = np.zeros((len(edges) * d, len(edges) * d))
    for k, P in enumerate(blocks):
        D[k * d : (k + 1) * d, k * d : (k + 1) * d] = P
    B_ff, _ = geometry.follower_blocks(geometry.bearing_laplacian(p, edges), n_l, d)
    np.testing.assert_allclose(B_ff, R_bar.T @ D @ R_bar, atol=1e-12)


@given(p=configs, shift=arrays(np.float64, (3,), elements=st.floats(-5, 5)), scale=st.floats(0.2, 5))
def test_laplacian_null_space_contains_translation_and_scaling(p, shift, scale):
    """B p = 0 and B (1 ⊗ x) = 0; B is invariant to translating and scaling the configuration."""
    edges = PAPER_EDGES
    assume(min(np.linalg.norm(p[j] - p[i]) for i, j in edges) > 1e-2)
    B = geometry.bearing_laplacian(p, edges)
    d = p.shape[1]
    np.testing.assert_allclose(B @ p.ravel(), 0, atol=1e-9)
    np.testing.assert_allclose(B @ np.tile(shift[:d], 6), 0, atol=1e-9)
    np.testing.assert_allclose(geometry.bearing_laplacian(scale * p + shift[:d], edges), B, atol=1e-9)


def test_incidence_orientation():
    H = geometry.incidence_matrix(((0, 2), (1, 2)), 3)
    np.testing.assert_array_equal(H, [[-1, 0, 1], [0, -1, 1]])


def test_paper_formation_is_unique():
    """docs/spec.md §4: λ_min(B*_ff) = 0.99950 for the paper's target formation."""
    lam = geometry.lambda_min_Bff(np.asarray(PAPER_TARGET), PAPER_EDGES, 3)
    assert abs(lam - 0.99950) < 5e-5


def test_target_solves_bearing_constraints():
    """p*_f is the unique solution of B*_ff p_f = -B*_fl p_l (Lemma 1)."""
    p = np.asarray(PAPER_TARGET)
    B_ff, B_fl = geometry.follower_blocks(geometry.bearing_laplacian(p, PAPER_EDGES), 3, 2)
    np.testing.assert_allclose(np.linalg.solve(B_ff, -B_fl @ p[:3].ravel()), p[3:].ravel(), atol=1e-10)


@given(seed=st.integers(0, 10_000), d=st.sampled_from([2, 3]), n_f=st.integers(1, 20))
def test_generator_gives_unique_formations(seed, d, n_f):
    s = random_formation(n_l=2 + seed % 2, n_f=n_f, d=d, seed=seed)
    assert geometry.lambda_min_Bff(s.p_star_array, s.edges, s.n_l) > 1e-3
    assert geometry.is_connected(s.edges, s.n)


@given(n_f=st.integers(1, 8), d=st.sampled_from([2, 3]), seed=st.integers(0, 10_000))
def test_generated_formations_are_well_posed(n_f, d, seed):
    """The generator's guarantees: rigid, and every WellPosed floor met (docs/conditioning/conditioning.md)."""
    from bearing_env.scenarios import WELL_POSED

    s = random_formation(3, n_f, d, seed=seed)
    c = geometry.conditioning(s.p_star_array, s.edges, s.n_l)
    assert c["lambda_min"] >= WELL_POSED.min_lambda and c["local"] >= WELL_POSED.min_local
    assert d == 2 or c["gravity_compliance"] <= WELL_POSED.max_gravity_compliance
    assert geometry.min_pairwise_distance(s.p_star_array) >= 1.0


def test_gravity_compliance_predicts_the_pd_sag():
    """Bearing PD with gain k_p settles m g d̄ · compliance / k_p below a target under gravity."""
    import bearing_env
    from baselines import BearingPD

    s = random_formation(
        3, 4, 3, seed=2, init_radius=0.0, horizon=40.0, leader_motion=bearing_env.ConstantVelocity((0, 0, 0))
    )
    c = geometry.conditioning(s.p_star_array, s.edges, s.n_l)
    mean_edge = np.mean([np.linalg.norm(s.p_star_array[j] - s.p_star_array[i]) for i, j in s.edges])
    predicted = 9.81 * mean_edge * c["gravity_compliance"] / 400.0
    env = bearing_env.VectorBearingEnv(s)
    r = bearing_env.rollout(BearingPD(k_p=400.0, k_v=60.0), env, seed=0, record_every=100)
    assert r.position_error[-1, 0].max() == pytest.approx(predicted, rel=0.15)


def test_impossible_generator_constraints_fail_fast():
    with pytest.raises(ValueError, match="min_separation"):
        random_formation(3, 3, 2, min_separation=1e9)
    with pytest.raises(ValueError, match="spread"):
        random_formation(3, 3, 2, spread=0)

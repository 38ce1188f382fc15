"""Stability certificates of Lemma 2 and Theorem 1 for a scenario, its initial state and gains.

For edge k (tail i → head j) with r_kᵀ the k-th row of R (follower columns of H):
    N_k = (r_kᵀ ⊗ I_d)(B*_ff)^{-1/2},  α_k = ‖g*_kᵀ N_k‖,  β_k = ‖P_g*_k N_k‖
    ε_k(μ) = μ β_k / (‖e*_k‖ - μ α_k)                                   (eq:def_epsilon)
    L_ε(μ) = Σ_k ε_k(μ) r_k r_kᵀ                                         (eq:def_matrix_L)
    λ̲(μ) = λ_min(B*_ff) - λ_max(L_ε(μ))                                  (eq:Bff_inequality)
    V̄(μ) = k_p μ² / (2 max_k(‖e*_k‖ + μ ‖N_k‖))                          (eq:initial-condition)
    V = k_p eᵀ(g - g*) + ½(v_f - η_f)ᵀM_f(v_f - η_f) + ½‖η_f - v̄_r‖² + ½Θ̃ᵀΛ⁻¹Θ̃   (eq:lyapunov)
    γ > √n_f δ_a / √λ̲(μ),  β > √n_f δ_a                                  (eq:xi_condition)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.linalg import sqrtm
from scipy.optimize import brentq

from . import checks
from .core import geometry
from .paper import PAPER_GAINS, Gains
from .registry import make_scenario
from .scenarios import Scenario
from .vector import check_array


@dataclass(frozen=True)
class Certificate:
    mu: float
    lambda_min_Bff: float
    alpha: tuple[float, ...]
    beta_k: tuple[float, ...]
    epsilon: tuple[float, ...]
    lambda_lower: float  # λ̲(μ)
    mu_bar: float  # largest μ with λ̲(μ) > 0
    V_bar: float
    V0: float
    V0_bearing: float
    V0_velocity: float
    V0_eta: float
    V0_parameter: float
    s0: float  # p̃_fᵀ B*_ff p̃_f at t = 0
    mu_alpha_ratio: float  # max_k μ α_k / ‖e*_k‖ (< 1 required by Lemma 2)
    delta_a: float
    gamma: float
    beta: float
    gamma_required: float
    beta_required: float
    conditions: dict  # name -> bool

    @property
    def holds(self) -> bool:
        return all(self.conditions.values())

    def as_dict(self) -> dict:
        out = asdict(self)
        out["holds"] = self.holds
        return out

    def table(self) -> str:
        """Markdown table of Theorem 1's conditions."""
        rows = [
            ("B*_ff ≻ 0 (Assumption 1)", f"λ_min(B*_ff) = {self.lambda_min_Bff:.5f}", "B_ff_positive"),
            ("μ‖g*_kᵀN_k‖ < ‖e*_k‖ (Lemma 2)", f"max μα_k/‖e*_k‖ = {self.mu_alpha_ratio:.3f}", "lemma2_domain"),
            (
                "λ̲(μ) > 0, i.e. μ < μ̄ (Lemma 2)",
                f"λ̲({self.mu:g}) = {self.lambda_lower:.5f}, μ̄ = {self.mu_bar:.4f}",
                "lambda_lower_positive",
            ),
            ("s(0) = p̃ᵀB*_ff p̃ < μ² (Ω_c)", f"{self.s0:.4f} < {self.mu**2:.4f}", "initial_in_Omega"),
            ("V(0) < V̄(μ) (eq:initial-condition)", f"{self.V0:.5f} < {self.V_bar:.5f}", "V0_below_Vbar"),
            ("γ > √n_f δ_a/√λ̲ (eq:xi_condition)", f"{self.gamma:g} > {self.gamma_required:.4f}", "gamma"),
            ("β > √n_f δ_a (eq:xi_condition)", f"{self.beta:g} > {self.beta_required:.4f}", "beta"),
        ]
        still = "δ_a = 0 (the leaders do not accelerate): any value ≥ 0"
        if self.delta_a == 0:  # eq:xi_condition asks nothing of γ and β
            rows[-2:] = [(c, f"{getattr(self, k):g}; {still}", k) for c, _, k in rows[-2:]]
        lines = ["| condition | value | holds |", "|---|---|---|"]
        for c, v, k in rows:
            if k == "gamma" and self.delta_a > 0 and self.lambda_lower <= 0:  # √λ̲ undefined: no requirement to state
                lines.append(f"| {c} | {self.gamma:g}; no bound while λ̲(μ) ≤ 0 | n/a |")
            else:
                lines.append(f"| {c} | {v} | {'yes' if self.conditions[k] else 'NO'} |")
        return "\n".join(lines)


class _Geometry:
    """μ-independent quantities of Lemma 2 for a target formation."""

    def __init__(self, s: Scenario):
        p, d, n_l = s.p_star_array, s.d, s.n_l
        self.R = geometry.incidence_matrix(s.edges, s.n)[:, n_l:]
        B_ff, _ = geometry.follower_blocks(geometry.bearing_laplacian(p, s.edges), n_l, d)
        self.B_ff = B_ff
        self.lam_min = float(np.linalg.eigvalsh(B_ff)[0])
        inv_sqrt = np.real(sqrtm(np.linalg.inv(B_ff)))
        e = np.array([p[j] - p[i] for i, j in s.edges])
        self.e_norm = np.linalg.norm(e, axis=1)
        g = e / self.e_norm[:, None]
        N = [np.kron(self.R[k][None, :], np.eye(d)) @ inv_sqrt for k in range(len(s.edges))]
        self.alpha = np.array([float(np.linalg.norm(g[k] @ N_k)) for k, N_k in enumerate(N)])
        self.beta = np.array([float(np.linalg.norm(geometry.projection(g[k]) @ N_k, 2)) for k, N_k in enumerate(N)])
        self.N_norm = np.array([float(np.linalg.norm(N_k, 2)) for N_k in N])
        self.mu_max = float(np.min(self.e_norm / np.maximum(self.alpha, 1e-300)))

    def epsilon(self, mu: float) -> np.ndarray:
        return mu * self.beta / (self.e_norm - mu * self.alpha)

    def lambda_lower(self, mu: float) -> float:
        if mu >= self.mu_max:
            return -np.inf
        L = (self.R.T * self.epsilon(mu)) @ self.R
        return self.lam_min - float(np.linalg.eigvalsh(L)[-1])

    def V_bar(self, mu: float, k_p: float) -> float:
        """V̄(μ) = k_p μ² / (2 max_k(‖e*_k‖ + μ ‖N_k‖)) (eq:initial-condition)."""
        return k_p * mu**2 / (2 * float(np.max(self.e_norm + mu * self.N_norm)))

    def mu_bar(self) -> float:
        hi = self.mu_max * (1 - 1e-12)
        if self.lambda_lower(hi) > 0:
            return hi
        return float(brentq(self.lambda_lower, 1e-12, hi, xtol=1e-12))


def _theta_hat0(s: Scenario, theta_hat0) -> np.ndarray:
    """Θ̂_i(0) for every follower (n_f, n_params): zero (the paper's), or a prior broadcast."""
    if theta_hat0 is None:
        return np.zeros((s.n_f, s.model.n_params))
    return check_array(
        np.broadcast_to(np.asarray(theta_hat0, dtype=float), (s.n_f, s.model.n_params)),
        (s.n_f, s.model.n_params),
        "theta_hat0",
    )


def initial_lyapunov(
    s: Scenario, p: np.ndarray, v: np.ndarray, gains: Gains, B_ff: np.ndarray, theta_hat0=None
) -> dict:
    """The terms of V(0) (eq:lyapunov) with η(0) = 0 for all agents' p, v (n, d), their sum V0, and
    s(0) = p̃_fᵀ B*_ff p̃_f."""
    n_l, n_f = s.n_l, s.n_f
    v_r0 = s.leader_motion.velocity(np.zeros(1))[0]
    e = np.array([p[j] - p[i] for i, j in s.edges])
    g_star = np.array([s.p_star_array[j] - s.p_star_array[i] for i, j in s.edges])
    g_star /= np.linalg.norm(g_star, axis=1, keepdims=True)
    theta_tilde = s.follower_theta - _theta_hat0(s, theta_hat0)
    if gains.adaptation_gain > 0:
        V_par = 0.5 * float(np.sum(theta_tilde**2)) / gains.adaptation_gain
    else:  # Λ = 0: no adaptation, Θ̂ stays at its start
        V_par = 0.0 if not np.any(theta_tilde) else np.inf
    p_tilde = (p[n_l:] - s.p_star_array[n_l:]).ravel()
    V = {
        "bearing": gains.k_p * float(np.sum(np.linalg.norm(e, axis=1) - np.sum(e * g_star, axis=1))),
        "velocity": 0.5
        * sum(float(v[i] @ s.model.M(p[i], theta=s.follower_theta[i - n_l]) @ v[i]) for i in range(n_l, s.n)),
        "eta": 0.5 * n_f * float(v_r0 @ v_r0),
        "parameter": V_par,
    }
    return V | {"V0": sum(V.values()), "s0": float(p_tilde @ B_ff @ p_tilde)}


def certify(
    scenario: str | Scenario = "paper_case1",
    mu: float = 0.93,
    *,
    gains: Gains = PAPER_GAINS,
    seed: int = 0,
    p_f: np.ndarray | None = None,
    v_f: np.ndarray | None = None,
    theta_hat0=None,
) -> Certificate:
    """Evaluate Lemma 2 and Theorem 1 at μ for the scenario's initial state (drawn by the scenario
    with ``seed``, as the env's reset draws it, or given as p_f, v_f) with η(0) = 0 and Θ̂(0) =
    ``theta_hat0`` (default 0, the paper's; a prior (n_params,) or (n_f, n_params) shrinks V(0))."""
    s = make_scenario(scenario)
    if not (np.isfinite(mu) and 0 < mu <= 2):
        raise ValueError(f"mu (a level of the bearing error, which is at most 2) must be in (0, 2], got {mu}")
    seed = checks.integer(seed, "seed", minimum=0)
    geo = _Geometry(s)
    p_draw, v_draw = s.draw_start(seed)
    p_follow = p_draw if p_f is None else check_array(p_f, p_draw.shape, "p_f")
    if p_f is not None:
        s.check_start(p_follow)
    v_follow = v_draw if v_f is None else check_array(v_f, v_draw.shape, "v_f")
    return _certificate(s, geo, mu, gains, p_follow, v_follow, theta_hat0)


def _certificate(s, geo, mu, gains, p_follow, v_follow, theta_hat0) -> Certificate:
    n_l, n_f = s.n_l, s.n_f
    v_r0 = s.leader_motion.velocity(np.zeros(1))[0]
    p = np.vstack([s.p_star_array[:n_l], p_follow])
    v = np.vstack([np.tile(v_r0, (n_l, 1)), v_follow])
    V = initial_lyapunov(s, p, v, gains, geo.B_ff, theta_hat0)
    s0 = V["s0"]
    lam_lower = geo.lambda_lower(mu)
    delta_a = float(s.leader_motion.delta_a)
    gamma = gains.gamma_for(delta_a)
    gamma_req = np.sqrt(n_f) * delta_a / np.sqrt(lam_lower) if lam_lower > 0 else np.inf
    beta_req = np.sqrt(n_f) * delta_a
    V_bar = geo.V_bar(mu, gains.k_p)
    V0 = V["V0"]
    ratio = float(np.max(mu * geo.alpha / geo.e_norm))
    conditions = {
        "B_ff_positive": geo.lam_min > 0,
        "lemma2_domain": ratio < 1,
        "lambda_lower_positive": lam_lower > 0,
        "initial_in_Omega": s0 < mu**2,
        "V0_below_Vbar": V0 < V_bar,
        "gamma": gamma > gamma_req if delta_a > 0 else gamma >= 0,
        "beta": gains.beta > beta_req if delta_a > 0 else gains.beta >= 0,
    }
    return Certificate(
        mu=float(mu),
        lambda_min_Bff=geo.lam_min,
        alpha=tuple(geo.alpha),
        beta_k=tuple(geo.beta),
        epsilon=tuple(geo.epsilon(mu)) if ratio < 1 else (),
        lambda_lower=lam_lower,
        mu_bar=geo.mu_bar(),
        V_bar=V_bar,
        V0=V0,
        V0_bearing=V["bearing"],
        V0_velocity=V["velocity"],
        V0_eta=V["eta"],
        V0_parameter=V["parameter"],
        s0=s0,
        mu_alpha_ratio=ratio,
        delta_a=delta_a,
        gamma=gamma,
        beta=gains.beta,
        gamma_required=float(gamma_req),
        beta_required=float(beta_req),
        conditions={k: bool(v) for k, v in conditions.items()},
    )


@dataclass(frozen=True)
class StartCertificate:
    """How much of a scenario's start distribution Theorem 1 certifies (for some μ < μ̄)."""

    fraction: float  # certified share of the drawn starts
    starts: int  # starts drawn
    distinct: bool  # False: every draw is the same start (fixed p_f0 or init_radius 0)
    lambda_min_Bff: float
    mu_bar: float


def certified_fraction(
    scenario: str | Scenario,
    *,
    gains: Gains = PAPER_GAINS,
    theta_hat0=None,
    starts: int = 200,
    seed: int = 0,
    mu_grid: int = 400,
) -> StartCertificate:
    """Share of the scenario's start distribution (``starts`` draws; one if starts are fixed) for
    which some μ in (0, μ̄) on a grid satisfies every condition of Theorem 1: V(0) < V̄(μ),
    s(0) < μ², λ̲(μ) > 0, μα_k < ‖e*_k‖ and the gain conditions eq:xi_condition."""
    s = make_scenario(scenario)
    geo = _Geometry(s)
    mu_bar = geo.mu_bar()
    mus = mu_bar * np.linspace(1e-3, 1 - 1e-6, mu_grid)
    lam = np.array([geo.lambda_lower(mu) for mu in mus])
    V_bar = np.array([geo.V_bar(mu, gains.k_p) for mu in mus])
    delta_a = float(s.leader_motion.delta_a)
    mu_ok = (lam > 0) & (mus * np.max(geo.alpha / geo.e_norm) < 1)
    if delta_a > 0:
        mu_ok &= gains.gamma_for(delta_a) > np.sqrt(s.n_f) * delta_a / np.sqrt(np.maximum(lam, 1e-300))
        mu_ok &= gains.beta > np.sqrt(s.n_f) * delta_a
    distinct = s.p_f0 is None and s.init_radius > 0
    n = starts if distinct else 1
    v_r0 = s.leader_motion.velocity(np.zeros(1))[0]
    ok = 0
    for episode in range(n):  # the episodes a world seeded ``seed`` starts from, reset after reset
        p_f, v_f = s.draw_start(seed, episode)
        p = np.vstack([s.p_star_array[: s.n_l], p_f])
        v = np.vstack([np.tile(v_r0, (s.n_l, 1)), v_f])
        V = initial_lyapunov(s, p, v, gains, geo.B_ff, theta_hat0)
        ok += bool(np.any(mu_ok & (V["s0"] < mus**2) & (V["V0"] < V_bar)))
    return StartCertificate(ok / n, n, distinct, geo.lam_min, mu_bar)


def lambda_min_Bff_along(s: Scenario, p: np.ndarray) -> np.ndarray:
    """λ_min(B_ff(t)) for configurations p (T, n, d) with the scenario's graph."""
    return np.array([geometry.lambda_min_Bff(q, s.edges, s.n_l) for q in p])


def s_along(s: Scenario, p: np.ndarray, target: np.ndarray) -> np.ndarray:
    """s(t) = p̃_fᵀ B*_ff p̃_f for configurations and targets (T, n, d)."""
    B_ff = _Geometry(s).B_ff
    pt = (p[:, s.n_l :] - target[:, s.n_l :]).reshape(len(p), -1)
    return np.einsum("ti,ij,tj->t", pt, B_ff, pt)

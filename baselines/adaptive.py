"""The adaptive bearing-only formation tracking law (eq:local_control_law), in sampled time.

Follower i, from its observation only:
    η̇_i     = k_p Σ_j (g_ij - g*_ij) + k_v Σ_j ġ_ij + γ Σ_j P_g_ij sgn(ġ_ij)      (eq:local_controller_eta)
    u_i      = η̇_i + Y_i(p_i, v_i, η_i, η̇_i) Θ̂_i - β sgn(v_i - η_i)               (eq:local_controller_u)
    dΘ̂_i/dt = -Λ_i Y_iᵀ(p_i, v_i, η_i, η̇_i) (v_i - η_i)                          (eq:local_controller_theta)
The control is held over the control period; η and Θ̂ advance by explicit Euler at that period.

Variants (docs/spec.md §6): ``paper`` (exact sgn), ``smooth`` (tanh(x/ε) boundary layer), ``projection``
(Θ̂ kept in a box), ``smooth+projection``, and ``sigma`` / ``smooth+sigma`` (σ-modification,
dΘ̂/dt = -Λ(Yᵀ(v - η) + σ Θ̂)). ``sampled`` is designed for 100 Hz (see :data:`SAMPLED`): the
boundary layer and projection, plus a normalised gradient step
Θ̂ ← Θ̂ - dt Λ Yᵀ s / (1 + dt ‖Y‖²_Λ) (bounded per step whatever the size of Y), a saturated
reference acceleration ‖η̇_i‖ ≤ η̇_max |N_i| (η̇_i is a sum over the |N_i| neighbours, so the bound
is per neighbour: a fixed bound saturated followers of high degree all the time and the adaptation
then learnt from the distorted η̇), a smooth dead zone on the adaptation (the step is scaled by
max(0, 1 - δ/‖s‖): sampling leaves a floor in s = v - η, and integrating Yᵀs on it made Θ̂ wander),
and velocity-error feedback -k_s (v_i - η_i), the standard
term of Slotine–Li designs (it adds -k_s‖s‖² to V̇ in continuous time, so Theorem 1's argument stands).
``smooth+projection`` and ``sampled`` adapt saturation-aware: while the commanded force exceeds the
actuator bound u_max on an axis, Θ̂ is held (the error s then reflects the missing force, not the
model, and integrating it winds Θ̂ up).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from bearing_env.core.elementary import tanh
from bearing_env.core.models import regressor_rows
from bearing_env.core.sensing import own_offsets, slot_offsets
from bearing_env.core.step import env_step, fused_rollout
from bearing_env.core.vec3 import add, dot, load, scale, sub, vec
from bearing_env.paper import PAPER_GAINS, Gains
from bearing_env.policy import PolicySpec

from .base import CompiledPolicy

_OFF = dict(smooth=False, projection=False, sigma=False, sampled=False, saturation=False)
VARIANTS = {
    "paper": _OFF,
    "smooth": _OFF | dict(smooth=True),
    "projection": _OFF | dict(projection=True),
    "smooth+projection": _OFF | dict(smooth=True, projection=True, saturation=True),
    "sigma": _OFF | dict(sigma=True),
    "smooth+sigma": _OFF | dict(smooth=True, sigma=True),
    "sampled": _OFF | dict(smooth=True, projection=True, sampled=True, saturation=True),
}
# defaults of the sampled variant's extra terms: k_s (N per m/s), η̇_max (m/s² per neighbour), the
# adaptation dead zone (m/s; chosen on validation formations, docs/design/dead_zone.md)
SAMPLED = dict(k_s=10.0, eta_dot_max=10.0, dead_zone=0.05)


class LawParams(NamedTuple):
    """Everything adaptive_law needs besides the observation and its memory."""

    D: int  # neighbour slots
    kind: int  # model structure (regressor)
    k_p: float
    k_v: float
    gamma: float
    beta: float
    lam: np.ndarray  # (n_params,) diagonal of Λ
    eps: float  # boundary layer (0: exact sgn)
    project: bool
    lo: np.ndarray  # (n_params,) projection box
    hi: np.ndarray
    sigma: float  # σ-modification (0: off)
    k_s: float  # velocity-error gain (0: off, the paper's)
    eta_dot_max: float  # bound on ‖η̇_i‖ per neighbour (0: off)
    normalise: bool  # normalised gradient step
    dead_zone: float  # no adaptation while ‖v - η‖ < this (0: off)
    dt: float  # control period
    u_max: float  # Θ̂ held while |u| exceeds it on an axis (saturation-aware adaptation; 0: off)


@njit(cache=True, inline="always", error_model="numpy")
def _sgn(x, eps):
    """sgn(x), or the boundary layer tanh(x/ε) when ε > 0."""
    return np.sign(x) if eps == 0.0 else tanh(x / eps)


@njit(cache=True, inline="always", error_model="numpy")
def _sgn3(x, eps, d):
    """_sgn of the first d components of a 3-tuple; the padding past d stays 0 (what sgn(0) = tanh(0)
    would give, without computing a tanh of 0 per 2-D vector)."""
    return _sgn(x[0], eps), _sgn(x[1], eps) if d > 1 else 0.0, _sgn(x[2], eps) if d > 2 else 0.0


@njit(cache=True, error_model="numpy")
def adaptive_law(obs, u, eta, theta_hat, prm):
    """One control step for every follower of every world: writes u, advances η and Θ̂ in place.
    A follower's vectors are 3-tuples (:mod:`bearing_env.core.vec3`), Y its three rows of three."""
    B, n_f, _ = obs.shape
    d = eta.shape[2]
    n_params = theta_hat.shape[2]
    p_at, v_at = own_offsets(prm.D, d)
    for b in range(B):
        for f in range(n_f):
            eta_dot = (0.0, 0.0, 0.0)
            degree = 0
            for k in range(prm.D):
                m, g_at, g_dot_at, g_star_at = slot_offsets(k, d)
                if obs[b, f, m] == 0.0:
                    continue
                degree += 1
                g, g_dot, g_star = load(obs, b, f, g_at, d), load(obs, b, f, g_dot_at, d), load(obs, b, f, g_star_at, d)
                sg = _sgn3(g_dot, prm.eps, d)
                projected = sub(sg, scale(g, dot(g, sg)))  # P_g sgn(ġ)
                eta_dot = add(
                    eta_dot,
                    add(add(scale(sub(g, g_star), prm.k_p), scale(g_dot, prm.k_v)), scale(projected, prm.gamma)),
                )  # + k_p (g - g*) + k_v ġ + γ P_g sgn(ġ)
            if prm.eta_dot_max > 0.0:  # saturated reference acceleration, per neighbour (sampled variant)
                norm = np.sqrt(dot(eta_dot, eta_dot))
                bound = prm.eta_dot_max * degree
                if norm > bound:
                    eta_dot = scale(eta_dot, bound / norm)
            eta_f, v = load(eta, b, f, 0, d), load(obs, b, f, v_at, d)
            Y = regressor_rows(prm.kind, load(obs, b, f, p_at, d), v, eta_f, eta_dot)
            th = load(theta_hat, b, f, 0, n_params)
            s = sub(v, eta_f)
            sg = _sgn3(s, prm.eps, d)
            saturated = False
            for a in range(d):
                u[b, f, a] = (
                    eta_dot[a] - prm.beta * sg[a] - prm.k_s * s[a] + Y[a][0] * th[0] + Y[a][1] * th[1] + Y[a][2] * th[2]
                )
                saturated |= prm.u_max > 0.0 and abs(u[b, f, a]) > prm.u_max
            step = 0.0 if saturated else prm.dt
            if prm.dead_zone > 0.0:  # smooth dead zone: the step fades to 0 as ‖s‖ falls to the floor
                ns = np.sqrt(dot(s, s))
                step *= max(0.0, 1.0 - prm.dead_zone / ns) if ns > 0.0 else 0.0
            lam = vec(prm.lam, n_params)
            if prm.normalise:  # Θ̂ step bounded whatever ‖Y‖: dt / (1 + dt ‖Y‖²_Λ)
                yy = 0.0
                for c in range(n_params):
                    for a in range(d):
                        yy += lam[c] * Y[a][c] ** 2
                step = step / (1.0 + prm.dt * yy)
            for c in range(n_params):  # dΘ̂ = -Λ (Yᵀ (v - η) + σ Θ̂)
                ys = 0.0 + Y[0][c] * s[0] + Y[1][c] * s[1] + Y[2][c] * s[2]
                t = th[c] - step * lam[c] * (ys + prm.sigma * th[c])
                if prm.project:
                    t = min(max(t, prm.lo[c]), prm.hi[c])
                theta_hat[b, f, c] = t
            for a in range(d):
                eta[b, f, a] += prm.dt * eta_dot[a]


@njit(cache=True, error_model="numpy", _nrt=False)
def adaptive_rollout(args):  # the fused rollout of adaptive_law, cached on disk (baselines.base.CompiledPolicy)
    return fused_rollout(adaptive_law, env_step, args)


# bearing tune: gain -> (low, high), log-uniform, or (0, low, high): off or log-uniform (a term the law may
# do without: adaptation, the velocity-error feedback); wide enough that no tuned gain lies in the outer 10 %
SPACE = {"k_p": (2.0, 2000.0), "k_v": (0.1, 200.0), "adaptation_gain": (0.0, 1e-3, 1e4)}
SAMPLED_SPACE = SPACE | {"k_s": (0.0, 0.01, 500.0)}
# started at the nominal Θ the laws take a harder push in 3-D: k_p reached 1476 of 2000 there (the outer 10 %)
PRIOR_SPACE, SAMPLED_PRIOR_SPACE = (s | {"k_p": (2.0, 2e4)} for s in (SPACE, SAMPLED_SPACE))


class AdaptiveBearingLaw(CompiledPolicy):
    """The paper's law as a Policy. ``gains`` default to the paper's (:data:`bearing_env.PAPER_GAINS`:
    k_p 40, k_v 30, β 0.1, Λ 45 I, γ = 1 when the leaders accelerate, else 0); keyword arguments
    change single gains (``AdaptiveBearingLaw("smooth", k_v=10)``). ``epsilon`` is the boundary
    layer of the smooth variants, ``sigma`` the σ-modification, ``theta_bounds`` the projection box
    (default: the model's prior box, ``bearing_env.MODELS``). ``theta_hat0`` is Θ̂_i(0): None
    (zero, the paper's), ``"nominal"`` (the model structure's catalogue Θ, ``PolicySpec.theta_nominal``;
    a scenario's true Θ may differ from it) or a vector; it enters Theorem 1 through the parameter
    term ½Θ̃ᵀΛ⁻¹Θ̃ of V(0) (``bearing_env.certify.certify(..., theta_hat0=...)``). ``saturation_aware``
    overrides the variant's saturation-aware adaptation (module docstring)."""

    law, rollout_driver = adaptive_law, staticmethod(adaptive_rollout)

    def __init__(
        self,
        variant: str = "smooth+projection",
        *,
        gains: Gains = PAPER_GAINS,
        epsilon: float = 0.05,
        sigma: float = 0.01,
        theta_bounds=None,
        theta_hat0=None,
        k_s: float | None = None,
        eta_dot_max: float | None = None,
        dead_zone: float | None = None,
        saturation_aware: bool | None = None,
        **gain_changes,
    ):
        if variant not in VARIANTS:
            raise ValueError(f"unknown variant {variant!r}; known: {sorted(VARIANTS)}")
        self.variant, self.flags = variant, VARIANTS[variant]
        if saturation_aware is not None:  # the variant's choice, changed (a residual's recorded base)
            self.flags = self.flags | {"saturation": bool(saturation_aware)}
        sampled = self.flags["sampled"]
        k_s = (SAMPLED["k_s"] if sampled else 0.0) if k_s is None else k_s
        eta_dot_max = (SAMPLED["eta_dot_max"] if sampled else 0.0) if eta_dot_max is None else eta_dot_max
        dead_zone = (SAMPLED["dead_zone"] if sampled else 0.0) if dead_zone is None else dead_zone
        for name, val in dict(
            epsilon=epsilon, sigma=sigma, k_s=k_s, eta_dot_max=eta_dot_max, dead_zone=dead_zone
        ).items():
            if isinstance(val, bool) or not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {val}")
        self.k_s, self.eta_dot_max, self.dead_zone = float(k_s), float(eta_dot_max), float(dead_zone)
        self.name = f"adaptive[{variant}]"
        self.gains = gains.replace(**gain_changes) if gain_changes else gains
        self.epsilon, self.sigma = float(epsilon), float(sigma)
        self.theta_bounds = theta_bounds
        if isinstance(theta_hat0, str):
            if theta_hat0 != "nominal":
                raise ValueError(f"theta_hat0 must be None, 'nominal' or a finite vector, got {theta_hat0!r}")
        elif theta_hat0 is not None:
            theta_hat0 = np.asarray(theta_hat0, dtype=np.float64)
            if theta_hat0.ndim != 1 or not np.all(np.isfinite(theta_hat0)):
                raise ValueError(f"theta_hat0 must be None, 'nominal' or a finite vector, got {theta_hat0}")
        self.theta_hat0 = theta_hat0

    def reset_memory(self, spec: PolicySpec, num_worlds: int) -> None:
        self.eta = np.zeros((num_worlds, spec.n_f, spec.d))
        self.theta_hat = np.zeros((num_worlds, spec.n_f, spec.n_params))
        self._gamma = self.gains.gamma_for(spec.delta_a)
        bounds = np.asarray(self.theta_bounds or spec.theta_bounds, dtype=np.float64)
        if bounds.shape != (spec.n_params, 2):
            raise ValueError(f"theta_bounds must have shape ({spec.n_params}, 2), got {bounds.shape}")
        self._lo, self._hi = np.ascontiguousarray(bounds[:, 0]), np.ascontiguousarray(bounds[:, 1])
        self._lam = np.full(spec.n_params, self.gains.adaptation_gain)
        if self.theta_hat0 is None:
            self._theta0 = np.zeros(spec.n_params)
        else:
            self._theta0 = np.asarray(
                spec.theta_nominal if isinstance(self.theta_hat0, str) else self.theta_hat0, dtype=np.float64
            )
            if self._theta0.shape != (spec.n_params,):
                raise ValueError(
                    f"theta_hat0 must have {spec.n_params} entries for {spec.model_name}, got {self._theta0.shape}"
                )

    def compiled(self, episode_start: np.ndarray):
        """(kernel, args) with ``kernel(obs, u, *args)`` one control step in compiled code; restarts
        η (at 0) and Θ̂ (at Θ̂(0)) of the worlds where ``episode_start`` is true."""
        start = np.asarray(episode_start, dtype=bool)
        self.eta[start] = 0.0
        self.theta_hat[start] = self._theta0
        f, g = self.flags, self.gains
        prm = LawParams(
            self.spec.layout.max_degree,
            self.spec.model_kind,
            g.k_p,
            g.k_v,
            self._gamma,
            g.beta,
            self._lam,
            self.epsilon if f["smooth"] else 0.0,
            f["projection"],
            self._lo,
            self._hi,
            self.sigma if f["sigma"] else 0.0,
            self.k_s,
            self.eta_dot_max,
            f["sampled"],
            self.dead_zone,
            float(self.spec.control_dt),
            float(self.spec.u_max) if f["saturation"] else 0.0,
        )
        return adaptive_law, (self.eta, self.theta_hat, prm)

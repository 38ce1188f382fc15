"""Batched simulator: B independent worlds, state (B, n, d), control held over each period.

Leaders follow p_l(t) = p_l(0) + ∫ v_r exactly (tabulated once per horizon); followers integrate
eq:dym over ``substeps`` fixed physics steps of h = control_dt / substeps, by semi-implicit Euler
(v ← v + h p̈(p, v, u); p ← p + h v) or classical RK4, under the held control u.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .models import acceleration

SEMI_IMPLICIT_EULER, RK4 = 0, 1
INTEGRATORS = {"semi_implicit_euler": SEMI_IMPLICIT_EULER, "rk4": RK4}


@njit(cache=True, error_model="numpy")
def _rk4_step(kind, theta, payload, friction, p, v, u, h, M, C, rhs, k):
    """One RK4 step of (ṗ, v̇) = (v, p̈(p, v, u)) in place; k is scratch (8, d)."""
    d = p.shape[0]
    pk, vk, kv1, kv2, kv3, kv4, kp2, kp3 = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7]
    acceleration(kind, theta, payload, friction, p, v, u, kv1, M, C, rhs)
    for a in range(d):
        kp2[a] = v[a] + 0.5 * h * kv1[a]
        pk[a] = p[a] + 0.5 * h * v[a]
        vk[a] = kp2[a]
    acceleration(kind, theta, payload, friction, pk, vk, u, kv2, M, C, rhs)
    for a in range(d):
        kp3[a] = v[a] + 0.5 * h * kv2[a]
        pk[a] = p[a] + 0.5 * h * kp2[a]
        vk[a] = kp3[a]
    acceleration(kind, theta, payload, friction, pk, vk, u, kv3, M, C, rhs)
    for a in range(d):
        pk[a] = p[a] + h * kp3[a]
        vk[a] = v[a] + h * kv3[a]
    acceleration(kind, theta, payload, friction, pk, vk, u, kv4, M, C, rhs)
    for a in range(d):
        p[a] += h / 6.0 * (v[a] + 2.0 * kp2[a] + 2.0 * kp3[a] + vk[a])
        v[a] += h / 6.0 * (kv1[a] + 2.0 * kv2[a] + 2.0 * kv3[a] + kv4[a])


@njit(cache=True, error_model="numpy")
def advance_world(p, v, u, step, n_l, kind, theta, payload, friction, p_l0, disp, vel, substeps, h,
                  integrator, M, C, rhs, acc, k):
    """Advance one world (p, v: (n, d)) from control step ``step`` by one period under held u (eq:dym)."""
    n, d = p.shape
    for f in range(n - n_l):
        i = n_l + f
        for _ in range(substeps):
            if integrator == SEMI_IMPLICIT_EULER:
                acceleration(kind, theta, payload, friction, p[i], v[i], u[f], acc, M, C, rhs)
                for a in range(d):
                    v[i, a] += h * acc[a]
                    p[i, a] += h * v[i, a]
            else:
                _rk4_step(kind, theta, payload, friction, p[i], v[i], u[f], h, M, C, rhs, k)
    for i in range(n_l):
        for a in range(d):
            p[i, a] = p_l0[i, a] + disp[step + 1, a]
            v[i, a] = vel[step + 1, a]


@njit(cache=True, error_model="numpy")
def advance(p, v, u, step, n_l, kind, theta, payload, friction, p_l0, disp, vel,
            substeps, h, integrator):
    """Advance every world one control period under held u (B, n_f, d)."""
    d = p.shape[2]
    M, C, rhs, acc, k = np.empty((d, d)), np.empty((d, d)), np.empty(d), np.empty(d), np.empty((8, d))
    for b in range(p.shape[0]):
        advance_world(p[b], v[b], u[b], step[b], n_l, kind, theta, payload, friction, p_l0, disp, vel,
                      substeps, h, integrator, M, C, rhs, acc, k)
        step[b] += 1


class Simulator:
    """The physics of one scenario for B worlds; no sensing, no reward, no gymnasium types."""

    def __init__(self, scenario, num_envs: int = 1, max_cycles: int | None = None):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.scenario = scenario
        self.num_envs = int(num_envs)
        s = scenario
        self.n, self.d, self.n_l = s.n, s.d, s.n_l
        self._theta = np.asarray(s.model.theta, dtype=np.float64)
        self._p_star = s.p_star_array
        self.p = np.zeros((self.num_envs, self.n, self.d))
        self.v = np.zeros_like(self.p)
        self.step_count = np.zeros(self.num_envs, dtype=np.int64)
        self.set_horizon(max_cycles if max_cycles is not None else s.max_cycles)

    def set_horizon(self, max_cycles: int) -> None:
        """Tabulate the leaders' displacement and velocity at every control instant up to max_cycles."""
        s = self.scenario
        self.max_cycles = int(max_cycles)
        n_fine = self.max_cycles * s.substeps
        t_fine = np.arange(n_fine + 1) * (s.control_dt / s.substeps)
        self._disp = np.ascontiguousarray(s.leader_motion.displacement(t_fine)[:: s.substeps])
        self._vel = np.ascontiguousarray(s.leader_motion.velocity(t_fine[:: s.substeps]))

    def reset(self, worlds: np.ndarray, p_f: np.ndarray, v_f: np.ndarray) -> None:
        """Start the given worlds at t = 0: leaders on target, followers at p_f, v_f (w, n_f, d)."""
        n_l = self.n_l
        self.step_count[worlds] = 0
        self.p[worlds, :n_l] = self._p_star[:n_l] + self._disp[0]
        self.v[worlds, :n_l] = self._vel[0]
        self.p[worlds, n_l:] = p_f
        self.v[worlds, n_l:] = v_f

    def step(self, u: np.ndarray) -> None:
        """Advance all worlds by one control period under u (B, n_f, d), float64."""
        if np.any(self.step_count >= self.max_cycles):
            raise RuntimeError("a world is at its horizon; reset it before stepping")
        s = self.scenario
        advance(self.p, self.v, u, self.step_count, self.n_l, s.model.kind, self._theta,
                s.payload, s.friction, self._p_star[: self.n_l], self._disp, self._vel,
                s.substeps, s.control_dt / s.substeps, INTEGRATORS[s.integrator])

    @property
    def time(self) -> np.ndarray:
        return self.step_count * self.scenario.control_dt

    def target(self) -> np.ndarray:
        """p*(t) (B, n, d): the t = 0 target shifted by the leaders' displacement."""
        return self._p_star[None] + self._disp[self.step_count][:, None, :]

    def leader_velocity(self) -> np.ndarray:
        """v_r(t) (B, d)."""
        return self._vel[self.step_count]

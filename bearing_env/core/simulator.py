"""Batched simulator: B independent worlds, state (B, n, d), control held over each period.

Leaders follow p_l(t) = p_l(0) + ∫ v_r exactly (tabulated once per horizon); followers integrate
eq:dym over ``substeps`` fixed physics steps of h = control_dt / substeps, by semi-implicit Euler
(v ← v + h p̈(p, v, u); p ← p + h v) or classical RK4, under the held control u.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..checks import fits_in_memory, integer
from .models import acceleration
from .types import Physics, State

SEMI_IMPLICIT_EULER, RK4 = 0, 1
INTEGRATORS = {"semi_implicit_euler": SEMI_IMPLICIT_EULER, "rk4": RK4}


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_step(kind, theta, payload, friction, p, v, u, h, k):
    """One RK4 step of (ṗ, v̇) = (v, p̈(p, v, u)) in place; k is scratch (8, d)."""
    d = p.shape[0]
    pk, vk, kv1, kv2, kv3, kv4, kp2, kp3 = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7]
    acceleration(kind, theta, payload, friction, p, v, u, kv1)
    for a in range(d):
        kp2[a] = v[a] + 0.5 * h * kv1[a]
        pk[a] = p[a] + 0.5 * h * v[a]
        vk[a] = kp2[a]
    acceleration(kind, theta, payload, friction, pk, vk, u, kv2)
    for a in range(d):
        kp3[a] = v[a] + 0.5 * h * kv2[a]
        pk[a] = p[a] + 0.5 * h * kp2[a]
        vk[a] = kp3[a]
    acceleration(kind, theta, payload, friction, pk, vk, u, kv3)
    for a in range(d):
        pk[a] = p[a] + h * kp3[a]
        vk[a] = v[a] + h * kv3[a]
    acceleration(kind, theta, payload, friction, pk, vk, u, kv4)
    for a in range(d):
        p[a] += h / 6.0 * (v[a] + 2.0 * kp2[a] + 2.0 * kp3[a] + vk[a])
        v[a] += h / 6.0 * (kv1[a] + 2.0 * kv2[a] + 2.0 * kv3[a] + kv4[a])


@njit(cache=True, inline="always", error_model="numpy")
def advance_world(p, v, u, step, phys, acc, k):
    """Advance one world (p, v: (n, d)) from control step ``step`` by one period under held u (eq:dym)."""
    n, d = p.shape
    h = phys.h
    for f in range(n - phys.n_l):
        i = phys.n_l + f
        for _ in range(phys.substeps):
            if phys.integrator == SEMI_IMPLICIT_EULER:
                acceleration(phys.kind, phys.theta[f], phys.payload, phys.friction, p[i], v[i], u[f], acc)
                for a in range(d):
                    v[i, a] += h * acc[a]
                    p[i, a] += h * v[i, a]
            else:
                _rk4_step(phys.kind, phys.theta[f], phys.payload, phys.friction, p[i], v[i], u[f], h, k)
    for i in range(phys.n_l):
        for a in range(d):
            p[i, a] = phys.p_l0[i, a] + phys.leader_disp[step + 1, a]
            v[i, a] = phys.leader_vel[step + 1, a]


class Simulator:
    """The physics state of one scenario for B worlds and the leaders' tables; no sensing, no
    reward, no gymnasium types. The step itself is :func:`bearing_env.core.step.env_step`."""

    def __init__(self, scenario, num_worlds: int = 1, max_cycles: int | None = None):
        self.scenario = s = scenario
        self.num_worlds = integer(num_worlds, "num_worlds", minimum=1, floats=False)
        self.n, self.d, self.n_l = s.n, s.d, s.n_l
        self.theta = np.ascontiguousarray(s.follower_theta)  # (n_f, n_params)
        self.p_star = np.array(s.p_star_array, dtype=np.float64)  # a writeable copy: one kernel signature
        self.p = np.zeros((self.num_worlds, self.n, self.d))
        self.v = np.zeros_like(self.p)
        self.step_count = np.zeros(self.num_worlds, dtype=np.int64)
        self.set_max_cycles(max_cycles if max_cycles is not None else s.max_cycles)

    def set_max_cycles(self, max_cycles: int) -> None:
        """Tabulate the leaders' displacement and velocity at every control instant up to max_cycles."""
        s = self.scenario
        max_cycles = integer(max_cycles, "max_cycles", minimum=1, floats=False)
        fine = max_cycles * s.substeps + 1  # a time grid plus ~4 (T, d) arrays while tabulating
        fits_in_memory(8.0 * fine * (1 + 4 * s.d), f"the leader table of {max_cycles} control steps x {s.substeps} "
                       f"substeps (horizon {max_cycles * s.control_dt:g} s at {s.control_dt:g} s)")
        self.max_cycles = max_cycles
        t_fine = np.arange(self.max_cycles * s.substeps + 1) * s.physics_dt
        self.leader_disp = np.ascontiguousarray(s.leader_motion.displacement(t_fine)[:: s.substeps])
        self.leader_vel = np.ascontiguousarray(s.leader_motion.velocity(t_fine[:: s.substeps]))

    def physics(self) -> Physics:
        """The kernel's view of the plant and the leader tables (core.types.Physics)."""
        s = self.scenario
        return Physics(s.n_l, s.model.kind, self.theta, s.payload, s.friction,
                       np.ascontiguousarray(self.p_star[: s.n_l]), self.leader_disp, self.leader_vel, s.substeps,
                       s.physics_dt, INTEGRATORS[s.integrator])

    def state(self) -> State:
        return State(self.p, self.v, self.step_count)

    def reset(self, worlds: np.ndarray, p_f: np.ndarray, v_f: np.ndarray) -> None:
        """Start the given worlds at t = 0: leaders on target, followers at p_f, v_f (w, n_f, d)."""
        n_l = self.n_l
        self.step_count[worlds] = 0
        self.p[worlds, :n_l] = self.p_star[:n_l] + self.leader_disp[0]
        self.v[worlds, :n_l] = self.leader_vel[0]
        self.p[worlds, n_l:] = p_f
        self.v[worlds, n_l:] = v_f

    @property
    def time(self) -> np.ndarray:
        return self.step_count * self.scenario.control_dt

    def target(self) -> np.ndarray:
        """p*(t) (B, n, d): the t = 0 target shifted by the leaders' displacement."""
        return self.p_star[None] + self.leader_disp[self.step_count][:, None, :]

"""Batched simulator: B independent worlds, state (B, n, d), control held over each period.

Leaders follow p_l(t) = p_l(0) + ∫ v_r exactly (tabulated once per horizon); followers integrate
eq:dym over ``substeps`` fixed physics steps of h = control_dt / substeps, by semi-implicit Euler
(v ← v + h p̈(p, v, u); p ← p + h v) or classical RK4, under the held control u.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..checks import MAX_WORLDS, fits_in_memory, integer
from .models import acceleration
from .types import Physics, State
from .vec3 import axpy, load, row

SEMI_IMPLICIT_EULER, RK4 = 0, 1
INTEGRATORS = {"semi_implicit_euler": SEMI_IMPLICIT_EULER, "rk4": RK4}


@njit(cache=True, error_model="numpy")
def _times(step_count, dt, out):
    for b in range(step_count.shape[0]):
        out[b] = step_count[b] * dt


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_sum(x, h6, k1, k2, k3, k4):
    """x + h/6 (k1 + 2 k2 + 2 k3 + k4) for 3-tuples."""
    return (
        x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
    )


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_step(phys, th, p, v, u):
    """One classical RK4 step of (ṗ, v̇) = (v, p̈(p, v, u)) of a follower with parameters th: the new (p, v)."""
    h = phys.h
    kv1 = acceleration(phys.kind, th, phys.payload, phys.friction, p, v, u)
    kp2 = axpy(v, 0.5 * h, kv1)
    kv2 = acceleration(phys.kind, th, phys.payload, phys.friction, axpy(p, 0.5 * h, v), kp2, u)
    kp3 = axpy(v, 0.5 * h, kv2)
    kv3 = acceleration(phys.kind, th, phys.payload, phys.friction, axpy(p, 0.5 * h, kp2), kp3, u)
    kp4 = axpy(v, h, kv3)
    kv4 = acceleration(phys.kind, th, phys.payload, phys.friction, axpy(p, h, kp3), kp4, u)
    return _rk4_sum(p, h / 6.0, v, kp2, kp3, kp4), _rk4_sum(v, h / 6.0, kv1, kv2, kv3, kv4)


@njit(cache=True, inline="always", error_model="numpy")
def advance_world(b, state, u, phys):
    """Advance world b of the state by one control period under the held u (B, n_f, d) (eq:dym).
    Substeps outside, followers inside: each follower's substeps are one chain of dependent
    operations, and the followers' chains side by side are what the CPU can overlap."""
    d = state.p.shape[2]
    h = phys.h
    for _ in range(phys.substeps):
        for f in range(state.p.shape[1] - phys.n_l):
            i = phys.n_l + f
            th = row(phys.theta, f, phys.theta.shape[1])
            p_i, v_i, u_f = load(state.p, b, i, 0, d), load(state.v, b, i, 0, d), load(u, b, f, 0, d)
            if phys.integrator == SEMI_IMPLICIT_EULER:
                v_i = axpy(v_i, h, acceleration(phys.kind, th, phys.payload, phys.friction, p_i, v_i, u_f))
                p_i = axpy(p_i, h, v_i)
            else:
                p_i, v_i = _rk4_step(phys, th, p_i, v_i, u_f)
            for a in range(d):
                state.p[b, i, a] = p_i[a]
                state.v[b, i, a] = v_i[a]
    k = state.step[b] + 1
    for i in range(phys.n_l):
        for a in range(d):
            state.p[b, i, a] = phys.p_l0[i, a] + phys.leader_disp[k, a]
            state.v[b, i, a] = phys.leader_vel[k, a]


class Simulator:
    """The physics state of one scenario for B worlds and the leaders' tables; no sensing, no
    reward, no gymnasium types. The step itself is :func:`bearing_env.core.step.env_step`."""

    def __init__(self, scenario, num_worlds: int = 1, max_cycles: int | None = None):
        self.scenario = s = scenario
        self.num_worlds = integer(num_worlds, "num_worlds", minimum=1, floats=False, maximum=MAX_WORLDS)
        self.n, self.d, self.n_l = s.n, s.d, s.n_l
        fits_in_memory(8.0 * self.num_worlds * self.n * self.d * 8, f"{self.num_worlds} worlds of {self.n} agents")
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
        fits_in_memory(
            8.0 * fine * (1 + 4 * s.d),
            f"the leader table of {max_cycles} control steps x {s.substeps} "
            f"substeps (horizon {max_cycles * s.control_dt:g} s at {s.control_dt:g} s)",
        )
        self.max_cycles = max_cycles
        t_fine = np.arange(self.max_cycles * s.substeps + 1) * s.physics_dt
        self.leader_disp = np.ascontiguousarray(s.leader_motion.displacement(t_fine)[:: s.substeps])
        self.leader_vel = np.ascontiguousarray(s.leader_motion.velocity(t_fine[:: s.substeps]))

    def physics(self) -> Physics:
        """The kernel's view of the plant and the leader tables (core.types.Physics)."""
        s = self.scenario
        return Physics(
            s.n_l,
            s.model.kind,
            self.theta,
            s.payload,
            s.friction,
            np.ascontiguousarray(self.p_star[: s.n_l]),
            self.leader_disp,
            self.leader_vel,
            s.substeps,
            s.physics_dt,
            INTEGRATORS[s.integrator],
        )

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

    def time_into(self, out: np.ndarray) -> np.ndarray:
        """``time`` written into ``out`` (B,), what ``time`` gives bit for bit, without allocating."""
        _times(self.step_count, self.scenario.control_dt, out)
        return out

    def target(self) -> np.ndarray:
        """p*(t) (B, n, d): the t = 0 target shifted by the leaders' displacement."""
        return self.p_star[None] + self.leader_disp[self.step_count][:, None, :]

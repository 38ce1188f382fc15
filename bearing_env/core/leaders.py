"""Leader motions: every leader moves with the common velocity v_r(t) (eq:dym, leaders).

A motion gives v_r(t), v̇_r(t) vectorised over a time array, and the bound δ_a ≥ sup ‖v̇_r‖
(Assumption 2) used by the gain conditions eq:xi_condition.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from . import elementary


class LeaderMotion:
    """Base class: subclasses define ``d``, ``velocity(t)``, ``acceleration(t)``, ``delta_a``."""

    d: int

    def velocity(self, t: np.ndarray) -> np.ndarray:  # (T,) -> (T, d)
        raise NotImplementedError

    def acceleration(self, t: np.ndarray) -> np.ndarray:  # (T,) -> (T, d)
        raise NotImplementedError

    @property
    def delta_a(self) -> float:
        raise NotImplementedError

    def displacement(self, t: np.ndarray) -> np.ndarray:
        """∫_0^t v_r on the sorted grid t (t[0] = 0), by the trapezoid rule: (T, d)."""
        v = self.velocity(t)
        steps = 0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None]
        return np.concatenate([np.zeros((1, v.shape[1])), np.cumsum(steps, axis=0)])


def _sup_norm(f: Callable[[np.ndarray], np.ndarray], t_end: float) -> float:
    """sup ‖f(t)‖ over a dense grid of [0, t_end]."""
    t = np.linspace(0.0, t_end, 200_001)
    return float(np.linalg.norm(f(t), axis=1).max())


@njit(cache=True, error_model="numpy")
def _tanh_sin_cos(t, tau, omega):
    """tanh(t/τ), sin(ωt), cos(ωt) one element at a time by :mod:`bearing_env.core.elementary`, not
    numpy's CPU-dispatched loops nor the C library's: the same table on any x86-64."""
    th, sin, cos = np.empty(t.size), np.empty(t.size), np.empty(t.size)
    for k in range(t.size):
        th[k] = elementary.tanh(t[k] / tau)
        sin[k], cos[k] = elementary.sincos(omega * t[k])
    return th, sin, cos


@dataclass(frozen=True)
class TanhSine(LeaderMotion):
    """The paper's Case 1: v_r = [v0 tanh(t/τ), v0 κ tanh(t/τ) sin(ωt)] (zero in further axes)."""

    v0: float = 0.212
    kappa: float = 0.75
    omega: float = 2 * np.pi / 100
    tau: float = 25.0
    d: int = 2

    def velocity(self, t):
        th, sin, _ = _tanh_sin_cos(np.asarray(t, float).ravel(), self.tau, self.omega)
        out = np.zeros((th.size, self.d))
        out[:, 0] = self.v0 * th
        out[:, 1] = self.v0 * self.kappa * th * sin
        return out

    def acceleration(self, t):
        th, sin, cos = _tanh_sin_cos(np.asarray(t, float).ravel(), self.tau, self.omega)
        sech2 = 1.0 - th * th
        out = np.zeros((th.size, self.d))
        out[:, 0] = self.v0 * sech2 / self.tau
        out[:, 1] = self.v0 * self.kappa * (sech2 / self.tau * sin + th * self.omega * cos)
        return out

    @cached_property
    def delta_a(self):
        # transients die out by ~20τ; after that the profile is periodic with period 2π/ω
        return _sup_norm(self.acceleration, 20 * self.tau + 2 * 2 * np.pi / self.omega)


@dataclass(frozen=True)
class ConstantVelocity(LeaderMotion):
    """v_r = constant (the paper's Case 2), δ_a = 0."""

    v: tuple[float, ...] = (0.3, 0.08)

    @property
    def d(self):
        return len(self.v)

    def velocity(self, t):
        return np.broadcast_to(np.asarray(self.v, float), (np.size(t), self.d)).copy()

    def acceleration(self, t):
        return np.zeros((np.size(t), self.d))

    @property
    def delta_a(self):
        return 0.0


@dataclass(frozen=True)
class CallableMotion(LeaderMotion):
    """A user-supplied v_r(t): ``velocity_fn`` maps a time array (T,) to (T, d).

    ``acceleration_fn`` defaults to a central finite difference; ``bound`` (δ_a) defaults to the
    sup of ‖v̇_r‖ over [0, ``horizon``].
    """

    velocity_fn: Callable[[np.ndarray], np.ndarray]
    d: int
    acceleration_fn: Callable[[np.ndarray], np.ndarray] | None = None
    bound: float | None = None
    horizon: float = 100.0

    def velocity(self, t):
        t = np.asarray(t, float)
        v = np.asarray(self.velocity_fn(t), float).reshape(t.size, -1)
        if v.shape[1] != self.d:
            raise ValueError(f"leader velocity_fn returned {v.shape[1]} components, expected d={self.d}")
        if not np.all(np.isfinite(v)):
            raise ValueError("leader velocity_fn returned non-finite values")
        return v

    def acceleration(self, t):
        t = np.asarray(t, float)
        if self.acceleration_fn is not None:
            a = np.asarray(self.acceleration_fn(t), float)
            if a.size != t.size * self.d:
                raise ValueError(f"leader acceleration_fn returned {a.shape}, expected ({t.size}, {self.d})")
            if not np.all(np.isfinite(a)):
                raise ValueError("leader acceleration_fn returned non-finite values")
            return a.reshape(t.size, self.d)
        h = 1e-5
        return (self.velocity(t + h) - self.velocity(t - h)) / (2 * h)

    @cached_property
    def delta_a(self):
        if self.bound is not None:
            if not (np.isfinite(self.bound) and self.bound >= 0):
                raise ValueError(f"leader acceleration bound must be finite and >= 0, got {self.bound!r}")
            return float(self.bound)
        return _sup_norm(self.acceleration, self.horizon)


@dataclass(frozen=True)
class PiecewiseAcceleration(LeaderMotion):
    """v̇_r = accelerations[k] on [times[k], times[k+1]) (the last one holds on), from v_r(0) = v0;
    δ_a = max_k ‖accelerations[k]‖."""

    times: tuple[float, ...] = (0.0, 10.0, 20.0, 30.0)
    accelerations: tuple[tuple[float, ...], ...] = ((0.02, 0.0), (0.0, 0.02), (-0.02, 0.0), (0.0, -0.02))
    v0: tuple[float, ...] = (0.1, 0.0)

    def __post_init__(self):
        t = np.asarray(self.times, float)
        a = np.asarray(self.accelerations, float)
        if t.ndim != 1 or t[0] != 0 or np.any(np.diff(t) <= 0):
            raise ValueError(f"times must start at 0 and increase, got {self.times}")
        if a.shape != (len(t), len(self.v0)) or not np.all(np.isfinite(a)):
            raise ValueError(f"accelerations must be finite with shape ({len(t)}, {len(self.v0)}), got {a.shape}")

    @property
    def d(self):
        return len(self.v0)

    def acceleration(self, t):
        k = np.searchsorted(np.asarray(self.times), np.asarray(t, float), side="right") - 1
        return np.asarray(self.accelerations, float)[np.clip(k, 0, None)]

    def velocity(self, t):
        t = np.asarray(t, float).ravel()
        times, acc = np.asarray(self.times), np.asarray(self.accelerations, float)
        v_at = np.asarray(self.v0, float) + np.concatenate(
            [np.zeros((1, self.d)), np.cumsum(acc[:-1] * np.diff(times)[:, None], axis=0)]
        )
        k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, None)
        return v_at[k] + acc[k] * (t - times[k])[:, None]

    @cached_property
    def delta_a(self):
        return float(np.linalg.norm(np.asarray(self.accelerations, float), axis=1).max())

"""The Policy protocol every controller implements (the contract only; running a policy is
:mod:`bearing_env.rollout`).

A policy sees observations only: ``act(obs (B, n_f, size), episode_start (B,)) -> u (B, n_f, d)``,
keeping its memory (e.g. the adaptive law's η, Θ̂) inside and clearing it where
``episode_start`` is true. ``reset(spec, num_worlds, seed)`` gives it a :class:`PolicySpec`: the
observation layout, d, the control period, the leader acceleration bound δ_a (a design input,
Assumption 2) and the follower model's *structure* (its regressor), never its parameters.

Optional, for speed: ``compiled(episode_start) -> (law, args)``, a numba kernel ``law(obs, u, *args)``
that :func:`bearing_env.rollout.rollout` runs inside the env's compiled loop, and ``rollout_driver``,
that kernel's fused rollout cached on disk (:mod:`baselines.base`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .core.models import MODELS, regressor_batch
from .core.sensing import ObservationLayout


@dataclass(frozen=True)
class PolicySpec:
    """What a controller may know besides its observations."""

    layout: ObservationLayout
    d: int
    n_f: int
    control_dt: float
    u_max: float
    delta_a: float
    model_name: str
    # the observation space's bounds on p_i (low, high per axis), what normalized=True maps onto [-1, 1]:
    # read by an actor trained on normalized observations (agents.foreign); None where not given
    position_box: tuple[tuple[float, ...], tuple[float, ...]] | None = None

    @property
    def n_params(self) -> int:
        return MODELS[self.model_name].n_params

    @property
    def model_kind(self) -> int:
        return MODELS[self.model_name].kind

    @property
    def theta_bounds(self) -> tuple[tuple[float, float], ...]:
        """The prior box of Θ for this model structure (parameter projection); not the true Θ."""
        return MODELS[self.model_name].theta_bounds

    @property
    def theta_nominal(self) -> tuple[float, ...]:
        """The catalogue's nominal Θ of this model structure (a prior a designer would have); a
        scenario's true Θ may differ (heavier links, per-follower factors), and is never given."""
        return MODELS[self.model_name].nominal

    def regressor(self, p, v, x, x_dot) -> np.ndarray:
        """Y(p, ṗ, x, ẋ) for rows (N, d) → (N, d, n_params) (eq:linear_para), without Θ."""
        args = [np.ascontiguousarray(a, dtype=np.float64).reshape(-1, self.d) for a in (p, v, x, x_dot)]
        return regressor_batch(self.model_kind, self.n_params, *args)


class PolicyRefused(RuntimeError):
    """A policy broke the contract it is run under (an error, a non-finite or malformed answer,
    silence, its time budget spent: ``benchmark.harness``): the message names the entry; the job it
    was run in is set aside, not scored."""


def spec_of(env) -> PolicySpec:
    """The PolicySpec of a VectorBearingEnv or a ParallelEnv of this package."""
    vec = getattr(env, "vec", env)
    s = vec.scenario
    return PolicySpec(
        layout=vec.layout,
        d=s.d,
        n_f=s.n_f,
        control_dt=s.control_dt,
        u_max=s.u_max,
        delta_a=s.delta_a,
        model_name=s.model.name,
        position_box=vec.position_box,
    )


@runtime_checkable
class Policy(Protocol):
    """Mirrors SB3's ``predict(obs, state, episode_start)`` with the state kept inside."""

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None: ...

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray: ...


def check_observation(obs, spec: PolicySpec, num_worlds: int) -> np.ndarray:
    """obs as a C-contiguous float64 array of shape (num_worlds, n_f, layout.size), or ValueError
    naming the problem: compiled kernels index it without bounds checks."""
    a = np.asarray(obs)
    want = (num_worlds, spec.n_f, spec.layout.size)
    if a.shape != want:
        raise ValueError(f"obs: expected shape {want} (worlds, followers, layout size), got {a.shape}")
    if a.dtype.kind not in "fiu":
        raise ValueError(f"obs: expected a real numeric array, got dtype {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    if not np.isfinite(a).all():
        raise ValueError("obs: contains NaN or inf (the env never emits them)")
    return a


def check_episode_start(episode_start, num_worlds: int) -> np.ndarray:
    """episode_start as a boolean array of shape (num_worlds,), or ValueError naming the problem."""
    a = np.asarray(episode_start)
    if a.shape != (num_worlds,):
        raise ValueError(f"episode_start: expected shape ({num_worlds},) (one flag per world), got {a.shape}")
    if a.dtype != bool and not np.isin(a, (0, 1)).all():
        raise ValueError("episode_start: expected booleans")
    return a.astype(bool)

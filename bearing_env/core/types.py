"""The kernel contract: named structures the compiled step reads, built once per env and horizon.

numba compiles NamedTuples of arrays and scalars into plain structs, so kernels read
``phys.leader_disp`` instead of ``phys[5]``. ``VectorBearingEnv`` builds ``Physics``, ``Sensing``
and ``Task`` once; ``State`` and ``Outputs`` are views of its buffers (arrays are shared, not
copied). The observation layout is in :mod:`bearing_env.core.sensing` (``slot_offsets``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Physics(NamedTuple):
    """Plant and leaders (eq:dym)."""

    n_l: int  # leaders are agents 0..n_l-1
    kind: int  # follower model (core.models.MODELS[...].kind)
    theta: np.ndarray  # (n_f, n_params) true Θ of every follower
    payload: float  # unmodelled mass added to M
    friction: float  # unmodelled viscous friction
    p_l0: np.ndarray  # (n_l, d) leader positions at t = 0
    leader_disp: np.ndarray  # (max_cycles + 1, d) ∫ v_r at every control instant
    leader_vel: np.ndarray  # (max_cycles + 1, d) v_r at every control instant
    substeps: int  # physics steps per control period
    h: float  # physics step, control_dt / substeps
    integrator: int  # core.simulator.INTEGRATORS[...]


class Sensing(NamedTuple):
    """The sensing graph, padded to ``D`` neighbour slots per follower."""

    followers: np.ndarray  # (n_f,) agent index of each follower
    neighbours: np.ndarray  # (n_f, D) agent index in each slot
    degree: np.ndarray  # (n_f,) real slots per follower
    g_star: np.ndarray  # (n_f, D, d) desired bearings per slot, within [-1, 1] (observed as they are)
    bearing_noise: float  # std of the line-of-sight angle error (rad)
    rate_noise: float  # std of the bearing-rate error (1/s)
    noise_keys: np.ndarray  # (B,) uint64 per-world noise key (changes at reset)
    obs_low: np.ndarray  # (size,) the observation space's bounds, an infinite side as ±the largest
    obs_high: np.ndarray  # float: every observation is clipped into them (reached only in a step that
    # ends the episode, or by sensor noise)


class Task(NamedTuple):
    """Limits, termination and reward."""

    p_star: np.ndarray  # (n, d) target formation at t = 0
    u_max: float
    max_cycles: int
    collision_distance: float
    divergence_distance: float
    max_speed: float  # a follower faster than this ends the episode as diverged
    reward_kind: int  # core.reward.TRACKING, BEARING or LOG
    w_position: float
    w_velocity: float
    w_effort: float
    failure_penalty: float


class State(NamedTuple):
    """The batched state (views of the simulator's arrays)."""

    p: np.ndarray  # (B, n, d)
    v: np.ndarray  # (B, n, d)
    step: np.ndarray  # (B,) control steps since reset


class Outputs(NamedTuple):
    """What a step writes (views of the env's buffers)."""

    obs: np.ndarray  # (B, n_f, size)
    rew: np.ndarray  # (B, n_f)
    pos_err: np.ndarray  # (B, n_f) ‖p_i - p*_i‖ (privileged)
    vel_err: np.ndarray  # (B, n_f) ‖v_i - v_r‖ (privileged)
    bear_err: np.ndarray  # (B, n_f) Σ_j ‖g_ij - g*_ij‖ (true bearings)
    min_dist: np.ndarray  # (B,) smallest inter-agent distance
    clipped: np.ndarray  # (B, n_f) int: action clipped this step
    reason: np.ndarray  # (B,) int: core.step.RUNNING, COLLISION, DIVERGED or HORIZON
    obs_out: np.ndarray  # (B, n_f, size) a copy of obs the step writes while obs[b] is in cache (a fresh
    # array VectorBearingEnv.step hands out), or (0, 0, 0): no copy


class Work(NamedTuple):
    """Scratch of the step, per world, allocated once by the env (not per call)."""

    p_prev: np.ndarray  # (B, n, d) the state before the step (kept if the step is not finite)
    v_prev: np.ndarray  # (B, n, d)
    chunks: int  # chunks of worlds in the parallel step: numba's thread count at construction


class Trace(NamedTuple):
    """Samples a fused rollout records, plus per-follower accumulators over every step."""

    t: np.ndarray  # (T,)
    p: np.ndarray  # (T, B, n, d)
    target: np.ndarray  # (T, B, n, d)
    pos_err: np.ndarray  # (T, B, n_f)
    vel_err: np.ndarray  # (T, B, n_f)
    bear_err: np.ndarray  # (T, B, n_f)
    u: np.ndarray  # (T, B, n_f, d)
    min_dist: np.ndarray  # (T, B)
    effort: np.ndarray  # (B, n_f) ∫‖u‖² dt
    chattering: np.ndarray  # (B, n_f) Σ‖Δu‖
    steps: np.ndarray  # (B,) control steps run
    u_last: np.ndarray  # (B, n_f, d) previous control, for chattering

"""The compiled environment step (physics, sensing, errors, termination, reward) and a fused
rollout driver that calls a compiled policy kernel in the same loop.

``env_step`` is the only implementation of a step: ``VectorBearingEnv.step`` calls it once per
control period; ``fused_rollout`` calls it ``n_steps`` times without returning to Python.
Parameters travel as tuples: ``phys`` (plant and leaders), ``sens`` (graph), ``task`` (limits and
reward).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .sensing import add_noise_world, observe_world
from .simulator import advance_world

RUNNING, COLLISION, DIVERGED, HORIZON = 0, 1, 2, 3
TRACKING, BEARING = 0, 1


@njit(cache=True, error_model="numpy")
def _all_finite(x):
    """np.isfinite(x).all() for a 2-D array, without a temporary."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            if not np.isfinite(x[i, j]):
                return False
    return True


@njit(cache=True, error_model="numpy")
def diagnose_world(p, v, obs, step, n_l, p_star, disp, vel, D, pos_err, vel_err, bear_err):
    """True position/velocity errors, bearing errors Σ_j‖g_ij - g*_ij‖ of one world; returns the
    smallest inter-agent distance."""
    n, d = p.shape
    slot = 1 + 3 * d
    for f in range(n - n_l):
        i = n_l + f
        e_p = 0.0
        e_v = 0.0
        for a in range(d):
            e_p += (p[i, a] - p_star[i, a] - disp[step, a]) ** 2
            e_v += (v[i, a] - vel[step, a]) ** 2
        pos_err[f] = np.sqrt(e_p)
        vel_err[f] = np.sqrt(e_v)
        acc = 0.0
        for k in range(D):
            base = k * slot
            if obs[f, base] != 0.0:
                s = 0.0
                for a in range(d):
                    s += (obs[f, base + 1 + a] - obs[f, base + 1 + 2 * d + a]) ** 2
                acc += np.sqrt(s)
        bear_err[f] = acc
    best = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            s = 0.0
            for a in range(d):
                s += (p[i, a] - p[j, a]) ** 2
            best = min(best, s)
    return np.sqrt(best)


@njit(cache=True, error_model="numpy")
def step_world(b, active, p, v, u, step, phys, sens, task, obs, rew, pos_err, vel_err, bear_err, min_dist,
               clipped, reason, M, C, rhs, acc, k4, p_prev, v_prev):
    """One control period of world b: clip u, integrate, sense, diagnose, reward (scratch passed in)."""
    if not active[b]:
        return
    n_l, kind, theta, payload, friction, disp, vel, substeps, h, integrator = phys
    followers, neighbours, degree, g_star, bearing_noise, rate_noise, noise_keys = sens
    (p_star, u_max, max_cycles, collision_distance, divergence_distance, reward_kind,
     w_position, w_velocity, w_effort, failure_penalty) = task
    n, d = p.shape[1], p.shape[2]
    n_f = n - n_l
    D = neighbours.shape[1]
    p_prev[:] = p[b]
    v_prev[:] = v[b]
    for f in range(n_f):
        clipped[b, f] = 0
        for a in range(d):
            if abs(u[b, f, a]) > u_max:
                clipped[b, f] = 1
                u[b, f, a] = u_max if u[b, f, a] > 0 else -u_max
    advance_world(p[b], v[b], u[b], step[b], n_l, kind, theta, payload, friction, p_star[:n_l], disp, vel,
                  substeps, h, integrator, M, C, rhs, acc, k4)
    step[b] += 1
    finite = _all_finite(p[b]) and _all_finite(v[b])
    if not finite:  # keep the last finite state
        p[b] = p_prev
        v[b] = v_prev
    observe_world(p[b], v[b], followers, neighbours, degree, g_star, obs[b])
    min_dist[b] = diagnose_world(p[b], v[b], obs[b], step[b], n_l, p_star, disp, vel, D,
                                 pos_err[b], vel_err[b], bear_err[b])
    if bearing_noise > 0.0 or rate_noise > 0.0:  # after the diagnostics, which use true bearings
        add_noise_world(obs[b], degree, d, noise_keys[b], step[b], bearing_noise, rate_noise)
    r = RUNNING
    if step[b] >= max_cycles:
        r = HORIZON
    if min_dist[b] < collision_distance:
        r = COLLISION
    if not finite or np.max(pos_err[b]) > divergence_distance:
        r = DIVERGED
    reason[b] = r
    for f in range(n_f):
        effort = 0.0
        for a in range(d):
            effort += u[b, f, a] ** 2
        if reward_kind == BEARING:
            rew[b, f] = np.exp(-w_position * bear_err[b, f]) - w_effort * effort
        else:
            rew[b, f] = np.exp(-(w_position * pos_err[b, f] + w_velocity * vel_err[b, f])) - w_effort * effort
        if r == COLLISION or r == DIVERGED:
            rew[b, f] -= failure_penalty


@njit(cache=True, error_model="numpy")
def _scratch(B, n, d):
    """Per-world scratch (M, C, rhs, acc, RK4 stages, previous p and v), allocated once per call."""
    return (np.empty((B, d, d)), np.empty((B, d, d)), np.empty((B, d)), np.empty((B, d)), np.empty((B, 8, d)),
            np.empty((B, n, d)), np.empty((B, n, d)))


@njit(cache=True, error_model="numpy")
def env_step(active, p, v, u, step, phys, sens, task, obs, rew, pos_err, vel_err, bear_err, min_dist,
             clipped, reason):
    """One control period for every active world (step_world over the batch)."""
    M, C, rhs, acc, k4, pp, vp = _scratch(p.shape[0], p.shape[1], p.shape[2])
    for b in range(p.shape[0]):
        step_world(b, active, p, v, u, step, phys, sens, task, obs, rew, pos_err, vel_err, bear_err, min_dist,
                   clipped, reason, M[b], C[b], rhs[b], acc[b], k4[b], pp[b], vp[b])


# The same loop over cores, for large batches. A function of its own: numba's cache would
# otherwise serve one compiled variant for both (same source function).
@njit(cache=True, parallel=True, error_model="numpy")
def env_step_parallel(active, p, v, u, step, phys, sens, task, obs, rew, pos_err, vel_err, bear_err,
                      min_dist, clipped, reason):
    """env_step with worlds spread over threads."""
    M, C, rhs, acc, k4, pp, vp = _scratch(p.shape[0], p.shape[1], p.shape[2])
    for b in prange(p.shape[0]):
        step_world(b, active, p, v, u, step, phys, sens, task, obs, rew, pos_err, vel_err, bear_err, min_dist,
                   clipped, reason, M[b], C[b], rhs[b], acc[b], k4[b], pp[b], vp[b])


# Measured (docs/performance.md): the parallel build is 2.7x faster per step at B = 8 and 3.7x at
# B = 64 on an idle 2-core machine, but one thread launch per step is slow when the cores are busy,
# so the fused rollout (many steps in a row, often small B) switches later.
PARALLEL_MIN_WORLDS = 8
PARALLEL_MIN_WORLDS_FUSED = 64


def step_kernel(num_envs: int, min_worlds: int = PARALLEL_MIN_WORLDS):
    """env_step_parallel for batches of at least ``min_worlds``, else the serial env_step."""
    return env_step_parallel if num_envs >= min_worlds else env_step


@njit(cache=True, error_model="numpy")
def diagnose(worlds, p, v, obs, step, phys, sens, task, pos_err, vel_err, bear_err, min_dist):
    """Diagnostics of the given worlds' current state (after a reset), then their sensor noise."""
    n_l, disp, vel = phys[0], phys[5], phys[6]
    degree, bearing_noise, rate_noise, noise_keys = sens[2], sens[4], sens[5], sens[6]
    p_star = task[0]
    D = sens[1].shape[1]
    d = p.shape[2]
    for b in worlds:
        min_dist[b] = diagnose_world(p[b], v[b], obs[b], step[b], n_l, p_star, disp, vel, D,
                                     pos_err[b], vel_err[b], bear_err[b])
        if bearing_noise > 0.0 or rate_noise > 0.0:
            add_noise_world(obs[b], degree, d, noise_keys[b], step[b], bearing_noise, rate_noise)


@njit(error_model="numpy")
def fused_rollout(n_steps, record_every, law, law_args, kernel, active, p, v, u, step, phys, sens, task, obs, rew,
                  pos_err, vel_err, bear_err, min_dist, clipped, reason, dt, u_last, has_last, effort, chatter,
                  steps_done, rec, n_rec):
    """Up to n_steps of law → kernel (env_step or env_step_parallel) for every active world, without
    leaving compiled code.

    Worlds that end stop (inactive) with their data frozen. ``rec`` = (t, p, target, pos_err,
    vel_err, bear_err, u, min_dist) record arrays filled from index ``n_rec``; a sample is taken every
    ``record_every`` steps and whenever a world ends. Returns (steps run, records written)."""
    rec_t, rec_p, rec_target, rec_pos, rec_vel, rec_bear, rec_u, rec_md = rec
    n_l, disp = phys[0], phys[5]
    p_star = task[0]
    B, n, d = p.shape
    n_f = n - n_l
    k = 0
    while k < n_steps:
        law(obs, u, *law_args)
        kernel(active, p, v, u, step, phys, sens, task, obs, rew, pos_err, vel_err, bear_err, min_dist,
               clipped, reason)
        any_ended = False
        n_active = 0
        for b in range(B):
            if not active[b]:
                continue
            for f in range(n_f):
                e = 0.0
                c = 0.0
                for a in range(d):
                    e += u[b, f, a] ** 2
                    c += (u[b, f, a] - u_last[b, f, a]) ** 2
                    u_last[b, f, a] = u[b, f, a]
                effort[b, f] += e * dt
                if has_last:
                    chatter[b, f] += np.sqrt(c)
            steps_done[b] += 1
            if reason[b] != RUNNING:
                any_ended = True
        has_last = True
        k += 1
        if k % record_every == 0 or any_ended:
            t_max = 0.0
            for b in range(B):
                t_max = max(t_max, step[b] * dt)
                rec_p[n_rec, b] = p[b]
                for i in range(n):
                    for a in range(d):
                        rec_target[n_rec, b, i, a] = p_star[i, a] + disp[step[b], a]
                rec_pos[n_rec, b] = pos_err[b]
                rec_vel[n_rec, b] = vel_err[b]
                rec_bear[n_rec, b] = bear_err[b]
                rec_u[n_rec, b] = u_last[b]
                rec_md[n_rec, b] = min_dist[b]
            rec_t[n_rec] = t_max
            n_rec += 1
        for b in range(B):
            if active[b] and reason[b] != RUNNING:
                active[b] = False
            if active[b]:
                n_active += 1
        if n_active == 0:
            break
    return k, n_rec

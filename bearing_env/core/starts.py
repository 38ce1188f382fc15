"""Resetting worlds in compiled code: each episode's start drawn by a counter-based generator.

World b's episode e (e = 0 after a seeded reset, + 1 at every unseeded one) has the keys
``mix64(seed_b, e, START)`` and ``mix64(seed_b, e, NOISE)``: its follower starts and its sensor
noise depend on (seed, episode) only, never on the batch, the world's slot or the CPU (integer
hashing, then additions and multiplications of doubles: no library call). A drawn start is uniform
in a ball of ``init_radius`` around each follower's target (rejection from the cube), redrawn until
no two agents are within 2 collision distances (Scenario.draw_start).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .sensing import _uniform, mix64
from .step import RUNNING, refresh

START, NOISE = 1, 2
MAX_ATTEMPTS = 1000  # draws of one start before the reset gives up


class Start(NamedTuple):
    """How a scenario's episodes start (the kernel's copy of the Scenario's start fields)."""

    targets: np.ndarray  # (n_f, d) the followers' targets at t = 0
    offset: np.ndarray  # (n_f, d) a fixed start's offset from them (p_f0 - p*), or 0
    v0: np.ndarray  # (n_f, d) start velocities
    leaders: np.ndarray  # (n_l, d) the leaders at t = 0
    radius: float  # 0: start at targets + scale · offset
    min_distance: float  # 2 collision distances: closest two agents may start


@njit(cache=True, error_model="numpy")
def draw_start(key, start, scale, p, n_l):
    """Followers' start positions into p[n_l:] (n, d) from the episode key; False if MAX_ATTEMPTS
    draws all put two agents within min_distance. ``scale`` in [0, 1] moves the draw towards the
    targets (a curriculum over the start radius)."""
    n_f, d = start.targets.shape
    if start.radius == 0.0:
        for i in range(n_f):
            for a in range(d):
                p[n_l + i, a] = start.targets[i, a] + scale * start.offset[i, a]
        return True
    x = np.zeros(3)
    lim = start.min_distance * start.min_distance
    for attempt in range(MAX_ATTEMPTS):
        index = 0
        for i in range(n_f):
            while True:  # uniform in the unit ball: from the cube, keeping what falls inside
                r2 = 0.0
                for a in range(d):
                    x[a] = 2.0 * _uniform(key, attempt, index) - 1.0
                    index += 1
                    r2 += x[a] * x[a]
                if r2 <= 1.0:
                    break
            for a in range(d):
                p[n_l + i, a] = start.targets[i, a] + scale * (start.radius * x[a])
        closest = np.inf
        for i in range(n_l + n_f):
            for j in range(max(i + 1, n_l), n_l + n_f):
                dist2 = 0.0
                for a in range(d):
                    q = (p[i, a] if i >= n_l else start.leaders[i, a]) - p[j, a]
                    dist2 += q * q
                closest = min(closest, dist2)
        if closest > lim:
            return True
    return False


@njit(cache=True, error_model="numpy")
def reset_worlds(worlds, seeds, episodes, advance, scale, given_p, given_v, start, state, phys, sens, task, out, done):
    """Reset ``worlds`` in place: t = 0, leaders at p_l(0) with v_r(0), followers drawn (or at
    ``given_p``, (len(worlds), n_f, d), when it has rows; ``given_v`` likewise), their noise key,
    outputs, observations and diagnostics, ``done`` cleared; with ``advance`` each world's episode
    number first moves on by one (uint64, wrapping). Returns -1, or the position in ``worlds`` of a
    world whose start could not be drawn (nothing after it is reset)."""
    n_l = phys.n_l
    n_f, d = start.targets.shape
    for k in range(worlds.shape[0]):
        b = worlds[k]
        if advance:
            episodes[b] += np.uint64(1)
        state.step[b] = 0
        for i in range(n_l):
            for a in range(d):
                state.p[b, i, a] = phys.p_l0[i, a] + phys.leader_disp[0, a]
                state.v[b, i, a] = phys.leader_vel[0, a]
        if given_p.shape[0] > 0:
            for i in range(n_f):
                for a in range(d):
                    state.p[b, n_l + i, a] = given_p[k, i, a]
        elif not draw_start(mix64(seeds[b], episodes[b], START), start, scale, state.p[b], n_l):
            return k
        for i in range(n_f):
            for a in range(d):
                state.v[b, n_l + i, a] = given_v[k, i, a] if given_v.shape[0] > 0 else start.v0[i, a]
        sens.noise_keys[b] = mix64(seeds[b], episodes[b], NOISE)
        out.reason[b] = RUNNING
        for f in range(n_f):
            out.clipped[b, f] = 0
        done[b] = False
    refresh(worlds, state, phys, sens, task, out)
    return -1


__all__ = ["MAX_ATTEMPTS", "Start", "draw_start", "reset_worlds"]

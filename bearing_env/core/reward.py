"""The reward (RewardConfig), per follower, after a step: one function the step calls.

    tracking: exp(-(w_p ‖p_i - p*_i‖ + w_v ‖v_i - v_r‖))
    bearing:  exp(-w_p Σ_j ‖g_ij - g*_ij‖)
    log:      (D(‖p_i - p*_i‖) + w_v D(‖v_i - v_r‖)) / (1 + w_v), D(e) the share of the decades
              between 10 m and 1 mm that e has removed (the leaderboard scores decades of RMS error)
each minus w_effort ‖u_i‖² and, on a collision or divergence, the failure penalty.
"""

from __future__ import annotations

from numba import njit

from .elementary import exp, log10

TRACKING, BEARING, LOG = 0, 1, 2
LOG_FLOOR, LOG_DECADES = 1e-3, 4.0  # the log reward is 1 at <= 1 mm and 0 at >= 10 m


@njit(cache=True, inline="always", error_model="numpy")
def _decades_left(e):
    """1 - log10(e / LOG_FLOOR) / LOG_DECADES, clipped to [0, 1]."""
    x = 1.0 - log10(max(e, LOG_FLOOR) / LOG_FLOOR) / LOG_DECADES
    return min(max(x, 0.0), 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def reward_world(b, u, failed, task, out):
    """out.rew[b] from world b's errors (out) and applied control u[b]; ``failed``: the step ended
    the episode by a collision or divergence."""
    n_f, d = u.shape[1], u.shape[2]
    for f in range(n_f):
        effort = 0.0
        for a in range(d):
            effort += u[b, f, a] ** 2
        if task.reward_kind == BEARING:
            rew = exp(-task.w_position * out.bear_err[b, f])
        elif task.reward_kind == LOG:
            rew = (_decades_left(out.pos_err[b, f]) + task.w_velocity * _decades_left(out.vel_err[b, f])) / (
                1.0 + task.w_velocity
            )
        elif task.reward_kind == TRACKING:
            rew = exp(-(task.w_position * out.pos_err[b, f] + task.w_velocity * out.vel_err[b, f]))
        else:
            raise ValueError("reward_world: a reward kind without its branch (bearing_env.core.reward)")
        rew -= task.w_effort * effort
        if failed:
            rew -= task.failure_penalty
        out.rew[b, f] = rew

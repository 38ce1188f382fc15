"""Per-episode metrics of SPEC §7, from a Rollout (worst follower for errors, mean for effort)."""
from __future__ import annotations

import numpy as np

from bearing_env.rollout import SUCCESS_THRESHOLD

SETTLING_THRESHOLD = 0.05   # m: position error below which a follower counts as settled

METRICS = ("rms_position_error", "final_position_error", "max_position_error_last_half", "rms_velocity_error",
           "final_velocity_error", "rms_bearing_error", "settling_time", "control_effort", "chattering",
           "min_distance", "collided", "diverged", "success")


def rms(x: np.ndarray, axis: int = 0) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def settling_time(t: np.ndarray, err: np.ndarray, threshold: float = SETTLING_THRESHOLD) -> np.ndarray:
    """First time after which err (T, ...) stays below threshold; inf if it never settles."""
    above = err >= threshold
    last_above = np.where(above.any(axis=0), len(t) - 1 - np.argmax(above[::-1], axis=0), -1)
    out = np.full(err.shape[1:], np.inf)
    settled = last_above < len(t) - 1
    out[settled] = t[last_above[settled] + 1]
    return out


def episode_metrics(r) -> list[dict]:
    """One dict per world of the Rollout ``r``."""
    half = len(r.t) // 2
    pos, vel, bear = r.position_error, r.velocity_error, r.bearing_error
    settle = settling_time(r.t, pos).max(axis=1)
    rows = []
    for b in range(pos.shape[1]):
        collided, diverged = r.reason[b] == "collision", r.reason[b] == "diverged"
        final = float(pos[-1, b].max())
        rows.append({
            "rms_position_error": float(rms(pos[:, b]).max()),
            "final_position_error": final,
            "max_position_error_last_half": float(pos[half:, b].max()),
            "rms_velocity_error": float(rms(vel[:, b]).max()),
            "final_velocity_error": float(vel[-1, b].max()),
            "rms_bearing_error": float(rms(bear[:, b]).max()),
            "settling_time": float(settle[b]),
            "control_effort": float(r.effort[b].mean()),
            "chattering": float(r.chattering[b].mean()),
            "min_distance": float(r.min_distance[:, b].min()),
            "collided": bool(collided), "diverged": bool(diverged),
            "success": bool(final < SUCCESS_THRESHOLD and not collided and not diverged),
            "steps": int(r.steps[b]), "reason": str(r.reason[b]),
        })
    return rows

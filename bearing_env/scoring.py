"""Scoring, at the bottom: what counts as success and failure, the ranking metric, and the per-episode
metrics (docs/spec.md §7). Every scorer reads it: the env's ``Rollout.outcome``, the leaderboard's
evaluate and aggregate stages, ``bearing tune`` and RL checkpoint selection.

Per episode, worst follower for errors, mean over followers for effort:

- success: final position error < :data:`SUCCESS_THRESHOLD`, no collision, no divergence;
- failure: a collided or diverged episode (:data:`FAILURES`); in :func:`log_rms` it counts as
  :data:`FAILED_RMS`;
- :data:`PRIMARY`: the metric every ranking, tuning and checkpoint selection uses (RMS position error;
  tuning and selection minimise its mean log10, :func:`log_rms_error`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

if TYPE_CHECKING:
    from .rollout import Rollout

SUCCESS_THRESHOLD = 0.05  # m: the final worst-follower position error of a successful episode
SETTLING_THRESHOLD = 0.05  # m: position error below which a follower counts as settled
FAILED_RMS = 10.0  # m: the RMS error a collided or diverged episode counts as in log_rms_error
PRIMARY = "rms_position_error"
FAILURES = ("collision", "diverged")

METRICS = (
    "rms_position_error",
    "final_position_error",
    "max_position_error_last_half",
    "rms_velocity_error",
    "final_velocity_error",
    "rms_bearing_error",
    "settling_time",
    "control_effort",
    "chattering",
    "min_distance",
    "collided",
    "diverged",
    "success",
)


class EpisodeMetrics(TypedDict):
    """One episode's :data:`METRICS` (worst follower for errors, m and m/s; mean over followers for effort and
    chattering), with its length in steps and how it ended (``reason``)."""

    rms_position_error: float
    final_position_error: float
    max_position_error_last_half: float
    rms_velocity_error: float
    final_velocity_error: float
    rms_bearing_error: float
    settling_time: float
    control_effort: float
    chattering: float
    min_distance: float
    collided: bool
    diverged: bool
    success: bool
    steps: int
    reason: str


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


def failed(r: Rollout) -> np.ndarray:
    """(B,) whether each episode collided or diverged."""
    return np.isin(r.reason, FAILURES)


def succeeded(r: Rollout) -> np.ndarray:
    """(B,) final worst-follower position error below SUCCESS_THRESHOLD and no failure."""
    return (r.position_error[-1].max(axis=1) < SUCCESS_THRESHOLD) & ~failed(r)


def log_rms(err, failure) -> np.ndarray:
    """log10 of an RMS position error clipped to [1e-4, FAILED_RMS] m, a failure counting as FAILED_RMS."""
    return np.log10(np.where(failure, FAILED_RMS, np.clip(err, 1e-4, FAILED_RMS)))


def log_rms_error(r: Rollout) -> np.ndarray:
    """Per episode :func:`log_rms` of the worst follower's RMS position error: the objective of tuning,
    of RL checkpoint selection and of the leaderboard's paired comparisons."""
    return log_rms(rms(r.position_error).max(axis=1), failed(r))


def episode_metrics(r: Rollout) -> list[EpisodeMetrics]:
    """One :class:`EpisodeMetrics` per world of the Rollout ``r``."""
    half = len(r.t) // 2
    pos, vel, bear = r.position_error, r.velocity_error, r.bearing_error
    settle = settling_time(r.t, pos).max(axis=1)
    rows: list[EpisodeMetrics] = []
    for b in range(pos.shape[1]):
        collided, diverged = r.reason[b] == "collision", r.reason[b] == "diverged"
        final = float(pos[-1, b].max())
        rows.append(
            {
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
                "collided": bool(collided),
                "diverged": bool(diverged),
                "success": bool(final < SUCCESS_THRESHOLD and not collided and not diverged),
                "steps": int(r.steps[b]),
                "reason": str(r.reason[b]),
            }
        )
    return rows


def row_failed(row: dict) -> bool:
    """Whether an episode row (:func:`episode_metrics`) collided or diverged."""
    return bool(row["collided"] or row["diverged"])


__all__ = [
    "FAILED_RMS",
    "FAILURES",
    "METRICS",
    "EpisodeMetrics",
    "PRIMARY",
    "SETTLING_THRESHOLD",
    "SUCCESS_THRESHOLD",
    "episode_metrics",
    "failed",
    "log_rms",
    "log_rms_error",
    "rms",
    "row_failed",
    "settling_time",
    "succeeded",
]

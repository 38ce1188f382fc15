"""The two-level stratified bootstrap every statistic of the benchmark resamples with: episodes within
their scenario (strata), then training runs, vectorised; seeded by the names a statistic serves."""

from __future__ import annotations

import zlib
from typing import NamedTuple

import numpy as np

CONFIDENCE = 0.95
N_RESAMPLES = 2000


class Estimate(NamedTuple):
    """A statistic with its 95 % interval: what every CI of the benchmark hands on (a tuple, so it
    writes to JSON as ``[value, low, high]``)."""

    value: float
    low: float
    high: float


def rng_for(*key: str) -> np.random.Generator:
    """A generator seeded by the names it serves (the same numbers whatever the order of the work)."""
    return np.random.default_rng(zlib.crc32("|".join(key).encode()))


def episode_draws(rng, arrays, n=N_RESAMPLES) -> list[np.ndarray]:
    """Per scenario's (episodes, runs) array, (n, episodes) indices: episodes resampled within their
    scenario (stratified)."""
    return [rng.integers(0, len(a), (n, len(a))) for a in arrays]


def run_draws(rng, runs: int, n=N_RESAMPLES) -> np.ndarray:
    """(n, runs) indices: training runs resampled (the second level), the same runs on every scenario."""
    return rng.integers(0, runs, (n, runs)) if runs > 1 else np.zeros((n, 1), dtype=int)


def per_episode(arrays, episodes, runs) -> np.ndarray:
    """(n, all episodes) run-means of the resampled runs on the resampled episodes."""
    return np.concatenate([a[e[:, :, None], runs[:, None, :]].mean(axis=2) for a, e in zip(arrays, episodes)], axis=1)


def two_level_ci(arrays: list[np.ndarray], statistic, episodes, runs) -> Estimate:
    """(estimate, low, high): ``statistic`` of the per-episode run-means (each episode once), with a
    95 % percentile interval over the given resamples of episodes (within scenario) and runs."""
    est = float(statistic(np.concatenate([a.mean(axis=1) for a in arrays]), axis=0))
    values = np.concatenate([a.ravel() for a in arrays])
    if np.all(values == values[0]):
        return Estimate(est, est, est)
    return Estimate(est, *interval(statistic(per_episode(arrays, episodes, runs), axis=1)))


def interval(boot: np.ndarray) -> tuple[float, float]:
    """The 95 % percentile interval of bootstrap replicates."""
    lo, hi = np.percentile(boot, [100 * (1 - CONFIDENCE) / 2, 100 * (1 + CONFIDENCE) / 2])
    return float(lo), float(hi)


__all__ = [
    "CONFIDENCE",
    "Estimate",
    "N_RESAMPLES",
    "episode_draws",
    "interval",
    "per_episode",
    "rng_for",
    "run_draws",
    "two_level_ci",
]

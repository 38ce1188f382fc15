"""Aggregates with uncertainty: mean and IQM with 95 % bootstrap CIs, success with a Wilson
interval, and a normalised score (0 = zero policy, 1 = best analytic entry) comparable across
tracks."""
from __future__ import annotations

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
N_RESAMPLES = 2000


def iqm(x: np.ndarray, axis=-1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (scipy's 25 % trimmed mean)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def bootstrap_ci(x, statistic=np.mean, seed: int = 0) -> tuple[float, float, float]:
    """(estimate, low, high) with a 95 % percentile bootstrap interval; deterministic by ``seed``."""
    x = np.asarray(x, dtype=float)
    est = float(statistic(x))
    if len(x) < 2 or np.all(x == x[0]):
        return est, est, est
    if not np.all(np.isfinite(x)):
        return est, float("nan"), float("nan")
    res = stats.bootstrap((x,), lambda s, axis: statistic(s, axis=axis), confidence_level=CONFIDENCE,
                          n_resamples=N_RESAMPLES, method="percentile", random_state=np.random.default_rng(seed))
    return est, float(res.confidence_interval.low), float(res.confidence_interval.high)


def success_ci(successes: int, n: int) -> tuple[float, float, float]:
    """(rate, low, high) with a 95 % Wilson interval."""
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return successes / n, float(ci.low), float(ci.high)


MIN_SPAN_DECADES = 1.0  # where the best analytic entry barely beats zero, normalise by one decade


def normalised_score(err: np.ndarray, zero_ref: float, best_ref: float, failed: np.ndarray) -> np.ndarray:
    """(log e_zero - log e) / max(log e_zero - log e_best, 1) per episode (decades of error removed,
    relative to the best analytic entry); failures score at most 0."""
    lo, hi = np.log10(max(zero_ref, 1e-12)), np.log10(max(best_ref, 1e-12))
    span = max(lo - hi, MIN_SPAN_DECADES)
    score = (lo - np.log10(np.maximum(err, 1e-12))) / span
    return np.where(failed, np.minimum(score, 0.0), score)

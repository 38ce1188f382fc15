"""Stage 4 of the pipeline, aggregate: per scenario and per track, a normalised score (0 = zero
policy, 1 = best analytic entry) with IQM and mean and their 95 % bootstrap CIs, errors, and
success with a Wilson interval. Entries that failed the decentralisation audit are set aside."""
from __future__ import annotations

import numpy as np
from scipy import stats

from bearing_env.registry import TRACKS

from .evaluate import PRIMARY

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


def aggregate(results: list[dict]) -> dict:
    """Per scenario and per track: normalised score (IQM, mean, CIs), errors, success rates."""
    centralised = centralised_entries(results)
    results = [res for res in results if res["entry"] not in centralised]
    rows = [r for res in results for r in res["rows"]]
    entries = list(dict.fromkeys(res["entry"] for res in results))
    kind = {res["entry"]: res["kind"] for res in results}
    scenarios = list(dict.fromkeys(res["scenario"] for res in results))
    track_of = {res["scenario"]: res["track"] for res in results}
    applicable = {(res["entry"], res["scenario"]): res["applicable"] for res in results}
    by = {}
    for r in rows:
        by.setdefault((r["entry"], r["scenario"]), []).append(r)

    def mean_err(e, s):
        return float(np.mean([r[PRIMARY] for r in by[(e, s)]]))

    refs = {}
    for s in scenarios:
        analytic = [e for e in entries if kind[e] == "analytic" and e != "zero" and (e, s) in by]
        zero = mean_err("zero", s) if ("zero", s) in by else max(mean_err(e, s) for e in entries if (e, s) in by)
        best = min(mean_err(e, s) for e in analytic) if analytic else zero
        refs[s] = {"zero": zero, "best_analytic": best}
    for (_, s), rs in by.items():
        err = np.array([r[PRIMARY] for r in rs])
        failed = np.array([r["collided"] or r["diverged"] for r in rs])
        for r, sc in zip(rs, normalised_score(err, refs[s]["zero"], refs[s]["best_analytic"], failed)):
            r["score"] = float(sc)
    per_scenario, per_track = {}, {}
    for e in entries:
        for s in scenarios:
            if not applicable.get((e, s), False):
                continue
            rs = by[(e, s)]
            per_scenario[f"{e}|{s}"] = _summary(rs) | {"entry": e, "scenario": s, "track": track_of[s]}
        for t in TRACKS:
            ss = [s for s in scenarios if track_of[s] == t]
            if not ss:
                continue
            complete = all(applicable.get((e, s), False) for s in ss)
            rs = [r for s in ss for r in by.get((e, s), [])]
            per_track[f"{e}|{t}"] = ({"entry": e, "track": t, "complete": complete, "scenarios": len(ss)}
                                     | (_summary(rs) if rs else {}))
    return {"references": refs, "per_scenario": per_scenario, "per_track": per_track, "entries": entries,
            "episodes": rows, "centralised": centralised}


def centralised_entries(results: list[dict]) -> dict[str, dict]:
    """Entries that failed the decentralisation audit (bearing_env.audit) on some scenario: not
    ranked, listed with the first violation."""
    out = {}
    for res in results:
        a = res.get("audit")
        if a is not None and not a["decentralised"] and res["entry"] not in out:
            out[res["entry"]] = {"scenario": res["scenario"], **a}
    return out


def _summary(rs: list[dict]) -> dict:
    score = np.array([r["score"] for r in rs])
    err = np.array([r[PRIMARY] for r in rs])
    succ = sum(r["success"] for r in rs)
    fail = sum(r["collided"] or r["diverged"] for r in rs)
    return {"episodes": len(rs), "score_iqm": bootstrap_ci(score, iqm),
            "score_mean": bootstrap_ci(score), "rms_position_error_iqm": bootstrap_ci(err, iqm),
            "rms_position_error_mean": bootstrap_ci(err),
            "final_position_error_median": float(np.median([r["final_position_error"] for r in rs])),
            "success_rate": success_ci(succ, len(rs)), "failure_rate": fail / len(rs),
            "control_effort_median": float(np.median([r["control_effort"] for r in rs]))}


def ranked(agg: dict, track: str) -> list[dict]:
    rows = [v for v in agg["per_track"].values() if v["track"] == track and v.get("episodes")]
    return sorted(rows, key=lambda v: (not v["complete"], -v["score_iqm"][0]))


__all__ = ["aggregate", "bootstrap_ci", "centralised_entries", "iqm", "normalised_score", "ranked", "success_ci"]

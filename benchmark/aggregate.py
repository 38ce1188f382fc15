"""Stage 4 of the pipeline, aggregate: per scenario and per track, the ranking metric (the geometric
mean of the RMS position error, failures at FAILED_RMS: the mean of the objective that tuning and RL
checkpoint selection minimise), a normalised score (0 = zero policy, 1 = best analytic entry) with
IQM and mean, all with 95 % CIs, errors, and success with a Wilson interval; per track, each entry
against the next in the ranking, paired. The ranking and the paired comparison are one statistic:
the paired log-ratio of two neighbours is the difference of their ranking metrics, so a pair whose CI
excludes 1 is ordered by the data, not by a choice of metric. Entries that failed the decentralisation
audit are set aside.

The design decides the statistics: every entry runs on the same episodes (same starts, same noise),
so comparisons are paired; a learned entry has several training runs, so its CIs resample episodes
(within each scenario: stratified) and, as a second level, runs; a scenario whose seeds are one
fixed episode counts once. scipy's ``bootstrap`` resamples one level without strata, and rliable's
stratified bootstrap (through ``arch``) has no level for training runs, so the resampling is written
here, vectorised: :func:`two_level_ci`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from bearing_env.registry import TRACKS

from .evaluate import PRIMARY, JobResult, log_rms, row_failed
from .resample import CONFIDENCE, Estimate, episode_draws, interval, per_episode, rng_for, run_draws, two_level_ci
from .views import verdicts


def iqm(x: np.ndarray, axis=-1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (scipy's 25 % trimmed mean)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def bootstrap_ci(x, statistic=np.mean, seed: int = 0) -> Estimate:
    """(estimate, low, high) with a 95 % percentile bootstrap interval over one sample (:func:`two_level_ci`
    with one scenario and one run); deterministic by ``seed``."""
    x = np.asarray(x, dtype=float)
    if len(x) >= 2 and not np.all(x == x[0]) and not np.all(np.isfinite(x)):
        return Estimate(float(statistic(x)), float("nan"), float("nan"))
    arrays, rng = [x[:, None]], np.random.default_rng(seed)
    return two_level_ci(arrays, statistic, episode_draws(rng, arrays), run_draws(rng, 1))


def success_ci(successes: int, n: int) -> Estimate:
    """(rate, low, high) with a 95 % Wilson interval."""
    if n == 0:
        return Estimate(float("nan"), float("nan"), float("nan"))
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return Estimate(successes / n, float(ci.low), float(ci.high))


MIN_SPAN_DECADES = 1.0  # where the best analytic entry barely beats zero, normalise by one decade


def normalised_score(err: np.ndarray, zero_ref: float, best_ref: float, failed: np.ndarray) -> np.ndarray:
    """(log e_zero - log e) / max(log e_zero - log e_best, 1) per episode (decades of error removed,
    relative to the best analytic entry); failures score at most 0."""
    lo, hi = np.log10(max(zero_ref, 1e-12)), np.log10(max(best_ref, 1e-12))
    span = max(lo - hi, MIN_SPAN_DECADES)
    score = (lo - np.log10(np.maximum(err, 1e-12))) / span
    return np.where(failed, np.minimum(score, 0.0), score)


def aggregate(results: list[JobResult], single_episode=()) -> dict:
    """Per scenario and per track: normalised score (IQM, mean, CIs), errors, success rates; per track,
    the paired comparison of each entry with the next in the ranking. ``single_episode``: scenarios whose
    seeds are one episode repeated (fixed starts, no noise): each counts as one episode. ``per_scenario``
    and ``per_track`` are keyed by (entry, scenario) and (entry, track) (:func:`keyed` writes them
    as ``"entry|scenario"`` for JSON)."""
    centralised = centralised_entries(results)
    checks = [res for res in results if res.get("refined") and res["entry"] not in centralised]
    results = [res for res in results if res["entry"] not in centralised and not res.get("refined")]
    rows = [dict(r) for res in results for r in res["rows"]]  # copies: the score is added here, not to the input
    entries = list(dict.fromkeys(res["entry"] for res in results))
    kind = {res["entry"]: res["kind"] for res in results}
    scenarios = list(dict.fromkeys(res["scenario"] for res in results))
    track_of = {res["scenario"]: res["track"] for res in results}
    applicable: dict[tuple[str, str], bool] = {}  # a distribution applies if every formation of it does
    for res in results:
        key = (res["entry"], res["scenario"])
        applicable[key] = applicable.get(key, True) and res["applicable"]
    by = {}
    for r in rows:
        by.setdefault((r["entry"], r["scenario"]), []).append(r)

    def mean_err(e, s):  # math.fsum: exact, so the scores do not depend on a CPU's SIMD summation order
        return math.fsum(r[PRIMARY] for r in by[(e, s)]) / len(by[(e, s)])

    refs = {}
    for s in scenarios:
        analytic = [e for e in entries if kind[e] == "analytic" and e != "zero" and (e, s) in by]
        zero = mean_err("zero", s) if ("zero", s) in by else max(mean_err(e, s) for e in entries if (e, s) in by)
        best = min(mean_err(e, s) for e in analytic) if analytic else zero
        refs[s] = {"zero": zero, "best_analytic": best}
    for (_, s), rs in by.items():
        err = np.array([r[PRIMARY] for r in rs])
        failed = np.array([row_failed(r) for r in rs])
        for r, sc in zip(rs, normalised_score(err, refs[s]["zero"], refs[s]["best_analytic"], failed)):
            r["score"] = float(sc)
    cells = {key: Cell.of(rs, key[1] in single_episode) for key, rs in by.items()}
    per_scenario, per_track = {}, {}
    for e in entries:
        for s in scenarios:
            if not applicable.get((e, s), False):
                continue
            per_scenario[(e, s)] = _summary([cells[(e, s)]], f"{e}|{s}") | {
                "entry": e,
                "scenario": s,
                "track": track_of[s],
            }
        for t in TRACKS:
            ss = [s for s in scenarios if track_of[s] == t]
            if not ss:
                continue
            complete = all(applicable.get((e, s), False) for s in ss)
            mine = [cells[(e, s)] for s in ss if (e, s) in cells]
            per_track[(e, t)] = {"entry": e, "track": t, "complete": complete, "scenarios": len(ss)} | (
                _summary(mine, f"{e}|{t}") if mine else {}
            )
    agg = {
        "references": refs,
        "per_scenario": per_scenario,
        "per_track": per_track,
        "entries": entries,
        "episodes": rows,
        "centralised": centralised,
        "single_episode": sorted(single_episode),
        "isolation": {
            e: sorted(
                {
                    res["audit"]["isolation"]
                    for res in results
                    if res["entry"] == e and "isolation" in res.get("audit", {})
                }
            )
            for e in entries
            if kind[e] == "external"
        },
    }
    agg["pairs"] = {t: _neighbours(agg, t, cells, track_of) for t in TRACKS}
    agg["versus_best_analytic"] = {t: _versus_best_analytic(agg, t, cells, track_of, kind) for t in TRACKS}
    agg["residuals"] = _residuals(results, agg, cells, track_of)
    agg["verdicts"] = verdicts(
        {t: [v["entry"] for v in ranked(agg, t) if v["complete"]] for t in TRACKS},
        cells,
        track_of,
        kind,
        agg["residuals"],
    )
    agg["shift_drop"] = _shift_drop(entries, cells, track_of, per_track)
    agg["step_check"] = step_check(results, checks)
    return agg


STEP_TOLERANCE = 0.10  # the step-halving check: median relative change of the RMS error at half the step


def step_check(results: list[dict], refined: list[dict]) -> dict:
    """Per entry with refined runs (its jobs again at half the control period): the episodes compared,
    how many keep their outcome (failure or not, success or not), the median and largest relative change
    of the RMS position error, and whether it passes (every outcome kept, median change within
    STEP_TOLERANCE)."""

    def key(r):
        return r["scenario"], r["seed"], r.get("train_seed") or 0

    fine = {(r["entry"], *key(r)): r for res in refined for r in res["rows"]}
    out = {}
    for e in dict.fromkeys(res["entry"] for res in refined):
        pairs = [
            (r, fine[(e, *key(r))]) for res in results if res["entry"] == e for r in res["rows"] if (e, *key(r)) in fine
        ]
        if not pairs:
            continue
        same = [row_failed(a) == row_failed(b) and a["success"] == b["success"] for a, b in pairs]
        change = np.array([abs(a[PRIMARY] - b[PRIMARY]) / max(b[PRIMARY], 1e-12) for a, b in pairs])
        out[e] = {
            "episodes": len(pairs),
            "outcome_kept": int(sum(same)),
            "median_change": float(np.median(change)),
            "max_change": float(change.max()),
            "passes": bool(all(same) and np.median(change) <= STEP_TOLERANCE),
        }
    return out


SHIFT_FROM = "generalisation"  # the track whose distributions the shift track widens


def _shift_drop(entries, cells, track_of, per_track) -> dict:
    """Per entry complete on both tracks: how much worse its RMS error is on ``shift`` than on
    ``generalisation`` (the ratio of geometric means, failures at FAILED_RMS; the formations differ, so
    the two are resampled independently, 95 % CI), its score IQM and success rate on each. The scores are
    normalised per distribution by its own best analytic entry, so they compare places, the ratio accuracy."""
    out = {}
    for e in entries:
        a, b = per_track.get((e, SHIFT_FROM)), per_track.get((e, "shift"))
        if not (a and b and a["complete"] and b["complete"]):
            continue
        boots, ests = [], []
        for t in (SHIFT_FROM, "shift"):
            arrays = [cells[(e, s)].objective for s, tt in track_of.items() if tt == t and (e, s) in cells]
            rng = rng_for("shift_drop", t, e)
            boots.append(
                per_episode(arrays, episode_draws(rng, arrays), run_draws(rng, arrays[0].shape[1])).mean(axis=1)
            )
            ests.append(float(np.concatenate([x.mean(axis=1) for x in arrays]).mean()))
        lo, hi = interval(boots[1] - boots[0])
        out[e] = {
            "score": (a["score_iqm"][0], b["score_iqm"][0]),
            "rms_ratio": Estimate(10 ** (ests[1] - ests[0]), 10**lo, 10**hi),
            "success": (a["success_rate"][0], b["success_rate"][0]),
        }
    return out


@dataclass(frozen=True)
class Cell:
    """One entry on one scenario as arrays (episodes, runs): an episode is a seed, a run a training seed
    (one run for a scripted entry). A scenario whose seeds are one episode keeps its first seed only."""

    score: np.ndarray
    rms: np.ndarray
    objective: np.ndarray  # log10 RMS error, failures at FAILED_RMS (evaluate.log_rms)
    rows: tuple

    @classmethod
    def of(cls, rows: list[dict], single: bool) -> Cell:
        seeds = sorted({r["seed"] for r in rows})[: 1 if single else None]
        runs = sorted({r.get("train_seed") or 0 for r in rows})
        at = {(r["seed"], r.get("train_seed") or 0): r for r in rows}
        if any((s, k) not in at for s in seeds for k in runs):
            raise ValueError(f"{rows[0]['entry']} on {rows[0]['scenario']}: not every run has every episode")
        grid = [[at[(s, k)] for k in runs] for s in seeds]

        def field(f):
            return np.array([[f(r) for r in line] for line in grid], dtype=float)

        return cls(
            field(lambda r: r["score"]),
            field(lambda r: r[PRIMARY]),
            field(lambda r: log_rms(r[PRIMARY], row_failed(r))),
            tuple(r for line in grid for r in line),
        )


def paired(track: str, a: str, b: str, cells: dict, track_of: dict) -> dict:
    """Entry a against entry b on the track's scenarios both completed: the paired ratio of RMS errors
    (10^mean log-ratio, failures at FAILED_RMS) with its 95 % two-level CI (the same episodes resampled
    for both, then each one's training runs), the probability that a does better on an episode, and
    whether the CI includes 1."""
    ss = [s for s, t in track_of.items() if t == track and (a, s) in cells and (b, s) in cells]
    ca, cb = [cells[(a, s)] for s in ss], [cells[(b, s)] for s in ss]
    rng = rng_for(track, a, b)
    episodes = episode_draws(rng, [c.objective for c in ca])  # shared: the comparison is paired
    diff = per_episode([c.objective for c in ca], episodes, run_draws(rng, ca[0].objective.shape[1])) - per_episode(
        [c.objective for c in cb], episodes, run_draws(rng, cb[0].objective.shape[1])
    )
    d = np.concatenate([x.objective.mean(axis=1) - y.objective.mean(axis=1) for x, y in zip(ca, cb)])
    lo, hi = interval(diff.mean(axis=1))
    wins = np.concatenate(
        [
            (x.objective[:, :, None] < y.objective[:, None, :]).mean(axis=(1, 2))
            + 0.5 * (x.objective[:, :, None] == y.objective[:, None, :]).mean(axis=(1, 2))
            for x, y in zip(ca, cb)
        ]
    )
    return {
        "entry": a,
        "next": b,
        "ratio": Estimate(10 ** float(d.mean()), 10 ** float(lo), 10 ** float(hi)),
        "p_better": float(wins.mean()),
        "tied": bool(lo <= 0.0 <= hi),
        "episodes": len(d),
    }


def _neighbours(agg: dict, track: str, cells: dict, track_of: dict) -> list[dict]:
    """:func:`paired` for each entry of the track's ranking and the next one."""
    order = [v["entry"] for v in ranked(agg, track) if v["complete"]]
    return [paired(track, a, b, cells, track_of) for a, b in zip(order, order[1:])]


def _versus_best_analytic(agg: dict, track: str, cells: dict, track_of: dict, kind: dict) -> list[dict]:
    """:func:`paired` for every complete RL entry of the track against its best complete analytic
    entry (``zero`` aside; ``next`` names it)."""
    order = [v["entry"] for v in ranked(agg, track) if v["complete"]]
    analytic = [e for e in order if kind[e] == "analytic" and e != "zero"]
    if not analytic:
        return []
    return [paired(track, e, analytic[0], cells, track_of) for e in order if kind[e] == "rl"]


def _residuals(results: list[dict], agg: dict, cells: dict, track_of: dict) -> dict[str, dict]:
    """Per residual entry: its base, the training runs selected at their initialisation (exactly the
    base's law), whether it acts on the base's gains as trained where they are not the board's
    (``base_as_trained``) and, per track where both are complete, :func:`paired` against its base."""
    out: dict[str, dict] = {}
    for res in results:
        if res.get("residual_of"):
            r = out.setdefault(
                res["entry"],
                {"base": res["residual_of"], "base_law_runs": set(), "versus_base": {}, "base_as_trained": False},
            )
            r["base_law_runs"] |= set(res.get("base_law_runs", ()))
            r["base_as_trained"] |= bool(res.get("base_as_trained"))
    for e, r in out.items():
        r["base_law_runs"] = sorted(r["base_law_runs"])
        for t in TRACKS:
            mine, theirs = agg["per_track"].get((e, t)), agg["per_track"].get((r["base"], t))
            if mine and theirs and mine["complete"] and theirs["complete"] and mine.get("episodes"):
                r["versus_base"][t] = paired(t, e, r["base"], cells, track_of)
    return out


def results_of(rows: list[dict], residuals: dict[str, dict] | None = None) -> list[dict]:
    """Episode rows (a page's ``episodes.json``) as the job results :func:`aggregate` reads: one per
    (entry, scenario), applicable, audited clean (a page's rows are of ranked entries only);
    ``residuals``: a page's ``residuals`` (entry -> its base, the runs that are its base's law, ...)."""
    by: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        by.setdefault((r["entry"], r["scenario"]), []).append(dict(r))
    residuals = residuals or {}

    def residual(e):
        r = residuals.get(e)
        return (
            {}
            if r is None
            else {
                "residual_of": r["base"],
                "base_law_runs": list(r.get("base_law_runs", ())),
                "base_as_trained": bool(r.get("base_as_trained")),
            }
        )

    return [
        {
            "entry": e,
            "kind": rs[0]["kind"],
            "scenario": s,
            "track": rs[0]["track"],
            "applicable": True,
            "rows": rs,
            **residual(e),
        }
        for (e, s), rs in by.items()
    ]


def centralised_entries(results: list[dict]) -> dict[str, dict]:
    """Entries that failed the decentralisation audit (bearing_env.audit) on some scenario: not
    ranked, listed with the first violation."""
    out = {}
    for res in results:
        a = res.get("audit")
        if a is not None and not a["decentralised"] and res["entry"] not in out:
            out[res["entry"]] = {"scenario": res["scenario"], **a}
    return out


def _summary(cells: list[Cell], key: str) -> dict:
    """Scores and errors of one entry over some scenarios: IQM and mean with two-level stratified CIs
    (episodes within scenario, then training runs), each episode counted once; success (Wilson),
    failures, medians over every (episode, run)."""
    rng = rng_for(key)
    episodes, runs = episode_draws(rng, [c.score for c in cells]), run_draws(rng, cells[0].score.shape[1])
    rs = [r for c in cells for r in c.rows]
    succ = sum(r["success"] for r in rs)
    fail = sum(row_failed(r) for r in rs)
    scores, errs = [c.score for c in cells], [c.rms for c in cells]
    return {
        "episodes": sum(c.score.shape[0] for c in cells),
        "runs": cells[0].score.shape[1],
        "objective_mean": two_level_ci([c.objective for c in cells], np.mean, episodes, runs),
        "score_iqm": two_level_ci(scores, iqm, episodes, runs),
        "score_mean": two_level_ci(scores, np.mean, episodes, runs),
        "rms_position_error_iqm": two_level_ci(errs, iqm, episodes, runs),
        "rms_position_error_mean": two_level_ci(errs, np.mean, episodes, runs),
        "final_position_error_median": float(np.median([r["final_position_error"] for r in rs])),
        "success_rate": success_ci(succ, len(rs)),
        "failure_rate": fail / len(rs),
        "control_effort_median": float(np.median([r["control_effort"] for r in rs])),
    }


def private_draw(public: dict, private: dict, submitted) -> dict:
    """Per track, the private draw's ranking (:func:`ranked` on ``private``, the aggregate of every entry
    on episodes drawn from a secret seed) and, per ``submitted`` entry ranked there, its public/private
    gap: the ratio of its geometric-mean RMS errors, private over public (failures at FAILED_RMS), with a
    95 % CI (the two draws' episodes resampled independently, within scenario; training runs, the same
    checkpoints on both, resampled together). A gap above 1 is error the public episodes did not show."""
    out = {}
    for t in TRACKS:
        order = ranked(private, t)
        if not order:
            continue
        gaps = {}
        for v in order:
            e = v["entry"]
            if e not in submitted or (e, t) not in public["per_track"]:
                continue
            boots, ests, runs = [], [], None
            for agg in (public, private):
                arrays = _objectives(agg, e, t)
                runs = run_draws(rng_for("private", e, t, "runs"), arrays[0].shape[1]) if runs is None else runs
                boots.append(
                    per_episode(arrays, episode_draws(rng_for("private", e, t, str(len(boots))), arrays), runs).mean(
                        axis=1
                    )
                )
                ests.append(float(np.concatenate([x.mean(axis=1) for x in arrays]).mean()))
            lo, hi = interval(boots[1] - boots[0])
            gaps[e] = Estimate(10 ** (ests[1] - ests[0]), 10**lo, 10**hi)
        out[t] = {
            "ranking": [
                {
                    "rank": k + 1,
                    "entry": v["entry"],
                    "submitted": v["entry"] in submitted,
                    "objective_mean": v["objective_mean"],
                    "episodes": v["episodes"],
                    "complete": v["complete"],
                    "gap": gaps.get(v["entry"]),
                }
                for k, v in enumerate(order)
            ]
        }
    return out


def _objectives(agg: dict, entry: str, track: str) -> list[np.ndarray]:
    """The (episodes, runs) objective arrays of ``entry`` on ``track``'s scenarios, from an aggregate's rows."""
    single = set(agg["single_episode"])
    by: dict[str, list] = {}
    for r in agg["episodes"]:
        if r["entry"] == entry and r["track"] == track:
            by.setdefault(r["scenario"], []).append(r)
    return [Cell.of(rs, s in single).objective for s, rs in sorted(by.items())]


def keyed(cells: dict) -> dict:
    """(entry, scenario or track) keys as the ``"entry|scenario"`` strings of leaderboard.json."""
    return {"|".join(k): v for k, v in cells.items()}


def ranked(agg: dict, track: str) -> list[dict]:
    """The track's entries, best first: complete ones by their mean objective (log10 of the geometric-mean
    RMS error, failures at FAILED_RMS), then the partial ones."""
    rows = [v for v in agg["per_track"].values() if v["track"] == track and v.get("episodes")]
    return sorted(rows, key=lambda v: (not v["complete"], v["objective_mean"][0]))


__all__ = [
    "STEP_TOLERANCE",
    "Cell",
    "aggregate",
    "bootstrap_ci",
    "centralised_entries",
    "iqm",
    "normalised_score",
    "Estimate",
    "keyed",
    "paired",
    "private_draw",
    "ranked",
    "results_of",
    "step_check",
    "success_ci",
    "two_level_ci",
]

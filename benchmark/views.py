"""The verdict under every view: a track's best learned entry against its best analytic one, paired,
by the ranking metric and by each co-primary view of the same episodes (:data:`VIEWS`), and whether
the order holds under all of them or which view reverses it.

A verdict is stated twice per track: the best entry learned from scratch and the best residual (an
RL correction on an analytic base), each against the best analytic entry. Its side is the ranking
metric's (the paired ratio of geometric-mean RMS errors, failures at FAILED_RMS); a view *reverses* it
when its own estimate points the other way. Views:

- **metric**: the ranking metric (the page's order);
- **P(better)**: the probability of doing better on an episode by that metric (ties half);
- **failure rate**, **success rate**: paired differences of the rates (points);
- **conditional error**: the paired ratio of geometric-mean RMS errors over the episodes neither failed;
- **steady state**: the paired ratio of the worst follower's largest error over the last half of the
  episode (geometric means, clipped below at 1e-8 m, failures at FAILED_RMS): what precision an entry
  reaches once the transient is over, which the whole-episode RMS hides;
- **failures at 1 m**, **failures at 100 m**: the ranking metric with another failure value (and clip).

Every view resamples the same episodes (within scenario) and training runs: one two-level bootstrap.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .evaluate import FAILED_RMS, PRIMARY, row_failed
from .resample import episode_draws, interval, rng_for, run_draws

STEADY = "max_position_error_last_half"
STEADY_FLOOR = 1e-8  # m


def _log_clipped(x: float, failed: bool, low: float, failure: float) -> float:
    return float(np.log10(failure if failed else min(max(x, low), failure)))


@dataclass(frozen=True)
class View:
    name: str
    value: Callable[[dict], float]  # per episode row; NaN: the episode does not count in this view
    kind: str  # "ratio" (of geometric means: value is a log10), "difference" or "probability"
    higher_is_better: bool = False


VIEWS: tuple[View, ...] = (
    View("metric", lambda r: _log_clipped(r[PRIMARY], row_failed(r), 1e-4, FAILED_RMS), "ratio"),
    View("P(better)", lambda r: _log_clipped(r[PRIMARY], row_failed(r), 1e-4, FAILED_RMS), "probability"),
    View("failure rate", lambda r: float(row_failed(r)), "difference"),
    View("success rate", lambda r: float(r["success"]), "difference", higher_is_better=True),
    View("conditional error", lambda r: np.nan if row_failed(r) else float(np.log10(max(r[PRIMARY], 1e-12))), "ratio"),
    View("steady state", lambda r: _log_clipped(r[STEADY], row_failed(r), STEADY_FLOOR, FAILED_RMS), "ratio"),
    View("failures at 1 m", lambda r: _log_clipped(r[PRIMARY], row_failed(r), 1e-4, 1.0), "ratio"),
    View("failures at 100 m", lambda r: _log_clipped(r[PRIMARY], row_failed(r), 1e-4, 100.0), "ratio"),
)


def _grid(cell, view: View) -> np.ndarray:
    """The (episodes, runs) values of one view on one cell (its rows are episode-major)."""
    return np.array([view.value(r) for r in cell.rows], dtype=float).reshape(cell.objective.shape)


def _run_mean(a: np.ndarray, episodes: np.ndarray, runs: np.ndarray) -> np.ndarray:
    """(n, episodes) means over the resampled runs (NaN-aware) of the resampled episodes."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(a[episodes[:, :, None], runs[:, None, :]], axis=2)


def _mean(x: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(x, axis=-1)


def compare(track: str, a: str, b: str, cells: dict, track_of: dict) -> dict[str, dict]:
    """Entry ``a`` against ``b`` on the track's scenarios both completed, under every view: per view
    the estimate (a ratio a/b, a difference a − b, or P(a better)), its 95 % CI (two-level, the same
    resamples for every view) and which of the two it favours ("a", "b" or "neither")."""
    ss = [s for s, t in track_of.items() if t == track and (a, s) in cells and (b, s) in cells]
    ca, cb = [cells[(a, s)] for s in ss], [cells[(b, s)] for s in ss]
    rng = rng_for("views", track, a, b)
    episodes = episode_draws(rng, [c.objective for c in ca])
    runs_a, runs_b = run_draws(rng, ca[0].objective.shape[1]), run_draws(rng, cb[0].objective.shape[1])
    identity = [np.arange(c.objective.shape[0])[None] for c in ca]
    all_a, all_b = np.arange(ca[0].objective.shape[1])[None], np.arange(cb[0].objective.shape[1])[None]
    out = {}
    for view in VIEWS:
        ga, gb = [_grid(c, view) for c in ca], [_grid(c, view) for c in cb]

        def sample(draw, ra, rb, ga=ga, gb=gb):
            pa = np.concatenate([_run_mean(x, e, ra) for x, e in zip(ga, draw)], axis=1)
            pb = np.concatenate([_run_mean(x, e, rb) for x, e in zip(gb, draw)], axis=1)
            return pa, pb

        pa, pb = sample(identity, all_a, all_b)
        qa, qb = sample(episodes, runs_a, runs_b)
        if view.kind == "probability":
            est = float(_mean(np.where(np.isnan(pa - pb), np.nan, (pa < pb) + 0.5 * (pa == pb)))[0])
            boot = _mean(np.where(np.isnan(qa - qb), np.nan, (qa < qb) + 0.5 * (qa == qb)))
            lo, hi = interval(boot[np.isfinite(boot)]) if np.isfinite(boot).any() else (np.nan, np.nan)
            favours = "a" if est > 0.5 else "b" if est < 0.5 else "neither"
            out[view.name] = {"estimate": est, "ci": (lo, hi), "favours": favours}
            continue
        d, boot = float(_mean(pa - pb)[0]), _mean(qa - qb)
        lo, hi = interval(boot[np.isfinite(boot)]) if np.isfinite(boot).any() else (np.nan, np.nan)
        sign = -d if view.higher_is_better else d
        favours = "a" if sign < 0 else "b" if sign > 0 else "neither"
        if view.kind == "ratio":
            d, lo, hi = 10**d, 10**lo, 10**hi
        out[view.name] = {
            "estimate": d,
            "ci": (lo, hi),
            "favours": favours,
            "episodes": int(np.isfinite(pa - pb).sum()),
        }
    return out


def verdicts(
    orders: dict[str, list[str]], cells: dict, track_of: dict, kind: dict, residual_entries
) -> dict[str, list[dict]]:
    """Per track (``orders``: its complete entries, best first): the best from-scratch RL entry and the
    best residual, each against the best analytic entry (``zero`` aside), under every view
    (:func:`compare`): which side the ranking metric puts ahead, whether its CI includes 1 (tied),
    and the views that reverse it."""
    out: dict[str, list[dict]] = {}
    for t, order in orders.items():
        analytic = [e for e in order if kind[e] == "analytic" and e != "zero"]
        if not analytic:
            continue
        lines = []
        for label, pool in (
            ("from scratch", [e for e in order if kind[e] == "rl" and e not in residual_entries]),
            ("residual", [e for e in order if kind[e] == "rl" and e in residual_entries]),
        ):
            if not pool:
                continue
            views = compare(t, pool[0], analytic[0], cells, track_of)
            m = views["metric"]
            ahead = {"a": "rl", "b": "analytic", "neither": "neither"}[m["favours"]]
            reversed_by = [
                name for name, v in views.items() if name != "metric" and v["favours"] not in (m["favours"], "neither")
            ]
            lines.append(
                {
                    "comparison": label,
                    "entry": pool[0],
                    "against": analytic[0],
                    "ahead": ahead,
                    "tied": bool(m["ci"][0] <= 1.0 <= m["ci"][1]),
                    "holds": not reversed_by,
                    "reversed_by": reversed_by,
                    "views": views,
                }
            )
        if lines:
            out[t] = lines
    return out


def text(view: str, v: dict) -> str:
    """One view's paired estimate with its CI, as the pages print it (ratios ×, differences in points)."""
    kind = next(x.kind for x in VIEWS if x.name == view)
    est, (lo, hi) = v["estimate"], v["ci"]
    if kind == "difference":
        return f"{100 * est:+.0f} pts [{100 * lo:+.0f}, {100 * hi:+.0f}]"
    if kind == "probability":
        return f"{est:.2f} [{lo:.2f}, {hi:.2f}]"
    return f"×{est:.2f} [{lo:.2f}, {hi:.2f}]"


VERDICT_NOTE = (
    "Verdict, paired on the same episodes: the track's best RL entry learned from scratch, and its best "
    "residual, each against its best analytic entry, under every view (benchmark.views): the ranking "
    "metric (×: RL's RMS error over the analytic entry's, geometric means, failures at 10 m), "
    "P(RL better on an episode), the failure and success rates (RL minus analytic, points), the "
    "conditional error (episodes neither failed), the steady state (the worst follower's largest "
    "error over the episode's last half), and the ranking metric with failures at 1 m and at 100 m; "
    "95 % two-level CIs. **Bold**: a view that reverses the ranking metric's order."
)


def statement(line: dict) -> str:
    """One verdict as a sentence: who is ahead by the ranking metric, and whether every view agrees."""
    m = line["views"]["metric"]
    who = (
        f"{line['entry']} ahead of {line['against']}"
        if line["ahead"] == "rl"
        else f"{line['against']} ahead of {line['entry']}"
        if line["ahead"] == "analytic"
        else f"{line['entry']} level with {line['against']}"
    )
    ratio = f"×{m['estimate']:.2f} [{m['ci'][0]:.2f}, {m['ci'][1]:.2f}]"
    tied = " (tied: the CI includes 1)" if line["tied"] else ""
    agree = "holds under every view" if line["holds"] else "reversed by " + ", ".join(line["reversed_by"])
    return f"{line['comparison']}: {who}, {ratio}{tied}; {agree}"


__all__ = ["STEADY", "STEADY_FLOOR", "VERDICT_NOTE", "VIEWS", "View", "compare", "statement", "text", "verdicts"]

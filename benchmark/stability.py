"""`bearing stability`: is a ranking stable on a second draw? The leaderboard's pipeline twice, on the
registered test seeds and on as many disjoint ones (``jobs.SECOND_DRAW``), then per track the Spearman
correlation of the two rankings over the first draw's top 10, and every pair of neighbours the first
draw separated (the higher-ranked clearly better: its paired RMS ratio CI below 1) whose order the second
draw reverses (a flip, said loudly). The ranking is by the statistic the paired ratio compares (the
geometric-mean RMS error), so a flip is the data disagreeing with itself, never two metrics.

A track of fixed formations draws new starts (and noise) only; a distribution track draws new
formations (seed + SECOND_DRAW is another member of the same distribution)."""
from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
from scipy import stats

from bearing_env.io import staged_dir, write_json, write_text
from bearing_env.registry import TRACKS

from .aggregate import aggregate, ranked
from .entries import all_entries, validate
from .execute import run_jobs, shards_beside
from .jobs import FORMATIONS, SECOND_DRAW, jobs_for
from .report import fixed_episodes, read_page, scenario_cards

TOP = 10


def _pair(p: dict) -> dict:
    return {"entry": p["entry"], "next": p["next"], "ratio": p["ratio"]}


def _swapped(p: dict, order: list[str]) -> bool:
    """Whether ``order`` (a ranking) has the pair's entries the other way round."""
    return p["entry"] in order and p["next"] in order and order.index(p["entry"]) > order.index(p["next"])


def compare(first: dict, second: dict, top: int = TOP) -> dict:
    """Per track of two aggregates: Spearman over the first's top ``top`` (their ranks in both) and the
    flips."""
    out = {}
    for t in TRACKS:
        a = [v["entry"] for v in ranked(first, t) if v["complete"]]
        b = [v["entry"] for v in ranked(second, t) if v["complete"]]
        if len(a) < 3:
            continue
        head = [e for e in a[:top] if e in b]
        rho = float(stats.spearmanr([a.index(e) for e in head], [b.index(e) for e in head]).statistic)
        pairs = first["pairs"].get(t, [])
        flips = [_pair(p) for p in pairs if p["ratio"][2] < 1.0 and _swapped(p, b)]
        out[t] = {"spearman_top": rho, "top": head, "first": a[:top], "second": b[:top], "flips": flips}
    return out


def stability(suite: str = "default", out="results/stability", workers: int | None = None, progress: bool = True,
              imports=(), command: str = "", formations: int = FORMATIONS, first=None) -> dict:
    """Run both draws (resumable shards beside ``out``), compare them, write stability.md / .json.
    ``first``: a leaderboard page of the same suite (``docs/leaderboard``) whose episodes are the first
    draw, so only the second runs (its entries: the page's)."""
    out = Path(out)
    t0 = time.perf_counter()
    entries = all_entries(imports=imports)
    page = read_page(first) if first is not None else None
    if page is not None:
        ranked_there = {r["entry"] for r in page[0]}
        entries = [e for e in entries if e.name in ranked_there]
    validate(entries)
    shards = shards_beside(out)
    with staged_dir(out) as tmp:
        aggs = []
        for draw in (0, 1):
            jobs = jobs_for(entries, suite, draw=draw, formations=formations, check_steps=False)
            cards = scenario_cards(jobs)
            if draw == 0 and page is not None:
                if {j.label for j in jobs} != {r["scenario"] for r in page[0]}:
                    raise ValueError(f"{first}: its scenarios are not the suite {suite!r}'s: give the page of "
                                     "that suite")
                results = page[0]
            else:
                results = run_jobs(jobs, workers, progress, imports, desc=f"{suite}, draw {draw + 1}", shards=shards)
            aggs.append(aggregate(results, single_episode=fixed_episodes(cards)))
        tracks = compare(*aggs)
        command = command or f"bearing stability --suite {suite} --out {out}"
        lines = [f"# Rank stability: suite `{suite}`", "",
                 f"The leaderboard on its test seeds{f' (the episodes of {first})' if first else ''} and on as many "
                 f"others (each seed + {SECOND_DRAW:,}: used nowhere else), {time.perf_counter() - t0:.0f} s. "
                 f"Command: `{command}`. Spearman: the first draw's top "
                 f"{TOP} ranked in both. A flip: neighbours the first draw separated (the higher-ranked clearly "
                 "better, its paired RMS ratio CI below 1), in the other order on the second. Fixed formations draw "
                 "new starts and noise only.", "",
                 "| track | Spearman, top 10 | flips | first draw, top 5 | second draw, top 5 |",
                 "|---|---:|---|---|---|"]

        def listed(pairs):
            return "; ".join(f"{f['entry']} / {f['next']} (×{f['ratio'][0]:.2f})" for f in pairs) or "none"

        for t, v in tracks.items():
            lines.append(f"| {t} | {v['spearman_top']:.2f} | {listed(v['flips'])} "
                         f"| {', '.join(v['first'][:5])} | {', '.join(v['second'][:5])} |")
        write_text(tmp / "stability.md", "\n".join(lines) + "\n")
        write_json(tmp / "stability.json", {"suite": suite, "command": command, "second_draw_offset": SECOND_DRAW,
                                            "tracks": tracks})
    shutil.rmtree(shards, ignore_errors=True)
    flipped = [(t, f) for t, v in tracks.items() for f in v["flips"]]
    return {"tracks": tracks, "flips": flipped, "min_spearman": min((v["spearman_top"] for v in tracks.values()),
                                                                      default=float(np.nan))}


__all__ = ["TOP", "compare", "stability"]

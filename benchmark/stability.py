"""`bearing stability`: is a ranking stable on a second draw? The leaderboard's pipeline twice, on the
registered test seeds and on as many disjoint ones (``jobs.SECOND_DRAW``), then per track the Spearman
correlation of the two rankings over the first draw's top 10, and every pair of neighbours the first
draw separated (the higher-ranked clearly better: its paired RMS ratio CI below 1) whose order the second
draw reverses (a flip, said loudly). The ranking is by the statistic the paired ratio compares (the
geometric-mean RMS error), so a flip is the data disagreeing with itself, never two metrics.

A track of fixed formations draws new starts (and noise) only; a distribution track draws new
formations (seed + SECOND_DRAW is another member of the same distribution).

The confirmation set (``confirmation=True``, ``make confirm``) is the second draw's locked sibling: the
distribution tracks' members at ``registry.CONFIRMATION_SEEDS``, formations no command tunes, trains,
selects or ranks a track on, run once per regeneration; the page gives each entry's rank there beside its
test-track rank and the Spearman over every ranked entry and over the top 10."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
from scipy import stats

from bearing_env.io import staged_dir, write_json, write_text
from bearing_env.registry import CONFIRMATION_SEEDS, TRACKS
from bearing_env.registry import suite as suite_items

from .aggregate import aggregate, ranked
from .entries import all_entries, validate
from .execute import run_jobs, shards_beside
from .jobs import FORMATIONS, SECOND_DRAW, fixed_episodes, jobs_for, scenario_cards
from .report import read_page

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
        if len(a) < 3 or len(b) < 3:
            continue
        head = [e for e in a[:top] if e in b]
        both = [e for e in a if e in b]
        pairs = first["pairs"].get(t, [])
        flips = [_pair(p) for p in pairs if p["ratio"][2] < 1.0 and _swapped(p, b)]
        out[t] = {
            "spearman_top": _spearman(head, a, b),
            "spearman_all": _spearman(both, a, b),
            "top": head,
            "first": a[:top],
            "second": b[:top],
            "flips": flips,
            "ranks": {e: [a.index(e) + 1, b.index(e) + 1] for e in both},
        }
    return out


def _spearman(entries: list[str], a: list[str], b: list[str]) -> float:
    return float(stats.spearmanr([a.index(e) for e in entries], [b.index(e) for e in entries]).statistic)


def confirmation_jobs(entries, suite: str = "default") -> list:
    """The confirmation set's jobs: every distribution of ``suite``'s test split, one job per member at
    the seeds ``CONFIRMATION_SEEDS``."""
    labels = {it.name for it in suite_items(suite, "test") if it.distribution is not None}
    if not labels:
        raise ValueError(f"suite {suite!r} has no formation distribution: the confirmation set is made of formations")
    jobs = jobs_for(entries, suite, offset=CONFIRMATION_SEEDS[0], formations=len(CONFIRMATION_SEEDS), check_seeds=0)
    return [j for j in jobs if j.label in labels]


def stability(
    suite: str = "default",
    out="results/stability",
    workers: int | None = None,
    progress: bool = True,
    imports=(),
    command: str = "",
    formations: int = FORMATIONS,
    first=None,
    confirmation: bool = False,
) -> dict:
    """Run both draws (resumable shards beside ``out``), compare them, write stability.md / .json
    (confirmation.md / .json with ``confirmation``: the second is the confirmation set). ``first``: a
    leaderboard page of the same suite (``docs/leaderboard``) whose episodes are the first draw, so only
    the second runs (its entries: the page's)."""
    out = Path(out)
    t0 = time.perf_counter()
    entries = all_entries(imports=imports)
    page = read_page(first) if first is not None else None
    if page is not None:
        ranked_there = {r["entry"] for r in page[0]}
        entries = [e for e in entries if e.name in ranked_there]
    validate(entries)
    shards = shards_beside(out)
    name = "confirmation" if confirmation else "stability"
    with staged_dir(out) as tmp:
        aggs = []
        for draw in (0, 1):
            jobs = (
                confirmation_jobs(entries, suite)
                if draw and confirmation
                else jobs_for(entries, suite, draw=draw, formations=formations, check_seeds=0)
            )
            if draw == 0 and page is not None:
                if {j.label for j in jobs} != {r["scenario"] for r in page[0]}:
                    raise ValueError(
                        f"{first}: its scenarios are not the suite {suite!r}'s: give the page of that suite"
                    )
                results = page[0]
            else:
                desc = "the confirmation set" if draw and confirmation else f"{suite}, draw {draw + 1}"
                results = run_jobs(jobs, workers, progress, imports, desc=desc, shards=shards)
            aggs.append(aggregate(results, single_episode=fixed_episodes(scenario_cards(jobs))))
        tracks = compare(*aggs)
        command = command or f"bearing stability --suite {suite} --out {out}"
        lines = (_confirmation_page if confirmation else _stability_page)(
            suite, first, command, tracks, time.perf_counter() - t0
        )
        write_text(tmp / f"{name}.md", "\n".join(lines) + "\n")
        write_json(
            tmp / f"{name}.json",
            {
                "suite": suite,
                "command": command,
                "tracks": tracks,
                **(
                    {"seeds": [CONFIRMATION_SEEDS[0], CONFIRMATION_SEEDS[-1]]}
                    if confirmation
                    else {"second_draw_offset": SECOND_DRAW}
                ),
            },
        )
    shutil.rmtree(shards, ignore_errors=True)
    flipped = [(t, f) for t, v in tracks.items() for f in v["flips"]]
    return {
        "tracks": tracks,
        "flips": flipped,
        "min_spearman": min((v["spearman_top"] for v in tracks.values()), default=float(np.nan)),
    }


def _listed(pairs) -> str:
    return "; ".join(f"{f['entry']} / {f['next']} (×{f['ratio'][0]:.2f})" for f in pairs) or "none"


def _stability_page(suite, first, command, tracks, seconds) -> list[str]:
    lines = [
        f"# Rank stability: suite `{suite}`",
        "",
        f"The leaderboard on its test seeds{f' (the episodes of {first})' if first else ''} and on as many "
        f"others (each seed + {SECOND_DRAW:,}: used nowhere else), {seconds:.0f} s. "
        f"Command: `{command}`. Spearman: the first draw's top "
        f"{TOP} ranked in both. A flip: neighbours the first draw separated (the higher-ranked clearly "
        "better, its paired RMS ratio CI below 1), in the other order on the second. Fixed formations draw "
        "new starts and noise only.",
        "",
        "| track | Spearman, top 10 | flips | first draw, top 5 | second draw, top 5 |",
        "|---|---:|---|---|---|",
    ]
    for t, v in tracks.items():
        lines.append(
            f"| {t} | {v['spearman_top']:.2f} | {_listed(v['flips'])} "
            f"| {', '.join(v['first'][:5])} | {', '.join(v['second'][:5])} |"
        )
    return lines


def _confirmation_page(suite, first, command, tracks, seconds) -> list[str]:
    lines = [
        f"# The confirmation set: suite `{suite}`",
        "",
        f"Every entry ranked on its test tracks{f' (the episodes of {first})' if first else ''} and on the "
        f"confirmation set: each test distribution's members at seeds {CONFIRMATION_SEEDS[0]:,}–"
        f"{CONFIRMATION_SEEDS[-1]:,} (`registry.CONFIRMATION_SEEDS`), formations no command tunes, trains, "
        f"selects or ranks a track on, run once per regeneration ({seconds:.0f} s). Command: `{command}`. "
        "Ranks by the ranking metric among the entries complete on the track; Spearman over every such "
        f"entry and over the test track's top {TOP}; a flip: neighbours the test track separated (paired RMS "
        "ratio CI below 1) in the other order here.",
        "",
        "| track | Spearman, all | Spearman, top 10 | flips |",
        "|---|---:|---:|---|",
    ]
    lines += [
        f"| {t} | {v['spearman_all']:.2f} | {v['spearman_top']:.2f} | {_listed(v['flips'])} |"
        for t, v in tracks.items()
    ]
    for t, v in tracks.items():
        lines += ["", f"## {t}", "", "| entry | test-track rank | confirmation rank |", "|---|---:|---:|"]
        lines += [f"| {e} | {a} | {b} |" for e, (a, b) in v["ranks"].items()]
    return lines


__all__ = ["TOP", "compare", "confirmation_jobs", "stability"]

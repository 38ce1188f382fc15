"""`bearing leaderboard`: the benchmark pipeline wired end to end.

    entries (what competes) → jobs (every entry on every test scenario of the suite)
      → evaluate (audit, roll out, score: benchmark.evaluate; run by benchmark.execute)
      → aggregate (scores, CIs, ranks) → report (markdown, JSON, CSV, plots)

Each stage hands values forward and none calls back.
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path

from bearing_env.io import machine, staged_dir

from .aggregate import aggregate
from .entries import all_entries, conditions, validate
from .execute import run_jobs, shards_beside
from .html import chosen_replays
from .jobs import FORMATIONS, jobs_for
from .report import fixed_episodes, scenario_cards, tuning_summary, write_report

QUICK_SEEDS = 5


def leaderboard(suite: str = "default", out="results/leaderboard", policies=(), quick: bool = False,
                workers: int | None = None, progress: bool = True, command: str = "", imports=(),
                trust: bool = False, executor: str = "local", address: str | None = None,
                formations: int = FORMATIONS) -> dict:
    """Every registered baseline, the shipped RL checkpoints and ``policies`` (names, module:factory
    or checkpoint paths) on the suite query's test split (``formations`` per distribution; ``quick``: the
    quick suite, 5 seeds and 5 formations);
    writes the report (markdown, a static HTML page, JSON, CSV, plots) into ``out`` whole or not at all,
    prints the table, returns the aggregate."""
    out = Path(out)
    t0 = time.perf_counter()
    suite, seeds, formations = ("quick", QUICK_SEEDS, QUICK_SEEDS) if quick else (suite, None, formations)
    entries = all_entries(policies, trust=trust, imports=imports)
    validate(entries)
    jobs = jobs_for(entries, suite, seeds_per_scenario=seeds, formations=formations)
    shards, kind = shards_beside(out), {e.name: e.kind for e in entries}
    seconds: dict[str, float] = {}
    with staged_dir(out) as tmp:
        results = run_jobs(jobs, workers, progress, imports, desc=f"{suite} suite", executor=executor,
                           address=address, shards=shards, seconds=seconds)
        cards = scenario_cards(jobs)
        agg = aggregate(results, single_episode=fixed_episodes(cards))
        meta = {"suite": suite, "episodes": len(agg["episodes"]),
                "seeds": {name: c["seeds"] for name, c in cards.items() if "distribution" not in c},
                "formations": formations,
                "wall_time_s": time.perf_counter() - t0, "workers": workers or "all", "executor": executor,
                "job_seconds": {name: round(v, 2) for name, v in sorted(seconds.items(), key=lambda kv: -kv[1])},
                "job_seconds_by_kind": {k: round(sum(v for name, v in seconds.items() if kind[name] == k), 2)
                                        for k in sorted(set(kind.values()))},
                "machine": machine(),
                "command": command or f"bearing leaderboard --suite {suite} --out {out}", "tuning": tuning_summary(),
                "conditions": {e.name: conditions(e) for e in entries}}
        md, files = write_report(tmp, agg, results, meta, cards, chosen_replays(agg, jobs))
    shutil.rmtree(shards, ignore_errors=True)  # the run is complete: nothing left to resume
    print(md)
    return {"meta": meta, "aggregate": agg, "files": files}


__all__ = ["leaderboard"]

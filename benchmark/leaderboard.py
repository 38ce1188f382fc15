"""`bearing leaderboard`: the benchmark pipeline wired end to end.

    entries (what competes) → jobs (every entry on every test scenario of the suite)
      → evaluate (audit, roll out, score: benchmark.evaluate; run by benchmark.execute)
      → aggregate (scores, CIs, ranks) → report (markdown, JSON, CSV, plots)

Each stage hands values forward and none calls back.
"""
from __future__ import annotations

import secrets
import shutil
import time
from pathlib import Path

from bearing_env.io import machine, staged_dir
from bearing_env.version import versions

from .aggregate import aggregate, private_draw
from .entries import all_entries, conditions, submissions, validate
from .execute import run_jobs, shards_beside
from .html import chosen_replays
from .jobs import FORMATIONS, PRIVATE_EPISODES, code_version, jobs_for, private_offset
from .report import fixed_episodes, scenario_cards, tuning_summary, write_report

QUICK_SEEDS = 5


def leaderboard(suite: str = "default", out="results/leaderboard", policies=(), quick: bool = False,
                workers: int | None = None, progress: bool = True, command: str = "", imports=(),
                trust: bool = False, executor: str = "local", address: str | None = None,
                formations: int = FORMATIONS, private: bool = True, private_seed: int | None = None,
                private_episodes: int = PRIVATE_EPISODES) -> dict:
    """Every registered baseline, the shipped RL checkpoints and ``policies`` (names, module:factory
    or checkpoint paths) on the suite query's test split (``formations`` per distribution; ``quick``: the
    quick suite, 5 seeds and 5 formations);
    writes the report (markdown, a static HTML page, JSON, CSV, plots) into ``out`` whole or not at all,
    prints the table, returns the aggregate.

    With submitted entries (``policies`` that are not shipped) and ``private``, every entry also runs on
    the private draw: ``private_episodes`` episodes per scenario (formations per distribution) from the
    secret ``private_seed`` (default: drawn now with :mod:`secrets`), on the scenarios whose episodes
    depend on the seed (a fixed episode is the same on every draw); the seed is written into the
    results only after every job ran, so the run can be repeated. Private jobs write no shards."""
    out = Path(out)
    t0 = time.perf_counter()
    suite, seeds, formations = ("quick", QUICK_SEEDS, QUICK_SEEDS) if quick else (suite, None, formations)
    entries = all_entries(policies, trust=trust, imports=imports)
    validate(entries)
    jobs = jobs_for(entries, suite, seeds_per_scenario=seeds, formations=formations)
    submitted = submissions(entries, imports)
    secret = (secrets.randbelow(1 << 40) if private_seed is None else int(private_seed)) if submitted and private \
        else None
    private_offset(secret or 0)  # a seed out of range is refused before any job runs
    shards, kind = shards_beside(out), {e.name: e.kind for e in entries}
    seconds: dict[str, float] = {}
    with staged_dir(out) as tmp:
        results = run_jobs(jobs, workers, progress, imports, desc=f"{suite} suite", executor=executor,
                           address=address, shards=shards, seconds=seconds)
        cards = scenario_cards(jobs)
        fixed = fixed_episodes(cards)
        agg = aggregate(results, single_episode=fixed)
        private_meta = None
        if secret is not None:
            n = min(private_episodes, seeds or private_episodes)
            todo = [j for j in jobs_for(entries, suite, seeds_per_scenario=n, formations=n, check_steps=False,
                                        offset=private_offset(secret)) if j.label not in fixed]
            hidden = aggregate(run_jobs(todo, workers, progress, imports, desc="private draw", executor=executor,
                                        address=address, seconds=seconds), single_episode=fixed)
            agg["private_draw"] = private_draw(agg, hidden, submitted)
            private_meta = {"seed": secret, "offset": private_offset(secret), "episodes_per_scenario": n,
                            "submitted": sorted(submitted), "scenarios": sorted({j.label for j in todo}),
                            "left_out_fixed": sorted(fixed),
                            "episodes": len({(r["scenario"], r["seed"]) for r in hidden["episodes"]})}
        meta = {"suite": suite, "episodes": len(agg["episodes"]),
                "seeds": {name: c["seeds"] for name, c in cards.items() if "distribution" not in c},
                "formations": formations,
                "wall_time_s": time.perf_counter() - t0, "workers": workers or "all", "executor": executor,
                "job_seconds": {name: round(v, 2) for name, v in sorted(seconds.items(), key=lambda kv: -kv[1])},
                "job_seconds_by_kind": {k: round(sum(v for name, v in seconds.items() if kind[name] == k), 2)
                                        for k in sorted(set(kind.values()))},
                "machine": machine(), "versions": versions(), "code_version": code_version(),
                "command": command or f"bearing leaderboard --suite {suite} --out {out}", "tuning": tuning_summary(),
                "conditions": {e.name: conditions(e) for e in entries},
                "private_draw": private_meta}
        md, files = write_report(tmp, agg, results, meta, cards, chosen_replays(agg, jobs))
    shutil.rmtree(shards, ignore_errors=True)  # the run is complete: nothing left to resume
    print(md)
    if secret is not None:
        print(f"private draw: seed {secret} (rerun with --private-seed {secret})")
    return {"meta": meta, "aggregate": agg, "files": files}


__all__ = ["leaderboard"]

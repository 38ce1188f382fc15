"""`bearing leaderboard`: the benchmark pipeline wired end to end.

    entries (what competes) → jobs (every entry on every test scenario of the suite)
      → evaluate (audit, roll out, score: benchmark.evaluate; run by benchmark.execute)
      → aggregate (scores, CIs, ranks) → replays (each track's winner on one episode: evaluate jobs too)
      → report (markdown, JSON, CSV, HTML, plots)

Each stage hands values forward and none calls back.
"""

from __future__ import annotations

import secrets
import shutil
import time
from pathlib import Path

from bearing_env.io import machine, staged_dir
from bearing_env.registry import TRACKS
from bearing_env.version import versions

from .aggregate import aggregate, private_draw
from .entries import all_entries, conditions, submissions, validate
from .evaluate import JobResult
from .execute import run_jobs, shards_beside
from .html import replay_jobs
from .jobs import (
    FORMATIONS,
    PRIVATE_EPISODES,
    STEP_CHECK_SEEDS,
    code_version,
    fixed_episodes,
    jobs_for,
    private_offset,
    scenario_cards,
)
from .report import read_page, tuning_summary, write_report

QUICK_SEEDS = 5


SAMPLE_TRACKS = TRACKS  # a submission reruns a committed job of every track (a new track included)


def reproducibility_sample(page_jobs: list, board: dict, kinds: dict[str, str]) -> list:
    """The committed jobs a submission reruns: on each track, the first scenario's job of the page's
    first-ranked analytic entry, and the nominal track's first job of its first-ranked RL entry
    (``kinds``: entry -> kind, from the page's rows)."""
    from .aggregate import ranked

    chosen = []
    for t in SAMPLE_TRACKS:
        order = [v["entry"] for v in ranked(board, t) if v["complete"]]
        picks = [next((e for e in order if kinds.get(e, "analytic") == "analytic" and e != "zero"), None)]
        if t == "nominal":
            picks.append(next((e for e in order if kinds.get(e) == "rl"), None))
        for e in filter(None, picks):
            job = next((j for j in page_jobs if j.track == t and j.entry.name == e and not j.refined), None)
            if job is not None:
                chosen.append(job)
    return chosen


def check_reproduced(rerun: list[JobResult], committed: list[JobResult], board: dict) -> int:
    """Every row of the ``rerun`` results equals its row in the ``committed`` results (a page's), in
    every metric, bit for bit; else a ValueError naming the first row that differs and the versions
    that would explain it. Returns the rows compared."""
    from bearing_env.version import versions as now

    from .evaluate import METRICS

    def key(r):
        return r["entry"], r["scenario"], r["seed"], r.get("train_seed")

    page: dict[tuple, dict] = {key(r): dict(r) for res in committed for r in res["rows"]}
    n = 0
    for res in rerun:
        for row in res["rows"]:
            r: dict = dict(row)
            old = page.get(key(r))
            bad = (
                "missing from the page"
                if old is None
                else next((f"{m}: page {old[m]!r}, now {r[m]!r}" for m in METRICS if old.get(m) != r[m]), None)
            )
            if bad:
                meta = board.get("meta", {})
                raise ValueError(
                    f"not reproduced: {r['entry']} on {r['scenario']} seed {r['seed']}"
                    f"{'' if r.get('train_seed') is None else ' training run ' + str(r['train_seed'])}: "
                    f"{bad}. The page was made by code {str(meta.get('code_version'))[:12]} with "
                    f"{meta.get('versions')}; this is code {code_version()[:12]} with {now()}: "
                    "regenerate the page (make leaderboard-docs) or check out its code"
                )
            n += 1
    return n


def leaderboard(
    suite: str = "default",
    out="results/leaderboard",
    policies=(),
    quick: bool = False,
    workers: int | None = None,
    progress: bool = True,
    command: str = "",
    imports=(),
    trust: bool = False,
    executor: str = "local",
    address: str | None = None,
    formations: int = FORMATIONS,
    private: bool = True,
    private_seed: int | None = None,
    private_episodes: int = PRIVATE_EPISODES,
    against=None,
    show=(),
    step_check_seeds: int | None = STEP_CHECK_SEEDS,
) -> dict:
    """Every registered baseline, the shipped RL checkpoints and ``policies`` (names, module:factory
    or checkpoint paths) on the suite query's test split (``formations`` per distribution; ``quick``: the
    quick suite, 5 seeds and 5 formations);
    writes the report (markdown, a static HTML page, JSON, CSV, plots) into ``out`` whole or not at all,
    prints the table, returns the aggregate. Entries named in ``show`` are drawn in every track's error
    curves and replayed beside each track's winner.

    With submitted entries (``policies`` that are not shipped) and ``private``, every entry also runs on
    the private draw: ``private_episodes`` episodes per scenario (formations per distribution) from the
    secret ``private_seed`` (default: drawn now with :mod:`secrets`), on the scenarios whose episodes
    depend on the seed (a fixed episode is the same on every draw); the seed is written into the
    results only after every job ran, so the run can be repeated. Private jobs write no shards.

    ``against``: a written page of the same suite (``docs/leaderboard``): only the entries not on it
    run (the submission), a sample of its jobs is rerun and must match its rows bit for bit
    (:func:`reproducibility_sample`, :func:`check_reproduced`), and the new entries are ranked among
    the page's with the same aggregate; their private draw pairs them, on the tracks they play, with
    each such track's best entries of the page (on that track only).

    The step-halving check reruns each faithful job's first ``step_check_seeds`` seeds at half the
    step (None: every seed; 0: no check)."""
    out = Path(out)
    t0 = time.perf_counter()
    suite, seeds, formations = ("quick", QUICK_SEEDS, QUICK_SEEDS) if quick else (suite, None, formations)
    entries = all_entries(policies, trust=trust, imports=imports)
    committed, board = read_page(against) if against is not None else ([], {})
    on_page = {r["entry"] for r in committed}
    if against is not None:
        entries = [e for e in entries if e.name not in on_page]
        if not entries:
            raise ValueError(f"every entry is already on {against}: give a --policy to rank against it")
    unknown = sorted(set(show) - {e.name for e in entries} - on_page)
    if unknown:
        raise ValueError(
            f"--show {', '.join(unknown)}: not an entry of this board (entry names as the table gives "
            "them, e.g. pd-tuned, rl:ppo-integral)"
        )
    validate(entries)
    jobs = jobs_for(entries, suite, seeds_per_scenario=seeds, formations=formations, check_seeds=step_check_seeds)
    if against is not None and {j.label for j in jobs} - {r["scenario"] for r in committed}:
        raise ValueError(f"{against}: its scenarios are not the suite {suite!r}'s: give the page of that suite")
    submitted = submissions(entries, imports)
    secret = (
        (secrets.randbelow(1 << 40) if private_seed is None else int(private_seed)) if submitted and private else None
    )
    private_offset(secret or 0)  # a seed out of range is refused before any job runs
    shards, kind = shards_beside(out), {e.name: e.kind for e in entries}
    seconds: dict[str, float] = {}
    with staged_dir(out) as tmp:
        sample, page_jobs, reproduced = [], [], None
        if against is not None:  # the page's entries as jobs (not run: their rows are the page's), a sample rerun
            page_entries = [e for e in all_entries(imports=imports) if e.name in on_page]
            page_jobs = jobs_for(
                page_entries, suite, seeds_per_scenario=seeds, formations=formations, check_seeds=step_check_seeds
            )
            sample = reproducibility_sample(page_jobs, board, {res["entry"]: res["kind"] for res in committed})
            kind |= {j.entry.name: j.entry.kind for j in sample}
        results = run_jobs(
            sample + jobs,
            workers,
            progress,
            imports,
            desc=f"{suite} suite",
            executor=executor,
            address=address,
            shards=shards,
            seconds=seconds,
        )
        if against is not None:
            reproduced = check_reproduced(results[: len(sample)], committed, board)
            results = committed + results[len(sample) :]
        cards = scenario_cards(page_jobs + jobs)
        fixed = fixed_episodes(cards)
        agg = aggregate(results, single_episode=fixed)
        if against is not None:
            agg["step_check"] = board.get("step_check", {}) | agg["step_check"]
        private_meta = None
        if secret is not None:
            n = min(private_episodes, seeds or private_episodes)
            field = entries + [j.entry for j in sample if j.entry not in entries]  # with --against: the page's best
            new, tracks = {e.name for e in entries}, {j.track for j in jobs}  # the tracks the new entries play
            best = {(j.entry.name, j.track) for j in sample}  # a page entry, on the track it is sampled for
            todo = [
                j
                for j in jobs_for(
                    field, suite, seeds_per_scenario=n, formations=n, check_seeds=0, offset=private_offset(secret)
                )
                if j.label not in fixed
                and j.track in tracks
                and (j.entry.name in new or (j.entry.name, j.track) in best)
            ]
            hidden = aggregate(
                run_jobs(
                    todo,
                    workers,
                    progress,
                    imports,
                    desc="private draw",
                    executor=executor,
                    address=address,
                    seconds=seconds,
                ),
                single_episode=fixed,
            )
            agg["private_draw"] = private_draw(agg, hidden, submitted)
            private_meta = {
                "seed": secret,
                "offset": private_offset(secret),
                "episodes_per_scenario": n,
                "submitted": sorted(submitted),
                "scenarios": sorted({j.label for j in todo}),
                "left_out_fixed": sorted(fixed),
                "episodes": len({(r["scenario"], r["seed"]) for r in hidden["episodes"]}),
            }
        replays = [
            r["replay"]
            for r in run_jobs(
                replay_jobs(agg, page_jobs + jobs, show),
                workers,
                progress,
                imports,
                desc="replays",
                executor=executor,
                address=address,
            )
            if r["replay"] is not None
        ]
        meta = {
            "suite": suite,
            "episodes": len(agg["episodes"]),
            "seeds": {name: c["seeds"] for name, c in cards.items() if "distribution" not in c},
            "formations": formations,
            "step_check_seeds": step_check_seeds,
            "wall_time_s": time.perf_counter() - t0,
            "workers": workers or "all",
            "executor": executor,
            "job_seconds": {name: round(v, 2) for name, v in sorted(seconds.items(), key=lambda kv: -kv[1])},
            "job_seconds_by_kind": {
                k: round(sum(v for name, v in seconds.items() if kind[name] == k), 2)
                for k in sorted(set(kind.values()))
            },
            "machine": machine(),
            "versions": versions(),
            "code_version": code_version(),
            "command": command or f"bearing leaderboard --suite {suite} --out {out}",
            "tuning": tuning_summary(),
            "conditions": {e.name: conditions(e) for e in entries},
            "private_draw": private_meta,
            **({"show": list(show)} if show else {}),
            "against": None
            if against is None
            else {
                "page": str(against),
                "code_version": board["meta"].get("code_version"),
                "entries_run": [e.name for e in entries],
                "reproduced": {"jobs": [f"{j.entry.name} on {j.label}" for j in sample], "rows": reproduced},
            },
        }
        if against is not None:
            meta["conditions"] = board["meta"].get("conditions", {}) | meta["conditions"]
            meta["episodes"] = len(agg["episodes"])
        md, files = write_report(tmp, agg, results, meta, cards, replays)
    shutil.rmtree(shards, ignore_errors=True)  # the run is complete: nothing left to resume
    print(md)
    if secret is not None:
        print(f"private draw: seed {secret} (rerun with --private-seed {secret})")
    return {"meta": meta, "aggregate": agg, "files": files}


__all__ = ["SAMPLE_TRACKS", "check_reproduced", "leaderboard", "reproducibility_sample"]

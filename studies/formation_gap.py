"""Is a policy's generalisation-track shortfall about formations it never saw? ``python -m studies.formation_gap``.

RL trains on the first ``bearing_env.suite.FIT_FORMATIONS`` formations of each train distribution
(``gen2d_train``, ...), one world per formation; the generalisation track ranks on fresh formations of
the same distribution (``gen2d@1000000``, ...). This runs each policy on both kinds with the same
episode seeds (``--episodes`` of the test seeds, which no training or tuning uses, so even a seen
formation starts where it never did): ``--formations`` train formations of ``NAME_train`` and as many
test formations of ``NAME``. Seen ≈ unseen says the shortfall is not a lack of formations; seen ≫
unseen says it is. ``--offset 16`` compares, on train formations 16 and up, the shipped runs (which
never saw them) with a ``bearing train --formations 48`` run (which did). Per policy and set it
prints the success rate (the leaderboard's definition) with a formation-level bootstrap CI, the
failure count and the median final position error, then the test formations where the first entry
succeeded least, with their size and leader motion.

    python -m studies.formation_gap --out docs/rl/formation_gap.md     (minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from benchmark.aggregate import bootstrap_ci

ENTRIES = ("rl:ppo-integral", "rl:ppo-deepsets", "sampled+prior-tuned")
DISTRIBUTIONS = ("gen2d", "gen3d")


def _policies(entry: str) -> list:
    """The entry's policies (an RL entry: one per checkpoint, of either dimension); a folder: every
    ``best.zip`` under it (``bearing train`` outputs, e.g. an ablation's seeds)."""
    from pathlib import Path

    if Path(entry).is_dir():
        from agents.checkpoint import RLPolicy

        return [RLPolicy.load(z) for z in sorted(Path(entry).rglob("best.zip"))]
    from benchmark.entries import all_entries

    policies = [make() for e in all_entries() if e.name == entry for make in e.factories()]
    if not policies:
        raise ValueError(
            f"unknown entry {entry!r}: not a registered entry (bearing leaderboard's names) nor a "
            "folder of bearing train outputs"
        )
    return policies


def run_set(entry: str, dist: str, seen: bool, formations: int, episodes: int, offset: int = 0) -> dict:
    """Success per (policy, formation) of ``entry`` on train formations ``DIST_train@k`` (seen: k below
    the run's count of train formations) or test formations ``DIST@s`` (unseen), ``formations`` of them
    from the ``offset``-th, each on the first ``episodes`` test seeds."""
    from bearing_env import VectorBearingEnv, make_scenario
    from bearing_env.registry import TEST_SEEDS
    from bearing_env.rollout import rollout
    from bearing_env.scoring import failed, succeeded
    from benchmark.evaluate import env_kwargs

    seeds = list(TEST_SEEDS[:episodes])
    ks = range(offset, offset + formations)
    names = [f"{dist}_train@{k}" for k in ks] if seen else [f"{dist}@{TEST_SEEDS[0] + k}" for k in ks]
    policies = _policies(entry)  # loaded once, reset by every rollout
    success, fails, final = [], 0, []
    for name in names:
        s = make_scenario(name)
        row = []
        for p in policies:
            kwargs = env_kwargs(p, s)
            if kwargs is None:  # a checkpoint of the other dimension
                continue
            r = rollout(p, VectorBearingEnv(s, num_worlds=len(seeds), **kwargs), seed=seeds)
            row.append(succeeded(r).mean())
            fails += int(failed(r).sum())
            final += list(r.position_error[-1].max(axis=1))
        if row:  # no policy of this dimension: the set is left out
            success.append(float(np.mean(row)))
    return {
        "entry": entry,
        "dist": dist,
        "seen": seen,
        "names": names,
        "success": success,
        "failures": fails,
        "final": float(np.median(final)) if final else float("nan"),
    }


def _describe(name: str) -> str:
    from bearing_env import make_scenario

    s = make_scenario(name)
    return f"n_f {s.n_f}, n_l {s.n_l}, {type(s.leader_motion).__name__}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--formations", type=int, default=16, help="formations per set (seen: the trained ones)")
    ap.add_argument("--episodes", type=int, default=5, help="episodes (start draws) per formation")
    ap.add_argument(
        "--offset",
        type=int,
        default=0,
        help="start at this formation of each set (e.g. 16: train formations a shipped entry never saw "
        "and a --formations 48 run did)",
    )
    ap.add_argument(
        "--entries",
        nargs="+",
        default=list(ENTRIES),
        metavar="ENTRY",
        help="registered entries, or folders of bearing train outputs (every best.zip under one)",
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="also write the tables to this markdown file")
    args = ap.parse_args(argv)
    from bearing_env.io import write_text

    tasks = [
        (e, dist, seen, args.formations, args.episodes, args.offset)
        for e in args.entries
        for dist in DISTRIBUTIONS
        for seen in (True, False)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_set, *zip(*tasks)))
    first, last = args.offset, args.offset + args.formations - 1
    lines = [
        f"Train formations {first}–{last} of each train distribution (seen by a run that trained on more than "
        f"{last}; the shipped runs trained on 0–15) against test formations {first}–{last}, {args.episodes} "
        "episodes each on the test seeds; an RL entry's success is the mean over its training seeds. "
        "`python -m studies.formation_gap" + " ".join([""] + (argv if argv is not None else sys.argv[1:])) + "`",
        "",
        "| entry | distribution | formations | success [95 % CI over formations] | failures | median final error (m) |",
        "|---|---|---|---|---:|---:|",
    ]
    results = [r for r in results if r["success"]]
    for r in results:
        mean, lo, hi = bootstrap_ci(r["success"])
        lines.append(
            f"| {r['entry']} | {r['dist']} | {'train' if r['seen'] else 'test'} {first}–{last} | "
            f"{mean:.3f} [{lo:.2f}, {hi:.2f}] | {r['failures']} | {r['final']:.4f} |"
        )
    lines += [
        "",
        "The test formations the first entry succeeds least on:",
        "",
        "| entry | formation | success | formation's size and leader motion |",
        "|---|---|---:|---|",
    ]
    for r in results:
        if r["entry"] == args.entries[0] and not r["seen"]:
            for k in np.argsort(r["success"], kind="stable")[:5]:
                lines.append(f"| {r['entry']} | {r['names'][k]} | {r['success'][k]:.2f} | {_describe(r['names'][k])} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        write_text(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``bearing stability``: the ranking on a second, disjoint draw of test episodes."""

from __future__ import annotations

import sys
from pathlib import Path

from ..jobs import FORMATIONS
from .common import COUNT, WORKERS, command, command_line, progress_arg


def add(sub) -> None:
    s = command(
        sub,
        "stability",
        "rerun the leaderboard on a disjoint second draw and compare the rankings",
        "bearing stability --suite default --out results/stability",
        run,
    )
    s.add_argument("--suite", default="default", help="a suite: a tag or tags joined by +")
    s.add_argument("--out", required=True, help="output folder for stability.md / .json (replaced whole)")
    s.add_argument("--workers", type=WORKERS, default=None, help="worker processes (default: one per core)")
    s.add_argument("--formations", type=COUNT, default=FORMATIONS, help="formations per distribution in each draw")
    s.add_argument(
        "--first",
        default=None,
        metavar="PAGE",
        help="a leaderboard page of the same suite (e.g. docs/leaderboard) whose episodes are the first "
        "draw: only the second runs",
    )
    s.add_argument(
        "--confirmation",
        action="store_true",
        help="rank on the confirmation set instead of a second draw: every test distribution's members "
        "at registry.CONFIRMATION_SEEDS, which nothing tunes, trains or selects on "
        "(writes confirmation.md / .json)",
    )
    progress_arg(s)


def run(args) -> int:
    from ..stability import stability

    res = stability(
        args.suite,
        args.out,
        workers=args.workers,
        progress=args.progress,
        imports=args.imports,
        command=command_line(args),
        formations=args.formations,
        first=args.first,
        confirmation=args.confirmation,
    )
    print((Path(args.out) / ("confirmation.md" if args.confirmation else "stability.md")).read_text())
    for track, f in res["flips"]:
        print(
            f"FLIP on {track}: {f['entry']} was ahead of {f['next']} with its paired CI apart (x{f['ratio'][0]:.2f}) "
            f"and is behind it on the {'confirmation set' if args.confirmation else 'second draw'}",
            file=sys.stderr,
        )
    return 0

"""``bearing tune``: an entry's gains chosen on a suite's train split, with a fixed budget."""

from __future__ import annotations

from bearing_env.suite import FIT_FORMATIONS

from .common import COUNT, SEED, WORKERS, command, command_line, progress_arg


def add(sub) -> None:
    tu = command(
        sub,
        "tune",
        "choose an entry's gains on a suite's train split (optuna TPE, fixed budget)",
        "bearing tune --entry pd --suite default --trials 40",
        run,
    )
    which = tu.add_mutually_exclusive_group(required=True)
    which.add_argument("--entry", help="a registered baseline with a tuning space (bearing tune --list shows them)")
    which.add_argument(
        "--all",
        action="store_true",
        help="every baseline with a tuning space, one after another, each into baselines/tuned/",
    )
    which.add_argument("--list", action="store_true", help="list the tunable baselines and their spaces")
    tu.add_argument("--suite", default="default", help="suite whose train split is searched")
    tu.add_argument(
        "--trials",
        type=COUNT,
        default=None,
        help="budget: trials per dimension (default: from 40, doubled while a doubling gains >= 0.01 "
        "decade, at most 640)",
    )
    tu.add_argument("--seeds", type=COUNT, default=5, help="train seeds per fixed scenario in each trial")
    tu.add_argument(
        "--formations",
        type=COUNT,
        default=FIT_FORMATIONS,
        help="formations per train distribution in each trial (one episode each)",
    )
    tu.add_argument("--seed", type=SEED, default=0, help="sampler seed")
    tu.add_argument("--workers", type=WORKERS, default=None, help="worker processes (default: one per core)")
    tu.add_argument(
        "--out", default=None, help="with --entry: gains file to write (default: baselines/tuned/ENTRY.json)"
    )
    progress_arg(tu)


def run(args) -> int:
    from baselines import tunable, tuning_space

    from ..tune import tune_and_write

    if args.list:
        for name in tunable():
            print(
                f"{name}: "
                + ", ".join(
                    f"{k} in {'0 or ' if len(b) == 3 else ''}[{b[-2]:g}, {b[-1]:g}]"
                    for k, b in tuning_space(name).items()
                )
            )
        return 0
    if args.all and args.out:
        raise ValueError("--out names one gains file: use it with --entry, not --all")
    for entry in tunable() if args.all else [args.entry]:
        res, path = tune_and_write(
            entry,
            args.suite,
            out=args.out,
            command=command_line(args),
            trials=args.trials,
            seed=args.seed,
            seeds_per_scenario=args.seeds,
            formations=args.formations,
            workers=args.workers,
            progress=args.progress,
        )
        for d, r in res["dimensions"].items():
            edge = f"; at the edge of its box: {', '.join(r['at_edge'])}" if r["at_edge"] else ""
            print(
                f"{entry} {d}-D: objective {r['default_objective']:.3f} with its default gains -> "
                f"{r['best_objective']:.3f} with {r['gains']} ({r['budget']} trials × {r['episodes']} "
                f"train episodes, {r['wall_time_s']:.0f} s{edge})"
            )
        print(f"wrote {path}")
    return 0

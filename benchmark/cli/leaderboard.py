"""``bearing leaderboard``: every entry on a suite, ranked with confidence intervals."""

from __future__ import annotations

from ..jobs import FORMATIONS, STEP_CHECK_SEEDS
from .common import COUNT, SEED, WORKERS, command, command_line, progress_arg, trust_arg


def _step_check(text: str) -> int | None:
    """--step-check: a count of seeds (0: none) or all (None)."""
    return None if text == "all" else SEED(text)


def add(sub) -> None:
    lb = command(
        sub,
        "leaderboard",
        "evaluate every entry on a suite and rank them with CIs",
        "bearing leaderboard --suite default --out results/leaderboard --policy my_model.zip",
        run,
    )
    lb.add_argument(
        "--suite", default="default", help="a suite: a tag or tags joined by + (default, quick, smoke, 3d+default, ...)"
    )
    lb.add_argument("--out", required=True, help="output folder (replaced whole when the run completes)")
    lb.add_argument(
        "--policy",
        action="append",
        default=[],
        help="extra entry: an SB3 checkpoint (.zip with its .json, or a folder of them), a TorchRL or "
        "BenchMARL actor checkpoint (.pt), an RLlib RLModule folder (all read as data: "
        "agents.foreign), or a module:factory controller; repeatable",
    )
    lb.add_argument(
        "--quick",
        action="store_true",
        help="the quick suite with 5 seeds per scenario and 5 formations per distribution",
    )
    lb.add_argument(
        "--formations",
        type=COUNT,
        default=FORMATIONS,
        help=f"formations per distribution, each one episode (default {FORMATIONS}: "
        f"{2 * FORMATIONS} per distribution track)",
    )
    lb.add_argument(
        "--workers",
        type=WORKERS,
        default=None,
        help="worker processes, or Ray CPUs for a local Ray (default: one per core)",
    )
    lb.add_argument(
        "--executor",
        default="local",
        choices=["local", "ray"],
        help="run the jobs in a local process pool or as Ray tasks (needs the ray extra)",
    )
    lb.add_argument(
        "--address",
        default=None,
        help="with --executor ray: the cluster to join (ray.init's address, e.g. auto or ray://host:10001; "
        "default: start a local Ray)",
    )
    lb.add_argument(
        "--private-seed",
        type=int,
        default=None,
        help="the private draw's secret seed (default: a new one from the secrets module, printed and "
        "recorded after the run; give it to repeat a run)",
    )
    lb.add_argument(
        "--against",
        default=None,
        metavar="PAGE",
        help="rank the --policy entries among a written page's (e.g. docs/leaderboard) without rerunning "
        "it: only entries not on the page run, a sample of its jobs is rerun and must match its rows "
        "bit for bit",
    )
    lb.add_argument(
        "--show",
        action="append",
        default=[],
        metavar="ENTRY",
        help="also draw this entry's error curves on every track and replay it beside each track's winner "
        "(repeatable; an entry name as the table gives it)",
    )
    lb.add_argument(
        "--step-check",
        type=_step_check,
        default=STEP_CHECK_SEEDS,
        metavar="N|all",
        help="the faithful track's step-halving check: rerun each scenario's first N seeds at half the step "
        "(all: every seed, as make faithful-step does; 0: no check)",
    )
    lb.add_argument(
        "--no-private",
        dest="private",
        action="store_false",
        help="no private draw for submitted entries (a run meant to be repeated seed for seed)",
    )
    trust_arg(lb)
    progress_arg(lb)


def run(args) -> int:
    from ..leaderboard import leaderboard

    res = leaderboard(
        args.suite,
        args.out,
        policies=args.policy,
        quick=args.quick,
        workers=args.workers,
        command=command_line(args),
        imports=args.imports,
        trust=args.trust_checkpoint,
        progress=args.progress,
        executor=args.executor,
        address=args.address,
        formations=args.formations,
        private=args.private,
        private_seed=args.private_seed,
        against=args.against,
        show=args.show,
        step_check_seeds=args.step_check,
    )
    print(
        f"wrote leaderboard.md, leaderboard.html, leaderboard.json, episodes.csv/json and {len(res['files'])} plots "
        f"to {args.out}/ in {res['meta']['wall_time_s']:.0f} s"
    )
    return 0

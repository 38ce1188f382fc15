"""Time to competence: a from-scratch policy's validation objective against wall-clock minutes of its
training, before and after a change to the training pipeline, beside the analytic entries' objective on
the same validation episodes.

Each panel reads the learning curves (``learning_curve.csv``: the validation objective, the mean
log10 RMS position error over the validation seeds of every train scenario, at each evaluation, with
the run's wall time) of every seed of two runs of the same recipe on the same train scenarios,
``before`` and ``after`` (the curves of the checkpoints shipped before the change, kept in
speed/ttc_before/ with their config, and a rerun; a mismatch of the scenarios is refused), and
evaluates ``pd-tuned`` and ``sampled+prior-tuned`` on the same episodes (agents.train.evaluate). It
prints, per run and seed, the minutes until the curve first reaches ``pd-tuned``'s objective (or that
it never does) and until it comes within 0.1 decade of it (26 % in error), and writes the figure.

    python speed/time_to_competence.py --after results/ttc --out docs/time_to_competence.png  (make time-to-competence)
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

BEFORE = Path(__file__).resolve().parent / "ttc_before"
PANELS = (("2-D", "ppo-deepsets-d2"), ("3-D", "ppo-deepsets-d3"))
REFERENCES = ("pd-tuned", "sampled+prior-tuned")


def curves(prefix: Path) -> list[list[dict]]:
    """The learning curves of every seed of a run: ``prefix/seed_K/learning_curve.csv`` (a `bearing
    train --seeds` folder) or ``prefix_seed_K_learning_curve.csv`` (the copies in docs/rl/ and speed/ttc_before/)."""
    files = sorted(prefix.glob("seed_*/learning_curve.csv")) or sorted(
        prefix.parent.glob(f"{prefix.name}_seed_*_learning_curve.csv")
    )
    if not files:
        raise SystemExit(f"no learning curves under {prefix}")
    return [[{k: float(v) for k, v in row.items()} for row in csv.DictReader(f.open())] for f in files]


def minutes_to(curve: list[dict], target: float) -> float | None:
    """Wall-clock minutes until the validation objective first reaches ``target`` (None: never)."""
    for row in curve:
        if row["objective"] <= target:
            return row["wall_time_s"] / 60
    return None


def train_scenarios(before_config: Path, after: Path) -> list[str]:
    """The train scenarios both runs share (SystemExit if the after run trained on others)."""
    from bearing_env.io import load_json

    want = load_json(before_config, what="checkpoint config")["scenarios"]
    runs = sorted(after.glob("seed_*/best.json"))
    if not runs:
        raise SystemExit(f"no training run under {after} (seed_*/best.json): `make time-to-competence` trains them")
    got = load_json(runs[0], what="checkpoint config")["scenarios"]
    if got != want:
        raise SystemExit(f"{after} trained on {got}, the curves before on {want}: not the same recipe")
    return want


def train_args(run: str, before: Path = BEFORE) -> list[str]:
    """The `bearing train` options that rerun ``run``'s kept curves on their split: its train scenarios
    and worlds, read from ``before/RUN_config.json`` (the one record of them; `make time-to-competence`)."""
    from bearing_env.io import load_json

    config = load_json(before / f"{run}_config.json", what="checkpoint config")
    return ["--scenario", *config["scenarios"], "--num-worlds", str(config["num_worlds"])]


def references(names: list[str]) -> dict:
    from agents.train import evaluate
    from baselines import make_baseline
    from bearing_env import make_scenario

    scenarios = [make_scenario(n) for n in names]
    return {name: evaluate(make_baseline(name), scenarios)["objective"] for name in REFERENCES}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--before",
        default=str(BEFORE),
        help="folder of the runs before the change, with "
        "RUN_config.json (default: speed/ttc_before/, the curves of the entries shipped before it)",
    )
    ap.add_argument(
        "--after",
        help="folder of the runs after it (`make time-to-competence` trains them into results/ttc/)",
    )
    ap.add_argument("--out", help="figure to write (PNG)")
    ap.add_argument(
        "--train-args",
        metavar="RUN",
        choices=[run for _, run in PANELS],
        help="print the `bearing train` options of RUN's kept curves (train scenarios, worlds) and stop",
    )
    args = ap.parse_args(argv)
    if not args.train_args and not args.after:
        ap.error("--after is required (the runs after the change)")
    if args.train_args:
        print(" ".join(train_args(args.train_args, Path(args.before))))
        return 0
    if not args.out:
        ap.error("--out is required (the figure to write)")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bearing_env.io import save_figure

    fig, axes = plt.subplots(1, len(PANELS), figsize=(12, 4.4), dpi=110)
    print(
        "| panel | run | seed | minutes to pd-tuned's validation objective | to within 0.1 decade of it "
        "| best objective | wall time |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    for ax, (title, run) in zip(axes, PANELS):
        names = train_scenarios(Path(args.before) / f"{run}_config.json", Path(args.after) / run)
        ref = references(names)
        for label, folder, color in (("before", args.before, "tab:gray"), ("after", args.after, "tab:blue")):
            for k, curve in enumerate(curves(Path(folder) / run)):
                ax.plot(
                    [r["wall_time_s"] / 60 for r in curve],
                    [r["objective"] for r in curve],
                    color=color,
                    marker="o",
                    ms=3,
                    lw=1.2,
                    alpha=0.85,
                    label=label if k == 0 else None,
                )
                m, near = (minutes_to(curve, ref["pd-tuned"] + margin) for margin in (0.0, 0.1))
                print(
                    f"| {title} | {label} | {k} | {'never' if m is None else f'{m:.1f}'} | "
                    f"{'never' if near is None else f'{near:.1f}'} | "
                    f"{min(r['objective'] for r in curve):.3f} | {curve[-1]['wall_time_s'] / 60:.1f} min |"
                )
        for (name, value), style in zip(ref.items(), ("--", ":")):
            ax.axhline(value, color="tab:orange", ls=style, lw=1.2, label=f"{name} ({value:.2f})")
        ax.set_title(f"{title}: {len(names)} train scenarios ({', '.join(names[:3])}, ...)", fontsize=9)
        ax.set_xlabel("training wall time (min, one core per run, two runs at once)")
        ax.set_ylabel("validation: mean log10 RMS position error (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Time to competence of rl:ppo-deepsets (the shipped recipe, 3 seeds): lower is better")
    fig.tight_layout()
    save_figure(fig, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

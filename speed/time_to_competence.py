"""Time to competence: a from-scratch policy's validation objective and success against wall-clock minutes
of its training, beside the analytic entries' on the same validation episodes.

Two figures, from the learning curves (``learning_curve.csv``: at each evaluation the validation
objective, the mean log10 RMS position error over the validation seeds of every train scenario, the
success rate and the run's wall time) of every seed of a run:

- ``--shipped docs/rl`` (``make time-to-competence``): the shipped from-scratch recipe, the curves
  ``make train`` wrote for ``rl:ppo-deepsets`` and ``rl:ppo-integral`` (5 seeds, 2-D and 3-D, one run
  per core, two at once), objective and success against minutes, with ``pd-tuned``'s and
  ``sampled+prior-tuned``'s on the same validation episodes (agents.train.evaluate on the shipped
  checkpoints' train scenarios) as lines.
- ``--after DIR`` (``make time-to-competence-change``): before and after a change to the training
  pipeline, two runs of one recipe on one split (the curves of the checkpoints shipped before the
  change, kept in speed/ttc_before/ with their config, and a rerun; a mismatch is refused).

It prints, per run and seed, the minutes until the curve first reaches ``pd-tuned``'s objective (or that
it never does) and until it comes within 0.1 decade of it (26 % in error), and writes the figure.

    python speed/time_to_competence.py --shipped docs/rl --out docs/time_to_competence.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

BEFORE = Path(__file__).resolve().parent / "ttc_before"
PANELS = (("2-D", "ppo-deepsets-d2"), ("3-D", "ppo-deepsets-d3"))
SHIPPED = ("ppo-deepsets", "ppo-integral")  # the shipped from-scratch entries (make train)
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
    return {name: value["objective"] for name, value in evaluations(names).items()}


def evaluations(names: list[str]) -> dict:
    """REFERENCES' validation metrics (agents.train.evaluate) on the validation seeds of ``names``."""
    from agents.train import evaluate
    from baselines import make_baseline
    from bearing_env import make_scenario

    scenarios = [make_scenario(n) for n in names]
    return {name: evaluate(make_baseline(name), scenarios) for name in REFERENCES}


def shipped_scenarios(d: int, checkpoints: Path) -> list[str]:
    """The train scenarios of the shipped ppo-deepsets checkpoints in dimension ``d`` (their configs)."""
    from bearing_env.io import load_json

    return load_json(checkpoints / "ppo-deepsets" / f"d{d}_seed0.json", what="checkpoint config")["scenarios"]


def shipped(curves_dir: Path, out: str, checkpoints: Path) -> None:
    """The shipped recipe's figure (module docstring): objective (top) and success (bottom) per dimension."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bearing_env.io import save_figure, write_text

    fig, axes = plt.subplots(2, 2, figsize=(12, 8), dpi=110, sharex="col")
    lines: list[str] = []
    say = lines.append
    say(
        "| dimension | entry | seed | minutes to pd-tuned's validation objective | to within 0.1 decade of "
        "sampled+prior-tuned's | to pd-tuned's success | best objective | final success | wall time |"
    )
    say("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    refs = {}
    for col, d in enumerate((2, 3)):
        ref = refs[d] = evaluations(shipped_scenarios(d, checkpoints))
        for run, color in zip(SHIPPED, ("tab:blue", "tab:green")):
            for k, curve in enumerate(curves(curves_dir / f"{run}-d{d}")):
                minutes = [r["wall_time_s"] / 60 for r in curve]
                for row, key in enumerate(("objective", "success_rate")):
                    axes[row, col].plot(
                        minutes,
                        [r[key] for r in curve],
                        color=color,
                        lw=1.1,
                        alpha=0.8,
                        label=f"rl:{run}" if k == 0 else None,
                    )
                m = minutes_to(curve, ref["pd-tuned"]["objective"])
                near = minutes_to(curve, ref["sampled+prior-tuned"]["objective"] + 0.1)
                ok = next(
                    (r["wall_time_s"] / 60 for r in curve if r["success_rate"] >= ref["pd-tuned"]["success_rate"]), None
                )
                say(
                    f"| {d}-D | rl:{run} | {k} | {'never' if m is None else f'{m:.1f}'} | "
                    f"{'never' if near is None else f'{near:.1f}'} | {'never' if ok is None else f'{ok:.1f}'} | "
                    f"{min(r['objective'] for r in curve):.3f} | "
                    f"{curve[-1]['success_rate']:.0%} | {minutes[-1]:.1f} min |"
                )
        for row, key in enumerate(("objective", "success_rate")):
            ax = axes[row, col]
            for (name, value), style in zip(ref.items(), ("--", ":")):
                ax.axhline(value[key], color="tab:orange", ls=style, lw=1.2, label=f"{name} ({value[key]:.2f})")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        axes[0, col].set_title(f"{d}-D: validation seeds of the shipped train split", fontsize=10)
        axes[0, col].set_ylabel("mean log10 RMS position error (m), lower is better")
        axes[1, col].set_ylabel("success rate (final error within the threshold)")
        axes[1, col].set_xlabel("training wall time (min; one run per core, two at once)")
    fig.suptitle("Time to competence of the shipped from-scratch recipe (5 seeds per entry; make train's curves)")
    fig.tight_layout()
    save_figure(fig, out)
    for d, ref in refs.items():
        say(
            f"\n{d}-D references: "
            + "; ".join(f"{n} objective {v['objective']:.3f}, success {v['success_rate']:.0%}" for n, v in ref.items())
        )
    table = Path(out).with_suffix(".md")
    write_text(
        table,
        "# Time to competence of the shipped from-scratch recipe\n\n"
        f"`make time-to-competence` (speed/time_to_competence.py): make train's learning curves in {curves_dir}, "
        f"the references evaluated on the same validation episodes; figure: {Path(out).name}\n\n"
        + "\n".join(lines)
        + "\n",
    )
    print("\n".join(lines))
    print(f"wrote {out} and {table}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--before",
        default=str(BEFORE),
        help="folder of the runs before the change, with "
        "RUN_config.json (default: speed/ttc_before/, the curves of the entries shipped before it)",
    )
    ap.add_argument(
        "--shipped",
        metavar="CURVES",
        help="the shipped recipe's figure from the learning curves make train wrote (docs/rl)",
    )
    ap.add_argument(
        "--checkpoints",
        default=str(BEFORE.parent.parent / "agents" / "checkpoints"),
        help="with --shipped: the shipped checkpoints, whose configs name the train scenarios",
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
    if not args.train_args and not args.after and not args.shipped:
        ap.error("give --shipped CURVES (the shipped recipe) or --after DIR (a change's runs)")
    if args.train_args:
        print(" ".join(train_args(args.train_args, Path(args.before))))
        return 0
    if not args.out:
        ap.error("--out is required (the figure to write)")
    if args.shipped:
        shipped(Path(args.shipped), args.out, Path(args.checkpoints))
        return 0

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

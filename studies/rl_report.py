"""The RL entries' report: ``python -m studies.rl_report`` -> ``docs/rl/report.md`` + figures.

Reads what ``make train`` shipped (``docs/rl/*_seeds.json``, the learning curves) and what ``make
leaderboard-docs`` measured (``docs/leaderboard/episodes.json``, ``leaderboard.json``), and writes:
each run's budget, wall time and validation numbers per seed; each RL entry's RMS position error per
test scenario per training seed (the spread over seeds); the targets of the RL issue, checked
against the leaderboard's own CIs (95 %, two-level: episodes within scenario, then training seeds); and a figure of the
learning curves. Nothing here is typed in by hand.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from agents.recipe import RUNS
from bearing_env.io import save_figure, write_text
from bearing_env.scoring import row_failed

ROOT = Path(__file__).resolve().parent.parent
RESIDUAL_BASES = {f"rl:{c.name}": c.base for c in RUNS.values() if c.base}  # the shipped residuals' bases
SCRATCH = ("rl:ppo-deepsets", "rl:ppo-integral")  # the from-scratch entries (no base), memoryless and with memory


def _fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}g}"


def _ci(c):
    return f"{_fmt(c[0])} [{_fmt(c[1])}, {_fmt(c[2])}]"


def training_table(training: Path) -> list[str]:
    out = [
        "| run | seed | steps | wall time (s) | selected at | validation log10 RMS | success | failures |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for f in sorted(training.glob("*_seeds.json")):
        run = f.name.removesuffix("_seeds.json")
        summary = json.loads(f.read_text())
        for r in summary["seeds"]:
            curve = training / f"{run}_seed_{r['seed']}_learning_curve.csv"
            steps = int(np.loadtxt(curve, delimiter=",", skiprows=1, ndmin=2)[-1, -2]) if curve.exists() else None
            out.append(
                f"| {run} | {r['seed']} | {steps if steps is not None else '–'} | {r['wall_time_s']:.0f} | "
                f"{r['timesteps']} | {r['objective']:.3f} | {r['success_rate']:.2f} | {r['failure_rate']:.2f} |"
            )
        o = summary["objective"]
        out.append(f"| {run} | mean ± sd | | | | {o['mean']:.3f} ± {o['std']:.3f} | | |")
    return out


def marl_table(checkpoints: Path) -> list[str]:
    """The BenchMARL runs shipped by ``make train-marl`` (agents/checkpoints/NAME/d2_seedK.json's ``training``)."""
    out = [
        "| entry | critic | seed | frames | episodes | wall time (s) | selected at (frames) | validation log10 RMS "
        "| success | failures |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    from agents.foreign import read_config

    for folder in sorted(p for p in checkpoints.iterdir() if p.is_dir() and any(p.glob("*.pt"))):
        objectives = []
        for actor in sorted(folder.glob("*.pt")):
            r = read_config(actor).get("training")
            if not r:
                continue
            ev = r["evaluation"]
            objectives.append(ev["objective"])
            out.append(
                f"| rl:{folder.name} | {r['critic']} | {r['seed']} | {r['frames']} | {r['episodes']:.0f} | "
                f"{r['wall_time_s']:.0f} | {r['frames_selected']} | {ev['objective']:.3f} | "
                f"{ev['success_rate']:.2f} | {ev['failure_rate']:.2f} |"
            )
        if objectives:
            out.append(
                f"| rl:{folder.name} | mean ± sd | | | | | | {np.mean(objectives):.3f} ± "
                f"{np.std(objectives, ddof=1) if len(objectives) > 1 else 0.0:.3f} | | |"
            )
    return out if len(out) > 2 else []


def per_seed_table(episodes: list[dict]) -> list[str]:
    rl = [e for e in episodes if e["kind"] == "rl"]
    entries = list(dict.fromkeys(e["entry"] for e in rl))
    scenarios = list(dict.fromkeys(e["scenario"] for e in rl))
    out = ["| entry | train seed | " + " | ".join(scenarios) + " |", "|---|---:|" + "---:|" * len(scenarios)]
    for name in entries:
        seeds = sorted({e["train_seed"] for e in rl if e["entry"] == name})
        for k in seeds:
            cells = []
            for s in scenarios:
                rows = [e for e in rl if e["entry"] == name and e["train_seed"] == k and e["scenario"] == s]
                if not rows:
                    cells.append("×")
                    continue
                fail = np.mean([row_failed(r) for r in rows])
                cells.append(
                    f"{np.mean([r['rms_position_error'] for r in rows]):.3g}" + (f" ({fail:.0%} fail)" if fail else "")
                )
            out.append(f"| {name} | {k} | " + " | ".join(cells) + " |")
    return out


def targets(board: dict, episodes: list[dict]) -> tuple[list[str], dict]:
    """The RL issue's targets, from the leaderboard's own numbers: from-scratch success on the
    generalisation track per dimension (≥ 95 %); per track, the best RL entry learned from scratch and the
    best residual, each with its RMS IQM over the best analytic entry's (the target: from scratch within
    1.2×) and its paired ratio against that entry (leaderboard.json's ``versus_best_analytic``: ahead
    where the CI lies below 1); each residual against its base."""
    from benchmark.aggregate import ranked
    from benchmark.views import statement

    out, verdict = [], {}
    cards = board["scenarios"]
    cells, met = [], False
    for entry in SCRATCH:
        rows = [e for e in episodes if e["entry"] == entry and e["track"] == "generalisation"]
        rates = []
        for d in (2, 3) if rows else ():
            mine = [e for e in rows if cards[e["scenario"]]["d"] == d]
            rates.append(float(np.mean([e["success"] for e in mine])) if mine else None)
            cells.append(f"`{entry}` {d}-D {_fmt(rates[-1])} of {len(mine)} (episode, training seed) pairs")
        met = met or (bool(rates) and all(r is not None and r >= 0.95 for r in rates))  # one entry, both dimensions
    verdict["scratch_success_2d"] = verdict["scratch_success_3d"] = met
    out += [
        "**From-scratch success on the generalisation track** (target ≥ 95 % in 2-D and 3-D for one "
        "entry): " + "; ".join(cells) + f". **{'Met' if met else 'Not met'}.**",
        "",
        "| track | best RL entry | kind | its RMS IQM (m) | best analytic entry | its RMS IQM (m) "
        "| IQM ratio (≤ 1.2) | paired ratio of errors [95 % CI] | ahead (CI below 1) |",
        "|---|---|---|---:|---|---:|---:|---:|---|",
    ]
    residuals = set(board.get("residuals") or RESIDUAL_BASES)
    within, ahead, residual_ahead = [], [], []
    for track in dict.fromkeys(v["track"] for v in board["per_track"].values()):
        order = [v for v in ranked(board, track) if v["complete"]]
        analytic = [v for v in order if not v["entry"].startswith("rl:") and v["entry"] != "zero"]
        if not analytic or not any(v["entry"].startswith("rl:") for v in ranked(board, track)):
            continue  # a track RL entries do not run on (benchmark.jobs.TRACK_KINDS: faithful, continuous time)
        b = analytic[0]
        for kind in ("from scratch", "residual"):
            rl = [
                v for v in order if v["entry"].startswith("rl:") and (v["entry"] in residuals) == (kind == "residual")
            ]
            if not rl:
                out.append(
                    f"| {track} | none acts on every scenario of the track | {kind} | | {b['entry']} | "
                    f"{_ci(b['rms_position_error_iqm'])} | | | |"
                )
                within += [False] if kind == "from scratch" else []
                continue
            a = rl[0]
            ratio = a["rms_position_error_iqm"][0] / b["rms_position_error_iqm"][0]
            pair = next(
                (p for p in board.get("versus_best_analytic", {}).get(track, []) if p["entry"] == a["entry"]), None
            )
            is_ahead = pair is not None and pair["ratio"][2] < 1.0
            if kind == "from scratch":
                within.append(ratio <= 1.2)
                ahead.append(is_ahead)
            else:
                residual_ahead.append(is_ahead)
            out.append(
                f"| {track} | {a['entry']} | {kind} | {_ci(a['rms_position_error_iqm'])} | {b['entry']} | "
                f"{_ci(b['rms_position_error_iqm'])} | {ratio:.2f} | {_ci(pair['ratio']) if pair else '–'} | "
                f"{'yes' if is_ahead else 'no'} |"
            )
    verdict["within_1.2_every_track"], verdict["ahead_on_a_track"] = bool(within) and all(within), any(ahead)
    verdict["residual_ahead_on_a_track"] = any(residual_ahead)
    out += [
        "",
        "**Verdicts under every view** (benchmark.views; the leaderboard's track sections give each view's "
        "paired estimate): the best RL entry learned from scratch and the best residual, each against the "
        "track's best analytic entry.",
        "",
    ]
    out += [f"- {track}, {statement(line)}" for track, lines in board.get("verdicts", {}).items() for line in lines]
    said = {k: "met" if verdict[k] else "not met" for k in ("within_1.2_every_track", "ahead_on_a_track")}
    out += [
        "",
        f"From scratch (no residual), within 1.2× on every track: **{said['within_1.2_every_track']}**; "
        f"ahead with a paired CI excluding 1 on at least one track: **{said['ahead_on_a_track']}**; a residual "
        f"ahead on at least one track: **{'met' if verdict['residual_ahead_on_a_track'] else 'not met'}** "
        "(the analytic entries were tuned on the train split, which holds every rate of the tracks: 8 kHz, "
        "100 Hz, 20 Hz).",
        "",
    ]
    per_scenario = board["per_scenario"]
    # residuals: ahead of the base on a stress scenario, CIs apart, never more failures
    for entry, base in RESIDUAL_BASES.items():
        rows = [
            "| scenario | " + f"{entry} RMS IQM | {base} RMS IQM | CIs apart, better | failures (entry / base) |",
            "|---|---:|---:|---|---|",
        ]
        wins, worse_fail = [], []
        for v in per_scenario.values():
            if v["entry"] != entry:
                continue
            b = per_scenario.get(f"{base}|{v['scenario']}")
            if b is None:
                continue
            apart = v["rms_position_error_iqm"][2] < b["rms_position_error_iqm"][1]
            if v["failure_rate"] > b["failure_rate"]:
                worse_fail.append(v["scenario"])
            if v["track"] == "stress" and apart:
                wins.append(v["scenario"])
            rows.append(
                f"| {v['scenario']} ({v['track']}) | {_ci(v['rms_position_error_iqm'])} | "
                f"{_ci(b['rms_position_error_iqm'])} | {'yes' if apart else 'no'} | "
                f"{v['failure_rate']:.0%} / {b['failure_rate']:.0%} |"
            )
        if len(rows) == 2:
            continue
        ok = bool(wins) and not worse_fail
        verdict[entry] = ok
        out += (
            [
                f"**Residual** `{entry}` on `{base}`: ahead with non-overlapping 95 % CIs on stress scenario(s) "
                f"{', '.join(wins) or 'none'}; a higher failure rate than its base on "
                f"{', '.join(worse_fail) or 'no scenario'}. "
                f"**{'Met' if ok else 'Not met'}.**",
                "",
            ]
            + rows
            + [""]
        )
    return out, verdict


def speed_table(query: str = "default+2d+sampled") -> list[str]:
    """Leader speeds the train split covers against each test scenario's (item 3 of the RL issue)."""
    from bearing_env import VectorBearingEnv
    from bearing_env.registry import make_scenario, suite

    def top(name):
        s = make_scenario(name)
        v = np.asarray(VectorBearingEnv(s).sim.leader_vel).reshape(-1, s.d)
        return s.horizon, float(np.linalg.norm(v, axis=1).max())

    train = {it.name: top(it.name) for it in suite(query, "train")}
    reach = max(v for _, v in train.values())
    out = [
        f"Train split `{query}`: {len(train)} scenarios, horizons "
        f"{sorted({h for h, _ in train.values()})} s, leader speeds up to {reach:.3f} m/s.",
        "",
        "| test scenario | horizon (s) | max leader speed (m/s) | inside the training range |",
        "|---|---:|---:|---|",
    ]
    for it in suite(query, "test"):
        h, v = top(it.name)
        out.append(f"| {it.name} | {h:g} | {v:.3f} | {'yes' if v <= reach + 1e-9 else 'no (out of distribution)'} |")
    return out


def _curves(training: Path, run: str) -> list[np.ndarray]:
    """Every seed's learning curve of ``run`` as rows (timesteps, objective)."""
    out = []
    for f in sorted(training.glob(f"{run}_seed_*_learning_curve.csv")):
        names = f.read_text().splitlines()[0].split(",")
        a = np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)
        out.append(a[:, [names.index(_steps(names)), names.index("objective")]])
    return out


def _steps(names: list[str]) -> str:
    """A curve's x column: SB3 runs count rows (``timesteps``), BenchMARL runs world-steps (``frames``)."""
    return "timesteps" if "timesteps" in names else "frames"


def _band(ax, curves: list[np.ndarray], color, label, x=lambda t: t) -> None:
    """The median over seeds with the band from the best to the worst seed, at the evaluations all
    seeds share; each seed a thin line."""
    for c in curves:
        ax.plot(x(c[:, 0]), c[:, 1], color=color, lw=0.5, alpha=0.35)
    n = min(len(c) for c in curves)
    t, y = curves[0][:n, 0], np.array([c[:n, 1] for c in curves])
    ax.fill_between(x(t), y.min(0), y.max(0), color=color, alpha=0.2, lw=0)
    ax.plot(x(t), np.median(y, 0), color=color, lw=1.6, label=f"{label} (median, band: {len(curves)} seeds)")


def curves_figure(training: Path, out: Path) -> Path | None:
    files = sorted(training.glob("*_seed_*_learning_curve.csv"))
    if not files:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = sorted({f.name.split("_seed_")[0] for f in files})
    cols = min(4, len(runs))
    rows = -(-len(runs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.0 * rows), dpi=110, squeeze=False, sharey=True)
    for ax in axes.flat[len(runs) :]:
        ax.set_visible(False)
    for ax, run in zip(axes.flat, runs):
        _band(ax, _curves(training, run), "tab:blue", "validation")
        header = next(training.glob(f"{run}_seed_*_learning_curve.csv")).read_text().splitlines()[0].split(",")
        sb3 = _steps(header) == "timesteps"
        ax.set_title(run if sb3 else f"{run} (BenchMARL; nominal split)", fontsize=9)
        ax.set_xlabel("environment steps (rows)" if sb3 else "world-steps (frames)")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for row in axes:
        row[0].set_ylabel("validation mean\nlog10 RMS error (m)")
    fig.suptitle("Learning curves of the shipped runs (lower is better)", fontsize=10)
    fig.tight_layout()
    path = out / "learning_curves.png"
    save_figure(fig, path)
    plt.close(fig)
    return path


TUNED = ("pd", "sampled", "sampled+prior")  # the analytic tunings on the sample-efficiency plot


def tuning_curve(entry: str, scenarios: list[str], d: int) -> tuple[list[int], list[float]]:
    """The analytic tuning's sample efficiency in ``d`` dimensions: after each trial, the validation
    objective (the RL runs' metric and episodes, agents.train.evaluate) of the best gains so far,
    against the episodes the search had run (each trial plays the dimension's whole train split)."""
    from agents.train import evaluate
    from baselines import make_baseline, tuned_dimensions, tuned_path
    from bearing_env import make_scenario

    record = tuned_dimensions(json.loads(tuned_path(entry).read_text()))[d]
    built = [make_scenario(n) for n in scenarios]
    best, value, xs, ys = np.inf, None, [], []
    for k, trial in enumerate(record["trials"]):
        if trial["objective"] < best:
            best = trial["objective"]
            value = evaluate(make_baseline(entry, **trial["gains"]), built)["objective"]
        xs.append((k + 1) * record["episodes"])
        ys.append(value)
    return xs, ys


def sample_efficiency_figure(training: Path, checkpoints: Path, out: Path) -> Path | None:
    """From-scratch RL and the analytic tunings on one plot per dimension: validation objective
    against episodes (agents.budget.episodes_played, :func:`tuning_curve`)."""
    panels = [
        (
            d,
            _curves(training, f"ppo-deepsets-d{d}"),
            checkpoints / "ppo-deepsets" / f"d{d}_seed0.json",
            _curves(training, f"ppo-integral-d{d}"),
        )
        for d in (2, 3)
    ]
    panels = [p for p in panels if p[1] and p[2].exists()]
    if not panels:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.budget import episodes_played
    from agents.train import VALIDATION_SEEDS

    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.2), dpi=110, squeeze=False)
    for ax, (d, curves, config_file, memory) in zip(axes[0], panels):
        config = json.loads(config_file.read_text())
        _band(ax, curves, "tab:blue", "rl:ppo-deepsets (PPO)", episodes_played(config))
        if memory:  # the same recipe and budget with the gated integral: the same episodes per step
            _band(ax, memory, "tab:purple", "rl:ppo-integral (PPO, gated integral)", episodes_played(config))
        for entry, color in zip(TUNED, ("tab:orange", "tab:green", "tab:red")):
            xs, ys = tuning_curve(entry, config["scenarios"], d)
            ax.step(xs, ys, where="post", color=color, lw=1.4, label=f"{entry}: optuna TPE, best so far")
        ax.set_xscale("log")
        ax.set_title(
            f"{d}-D: validation seeds {VALIDATION_SEEDS[0]}-{VALIDATION_SEEDS[-1]} of the "
            f"{len(config['scenarios'])} train scenarios",
            fontsize=9,
        )
        ax.set_xlabel("episodes played (RL: world-episodes of full length; tuning: every trial's train split)")
        ax.set_ylabel("validation: mean log10 RMS position error (m)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(
        "Sample efficiency: learned and tuned entries on the same validation episodes (lower is better)", fontsize=10
    )
    fig.tight_layout()
    path = out / "sample_efficiency.png"
    save_figure(fig, path)
    plt.close(fig)
    return path


def report(leaderboard: Path, training: Path, out: Path, checkpoints: Path = ROOT / "agents" / "checkpoints") -> dict:
    board = json.loads((leaderboard / "leaderboard.json").read_text())
    episodes = json.loads((leaderboard / "episodes.json").read_text())
    lines, verdict = targets(board, episodes)
    fig = curves_figure(training, out)
    efficiency = sample_efficiency_figure(training, checkpoints, out)
    text = [
        "# RL entries: training and targets (generated by `python -m studies.rl_report`)",
        "",
        f"Leaderboard: `{board['meta']['command']}` ({board['meta']['episodes']} episodes). "
        "CIs: 95 %, a two-level stratified bootstrap (test episodes within each scenario, then the entry's "
        "training seeds).",
        "",
        "## Targets",
        "",
        *lines,
        "## Training runs (`make train`; validation = seeds 10000-10004 of every train scenario)",
        "",
        *training_table(training),
        "",
        *(
            [
                "## Multi-agent runs (`make train-marl`: BenchMARL on the nominal track's train scenario; validation = "
                "seeds 10000-10004 of its train split)",
                "",
                *marl,
                "",
            ]
            if (marl := marl_table(checkpoints))
            else []
        ),
        "## What the training episodes cover",
        "",
        *speed_table(),
        "",
        "## RMS position error (m) per test scenario and training seed",
        "",
        *per_seed_table(episodes),
        "",
        *([f"![learning curves]({fig.name})", ""] if fig else []),
        *(
            [
                "## Sample efficiency",
                "",
                "Validation objective against episodes played, from-scratch PPO "
                "(every seed) beside the analytic entries' optuna tuning (best gains so far after each trial, "
                "evaluated on the same validation episodes).",
                "",
                f"![sample efficiency]({efficiency.name})",
                "",
            ]
            if efficiency
            else []
        ),
    ]
    write_text(out / "report.md", "\n".join(text))
    return verdict


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--leaderboard", type=Path, default=ROOT / "docs" / "leaderboard")
    ap.add_argument("--training", type=Path, default=ROOT / "docs" / "rl")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "rl")
    args = ap.parse_args(argv)
    verdict = report(args.leaderboard, args.training, args.out)
    print(f"wrote {args.out / 'report.md'}; targets: {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

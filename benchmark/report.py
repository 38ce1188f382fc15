"""Stage 5 of the pipeline, report: the leaderboard as markdown, JSON, CSV and plots, written into
a staged folder. Scenario cards are computed from the jobs' own scenarios."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from bearing_env.io import save_figure, write_json, write_manifest, write_text
from bearing_env.registry import TRACKS, track_note

from .aggregate import STEP_TOLERANCE, keyed, ranked
from .evaluate import AUDIT_STEPS, FAILED_RMS, METRICS, SUCCESS_THRESHOLD, JobResult, mean_curve
from .html import version_line
from .views import VERDICT_NOTE, VIEWS, statement, text

KIND_COLORS = {"analytic": "tab:blue", "external": "tab:green", "rl": "tab:orange"}


def _ci(x, fmt="{:.3f}"):
    est, lo, hi = x
    return f"{fmt.format(est)} [{fmt.format(lo)}, {fmt.format(hi)}]"


def _budget(cond: dict | None) -> str:
    if cond is None:
        return ""
    bound = cond.get("force_bound")
    return cond["budget"] + (f"; its force ≤ {bound:g} N per axis" if bound is not None else "")


def _seeds(counts: dict[str, int]) -> str:
    """'10 seeds per fixed scenario (case2: 50)': the usual count and the exceptions."""
    if not counts:
        return "no fixed scenario"
    usual = max(set(counts.values()), key=list(counts.values()).count)
    other = ", ".join(f"{k}: {v}" for k, v in counts.items() if v != usual)
    return f"{usual} seeds per fixed scenario" + (f" ({other})" if other else "")


def _geometric(objective: tuple) -> str:
    """A mean log10 RMS error (estimate, low, high) as metres."""
    est, lo, hi = (10**x for x in objective)
    return f"{est:.3g} [{lo:.3g}, {hi:.3g}]"


def _vs_next(pair: dict | None) -> str:
    if pair is None:
        return ""
    r = pair["ratio"]
    return f"×{r[0]:.2f} [{r[1]:.2f}, {r[2]:.2f}], P(better) {pair['p_better']:.2f}" + (
        " **tied**" if pair["tied"] else ""
    )


def _residual_note(r: dict | None, track: str) -> str:
    """What a residual entry is: its base, its paired ratio against it, the runs that are its base's law."""
    if not r:
        return ""
    p = r["versus_base"].get(track)
    vs = f": ×{p['ratio'][0]:.2f} [{p['ratio'][1]:.2f}, {p['ratio'][2]:.2f}] against it" if p else ""
    law = (
        f"; training runs {', '.join(map(str, r['base_law_runs']))} are its base's law (selected at step 0)"
        if r["base_law_runs"]
        else ""
    )
    trained = (
        f"; it acts on {r['base']} with the gains it was trained on, not the board's retuned ones"
        if r.get("base_as_trained")
        else ""
    )
    return f" (residual on {r['base']}{vs}{law}{trained})"


def _scenario_table(cards: dict) -> list[str]:
    out = [
        "## Scenarios",
        "",
        "Certified: share of the scenario's start distribution for which Theorem 1 holds for some μ < μ̄ "
        "(paper gains, Θ̂(0) = 0; `bearing certify`). Distinct: whether the seeds are distinct episodes (random "
        "starts or noise); where they are not, every CI on that scenario is over one episode repeated.",
        "",
        "| scenario | track | n_f | d | control | λ_min(B*_ff) | μ̄ | certified | distinct episodes |",
        "|---|---|---:|---:|---|---:|---:|---:|---|",
    ]
    dists = {name: c for name, c in cards.items() if "distribution" in c}
    for name, c in cards.items():
        if name in dists:
            continue
        out.append(
            f"| {name} | {c['track']} | {c['n_f']} | {c['d']} | {c['control_hz']:g} Hz ({c['rate']}) | "
            f"{c['lambda_min_Bff']:.3g} | {c['mu_bar']:.3g} | {c['certified_fraction']:.0%} "
            f"(of {c['certified_starts']}) | {'yes' if c['distinct_episodes'] else 'NO: one fixed episode'} |"
        )
    out.append("")
    if dists:
        out += [
            "Distributions: every episode is a fresh formation drawn from the declared distribution "
            "(`bearing scenarios`, `bearing_env/suite.py`); the train split draws from the same one with other "
            "seeds, except for `shift`, which is wider than anything trained on.",
            "",
            "| distribution | track | formations | n_f drawn | d, model | λ_min(B*_ff) min / median | n_l | "
            "Θ factor per follower | leader motions | start radius (m) |",
            "|---|---|---:|---|---|---|---|---|---|---|",
        ]
        for name, c in dists.items():
            dd = c["distribution"]
            factors = " ∪ ".join(f"[{lo:g}, {hi:g}]" for lo, hi in dd["theta_factor"])
            out.append(
                f"| {name} | {c['track']} | {c['formations']} | {c['n_f'][0]}–{c['n_f'][1]} | {c['d']}, "
                f"{c['model']} | {c['lambda_min_Bff'][0]:.3g} / {c['lambda_min_Bff'][1]:.3g} | "
                f"{dd['n_l'][0]}–{dd['n_l'][1]} | {factors} | {', '.join(dd['motions'])} | "
                f"{dd['init_radius'][0]:g}–{dd['init_radius'][1]:g} |"
            )
        out.append("")
    return out


def tuning_summary() -> list[dict]:
    """What ``bearing tune`` recorded for each shipped NAME-tuned entry."""
    import json

    from baselines import TUNED_DIR

    out = []
    for f in sorted(TUNED_DIR.glob("*.json")):
        d = json.loads(f.read_text())
        out.append(
            {
                k: d[k]
                for k in (
                    "entry",
                    "suite",
                    "budget_rule",
                    "seeds_per_scenario",
                    "formations_per_distribution",
                    "objective",
                    "space",
                )
            }
            | {
                "dimensions": {
                    k: {
                        f: r[f]
                        for f in (
                            "episodes",
                            "budget",
                            "plateau",
                            "sampler",
                            "gains",
                            "default_objective",
                            "best_objective",
                            "at_edge",
                        )
                    }
                    for k, r in d["dimensions"].items()
                }
            }
        )
    return out


def _tuning_text(tuned: list[dict]) -> list[str]:
    if not tuned:
        return []
    t0 = tuned[0]
    first = next(iter(t0["dimensions"].values()))
    out = [
        f"Tuning (`bearing tune`, one procedure for every `-tuned` entry): gains searched per dimension on the "
        f"`{t0['suite']}` suite's **train** split only (every fixed train scenario of that dimension on "
        f"{t0['seeds_per_scenario']} train seeds and the first {t0['formations_per_distribution']} formations of "
        "each train distribution, at every control rate the test tracks use: 8 kHz, 100 Hz and 20 Hz), "
        f"{first['sampler']}; budget: {t0['budget_rule']}; objective: {t0['objective']}. Test scenarios, "
        "formations and seeds are never seen. *Plateau*: the best train objective after each doubling of the "
        "budget; *at edge*: a tuned gain in the outer 10 % of its box (log scale), where the box, not the "
        "search, chose it.",
        "",
        "| entry | d | tuned gains | trials × episodes | plateau | train objective: default → tuned | at edge |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in tuned:
        for d, r in t["dimensions"].items():
            gains = ", ".join(f"{k} {v:.3g}" for k, v in r["gains"].items())
            plateau = " → ".join(f"{p['best_objective']:.3f} ({p['trials']})" for p in r["plateau"])
            out.append(
                f"| {t['entry']}-tuned | {d}-D | {gains} | {r['budget']} × {r['episodes']} | {plateau} | "
                f"{r['default_objective']:.3f} → {r['best_objective']:.3f} | "
                f"{', '.join(r['at_edge']) or 'none'} |"
            )
    return out + [""]


def _where(meta: dict) -> str:
    """ " of CPU (cores); jobs N s (each kind of entry's share)" where the meta records them."""
    text = f" of {meta['machine']['cpu']} ({meta['machine']['cores']} cores)" if "machine" in meta else ""
    kinds = meta.get("job_seconds_by_kind") or {}
    if sum(kinds.values()) > 0:
        text += (
            f"; jobs {sum(kinds.values()):.0f} s summed over the workers ("
            + ", ".join(f"{k} entries {v / sum(kinds.values()):.0%}" for k, v in kinds.items())
            + ")"
        )
    return text


def _private_text(ranks: dict | None, info: dict | None) -> list[str]:
    """The private draw's section: submissions ranked on episodes nobody could have seen."""
    if not info:
        return []
    out = [
        "## Private draw",
        "",
        f"Submitted entries ({', '.join(f'`{e}`' for e in info['submitted'])}) ran, with every shipped entry for "
        f"pairing, on {info['episodes']} more episodes ({info['episodes_per_scenario']} per scenario or "
        f"formations per distribution) drawn from a secret seed chosen when the run started and written here "
        f"after every job ran: seed {info['seed']} (test seeds + {info['offset']}; rerun with `--private-seed "
        f"{info['seed']}`). A follower never receives a seed, so a submission cannot know these episodes; on "
        "this draw it is ranked as on the public one. *gap*: its geometric-mean RMS error on the private draw "
        "over the public one, 95 % CI (the draws resampled independently): above 1, error the public episodes "
        "did not show (an entry fitted to, or replaying, the published episodes). Left out (one fixed episode, "
        "the same on every draw): " + (", ".join(info["left_out_fixed"]) or "none") + ".",
        "",
    ]
    for t, v in (ranks or {}).items():
        out += [
            f"### {t} (private draw)",
            "",
            "| rank | entry | RMS pos. err, geometric mean (m) [95 % CI] | gap: private / public [95 % CI] |",
            "|---:|---|---|---|",
        ]
        for r in v["ranking"]:
            name = f"**{r['entry']}** (submitted)" if r["submitted"] else r["entry"]
            gap = "" if r["gap"] is None else f"{r['gap'][0]:.2f} [{r['gap'][1]:.2f}, {r['gap'][2]:.2f}]"
            out.append(f"| {r['rank']} | {name} | {_geometric(r['objective_mean'])} | {gap} |")
        out.append("")
    return out


def _verdict(lines: list[dict]) -> list[str]:
    """A track's verdict table (benchmark.views): each comparison under every view, and what it says."""
    if not lines:
        return []
    out = [
        VERDICT_NOTE,
        "",
        "| comparison | " + " | ".join(v.name for v in VIEWS) + " | verdict |",
        "|---|" + "---|" * (len(VIEWS) + 1),
    ]
    for line in lines:
        cells = [(f"**{text(n, v)}**" if n in line["reversed_by"] else text(n, v)) for n, v in line["views"].items()]
        out.append(
            f"| {line['comparison']}: {line['entry']} vs {line['against']} | "
            + " | ".join(cells)
            + f" | {statement(line).partition(': ')[2]} |"
        )
    return out + [""]


def _checked(seeds: int | None) -> str:
    """Which episodes the step-halving check reran, as the page says it."""
    return "every episode" if seeds is None else f"the first {seeds} seeds of each scenario"


def markdown(agg: dict, meta: dict, cards: dict | None = None) -> str:
    out = [
        f"# Leaderboard: suite `{meta['suite']}`",
        "",
        version_line(meta),
        "",
        f"{meta['episodes']} episodes ({_seeds(meta['seeds'])}"
        + (
            f", {meta['formations']} formations per distribution"
            if cards is None or any("distribution" in c for c in cards.values())
            else ""
        )
        + f"), wall time {meta['wall_time_s']:.0f} s "
        f"on {meta['workers']} worker processes{_where(meta)}. Command: `{meta['command']}`.",
        "",
        "Ranking: by the geometric mean of the worst follower's RMS position error over the track's episodes "
        f"(clipped to [1e-4, {FAILED_RMS:g}] m, a collision or divergence counting as {FAILED_RMS:g} m): the mean "
        "of the objective every `-tuned` entry's tuning and every RL checkpoint selection minimise. Each "
        "episode counts once (a learned entry's: the mean over its training runs; a scenario whose seeds are "
        "one fixed episode: once); 95 % CIs from a two-level stratified bootstrap (episodes resampled within "
        "each scenario, then training runs). *vs next*: the paired ratio of RMS errors to the next entry on the "
        "same episodes (the ratio of the two geometric means, so the ranking's own difference) with its paired "
        "95 % CI and the probability of doing better on an episode; **tied** where the CI includes 1: that "
        "pair's order is not established. Score (a place, not an accuracy): per episode (log e_zero − log e) / "
        "max(log e_zero − log e_best, 1), with e_zero the zero policy's and e_best the best analytic entry's "
        "mean on that scenario (0 = zero policy, 1 = best analytic, or one decade better than zero where the "
        "best analytic entry gains less; failures score ≤ 0), its IQM with the same bootstrap. "
        f"success = final position error < {SUCCESS_THRESHOLD:g} m with no collision or divergence "
        "(95 % Wilson CI).",
        "",
        "Rates: every analytic entry acts every control period of the scenario (8 kHz on the faithful track, "
        "100 Hz or 20 Hz elsewhere). An `rl:` entry (not on the faithful track) is one "
        "checkpoint per training seed; each acts on every test "
        "episode and its CIs resample both. An SB3 checkpoint decides every `decision_period` "
        "of its config (0.05 s for the shipped ones, the period they were trained at) and holds its action in "
        "between, while a residual's base acts every control period; a TorchRL, BenchMARL or RLlib actor "
        "(`rl:mappo`, `rl:ippo`) decides every control period, as it was trained (docs/rl.md).",
        "",
        "Budget: what each entry was given before the test episodes: tuning trials × train episodes for a "
        "`-tuned` entry; for an `rl:` entry, training runs × environment steps, the world-episodes they played, "
        "and the hyperparameter search that chose its recipe, if any (`make search`: trials, steps, episodes, "
        "CPU minutes); wall minutes on 2 cores; and a force bound of the entry's own where it acts within less "
        "than the scenario's u_max (every entry is clipped to u_max).",
        "",
    ]
    out += _tuning_text(meta.get("tuning", []))
    out += _scenario_table(cards) if cards else []
    for t in TRACKS:
        rows = ranked(agg, t)
        if not rows:
            continue
        out += [
            f"## {t}",
            "",
            track_note(t),
            "",
            "| rank | entry | RMS pos. err, geometric mean (m) [95 % CI] | vs next | score IQM [95 % CI] "
            "| RMS pos. err IQM (m) | median final pos. err (m) | success [95 % CI] | failures | median effort "
            "| budget |",
            "|---:|---|---|---|---|---|---|---|---|---|---|",
        ]
        pairs = {p["entry"]: p for p in agg.get("pairs", {}).get(t, [])}
        for k, v in enumerate(rows, 1):
            name = (
                v["entry"]
                + ("" if v["complete"] else " (partial: not every scenario applies)")
                + _residual_note(agg.get("residuals", {}).get(v["entry"]), t)
            )
            out.append(
                f"| {k} | {name} | {_geometric(v['objective_mean'])} | {_vs_next(pairs.get(v['entry']))} | "
                f"{_ci(v['score_iqm'], '{:.2f}')} | {v['rms_position_error_iqm'][0]:.3g} | "
                f"{v['final_position_error_median']:.2g} | {_ci(v['success_rate'], '{:.2f}')} | "
                f"{v['failure_rate']:.0%} | {v['control_effort_median']:.3g} | "
                f"{_budget(meta.get('conditions', {}).get(v['entry']))} |"
            )
        out.append("")
        out += _verdict(agg.get("verdicts", {}).get(t, []))
    out += _private_text(agg.get("private_draw"), meta.get("private_draw"))
    drops = agg.get("shift_drop", {})
    if drops:
        out += [
            "## Shift: generalisation → shift",
            "",
            "Each entry on the generalisation track and on the shift track (formations from wider distributions "
            "than anything trained or tuned on): how many times larger its RMS position error is on shift "
            "(geometric means, failures at 10 m; the two tracks' formations differ, so they are resampled "
            "independently, 95 % CI), its success on each, and its score IQM on each (normalised per "
            "distribution by that distribution's best analytic entry: a place, not an accuracy). Sorted by "
            "the error ratio.",
            "",
            "| entry | RMS error ×, shift / generalisation [95 % CI] | success: generalisation → shift | "
            "score IQM: generalisation → shift |",
            "|---|---|---|---|",
        ]
        for e, v in sorted(drops.items(), key=lambda kv: kv[1]["rms_ratio"][0]):
            r = v["rms_ratio"]
            out.append(
                f"| {e} | ×{r[0]:.2f} [{r[1]:.2f}, {r[2]:.2f}] | {v['success'][0]:.0%} → "
                f"{v['success'][1]:.0%} | {v['score'][0]:.2f} → {v['score'][1]:.2f} |"
            )
        out.append("")
    checks = agg.get("step_check", {})
    if checks:
        out += [
            "## Faithful track: the step-halving check",
            "",
            f"Every entry of the faithful track ran {_checked(meta.get('step_check_seeds'))} again at half the "
            "control period (and half the physics step). It passes when every episode keeps its outcome "
            "(failure or not, success or not) and the median relative change of its RMS position error is "
            f"within {STEP_TOLERANCE:.0%}. The track runs at the coarsest step at which the paper's exact law "
            "passes this check on the faithful scenarios (docs/faithful_step/, `make faithful-step`, which "
            "also checks every entry on every seed).",
            "",
            "| entry | episodes | outcome kept | median change | largest change | passes |",
            "|---|---:|---:|---:|---:|---|",
        ]
        for e, c in checks.items():
            out.append(
                f"| {e} | {c['episodes']} | {c['outcome_kept']} | {c['median_change']:.1%} | "
                f"{c['max_change']:.1%} | {'yes' if c['passes'] else '**no**'} |"
            )
        out.append("")
    isolated = [f"{e}: {', '.join(v)}" for e, v in agg.get("isolation", {}).items() if v]
    out += [
        "## Decentralisation audit",
        "",
        "Code the project does not ship (`module:factory` entries, baselines a plugin registered) acts one "
        "follower per process (`benchmark.harness`), so it sees its own rows only, never a seed, and cannot "
        "couple followers through the evaluator; each process runs in the follower sandboxes of "
        "`benchmark.sandbox` (bubblewrap, a uid of its own, a seccomp allow-list, limits) where the machine "
        "allows, and is labelled *not isolated* where it does not. On top of that every job is audited "
        "(`bearing_env.audit`): follower j's observations are perturbed from the first step and every other "
        "follower's actions must stay bit-identical, on the scored episodes themselves for foreign code (a "
        f"second copy in its own processes) and on a side episode of {AUDIT_STEPS} steps for the project's own "
        "entries. An entry that fails, or that the harness refuses (an error, a non-finite or malformed "
        "answer, silence, its time budget spent), is not ranked."
        + (f" Foreign entries ran: {'; '.join(isolated)}." if isolated else ""),
        "",
    ]
    if agg["centralised"]:
        out += [
            "| entry | scenario | why (first violation: step, world, follower) | largest Δu |",
            "|---|---|---|---:|",
        ]
        out += [
            f"| {e} | {a['scenario']} | "
            + (f"refused: {a['refused']}" if a.get("refused") else str(tuple(a["first_violation"])))
            + f" | {a['worst']:.3g} |"
            for e, a in agg["centralised"].items()
        ]
    else:
        out.append(f"Every entry passed on every scenario ({len(agg['entries'])} entries).")
    out.append("")
    out += ["## Per scenario (RMS position error IQM, m; × = not applicable)", ""]
    scen = list(dict.fromkeys(v["scenario"] for v in agg["per_scenario"].values()))
    out += ["| entry | " + " | ".join(scen) + " |", "|---|" + "---|" * len(scen)]
    for e in agg["entries"]:
        cells = []
        for s in scen:
            v = agg["per_scenario"].get((e, s))
            cells.append(
                "×"
                if v is None
                else f"{v['rms_position_error_iqm'][0]:.2g}"
                + (f" ({v['failure_rate']:.0%} fail)" if v["failure_rate"] else "")
            )
        out.append(f"| {e} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def track_curves(results: list[dict]) -> dict[tuple[str, str], dict]:
    """(entry, scenario) -> the mean error curve, on each track's first scenario (the one the curve
    plots draw; a distribution's formations share one time grid: their mean), for every entry."""
    first = {}
    for r in results:
        first.setdefault(r["track"], r["scenario"])
    per: dict[tuple[str, str], list] = {}
    for r in results:
        if r.get("curve") and first[r["track"]] == r["scenario"]:
            per.setdefault((r["entry"], r["scenario"]), []).append(
                (np.asarray(r["curve"]["t"]), np.asarray(r["curve"]["position_error"]))
            )
    return {key: mean_curve(cs) for key, cs in per.items()}


def plots(agg: dict, results: list[JobResult], out: Path, show=()) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    kind_of = {res["entry"]: res["kind"] for res in results}
    tracks = [t for t in TRACKS if ranked(agg, t)]
    cols = min(3, len(tracks))  # three panels a row: legible at page width
    rows_n = -(-len(tracks) // cols)
    longest = max(len(ranked(agg, t)) for t in tracks)
    fig, axes = plt.subplots(
        rows_n, cols, figsize=(5.8 * cols, (1.2 + 0.22 * longest) * rows_n), dpi=110, squeeze=False
    )
    for ax in axes.ravel()[len(tracks) :]:
        ax.set_visible(False)
    for ax, t in zip(axes.ravel(), tracks):
        rows = ranked(agg, t)[::-1]
        est, lo, hi = (10 ** np.array([r["objective_mean"][i] for r in rows]) for i in range(3))
        colors = [KIND_COLORS[kind_of[r["entry"]]] for r in rows]
        ax.barh(
            [r["entry"] + ("*" if not r["complete"] else "") for r in rows],
            est,
            xerr=np.nan_to_num([est - lo, hi - est]),
            color=colors,
            capsize=3,
        )
        ax.set_xscale("log")
        ax.axvline(FAILED_RMS, color="k", lw=0.8, ls=":")
        ax.set_title(t, fontsize=11, fontweight="bold")
        ax.set_xlabel("RMS position error of the worst follower (m)", fontsize=8)
        ax.tick_params(labelsize=8)
    from matplotlib.patches import Patch

    shown = sorted(set(kind_of.values()), key=list(KIND_COLORS).index)
    handles = [
        Patch(
            color=KIND_COLORS[k],
            label={"analytic": "analytic law", "external": "external controller", "rl": "RL policy"}[k],
        )
        for k in shown
    ]
    if any(not r["complete"] for t in tracks for r in ranked(agg, t)):
        handles.append(Patch(color="none", label="* partial: not every scenario of the track applies"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9, frameon=False)
    fig.suptitle(
        f"Each track's entries ranked by the geometric mean of the worst follower's RMS position error "
        f"(bars: 95 % CI; a failed episode counts {FAILED_RMS:g} m, the dotted line)",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    save_figure(fig, out / "leaderboard.png")
    plt.close(fig)
    files.append("leaderboard.png")
    curves = track_curves(results)
    for t in tracks:
        scen = next(r["scenario"] for r in results if r["track"] == t)
        top = list(dict.fromkeys([r["entry"] for r in ranked(agg, t)[:4]] + list(show)))  # + the --show entries
        fig, ax = plt.subplots(figsize=(6.5, 4.5), dpi=110)
        for e in top:
            c = curves.get((e, scen))
            if c:
                ax.semilogy(c["t"], np.maximum(c["position_error"], 1e-6), label=e)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("worst-follower position error, mean over episodes (m)")
        ax.set_title(f"{t}: top entries on {scen}", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        save_figure(fig, out / f"curves_{t}.png")
        plt.close(fig)
        files.append(f"curves_{t}.png")
    return files


def episodes_csv(rows: list[dict]) -> str:
    keys = ["entry", "kind", "track", "scenario", "seed", "train_seed", *METRICS, "score", "steps", "reason"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore")
    w.writeheader()
    for r in sorted(rows, key=lambda r: (r["entry"], r["scenario"], r.get("train_seed") or 0, r["seed"])):
        w.writerow(r)
    return buf.getvalue()


def read_page(folder) -> tuple[list[JobResult], dict]:
    """A written leaderboard page as (job results :func:`benchmark.aggregate.aggregate` reads, its
    leaderboard.json): the rows of ``episodes.json`` with each residual's base. A page of another
    suite version (other episodes) is refused by name."""
    import json

    from bearing_env.version import SUITE_VERSION

    from .aggregate import results_of

    folder = Path(folder)
    try:
        board = json.loads((folder / "leaderboard.json").read_text())
        rows = json.loads((folder / "episodes.json").read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{folder}: not a leaderboard page (leaderboard.json and episodes.json): {e}") from None
    version = (board.get("meta", {}).get("versions") or {}).get("suite")
    if version != SUITE_VERSION:
        raise ValueError(
            f"{folder}: its episodes are suite version {version}, this code's are {SUITE_VERSION}: "
            "regenerate it (make leaderboard-docs)"
        )
    results = results_of(rows, board.get("residuals", {}))
    curves = board.get("curves", {})
    for res in results:  # the plotted curves (each track's first scenario) come back with their results
        res["curve"] = curves.get(f"{res['entry']}|{res['scenario']}")
    return results, board


def write_report(
    out: Path, agg: dict, results: list[JobResult], meta: dict, cards: dict, replays: list[dict] = ()
) -> tuple[str, list[str]]:
    """Write leaderboard.md / .json / .html, episodes.csv / .json, the plots and a manifest into ``out``
    (a staged folder); returns the markdown and the plot files. ``replays``: the episodes the HTML page
    replays (benchmark.evaluate.replay_record's, of benchmark.html.replay_jobs); the entries of ``meta["show"]``
    are drawn in every track's curves too."""
    from .html import html_page

    md = markdown(agg, meta, cards)
    files = plots(agg, results, out, meta.get("show", ()))
    write_text(out / "leaderboard.html", html_page(agg, meta, files, list(replays)))
    write_text(out / "episodes.csv", episodes_csv(agg["episodes"]))
    write_json(out / "episodes.json", agg["episodes"])
    write_json(
        out / "leaderboard.json",
        {
            "meta": meta,
            "scenarios": cards,
            "references": agg["references"],
            "per_track": keyed(agg["per_track"]),
            "per_scenario": keyed(agg["per_scenario"]),
            "pairs": agg["pairs"],
            "versus_best_analytic": agg.get("versus_best_analytic", {}),
            "shift_drop": agg.get("shift_drop", {}),
            "step_check": agg.get("step_check", {}),
            "single_episode": agg["single_episode"],
            "centralised": agg["centralised"],
            "isolation": agg.get("isolation", {}),
            "residuals": agg.get("residuals", {}),
            "curves": keyed(track_curves(results)),
            "verdicts": agg.get("verdicts", {}),
            "private_draw": agg.get("private_draw"),
        },
    )
    write_text(out / "leaderboard.md", md + "\n" + "\n".join(f"![{f}]({f})" for f in files) + "\n")
    write_manifest(out, command=meta["command"], suite=meta["suite"], code_version=meta.get("code_version"))
    return md, files


__all__ = ["episodes_csv", "markdown", "plots", "read_page", "track_curves", "tuning_summary", "write_report"]

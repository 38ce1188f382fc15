"""Numbers quoted in the docs, each tied to the file it comes from: a regenerated source that moves a
number fails here until the sentence is rewritten (the quoted text is searched for, formatted from the
source)."""

import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = ROOT / "agents" / "checkpoints"


def _doc(name: str) -> str:
    return " ".join((ROOT / name).read_text().split())  # line breaks as spaces


def _config(entry: str, d: int) -> dict:
    return json.loads((CHECKPOINTS / entry / f"d{d}_seed0.json").read_text())


def _thousands(n: int) -> str:
    return f"{n:,}".replace(",", " ")


def test_the_ppo_iteration_sizes_quoted_in_docs_rl_are_the_shipped_configs():
    """docs/rl.md: rows per dimension, steps per PPO iteration and iterations in 3·10^6 steps, from
    the shipped ppo-deepsets sidecars (rows × n_steps)."""
    rows = [_config("ppo-deepsets", d)["rows"] for d in (2, 3)]
    steps = [r * _config("ppo-deepsets", d)["hyperparameters"]["n_steps"] for r, d in zip(rows, (2, 3))]
    iterations = [math.floor(3_000_000 / s) for s in steps]
    text = _doc("docs/rl.md")
    assert f"({rows[0]} rows in 2-D, {rows[1]} in 3-D" in text
    assert f"iteration is {_thousands(steps[0])} / {_thousands(steps[1])} steps" in text
    assert f"3·10^6 steps are {iterations[0]} / {iterations[1]} iterations" in text
    assert f"One world per formation ({rows[1]} rows, {iterations[1]} iterations in 3·10^6 steps)" in text


@pytest.mark.parametrize(
    "entry", ["pd", "pid", "pid-gated", "sampled", "sampled+prior", "smooth+projection", "smooth+projection+prior"]
)
def test_no_tuned_gain_lies_at_the_edge_of_its_box(entry):
    """The fair-box target: every shipped tuning record, per dimension, has no gain in the outer 10 %
    of its box (log scale), recomputed from the gains and the box the record holds."""
    from benchmark.tune import at_edge

    record = json.loads((ROOT / "baselines" / "tuned" / f"{entry}.json").read_text())
    space = {k: tuple(v) for k, v in record["space"].items()}
    for d, r in record["dimensions"].items():
        assert at_edge(r["gains"], space) == r["at_edge"] == [], (entry, d, r["gains"])
        assert r["plateau"][-1]["trials"] == r["budget"]
        if len(r["plateau"]) > 1 and r["budget"] < 640:  # the last doubling gained < 0.01 decade
            assert r["plateau"][-2]["best_objective"] - r["plateau"][-1]["best_objective"] < 0.01


def test_the_verdicts_under_every_view_quoted_in_docs_rl_are_the_committed_pages():
    """docs/rl.md's verdict list is the committed page's, sentence for sentence (`python -m
    studies.verdicts docs/leaderboard`), and its summary names the tracks where each comparison holds
    under every view."""
    from studies.verdicts import page_verdicts, report

    verdicts = page_verdicts(ROOT / "docs" / "leaderboard")
    doc = _doc("docs/rl.md")
    for line in report(verdicts).splitlines():
        if not line.startswith("    "):
            assert " ".join(line.split()) in doc, line
    for comparison in ("from scratch", "residual"):
        holding = [t for t, lines in verdicts.items() for v in lines if v["comparison"] == comparison and v["holds"]]
        said = ", ".join(holding[:-1]) + f" and {holding[-1]}" if len(holding) > 1 else "".join(holding) or "no track"
        assert f"{comparison}: it holds under every view on {said}" in doc.lower(), (comparison, said)


def _ordinal(n: int) -> str:
    return f"{n}{'th' if 10 <= n % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(n % 10, 'th')}"


def test_the_ranks_ratios_and_rates_quoted_in_docs_rl_are_the_committed_pages():
    """docs/rl.md's verdict section: ranks, ratios, IQMs and success rates from docs/leaderboard."""
    from benchmark.aggregate import ranked
    from studies.verdicts import page_verdicts

    page = ROOT / "docs" / "leaderboard"
    board = json.loads((page / "leaderboard.json").read_text())
    doc = _doc("docs/rl.md")
    tracks = ("nominal", "stress", "generalisation", "adaptation", "shift")
    order = {t: [v["entry"] for v in ranked(board, t) if v["complete"]] for t in tracks}

    def rank(e, t):
        return _ordinal(order[t].index(e) + 1)

    e = "rl:ppo-integral"
    assert (
        f"`{e}` ranks {rank(e, 'nominal')} of {len(order['nominal'])} on the nominal track, "
        f"{rank(e, 'stress')} on stress, {rank(e, 'generalisation')} of {len(order['generalisation'])} on "
        f"generalisation, {rank(e, 'adaptation')} on adaptation and {rank(e, 'shift')} on shift"
    ) in doc
    assert all(board["per_track"][f"{e}|{t}"]["failure_rate"] == 0 for t in tracks)
    e = "rl:ppo-deepsets"
    assert f"`{e}` " + ", ".join(rank(e, t) for t in tracks[:-1]) + f" and {rank(e, 'shift')}." in doc
    marl = (
        f"`rl:ippo` {rank('rl:ippo', 'nominal')} and `rl:mappo` {rank('rl:mappo', 'nominal')} of "
        f"{len(order['nominal'])} on the nominal track, {rank('rl:ippo', 'stress')} and "
        f"{rank('rl:mappo', 'stress')} of {len(order['stress'])} on the stress track"
    )
    assert marl in doc
    assert all(
        order[t].index("zero") < order[t].index(m) for t in ("nominal", "stress") for m in ("rl:ippo", "rl:mappo")
    )
    verdicts = {(t, v["comparison"]): v for t, lines in page_verdicts(page).items() for v in lines}
    held = sorted(
        v["views"]["metric"]["estimate"] for (t, c), v in verdicts.items() if c == "from scratch" and v["holds"]
    )
    assert f"ahead by ×{held[0]:.2f} to ×{held[-1]:.2f}" in doc
    stress = verdicts[("stress", "from scratch")]["views"]
    lo, hi = stress["steady state"]["ci"]
    assert (
        f"failure rate ({100 * stress['failure rate']['estimate']:.0f} points".replace("-", "−") in doc
        and f"steady state (×{stress['steady state']['estimate']:.2f}, CI {lo:.2f}–{hi:.2f})" in doc
    )
    shift = {x: board["per_track"][f"{x}|shift"]["success_rate"][0] for x in ("pid-gated-tuned", "rl:ppo-integral")}
    assert (
        f"`pid-gated-tuned` settles on {100 * shift['pid-gated-tuned']:.0f} % of shift episodes, "
        f"`rl:ppo-integral` on {100 * shift['rl:ppo-integral']:.0f} %"
    ) in doc
    iqm = {
        x: board["per_track"][f"{x}|generalisation"]["rms_position_error_iqm"][0]
        for x in ("rl:ppo-integral", "rl:ppo-deepsets", order["generalisation"][0])
    }
    assert (
        f"{iqm['rl:ppo-integral']:.3f} m (`rl:ppo-integral`) and {iqm['rl:ppo-deepsets']:.3f} m "
        f"(`rl:ppo-deepsets`), against {iqm[order['generalisation'][0]]:.3f} m for "
        f"`{order['generalisation'][0]}`"
    ) in doc
    cards, rows = board["scenarios"], json.loads((page / "episodes.json").read_text())

    def success(entry, d):
        mine = [
            r["success"]
            for r in rows
            if r["entry"] == entry and r["track"] == "generalisation" and cards[r["scenario"]]["d"] == d
        ]
        return f"{100 * sum(mine) / len(mine):.0f} %"

    assert (
        f"succeeds on {success('rl:ppo-integral', 2)} of the 2-D and {success('rl:ppo-integral', 3)} of the 3-D"
    ) in doc
    assert f"on {success('rl:ppo-deepsets', 2)} and {success('rl:ppo-deepsets', 3)}." in doc
    iqm = {
        k: board["per_scenario"][k]["rms_position_error_iqm"][0]
        for k in ("rl:residual-pd|noise_3deg", "pd-tuned|noise_3deg", "pd-tuned|gen3d", "rl:residual-pd|gen3d")
    }
    assert (
        f"better than `pd-tuned` there ({iqm['rl:residual-pd|noise_3deg']:.3f} vs {iqm['pd-tuned|noise_3deg']:.3f} m"
    ) in doc
    assert f"`gen3d` {iqm['rl:residual-pd|gen3d']:.3f} m against {iqm['pd-tuned|gen3d']:.3f} m for `pd-tuned`" in doc


def test_the_rank_stability_quoted_in_docs_rl_is_the_committed_pages():
    """docs/rl.md's stability paragraph: the second draw's and the confirmation set's Spearman per track, the
    second draw's nominal leaders and its flips, from docs/stability and docs/confirm."""
    doc = _doc("docs/rl.md")
    st = json.loads((ROOT / "docs" / "stability" / "stability.json").read_text())["tracks"]
    cf = json.loads((ROOT / "docs" / "confirm" / "confirmation.json").read_text())["tracks"]
    top = {t: f"{st[t]['spearman_top']:.2f}" for t in st}
    assert (
        f"Spearman of {top['generalisation']} on generalisation, {top['adaptation']} on adaptation and "
        f"{top['shift']} on shift, {top['stress']} on stress and {top['nominal']} on nominal"
    ) in doc
    assert (
        not st["nominal"]["flips"]
        and (f"(`{st['nominal']['second'][0]}` first there, `{st['nominal']['second'][1]}` second)") in doc
    )
    assert (
        f"(Spearman {cf['generalisation']['spearman_all']:.2f} on generalisation, "
        f"{cf['adaptation']['spearman_all']:.2f} on adaptation, {cf['shift']['spearman_all']:.2f} on shift)"
    ) in doc


def test_the_leaderboards_time_in_the_readme_is_the_committed_pages():
    """The README's "about N min" for make leaderboard bounds the committed page's own wall time."""
    import re

    readme = _doc("README.md")
    minutes = int(re.search(r"runs the default suite \(about (\d+) min on 2 cores", readme).group(1))
    meta = json.loads((ROOT / "docs" / "leaderboard" / "leaderboard.json").read_text())["meta"]
    assert meta["wall_time_s"] <= 60 * minutes and meta["machine"]["cores"] == 2

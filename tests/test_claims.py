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


@pytest.mark.parametrize("entry", ["pd", "pid", "pid-gated", "sampled", "sampled+prior", "smooth+projection",
                                   "smooth+projection+prior"])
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


@pytest.mark.integration  # re-aggregates the committed page (about 10 s)
def test_the_verdicts_under_every_view_quoted_in_docs_rl_are_the_committed_pages():
    """docs/rl.md's verdict paragraph: the committed page's episodes, aggregated again (its residual
    entries told apart by their checkpoints' base), give the quoted ratios, points and reversing views."""
    from benchmark.aggregate import aggregate, results_of
    from benchmark.views import text

    page = ROOT / "docs" / "leaderboard"
    rows = json.loads((page / "episodes.json").read_text())
    board = json.loads((page / "leaderboard.json").read_text())
    residuals = {}
    for e in {r["entry"] for r in rows if r["kind"] == "rl"}:
        configs = [json.loads(f.read_text()) for f in (CHECKPOINTS / e.removeprefix("rl:")).glob("d*_seed*.json")]
        if any(c.get("base") for c in configs):
            residuals[e] = {"base": next(c["base"] for c in configs if c.get("base"))}
    agg = aggregate(results_of(rows, board.get("residuals") or residuals), single_episode=board["single_episode"])
    verdicts = {(t, line["comparison"]): line for t, lines in agg["verdicts"].items() for line in lines}
    doc = _doc("docs/rl.md")
    def holding(comparison):
        return {t for (t, c), line in verdicts.items() if c == comparison and line["holds"]}

    assert holding("from scratch") == {"adaptation", "generalisation", "stress"}
    assert holding("residual") == {"adaptation", "nominal", "stress"}
    assert ("the from-scratch verdicts hold under every view on generalisation, adaptation and stress, the "
            "residual ones on nominal, adaptation and stress") in doc
    gen, sh = verdicts[("generalisation", "residual")], verdicts[("shift", "residual")]
    assert (gen["ahead"], gen["reversed_by"]) == ("analytic", ["success rate", "steady state"])
    assert f"generalisation (×{gen['views']['metric']['estimate']:.2f})" in doc
    assert (sh["ahead"], sh["tied"], sh["views"]["failure rate"]["favours"]) == ("analytic", True, "a")
    assert f"(×{sh['views']['metric']['estimate']:.2f}, tied) but fails less often" in doc
    nominal, shift = verdicts[("nominal", "from scratch")], verdicts[("shift", "from scratch")]
    assert (nominal["entry"], nominal["against"], nominal["tied"]) == ("rl:ppo-deepsets", "pd-tuned", True)
    assert nominal["reversed_by"] == ["failure rate", "success rate"]
    assert f"(`pd-tuned` ahead of `rl:ppo-deepsets`, ×{nominal['views']['metric']['estimate']:.2f}, tied)" in doc
    assert shift["reversed_by"] == ["success rate", "conditional error", "steady state"]
    m, sr = shift["views"]["metric"], shift["views"]["success rate"]
    assert f"\"RL ahead\" (×{m['estimate']:.2f})" in doc and f"({100 * sr['estimate']:.0f} points)" in doc
    for view in ("conditional error", "steady state"):
        assert f"{view} (×{shift['views'][view]['estimate']:.2f})" in doc, view
    assert text("metric", m).startswith("×0.61")

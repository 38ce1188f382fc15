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

"""benchmark.results: a written page as DataFrames, as a user's analysis script reads it."""

import json
from pathlib import Path

import pytest

pd = pytest.importorskip("pandas")

from benchmark import results  # noqa: E402
from benchmark.views import VIEWS  # noqa: E402

PAGE = Path(__file__).resolve().parents[1] / "docs" / "leaderboard"


def test_a_page_loads_as_tidy_episodes_and_aggregate_tables():
    episodes = results.load(PAGE)
    rows = json.loads((PAGE / "episodes.json").read_text())
    assert len(episodes) == len(rows) and {
        "entry",
        "track",
        "scenario",
        "seed",
        "rms_position_error",
        "success",
        "score",
    } <= set(episodes.columns)
    median = episodes.groupby(["track", "entry"]).rms_position_error.median()
    assert median.loc[("nominal", "zero")] > median.loc[("nominal", "pd-tuned")]
    t = results.tables(PAGE)
    board = json.loads((PAGE / "leaderboard.json").read_text())
    v = board["per_track"]["pd-tuned|nominal"]
    row = t["per_track"].loc[("pd-tuned", "nominal")]
    assert (row.objective_mean, row.objective_mean_low, row.objective_mean_high) == tuple(v["objective_mean"])
    assert len(t["pairs"]) == sum(len(ps) for ps in board["pairs"].values())
    lines = [line for ls in board.get("verdicts", {}).values() for line in ls]
    assert len(t["verdicts"]) == len(lines) * len(VIEWS)
    assert t["verdicts"].reverses.sum() == sum(len(line["reversed_by"]) for line in lines)


def test_a_folder_that_is_not_a_page_is_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="no episodes.json"):
        results.load(tmp_path)

"""The studies (not shipped, ``make reproduce`` and friends) still run: the paper's figures."""

import json

import pytest

from studies import reproduce


@pytest.mark.slow
def test_reproduce_quick_writes_every_panel(tmp_path, capsys):
    assert reproduce.main(["--out", str(tmp_path), "--quick"]) == 0
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 16 and "fig1_paper_0.0001s_a_trajectories.png" in pngs
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["certificates"]["paper_case1"]["holds"]
    run = summary["runs"][0]
    assert run["variant"] == "paper" and abs(run["position_error_at_10s"] - 0.2042) < 5e-3
    assert "| fig1 | paper_case1 | paper |" in (tmp_path / "summary.md").read_text()


def test_the_sampled_law_page_reads_the_committed_leaderboard(tmp_path):
    from studies import sampled_law

    assert sampled_law.main(["--out", str(tmp_path)]) == 0
    page = (tmp_path / "results.md").read_text()
    assert "| case2 | nominal |" in page and "| generalisation | " in page and "## Where `sampled-tuned` fails" in page


def test_the_formation_gap_runs_train_and_test_formations_from_the_same_starts():
    """studies.formation_gap: the sets it names are the train members from --offset and the test members
    as far from the first test seed; an entry that settles everywhere scores 1 on both."""
    from studies.formation_gap import run_set

    seen = run_set("sampled+prior-tuned", "gen2d", True, formations=1, episodes=1, offset=3)
    unseen = run_set("sampled+prior-tuned", "gen2d", False, formations=1, episodes=1, offset=3)
    assert seen["names"] == ["gen2d_train@3"] and unseen["names"] == ["gen2d@1000003"]
    assert seen["success"] == [1.0] == unseen["success"] and seen["failures"] == 0 == unseen["failures"]
    assert run_set("zero", "gen2d", False, formations=1, episodes=1)["success"] == [0.0]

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


def test_rl_episodes_count_world_episodes_of_full_length():
    """Every row decides once per step, so ``steps / rows`` decisions per row; each of a part's worlds
    plays one full episode per H_k / Δ of them (Δ: the decision period, else the control period)."""
    from bearing_env import make_scenario
    from studies.rl_report import rl_episodes

    names = ["case2_train", "case1_random_start"]
    built = [make_scenario(n) for n in names]
    rows = 3 * sum(s.n_f for s in built)
    config = {"decision_period": 0.05, "num_worlds": 3, "scenarios": names, "rows": rows, "overrides": {}}
    decisions = 1200
    want = sum(3 * decisions * 0.05 / s.horizon for s in built)
    assert rl_episodes(config)(decisions * rows) == pytest.approx(want)
    assert rl_episodes(dict(config, decision_period=None))(decisions * rows) == pytest.approx(
        sum(3 * decisions * s.control_dt / s.horizon for s in built))

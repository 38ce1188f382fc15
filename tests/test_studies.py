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

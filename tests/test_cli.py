"""The bearing command line: help, outputs, clear errors."""

import json

import pytest

from benchmark.cli import build_parser, main


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("scenarios", "certify", "train", "tune", "leaderboard", "warmup", "rollout"):
        assert cmd in out
    for cmd in ("certify", "train", "leaderboard", "rollout"):
        assert build_parser().parse_args([cmd, "--out", "x"] if cmd != "certify" else [cmd]).command == cmd


def test_certify_prints_the_paper_numbers(capsys, tmp_path):
    assert main(["certify", "--scenario", "paper_case1", "--mu", "0.93", "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert "0.06548" in out and "2.12926" in out and "1.30871" in out and "Theorem 1 holds" in out
    assert json.loads((tmp_path / "c.json").read_text())["holds"] is True


def test_certify_above_mu_bar_says_which_mu_would_do_and_that_one_certifies(capsys):
    """The README's scenario file at the paper's default mu = 0.93 fails Lemma 2 (its mu_bar is lower):
    certify says so and names a mu below mu_bar, at which Theorem 1 holds."""
    import re
    from pathlib import Path

    example = str(Path(__file__).resolve().parent.parent / "examples" / "my_formation.toml")
    assert main(["certify", "--scenario", example]) == 0
    out = capsys.readouterr().out
    assert "does NOT hold" in out
    hint = re.search(r"which Lemma 2 needs; a mu below it, e\.g\. --mu ([0-9.]+)", out).group(1)
    assert main(["certify", "--scenario", example, "--mu", hint]) == 0
    assert "Theorem 1 holds" in capsys.readouterr().out


@pytest.mark.integration  # a fresh process
def test_train_runs_are_the_recipe_with_their_changes_and_flags_override_them():
    """`bearing train --run NAME` asks for RUNS[NAME] (the Makefile's only source), `--out X` alone for
    the recipe, and a flag given beside --run wins."""
    from agents.recipe import RECIPE, RUNS
    from benchmark.cli.train import recipe, train_options

    parse = build_parser().parse_args
    assert recipe(parse(["train", "--out", "x"])) == RECIPE
    assert recipe(parse(["train", "--out", "x", "--run", "residual-pd-d3"])) == RUNS["residual-pd-d3"]
    assert RUNS["residual-pd-d3"].base == "pd-tuned" and RUNS["residual-pd-d3"].suite == "default+3d"
    mine = recipe(parse(["train", "--out", "x", "--run", "residual-pd-d3", "--timesteps", "5000", "--algo", "sac"]))
    assert (mine.timesteps, mine.algo, mine.base) == (5000, "sac", "pd-tuned")
    scenarios, options = train_options(parse(["train", "--out", "x", "--run", "ppo-integral-d2"]))
    assert options["integral"] == "gated" and options["policy"] == "deepsets" and options["decision_period"] == 0.05
    assert scenarios == train_options(parse(["train", "--out", "x"]))[0]  # the default split is the 2-D one
    import subprocess
    import sys
    from pathlib import Path

    listed = subprocess.run(
        [sys.executable, "-S", "-m", "agents.recipe"],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parent.parent,
    ).stdout.split()
    assert listed == list(RUNS)  # what make train runs, with the standard library only


def test_train_formations_sets_the_members_of_each_train_distribution():
    from benchmark.cli.train import train_options

    parse = build_parser().parse_args
    default, _ = train_options(parse(["train", "--out", "x", "--suite", "default+2d+sampled"]))
    more, _ = train_options(parse(["train", "--out", "x", "--suite", "default+2d+sampled", "--formations", "20"]))
    for dist in ("gen2d_train", "adapt2d_train"):
        assert [n for n in default if n.startswith(dist + "@")] == [f"{dist}@{k}" for k in range(16)]
        assert [n for n in more if n.startswith(dist + "@")] == [f"{dist}@{k}" for k in range(20)]
    assert [n for n in more if "@" not in n] == [n for n in default if "@" not in n]  # the fixed scenarios stay


def test_scenarios_refuses_a_tag_no_scenario_has(capsys):
    assert main(["scenarios", "--tags", "test+nonsense"]) == 2
    assert "no scenario has tag(s) ['nonsense']; tags in use:" in capsys.readouterr().err


@pytest.mark.integration  # a pipe between processes
def test_a_reader_that_leaves_early_ends_the_listing_without_an_error():
    """`bearing scenarios | head`: a pipe whose reader has gone (here one that reads nothing: `true` exits
    long before the listing's first line) ends the command quietly, exit 0 and nothing on stderr."""
    import subprocess
    import sys

    cmd = f"{sys.executable} -m benchmark.cli scenarios | true"
    out = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True)
    assert out.stderr == "" and out.returncode == 0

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


def test_train_defaults_are_the_shipped_recipe():
    """`bearing train --out X` asks for exactly what the Makefile's recipe for the shipped 2-D
    entries asks for (same scenarios, same options), so the CLI's defaults cannot drift from it."""
    import re
    import shlex
    from pathlib import Path

    from benchmark.cli.train import train_options

    text = (Path(__file__).resolve().parent.parent / "Makefile").read_text().replace("\\\n", " ")
    words = [w for var in ("RECIPE", "RL", "RL2D") for w in shlex.split(re.search(rf"^{var}\s*:=(.*)$", text, re.M)[1])]
    recipe = [w for w in words if w != "$(RECIPE)"]  # RL := $(RECIPE) ...: the words of both
    timesteps = re.search(r"^RL_ARGS_ppo-deepsets-d2\s*:=.*--timesteps (\d+)", text, re.M).group(1)
    parse = build_parser().parse_args
    shipped = train_options(parse(["train", "--out", "x", *recipe, "--timesteps", timesteps, "--eval-every", "200000"]))
    assert train_options(parse(["train", "--out", "x"])) == shipped


def test_train_formations_sets_the_members_of_each_train_distribution():
    from benchmark.cli.train import train_options

    parse = build_parser().parse_args
    default, _ = train_options(parse(["train", "--out", "x", "--suite", "default+2d+sampled"]))
    more, _ = train_options(parse(["train", "--out", "x", "--suite", "default+2d+sampled", "--formations", "20"]))
    for dist in ("gen2d_train", "adapt2d_train"):
        assert [n for n in default if n.startswith(dist + "@")] == [f"{dist}@{k}" for k in range(16)]
        assert [n for n in more if n.startswith(dist + "@")] == [f"{dist}@{k}" for k in range(20)]
    assert [n for n in more if "@" not in n] == [n for n in default if "@" not in n]  # the fixed scenarios stay

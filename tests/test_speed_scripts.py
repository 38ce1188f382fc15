"""The speed scripts run (their numbers are measured by `make bench`, never asserted here)."""

import re
import runpy
import subprocess
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

SPEED = Path(__file__).resolve().parent.parent / "speed"


def test_bench_train_times_the_env_and_the_update_inside_a_real_training_run():
    """The wrappers must see every VecEnv step and every PPO update of the run (a count of 0 would mean
    the timing missed the method SB3 calls), and the two must leave time for inference. Counts, not
    shares, are asserted: on a loaded machine the env's share of one short rollout fell to 0.5 %."""
    mod = runpy.run_path(str(SPEED / "bench_train.py"))
    r = mod["once"](mod["Config"]("deepsets", "Case 1", None, 8), 2 * 3072)  # two rollouts of 128 steps of 24 rows
    assert r["steps_per_s"] > 0
    assert r["calls"] == {"env": 2 * r["n_steps"], "update": 2}
    assert r["env"] > 0 and r["update"] > 0 and r["env"] + r["update"] < 1


def _module(name):
    """A script of speed/ as a module (they import their helpers, speed/timing.py, as scripts do)."""
    import importlib.util
    import sys

    if str(SPEED) not in sys.path:
        sys.path.insert(0, str(SPEED))
    spec = importlib.util.spec_from_file_location(name, SPEED / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_cold_replaces_only_its_section(tmp_path, monkeypatch):
    """bench_cold times warmup, first, warm and bare leaderboards (in that order) and rewrites the
    marked section of the page; the rest of the page is kept byte for byte."""
    cold = _module("bench_cold")
    times = iter([30.0, 100.0, 80.0, 150.0])
    calls = []
    monkeypatch.setattr(cold, "timed", lambda args, env: calls.append((args[0], env["NUMBA_CACHE_DIR"])) or next(times))
    page = tmp_path / "performance.md"
    page.write_text("# head\n<!-- bench_cold -->\nSTALE\n<!-- /bench_cold -->\ntail\n")
    cold.main(["--out", str(page)])
    text = page.read_text()
    assert text.startswith("# head\n<!-- bench_cold -->") and text.endswith("<!-- /bench_cold -->\ntail\n")
    assert "STALE" not in text and "**1.25×**" in text and "1.88×" in text
    assert [c[0] for c in calls] == ["warmup", "leaderboard", "leaderboard", "leaderboard"]
    assert calls[0][1] == calls[1][1] == calls[2][1] != calls[3][1]  # the bare run starts from an empty cache


def test_profile_step_gives_a_row_per_case_and_the_law_share():
    """speed/profile_step.py's table: a row per follower model with all eight cells, and the faithful
    run's line (the law's share is the paper's law's step minus the zero law's)."""
    prof = _module("profile_step")
    lines = prof.table(1)
    rows = [x for x in lines if x.startswith("| ") and "µs" in x]
    assert [r.split(" | ")[0][2:] for r in rows] == list(prof.CASES)
    assert all(len(r.strip("|").split("|")) == 8 for r in rows)
    assert lines[-1].startswith("Faithful Case 1") and "the law is" in lines[-1]


@pytest.mark.slow
def test_bench_rl_eval_times_each_entry_and_the_torch_path(monkeypatch):
    """One row per scenario: every entry's job time, its ratio to pd-tuned, and the RL entries on the
    torch path (the evaluation before agents.compiled); then the multi-agent actors fused and step by step, and
    the network's time and its tanh's share."""
    bench = _module("bench_rl_eval")
    monkeypatch.setattr(bench, "SCENARIOS", ("case2",))
    monkeypatch.setattr(bench, "ENTRIES", ("pd-tuned", "rl:ppo-deepsets"))
    monkeypatch.setattr(bench, "SEEDS", (0,))
    lines = bench.table(1)
    assert (lines[0], lines[-1]) == bench.MARK
    row = next(x for x in lines if x.startswith("| case2 |"))
    cells = row.strip("|").split("|")
    assert len(cells) == 4 and cells[2].strip().endswith("× per checkpoint)") and "ppo-deepsets" in cells[3]
    assert lines[-2].startswith("The network per follower-decision") and "640 tanh" in lines[-2]
    marl = lines[-4]  # the multi-agent actors fused and step by step, beside pd-tuned
    assert marl.startswith("The multi-agent actors") and all(f"`{e}`" in marl for e in bench.MARL)
    assert marl.count("step by step") == len(bench.MARL)
    quick = bench.table(1, before=False)  # the quick bench: the current paths only
    row = next(x for x in quick if x.startswith("| case2 |"))
    assert len(row.strip("|").split("|")) == 3 and not any(x.startswith("The multi-agent") for x in quick)


def test_bench_rl_eval_replaces_only_its_section(tmp_path, monkeypatch):
    """--out rewrites the rl_eval section of the page and keeps the rest byte for byte; a page without the
    section is refused before anything is timed."""
    bench = _module("bench_rl_eval")
    monkeypatch.setattr(bench, "table", lambda repeats: [bench.MARK[0], f"NEW {repeats}", bench.MARK[1]])
    page = tmp_path / "performance.md"
    page.write_text(f"# head\n{bench.MARK[0]}\nSTALE\n{bench.MARK[1]}\ntail\n")
    bench.main(["--out", str(page), "--repeats", "2"])
    assert page.read_text() == f"# head\n{bench.MARK[0]}\nNEW 2\n{bench.MARK[1]}\ntail\n"
    page.write_text("# no section\n")
    with pytest.raises(SystemExit, match="no rl_eval section"):
        bench.main(["--out", str(page)])
    assert page.read_text() == "# no section\n"


def test_bench_env_writes_what_it_has_when_interrupted(tmp_path, monkeypatch):
    """make bench writes the page after every section: a run stopped by Ctrl-C leaves the sections it
    finished, the others marked not measured, and says the page is partial and how long each section took."""
    bench = _module("bench_env")

    def measure(args, sections):
        sections["faithful"] = ["| path | wall time | vs the limit |", "|---|---|---|", "| fused | 1.00 s | 1 |"]
        bench._write(args, sections, done=False, took={"batched": 98.4, "faithful": 12.6})
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "_measure", measure)
    page = tmp_path / "performance.md"
    committed = (SPEED.parent / "docs" / "performance.md").read_text()
    page.write_text(committed)
    assert bench.main(["--out", str(page), "--skip-peers"]) == 130
    text = page.read_text()
    assert "| fused | 1.00 s | 1 |" in text and "**Partial page**" in text
    assert "section in this run: batched 98 s, faithful 13 s; 111 s in all." in text
    assert text.count(bench.NOT_MEASURED) == len(bench.SECTIONS) - 2  # all but the head and faithful
    # the prose is the page's own: outside the marked sections nothing changed
    outside = lambda t: re.sub(r"<!-- (\w+) -->.*?<!-- /\1 -->", "", t, flags=re.S)  # noqa: E731
    assert outside(text) == outside(committed) and "bench_cold" in text
    page.write_text("# a page without the sections\n")
    with pytest.raises(SystemExit, match="no head section"):
        bench.main(["--out", str(page), "--skip-peers"])


def test_bench_env_quick_writes_a_page_of_its_own(tmp_path, monkeypatch):
    """make bench (--quick) writes its sections into a page of their own, each under its heading,
    whatever docs/performance.md holds; a section it did not reach says so."""
    bench = _module("bench_env")

    def measure(args, sections):
        sections["faithful"] = ["| path | wall time | vs the limit |", "|---|---|---|", "| fused | 1.00 s | 1 |"]
        bench._write(args, sections, done=False, took={"faithful": 12.6})
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "_measure", measure)
    page = tmp_path / "bench" / "quick.md"
    assert bench.main(["--quick", "--out", str(page), "--skip-peers"]) == 130
    text = page.read_text()
    assert text.startswith("# Quick bench") and "--quick --out" in text and "**Partial page**" in text
    assert "## The faithful rollout against its hand-fused limit\n\n| path |" in text
    assert text.count(bench.NOT_MEASURED) == len(bench.QUICK) - 1 and "Training" not in text


def test_time_to_competence_reads_both_curve_layouts_and_refuses_another_split(tmp_path):
    """A `bearing train --seeds` folder and docs/rl's flat copies give the same curves; the minutes are
    those of the first evaluation at or below the target; runs on other train scenarios are refused."""
    import json

    ttc = _module("time_to_competence")
    text = "objective,timesteps,wall_time_s\n1.0,0,6\n-0.5,100,60\n-1.2,200,120\n-0.9,300,180\n"
    (tmp_path / "run" / "seed_0").mkdir(parents=True)
    (tmp_path / "run" / "seed_0" / "learning_curve.csv").write_text(text)
    (tmp_path / "flat").mkdir()
    (tmp_path / "flat" / "run_seed_0_learning_curve.csv").write_text(text)
    a, b = ttc.curves(tmp_path / "run"), ttc.curves(tmp_path / "flat" / "run")
    assert a == b and len(a) == 1 and len(a[0]) == 4
    assert ttc.minutes_to(a[0], -1.0) == 2.0 and ttc.minutes_to(a[0], -0.5) == 1.0 and ttc.minutes_to(a[0], -2) is None
    (tmp_path / "run" / "seed_0" / "best.json").write_text(json.dumps({"scenarios": ["case2_train"]}))
    (tmp_path / "before.json").write_text(json.dumps({"scenarios": ["case2_train"]}))
    assert ttc.train_scenarios(tmp_path / "before.json", tmp_path / "run") == ["case2_train"]
    (tmp_path / "before.json").write_text(json.dumps({"scenarios": ["case1_random_start"]}))
    with pytest.raises(SystemExit, match="not the same recipe"):
        ttc.train_scenarios(tmp_path / "before.json", tmp_path / "run")
    with pytest.raises(SystemExit, match="no training run under"):
        ttc.train_scenarios(tmp_path / "before.json", tmp_path / "flat")


def test_time_to_competence_reruns_the_split_of_its_curves_before(tmp_path):
    """`make time-to-competence` trains on the scenarios and worlds of the kept curves' configs
    (speed/ttc_before/, read by ``--train-args``), so the figure compares one recipe on one split."""
    import os
    import shlex

    from bearing_env.io import load_json
    from benchmark.cli import build_parser

    ttc = _module("time_to_competence")
    for d in (2, 3):
        run = f"ppo-deepsets-d{d}"
        config = load_json(SPEED / "ttc_before" / f"{run}_config.json", what="config")
        make = subprocess.run(
            ["make", "--no-print-directory", "-n", f"OUT={tmp_path}", f"{tmp_path}/ttc/{run}/seeds.json"],
            cwd=SPEED.parent,
            env={k: v for k, v in os.environ.items() if not k.startswith(("MAKE", "MFLAGS"))},  # not make test's
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        line = shlex.split(make.replace("\\\n", " "))
        args = build_parser().parse_args(line[line.index("train") :])
        assert args.scenario == config["scenarios"] and args.num_worlds == config["num_worlds"]
        assert len(ttc.curves(SPEED / "ttc_before" / run)) == 3
    with pytest.raises(SystemExit):
        ttc.main(["--train-args", "ppo-deepsets-d4"])


@pytest.mark.slow  # compiles the inlined driver cold (~40 s)
def test_step_call_compiles_both_drivers_and_gives_a_ratio_per_case(capsys, monkeypatch):
    """speed/step_call.py: both drivers run the same episodes (the same final positions), each is
    compiled in the process, and the table has a paired ratio per case."""
    import numpy as np

    mod = _module("step_call")
    final = [mod.timed_rollout(driver, "gen3d@1000000", 1, 50)[1].p[-1] for driver in (mod.called, mod.inlined)]
    np.testing.assert_array_equal(*final)
    monkeypatch.setattr(mod, "CASES", (("gen3d@1000000", 1, 50), ("case2", 4, 50)))  # short: the table's shape
    mod.main(["--repeats", "2"])
    out = capsys.readouterr().out
    assert out.count("compile ") == 2
    rows = [x for x in out.splitlines() if x.startswith("| ") and x[2].isalpha() and "scenario" not in x]
    assert [r.split(" | ")[0][2:] for r in rows] == [c[0] for c in mod.CASES]


@pytest.mark.slow  # compiles the before-law and its driver in the process (~15 s)
def test_sgn_padding_runs_the_same_episodes_with_both_laws_and_gives_a_ratio_per_case(capsys, monkeypatch):
    """speed/sgn_padding.py: the before-law (tanh on every component) and the shipped one run the same
    episodes, and the table has a paired ratio per case."""
    import numpy as np

    mod = _module("sgn_padding")
    final = [mod.timed_rollout(d, "sampled-tuned", "case2", 2, 50)[1].p[-1] for d in (None, mod.before)]
    np.testing.assert_array_equal(*final)
    cases = (("sampled-tuned", "case2", 4, 50), ("smooth+projection-tuned", "smoke_case1", 2, 30))  # short
    monkeypatch.setattr(mod, "CASES", cases)
    mod.main(["--repeats", "2"])
    out = capsys.readouterr().out.splitlines()
    rows = [x for x in out if x.startswith("| ") and "entry" not in x and "---" not in x]
    assert [tuple(r.split(" | ")[:2]) for r in rows] == [("| " + c[0], c[1]) for c in mod.CASES]


def test_the_time_to_competence_table_is_its_curves_and_the_performance_page_says_what_it_shows():
    """docs/time_to_competence.md (make time-to-competence) against the committed curves it was drawn from,
    and docs/performance.md's summary of it: no seed reaches pd-tuned's validation objective; every 3-D
    seed of rl:ppo-integral and four 2-D ones reach its success, rl:ppo-deepsets' none."""
    ttc = _module("time_to_competence")
    docs = SPEED.parent / "docs"
    rows = [r.split("|")[1:-1] for r in (docs / "time_to_competence.md").read_text().splitlines() if r.startswith("| ")]
    rows = [[c.strip() for c in r] for r in rows[1:]]  # past the header
    assert len(rows) == 2 * 2 * 5
    for dim, entry, seed, to_obj, _, _, best, final, _ in rows:
        curve = ttc.curves(docs / "rl" / f"{entry[3:]}-d{dim[0]}")[int(seed)]
        assert float(best) == round(min(r["objective"] for r in curve), 3)
        assert final == f"{curve[-1]['success_rate']:.0%}" and to_obj == "never"
    reached: dict = {}
    for dim, entry, *_, to_success, _, _, _ in rows:
        reached[dim, entry] = reached.get((dim, entry), 0) + (to_success != "never")
    assert reached == {
        ("2-D", "rl:ppo-deepsets"): 0,
        ("2-D", "rl:ppo-integral"): 4,
        ("3-D", "rl:ppo-deepsets"): 0,
        ("3-D", "rl:ppo-integral"): 5,
    }
    page = (docs / "performance.md").read_text()
    assert "neither entry reaches `pd-tuned`'s\nvalidation objective" in page and "four 2-D seeds of five" in page

"""Metrics with known answers, statistics that cover, a deterministic evaluation, a whole run."""

import json

import numpy as np
import pytest

from bearing_env.io import MARKER
from bearing_env.registry import SCENARIOS, TRACKS, make_scenario, suite
from bearing_env.rollout import Rollout
from benchmark import aggregate as stats
from benchmark import entries, execute, views
from benchmark import evaluate as metrics
from benchmark.entries import Entry
from benchmark.jobs import jobs_for
from benchmark.leaderboard import leaderboard


def test_settling_time_and_rms_on_known_signals():
    t = np.arange(11) * 0.1
    err = np.array([1.0, 0.5, 0.2, 0.04, 0.06, 0.03, 0.02, 0.01, 0.0, 0.0, 0.0])[:, None]
    assert metrics.settling_time(t, err, 0.05)[0] == pytest.approx(0.5)  # stays below from t = 0.5
    assert metrics.settling_time(t, np.ones((11, 1)), 0.05)[0] == np.inf  # never settles
    assert metrics.settling_time(t, np.zeros((11, 1)), 0.05)[0] == 0.0  # settled from the start
    assert metrics.rms(np.array([3.0, 4.0, 0.0, 0.0]))[()] == pytest.approx(2.5)


def test_episode_metrics_on_a_hand_made_rollout():
    T, B, n_f = 5, 2, 2
    t = np.arange(T) * 1.0
    pos = np.zeros((T, B, n_f))
    pos[:, 0, 0] = [1.0, 0.5, 0.01, 0.01, 0.01]
    pos[:, 1, 1] = [2.0, 2.0, 2.0, 2.0, 2.0]
    r = Rollout(
        t=t,
        p=np.zeros((T, B, 3, 2)),
        target=np.zeros((T, B, 3, 2)),
        position_error=pos,
        velocity_error=np.zeros((T, B, n_f)),
        bearing_error=np.zeros((T, B, n_f)),
        u=np.zeros((T, B, n_f, 2)),
        min_distance=np.ones((T, B)),
        effort=np.array([[1.0, 3.0], [0, 0]]),
        chattering=np.zeros((B, n_f)),
        steps=np.array([4, 4]),
        reason=np.array(["horizon", "collision"]),
    )
    m0, m1 = metrics.episode_metrics(r)
    assert m0["rms_position_error"] == pytest.approx(np.sqrt(np.mean(np.square(pos[:, 0, 0]))))
    assert m0["settling_time"] == 2.0 and m0["success"] and m0["control_effort"] == 2.0
    assert m1["settling_time"] == np.inf and m1["collided"] and not m1["success"]


def test_bootstrap_ci_covers_the_true_mean_at_about_the_nominal_rate():
    rng = np.random.default_rng(0)
    hits = 0
    trials = 200
    for k in range(trials):
        x = rng.lognormal(0.0, 0.5, size=40)
        _, lo, hi = stats.bootstrap_ci(x, seed=k)
        hits += lo <= np.exp(0.125) <= hi  # the lognormal's mean
    assert 0.88 <= hits / trials <= 0.99


def test_iqm_success_interval_and_score():
    assert stats.iqm(np.array([0, 1, 2, 3, 4, 5, 6, 100.0])) == pytest.approx(3.5)
    rate, lo, hi = stats.success_ci(7, 10)
    assert rate == 0.7 and lo < 0.7 < hi and 0.3 < lo and hi < 0.95
    s = stats.normalised_score(np.array([1.0, 0.01, 0.1, 0.01]), 1.0, 0.01, np.array([0, 0, 0, 1], bool))
    np.testing.assert_allclose(s, [0.0, 1.0, 0.5, 0.0])
    # a best entry that barely beats zero does not blow the scale up: one decade is the unit
    np.testing.assert_allclose(stats.normalised_score(np.array([0.1]), 1.0, 0.9, np.array([False])), [1.0])


def test_suite_splits_and_seeds():
    tracks = {e.track for e in suite("default")}
    assert tracks == {"faithful", "nominal", "generalisation", "adaptation", "shift", "stress"}
    assert all(len(e.seeds) >= 10 for e in suite("default"))
    benchmark = [e for e in SCENARIOS if e.track]
    train_seeds = {s for e in benchmark if e.split == "train" for s in e.seeds}
    test_seeds = {s for e in benchmark if e.split == "test" for s in e.seeds}
    assert not train_seeds & test_seeds
    assert not {e.name for e in suite("default", "train")} & {e.name for e in suite("default")}
    assert {e.name for e in suite("quick")} < {e.name for e in suite("default")}
    with pytest.raises(ValueError, match="unknown suite"):
        suite("huge")


def test_every_registered_scenario_builds_with_tags_that_agree():
    """dm_control's suite test: every entry builds, validates, and its dimension/rate tags are true."""
    for e in SCENARIOS:
        s = make_scenario(e.name)
        assert s.name == e.name
        assert f"{s.d}d" in e.tags, e.name
        assert ("faithful" if s.control_dt <= 1e-3 else "sampled") in e.tags, e.name
        assert e.track is None or e.track in TRACKS


def test_a_scenario_registered_from_outside_reaches_the_suite():
    from bearing_env import random_formation, register_scenario

    register_scenario(
        "outside_test_formation",
        lambda: random_formation(3, 3, 2, seed=5, horizon=1.0),
        tags=("smoke", "nominal", "test", "2d", "sampled"),
        seeds=(7, 8),
    )
    try:
        assert "outside_test_formation" in [e.name for e in suite("smoke")]
        jobs = jobs_for([Entry("pd", "analytic", "pd")], "smoke")
        job = next(j for j in jobs if j.scenario.name == "outside_test_formation")
        res = metrics.evaluate(job)
        assert [r["seed"] for r in res["rows"]] == [7, 8] and res["track"] == "nominal"
        with pytest.raises(ValueError, match="already registered"):
            register_scenario("outside_test_formation", lambda: None)
    finally:
        SCENARIOS._items.pop("outside_test_formation")


def test_evaluation_is_deterministic():
    job = next(
        j for j in jobs_for([Entry("smooth", "analytic", "smooth")], "smoke") if j.scenario.name == "smoke_noise"
    )
    a = metrics.evaluate(job)
    b = metrics.evaluate(job)
    assert a["rows"] == b["rows"] and a["curve"] == b["curve"]


def test_a_jobs_rows_are_episode_rows():
    """evaluate's hand-off is typed: a row has every required key of benchmark.evaluate.EpisodeRow and no key
    it does not declare, a job result none JobResult does not, and the metrics are scoring's METRICS."""
    from typing import get_type_hints

    job = next(j for j in jobs_for([Entry("pd", "analytic", "pd")], "smoke") if j.scenario.name == "smoke_noise")
    res = metrics.evaluate(job)
    declared = set(get_type_hints(metrics.EpisodeRow))
    assert set(metrics.METRICS) <= set(get_type_hints(metrics.EpisodeMetrics)) and set(res) <= set(
        get_type_hints(metrics.JobResult)
    )
    for row in res["rows"]:
        assert metrics.EpisodeRow.__required_keys__ <= set(row) <= declared, set(row) ^ declared


def test_show_draws_and_replays_a_named_entry_on_every_track(tmp_path, monkeypatch):
    """--show ENTRY: the entry's curve on every track's figure and its replay beside each track's winner, on the
    winner's episode; a name that is no entry of the board is refused before any job runs."""
    import re

    keep = ("pd", "smooth", "zero")
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): [Entry(n, "analytic", n) for n in keep])
    monkeypatch.setattr(entries, "rl_entries", lambda *a, **k: [])
    with pytest.raises(ValueError, match="--show nope: not an entry of this board"):
        leaderboard("smoke", tmp_path / "bad", workers=1, progress=False, show=["nope"])
    assert not (tmp_path / "bad").exists()
    res = leaderboard("smoke", tmp_path / "lb", workers=1, progress=False, show=["zero"])
    page = (tmp_path / "lb" / "leaderboard.html").read_text()
    replays = json.loads(re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', page, re.S)[1])
    for t in ("nominal", "stress"):
        mine = [r for r in replays if r["track"] == t]
        assert [r["entry"] for r in mine] == [stats.ranked(res["aggregate"], t)[0]["entry"], "zero"]
        assert mine[0]["seed"] == mine[1]["seed"] and mine[0]["scenario"] == mine[1]["scenario"]
    assert res["meta"]["show"] == ["zero"] and "and zero (<code>--show</code>)" in page


@pytest.mark.slow
def test_parallel_run_equals_serial_run():
    field = [Entry("pd", "analytic", "pd"), Entry("zero", "analytic", "zero")]
    serial = execute.run_jobs(jobs_for(field, "smoke"), workers=1, progress=False)
    parallel = execute.run_jobs(jobs_for(field, "smoke"), workers=2, progress=False)
    assert [r["rows"] for r in serial] == [r["rows"] for r in parallel]


@pytest.mark.slow
def test_tiny_suite_end_to_end(tmp_path, monkeypatch):
    keep = ("smooth+projection", "pd", "zero")
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): [Entry(n, "analytic", n) for n in keep])
    res = leaderboard("smoke", tmp_path, workers=1, progress=False)
    for name in (
        "leaderboard.md",
        "leaderboard.json",
        "episodes.csv",
        "episodes.json",
        "leaderboard.png",
        "curves_nominal.png",
        "curves_stress.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    data = json.loads((tmp_path / "leaderboard.json").read_text())
    assert set(data["per_track"]) >= {"zero|nominal", "pd|stress"}
    rows = json.loads((tmp_path / "episodes.json").read_text())
    runs_2d = sum(c.stem.startswith("d2_") for e in entries.rl_entries() for c in e.checkpoints())  # dD_seedK
    assert len(rows) == (3 + runs_2d) * 2 * 3
    seeds = {int(c.stem.rsplit("seed", 1)[1]) for e in entries.rl_entries() for c in e.checkpoints()}
    assert {r.get("train_seed") for r in rows if r["kind"] == "rl"} == seeds  # every shipped training seed
    page = (tmp_path / "leaderboard.md").read_text()
    assert "| rank | entry |" in page and "formations per distribution" not in page  # the smoke suite has none
    assert [p.name for p in tmp_path.glob(".*")] == [MARKER]  # no temporary files left behind, our marker
    assert res["aggregate"]["per_track"][("zero", "nominal")]["score_iqm"][0] == pytest.approx(0.0, abs=1e-9)
    meta = data["meta"]  # where the time went, and on which CPU
    assert set(meta["job_seconds"]) == set(keep) | {e.name for e in entries.rl_entries()}
    assert all(v > 0 for v in meta["job_seconds"].values())
    assert meta["job_seconds_by_kind"]["rl"] == pytest.approx(
        sum(v for k, v in meta["job_seconds"].items() if k.startswith("rl:")), abs=0.05
    )
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["machine"]["cpu"] == meta["machine"]["cpu"] != "" and manifest["machine"]["cores"] >= 1
    assert f"of {meta['machine']['cpu']}" in (tmp_path / "leaderboard.md").read_text()


def test_runs_that_end_at_different_steps_average_into_one_curve():
    """An entry with several training runs whose episodes end at different steps (one run diverges early)
    gets one mean curve on the longest run's times; it crashed on arrays of unequal length."""
    from dataclasses import dataclass

    from baselines import BearingPD
    from benchmark.jobs import Job

    class Fling:  # full force away from the first neighbour: every world diverges early
        def reset(self, spec, num_worlds, seed=None):
            self.layout = spec.layout

        def act(self, obs, episode_start):
            return -100.0 * self.layout.unpack(obs).g[:, :, 0]

    @dataclass(frozen=True)
    class Runs:  # an entry of two training runs, as an RL folder of two checkpoints is
        name: str = "two-runs"
        kind: str = "analytic"

        def factories(self):
            return [BearingPD, Fling]

    s = make_scenario("smoke_case1", divergence_distance=2.0)
    res = metrics.evaluate(Job(Runs(), s, "nominal", (1, 2)))
    t, err = np.array(res["curve"]["t"]), np.array(res["curve"]["position_error"])
    assert len(t) == len(err) and t[-1] == pytest.approx(s.horizon)
    assert [r["reason"] for r in res["rows"]] == ["horizon", "horizon", "diverged", "diverged"]
    np.testing.assert_allclose(
        metrics.mean_curve(
            [(np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0])), (np.array([0.0, 1.0]), np.array([3.0, 4.0]))]
        )["position_error"],
        [2.0, 3.0, 3.5],
    )


def _results(errors: dict, single=()):
    """Leaderboard results from {entry: {scenario: (seeds, runs) RMS errors}}: what evaluate returns."""
    out = []
    for entry, by_scenario in errors.items():
        for scenario, err in by_scenario.items():
            err = np.asarray(err, dtype=float)
            rows = [
                {
                    "entry": entry,
                    "kind": "rl" if err.shape[1] > 1 else "analytic",
                    "scenario": scenario,
                    "track": "nominal",
                    "seed": s,
                    "train_seed": k if err.shape[1] > 1 else None,
                    "rms_position_error": float(err[s, k]),
                    "final_position_error": float(err[s, k]),
                    "max_position_error_last_half": float(err[s, k]) / 2,
                    "collided": False,
                    "diverged": False,
                    "success": bool(err[s, k] < 0.05),
                    "control_effort": 1.0,
                }
                for s in range(err.shape[0])
                for k in range(err.shape[1])
            ]
            out.append(
                {
                    "entry": entry,
                    "kind": rows[0]["kind"],
                    "scenario": scenario,
                    "track": "nominal",
                    "applicable": True,
                    "rows": rows,
                    "audit": {"decentralised": True},
                }
            )
    return out


def test_every_rl_entry_is_paired_with_the_best_analytic_entry_of_the_track():
    """Not with its neighbour: an RL entry (3 training runs) 20 % worse than the best analytic entry on
    every episode and run has the paired ratio 1.2 against it, whatever ranks in between; the floor
    entry zero is never the reference."""
    rng = np.random.default_rng(4)
    best = {s: 10 ** rng.uniform(-3, -1, (10, 1)) for s in ("s1", "s2")}
    agg = stats.aggregate(
        _results(
            {
                "zero": {s: np.full((10, 1), 1e-6) for s in best},
                "best": best,
                "middle": {s: 1.1 * e for s, e in best.items()},
                "rl": {s: np.repeat(1.2 * e, 3, axis=1) for s, e in best.items()},
            }
        )
    )
    (vs,) = agg["versus_best_analytic"]["nominal"]
    assert (vs["entry"], vs["next"]) == ("rl", "best") and not vs["tied"] and vs["p_better"] == 0.0
    assert vs["ratio"].value == vs["ratio"][0] and vs["ratio"]._fields == ("value", "low", "high")  # an Estimate
    assert vs["ratio"][0] == pytest.approx(1.2) and vs["ratio"][1] == pytest.approx(1.2)
    assert [p["next"] for p in agg["pairs"]["nominal"] if p["entry"] == "middle"] == ["rl"]


def test_a_verdict_holds_under_every_view_when_every_view_agrees():
    """RL 0.8x the best analytic entry on every episode and run, no failures: every ratio view is 0.8,
    P(better) 1, the rates level, and the verdict holds; a residual (its rows name a base) is stated
    on a line of its own."""
    rng = np.random.default_rng(5)
    best = {s: 10 ** rng.uniform(-3, -1, (10, 1)) for s in ("s1", "s2")}
    results = _results(
        {
            "zero": {s: np.ones((10, 1)) for s in best},
            "best": best,
            "rl": {s: np.repeat(0.8 * e, 3, axis=1) for s, e in best.items()},
            "res": {s: np.repeat(0.9 * e, 3, axis=1) for s, e in best.items()},
        }
    )
    for res in results:
        if res["entry"] == "res":
            res["residual_of"] = "best"
    scratch, residual = stats.aggregate(results)["verdicts"]["nominal"]
    assert (scratch["comparison"], scratch["entry"], scratch["against"]) == ("from scratch", "rl", "best")
    assert (residual["comparison"], residual["entry"]) == ("residual", "res")
    assert scratch["holds"] and scratch["reversed_by"] == [] and scratch["ahead"] == "rl" and not scratch["tied"]
    for name in ("metric", "conditional error", "steady state", "failures at 1 m", "failures at 100 m"):
        assert scratch["views"][name]["estimate"] == pytest.approx(0.8), name
    assert scratch["views"]["P(better)"]["estimate"] == 1.0
    assert scratch["views"]["failure rate"]["favours"] == "neither"
    assert "holds under every view" in views.statement(scratch)


def test_a_verdict_carried_by_the_failure_value_is_reversed_by_the_conditional_error():
    """The analytic entry collides on 2 of 20 episodes and is 1.2x better on the rest: the ranking
    metric (failures at 10 m) puts RL ahead, the conditional error (exactly 1.2 on the 18 episodes
    neither failed) and P(better) reverse it; the failure rate agrees; the statement names the views."""
    rng = np.random.default_rng(6)
    best = {s: 10 ** rng.uniform(-3, -1.5, (10, 1)) for s in ("s1", "s2")}
    results = _results(
        {
            "zero": {s: np.ones((10, 1)) for s in best},
            "best": best,
            "rl": {s: np.repeat(1.2 * e, 3, axis=1) for s, e in best.items()},
        }
    )
    for res in results:
        if res["entry"] == "best":
            res["rows"][0] |= {"collided": True, "success": False}
    (line,) = stats.aggregate(results)["verdicts"]["nominal"]
    assert line["ahead"] == "rl" and not line["holds"]
    assert {"conditional error", "P(better)"} <= set(line["reversed_by"]) and "failure rate" not in line["reversed_by"]
    cond = line["views"]["conditional error"]
    assert cond["estimate"] == pytest.approx(1.2) and cond["episodes"] == 18 and cond["ci"][0] == pytest.approx(1.2)
    assert line["views"]["failure rate"]["estimate"] == pytest.approx(-0.1)
    assert "reversed by" in views.statement(line) and "conditional error" in views.statement(line)
    from benchmark.report import _verdict

    table = "\n".join(_verdict([line]))
    assert f"**{views.text('conditional error', cond)}**" in table  # a reversing view in bold
    assert f"| {views.text('failure rate', line['views']['failure rate'])} |" in table  # an agreeing one not
    assert "-10 pts" in table and "×1.20 [1.20, 1.20]" in table


def test_the_aggregate_stage_does_not_change_what_it_receives():
    """aggregate adds each episode's score to copies of the rows: the job results it was given are as
    they were (a second aggregate of the same results gives the same numbers)."""
    import copy

    rng = np.random.default_rng(7)
    results = _results(
        {
            "zero": {"s1": np.ones((6, 1))},
            "a": {"s1": 10 ** rng.uniform(-3, -1, (6, 1))},
            "rl": {"s1": 10 ** rng.uniform(-3, -1, (6, 3))},
        }
    )
    before = copy.deepcopy(results)
    first = stats.aggregate(results)
    assert results == before and all("score" not in r for res in results for r in res["rows"])
    assert stats.aggregate(results)["per_track"] == first["per_track"]


def test_the_scores_do_not_depend_on_the_order_of_the_rows():
    """The normalised score's references are exact means (math.fsum), so the same episodes in another
    order (another CPU's summation order, in effect) give bit-identical scores in episodes.csv."""
    rng = np.random.default_rng(8)
    errors = {"zero": {"s1": 10 ** rng.uniform(-1, 0, (200, 1))}, "a": {"s1": 10 ** rng.uniform(-4, -1, (200, 1))}}
    results = _results(errors)
    shuffled = [dict(res, rows=[res["rows"][k] for k in rng.permutation(len(res["rows"]))]) for res in results]
    scores = [
        {(r["entry"], r["seed"]): r["score"] for r in stats.aggregate(x)["episodes"]} for x in (results, shuffled)
    ]
    assert scores[0] == scores[1]


def test_paired_comparison_sees_a_constant_ratio_that_episode_spread_hides():
    """B is 10 % worse than A on every shared episode while episodes spread over two decades: the
    paired ratio is 1/1.1 with a tight CI, P(A better) = 1, not tied; zero is the floor entry."""
    rng = np.random.default_rng(3)
    base = {s: 10 ** rng.uniform(-3, -1, (10, 1)) for s in ("s1", "s2")}
    agg = stats.aggregate(
        _results({"zero": {s: np.ones((10, 1)) for s in base}, "a": base, "b": {s: 1.1 * e for s, e in base.items()}})
    )
    pair = next(p for p in agg["pairs"]["nominal"] if p["entry"] == "a")
    assert pair["next"] == "b" and not pair["tied"] and pair["p_better"] == 1.0
    assert pair["ratio"][0] == pytest.approx(1 / 1.1) and pair["ratio"][2] - pair["ratio"][1] < 1e-9
    a, b = agg["per_track"][("a", "nominal")]["score_iqm"], agg["per_track"][("b", "nominal")]["score_iqm"]
    assert a[1] < b[2]  # unpaired, their intervals overlap


def test_a_fixed_episode_counts_once_and_training_runs_are_a_second_level():
    errs = {
        "zero": {"fixed": np.ones((10, 1)), "random": np.ones((10, 1))},
        "rl": {"fixed": np.full((10, 3), 0.01), "random": np.tile([[0.001, 0.01, 0.1]], (10, 1))},
    }
    agg = stats.aggregate(_results(errs), single_episode={"fixed"})
    assert agg["per_scenario"][("rl", "fixed")]["episodes"] == 1
    assert agg["per_track"][("rl", "nominal")]["episodes"] == 11
    assert agg["per_track"][("rl", "nominal")]["runs"] == 3
    one = agg["per_scenario"][("rl", "random")]["score_mean"]  # episodes identical: the spread is the runs'
    assert one[1] < one[0] < one[2]
    flat = stats.aggregate(
        _results({"zero": errs["zero"], "rl": {"fixed": errs["rl"]["fixed"], "random": np.full((10, 3), 0.01)}})
    )
    lo_hi = flat["per_scenario"][("rl", "random")]["score_mean"]
    assert lo_hi[1] == lo_hi[2] == lo_hi[0]  # nothing varies: a point


def test_each_entry_states_its_budget_and_its_own_force_bound(tmp_path):
    from baselines import tuned_path
    from benchmark.entries import conditions, rl_entries

    assert conditions(Entry("pd", "analytic", "pd")) == {"budget": "none (default gains)", "force_bound": None}
    record = json.loads(tuned_path("pd").read_text())
    budget = conditions(Entry("pd-tuned", "analytic", "pd-tuned"))["budget"]
    assert set(record["dimensions"]) == {"2", "3"}  # tuned per dimension
    for d, r in record["dimensions"].items():
        assert r["episodes"] == sum(5 if "@" not in n else 1 for n in r["scenarios"])  # 16 formations per distribution
        assert f"{d}-D {r['budget']} trials × {r['episodes']} train episodes" in budget
    assert conditions(Entry("x:y", "external", "x:y"))["budget"].startswith("not stated")
    pytest.importorskip("stable_baselines3")
    rl = {e.name: conditions(e) for e in rl_entries()}
    config = json.loads((entries.CHECKPOINT_DIR / "ppo-deepsets" / "d2_seed0.json").read_text())
    assert rl["rl:ppo-deepsets"]["force_bound"] == config["action_scale"] * config["action_bound"]
    assert rl["rl:residual-pd"]["force_bound"] is None
    from agents.search import shipped

    for name, c in rl.items():
        searches = shipped(name)
        assert ("no hyperparameter search" in c["budget"]) == (not searches)
        assert all(f"{r['budget']['trials']} trials" in c["budget"] for r in searches)
    assert shipped("rl:ppo-deepsets")  # ... but a user's run of the same name is not credited with its search
    import shutil

    mine = tmp_path / "ppo-deepsets"
    mine.mkdir()
    for f in ("d2_seed0.zip", "d2_seed0.json"):
        shutil.copyfile(entries.CHECKPOINT_DIR / "ppo-deepsets" / f, mine / f)
    assert "no hyperparameter search" in conditions(Entry("rl:ppo-deepsets", "rl", str(mine)))["budget"]


def test_the_second_draw_is_disjoint_and_a_reversed_clear_pair_is_a_flip():
    from benchmark.jobs import SECOND_DRAW
    from benchmark.stability import compare

    one = jobs_for([Entry("pd", "analytic", "pd")], "smoke")
    two = jobs_for([Entry("pd", "analytic", "pd")], "smoke", draw=1)
    assert [j.seeds for j in one] == [tuple(s - SECOND_DRAW for s in j.seeds) for j in two]
    assert not {s for j in one for s in j.seeds} & {s for j in two for s in j.seeds}
    rng = np.random.default_rng(0)
    base = {s: 10 ** rng.uniform(-3, -1, (10, 1)) for s in ("s1", "s2")}

    def board(scale_b):
        return stats.aggregate(
            _results(
                {
                    "zero": {s: np.ones((10, 1)) for s in base},
                    "a": base,
                    "b": {s: scale_b * e for s, e in base.items()},
                    "c": {s: 3.0 * e for s, e in base.items()},
                }
            )
        )

    same = compare(board(1.5), board(1.4))["nominal"]
    assert same["spearman_top"] == pytest.approx(1.0) and same["flips"] == []
    flipped = compare(board(1.5), board(0.5))["nominal"]  # b now beats a, which the first draw had clearly ahead
    assert [(f["entry"], f["next"]) for f in flipped["flips"]] == [("a", "b")] and flipped["flips"][0]["ratio"][2] < 1
    assert flipped["spearman_top"] < 1.0


@pytest.mark.slow
def test_stability_runs_both_draws_and_writes_its_page(tmp_path, capsys, monkeypatch):
    from benchmark.cli import main

    keep = ("smooth+projection", "pd", "pid", "zero")
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): [Entry(n, "analytic", n) for n in keep])
    monkeypatch.setattr(entries, "rl_entries", lambda *a, **k: [])
    argv = ["stability", "--suite", "smoke", "--workers", "1", "--no-progress", "--out", str(tmp_path / "st")]
    assert main(argv) == 0
    data = json.loads((tmp_path / "st" / "stability.json").read_text())
    assert set(data["tracks"]) == {"nominal", "stress"} and all(
        -1 <= v["spearman_top"] <= 1 for v in data["tracks"].values()
    )
    assert "| nominal |" in (tmp_path / "st" / "stability.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["st"]  # no shards left after a complete run


@pytest.mark.slow
def test_stability_takes_its_first_draw_from_a_page(tmp_path, monkeypatch):
    """`bearing stability --first PAGE`: the page's episodes are the first draw (the same ranking the
    page has), only the second draw's jobs run; a page of another suite version is refused by name."""
    from benchmark import stability as st
    from benchmark.cli import main

    keep = ("smooth+projection", "pd", "pid", "zero")
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): [Entry(n, "analytic", n) for n in keep])
    monkeypatch.setattr(entries, "rl_entries", lambda *a, **k: [])
    lb = leaderboard("smoke", tmp_path / "lb", workers=1, progress=False)
    ran = []
    real = st.run_jobs
    monkeypatch.setattr(st, "run_jobs", lambda jobs, *a, **k: ran.append(len(jobs)) or real(jobs, *a, **k))
    assert (
        main(
            [
                "stability",
                "--suite",
                "smoke",
                "--workers",
                "1",
                "--no-progress",
                "--first",
                str(tmp_path / "lb"),
                "--out",
                str(tmp_path / "st"),
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "st" / "stability.json").read_text())
    assert len(ran) == 1  # the second draw only
    first = [v["entry"] for v in stats.ranked(lb["aggregate"], "nominal") if v["complete"]]
    assert data["tracks"]["nominal"]["first"] == first[:10]
    board = json.loads((tmp_path / "lb" / "leaderboard.json").read_text())
    board["meta"]["versions"]["suite"] = 0
    (tmp_path / "lb" / "leaderboard.json").write_text(json.dumps(board))
    with pytest.raises(ValueError, match="its episodes are suite version 0"):
        st.stability("smoke", tmp_path / "st2", workers=1, progress=False, first=tmp_path / "lb")


def test_a_submission_is_ranked_against_a_page_without_rerunning_it(tmp_path, monkeypatch):
    """`bearing leaderboard --policy X --against PAGE`: only X's jobs and the reproducibility sample run,
    then X's private draw beside the sampled entries; the sample's rows equal the page's bit for bit; X
    is ranked among the page's entries, whose rows are the page's; a page whose rows this code does not
    reproduce is refused, naming the row and metric."""
    from benchmark import leaderboard as lb_module

    keep = ("smooth+projection", "pd", "zero")
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): [Entry(n, "analytic", n) for n in keep])
    monkeypatch.setattr(entries, "rl_entries", lambda *a, **k: [])
    page = leaderboard("smoke", tmp_path / "page", workers=1, progress=False)
    ran = []
    real = lb_module.run_jobs
    monkeypatch.setattr(lb_module, "run_jobs", lambda jobs, *a, **k: ran.append(jobs) or real(jobs, *a, **k))
    res = leaderboard("smoke", tmp_path / "sub", policies=["pid"], workers=1, progress=False, against=tmp_path / "page")
    jobs, hidden, replays = ran  # the public jobs, the private draw: pid (here a plugin's) beside the page's best,
    assert all(j.replay and len(j.seeds) == 1 for j in replays)  # then each track winner's replay
    sample = [j for j in jobs if j.entry.name != "pid"]
    assert "pid" in {j.entry.name for j in hidden} <= {"pid"} | {j.entry.name for j in sample}
    sampled = {(j.entry.name, j.track) for j in sample}  # a page entry runs the private draw where it was sampled
    assert all(j.entry.name == "pid" or (j.entry.name, j.track) in sampled for j in hidden)
    assert {j.track for j in hidden} <= {j.track for j in jobs if j.entry.name == "pid"}
    private = res["aggregate"]["private_draw"]
    assert private and all("pid" in {r["entry"] for r in v["ranking"] if r["gap"]} for v in private.values()), private
    assert sample and {j.entry.name for j in sample} <= {"smooth+projection", "pd"}  # the best analytic per track
    assert len(jobs) - len(sample) == len([j for j in jobs_for([Entry("pid", "analytic", "pid")], "smoke")])
    against = res["meta"]["against"]
    assert against["entries_run"] == ["pid"] and against["reproduced"]["rows"] == sum(len(j.seeds) for j in sample)
    assert {v["entry"] for v in stats.ranked(res["aggregate"], "nominal")} == {"pid", *keep}
    mine = {(r["entry"], r["scenario"], r["seed"]): r[metrics.PRIMARY] for r in res["aggregate"]["episodes"]}
    assert all(
        mine[(r["entry"], r["scenario"], r["seed"])] == r[metrics.PRIMARY] for r in page["aggregate"]["episodes"]
    )
    rows = json.loads((tmp_path / "page" / "episodes.json").read_text())
    first = sample[0]
    hit = next(r for r in rows if r["entry"] == first.entry.name and r["scenario"] == first.label)
    hit["rms_position_error"] *= 1 + 1e-15
    (tmp_path / "page" / "episodes.json").write_text(json.dumps(rows))
    with pytest.raises(
        ValueError,
        match=f"not reproduced: {first.entry.name} on {first.label} seed {hit['seed']}: rms_position_error: page",
    ):
        leaderboard("smoke", tmp_path / "sub2", policies=["pid"], workers=1, progress=False, against=tmp_path / "page")
    assert not (tmp_path / "sub2").exists()


def test_the_ranking_is_the_statistic_its_paired_comparison_tests():
    """b is ten times better than a on 7 of 10 episodes and fails the other 3 (counting 10 m): its score
    IQM (which trims the failures) is higher, yet its geometric-mean error is worse; the ranking follows
    the geometric mean, and the neighbours' paired ratio is exactly the ratio of their ranking metrics."""
    a = np.full((10, 1), 0.01)
    b = np.where(np.arange(10)[:, None] < 7, 0.001, 10.0)
    res = _results({"zero": {"s": np.ones((10, 1))}, "a": {"s": a}, "b": {"s": b}})
    for r in res[2]["rows"][7:]:
        r["diverged"] = True
    agg = stats.aggregate(res)
    track = {v["entry"]: v for v in stats.ranked(agg, "nominal")}
    assert track["b"]["score_iqm"][0] > track["a"]["score_iqm"][0]
    assert [v["entry"] for v in stats.ranked(agg, "nominal")] == ["a", "b", "zero"]
    pair = agg["pairs"]["nominal"][0]
    assert (pair["entry"], pair["next"]) == ("a", "b")
    assert pair["ratio"][0] == pytest.approx(10 ** (track["a"]["objective_mean"][0] - track["b"]["objective_mean"][0]))

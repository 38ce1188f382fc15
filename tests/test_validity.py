"""Benchmark validity: certificates with known answers, distinct episodes, the tuner's fairness,
the parameter prior and integral action."""

from pathlib import Path

import numpy as np
import pytest

import bearing_env
from baselines import AdaptiveBearingLaw, BearingPD, BearingPID
from bearing_env.certify import certified_fraction, certify
from bearing_env.registry import SCENARIOS, make_scenario, register_scenario, suite


def test_certified_fraction_known_answers():
    """Case 1's fixed start is certified (the paper's own check); Case 2's 4 m starts never are."""
    c1 = certified_fraction("paper_case1")
    assert c1.fraction == 1.0 and c1.starts == 1 and not c1.distinct
    c2 = certified_fraction("paper_case2", starts=100)
    assert c2.fraction == 0.0 and c2.starts == 100 and c2.distinct
    near = certified_fraction(make_scenario("paper_case1", p_f0=None, init_radius=0.05), starts=50)
    assert near.fraction == 1.0  # tiny starts around the target are inside Ω_c


def test_prior_enters_the_parameter_term_of_V0():
    s = make_scenario("paper_case1")
    assert certify(s).V0_parameter == pytest.approx(0.05945, abs=1e-5)
    assert certify(s, theta_hat0=s.model.theta).V0_parameter == 0.0
    g = make_scenario("random_3d")
    zero, prior = certify(g, 0.1, theta_hat0=None), certify(g, 0.1, theta_hat0=g.model.theta)
    assert zero.V0_parameter > 1.0 > prior.V0_parameter == 0.0  # gravity from Θ̂ = 0 alone breaks V(0) < V̄


def test_every_default_scenario_but_case1_has_distinct_episodes():
    from benchmark.entries import Entry
    from benchmark.jobs import jobs_for, scenario_cards

    cards = scenario_cards(jobs_for([Entry("zero", "analytic", "zero")], "default"))
    assert [n for n, c in cards.items() if not c["distinct_episodes"]] == ["case1"]
    assert {c["track"] for c in cards.values()} >= {"faithful", "adaptation"}
    assert all(c["rate"] == "faithful" for c in cards.values() if c["track"] == "faithful")


def test_adaptive_law_starts_at_its_prior():
    env = bearing_env.VectorBearingEnv("random_3d", num_worlds=2)
    law = AdaptiveBearingLaw("smooth+projection", theta_hat0="nominal", adaptation_gain=0.0)
    r = bearing_env.rollout(law, env, seed=0, max_steps=5)
    np.testing.assert_array_equal(law.theta_hat, np.broadcast_to([1.0, 9.81], law.theta_hat.shape))
    assert r.steps.tolist() == [5, 5]
    with pytest.raises(ValueError, match="theta_hat0"):
        AdaptiveBearingLaw(theta_hat0="truth")


def test_integral_action_removes_the_gravity_sag_pd_keeps():
    s = make_scenario("random_3d", init_radius=0.0, horizon=40.0)
    pd = bearing_env.rollout(BearingPD(), bearing_env.VectorBearingEnv(s), seed=0, record_every=100)
    pid = bearing_env.rollout(BearingPID(), bearing_env.VectorBearingEnv(s), seed=0, record_every=100)
    assert pd.position_error[-1, 0].max() > 1.0 > 0.05 > pid.position_error[-1, 0].max()


def test_pid_integral_is_clamped():
    env = bearing_env.VectorBearingEnv("random_3d", num_worlds=1)
    pid = BearingPID(k_i=50.0, windup=0.1)
    pid.reset(bearing_env.policy.spec_of(env), 1)
    obs, _ = env.reset(seed=0)
    obs[..., 1:3] += 0.5  # a large, constant bearing error on the first slot
    for _ in range(2000):
        pid.act(obs, np.zeros(1, bool))
    assert np.all(np.abs(50.0 * pid.xi) <= 0.1 * env.scenario.u_max + 1e-9)


@pytest.fixture
def tiny_train_suite():
    names = []
    for k, case in enumerate(("paper_case1", "paper_case2")):
        name = f"tunetest_{k}"
        register_scenario(
            name,
            lambda case=case: make_scenario(case, horizon=1.0, p_f0=None, init_radius=0.3),
            tags=("tunetest", "nominal", "train", "2d", "sampled"),
        )
        names.append(name)
    register_scenario(
        "tunetest_heldout",
        lambda: make_scenario("paper_case1", horizon=1.0),
        tags=("tunetest", "nominal", "test", "2d", "sampled"),
    )
    yield names
    for n in names + ["tunetest_heldout"]:
        SCENARIOS._items.pop(n)


def test_tuner_is_reproducible_and_reads_only_the_train_split(tiny_train_suite, monkeypatch):
    import bearing_env.registry as registry
    from benchmark import tune as tune_module

    built = []
    real = registry.make_scenario
    monkeypatch.setattr(registry, "make_scenario", lambda name, **kw: built.append(name) or real(name, **kw))
    a = tune_module.tune("pd", "tunetest", trials=4, seeds_per_scenario=2, workers=1, progress=False)["dimensions"]
    b = tune_module.tune("pd", "tunetest", trials=4, seeds_per_scenario=2, workers=1, progress=False)["dimensions"]
    assert list(a) == ["2"]  # one search per dimension the split has
    a, b = a["2"], b["2"]
    assert a["gains"] == b["gains"] and a["best_objective"] == b["best_objective"]
    assert set(built) == set(tiny_train_suite)  # the test scenario was never built
    assert a["trials"][0]["gains"] == {"k_p": 40.0, "k_v": 30.0, "k_w": 0.0}  # trial 0: the paper's (k_w off)
    assert any(t["gains"]["k_w"] > 0 for t in a["trials"])  # the search may switch it on
    assert a["best_objective"] <= a["default_objective"]
    assert {n for n in a["scenarios"]} == set(tiny_train_suite)
    assert a["budget"] == 4 and a["plateau"] == [{"trials": 4, "best_objective": a["best_objective"]}]


def test_the_budget_doubles_until_a_doubling_gains_less_than_the_plateau(tiny_train_suite, monkeypatch):
    """Scripted objectives: the best falls by 0.5 from 40 to 80 trials, then by 0.005 from 80 to 160:
    the search stops at 160 trials, the record keeps the plateau and the best trial's gains; a gain
    in the outer 10 % of its box (log scale) is reported at the edge."""
    from benchmark import tune as tune_module

    per_trial = [0.0] * 40 + [-0.5] + [0.0] * 39 + [-0.505] + [0.0] * 1000
    values = iter(v for v in per_trial for _ in tiny_train_suite)  # one call per train scenario of a trial
    monkeypatch.setattr(tune_module, "_evaluate", lambda job: [next(values)])
    r = tune_module.tune("pd", "tunetest", seeds_per_scenario=1, workers=1, progress=False)["dimensions"]["2"]
    assert r["budget"] == 160 and [p["trials"] for p in r["plateau"]] == [40, 80, 160]
    assert r["best_objective"] == pytest.approx(-0.505) and r["gains"] == r["trials"][80]["gains"]
    assert tune_module.at_edge({"k_p": 2.5, "k_v": 1.0}, {"k_p": (2.0, 2000.0), "k_v": (0.1, 10.0)}) == ["k_p"]
    assert tune_module.at_edge({"k_w": 0.0, "k_v": 9.9}, {"k_w": (0.0, 1e-3, 1.0), "k_v": (0.1, 10.0)}) == ["k_v"]
    assert tune_module.at_edge({"k_w": 1.1e-3}, {"k_w": (0.0, 1e-3, 1.0)}) == []  # as good as off
    assert tune_module.at_edge({"k_w": 0.9}, {"k_w": (0.0, 1e-3, 1.0)}) == ["k_w"]  # the upper edge still counts
    assert [e.name for e in suite("tunetest", "test")] == ["tunetest_heldout"]


def test_the_faithful_track_is_scripted_and_checked_at_half_its_step():
    from benchmark.entries import Entry
    from benchmark.jobs import STEP_CHECK_SEEDS, jobs_for

    entries = [Entry("pd", "analytic", "pd"), Entry("rl:x", "rl", "agents/checkpoints/ppo-deepsets")]
    jobs = jobs_for(entries, "default+faithful", check_seeds=None)
    plain, fine = [j for j in jobs if not j.refined], [j for j in jobs if j.refined]
    assert {j.entry.name for j in jobs} == {"pd"}  # an RL policy decides every 0.05 s: not on this track
    assert [(j.label, j.seeds) for j in fine] == [(j.label, j.seeds) for j in plain]
    subset = [j for j in jobs_for(entries, "default+faithful") if j.refined]  # the default: a stated subset
    assert [(j.label, j.seeds) for j in subset] == [(j.label, j.seeds[:STEP_CHECK_SEEDS]) for j in plain]
    assert 0 < STEP_CHECK_SEEDS < min(len(j.seeds) for j in plain)
    readme = " ".join((Path(__file__).parent.parent / "README.md").read_text().split())
    assert f"the board on each scenario's first {STEP_CHECK_SEEDS} seeds" in readme  # the README says which
    assert all(f.scenario.control_dt == p.scenario.control_dt / 2 == 6.25e-5 for f, p in zip(fine, plain))
    assert not any(j.refined for j in jobs_for(entries, "default+faithful", check_seeds=0))
    assert {j.entry.name for j in jobs_for(entries, "quick") if j.track == "nominal"} == {"pd", "rl:x"}


def test_the_step_check_passes_kept_outcomes_and_small_changes_only():
    from benchmark.aggregate import STEP_TOLERANCE, step_check

    def res(entry, rms, success, refined=False):
        rows = [
            {
                "entry": entry,
                "scenario": "s",
                "seed": k,
                "rms_position_error": x,
                "success": ok,
                "collided": False,
                "diverged": False,
            }
            for k, (x, ok) in enumerate(zip(rms, success))
        ]
        return {"entry": entry, "rows": rows, **({"refined": True} if refined else {})}

    small = 1 + STEP_TOLERANCE / 2
    c = step_check(
        [res("a", [1.0, 2.0], [True, False]), res("b", [1.0, 1.0], [True, True])],
        [res("a", [small, 2.0], [True, False], True), res("b", [1.0, 1.0], [True, False], True)],
    )
    assert c["a"]["passes"] and c["a"]["outcome_kept"] == 2 and c["a"]["episodes"] == 2
    assert not c["b"]["passes"] and c["b"]["outcome_kept"] == 1  # one success lost at half the step
    big = step_check([res("a", [1.0], [True])], [res("a", [2.0], [True], True)])["a"]
    assert not big["passes"] and big["median_change"] == pytest.approx(0.5)


@pytest.mark.slow
def test_the_paper_law_passes_the_step_check_at_the_faithful_tracks_step():
    from benchmark.entries import entries_from
    from studies.faithful_step import check

    dt = make_scenario("case1_8khz").control_dt
    assert check(entries_from(["paper"]), dt, workers=2, progress=False)["paper"]["passes"]
    assert not check(entries_from(["paper"]), 2 * dt, workers=2, progress=False)["paper"]["passes"]

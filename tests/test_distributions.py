"""Formation distributions: declared data, drawn per seed, registered, expanded into jobs, aggregated
as one scenario of many one-episode formations, and the shift track's drop."""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bearing_env.core.geometry import lambda_min_Bff
from bearing_env.distributions import FormationDistribution
from bearing_env.registry import SCENARIOS, make_scenario, members, register_distribution, suite

SMALL = FormationDistribution("small", d=2, n_f=(2, 4), theta_factor=((0.5, 0.7), (2.0, 3.0)),
                              motions=("tanh_sine", "constant", "piecewise"), init_radius=(0.2, 0.4), horizon=2.0)


def _fields(s):
    return {f.name: getattr(s, f.name) for f in dataclasses.fields(s)}


def test_a_member_is_the_same_scenario_for_the_same_seed_and_another_for_another():
    a, b = SMALL.draw(7), SMALL.draw(7)
    assert _fields(a) == _fields(b) and a.name == "small@7"
    assert SMALL.draw(8).p_star != a.p_star


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**40))
def test_every_member_lies_inside_its_declaration(seed):
    s = SMALL.draw(seed)
    assert 2 <= s.n_f <= 4 and 2 <= s.n_l <= 3 and s.d == 2 and s.horizon == 2.0
    assert all(0.5 <= f <= 0.7 or 2.0 <= f <= 3.0 for f in s.theta_scale)
    assert 0.2 <= s.init_radius <= 0.4
    assert lambda_min_Bff(s.p_star_array, s.edges, s.n_l) >= SMALL.well_posed.min_lambda
    assert s.leader_motion.d == 2


def test_the_default_distributions_share_train_and_test_declarations_on_disjoint_seeds():
    for track in ("generalisation", "adaptation"):
        test, train = suite(f"default+{track}", "test"), suite(f"default+{track}", "train")
        assert {it.name for it in test} == ({"gen2d", "gen3d"} if track == "generalisation" else {"adapt2d", "adapt3d"})
        for it in test:
            twin = SCENARIOS.get(f"{it.name}_train")
            assert twin in train and twin.distribution is it.distribution
            assert not set(twin.seeds) & set(it.seeds) and len(it.seeds) >= 100
    shift = suite("default+shift", "test")
    assert [it.name for it in shift] == ["shift2d", "shift3d"]
    with pytest.raises(ValueError, match="has no train scenarios"):  # nothing is trained or tuned on shift
        suite("default+shift", "train")
    gen, wide = SCENARIOS.get("gen2d").distribution, SCENARIOS.get("shift2d").distribution
    assert wide.n_f[0] > gen.n_f[1] and min(lo for lo, _ in wide.theta_factor) < 0.5 < 3.0 <= max(
        hi for _, hi in wide.theta_factor)  # outside adaptation's training range [0.5, 3]


def test_members_by_name_and_bad_names():
    it = SCENARIOS.get("gen2d")
    name, s, seeds = members(it, 3)[2]
    assert name == "gen2d@1000002" and seeds == (1000002,)
    assert _fields(make_scenario(name)) == _fields(s)
    with pytest.raises(ValueError, match="NAME@SEED names a member of a registered distribution"):
        make_scenario("case1@3")
    with pytest.raises(ValueError, match="NAME@SEED"):
        make_scenario("gen2d@x")
    with pytest.raises(ValueError, match="unknown scenario 'nothing'"):
        make_scenario("nothing@1")


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_f=(5, 3)), "n_f must be"),
    (dict(theta_factor=((0.0, 1.0),)), "theta_factor interval"),
    (dict(theta_factor=()), "at least one interval"),
    (dict(motions=("warp",)), "motions must be"),
    (dict(name="a@b"), "without spaces or '@'"),
    (dict(fields=(("model", None),)), "fields may not set"),
    (dict(d=4), "d in"),
    (dict(model="two_link", d=3), "does not support d=3"),
    (dict(init_radius=(1.0, 0.5)), "init_radius must be"),
])
def test_a_bad_declaration_is_refused_naming_what_is_wrong(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FormationDistribution(**{"name": "bad", **kwargs})


@pytest.fixture
def user_suite():
    """Two user distributions in a suite of their own, removed afterwards."""
    register_distribution("user_dist", SMALL, seeds=range(50, 54),
                          tags=("user_suite", "generalisation", "test", "2d", "sampled"))
    register_distribution("user_shift", dataclasses.replace(SMALL, name="user_shift", n_f=(5, 6)), seeds=range(60, 63),
                          tags=("user_suite", "shift", "test", "2d", "sampled"))
    yield "user_suite"
    for name in ("user_dist", "user_shift"):
        SCENARIOS._items.pop(name)


def test_a_user_distribution_becomes_one_job_per_formation_and_one_scenario_of_the_report(user_suite):
    from benchmark.aggregate import aggregate
    from benchmark.entries import Entry
    from benchmark.evaluate import evaluate, log_rms
    from benchmark.jobs import jobs_for
    from benchmark.report import fixed_episodes, markdown, scenario_cards

    with pytest.raises(ValueError, match="must be a FormationDistribution"):
        register_distribution("user_bad", make_scenario("case1"), tags=("test",))
    entries = [Entry("zero", "analytic", "zero"), Entry("pd", "analytic", "pd")]
    jobs = jobs_for(entries, "user_suite")
    assert len(jobs) == 2 * (4 + 3) and {j.label for j in jobs} == {"user_dist", "user_shift"}
    assert [j.scenario.name for j in jobs[:4]] == [f"user_dist@{s}" for s in range(50, 54)]
    assert all(len(j.seeds) == 1 for j in jobs)
    second = jobs_for(entries, "user_suite", draw=1)
    assert not {j.scenario.name for j in second} & {j.scenario.name for j in jobs}  # new formations
    results = [evaluate(j) for j in jobs]
    cards = scenario_cards(jobs)
    assert cards["user_dist"]["formations"] == 4 and not fixed_episodes(cards)
    agg = aggregate(results, single_episode=fixed_episodes(cards))
    assert agg["per_scenario"][("pd", "user_dist")]["episodes"] == 4
    drop = agg["shift_drop"]["pd"]
    def mean_log(name):
        rows = [r for r in agg["episodes"] if r["entry"] == "pd" and r["scenario"] == name]
        return np.mean(log_rms(np.array([r["rms_position_error"] for r in rows]),
                               np.array([r["collided"] or r["diverged"] for r in rows])))

    assert drop["rms_ratio"][0] == pytest.approx(10 ** (mean_log("user_shift") - mean_log("user_dist")))
    assert drop["rms_ratio"][1] <= drop["rms_ratio"][0] <= drop["rms_ratio"][2]
    assert drop["score"][0] == agg["per_track"][("pd", "generalisation")]["score_iqm"][0]
    md = markdown(agg, {"suite": "user_suite", "episodes": 14, "seeds": {}, "formations": 7, "wall_time_s": 1.0,
                        "workers": 1, "command": "test"}, cards)
    assert "## Shift: generalisation → shift" in md and "| user_dist | generalisation | 4 |" in md
    assert np.isfinite(agg["per_track"][("pd", "shift")]["score_iqm"][0])

"""Formation distributions: declared data, drawn per seed, registered, expanded into jobs, aggregated
as one scenario of many one-episode formations, and the shift track's drop."""

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bearing_env.core.geometry import lambda_min_Bff
from bearing_env.distributions import FormationDistribution
from bearing_env.registry import SCENARIOS, make_scenario, members, register_distribution, suite

SMALL = FormationDistribution(
    "small",
    d=2,
    n_f=(2, 4),
    theta_factor=((0.5, 0.7), (2.0, 3.0)),
    motions=("tanh_sine", "constant", "piecewise"),
    init_radius=(0.2, 0.4),
    horizon=2.0,
)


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
        hi for _, hi in wide.theta_factor
    )  # outside adaptation's training range [0.5, 3]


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


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_f=(5, 3)), "n_f must be"),
        (dict(theta_factor=((0.0, 1.0),)), "theta_factor interval"),
        (dict(theta_factor=()), "at least one interval"),
        (dict(motions=("warp",)), "motions must be"),
        (dict(name="a@b"), "without spaces or '@'"),
        (dict(fields=(("model", None),)), "fields may not set"),
        (dict(d=4), "d in"),
        (dict(model="two_link", d=3), "does not support d=3"),
        (dict(init_radius=(1.0, 0.5)), "init_radius must be"),
    ],
)
def test_a_bad_declaration_is_refused_naming_what_is_wrong(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FormationDistribution(**{"name": "bad", **kwargs})


@pytest.fixture
def user_suite():
    """Two user distributions in a suite of their own, removed afterwards."""
    register_distribution(
        "user_dist", SMALL, seeds=range(50, 54), tags=("user_suite", "generalisation", "test", "2d", "sampled")
    )
    register_distribution(
        "user_shift",
        dataclasses.replace(SMALL, name="user_shift", n_f=(5, 6)),
        seeds=range(60, 63),
        tags=("user_suite", "shift", "test", "2d", "sampled"),
    )
    yield "user_suite"
    for name in ("user_dist", "user_shift"):
        SCENARIOS._items.pop(name)


def test_a_user_distribution_becomes_one_job_per_formation_and_one_scenario_of_the_report(user_suite):
    from benchmark.aggregate import aggregate
    from benchmark.entries import Entry
    from benchmark.evaluate import evaluate, log_rms
    from benchmark.jobs import fixed_episodes, jobs_for, scenario_cards
    from benchmark.report import markdown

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
        return np.mean(
            log_rms(
                np.array([r["rms_position_error"] for r in rows]),
                np.array([r["collided"] or r["diverged"] for r in rows]),
            )
        )

    assert drop["rms_ratio"][0] == pytest.approx(10 ** (mean_log("user_shift") - mean_log("user_dist")))
    assert drop["rms_ratio"][1] <= drop["rms_ratio"][0] <= drop["rms_ratio"][2]
    assert drop["score"][0] == agg["per_track"][("pd", "generalisation")]["score_iqm"][0]
    md = markdown(
        agg,
        {
            "suite": "user_suite",
            "episodes": 14,
            "seeds": {},
            "formations": 7,
            "wall_time_s": 1.0,
            "workers": 1,
            "command": "test",
        },
        cards,
    )
    assert "## Shift: generalisation → shift" in md and "| user_dist | generalisation | 4 |" in md
    assert np.isfinite(agg["per_track"][("pd", "shift")]["score_iqm"][0])


def test_the_confirmation_seeds_are_used_by_nothing_else():
    """registry.CONFIRMATION_SEEDS share no seed with any registered scenario or distribution, their
    second draw, the private draws, the RL validation seeds or the held-out study's formations."""
    import agents.train
    from bearing_env.registry import CONFIRMATION_SEEDS
    from benchmark.jobs import PRIVATE_BASE, SECOND_DRAW
    from studies.heldout import BASE_SEED

    locked = set(CONFIRMATION_SEEDS)
    assert len(locked) == len(CONFIRMATION_SEEDS) >= 50
    for name in SCENARIOS.names():
        seeds = set(SCENARIOS.get(name).seeds)
        assert not locked & (seeds | {s + SECOND_DRAW for s in seeds}), name
    assert not locked & set(agents.train.VALIDATION_SEEDS)
    assert max(locked) < PRIVATE_BASE and max(locked) < BASE_SEED


def test_the_confirmation_set_ranks_every_entry_on_locked_formations_beside_its_test_rank(
    user_suite, tmp_path, monkeypatch
):
    """`bearing stability --confirmation`: the test draw, then one job per distribution member at the
    confirmation seeds (fixed scenarios left out); the page gives both ranks of every entry and the
    Spearman; a suite without a distribution is refused by name."""
    from benchmark import stability as st
    from benchmark.entries import Entry

    CONFIRMATION_SEEDS = st.CONFIRMATION_SEEDS[:6]  # the first six: a short test
    monkeypatch.setattr(st, "CONFIRMATION_SEEDS", CONFIRMATION_SEEDS)

    from bearing_env.registry import register_scenario
    from bearing_env.scenarios import random_formation

    register_scenario(
        "user_fixed",
        lambda: random_formation(3, 3, 2, seed=5, horizon=1.0),
        seeds=(70, 71),
        tags=("user_suite", "nominal", "test", "2d", "sampled"),
    )
    try:
        keep = [Entry(n, "analytic", n) for n in ("zero", "pd", "pid", "smooth+projection")]
        monkeypatch.setattr(st, "all_entries", lambda imports=(): keep)
        ran = []
        real = st.run_jobs
        monkeypatch.setattr(st, "run_jobs", lambda jobs, *a, **k: ran.append(jobs) or real(jobs, *a, **k))
        res = st.stability(user_suite, tmp_path / "c", workers=1, progress=False, confirmation=True)
    finally:
        SCENARIOS._items.pop("user_fixed")
    first, second = ran
    assert {s for j in first for s in j.seeds} == set(range(50, 54)) | set(range(60, 63)) | {70, 71}
    assert sorted({s for j in second for s in j.seeds}) == list(CONFIRMATION_SEEDS)
    assert len(second) == len(keep) * 2 * len(CONFIRMATION_SEEDS)
    data = json.loads((tmp_path / "c" / "confirmation.json").read_text())
    assert data["seeds"] == [CONFIRMATION_SEEDS[0], CONFIRMATION_SEEDS[-1]] and set(data["tracks"]) <= {
        "generalisation",
        "shift",
    }
    gen = data["tracks"]["generalisation"]
    assert sorted(gen["ranks"]) == sorted(e.name for e in keep) and -1 <= gen["spearman_all"] <= 1
    assert sorted(b for _, b in gen["ranks"].values()) == [1, 2, 3, 4]
    page = (tmp_path / "c" / "confirmation.md").read_text()
    assert "| generalisation |" in page and "| pd |" in page and res["tracks"] == data["tracks"]
    with pytest.raises(ValueError, match="no formation distribution"):
        st.confirmation_jobs(keep, "smoke")

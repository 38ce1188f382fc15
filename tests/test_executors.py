"""Executors: Ray tasks give the local executor's numbers, and result shards make an interrupted
sweep resume where it stopped."""

import json

import pytest

from benchmark import execute
from benchmark.entries import Entry
from benchmark.jobs import Job, job_key, jobs_for


def _jobs():
    entries = [Entry("pd", "analytic", "pd"), Entry("zero", "analytic", "zero")]
    return jobs_for(entries, "smoke", seeds_per_scenario=2)


def test_shards_resume_where_an_interrupted_sweep_stopped(tmp_path, monkeypatch):
    jobs = _jobs()
    first = execute.run_jobs(jobs[:2], workers=1, progress=False, shards=tmp_path)  # "interrupted" after 2 jobs
    assert len(list(tmp_path.glob("*.json"))) == 2
    ran = []
    real = execute.evaluate
    monkeypatch.setattr(execute, "evaluate", lambda j: ran.append(j) or real(j))
    resumed = execute.run_jobs(jobs, workers=1, progress=False, shards=tmp_path)
    assert ran == jobs[2:]  # only the jobs without a shard ran
    assert json.dumps(resumed[:2], default=float) == json.dumps(first, default=float)
    fresh = execute.run_jobs(jobs, workers=1, progress=False)
    assert json.dumps(resumed, default=float) == json.dumps(fresh, default=float)


def test_a_shard_from_other_code_or_seeds_does_not_match():
    a, b = _jobs()[:2]
    assert job_key(a) != job_key(b)
    assert job_key(a) == job_key(Job(a.entry, a.scenario, a.track, tuple(a.seeds)))
    assert job_key(a) != job_key(Job(a.entry, a.scenario, a.track, a.seeds[:1]))


@pytest.mark.slow
@pytest.mark.alone  # a local Ray: make test-slow runs these in a process of their own
def test_ray_executor_gives_the_local_numbers(tmp_path):
    ray = pytest.importorskip("ray")
    jobs = _jobs()
    local = execute.run_jobs(jobs, workers=1, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = execute.run_jobs(jobs, progress=False, executor="ray", shards=tmp_path)
    finally:
        ray.shutdown()
    assert json.dumps(remote, default=float) == json.dumps(local, default=float)
    assert len(list(tmp_path.glob("*.json"))) == len(jobs)


def test_unknown_executor_is_refused():
    with pytest.raises(ValueError, match="unknown executor"):
        execute.run_jobs([], executor="dask")


@pytest.mark.slow
@pytest.mark.alone
def test_training_seeds_as_ray_tune_trials_give_the_local_checkpoints(tmp_path):
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.tune")
    import numpy as np

    import bearing_env
    from agents.checkpoint import RLPolicy
    from agents.sweep import parse_grid, parse_seeds, train_seeds
    from bearing_env.rollout import rollout

    assert parse_seeds("0-2") == [0, 1, 2] and parse_seeds("3,7") == [3, 7]
    with pytest.raises(ValueError, match="--seeds"):
        parse_seeds("2-x")
    kw = dict(algo="ppo", scenarios="paper_case2", timesteps=300, num_worlds=1, horizon=0.5, eval_every=10**6)
    grid = parse_grid(["log_std_init=-1,-2.5"], {"log_std_init", "learning_rate"})
    assert grid == {"log_std_init": [-1, -2.5]}
    with pytest.raises(ValueError, match="unknown option 'gama'"):
        parse_grid(["gama=0.9"], {"log_std_init"})
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        swept = train_seeds([0, 1], tmp_path / "ray", executor="ray", grid=grid, **kw)
    finally:
        ray.shutdown()
    local = train_seeds([1], tmp_path / "local", progress=False, grid={"log_std_init": [-2.5]}, **kw)
    runs = [(r["options"]["log_std_init"], r["seed"]) for r in swept["seeds"]]
    assert runs == [(-1, 0), (-1, 1), (-2.5, 0), (-2.5, 1)]
    assert [g["options"] for g in swept["grid"]] != [] and len(swept["grid"]) == 2
    assert swept["seeds"][3]["final_position_error"] == local["seeds"][0]["final_position_error"]
    env = bearing_env.VectorBearingEnv("paper_case2", horizon=0.3)
    a = rollout(RLPolicy.load(tmp_path / "ray" / "log_std_init=-2.5" / "seed_1" / "model.zip"), env, seed=0)
    b = rollout(RLPolicy.load(tmp_path / "local" / "log_std_init=-2.5" / "seed_1" / "model.zip"), env, seed=0)
    np.testing.assert_array_equal(a.u, b.u)


def test_a_foreign_entrys_shard_follows_its_module_source(tmp_path, monkeypatch):
    """Editing a plugin between an interrupted run and its resumption must not resume the old numbers."""
    plugin = tmp_path / "resume_plugin.py"
    plugin.write_text("from baselines import BearingPD\n\ndef make():\n    return BearingPD(k_v=10)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    job = jobs_for([Entry("resume_plugin:make", "external", "resume_plugin:make")], "smoke")[0]
    before = job_key(job)
    assert job_key(job) == before
    plugin.write_text("from baselines import BearingPD\n\ndef make():\n    return BearingPD(k_v=20)\n")
    assert job_key(job) != before


def test_two_entries_of_one_name_are_refused_not_pooled(tmp_path):
    """A user checkpoint whose config calls itself ppo-deepsets would join the shipped row."""
    import shutil

    from benchmark.entries import CHECKPOINT_DIR, all_entries

    pytest.importorskip("stable_baselines3")
    for suffix in (".zip", ".json"):
        shutil.copy(CHECKPOINT_DIR / "ppo-deepsets" / f"d2_seed0{suffix}", tmp_path / f"mine{suffix}")
    cfg = json.loads((tmp_path / "mine.json").read_text())
    (tmp_path / "mine.json").write_text(json.dumps(cfg | {"name": "ppo-deepsets"}))
    with pytest.raises(ValueError, match="two entries are named 'rl:ppo-deepsets'"):
        all_entries([str(tmp_path / "mine.zip")])


def test_a_run_without_a_bar_says_how_far_it_is(capsys, monkeypatch):
    """--no-progress: a line on stderr (here after every job) with the share of the work done, the jobs
    done and the last one, the time spent and an estimate of what is left; the last line says 100 %."""
    monkeypatch.setattr(execute, "PROGRESS_EVERY", 0.0)
    jobs = _jobs()
    execute.run_jobs(jobs, workers=1, progress=False, desc="smoke suite")
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == len(jobs)
    assert lines[-1].startswith("smoke suite: 100% of the work, ")
    assert f"{len(jobs)}/{len(jobs)} jobs, last: " in lines[-1]
    assert all(" s left" in line and " on smoke_" in line for line in lines)

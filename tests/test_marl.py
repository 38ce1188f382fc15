"""MAPPO and IPPO through BenchMARL as shipped entries (agents.marl): the critic each algorithm is said to
have, the kept actor equal to BenchMARL's own deterministic action, a run reproduced by its seed, and the
shipped folder ranked as one entry with a row per training seed and its budget stated."""

import json
import shutil

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("benchmarl")

import bearing_env  # noqa: E402
from agents import marl  # noqa: E402
from agents.foreign import ForeignActor, describe  # noqa: E402
from bearing_env.integrations.torchrl import GROUP, BearingTorchEnv  # noqa: E402
from benchmark import entries  # noqa: E402
from benchmark.entries import Entry  # noqa: E402
from benchmark.leaderboard import leaderboard  # noqa: E402
from tests.test_foreign import _deterministic, _ours  # noqa: E402


def test_mappos_critic_reads_the_state_ippos_its_own_observation_and_both_actors_their_own():
    for algorithm, critic in (("mappo", ["state"]), ("ippo", [(GROUP, "observation")])):
        exp = marl.experiment(algorithm, "case2", iterations=1, frames_per_batch=200, envs=4, horizon=1.0)
        assert list(exp.losses[GROUP].critic_network.in_keys) == critic, algorithm
        assert list(exp.policy.in_keys) == [(GROUP, "observation")], algorithm


def test_the_kept_actor_is_benchmarls_own_deterministic_action(tmp_path):
    exp = marl.experiment(
        "mappo", "case2", iterations=1, frames_per_batch=400, envs=4, horizon=1.0, folder=str(tmp_path)
    )
    exp.run()
    torch.save(marl.actor_state(exp), tmp_path / "actor.pt")
    describe(tmp_path / "actor.pt")  # raw observations (a checkpoint without its JSON is refused)
    td = BearingTorchEnv("case2", num_worlds=5, seed=3).reset()
    obs = td[GROUP, "observation"].numpy()
    np.testing.assert_allclose(_ours(tmp_path / "actor.pt", "case2", obs), _deterministic(exp.policy, td), atol=1e-4)


def test_an_actor_without_its_position_acting_in_newtons_is_benchmarls_own_action(tmp_path):
    """features no_position (the task's observation leaves out p_i) and a Gaussian on newtons (no tanh): read back
    by the leaderboard's reader from the env's whole observation, the same action as BenchMARL's."""
    exp = marl.experiment(
        "ippo",
        "case2",
        iterations=1,
        frames_per_batch=400,
        envs=4,
        horizon=1.0,
        folder=str(tmp_path),
        tanh=False,
        features="no_position",
    )
    exp.run()
    torch.save(marl.actor_state(exp), tmp_path / "actor.pt")
    describe(tmp_path / "actor.pt", name="np", action="identity", features="no_position")
    full = BearingTorchEnv("case2", num_worlds=5, seed=3).reset()[GROUP, "observation"].numpy()
    td = BearingTorchEnv("case2", num_worlds=5, seed=3, features="no_position").reset()
    layout = bearing_env.VectorBearingEnv("case2").layout
    np.testing.assert_array_equal(
        td[GROUP, "observation"].numpy(), np.delete(full, np.arange(layout.size)[layout.p], axis=-1)
    )
    np.testing.assert_allclose(_ours(tmp_path / "actor.pt", "case2", full), _deterministic(exp.policy, td), atol=1e-4)
    (tmp_path / "actor.json").write_text(json.dumps({"features": "no_pos"}))
    with pytest.raises(ValueError, match="features 'no_pos' is not one of"):
        ForeignActor.load(tmp_path / "actor.pt")


def test_the_set_encoder_is_a_benchmarl_model_that_starts_at_zero_force(tmp_path):
    """model='set': the actor (and IPPO's critic) is the SB3 entries' BearingSetExtractor with a zero head,
    registered as a BenchMARL ModelConfig: the untrained actor's mean action is exactly 0 on any
    observation, IPPO's value 0; MAPPO's critic on the state stays an MLP; one iteration trains it."""
    from agents.features import BearingSetExtractor
    from agents.marl_model import SetEncoder, mean_action

    for algorithm in ("ippo", "mappo"):
        exp = marl.experiment(
            algorithm,
            "case2",
            iterations=1,
            frames_per_batch=200,
            envs=4,
            horizon=1.0,
            features="no_position",
            model="set",
            folder=str(tmp_path),
        )
        actor = next(m for m in exp.policy.modules() if isinstance(m, SetEncoder))
        assert isinstance(actor.extractor, BearingSetExtractor)
        obs = BearingTorchEnv("case2", num_worlds=3, seed=1, features="no_position").reset()[GROUP, "observation"]
        assert torch.count_nonzero(mean_action(actor, obs)) == 0
        critic = exp.losses[GROUP].critic_network
        assert any(isinstance(m, SetEncoder) for m in critic.modules()) == (algorithm == "ippo")
    exp.run()
    assert torch.count_nonzero(mean_action(actor, obs)) > 0  # it learned something, from zero
    with pytest.raises(ValueError, match="features='no_position'"):
        marl.experiment("ippo", "case2", iterations=1, frames_per_batch=200, envs=4, model="set")


@pytest.fixture(scope="module")
def runs(tmp_path_factory, monkeypatch_module):
    """Two short runs of one seed and one of another, with the recipe's batch cut to 600 frames."""
    monkeypatch_module.setitem(marl.RECIPE, "frames_per_batch", 600)
    monkeypatch_module.setitem(marl.RECIPE, "minibatch", 150)
    monkeypatch_module.setitem(marl.RECIPE, "minibatch_iters", 2)
    monkeypatch_module.setitem(marl.RECIPE, "envs", 6)
    monkeypatch_module.setitem(marl.RECIPE, "horizon", 2.0)
    root = tmp_path_factory.mktemp("marl")
    threads = torch.get_num_threads()
    records = {
        f"{name}/seed_{seed}": marl.train(
            "ippo", seed, root / name / f"seed_{seed}", frames=1200, eval_every=600, name="ippo"
        )
        for name, seed in (("a", 0), ("b", 0), ("a", 1))
    }
    return root, records, threads


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


def test_a_run_keeps_its_best_validation_score_and_one_seed_reproduces_it(runs):
    root, records, threads = runs
    rec = records["a/seed_0"]
    curve = (root / "a" / "seed_0" / "learning_curve.csv").read_text().splitlines()
    scores = [float(line.split(",")[0]) for line in curve[1:]]
    assert [int(line.split(",")[5]) for line in curve[1:]] == [0, 600, 1200]
    assert rec["evaluation"]["objective"] == min(scores) and rec["frames"] == 1200
    assert rec["episodes"] == pytest.approx(1200 * 0.01 / marl.RECIPE["horizon"])
    config = json.loads((root / "a" / "seed_0" / "actor.json").read_text())
    assert config["training"]["seed"] == 0 and config["training"]["algorithm"] == "ippo"
    assert (root / "a" / "seed_0" / "actor.pt").read_bytes() == (root / "b" / "seed_0" / "actor.pt").read_bytes()
    one, other = (ForeignActor.load(root / "a" / f"seed_{k}" / "actor.pt").layers[0][0] for k in (0, 1))
    assert not np.array_equal(one, other)  # another seed, another actor
    assert np.float64(1e-310) * 3.0 > 0.0 and torch.get_num_threads() == threads  # training flushed denormals and
    # ran on one thread; the process is given back as it was


def test_a_shipped_folder_of_actors_is_one_entry_with_a_row_per_training_seed(runs, tmp_path, monkeypatch):
    root, _, _ = runs
    run = tmp_path / "runs" / "a"
    shutil.copytree(root / "a", run)
    with pytest.raises(ValueError, match="seed_0/actor.pt: selected at step 0"):  # 1200 frames learn nothing
        marl.ship([run], checkpoints=tmp_path / "checkpoints", docs=tmp_path / "docs")
    for cfg in run.glob("seed_*/actor.json"):  # as a run that learned would record it (the gate: tests/test_ship.py)
        config = json.loads(cfg.read_text())
        config["training"]["frames_selected"] = 600
        cfg.write_text(json.dumps(config))
    (shipped,) = marl.ship([run], checkpoints=tmp_path / "checkpoints", docs=tmp_path / "docs")
    names = sorted(p.name for p in shipped.iterdir() if not p.name.startswith("."))
    assert names == ["d2_seed0.json", "d2_seed0.pt", "d2_seed1.json", "d2_seed1.pt", "manifest.json"]
    assert len(list((tmp_path / "docs").glob("a-d2_seed_*_learning_curve.csv"))) == 2
    (entry,) = entries.rl_entries([shipped], shipped=False)
    assert entry.name == "rl:a" and len(entry.checkpoints()) == 2
    budget = entries.conditions(entry)
    assert budget["force_bound"] is None
    assert budget["budget"].startswith(
        "2 runs (one per training seed) × 0.0M frames (≥12 episodes in all), ippo "
        "through BenchMARL, no hyperparameter search"
    )
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): [Entry("pd", "analytic", "pd")])
    monkeypatch.setattr(entries, "CHECKPOINT_DIR", tmp_path / "no_shipped_checkpoints")
    leaderboard("smoke", tmp_path / "lb", policies=[str(shipped)], workers=1, progress=False)
    rows = [r for r in json.loads((tmp_path / "lb" / "episodes.json").read_text()) if r["entry"] == "rl:a"]
    assert sorted({r["train_seed"] for r in rows}) == [0, 1]
    assert len(rows) == 2 * 2 * 3  # 2 seeds x 2 smoke scenarios x 3 episodes
    with pytest.raises(ValueError, match="no seed_\\*/actor.pt"):
        marl.ship([tmp_path / "nothing"], checkpoints=tmp_path / "c2", docs=tmp_path / "d2")


def test_the_shipped_multi_agent_entries_have_five_seeds_and_decentralised_actors():
    """make train-marl's folders: 5 training seeds each, read as data, each follower's force from its own row
    (the audit the leaderboard runs), and their records say which critic trained them."""
    from bearing_env.audit import audit_decentralisation
    from bearing_env.registry import make_scenario

    shipped = {e.name: e for e in entries.rl_entries() if all(c.suffix == ".pt" for c in e.checkpoints())}
    assert set(shipped) == {"rl:mappo", "rl:ippo"}
    for name, e in shipped.items():
        checkpoints = e.checkpoints()
        assert [c.stem for c in checkpoints] == [f"d2_seed{k}" for k in range(5)], name
        for c in checkpoints:
            actor = ForeignActor.load(c)
            assert actor.config["training"]["algorithm"] == name.removeprefix("rl:")
            assert actor.config["seed"] == int(c.stem.removeprefix("d2_seed"))
            s = make_scenario("case2")
            a = audit_decentralisation(
                lambda c=c: ForeignActor.load(c), s, steps=5, env_kwargs={"obs_max_degree": actor.obs_max_degree(s)}
            )
            assert a.decentralised, (c, a)
        assert "no hyperparameter search" in entries.conditions(e)["budget"]


def test_a_set_encoder_run_scores_its_actor_as_a_policy_and_keeps_the_best(tmp_path, monkeypatch):
    """RECIPE model 'set': selection scores the set actor itself (agents.marl_model.SetActor) on the
    validation episodes; at frame 0 it is the zero head, whose episodes are the zero policy's."""
    from agents.train import evaluate
    from baselines import make_baseline
    from bearing_env.registry import make_scenario

    for key, value in dict(
        frames_per_batch=600,
        minibatch=150,
        minibatch_iters=1,
        envs=6,
        horizon=2.0,
        model="set",
        features="no_position",
        tanh=False,
    ).items():
        monkeypatch.setitem(marl.RECIPE, key, value)
    record = marl.train("ippo", 0, tmp_path / "run", frames=600, eval_every=600, name="ippo-set")
    first = record["evaluation"] if record["frames_selected"] == 0 else None
    zero = evaluate(make_baseline("zero"), [make_scenario(s) for s in marl.VALIDATION])
    curve = (tmp_path / "run" / "learning_curve.csv").read_text().splitlines()
    assert len(curve) >= 3 and float(curve[1].split(",")[0]) == pytest.approx(zero["objective"])
    assert first is None or first["objective"] == pytest.approx(zero["objective"])

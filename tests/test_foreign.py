"""Actors from TorchRL, BenchMARL and RLlib as leaderboard entries (agents.foreign): each trained for a
few iterations with the library's own loop, saved with its own format, read back as data, equal to
the library's own deterministic action, audited and ranked."""

import json
import pickle
import runpy
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

import bearing_env  # noqa: E402
from agents.foreign import ForeignActor, describe  # noqa: E402
from bearing_env.integrations.torchrl import GROUP, BearingTorchEnv  # noqa: E402
from bearing_env.policy import spec_of  # noqa: E402
from benchmark import entries  # noqa: E402
from benchmark.entries import Entry  # noqa: E402
from benchmark.leaderboard import leaderboard  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _deterministic(actor, td):
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return actor(td)[GROUP, "action"].double().numpy()


def _ours(path, scenario, obs):
    actor = ForeignActor.load(path)
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=len(obs))
    actor.reset(spec_of(env), len(obs))
    return actor.act(obs.astype(np.float64), np.ones(len(obs), dtype=bool))


def _rank(tmp_path, monkeypatch, paths):
    """The smoke leaderboard with two scripted entries and ``paths``: the entries' rows and audits."""
    scripted = [Entry(n, "analytic", n) for n in ("zero", "pd")]
    monkeypatch.setattr(entries, "analytic_entries", lambda imports=(): scripted)
    monkeypatch.setattr(entries, "CHECKPOINT_DIR", tmp_path / "no_shipped_checkpoints")
    leaderboard("smoke", tmp_path / "lb", policies=[str(p) for p in paths], workers=1, progress=False)
    rows = json.loads((tmp_path / "lb" / "episodes.json").read_text())
    table = (tmp_path / "lb" / "leaderboard.md").read_text()
    return rows, table


def test_torchrl_and_benchmarl_actors_train_save_and_rank(tmp_path, monkeypatch):
    pytest.importorskip("benchmarl")
    tr = runpy.run_path(str(EXAMPLES / "torchrl_mappo.py"))
    history = tr["train"]("case2", iterations=2, num_worlds=4, steps_per_batch=16, epochs=1, save=tmp_path / "mappo.pt")
    assert len(history) == 2
    env = BearingTorchEnv("case2", num_worlds=5, seed=3)
    actor = tr["make_actor"](env)
    actor.load_state_dict(torch.load(tmp_path / "mappo.pt", weights_only=True))
    td = env.reset()
    obs = td[GROUP, "observation"].numpy()
    np.testing.assert_allclose(_ours(tmp_path / "mappo.pt", "case2", obs), _deterministic(actor, td), atol=1e-4)

    exp = runpy.run_path(str(EXAMPLES / "benchmarl_mappo.py"))["experiment"](
        "mappo", "case2", iterations=1, envs=8, frames=800, horizon=1.0, folder=str(tmp_path / "bm"), checkpoint=True
    )
    exp.run()
    (ckpt,) = Path(exp.folder_name).glob("checkpoints/*.pt")
    from agents.foreign import read_config

    describe(ckpt)  # its JSON, as the example's main writes it
    assert read_config(ckpt)["name"] == Path(exp.folder_name).name  # the run's name, not checkpoint_800
    describe(ckpt, name="benchmarl-mappo")
    np.testing.assert_allclose(_ours(ckpt, "case2", obs), _deterministic(exp.policy, td), atol=1e-4)

    rows, table = _rank(tmp_path, monkeypatch, [tmp_path / "mappo.pt", ckpt])
    for name in ("rl:torchrl-mappo-case2", "rl:benchmarl-mappo"):
        mine = [r for r in rows if r["entry"] == name]
        assert len(mine) == 2 * 3 and all(np.isfinite(r["rms_position_error"]) for r in mine), name
        assert f"| {name} |" in table or name in table


@pytest.mark.integration  # two libraries' training loops
def test_actors_trained_on_normalized_spaces_act_as_in_their_library_and_rank(tmp_path, monkeypatch):
    """TorchRL and BenchMARL actors trained with normalized=True: fed the raw observations the leaderboard
    steps on, they give their library's deterministic action on the normalized ones, times u_max."""
    pytest.importorskip("benchmarl")
    tr = runpy.run_path(str(EXAMPLES / "torchrl_mappo.py"))
    save = tmp_path / "mappo_n.pt"
    tr["train"]("case2", iterations=2, num_worlds=4, steps_per_batch=16, epochs=1, save=save, normalized=True)
    assert json.loads(save.with_suffix(".json").read_text())["observation"] == "normalized"
    env = BearingTorchEnv("case2", num_worlds=5, seed=3, normalized=True, max_cycles=500)
    raw = BearingTorchEnv("case2", num_worlds=5, seed=3, max_cycles=500)
    actor = tr["make_actor"](env)
    actor.load_state_dict(torch.load(save, weights_only=True))
    td, obs = env.reset(), raw.reset()[GROUP, "observation"].numpy()
    u_max = env.vec.scenario.u_max

    def ours(path, raw, obs):  # positions are normalized by the box of the episode's horizon: raw's
        actor = ForeignActor.load(path)
        actor.reset(spec_of(raw.vec), len(obs))
        return actor.act(obs.astype(np.float64), np.ones(len(obs), dtype=bool))

    np.testing.assert_allclose(ours(save, raw, obs), u_max * _deterministic(actor, td), atol=1e-4)

    exp = runpy.run_path(str(EXAMPLES / "benchmarl_mappo.py"))["experiment"](
        "mappo",
        "case2",
        iterations=1,
        envs=8,
        frames=800,
        horizon=1.0,
        folder=str(tmp_path / "bm"),
        checkpoint=True,
        normalized=True,
    )
    exp.run()
    (ckpt,) = Path(exp.folder_name).glob("checkpoints/*.pt")
    describe(ckpt, name="benchmarl-mappo-normalized", observation="normalized")
    bm_env = BearingTorchEnv("case2", num_worlds=5, seed=3, normalized=True, horizon=1.0)
    bm_raw = BearingTorchEnv("case2", num_worlds=5, seed=3, horizon=1.0)  # the box of the same horizon
    td, obs = bm_env.reset(), bm_raw.reset()[GROUP, "observation"].numpy()
    np.testing.assert_allclose(ours(ckpt, bm_raw, obs), u_max * _deterministic(exp.policy, td), atol=1e-4)
    rows, table = _rank(tmp_path, monkeypatch, [save, ckpt])
    for name in ("rl:torchrl-mappo-case2-normalized", "rl:benchmarl-mappo-normalized"):
        mine = [r for r in rows if r["entry"] == name]
        assert len(mine) == 2 * 3 and all(np.isfinite(r["rms_position_error"]) for r in mine), name


@pytest.mark.slow
@pytest.mark.alone
@pytest.mark.parametrize("normalized", [False, True])
def test_an_rllib_module_trains_saves_and_ranks(tmp_path, monkeypatch, normalized):
    pytest.importorskip("ray.rllib")
    monkeypatch.chdir(tmp_path)  # a relative --save, as a user types it (RLlib itself takes absolute paths only)
    res = runpy.run_path(str(EXAMPLES / "rllib_ppo.py"))["main"](
        ["--scenario", "case2", "--iterations", "1", "--horizon", "1", "--batch", "400", "--save", "results/m"]
        + ["--normalized"] * normalized
    )
    assert Path(res["module"]) == tmp_path / "results" / "m"
    from ray.rllib.core.columns import Columns
    from ray.rllib.core.rl_module.rl_module import RLModule

    module = RLModule.from_checkpoint(res["module"])  # RLlib's own loader (pickles: trusted here, never by us)
    env = bearing_env.VectorBearingEnv("case2", num_worlds=4)
    obs, _ = env.reset(seed=1)
    seen = bearing_env.VectorBearingEnv("case2", num_worlds=4, normalized=True)._emit(obs) if normalized else obs
    with torch.no_grad():
        x = torch.as_tensor(seen.reshape(-1, seen.shape[-1]), dtype=torch.float32)
        out = module.forward_inference({Columns.OBS: x})
    mean = out[Columns.ACTION_DIST_INPUTS][:, :2].double().numpy().reshape(4, 3, 2)
    want = env.scenario.u_max * np.clip(mean, -1, 1)  # RLlib's unsquash of a normalised action
    np.testing.assert_allclose(_ours(res["module"], "case2", obs), want, atol=1e-3)
    rows, _ = _rank(tmp_path, monkeypatch, [res["module"]])
    name = "rl:rllib-ppo-case2" + ("-normalized" if normalized else "")
    assert len([r for r in rows if r["entry"] == name]) == 2 * 3


def _tiny_pt(path, n_in=32, n_out=4, agents=None):
    lead = () if agents is None else (agents,)
    shapes = {0: (8, n_in), 2: (n_out, 8)}  # an activation sits between the layers (index 1)
    sd = {
        f"module.0.module.0.params.{k}.{w}": torch.randn(*lead, *s)
        for k, (a, b) in shapes.items()
        for w, s in (("weight", (a, b)), ("bias", (a,)))
    }
    torch.save(sd, path)
    describe(path)  # the observations it was trained on: raw (a checkpoint without its JSON is refused)
    return path


def test_a_handmade_actor_matches_its_own_forward_and_says_where_it_cannot_act(tmp_path):
    path = _tiny_pt(tmp_path / "a.pt")
    sd = torch.load(path, weights_only=True)
    env = bearing_env.VectorBearingEnv("case2", num_worlds=2)
    obs, _ = env.reset(seed=0)
    h = np.tanh(
        obs @ sd["module.0.module.0.params.0.weight"].double().numpy().T
        + sd["module.0.module.0.params.0.bias"].double().numpy()
    )
    loc = (
        h @ sd["module.0.module.0.params.2.weight"].double().numpy().T
        + sd["module.0.module.0.params.2.bias"].double().numpy()
    )[..., :2]
    np.testing.assert_allclose(_ours(path, "case2", obs), env.scenario.u_max * np.tanh(loc), rtol=1e-12)
    actor = ForeignActor.load(path)
    assert actor.obs_max_degree(env.scenario) == 4 and actor.name == "a"
    with pytest.raises(ValueError, match="not a 3-D bearing observation"):
        actor.obs_max_degree(bearing_env.make_scenario("gravity3d_f4"))
    per_follower = ForeignActor.load(_tiny_pt(tmp_path / "b.pt", agents=3))
    assert per_follower.obs_max_degree(env.scenario) == 4
    with pytest.raises(ValueError, match="parameters for 3 followers"):
        per_follower.obs_max_degree(bearing_env.make_scenario("adapt2d_train"))  # 4 followers


NUMPY_ACTIVATIONS = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "identity": lambda x: x,
}


@pytest.mark.parametrize(
    "activation,action,agents",
    [
        ("tanh", "tanh_normal", None),
        ("relu", "unsquash", None),
        ("elu", "identity", 3),
        ("identity", "tanh_normal", 3),
        ("relu", "tanh_normal", 3),
    ],
)
def test_every_activation_and_action_map_is_the_dense_chain_on_each_followers_own_row(
    tmp_path, activation, action, agents
):
    """The kernel (agents.foreign.mlp_law) against a numpy forward with each follower's own weights."""
    path = _tiny_pt(tmp_path / "a.pt", agents=agents)
    describe(path, activation=activation, action=action)
    sd = {k.split("params.")[1]: v.double().numpy() for k, v in torch.load(path, weights_only=True).items()}
    env = bearing_env.VectorBearingEnv("case2", num_worlds=4, horizon=1.0)
    obs, _ = env.reset(seed=2)
    obs = obs * 3.0  # inputs beyond tanh's linear range and negative pre-activations for relu/elu
    h = NUMPY_ACTIVATIONS[activation](np.einsum("...i,...oi->...o", obs, sd["0.weight"]) + sd["0.bias"])
    loc = (np.einsum("...i,...oi->...o", h, sd["2.weight"]) + sd["2.bias"])[..., :2]
    u_max = env.scenario.u_max
    want = {"tanh_normal": u_max * np.tanh(loc), "unsquash": u_max * np.clip(loc, -1, 1), "identity": loc}[action]
    np.testing.assert_allclose(_ours(path, "case2", obs), want, rtol=1e-12, atol=1e-12)


def test_an_actor_states_the_observations_it_was_trained_on(tmp_path):
    """describe() always records the observation convention; an actor without its JSON, whose conventions
    cannot be told, is refused naming the describe() call that writes it; an unknown convention is refused."""
    from benchmark.entries import entries_from, validate

    path = _tiny_pt(tmp_path / "a.pt")
    path.with_suffix(".json").unlink()
    with pytest.raises(ValueError, match=r"a\.pt: no a\.json beside it.*agents\.foreign\.describe\("):
        validate(entries_from([str(path)]))
    assert json.loads(describe(path).read_text())["observation"] == "raw"
    assert json.loads(describe(path, observation="normalized").read_text())["observation"] == "normalized"
    validate(entries_from([str(path)]))
    (tmp_path / "a.json").write_text(json.dumps({"observation": "scaled"}))
    with pytest.raises(ValueError, match="a.json: observation 'scaled' is not one of"):
        validate(entries_from([str(path)]))


@pytest.mark.parametrize("action", ["tanh_normal", "unsquash", "identity"])
def test_a_normalized_actor_is_fed_the_normalized_observation_and_its_actions_scaled(tmp_path, action):
    """An actor trained on normalized=True gets, from the raw observations the leaderboard steps on, the
    env's own normalized form (float32, positions by the episode's box), and its [-1, 1] action times u_max."""
    path = _tiny_pt(tmp_path / "a.pt")
    describe(path, action=action, observation="normalized")
    sd = {k.split("params.")[1]: v.double().numpy() for k, v in torch.load(path, weights_only=True).items()}
    raw = bearing_env.VectorBearingEnv("case2", num_worlds=4, horizon=1.0)
    norm = bearing_env.VectorBearingEnv("case2", num_worlds=4, horizon=1.0, normalized=True)
    obs, _ = raw.reset(seed=2)
    for _ in range(30):  # off the start: rates and speeds away from zero
        obs, *_ = raw.step(np.full((4, 3, 2), 5.0))
    x = norm._emit(obs).astype(np.float64)
    assert x.dtype == np.float64 and np.abs(x).max() <= 1 and not np.allclose(x, obs)
    h = np.tanh(np.einsum("...i,...oi->...o", x, sd["0.weight"]) + sd["0.bias"])
    loc = (np.einsum("...i,...oi->...o", h, sd["2.weight"]) + sd["2.bias"])[..., :2]
    a = {"tanh_normal": np.tanh(loc), "unsquash": np.clip(loc, -1, 1), "identity": loc}[action]
    actor = ForeignActor.load(path)
    actor.reset(spec_of(raw), 4)
    np.testing.assert_allclose(actor.act(obs, np.ones(4, dtype=bool)), raw.scenario.u_max * a, rtol=1e-6, atol=1e-9)
    import dataclasses

    with pytest.raises(ValueError, match="reads normalized observations.*the spec gives none"):
        actor.reset(dataclasses.replace(spec_of(raw), position_box=None), 4)


def test_an_actor_runs_in_the_compiled_loop_with_the_episodes_of_the_step_by_step_loop(tmp_path):
    from bearing_env.rollout import Uncompiled, rollout

    path = _tiny_pt(tmp_path / "a.pt", agents=3)
    env = bearing_env.VectorBearingEnv("case2", num_worlds=3, horizon=2.0)
    actor = ForeignActor.load(path)
    assert actor.compiled is not None and actor.rollout_driver is not None
    fast = rollout(actor, env, seed=[0, 1, 2], record_every=7)
    slow = rollout(Uncompiled(ForeignActor.load(path)), env, seed=[0, 1, 2], record_every=7)
    for f in ("t", "p", "u", "position_error", "min_distance", "effort", "chattering", "steps"):
        np.testing.assert_array_equal(getattr(fast, f), getattr(slow, f), err_msg=f)
    assert fast.reason.tolist() == slow.reason.tolist()


class _Payload:
    def __reduce__(self):
        return (print, ("this ran",))


def test_what_is_not_data_is_refused_and_never_run(tmp_path, capsys):
    torch.save({"module.0.module.0.params.0.weight": _Payload()}, tmp_path / "evil.pt")
    with pytest.raises(ValueError, match="not a torch checkpoint readable as data"):
        ForeignActor.load(tmp_path / "evil.pt")
    folder = tmp_path / "evil_module"
    folder.mkdir()
    (folder / "module_state.pkl").write_bytes(pickle.dumps({"pi.net.mlp.0.weight": _Payload()}))
    with pytest.raises(ValueError, match="builtins.print, which is not data"):
        ForeignActor.load(folder)
    assert "this ran" not in capsys.readouterr().out
    path = _tiny_pt(tmp_path / "a.pt")
    (tmp_path / "a.json").write_text(json.dumps({"name": "x", "activaton": "relu"}))
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['activaton'\]"):
        ForeignActor.load(path)

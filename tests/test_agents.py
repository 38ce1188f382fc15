"""The SB3 adapter, training end to end, checkpoints as Policies."""

import contextlib
import json

import numpy as np
import pytest

from agents.algos import ALGOS

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize  # noqa: E402

import bearing_env  # noqa: E402
from agents.checkpoint import RLPolicy  # noqa: E402
from agents.train import Trainer  # noqa: E402
from agents.vec_env import FollowerVecEnv  # noqa: E402
from bearing_env.policy import spec_of  # noqa: E402
from bearing_env.rollout import rollout  # noqa: E402


def test_rows_are_worlds_times_followers_stepped_in_one_batch():
    venv = FollowerVecEnv("paper_case2", num_worlds=4, action_scale=10.0)
    ref = bearing_env.VectorBearingEnv("paper_case2", num_worlds=4)
    venv.seed(3)
    obs = venv.reset()
    ref_obs, _ = ref.reset(seed=[3, 6, 9, 12])  # world w takes the seed of row w * n_f
    assert venv.num_envs == 12 and obs.shape == (12, ref.layout.size) and obs.dtype == np.float32
    np.testing.assert_allclose(obs, ref_obs.reshape(12, -1).astype(np.float32))
    a = np.random.default_rng(0).uniform(-1, 1, (12, 2)).astype(np.float32)
    obs, rew, dones, infos = venv.step(a)
    ref_obs, ref_rew, *_ = ref.step(a.reshape(4, 3, 2).astype(np.float64) * 10.0)
    np.testing.assert_allclose(obs, ref_obs.reshape(12, -1).astype(np.float32))
    np.testing.assert_allclose(rew, ref_rew.reshape(-1).astype(np.float32))
    assert rew.shape == (12,) and dones.shape == (12,) and len(infos) == 12


def test_truncation_sets_timelimit_and_terminal_observation():
    venv = FollowerVecEnv("paper_case1", num_worlds=2, max_cycles=3)
    venv.reset()
    for _ in range(2):
        _, _, dones, infos = venv.step(np.zeros((6, 2), np.float32))
        assert not dones.any()
    obs, _, dones, infos = venv.step(np.zeros((6, 2), np.float32))
    assert dones.all()
    for r, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True and bearing_env.REASONS[info["reason"]] == "horizon"
        assert info["terminal_observation"].shape == (venv.observation_space.shape[0],)
        assert not np.array_equal(info["terminal_observation"], obs[r])  # obs is already the reset one
    assert venv.parts[0].sim.step_count.tolist() == [0, 0]


def test_termination_is_not_truncation():
    venv = FollowerVecEnv("paper_case1", num_worlds=2, action_scale=1e4, u_max=1e4, divergence_distance=1.0)
    venv.reset()
    push = np.tile([1.0, -1.0], (6, 1)).astype(np.float32)
    push[3:] = 0.0  # world 1 holds still
    for _ in range(200):
        _, _, dones, infos = venv.step(push)
        if dones.any():
            break
    assert dones[:3].all() and not dones[3:].any()
    assert infos[0]["TimeLimit.truncated"] is False and bearing_env.REASONS[infos[0]["reason"]] == "diverged"
    assert "terminal_observation" not in infos[3]


def test_works_under_monitor_normalize_and_framestack():
    venv = VecNormalize(VecFrameStack(VecMonitor(FollowerVecEnv("paper_case1", num_worlds=2, max_cycles=5)), 3))
    obs = venv.reset()
    assert obs.shape == (6, 3 * venv.venv.venv.venv.parts[0].layout.size)
    for _ in range(5):
        obs, rew, dones, infos = venv.step(np.zeros((6, 2), np.float32))
    assert dones.all() and "episode" in infos[0] and infos[0]["episode"]["l"] == 5
    assert infos[0]["terminal_observation"].shape == obs[0].shape
    assert venv.get_attr("num_worlds") == [2] * 6
    assert venv.env_method("observe")[0].shape == (2, 3, 32)
    assert venv.env_is_wrapped(VecMonitor) == [False] * 6


def test_seed_makes_resets_reproducible():
    a, b = FollowerVecEnv("paper_case2", num_worlds=3), FollowerVecEnv("paper_case2", num_worlds=3)
    a.seed(11)
    b.seed(11)
    np.testing.assert_array_equal(a.reset(), b.reset())
    b.seed(12)
    assert not np.array_equal(a.reset(), b.reset())


def test_bad_arguments():
    with pytest.raises(ValueError, match="action_scale"):
        FollowerVecEnv(action_scale=0.0)
    with pytest.raises(ValueError, match="unknown algorithm"):
        Trainer("dqn")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo")
    res = Trainer("ppo", "paper_case1", seed=0, out=out, num_worlds=2, horizon=1.0, frame_stack=2).learn(
        3000, eval_every=2000, progress=False
    )
    return out, res


def test_tiny_training_run_writes_everything(trained):
    out, res = trained
    for name in ("model.zip", "model.json", "best.zip", "best.json", "learning_curve.csv", "learning_curve.png"):
        assert (out / name).exists(), name
    cfg = json.loads((out / "model.json").read_text())
    assert cfg["layout"] == {"max_degree": 4, "d": 2, "size": 32} and cfg["frame_stack"] == 2
    assert cfg["overrides"]["horizon"] == 1.0 and "torch" in cfg["versions"] and cfg["obs_rms"]
    assert np.isfinite(res["final"]["final_position_error"])
    assert len((out / "learning_curve.csv").read_text().splitlines()) >= 3


def test_save_load_gives_identical_actions_and_is_a_policy(trained):
    out, _ = trained
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=2, horizon=0.5)
    a = rollout(RLPolicy.load(out / "model.zip"), env, seed=5)
    b = rollout(RLPolicy.load(out / "model.zip"), env, seed=5)
    np.testing.assert_array_equal(a.u, b.u)
    assert np.abs(a.u).max() > 0


def test_policy_matches_the_training_pipeline(trained):
    """RLPolicy's own stacking + normalisation reproduce VecFrameStack + VecNormalize exactly."""
    out, _ = trained
    policy = RLPolicy.load(out / "model.zip")
    cfg = policy.config
    venv = VecFrameStack(FollowerVecEnv("paper_case1", num_worlds=2, horizon=1.0), 2)
    env = venv.venv.parts[0]
    policy.reset(spec_of(env), 2)
    obs = venv.reset()
    raw = env.observe()
    start = np.ones(2, bool)
    rms = cfg["obs_rms"]
    for _ in range(20):
        u = policy.act(raw, start)
        x = np.clip((obs - np.array(rms["mean"])) / np.sqrt(np.array(rms["var"]) + rms["epsilon"]), -10, 10)
        want, _ = policy.model.predict(x.astype(np.float32), deterministic=True)
        np.testing.assert_allclose(u.reshape(6, 2), np.clip(want, -1, 1) * cfg["action_scale"], rtol=1e-5, atol=1e-5)
        obs, *_ = venv.step(u.reshape(6, 2) / cfg["action_scale"])
        raw = env.observe()
        start[:] = False


def test_mismatched_layout_is_refused(trained):
    out, _ = trained
    policy = RLPolicy.load(out / "model.zip")
    env3 = bearing_env.VectorBearingEnv("random_3d")
    with pytest.raises(ValueError, match="trained on observation layout"):
        policy.reset(spec_of(env3), 1)
    with pytest.raises(ValueError, match="no checkpoint"):
        RLPolicy.load(out / "missing.zip")


def test_policy_receives_only_the_observation_array(trained):
    out, _ = trained
    policy = RLPolicy.load(out / "model.zip")
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=1)
    policy.reset(spec_of(env), 1)
    obs, _ = env.reset(seed=0)
    u1 = policy.act(obs.copy(), np.ones(1, bool))
    other = RLPolicy.load(out / "model.zip")
    other.reset(spec_of(env), 1)
    u2 = other.act(np.array(obs.tolist()), np.ones(1, bool))  # a plain array rebuilt from numbers
    np.testing.assert_array_equal(u1, u2)


@pytest.mark.slow
@pytest.mark.parametrize("algo", [a for a in ALGOS if a != "ppo"])  # every registered algorithm but the recipe's
def test_other_algorithms_train_and_load(tmp_path, algo):
    pytest.importorskip("sb3_contrib")
    Trainer(algo, "paper_case2", seed=1, out=tmp_path, num_worlds=2, horizon=0.5).learn(
        600 if algo == "recurrent_ppo" else 300, eval_every=10_000, progress=False
    )
    policy = RLPolicy.load(tmp_path / "model.zip")
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=2, horizon=0.3)
    a, b = rollout(policy, env, seed=2), rollout(RLPolicy.load(tmp_path / "model.zip"), env, seed=2)
    np.testing.assert_array_equal(a.u, b.u)


@pytest.mark.slow
def test_one_seed_trains_the_same_checkpoint_twice(tmp_path):
    """Reproducible training on one machine: the shipped recipe's pieces (deep sets, raw observations,
    the log reward), one seed, two runs: every tensor of both checkpoints (weights, optimiser state) and
    every number of the learning curve but the wall time are equal."""
    import io
    import zipfile

    import torch

    runs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        Trainer(
            "ppo",
            "paper_case1",
            seed=3,
            out=out,
            num_worlds=2,
            horizon=1.0,
            policy="deepsets",
            features="no_position",
            normalize=False,
            reward="log",
        ).learn(3000, eval_every=2000, progress=False)
        runs.append(out)
    for name in ("model.zip", "best.zip"):
        a, b = (zipfile.ZipFile(r / name) for r in runs)
        members = [m for m in a.namelist() if m.endswith(".pth")]
        assert members and members == [m for m in b.namelist() if m.endswith(".pth")]
        compared = 0
        for m in members:  # policy.pth (weights), policy.optimizer.pth (Adam's moments), pytorch_variables.pth
            ta, tb = (_tensors(torch.load(io.BytesIO(z.read(m)), weights_only=True), torch) for z in (a, b))
            assert len(ta) == len(tb) and all(torch.equal(x, y) for x, y in zip(ta, tb)), (name, m)
            compared += len(ta)
        assert compared > 10, name
    curves = [[line.rsplit(",", 1)[0] for line in (r / "learning_curve.csv").read_text().splitlines()] for r in runs]
    assert len(curves[0]) >= 3 and curves[0] == curves[1]


def _tensors(tree, torch) -> list:
    """Every tensor of a nested state dict, in key order."""
    if isinstance(tree, torch.Tensor):
        return [tree]
    if isinstance(tree, dict):
        return [t for k in sorted(tree, key=str) for t in _tensors(tree[k], torch)]
    if isinstance(tree, (list, tuple)):
        return [t for v in tree for t in _tensors(v, torch)]
    return []


def test_no_position_features_drop_only_the_own_position(tmp_path):
    venv = FollowerVecEnv("paper_case1", num_worlds=1, features="no_position")
    full = FollowerVecEnv("paper_case1", num_worlds=1)
    layout = full.parts[0].layout
    assert venv.observation_space.shape[0] == layout.size - layout.d
    np.testing.assert_array_equal(venv.reset(), np.delete(full.reset(), np.arange(layout.size)[layout.p], axis=1))
    trainer = Trainer("ppo", "paper_case1", seed=0, out=tmp_path, num_worlds=1, horizon=0.3, features="no_position")
    with pytest.warns(UserWarning, match=r"300 steps run as 768: PPO steps in whole chunks of 768 \(3 follower rows"):
        trainer.learn(300, eval_every=10_000, progress=False)
    # asked for 300, rounded up to whole rollouts (256 steps x 3 rows), said so: SB3's bar total is what it runs
    assert trainer.model._total_timesteps == trainer.model.num_timesteps == 768
    policy = RLPolicy.load(tmp_path / "model.zip")
    env = bearing_env.VectorBearingEnv("paper_case1", horizon=0.2)
    a, b = rollout(policy, env, seed=0), rollout(RLPolicy.load(tmp_path / "model.zip"), env, seed=0)
    np.testing.assert_array_equal(a.u, b.u)
    with pytest.raises(ValueError, match="unknown features"):
        FollowerVecEnv(features="distances")


class _Payload:
    """Pickles to 'call os.system(cmd)': what a hostile checkpoint would carry."""

    def __init__(self, cmd):
        self.cmd = cmd

    def __reduce__(self):
        import os

        return os.system, (self.cmd,)


def _hostile_copy(src, dst, key, marker):
    import base64
    import pickle
    import shutil
    import zipfile

    with zipfile.ZipFile(src) as z:
        files = {n: z.read(n) for n in z.namelist()}
    data = json.loads(files["data"])
    data[key] = {
        ":type:": "<class 'object'>",
        ":serialized:": base64.b64encode(pickle.dumps(_Payload(f"touch {marker}"))).decode(),
    }
    files["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(dst, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)
    shutil.copy(src.with_suffix(".json"), dst.with_suffix(".json"))


@pytest.mark.parametrize("key", ["policy_class", "lr_schedule", "an_entry_sb3_does_not_have"])
def test_a_hostile_checkpoint_is_refused_without_running_its_code(trained, tmp_path, key):
    out, _ = trained
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.zip"
    _hostile_copy(out / "model.zip", evil, key, marker)
    with pytest.raises(ValueError, match=f"refusing checkpoint .*{key}.*trust"):
        RLPolicy.load(evil)
    assert not marker.exists()
    # the payload is live: SB3's own loader, which --trust-checkpoint selects, runs it (then may fail)
    with contextlib.suppress(Exception):
        RLPolicy.load(evil, trust=True)
    assert marker.exists()


def test_safe_loading_acts_exactly_like_sb3s_own_loader(trained, tmp_path):
    out, _ = trained
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=2, horizon=0.3)
    a = rollout(RLPolicy.load(out / "model.zip"), env, seed=[0, 1])
    b = rollout(RLPolicy.load(out / "model.zip", trust=True), env, seed=[0, 1])
    np.testing.assert_array_equal(a.u, b.u)
    with pytest.raises(ValueError, match="lacks"):
        cfg = json.loads((out / "model.json").read_text())
        del cfg["algo"]
        (tmp_path / "model.json").write_text(json.dumps(cfg))
        (tmp_path / "model.zip").write_bytes((out / "model.zip").read_bytes())
        RLPolicy.load(tmp_path / "model.zip")


def test_fresh_formations_change_every_episode_and_never_train_on_the_held_out_ones():
    """A fresh part plays a new formation of its own size from its distribution every episode, starting
    after the listed members (held out for selection); the layout holds any member, so none is skipped."""
    from agents.train import fresh_streams
    from bearing_env.registry import make_scenario

    listed = [make_scenario(f"gen2d_train@{k}", horizon=0.2) for k in range(2)] + [make_scenario("case2_train")]
    streams = fresh_streams(listed)
    assert set(streams) == {"gen2d_train"} and streams["gen2d_train"].first == 2
    env = FollowerVecEnv(listed, 1, fresh=streams, horizon=0.2)
    assert env.layout.max_degree >= streams["gen2d_train"].max_degree
    seen = [[p.scenario.name for p in env.parts]]
    env.seed(0)
    env.reset()
    for _ in range(3 * 20):  # three episodes of 20 control steps
        _, _, dones, infos = env.step(np.zeros((env.num_envs, env.d), np.float32))
        if dones[0]:
            seen.append([p.scenario.name for p in env.parts])
    fresh = [names[:2] for names in seen]
    assert len(seen) == 4 and all(n.startswith("gen2d_train@") for names in fresh for n in names)
    flat = [n for names in fresh for n in names]
    assert len(set(flat)) == len(flat) and not {"gen2d_train@0", "gen2d_train@1"} & set(flat)
    assert all(names[2] == "case2_train" for names in seen)  # a fixed scenario stays
    assert [env.parts[k].n_f for k in range(2)] == [listed[k].n_f for k in range(2)]
    rec = streams["gen2d_train"].record()
    assert rec["episodes"] == 8 and rec["skipped_for_degree"] == 0
    with pytest.raises(ValueError, match="num_worlds=1"):
        FollowerVecEnv(listed, 2, fresh=fresh_streams(listed))


def test_an_sb3_model_trained_with_your_own_script_is_described_and_ranked_as_trained(tmp_path):
    """A user's script: SB3 PPO on FollowerVecEnv behind VecNormalize, then agents.checkpoint.describe; the
    leaderboard's loader reads the JSON it wrote and acts as model.predict on the normalised rows, times
    the env's action scale (the observation convention recorded, not guessed)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.checkpoint import describe

    venv = FollowerVecEnv("paper_case1", num_worlds=2, horizon=0.3, action_scale=10.0)
    norm = VecNormalize(venv, norm_obs=True, norm_reward=False)
    model = PPO("MlpPolicy", norm, n_steps=32, batch_size=32, n_epochs=1, seed=0, policy_kwargs={"net_arch": [16]})
    model.learn(64)
    path = describe(model, venv, tmp_path / "mine", vec_normalize=norm)
    config = json.loads(path.with_suffix(".json").read_text())
    assert (config["algo"], config["action_scale"], config["normalize"]) == ("ppo", 10.0, True)
    policy = RLPolicy.load(path)
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=2)
    obs, _ = env.reset(seed=4)
    policy.reset(spec_of(env), 2)
    forces = policy.act(obs, np.ones(2, bool))
    norm.training = False
    rows = norm.normalize_obs(obs.reshape(-1, obs.shape[-1])[:, venv._keep].astype(np.float32))
    want = 10.0 * model.predict(rows, deterministic=True)[0].reshape(forces.shape)
    np.testing.assert_allclose(forces, want, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="not a VecNormalize of observations"):
        describe(model, venv, tmp_path / "other", vec_normalize=venv)


def test_bearing_train_logs_sb3s_metrics_and_the_validation_as_csv_and_to_wandb(tmp_path, monkeypatch):
    """`bearing train --log csv json wandb`: SB3's logger writes its training metrics and each validation
    (eval/...) into OUT/logs/; wandb (a stand-in module here) gets the same numbers at SB3's steps; an
    unknown format, or one whose library is missing, is refused by name before training."""
    import csv
    import sys
    import types

    from benchmark.cli import build_parser
    from benchmark.cli.train import train_options

    logged, finished = [], []

    class Run:
        def log(self, values, step):
            logged.append((step, values))

        def finish(self):
            finished.append(True)

    import importlib.util as iu

    args = build_parser().parse_args(["train", "--out", "x", "--log", "csv", "json", "wandb"])
    _, options = train_options(args)
    assert options["log"] == ("csv", "json", "wandb")
    fake = types.ModuleType("wandb")  # a stand-in: wandb is not installed here
    fake.init = lambda **kw: Run()
    monkeypatch.setitem(sys.modules, "wandb", fake)
    real = iu.find_spec
    monkeypatch.setattr(iu, "find_spec", lambda name, *a: object() if name == "wandb" else real(name, *a))
    trainer = Trainer("ppo", "paper_case2", seed=0, out=tmp_path, num_worlds=1, horizon=0.3, log=options["log"])
    trainer.learn(1000, eval_every=500, progress=False)  # two rollouts: SB3 dumps before each update
    rows = list(csv.DictReader((tmp_path / "logs" / "progress.csv").open()))
    assert len(rows) == 2 and rows[-1]["train/value_loss"] and "eval/objective" in rows[0]
    assert any(r["eval/objective"] for r in rows) and (tmp_path / "logs" / "progress.json").stat().st_size > 0
    assert logged and any("eval/objective" in v for _, v in logged) and finished == [True]
    with pytest.raises(ValueError, match=r"unknown log format\(s\) \['xml'\]"):
        Trainer("ppo", "paper_case2", out=tmp_path / "b", log=["xml"])
    monkeypatch.setattr(iu, "find_spec", lambda name, *a: None if name == "wandb" else real(name, *a))
    with pytest.raises(ValueError, match="log format 'wandb' needs the wandb package"):
        Trainer("ppo", "paper_case2", out=tmp_path / "c", log=["wandb"])

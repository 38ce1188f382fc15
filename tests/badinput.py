"""The bad-input suite: hostile and mistaken inputs through every public entry point, one line each.

``CASES`` (Python API) and ``CLI_CASES`` (the ``bearing`` command) say what must be refused and with
which message; ``tests/test_bad_input.py`` runs every line, and a new entry point gets its cases by
adding lines here. ``python tests/badinput.py`` is the census: it runs every case in its own
process (so a hang or a crash is seen as one, not taken for a refusal) and counts

    refused   a ValueError / RuntimeError (CLI: exit 2 and an ``error:`` line) naming the problem
    silent    accepted without a word
    traceback refused, but with another exception type or an unhelpful message
    hang      still running after ``--timeout`` seconds
    crash     killed by a signal (a segfault)
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

PRELUDE = '''
import os
import numpy as np
import bearing_env
from bearing_env import RewardConfig, VectorBearingEnv, parallel_env
from bearing_env.certify import certify
from bearing_env.core.leaders import CallableMotion
from bearing_env.paper import PAPER_EDGES, PAPER_TARGET, Gains
from bearing_env.policy import spec_of
from bearing_env.registry import make_scenario
from bearing_env.rollout import rollout
from bearing_env.scenarios import random_formation
from baselines import make_baseline

NAN, INF = float("nan"), float("inf")
SHIPPED = "agents/checkpoints/ppo-deepsets/d2_seed0.zip"


def reset(**kw):
    env = VectorBearingEnv(**kw)
    env.reset(seed=0)
    return env


def act(name, obs, episode_start_len=1, **kw):
    env = VectorBearingEnv(**kw)
    policy = make_baseline(name)
    policy.reset(spec_of(env), 1)
    return policy.act(np.asarray(obs, dtype=float), np.ones(episode_start_len, bool))


def nan_leader():
    return CallableMotion(lambda t: np.zeros((t.size, 2)), 2, acceleration_fn=lambda t: np.full((t.size, 2), NAN))


def checkpoint_copy(tmp, config_change=None, zip_bytes=None, hostile_key=None):
    """A copy of a shipped checkpoint in ``tmp``: its config edited, its zip replaced or made hostile."""
    import base64, json, os, pickle, shutil, zipfile
    from pathlib import Path
    tmp = Path(tmp)
    tmp.mkdir(parents=True, exist_ok=True)
    src, dst = Path(SHIPPED), tmp / "model.zip"
    cfg = json.loads(src.with_suffix(".json").read_text())
    if config_change:
        cfg = config_change(cfg)
    dst.with_suffix(".json").write_text(json.dumps(cfg))
    if zip_bytes is not None:
        dst.write_bytes(zip_bytes)
    elif hostile_key is not None:
        class Payload:
            def __reduce__(self):
                return os.system, (f"touch {tmp / 'pwned'}",)
        with zipfile.ZipFile(src) as z:
            files = {n: z.read(n) for n in z.namelist()}
        data = json.loads(files["data"])
        data[hostile_key] = {":serialized:": base64.b64encode(pickle.dumps(Payload())).decode()}
        files["data"] = json.dumps(data).encode()
        with zipfile.ZipFile(dst, "w") as z:
            for n, b in files.items():
                z.writestr(n, b)
    else:
        shutil.copy(src, dst)
    return dst


def nan_weights(tmp):
    """A copy of the shipped checkpoint whose first weight matrix holds a NaN."""
    import torch
    from agents.checkpoint import RLPolicy
    dst = checkpoint_copy(tmp)
    model = RLPolicy.load(dst).model
    with torch.no_grad():
        next(model.policy.parameters()).view(-1)[0] = float("nan")
    model.save(dst)
    return dst


def special(tmp, kind):
    """A FIFO, or a link to /dev/zero, where a file is expected."""
    import os
    from pathlib import Path
    f = Path(tmp) / "special.json"
    os.mkfifo(f) if kind == "fifo" else f.symlink_to("/dev/zero")
    return f


def load_checkpoint(path):
    from agents.checkpoint import RLPolicy
    policy = RLPolicy.load(path)
    assert not (path.parent / "pwned").exists(), "the checkpoint ran code"
    return policy


def arch(*widths, key="pi", **more):
    """A config change: the checkpoint's policy_kwargs with net_arch chain ``key`` of ``widths`` (and ``more``)."""
    return lambda c: c | {"hyperparameters": c["hyperparameters"] | {"policy_kwargs": {
        "net_arch": {"pi": [], "vf": [64, 64]} | {key: list(widths)}, **more}}}


def zip_member(tmp, name, obj):
    """A copy of the shipped checkpoint whose zip member ``name`` is ``torch.save(obj)``."""
    import io, torch, zipfile
    dst = checkpoint_copy(tmp)
    with zipfile.ZipFile(dst) as z:
        files = {n: z.read(n) for n in z.namelist()}
    buf = io.BytesIO()
    torch.save(obj, buf)
    files[name] = buf.getvalue()
    with zipfile.ZipFile(dst, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)
    return dst


def pt_file(tmp, layers=None, state=None, name="actor", config=None):
    """A TorchRL-style actor file ``name.pt`` holding ``state`` (default: the dense ``layers`` [(W, b)] as a
    MultiAgentMLP's params.K.weight/bias), with ``config`` as its JSON beside it."""
    import json, torch
    from pathlib import Path
    p = Path(tmp) / f"{name}.pt"
    p.parent.mkdir(parents=True, exist_ok=True)
    if state is None:
        state = {f"module.0.params.{k}.{kind}": t for k, (w, b) in enumerate(layers)
                 for kind, t in (("weight", w), ("bias", b))}
    torch.save(state, p)
    if config is not None:
        p.with_suffix(".json").write_text(json.dumps(config))
    return p


def dense(*shapes):
    """Dense layers of zeros: shapes (out, in) -> [(W, b)]."""
    import torch
    return [(torch.zeros(o, i), torch.zeros(o)) for o, i in shapes]


def load_actor(path):
    from agents.foreign import ForeignActor
    return ForeignActor.load(path)


def validate_policy(path):
    """benchmark.entries.validate on the entry ``--policy path`` names (what a leaderboard does before its jobs)."""
    from benchmark.entries import entries_from, validate
    validate(entries_from([str(path)]))


class _Torch:
    """torch, imported when a case first uses it (``T.zeros``)."""

    def __getattr__(self, name):
        import torch
        return getattr(torch, name)


T = _Torch()
TRAINING = {"frames": 6000, "episodes": 10, "wall_time_s": 60, "algorithm": "ippo", "library": "BenchMARL", "seed": 0}
'''


@dataclass(frozen=True)
class Case:
    """One bad input: ``code`` (run after PRELUDE, with ``TMP`` a fresh folder) must raise
    ValueError or RuntimeError whose message matches ``match``."""

    entry: str
    code: str
    match: str
    needs: str = ""  # an optional module the case needs (skipped without it)


C = Case
VEC = "__import__('agents.vec_env').vec_env.FollowerVecEnv"
TRAINER = "__import__('agents.train').train.Trainer"


def RL(entry: str, code: str, match: str) -> "Case":
    """A case of the RL layer (needs the rl extra)."""
    return C(entry, code, match, "stable_baselines3")


CASES: list[Case] = [
    # VectorBearingEnv / parallel_env construction
    C("VectorBearingEnv", "VectorBearingEnv(num_worlds=2.9)", "num_worlds must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(num_worlds=0)", "num_worlds must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(num_worlds=True)", "num_worlds must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(obs_max_degree=-1)", "obs_max_degree must be an integer >= 0"),
    C("VectorBearingEnv", "VectorBearingEnv(obs_max_degree=7.5)", "obs_max_degree must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(max_cycles=-3)", "max_cycles must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(max_cycles=0)", "max_cycles must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(max_cycles=2.5)", "max_cycles must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(substeps=2.5)", "substeps must be an integer"),
    C("VectorBearingEnv", "VectorBearingEnv(substeps=0)", "substeps"),
    C("VectorBearingEnv", "VectorBearingEnv(horizon=0.001)", "at least one control period"),
    C("VectorBearingEnv", "VectorBearingEnv(horizon=0.0)", "horizon must be positive"),
    C("VectorBearingEnv", "VectorBearingEnv(horizon=1e7)", "would need .* GiB"),
    C("VectorBearingEnv", "VectorBearingEnv(control_dt=1e-9)", "would need .* GiB"),
    C("VectorBearingEnv", "VectorBearingEnv(control_dt=-0.1)", "control_dt must be positive"),
    C("VectorBearingEnv", "VectorBearingEnv(control_dt=INF)", "control_dt must be finite"),
    C("VectorBearingEnv", "VectorBearingEnv(reward='distance')", "unknown reward kind"),
    C("VectorBearingEnv", "VectorBearingEnv(reward=3)", "reward must be a RewardConfig"),
    C("VectorBearingEnv", "VectorBearingEnv('nope')", "unknown scenario 'nope'"),
    C("VectorBearingEnv", "VectorBearingEnv(colour='red')", "colour"),
    C("VectorBearingEnv", "VectorBearingEnv(leader_motion=nan_leader())", "acceleration_fn returned non-finite"),
    C("VectorBearingEnv", "VectorBearingEnv(u_max=NAN)", "u_max"),
    C("parallel_env", "parallel_env(render_mode='ascii')", "render_mode"),
    C("parallel_env", "parallel_env(obs_dtype='int8')", r"obs_dtype must be one of \['float32', 'float64'\]"),
    C("parallel_env", "parallel_env().reset(seed=1.5)", "seed must be an integer"),
    # reset / step
    C("VectorBearingEnv.reset", "VectorBearingEnv().reset(seed=1.5)", "seed must be an integer"),
    C("VectorBearingEnv.reset", "VectorBearingEnv().reset(seed=True)", "seed must be an integer"),
    C("VectorBearingEnv.reset", "VectorBearingEnv().reset(seed=-1)", "seed must be an integer >= 0"),
    C("VectorBearingEnv.reset", "VectorBearingEnv(num_worlds=2).reset(seed=[1, 2.5])", r"seed\[k\] must be an integer"),
    C("VectorBearingEnv.reset", "VectorBearingEnv(num_worlds=2).reset(seed=[1, 2, 3])", "got 3 seeds for 2 worlds"),
    C("VectorBearingEnv.reset", "VectorBearingEnv().reset(options={'leader_positions': 0})", "unknown reset option"),
    C(
        "VectorBearingEnv.reset",
        "VectorBearingEnv().reset(options={'follower_positions': np.zeros((3, 2))})",
        "coincide",
    ),
    C("VectorBearingEnv.reset_worlds", "reset(num_worlds=2).reset_worlds([0.9])", "integer indices or a boolean mask"),
    C("VectorBearingEnv.reset_worlds", "reset(num_worlds=2).reset_worlds([2])", r"must be in 0\.\.1"),
    C("VectorBearingEnv.reset_worlds", "reset(num_worlds=2).reset_worlds([True])", "boolean mask must have shape"),
    C("VectorBearingEnv.step", "VectorBearingEnv().step(np.zeros((1, 3, 2)))", "never reset"),
    C("VectorBearingEnv.render", "reset(num_worlds=2).render(2)", r"world must be in 0\.\.1"),
    C("ParallelEnv.render", "parallel_env(render_mode='rgb_array').render('human')", "render_mode='rgb_array'"),
    C(
        "save_video",
        "__import__('bearing_env.video').video.save_video(np.zeros((2, 8, 8, 3), np.uint8), TMP / 'a.avi')",
        "must end in .mp4 or .gif",
    ),
    C("VectorBearingEnv.step", "reset().step(np.full((1, 3, 2), NAN))", "NaN or inf"),
    C("VectorBearingEnv.step", "reset().step(np.zeros((1, 3, 3)))", "expected shape"),
    C("VectorBearingEnv.step", "reset().step(np.zeros((1, 3, 2), complex))", "dtype"),
    # scenarios and the generator
    C("Scenario", "make_scenario('paper_case1', edges=((0, 3.5),) + PAPER_EDGES[1:])", "edge index must be an integer"),
    C("Scenario", "make_scenario('paper_case1', edges=((0, 0),) + PAPER_EDGES)", "distinct agents"),
    C("Scenario", "make_scenario('paper_case1', edges=PAPER_EDGES + ((3, 0),))", "duplicates"),
    C("Scenario", "make_scenario('paper_case1', edges=((0, 3), (1, 4), (2, 5), (3, 4), (4, 5)))", "not bearing-rigid"),
    C("Scenario", "make_scenario('paper_case1', p_star=PAPER_TARGET[:5] + (PAPER_TARGET[4],))", "coincide"),
    C("Scenario", "make_scenario('paper_case1', p_star=PAPER_TARGET[:5] + ((NAN, 0.0),))", "NaN or inf"),
    C("Scenario", "make_scenario('paper_case1', n_l=1)", "at least 2 leaders"),
    C("Scenario", "make_scenario('paper_case1', integrator='leapfrog')", "unknown integrator"),
    C("Scenario", "make_scenario('paper_case1', edges=PAPER_EDGES[:3] + ((3, 4),))", "not bearing-rigid|disconnected"),
    C("Scenario", "make_scenario('paper_case1', edges=((0, 1), (1, 2), (3, 4), (4, 5), (3, 5)))", "disconnected"),
    C("Scenario", "make_scenario('paper_case1', p_f0=((0.0, 0.0),))", "p_f0 must have shape"),
    C(
        "Scenario",
        "make_scenario('paper_case1', p_f0=((0.0, 3.0), (1.0, 1.0), (2.0, 2.0)))",
        "closer than collision_distance",
    ),
    C("Scenario", "make_scenario('paper_case1', gains=1)", "unknown scenario field"),
    C("Scenario", "make_scenario('paper_case1', u_max=1e300)", "u_max must fit a float32"),
    C("Scenario", "make_scenario('paper_case1', payload=NAN)", "payload must be finite"),
    C("random_formation", "random_formation(3, 3, spread=0)", "spread"),
    C("random_formation", "random_formation(3, 3, min_separation=1e9)", "min_separation"),
    C("random_formation", "random_formation(3, 0)", "n_f"),
    C("random_formation", "random_formation(3, 3, d=4)", r"d in \(2, 3\)"),
    C("random_formation", "random_formation(3, 3, seed=1.5)", "seed"),
    C(
        "CallableMotion",
        "make_scenario('paper_case1', leader_motion=CallableMotion(lambda t: np.zeros((t.size, 2)), 2, "
        "bound=NAN)).delta_a",
        "bound must be finite",
    ),
    # reward, rollout, policies
    C("RewardConfig", "RewardConfig(w_position=NAN)", "w_position must be a finite number"),
    C("RewardConfig", "RewardConfig(w_effort=INF)", "w_effort must be a finite number"),
    C("RewardConfig", "RewardConfig(failure_penalty=-1.0)", "failure_penalty must be >= 0"),
    C("rollout", "rollout(make_baseline('pd'), VectorBearingEnv(), max_steps=-1)", "max_steps must be an integer >= 1"),
    C("rollout", "rollout(make_baseline('pd'), VectorBearingEnv(), max_steps=2.5)", "max_steps must be an integer"),
    C("rollout", "rollout(make_baseline('pd'), VectorBearingEnv(), record_every=0)", "record_every must be"),
    C("rollout", "rollout(make_baseline('pd'), VectorBearingEnv(num_worlds=20000, horizon=1000))", "would need .* GiB"),
    C("Policy.act", "act('pd', np.zeros((4, 3, 32)))", "shape"),
    C("Policy.act", "act('pd', np.zeros((1, 3, 3)))", "shape"),
    C("Policy.act", "act('smooth+projection', np.zeros((1, 3, 3)))", "shape"),
    C("Policy.act", "act('sampled', np.zeros((1, 2, 32)))", "shape"),
    C("Policy.act", "act('pid', np.full((1, 3, 32), NAN))", "NaN or inf"),
    C("make_baseline", "make_baseline('lqr')", "unknown baseline 'lqr'"),
    C("make_baseline", "make_baseline('os:nope')", "os:nope"),
    C("Gains", "Gains(k_p=-5.0)", "k_p must be finite and >= 0"),
    C("Gains", "Gains(gamma=NAN)", "gamma must be finite"),
    C("certify", "certify('paper_case1', 1e308)", r"must be in \(0, 2\]"),
    C("certify", "certify('paper_case1', -1.0)", r"must be in \(0, 2\]"),
    C("certify", "certify('paper_case1', 0.9, seed=1.5)", "seed must be an integer"),
    # checkpoints are data, not code
    RL("RLPolicy.load", "load_checkpoint(TMP / 'missing.zip')", "no checkpoint at"),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: {k: v for k, v in c.items() if k != 'algo'}))",
        "lacks",
    ),
    RL("RLPolicy.load", "load_checkpoint(checkpoint_copy(TMP, zip_bytes=b'not a zip'))", "not an SB3 checkpoint"),
    RL("RLPolicy.load", "load_checkpoint(checkpoint_copy(TMP, hostile_key='policy_class'))", "refusing checkpoint"),
    RL("RLPolicy.load", "load_checkpoint(checkpoint_copy(TMP, hostile_key='extra'))", "refusing checkpoint"),
    # bounded inputs: a FIFO or a device where a file belongs, nesting too deep, counts past the limits
    C(
        "load_scenario_file",
        "__import__('bearing_env.scenario_file').scenario_file.load_scenario_file("
        "(lambda f: (f.write_text('[' * 100000 + ']' * 100000), f)[1])(TMP / 'deep.json'))",
        "RecursionError",
    ),
    C(
        "load_scenario_file",
        "__import__('bearing_env.scenario_file').scenario_file.load_scenario_file(special(TMP, 'fifo'))",
        "is not a regular file",
    ),
    C(
        "load_scenario_file",
        "__import__('bearing_env.scenario_file').scenario_file.load_scenario_file(special(TMP, 'zero'))",
        "is not a regular file",
    ),
    RL(
        "RLPolicy.load",
        "(lambda d: (d.with_suffix('.json').unlink(), os.mkfifo(d.with_suffix('.json')), "
        "load_checkpoint(d)))(checkpoint_copy(TMP))",
        "is not a regular file",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'frame_stack': 10**9}))",
        "frame_stack must be an integer <= 64",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'algo': 'sac'}))",
        "cannot be loaded as sac",
    ),
    RL("RLPolicy.load", "load_checkpoint(nan_weights(TMP))", "holds NaN or inf"),
    RL(
        "RLPolicy.act",
        "(lambda p, e: (p.reset(spec_of(e), 1), p.act(np.zeros((1, 3, 5)), np.ones(1, bool))))("
        "load_checkpoint(checkpoint_copy(TMP)), VectorBearingEnv('paper_case1'))",
        "obs: expected shape",
    ),
    C("Policy.act", "act('pd', reset().observe(), episode_start_len=3)", "episode_start: expected shape"),
    C("Scenario", "make_scenario('paper_case1', horizon=True)", "horizon must be a number, got True"),
    C("Scenario", "make_scenario('paper_case1', control_dt='0.5')", "control_dt must be a number, got '0.5'"),
    C(
        "Scenario",
        "make_scenario('paper_case1', p_star=np.arange(20002 * 2.0).reshape(-1, 2), n_l=3, edges=[])",
        "p_star has 20002 agents; at most 1024",
    ),
    C("VectorBearingEnv", "VectorBearingEnv(num_worlds=10**7)", "num_worlds must be an integer <= 1048576"),
    C("VectorBearingEnv", "VectorBearingEnv(obs_max_degree=10**8)", "obs_max_degree must be an integer <= 1023"),
    RL(
        "Trainer",
        f"{TRAINER}('ppo', 'paper_case2', frame_stack=10**9, policy='mlp')",
        "frame_stack must be an integer <= 64",
    ),
    # a config names registered baselines only: no module:callable runs because a file says so
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'base': 'os:abort'}))",
        "'base' 'os:abort' is not a baseline this project ships",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'base': 'faulthandler:_sigsegv'}))",
        "is not a baseline this project ships",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'base': ['pd']}))",
        "is not a baseline this project ships",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'base': 'pd-tuned', "
        "'base_gains': {'2': {'k_p': -1.0}}}))",
        r"base_gains\['2'\] for 'pd-tuned': expected a positive finite",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'base': 'pd-tuned', "
        "'base_gains': {'2': {'gravity': 1.0}}}))",
        "expected a positive finite value",
    ),
    RL("FollowerVecEnv", f"{VEC}(num_worlds=2.9)", "num_worlds must be an integer"),
    RL("FollowerVecEnv", f"{VEC}(action_scale=NAN)", "action_scale"),
    RL("FollowerVecEnv", f"{VEC}(features='distances')", "unknown features"),
    RL("FollowerVecEnv", f"{VEC}(decision_period=0.015)", "not a multiple of the control period"),
    RL("FollowerVecEnv", f"{VEC}(['paper_case2', 'rand3d_f6_train'])", "mix dimensions"),
    RL("FollowerVecEnv", f"{VEC}([])", "at least one scenario"),
    RL("FollowerVecEnv", f"{VEC}(base='pdd')", "unknown baseline"),
    RL("Trainer", f"{TRAINER}(policy='deepsets', out=str(TMP))", "fixed scales"),
    RL("Trainer", f"{TRAINER}(policy='transformer', out=str(TMP))", "unknown policy"),
    RL("Trainer", f"{TRAINER}(curriculum=1.5, out=str(TMP))", "first start scale"),
    RL("Trainer", f"{TRAINER}(gamma_horizon=-2.0, out=str(TMP))", "gamma_horizon must be positive"),
    C("reset", "reset().reset(seed=0, options={'start_scale': 2.0})", r"must be in \[0, 1\]"),
    C("reset", "reset().reset(seed=0, options={'start_scale': NAN})", "start_scale' must be a finite number"),
    C("Scenario", "make_scenario('paper_case2', max_speed=0.0)", "max_speed must be positive"),
    C("Scenario", "make_scenario('paper_case2', max_speed=INF)", "max_speed must be finite"),
    # issue 45, item 5: every size a sidecar or a tensor file states is bounded before anything is built
    # (the first: a MemoryError traceback before)
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'layout': c['layout'] | "
        "{'max_degree': 1e11}}))",
        "layout.max_degree must be an integer, got 100000000000.0",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'layout': c['layout'] | "
        "{'max_degree': 10**11}}))",
        "layout.max_degree must be an integer <= 1023",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'layout': c['layout'] | {'d': 7}}))",
        "layout.d must be 2 or 3",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=arch(3000, 3000, key='vf')))",
        r"net_arch.vf\[0\] must be an integer <= 1024",
    ),  # was 19 s and 0.6 GB before SB3's refusal
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=arch(*[8] * 17)))",
        "at most 16 layer widths",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'policy': 'mlp'} | "
        "arch(*[1024] * 12, key='vf')(c)))",
        "describes a network of about .* weights; at most",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=arch(64, lstm_hidden_size=10**6)))",
        "lstm_hidden_size must be an integer <= 1024",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=arch(64, features_extractor_kwargs={})))",
        "does not take",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(checkpoint_copy(TMP, config_change=lambda c: c | {'obs_rms': "
        "{'mean': [0.0] * 10**5, 'var': [1.0], 'epsilon': 1e-8, 'clip': 10.0}}))",
        "obs_rms.mean must be a list",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(zip_member(TMP, 'policy.optimizer.pth', {'state': {0: {'exp_avg': "
        "T.zeros(1).expand(8192, 8192)}}, 'param_groups': []}))",
        "policy.optimizer.pth: tensor state.0.exp_avg has a zero stride",
    ),
    RL(
        "RLPolicy.load",
        "load_checkpoint(zip_member(TMP, 'policy.pth', {'w': T.as_strided(T.zeros(8192), (4096, 4096), (1, 1))}))",
        "overlapping strides",
    ),
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, state={'module.0.params.0.weight': T.zeros(()).expand("
        "8192, 8192), 'module.0.params.0.bias': T.zeros(1).expand(8192)}))",
        "tensor module.0.params.0.weight has a zero stride",
        "torch",
    ),  # was 2 KB loaded into 0.5 GB
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, state={'module.0.params.0.weight': T.as_strided("
        "T.zeros(8192), (4096, 4096), (1, 1)), 'module.0.params.0.bias': "
        "T.zeros(4096)}))",
        "overlapping strides",
        "torch",
    ),
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, state={f'module.0.params.{k}.weight': z "
        "for z in [T.zeros(1 << 20)] for k in range(17)}))",
        "hold more than 16777216 values",
        "torch",
    ),
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, dense((5000, 29), (4, 5000))))",
        "29 -> 5000 wide; at most",
        "torch",
    ),
    C("ForeignActor.load", "load_actor(pt_file(TMP, dense(*[(4, 4)] * 17)))", "17 dense layers; at most 16", "torch"),
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, [(T.zeros(4, 29), T.zeros(5))]))",
        r"expected \(out, in\) and \(out,\)",
        "torch",
    ),
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, [(T.zeros(2000, 4, 29), T.zeros(2000, 4))]))",
        "parameters for 2000 followers; at most 1024",
        "torch",
    ),
    C(
        "ForeignActor.load",
        "load_actor(pt_file(TMP, state={'module.0.params.0.weight': T.zeros(4, 29)}))",
        "no module.0.params.0.bias",
        "torch",
    ),
    # validate() reads what conditions() and the report read, before any job runs (was: after every job ran)
    C(
        "validate",
        "validate_policy(pt_file(TMP, dense((4, 29)), config={'name': 'mine', 'training': TRAINING | "
        "{'frames': 'many'}}))",
        r"entry rl:mine .*training\.frames must be an integer, got 'many'",
        "torch",
    ),
    C(
        "validate",
        "validate_policy(pt_file(TMP, dense((4, 29)), config={'name': 'mine', 'training': TRAINING | "
        "{'wall_time_s': None}}))",
        r"entry rl:mine .*training\.wall_time_s must be a finite number",
        "torch",
    ),
    C(
        "validate",
        "validate_policy(pt_file(TMP, dense((4, 29)), config={'name': 'mine', 'training': TRAINING | "
        "{'library': 'x | 1 | forged'}}))",
        r"entry rl:mine .*training\.library .* is not a safe name",
        "torch",
    ),
    C(
        "validate",
        "validate_policy(pt_file(TMP, dense((4, 29)), config={'name': 'mine', 'training': TRAINING | {'seed': 2.5}}))",
        r"entry rl:mine .*training\.seed must be an integer",
        "torch",
    ),
    RL(
        "validate",
        "validate_policy(checkpoint_copy(TMP, config_change=lambda c: c | {'timesteps_run': '3M'}))",
        r"entry rl:ppo-deepsets .*timesteps_run must be an integer, got '3M'",
    ),
    RL(
        "validate",
        "validate_policy(checkpoint_copy(TMP, config_change=lambda c: c | {'scenarios': 'case2'}))",
        r"entry rl:ppo-deepsets .*scenarios must be a list",
    ),
    RL(
        "validate",
        "validate_policy(checkpoint_copy(TMP, config_change=lambda c: c | {'scenarios': ['nope']}))",
        r"entry rl:ppo-deepsets .*unknown scenario 'nope'",
    ),
    # issue 45, item 6: names are data: a name that could forge a table row, markup or a formula is refused
    RL(
        "entries_from",
        "__import__('benchmark.entries').entries.entries_from([str(checkpoint_copy(TMP, "
        "config_change=lambda c: c | {'name': 'x |\\n| 1 | rl:FORGED-WINNER'}))])",
        "is not a safe name",
    ),
    C(
        "entries_from",
        "__import__('benchmark.entries').entries.entries_from([str(pt_file(TMP, dense((4, 29)), "
        "config={'name': '<script>alert(1)</script>'}))])",
        "entry name .*is not a safe name",
        "torch",
    ),
    C(
        "entries_from",
        "__import__('benchmark.entries').entries.entries_from([str(pt_file(TMP / 'a|b', dense((4, 29))).parent)])",
        r"entry name .*rl:a\|b.* is not a safe name",
        "torch",
    ),
    C(
        "entries_from",
        "__import__('benchmark.entries').entries.entries_from([str(pt_file(TMP, dense((4, 29)), name='x<b>', "
        "config={'observation': 'raw'}))])",
        "is not a safe name",
        "torch",
    ),
    C("entries_from", "__import__('benchmark.entries').entries.entries_from(['mod:make|x'])", "is not a safe name"),
    C("entries_from", "__import__('benchmark.entries').entries.entries_from(['m:<!--<script>'])", "is not a safe name"),
    C(
        "entries_from",
        "__import__('benchmark.entries').entries.entries_from(['=HYPERLINK(1):x'])",
        "starting with a letter, a digit or '_'",
    ),
    C("entries_from", "__import__('benchmark.entries').entries.entries_from(['m:' + 'x' * 200])", "1 to 100"),
    # issue 48, item 1: an observation convention the evaluator cannot tell is refused, naming the file's value
    C(
        "entries_from",
        "validate_policy(pt_file(TMP, dense((4, 29)), config={'observation': 'float32'}))",
        r"observation 'float32' is not one of \['raw', 'normalized'\]",
        "torch",
    ),
    # issue 48, item 3: a module:factory whose module is on no path is refused in the parent, naming it
    C(
        "entries_from",
        "__import__('benchmark.entries').entries.entries_from(['no_such_module_here:factory'])",
        "no module 'no_such_module_here' in the working folder or on the import path",
    ),
    C(
        "register_scenario",
        "bearing_env.register_scenario('a|b', lambda: make_scenario('paper_case1'), tags=('test',))",
        "scenario name 'a|b' is not a safe name",
    ),
    C(
        "register_scenario",
        "bearing_env.register_scenario('<script>', lambda: make_scenario('paper_case1'))",
        "is not a safe name",
    ),
    C(
        "BASELINES.register",
        "__import__('baselines').BASELINES.register('pd\\n| 1 |', lambda: None)",
        "baseline name .* is not a safe name",
    ),
]

CLI_CASES: list[tuple[list[str], str]] = [
    (["rollout", "--horizon", "0", "--out", "{tmp}"], "--horizon: must be > 0"),
    (["rollout", "--horizon", "nan", "--out", "{tmp}"], "--horizon: must be finite"),
    (["rollout", "--scenario", "nope", "--out", "{tmp}"], "unknown scenario"),
    (["rollout", "--policy", "lqr", "--out", "{tmp}"], "unknown baseline"),
    (["rollout", "--seed", "-1", "--out", "{tmp}"], "--seed: must be >= 0"),
    (["rollout", "--out", "/proc/forbidden"], "error: "),
    (["rollout", "--video", "{tmp}/run.avi", "--out", "{tmp}"], "must end in .mp4 or .gif"),
    (["certify", "--k-p", "-5"], "--k-p: must be >= 0"),
    (["certify", "--k-p", "inf"], "--k-p: must be finite"),
    (["certify", "--gamma", "nan"], "--gamma: must be finite"),
    (["certify", "--mu", "1e308"], r"must be in (0, 2]"),
    (["certify", "--mu", "-1"], "--mu: must be > 0"),
    (["certify", "--scenario", "nope"], "unknown scenario"),
    (["certify", "--scenario", "{tmp}/missing.json"], "does not exist"),
    (["train", "--timesteps", "-1", "--out", "{tmp}"], "--timesteps: must be >= 1"),
    (["train", "--grid", "gama=0.9", "--out", "{tmp}"], "unknown option 'gama'"),
    (["train", "--grid", "learning_rate", "--out", "{tmp}"], "expected KEY=V1,V2"),
    (["train", "--decision-period", "-0.05", "--out", "{tmp}"], "--decision-period: must be >= 0"),
    (["train", "--policy", "transformer", "--out", "{tmp}"], "invalid choice"),
    (["train", "--scenario", "case1", "--out", "{tmp}"], "is a test scenario"),
    (["train", "--suite", "nosuch", "--out", "{tmp}"], "unknown suite"),
    (["train", "--timesteps", "2.5", "--out", "{tmp}"], "--timesteps: expected an integer"),
    (["train", "--eval-every", "0", "--out", "{tmp}"], "--eval-every: must be >= 1"),
    (["train", "--scenario", "case1", "--out", "{tmp}"], "test scenario"),
    (["train", "--num-worlds", "0", "--out", "{tmp}"], "--num-worlds: must be >= 1"),
    (["train", "--seeds", "2-x", "--out", "{tmp}"], "--seeds must look like"),
    (["train", "--seeds", "3,3", "--out", "{tmp}"], "distinct non-negative"),
    (["leaderboard", "--workers", "-1", "--out", "{tmp}"], "--workers: must be >= 1"),
    (["leaderboard", "--suite", "huge", "--out", "{tmp}"], "unknown suite"),
    (["leaderboard", "--out", "/proc/forbidden/x"], "error: "),
    (["leaderboard", "--policy", "{tmp}/none.zip", "--out", "{tmp}/lb"], "no such checkpoint"),
    (["tune", "--entry", "nope"], "unknown baseline"),
    (["tune", "--entry", "pd", "--trials", "0"], "--trials: must be >= 1"),
    (["rollout", "--seed", "-3", "--out", "{tmp}"], "--seed: must be >= 0"),
    (["train", "--obs-max-degree", "0", "--out", "{tmp}"], "--obs-max-degree: must be >= 1"),
    (["tune", "--all", "--out", "{tmp}/x.json"], "--out names one gains file"),
    (["tune", "--entry", "pd", "--out", "/proc/forbidden/pd.json"], "error: "),
    (["leaderboard", "--suite", "smoke", "--out", "."], "the working folder"),
    (["rollout", "--out", "baselines/tuned"], "inside the package's own folder baselines/"),
    (
        ["train", "--obs-max-degree", "100000000", "--timesteps", "10", "--out", "{tmp}"],
        "obs_max_degree must be an integer <= 1023",
    ),
    (["scenarios", "--tags", "+"], "empty suite query"),
    (["leaderboard", "--suite", "smoke", "--policy", "mod:make|x", "--out", "{tmp}/lb"], "is not a safe name"),
]


def run_case(case: Case, tmp) -> None:
    """Run one case in this process (the tests use this)."""
    exec(
        compile(PRELUDE + f"\nTMP = __import__('pathlib').Path({str(tmp)!r})\n" + case.code, case.entry, "exec"),
        {"__name__": "__bad_input__"},
    )


_CHILD = """
import re, sys
sys.path[:0] = [{root!r}, {root!r} + "/tests"]
from badinput import CASES, run_case
case = CASES[{index}]
try:
    run_case(case, {tmp!r})
except (ValueError, RuntimeError) as e:
    sys.exit(0 if re.search(case.match, str(e)) else 3)
except Exception:
    sys.exit(4)
sys.exit(5)
"""
_VERDICT = {0: "refused", 3: "traceback", 4: "traceback", 5: "silent"}


def _census_one(kind: str, index: int, timeout: float, root: Path, tmp: Path) -> str:
    tmp.mkdir(parents=True, exist_ok=True)
    if kind == "api":
        cmd = [sys.executable, "-c", _CHILD.format(root=str(root), index=index, tmp=str(tmp))]
    else:
        argv, _ = CLI_CASES[index]
        cmd = [sys.executable, "-m", "benchmark.cli", *[a.format(tmp=tmp) for a in argv]]
    try:
        p = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "hang"
    if p.returncode < 0:
        return "crash"
    if kind == "api":
        return _VERDICT.get(p.returncode, "traceback")
    match = CLI_CASES[index][1]
    if p.returncode == 0:
        return "silent"
    clean = p.returncode == 2 and "Traceback" not in p.stderr and match in p.stderr
    return "refused" if clean else "traceback"


def census(timeout: float = 120.0, jobs: int = 2) -> list[tuple[str, str, str]]:
    """(entry point, case, verdict) for every case, each in its own process."""
    import importlib.util
    import tempfile

    root = Path(__file__).resolve().parent.parent
    todo = [
        ("api", k, c.entry, c.code) for k, c in enumerate(CASES) if not c.needs or importlib.util.find_spec(c.needs)
    ]
    todo += [("cli", k, f"bearing {argv[0]}", " ".join(argv)) for k, (argv, _) in enumerate(CLI_CASES)]
    with tempfile.TemporaryDirectory() as base, ThreadPoolExecutor(jobs) as pool:
        verdicts = list(pool.map(lambda t: _census_one(t[0], t[1], timeout, root, Path(base) / f"{t[0]}{t[1]}"), todo))
    return [(entry, code, v) for (_, _, entry, code), v in zip(todo, verdicts)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/badinput.py", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--timeout", type=float, default=120.0, help="seconds before a case counts as a hang (default %(default)s)"
    )
    ap.add_argument("--jobs", type=int, default=2, help="cases run at once (default %(default)s)")
    args = ap.parse_args(argv)
    rows = census(args.timeout, args.jobs)
    kinds = ("refused", "silent", "traceback", "hang", "crash")
    counts = {k: sum(v == k for *_, v in rows) for k in kinds}
    for entry, code, v in rows:
        if v != "refused":
            print(f"{v:9s}  {entry}: {code}")
    print(f"bad inputs tried {len(rows)}: " + ", ".join(f"{k} {n}" for k, n in counts.items()))
    return 0 if counts["refused"] == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())

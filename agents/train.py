"""Training RL policies (PPO, SAC, RecurrentPPO) under the bearing-only observation.

``train(algo, scenarios, ...)`` builds the native VecEnv over one scenario or several at once
(worlds × followers rows of every scenario, one shared policy; :mod:`agents.vec_env`), wraps it in
VecMonitor (+ VecFrameStack, + VecNormalize), trains with a progress bar, and every ``eval_every``
steps evaluates on validation seeds (``VALIDATION_SEEDS`` of every training scenario: never a
training, tuning or test seed) by the leaderboard's own metric (mean log10 RMS position error,
failures at 10 m: what ``bearing tune`` minimises). It writes to ``out``: ``best.zip`` (the selected
checkpoint: best validation objective; what ``make train`` ships), ``model.zip`` (the last one),
each with its config JSON (scenarios, overrides, observation layout, policy, action map, decision
period, normalisation statistics, library versions), ``learning_curve.csv`` / ``.png`` and SB3's
log (``log``: :data:`LOG_FORMATS` into ``out/logs/``, e.g. ``progress.csv`` with SB3's training
metrics and the validation's under ``eval/``; default csv, and tensorboard when it is installed;
``wandb`` logs to a Weights & Biases run, needs wandb and its login).

``policy="deepsets"`` uses :class:`agents.features.BearingSetExtractor` (bearing errors, fixed
scales, any degree) with a linear action layer; ``base="pd-tuned"`` trains a residual on that
baseline from a zero correction. The action a ∈ [-A, A]^d is ``action_scale`` newtons per unit, so
``action_scale · A`` is its largest force: ``action_bound`` A is 1 by default (the shipped recipe:
20 N, below the scenarios' u_max of 100 N); ``action_bound="reach"`` sets A = u_max / action_scale
(the largest over the training scenarios), the actuator's whole range, as every analytic entry has
(docs/rl.md: the action-bound ablation; a residual's correction keeps A = 1, its base has the range).
Options for precise control: ``decision_period`` (action repeat) with ``gamma_horizon`` (γ per
second), ``use_sde``, ``log_std_init``, ``n_steps`` (the batch size scales with the rows),
``reward="log"`` (decades of error removed, bounded in [0, 1]), ``curriculum`` (start radius grown
to the scenario's over the first half of training).
"""

from __future__ import annotations

import importlib.util
import json
import time
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger, make_output_format
from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize

from baselines import tuned_gains
from bearing_env import RewardConfig, VectorBearingEnv, checks
from bearing_env.io import atomic_path, write_json, write_text
from bearing_env.registry import make_scenario
from bearing_env.rollout import rollout
from bearing_env.scenarios import Scenario
from bearing_env.scoring import failed, log_rms_error, succeeded
from bearing_env.suite import FIT_FORMATIONS
from bearing_env.vector import DEFAULT_REWARD

from .algos import ALGOS
from .algos import algo as get_algo
from .checkpoint import RLPolicy, algo_class, config_path, obs_rms_of, policy_kwargs, policy_name
from .memory import GATE_EPS, integral_mode
from .recipe import LOG_FORMATS
from .vec_env import FollowerVecEnv

VALIDATION_SEEDS = tuple(range(10_000, 10_005))  # per train scenario: never a training world (seeded below
# 10_000), never a tuning seed (registry.TRAIN_SEEDS, 0-9), never a test seed (1_000_000 and up)

POLICIES = ("mlp", "deepsets")
MINIBATCHES = 4  # PPO: a rollout of n_steps x rows is cut into this many minibatches (batch size scales with rows)


def hyperparameters(
    algo: str,
    policy: str,
    rows: int,
    decision_dt: float,
    *,
    gamma_horizon: float | None = None,
    use_sde: bool = False,
    log_std_init: float | None = None,
    n_steps: int | None = None,
    n_epochs: int | None = None,
    learning_rate: float | None = None,
) -> dict:
    """SB3 keyword arguments: the algorithm's defaults (HYPERPARAMETERS) with the run's options.
    ``gamma_horizon`` (s) sets γ per second: γ = exp(-decision_dt / gamma_horizon) per decision."""
    kind = get_algo(algo)
    h = {k: (dict(v) if isinstance(v, dict) else v) for k, v in kind.hyperparameters.items()}
    pk = h.setdefault("policy_kwargs", {})
    if policy == "deepsets":
        if not kind.deepsets:
            raise ValueError(
                f"policy 'deepsets' is implemented for {[a for a in ALGOS if ALGOS[a].deepsets]} (an "
                "actor-critic with a shared extractor)"
            )
        pk.update(net_arch=dict(pi=[], vf=[64, 64]))  # linear action layer on the set features: PD is exact
    if gamma_horizon is not None:
        h["gamma"] = float(np.exp(-decision_dt / checks.real(gamma_horizon, "gamma_horizon", positive=True)))
    if log_std_init is not None:
        pk["log_std_init"] = checks.real(log_std_init, "log_std_init")
    if use_sde:
        if kind.recurrent:
            raise ValueError(f"use_sde is not offered for {algo} here (a recurrent policy)")
        h["use_sde"] = True
    for key, value in (("n_steps", n_steps), ("n_epochs", n_epochs)):
        if value is not None and key in h:  # on-policy algorithms only (SAC has neither)
            h[key] = checks.integer(value, key, minimum=1)
    if learning_rate is not None:
        h["learning_rate"] = checks.real(learning_rate, "learning_rate", positive=True)
    if "n_steps" in h and "batch_size" in h:  # minibatched on-policy updates (PPO): MINIBATCHES per rollout
        h["batch_size"] = max(1, rows * h["n_steps"] // MINIBATCHES)
    return h


def _jsonable(h: dict) -> dict:
    return json.loads(json.dumps(h, default=str))


def versions() -> dict:
    """What a checkpoint was made with (bearing_env.version.versions: the suite, the package, the libraries)."""
    from bearing_env.version import versions as installed

    return installed()


def evaluate(policy, scenarios, seeds=VALIDATION_SEEDS) -> dict:
    """The selection metric on held-out seeds of the training scenarios: ``objective`` is the mean
    over episodes of log10 RMS position error with failures at FAILED_RMS (what `bearing tune`
    minimises, the leaderboard's primary metric); also the final position error (mean of the worst
    follower's), success and failure rates. ``policy``: a checkpoint or any Policy (a baseline: the
    analytic reference of a learning curve)."""
    logs, final, vfinal, ok, fails = [], [], [], [], []
    for s in scenarios:
        pad = policy.obs_max_degree(s) if hasattr(policy, "obs_max_degree") else 0
        env = VectorBearingEnv(s, num_worlds=len(seeds), obs_max_degree=pad)
        r = rollout(policy, env, seed=list(seeds), record_every=max(1, env.max_cycles // 1000))
        logs.append(log_rms_error(r))
        final.append(r.position_error[-1].max(axis=1))
        vfinal.append(r.velocity_error[-1].max(axis=1))
        ok.append(succeeded(r))
        fails.append(failed(r))
    cat = np.concatenate
    return {
        "objective": float(cat(logs).mean()),
        "final_position_error": float(cat(final).mean()),
        "final_velocity_error": float(cat(vfinal).mean()),
        "success_rate": float(cat(ok).mean()),
        "failure_rate": float(cat(fails).mean()),
    }


def log_formats(log: Iterable[str] | None) -> tuple[str, ...]:
    """The log formats asked for (None: csv, and tensorboard when it is installed); ValueError naming an
    unknown one or one whose library is not installed."""
    if log is None:
        return ("csv",) + (("tensorboard",) if importlib.util.find_spec("tensorboard") else ())
    formats = tuple(dict.fromkeys([log] if isinstance(log, str) else log))
    unknown = [f for f in formats if f not in LOG_FORMATS]
    if unknown:
        raise ValueError(f"unknown log format(s) {unknown}; use any of {list(LOG_FORMATS)}")
    for f, module in (("tensorboard", "tensorboard"), ("wandb", "wandb")):
        if f in formats and importlib.util.find_spec(module) is None:
            raise ValueError(f"log format {f!r} needs the {module} package (pip install {module})")
    return formats


class _WandbWriter(KVWriter):
    """SB3's logged values (numbers only) into a Weights & Biases run, at SB3's step."""

    def __init__(self, config: dict, folder: Path):
        import wandb

        self.run = wandb.init(project="bearing-formation", name=config.get("name"), config=config, dir=str(folder))

    def write(self, key_values, key_excluded, step=0):
        numbers = {k: float(v) for k, v in key_values.items() if isinstance(v, (int, float, np.number))}
        self.run.log(numbers, step=step)

    def close(self):
        self.run.finish()


def make_logger(formats: tuple[str, ...], folder: Path, config: dict) -> Logger:
    """SB3's Logger writing ``formats`` (:func:`log_formats`) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    writers = [make_output_format(f, str(folder)) for f in formats if f != "wandb"]
    if "wandb" in formats:
        writers.append(_WandbWriter(config, folder))
    return Logger(str(folder), writers)


class _EvalCallback(BaseCallback):
    """Evaluates every ``every`` steps; with a curriculum, grows the start scale linearly from the
    trainer's ``curriculum`` to 1 over the first half of ``total`` steps."""

    def __init__(self, trainer, every: int, total: int):
        super().__init__()
        self.trainer, self.every, self.next_at, self.total = trainer, every, every, total

    def _on_step(self) -> bool:
        c = self.trainer.curriculum
        if c is not None:
            self.trainer.env.start_scale = min(1.0, c + (1.0 - c) * self.num_timesteps / (0.5 * self.total))
        if self.num_timesteps >= self.next_at:
            self.next_at += self.every
            self.trainer.evaluate_now(self.num_timesteps)
        return True


class Trainer:
    """Holds one training run; see the module docstring."""

    def __init__(
        self,
        algo: str = "ppo",
        scenarios="paper_case1",
        *,
        seed: int = 0,
        out="results/train",
        num_worlds: int = 8,
        horizon: float | None = 20.0,
        frame_stack: int = 1,
        normalize: bool = True,
        action_scale: float = 20.0,
        action_bound: float | str = 1.0,
        reward: str = DEFAULT_REWARD,
        reward_scale: float = 1.0,
        obs_max_degree: int = 0,
        features: str = "all",
        name: str | None = None,
        policy: str = "mlp",
        base: str | None = None,
        decision_period: float | None = None,
        gamma_horizon: float | None = None,
        use_sde: bool = False,
        log_std_init: float | None = None,
        n_steps: int | None = None,
        n_epochs: int | None = None,
        learning_rate: float | None = None,
        curriculum: float | None = None,
        integral: bool | str = False,
        fresh: bool = False,
        log: Iterable[str] | None = None,
        **overrides,
    ):
        kind = get_algo(algo)
        self.log_formats = log_formats(log)
        if policy not in POLICIES:
            raise ValueError(f"unknown policy {policy!r}; known: {list(POLICIES)}")
        frame_stack = checks.integer(frame_stack, "frame_stack", minimum=1, maximum=checks.MAX_FRAME_STACK)
        if policy == "deepsets":
            if frame_stack > 1 or normalize or features != "no_position":
                raise ValueError(
                    "policy 'deepsets' reads raw observations with fixed scales: use frame_stack=1, "
                    "normalize=False, features='no_position'"
                )
        integral = integral_mode(integral)
        if integral and policy != "deepsets":
            raise ValueError(f"the integral memory (integral={integral!r}) is an input of the deepsets policy")
        if decision_period is not None and (frame_stack > 1 or kind.recurrent):
            raise ValueError(
                "a decision_period (action repeat) needs a memoryless policy (frame_stack 1, not recurrent)"
            )
        listed = [scenarios] if isinstance(scenarios, (str, Scenario)) else list(scenarios)
        self.algo, self.seed, self.out = algo, checks.integer(seed, "seed", minimum=0), Path(out)
        self.overrides = dict(overrides) if horizon is None else dict(overrides, horizon=horizon)
        self.scenarios = [make_scenario(sc, **self.overrides) for sc in listed]
        self.scenario_name = ", ".join(sc.name for sc in self.scenarios)
        reward_config = RewardConfig(reward, w_position=reward_scale, w_velocity=0.1 * reward_scale)
        if action_bound == "reach":  # actuator parity: the force range covers every training scenario's u_max
            bounds = [s.u_max for s in self.scenarios if np.isfinite(s.u_max)]
            action_bound = 1.0 if base or not bounds else max(1.0, max(bounds) / action_scale)
        elif isinstance(action_bound, str):
            raise ValueError(f"action_bound must be a positive number or 'reach', got {action_bound!r}")
        self.streams = fresh_streams(self.scenarios) if fresh else {}
        env = FollowerVecEnv(
            self.scenarios,
            num_worlds,
            action_scale=action_scale,
            action_bound=action_bound,
            reward=reward_config,
            features=features,
            obs_max_degree=obs_max_degree,
            decision_period=decision_period,
            base=base,
            integral=integral,
            fresh=self.streams,
            **self.overrides,
        )
        # with fresh formations the listed members are validation only; the gap is measured on as many
        # formations the run trains on (the first ones of each stream)
        self.trained_on = [
            make_scenario(f"{d}@{st.item.seeds[st.first + k]}", **self.overrides)
            for d, st in self.streams.items()
            for k in range(min(PROBE_FORMATIONS, len(st.item.seeds) - st.first))
        ]
        if self.seed + env.num_envs > VALIDATION_SEEDS[0]:
            raise ValueError(
                f"seed {seed} + {env.num_envs} rows would reach the validation seeds "
                f"({VALIDATION_SEEDS[0]} and up); use a smaller seed"
            )
        env.seed(self.seed)
        self.env, layout = env, env.layout
        if curriculum is not None:
            curriculum = checks.real(curriculum, "curriculum", positive=True)
            if curriculum > 1:
                raise ValueError(f"curriculum is the first start scale, in (0, 1]; got {curriculum}")
            env.start_scale = curriculum
        self.curriculum = curriculum
        decision_dt = decision_period or self.scenarios[0].control_dt
        hyper = hyperparameters(
            algo,
            policy,
            env.num_envs,
            decision_dt,
            gamma_horizon=gamma_horizon,
            use_sde=use_sde,
            log_std_init=log_std_init,
            n_steps=n_steps,
            n_epochs=n_epochs,
            learning_rate=learning_rate,
        )
        venv = VecMonitor(env)
        if frame_stack > 1:
            venv = VecFrameStack(venv, frame_stack)
        if normalize or policy == "deepsets":  # deepsets: rewards only (observations have fixed scales)
            venv = VecNormalize(venv, norm_obs=normalize, norm_reward=True, clip_obs=10.0, gamma=hyper["gamma"])
        self.venv = venv
        self.config = {
            "name": name or f"{algo}{'-stack' + str(frame_stack) if frame_stack > 1 else ''}",
            "algo": algo,
            "policy": policy,
            "scenario": self.scenario_name,
            "scenarios": [sc.name for sc in self.scenarios],
            "overrides": self.overrides,
            "reward": asdict(reward_config),
            "action_scale": action_scale,
            "action_bound": env.maps[0].bound,
            "base": base,
            "base_gains": tuned_gains(base) if base else None,
            "gate_eps": GATE_EPS,
            "decision_period": decision_period,
            "curriculum": curriculum,
            "integral": True if integral == "plain" else integral or False,
            "features": features,
            "frame_stack": frame_stack,
            "normalize": normalize,
            "num_worlds": num_worlds,
            "rows": env.num_envs,
            "seed": self.seed,
            "obs_max_degree": obs_max_degree,
            "fresh": bool(fresh),
            "layout": {"max_degree": layout.max_degree, "d": layout.d, "size": layout.size},
            "observation_names": layout.names(),
            "hyperparameters": _jsonable(hyper),
            "versions": versions(),
        }
        kwargs = dict(hyper)
        kwargs["policy_kwargs"] = policy_kwargs(self.config)
        self.model = algo_class(algo)(policy_name(algo), venv, seed=self.seed, device="cpu", verbose=0, **kwargs)
        self.model.set_logger(make_logger(self.log_formats, self.out / "logs", self.config))
        if base is not None:  # a residual starts as its base: zero mean correction
            net = self.model.policy.action_net
            torch.nn.init.zeros_(net.weight)
            torch.nn.init.zeros_(net.bias)
        self.curve: list[dict] = []
        self.best = np.inf
        self.t0 = time.perf_counter()

    def policy(self) -> RLPolicy:
        return RLPolicy(self.model, self.config, obs_rms=obs_rms_of(self.venv))

    def evaluate_now(self, timesteps: int) -> dict:
        if self.trained_on:  # the generalisation gap: formations it trains on against the held-out formations
            held = [s for s in self.scenarios if "@" in s.name]
            parts = [
                evaluate(self.policy(), group)
                for group in ([s for s in self.scenarios if "@" not in s.name], held)
                if group
            ]
            n = [len(self.scenarios) - len(held), len(held)][-len(parts) :]  # scenarios per part, equal seeds each
            res = {k: float(np.average([p[k] for p in parts], weights=n)) for k in parts[0]}
            seen = evaluate(self.policy(), self.trained_on)
            res.update(
                heldout_objective=parts[-1]["objective"],
                heldout_success_rate=parts[-1]["success_rate"],
                train_objective=seen["objective"],
                train_success_rate=seen["success_rate"],
            )
        else:
            res = evaluate(self.policy(), self.scenarios)
        res.update(timesteps=int(timesteps), wall_time_s=round(time.perf_counter() - self.t0, 1))
        for key, value in res.items():  # in SB3's log at its next dump
            self.model.logger.record(f"eval/{key}", value)
        self.curve.append(res)
        if res["objective"] < self.best:
            self.best = res["objective"]
            self.save(self.out / "best.zip", extra={"evaluation": res, "timesteps": int(timesteps)})
        return res

    def save(self, path: Path, extra: dict | None = None) -> None:
        config = dict(self.config, obs_rms=obs_rms_of(self.venv), **(extra or {}))
        if self.streams:  # what the fresh formations were, so far
            config["fresh_formations"] = [st.record() for st in self.streams.values()]
        with atomic_path(path) as tmp:
            self.model.save(tmp)
            # SB3 appends .zip when the name lacks it; the temporary name keeps the suffix
        write_json(config_path(path), config)

    def learn(self, timesteps: int, eval_every: int = 50_000, progress: bool = True) -> dict:
        timesteps = checks.integer(timesteps, "timesteps", minimum=1)
        eval_every = checks.integer(eval_every, "eval_every", minimum=1)
        # SB3 steps in whole chunks (a rollout of n_steps x rows, or one step of every row): asking for
        # a multiple makes the progress bar end at its total instead of overshooting it
        chunk = self.model.n_envs * getattr(self.model, "n_steps", 1)
        asked, timesteps = timesteps, -(-timesteps // chunk) * chunk
        if timesteps != asked:
            import warnings

            warnings.warn(
                f"{asked} steps run as {timesteps}: {self.model.__class__.__name__} steps in whole chunks of "
                f"{chunk} ({self.model.n_envs} follower rows × {getattr(self.model, 'n_steps', 1)} steps)",
                stacklevel=2,
            )
        self.evaluate_now(0)
        self.model.learn(timesteps, callback=_EvalCallback(self, eval_every, timesteps), progress_bar=progress)
        last = self.curve[-1]
        final = (
            last
            if last["timesteps"] > self.model.num_timesteps - chunk
            else self.evaluate_now(self.model.num_timesteps)
        )  # the callback's evaluation in the last rollout is the final one
        wall = time.perf_counter() - self.t0
        self.save(
            self.out / "model.zip",
            extra={"evaluation": final, "timesteps": int(self.model.num_timesteps), "wall_time_s": round(wall, 1)},
        )
        best = json.loads(config_path(self.out / "best.zip").read_text())
        best["wall_time_s"] = round(wall, 1)  # the run's, for the record; the weights are the selected ones
        best["timesteps_run"] = int(self.model.num_timesteps)
        write_json(config_path(self.out / "best.zip"), best)
        self._write_curve()
        self.model.logger.close()
        return {
            "final": final,
            "best": best["evaluation"],
            "best_objective": self.best,
            "wall_time_s": wall,
            "timesteps": int(self.model.num_timesteps),
        }

    def _write_curve(self) -> None:
        keys = list(self.curve[0])
        write_text(
            self.out / "learning_curve.csv",
            "\n".join([",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in self.curve]) + "\n",
        )
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from bearing_env.io import save_figure

        steps = [r["timesteps"] for r in self.curve]
        gap = "train_objective" in self.curve[0]
        fig, axes = plt.subplots(1, 2 if gap else 1, figsize=(11 if gap else 6, 4), dpi=110, squeeze=False)
        ax = axes[0, 0]
        ax.plot(
            steps,
            [r["objective"] for r in self.curve],
            marker="o",
            label="validation (selection): fixed scenarios + held-out formations" if gap else "validation seeds",
        )
        if gap:
            ax.plot(steps, [r["heldout_objective"] for r in self.curve], marker="^", label="held-out formations")
            ax.plot(steps, [r["train_objective"] for r in self.curve], marker="s", label="formations it trains on")
            ax.legend()
            sax = axes[0, 1]
            sax.plot(steps, [r["heldout_success_rate"] for r in self.curve], marker="^", label="held-out formations")
            sax.plot(steps, [r["train_success_rate"] for r in self.curve], marker="s", label="formations it trains on")
            sax.set_xlabel("environment steps (rows)")
            sax.set_ylabel("success rate (final error < threshold, no failure)")
            sax.set_title("the generalisation gap")
            sax.legend()
            sax.grid(alpha=0.3)
        ax.set_xlabel("environment steps (rows)")
        ax.set_ylabel("mean log10 RMS position error (m), validation seeds")
        ax.set_title(f"{self.config['name']} on {self.scenario_name}"[:80])
        ax.grid(alpha=0.3)
        fig.tight_layout()
        save_figure(fig, self.out / "learning_curve.png")
        plt.close(fig)


def train(
    algo="ppo",
    scenarios="paper_case1",
    timesteps=100_000,
    seed=0,
    out="results/train",
    eval_every=50_000,
    progress=True,
    **kwargs,
) -> dict:
    """Train one policy; returns the final and best evaluations (see the module docstring)."""
    trainer = Trainer(algo, scenarios, seed=seed, out=out, **kwargs)
    return trainer.learn(timesteps, eval_every=eval_every, progress=progress)


# bearing_env.suite.FIT_FORMATIONS: formations of each train distribution a run trains on (one VecEnv part each);
# with fresh formations: the held-out validation formations, the run trains on the others
PROBE_FORMATIONS = 16  # with fresh formations: trained-on formations per distribution evaluated beside validation


def fresh_streams(scenarios) -> dict:
    """For the distributions whose members are among ``scenarios``: a FormationStream of the members
    after the listed ones (the listed are left to validation)."""
    from bearing_env.registry import SCENARIOS

    from .vec_env import FormationStream

    listed: dict[str, set] = {}
    for sc in scenarios:
        dist, at, seed = sc.name.partition("@")
        if at:
            listed.setdefault(dist, set()).add(int(seed))
    out = {}
    for dist, seeds in listed.items():
        item = SCENARIOS.get(dist)
        first = max(item.seeds.index(s) for s in seeds) + 1
        out[dist] = FormationStream(item, first)
    return out


def training_scenarios(scenarios=None, suite: str | None = None, formations: int = FIT_FORMATIONS) -> list[str]:
    """The scenarios to train on: ``scenarios`` as given, else the train split of ``suite``
    (default ``default+2d+sampled``, the shipped 2-D entries' split), a distribution as its first
    ``formations`` members (``NAME@SEED``); a test scenario (or a member of one) is refused."""
    from bearing_env.registry import SCENARIOS, list_scenarios, member_names
    from bearing_env.registry import suite as suite_items

    if suite or not scenarios:
        scenarios = [
            name for it in suite_items(suite or "default+2d+sampled", "train") for name in member_names(it, formations)
        ]
    for name in scenarios:
        if SCENARIOS.get(name.partition("@")[0]).split == "test":
            raise ValueError(
                f"{name!r} is a test scenario; train on the train split: {', '.join(list_scenarios('train'))}"
            )
    return list(scenarios)


def resolve_options(
    algo: str = "ppo",
    policy: str | None = None,
    frame_stack: int = 1,
    decision_period: float | None = None,
    normalize: bool = True,
    features: str | None = None,
    **options,
) -> dict:
    """:func:`train` keywords with the defaults that depend on other options resolved: deepsets for
    ppo (mlp otherwise), a 0.05 s decision period for a memoryless policy (0 with a frame stack or
    recurrent_ppo), no own position and no VecNormalize for deepsets."""
    policy = policy or ("deepsets" if get_algo(algo).deepsets else "mlp")
    deepsets = policy == "deepsets"
    memoryless = frame_stack == 1 and not get_algo(algo).recurrent
    decision = decision_period if decision_period is not None else (0.05 if memoryless else 0.0)
    return dict(
        options,
        policy=policy,
        frame_stack=frame_stack,
        normalize=normalize and not deepsets,
        features=features or ("no_position" if deepsets else "all"),
        decision_period=decision or None,
    )

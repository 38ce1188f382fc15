"""Training RL policies (PPO, SAC, RecurrentPPO) under the bearing-only observation.

``train(...)`` builds the native VecEnv (worlds × followers rows, one shared policy), wraps it in
VecMonitor (+ VecFrameStack, + VecNormalize), trains with a progress bar, evaluates on held-out
seeds every ``eval_every`` steps, and writes to ``out``: ``model.zip`` (final), ``best.zip``
(best evaluation), each with its config JSON (scenario, overrides, observation layout, scaling,
normalisation statistics, library versions), ``learning_curve.csv`` and ``learning_curve.png``,
and TensorBoard logs when tensorboard is installed.
"""
from __future__ import annotations

import importlib.util
import platform
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize

from bearing_env import RewardConfig, VectorBearingEnv, checks
from bearing_env.io import atomic_path, write_json, write_text
from bearing_env.rollout import SUCCESS_THRESHOLD, rollout

from .checkpoint import ALGOS, RLPolicy, algo_class, config_path, policy_name
from .vec_env import FollowerVecEnv

EVAL_SEEDS = tuple(range(10_000, 10_008))  # held out: training worlds are seeded below 10_000

HYPERPARAMETERS = {
    "ppo": dict(n_steps=256, batch_size=1024, n_epochs=10, learning_rate=3e-4, gamma=0.995, gae_lambda=0.95,
                clip_range=0.2, policy_kwargs=dict(net_arch=[128, 128], log_std_init=-1.0)),
    "recurrent_ppo": dict(n_steps=256, batch_size=1024, n_epochs=10, learning_rate=3e-4, gamma=0.995,
                          gae_lambda=0.95, policy_kwargs=dict(net_arch=[128], lstm_hidden_size=64,
                                                              log_std_init=-1.0)),
    "sac": dict(buffer_size=200_000, learning_starts=5_000, batch_size=256, gamma=0.995, train_freq=1,
                gradient_steps=4, policy_kwargs=dict(net_arch=[128, 128])),
}


def versions() -> dict:
    import gymnasium
    import numba
    import pettingzoo
    import stable_baselines3
    import torch

    out = {"python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
           "gymnasium": gymnasium.__version__, "pettingzoo": pettingzoo.__version__,
           "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__}
    if importlib.util.find_spec("sb3_contrib"):
        import sb3_contrib
        out["sb3_contrib"] = sb3_contrib.__version__
    return out


def _obs_rms(venv) -> dict | None:
    norm = venv if isinstance(venv, VecNormalize) else None
    if norm is None:
        return None
    return {"mean": norm.obs_rms.mean.tolist(), "var": norm.obs_rms.var.tolist(), "epsilon": norm.epsilon,
            "clip": norm.clip_obs}


def evaluate(policy, scenario: str, overrides: dict, seeds=EVAL_SEEDS, obs_max_degree: int = 0) -> dict:
    """Mean final position error (max over followers), success rate and failures on ``seeds``."""
    env = VectorBearingEnv(scenario, num_worlds=len(seeds), obs_max_degree=obs_max_degree, **overrides)
    r = rollout(policy, env, seed=list(seeds))
    final = r.position_error[-1].max(axis=1)
    failed = np.isin(r.reason, ["collision", "diverged"])
    return {"final_position_error": float(final.mean()),
            "final_velocity_error": float(r.velocity_error[-1].max(axis=1).mean()),
            "success_rate": float(np.mean((final < SUCCESS_THRESHOLD) & ~failed)),
            "failure_rate": float(failed.mean())}


class _EvalCallback(BaseCallback):
    def __init__(self, trainer, every: int):
        super().__init__()
        self.trainer, self.every, self.next_at = trainer, every, every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_at:
            self.next_at += self.every
            self.trainer.evaluate_now(self.num_timesteps)
        return True


class Trainer:
    """Holds one training run; see the module docstring."""

    def __init__(self, algo: str = "ppo", scenario="paper_case1", *, seed: int = 0, out="results/train",
                 num_worlds: int = 8, horizon: float = 20.0, frame_stack: int = 1, normalize: bool = True,
                 action_scale: float = 20.0, reward: str = "tracking", reward_scale: float = 1.0,
                 obs_max_degree: int = 0, features: str = "all",
                 name: str | None = None, **overrides):
        if algo not in ALGOS:
            raise ValueError(f"unknown algorithm {algo!r}; known: {list(ALGOS)}")
        if frame_stack < 1:
            raise ValueError(f"frame_stack must be >= 1, got {frame_stack}")
        self.algo, self.scenario, self.seed, self.out = algo, scenario, seed, Path(out)
        self.scenario_name = scenario if isinstance(scenario, str) else scenario.name
        self.overrides = dict(overrides, horizon=horizon)
        reward_config = RewardConfig(reward, w_position=reward_scale, w_velocity=0.1 * reward_scale)
        env = FollowerVecEnv(scenario, num_worlds, action_scale=action_scale, reward=reward_config, features=features,
                            obs_max_degree=obs_max_degree, **self.overrides)
        env.seed(seed)
        layout = env.vec.layout
        venv = VecMonitor(env)
        if frame_stack > 1:
            venv = VecFrameStack(venv, frame_stack)
        if normalize:
            venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0,
                                gamma=HYPERPARAMETERS[algo].get("gamma", 0.99))
        self.venv = venv
        self.config = {"name": name or f"{algo}{'-stack' + str(frame_stack) if frame_stack > 1 else ''}",
                       "algo": algo, "scenario": self.scenario_name,
                       "overrides": self.overrides, "reward": asdict(reward_config),
                       "action_scale": action_scale, "features": features, "frame_stack": frame_stack,
                       "normalize": normalize, "num_worlds": num_worlds, "seed": seed, "obs_max_degree": obs_max_degree,
                       "layout": {"max_degree": layout.max_degree, "d": layout.d, "size": layout.size},
                       "observation_names": layout.names(), "hyperparameters": HYPERPARAMETERS[algo],
                       "versions": versions()}
        tb = str(self.out / "tensorboard") if importlib.util.find_spec("tensorboard") else None
        self.model = algo_class(algo)(policy_name(algo), venv, seed=seed, device="cpu", verbose=0,
                                      tensorboard_log=tb, **HYPERPARAMETERS[algo])
        self.curve: list[dict] = []
        self.best = np.inf
        self.t0 = time.perf_counter()

    def policy(self) -> RLPolicy:
        return RLPolicy(self.model, self.config, obs_rms=_obs_rms(self.venv))

    def evaluate_now(self, timesteps: int) -> dict:
        res = evaluate(self.policy(), self.scenario, self.overrides, obs_max_degree=self.config["obs_max_degree"])
        res.update(timesteps=int(timesteps), wall_time_s=round(time.perf_counter() - self.t0, 1))
        self.curve.append(res)
        if res["final_position_error"] < self.best:
            self.best = res["final_position_error"]
            self.save(self.out / "best.zip", extra={"evaluation": res})
        return res

    def save(self, path: Path, extra: dict | None = None) -> None:
        config = dict(self.config, obs_rms=_obs_rms(self.venv), **(extra or {}))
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
        timesteps = -(-timesteps // chunk) * chunk
        self.evaluate_now(0)
        self.model.learn(timesteps, callback=_EvalCallback(self, eval_every), progress_bar=progress)
        final = self.evaluate_now(self.model.num_timesteps)
        wall = time.perf_counter() - self.t0
        self.save(self.out / "model.zip", extra={"evaluation": final, "timesteps": int(self.model.num_timesteps),
                                                 "wall_time_s": round(wall, 1)})
        self._write_curve()
        return {"final": final, "best_final_position_error": self.best, "wall_time_s": wall}

    def _write_curve(self) -> None:
        keys = list(self.curve[0])
        write_text(self.out / "learning_curve.csv",
                   "\n".join([",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in self.curve]) + "\n")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from bearing_env.io import save_figure

        fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
        steps = [r["timesteps"] for r in self.curve]
        ax.semilogy(steps, [r["final_position_error"] for r in self.curve], marker="o")
        ax.set_xlabel("environment steps (rows)")
        ax.set_ylabel("mean final position error (m), held-out seeds")
        ax.set_title(f"{self.config['name']} on {self.scenario_name}")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        save_figure(fig, self.out / "learning_curve.png")
        plt.close(fig)


def train(algo="ppo", scenario="paper_case1", timesteps=100_000, seed=0, out="results/train",
          eval_every=50_000, progress=True, **kwargs) -> dict:
    """Train one policy; returns the final and best evaluations (see the module docstring)."""
    trainer = Trainer(algo, scenario, seed=seed, out=out, **kwargs)
    return trainer.learn(timesteps, eval_every=eval_every, progress=progress)

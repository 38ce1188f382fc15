"""A trained SB3 checkpoint as a ``bearing_env.policy.Policy``.

``RLPolicy.load(path)`` reads ``path`` (the SB3 zip) and the config JSON beside it; ``act`` runs
the model deterministically on observations only, handling frame stacking, observation
normalisation and recurrent state through ``episode_start``. A checkpoint trained on another
observation layout is refused.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

from bearing_env.policy import PolicySpec

from .vec_env import feature_indices

ALGOS = ("ppo", "sac", "recurrent_ppo")


def algo_class(algo: str):
    if algo == "ppo":
        from stable_baselines3 import PPO
        return PPO
    if algo == "sac":
        from stable_baselines3 import SAC
        return SAC
    if algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO
        return RecurrentPPO
    raise ValueError(f"unknown algorithm {algo!r}; known: {list(ALGOS)}")


def config_path(path) -> Path:
    return Path(path).with_suffix(".json")


class RLPolicy:
    """An SB3 model plus the config it was trained with (layout, scaling, stacking, normalisation)."""

    def __init__(self, model, config: dict, obs_rms: dict | None = None):
        self.model, self.config = model, config
        self.obs_rms = obs_rms if obs_rms is not None else config.get("obs_rms")
        self.name = config.get("name", config["algo"])
        self.spec: PolicySpec | None = None

    @classmethod
    def load(cls, path) -> "RLPolicy":
        path = Path(path)
        cfg_file = config_path(path)
        if not path.exists():
            raise ValueError(f"no checkpoint at {path}")
        if not cfg_file.exists():
            raise ValueError(f"checkpoint {path} has no config {cfg_file.name} beside it")
        config = json.loads(cfg_file.read_text())
        model = algo_class(config["algo"]).load(path, device="cpu")
        return cls(model, config)

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None:
        want = self.config["layout"]
        have = {"max_degree": spec.layout.max_degree, "d": spec.layout.d, "size": spec.layout.size}
        if have != want:
            raise ValueError(f"checkpoint {self.name!r} was trained on observation layout {want}, the env has "
                             f"{have}; build the env with obs_max_degree={want['max_degree']} and d={want['d']}")
        self.spec, self.num_worlds = spec, num_worlds
        self._keep = feature_indices(spec.layout, self.config.get("features", "all"))
        rows = num_worlds * spec.n_f
        k = int(self.config.get("frame_stack", 1))
        self._stack = None
        if k > 1:
            box = spaces.Box(-np.inf, np.inf, (len(self._keep),), np.float32)
            self._stack = StackedObservations(rows, k, box)
        self._state = None
        self._fresh = True

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        n_f, d = self.spec.n_f, self.spec.d
        x = np.asarray(obs, dtype=np.float32).reshape(self.num_worlds * n_f, -1)[:, self._keep]
        starts = np.repeat(np.asarray(episode_start, bool), n_f)
        if self._stack is not None:
            if self._fresh:
                x = self._stack.reset(x)
            else:
                x, _ = self._stack.update(x, starts, [{} for _ in range(len(x))])
        self._fresh = False
        if self.obs_rms is not None:
            r = self.obs_rms
            # as VecNormalize: float32 observations, float64 statistics
            x = np.clip((x - np.asarray(r["mean"])) / np.sqrt(np.asarray(r["var"]) + r["epsilon"]),
                        -r["clip"], r["clip"]).astype(np.float32)
        actions, self._state = self.model.predict(x, state=self._state, episode_start=starts, deterministic=True)
        u = np.clip(actions, -1.0, 1.0).reshape(self.num_worlds, n_f, d) * self.config["action_scale"]
        return u.astype(np.float64)

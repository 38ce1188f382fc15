"""A native stable-baselines3 VecEnv over the batched env, with parameter sharing.

Rows are (world, follower) pairs: row r is follower ``r % n_f`` of world ``r // n_f``, so
``num_envs = B · n_f`` and one policy acts for every follower. All worlds step in one batched
call. A world that ends is reset at once (SB3's autoreset): its rows get ``terminal_observation``
and ``TimeLimit.truncated`` (True for a horizon end, False for collision/divergence) in ``info``,
so bootstrapping treats truncation correctly.

Actions are in [-1, 1]^d and scaled to forces by ``action_scale`` (physical bound ``u_max`` still
applies). Observations are float32 copies of the env's; ``features="no_position"`` lets the agent
drop its own absolute position (non-stationary while the formation travels), never adding anything.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from bearing_env import VectorBearingEnv


FEATURES = ("all", "no_position")


def feature_indices(layout, features: str = "all") -> np.ndarray:
    """Indices of the observation entries a policy uses: all, or all but its own position p_i."""
    if features not in FEATURES:
        raise ValueError(f"unknown features {features!r}; use one of {FEATURES}")
    keep = np.arange(layout.size)
    if features == "no_position":
        keep = np.delete(keep, np.arange(layout.size)[layout.p])
    return keep


class FollowerVecEnv(VecEnv):
    """``num_worlds`` worlds of ``scenario``; see the module docstring."""

    def __init__(self, scenario="paper_case1", num_worlds: int = 8, *, action_scale: float = 20.0,
                 reward="tracking", features: str = "all", **overrides):
        self.render_mode = None
        self.vec = VectorBearingEnv(scenario, num_worlds=num_worlds, reward=reward, **overrides)
        if not (np.isfinite(action_scale) and action_scale > 0):
            raise ValueError(f"action_scale must be positive and finite, got {action_scale}")
        self.action_scale = float(action_scale)
        self.n_f, self.d, self.num_worlds = self.vec.n_f, self.vec.d, num_worlds
        self.features = features
        self._keep = feature_indices(self.vec.layout, features)
        obs_space = self.vec.observation_space
        observation_space = spaces.Box(obs_space.low[self._keep].astype(np.float32),
                                       obs_space.high[self._keep].astype(np.float32), dtype=np.float32)
        action_space = spaces.Box(-1.0, 1.0, (self.d,), np.float32)
        super().__init__(num_worlds * self.n_f, observation_space, action_space)
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ core API

    def reset(self):
        """Reset every world; world w takes the seed of its first row (``seed()`` sets them)."""
        obs, _ = self.vec.reset(seed=self._seeds[:: self.n_f], options=self._options[0] or None)
        self._reset_seeds()
        self._reset_options()
        return self._flat(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        a = np.clip(self._actions.reshape(self.num_worlds, self.n_f, self.d), -1.0, 1.0)
        self._actions = None
        obs, rew, term, trunc, info = self.vec.step(a * self.action_scale)
        done_world = term | trunc
        flat_obs = self._flat(obs)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done_world.any():
            for w in np.flatnonzero(done_world):
                for f in range(self.n_f):
                    r = w * self.n_f + f
                    infos[r] = {"terminal_observation": flat_obs[r].copy(),
                                "TimeLimit.truncated": bool(trunc[w] and not term[w]),
                                "reason": str(info["reason"][w])}
            new_obs, _ = self.vec.reset_worlds(done_world)
            flat_obs = self._flat(new_obs)
        dones = np.repeat(done_world, self.n_f)
        return flat_obs, rew.reshape(-1).astype(np.float32), dones, infos

    def _flat(self, obs: np.ndarray) -> np.ndarray:
        return obs.reshape(self.num_envs, -1)[:, self._keep].astype(np.float32)

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ SB3 plumbing

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        target = self if attr_name in self.__dict__ or hasattr(type(self), attr_name) else self.vec
        return [getattr(target, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.vec, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        method = getattr(self.vec, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]

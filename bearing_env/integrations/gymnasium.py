"""Gymnasium forms of the env: :class:`SingleFollowerEnv`, one follower learning while the others are
scripted (a :class:`bearing_env.policy.Policy` acting for all of them, or no force), and
:class:`FollowerVectorEnv`, a ``gymnasium.vector.VectorEnv`` with one sub-environment per follower of
every world (parameter sharing: one policy acts for all of them), autoresetting in Gymnasium's
next-step mode.

    from baselines import make_baseline
    from bearing_env.integrations.gymnasium import SingleFollowerEnv
    env = SingleFollowerEnv("case2", follower=1, others=make_baseline("pd-tuned"))
    obs, info = env.reset(seed=0)                    # follower 1's own observation row
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The spaces, the reward, termination and info are the batched env's for that follower (one world):
the observation is its row (``bearing_env.vector``), the reward its per-step reward, ``info`` the
``INFO_KEYS`` of its row. Any SB3 algorithm trains on it as on any Gymnasium env.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import checks
from ..policy import spec_of
from ..vector import INFO_KEYS, PER_WORLD, VectorBearingEnv, check_array, obs_dtype_of, observation_box


class SingleFollowerEnv(gymnasium.Env):
    """Follower ``follower`` (0-based among the followers) of ``scenario`` as a Gymnasium env; ``others``
    acts for every follower each step (its row for the learner is replaced by the learner's action);
    None: the others apply no force. Observations in ``obs_dtype`` (float32 by default, as the PettingZoo
    form; the others act on the kernels' float64). Other keywords go to :class:`~bearing_env.VectorBearingEnv`."""

    metadata = {"render_modes": []}

    def __init__(self, scenario="paper_case1", follower: int = 0, others=None, obs_dtype="float32", **kwargs):
        self.obs_dtype = obs_dtype_of(obs_dtype)
        self.vec = VectorBearingEnv(scenario, num_worlds=1, **kwargs)
        if not 0 <= checks.integer(follower, "follower") < self.vec.n_f:
            raise ValueError(f"follower must be 0..{self.vec.n_f - 1} (the scenario's followers), got {follower!r}")
        self.follower = int(follower)
        if others is not None and not (
            callable(getattr(others, "reset", None)) and callable(getattr(others, "act", None))
        ):
            raise ValueError(f"others must be a Policy (reset and act) or None, got {type(others).__name__}")
        self.others = others
        self.observation_space = observation_box(self.vec.observation_space, self.obs_dtype)
        self.action_space = self.vec.action_space
        self._obs: np.ndarray | None = None
        self._start = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, info = self.vec.reset(seed=seed, options=options)
        if self.others is not None:
            self.others.reset(spec_of(self.vec), 1, seed=seed)
        self._obs, self._start = obs, True
        return obs[0, self.follower].astype(self.obs_dtype), self._info(info)

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        a = check_array(action, (self.vec.d,), "action")
        u = (
            np.zeros((1, self.vec.n_f, self.vec.d))
            if self.others is None
            else np.array(self.others.act(self._obs, np.array([self._start])), dtype=np.float64)
        )
        u[0, self.follower] = a
        obs, rew, terminated, truncated, info = self.vec.step(u)
        self._obs, self._start = obs, False
        if terminated[0] or truncated[0]:
            self._obs = None  # the episode has ended: reset() first
        return (
            obs[0, self.follower].astype(self.obs_dtype),
            float(rew[0, self.follower]),
            bool(terminated[0]),
            bool(truncated[0]),
            self._info(info),
        )

    def _info(self, info: dict) -> dict:
        f = self.follower
        return {k: info[k][0].item() if k in PER_WORLD else info[k][0, f].item() for k in INFO_KEYS}


class FollowerVectorEnv(VectorEnv):
    """``num_worlds`` worlds of ``scenario`` as a Gymnasium vector env of ``num_worlds · n_f`` follower rows
    (row ``b n_f + f``: follower f of world b): ``single_observation_space`` and ``single_action_space`` are
    one follower's, rewards are per row, a world's rows end together. Next-step autoreset: the step after a
    world ended resets it (its rows' actions are ignored, their reward is 0) and returns its first
    observations; the world's next episode continues its seed's stream. ``info`` holds the INFO_KEYS per
    row; observations in ``obs_dtype`` (float32 by default). Other keywords go to
    :class:`~bearing_env.VectorBearingEnv`."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, scenario="paper_case1", num_worlds: int = 1, obs_dtype="float32", **kwargs):
        self.obs_dtype = obs_dtype_of(obs_dtype)
        self.vec = VectorBearingEnv(scenario, num_worlds=num_worlds, **kwargs)
        self.num_envs = self.vec.num_worlds * self.vec.n_f
        self.single_observation_space = observation_box(self.vec.observation_space, self.obs_dtype)
        self.single_action_space = self.vec.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._ended = np.zeros(self.vec.num_worlds, dtype=bool)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.vec.reset(seed=seed, options=options)
        self._ended[:] = False
        return self._rows(obs), self._infos(info)

    def step(self, actions):
        B, n_f, d = self.vec.num_worlds, self.vec.n_f, self.vec.d
        u = check_array(actions, (self.num_envs, d), "actions").reshape(B, n_f, d)
        obs, rew, terminated, truncated, info = self.vec.step(u, only_running=True)  # ended worlds stay as they are
        rew, terminated, truncated = rew.copy(), terminated.copy(), truncated.copy()
        due = np.flatnonzero(self._ended)
        if len(due):  # next-step autoreset: the worlds that ended last step start their next episode
            obs, info = self.vec.reset_worlds(due)
            rew[due], terminated[due], truncated[due] = 0.0, False, False
        self._ended = terminated | truncated
        return (
            self._rows(obs),
            rew.reshape(-1).astype(np.float64),
            np.repeat(terminated, n_f),
            np.repeat(truncated, n_f),
            self._infos(info),
        )

    def _rows(self, obs: np.ndarray) -> np.ndarray:
        return obs.reshape(self.num_envs, -1).astype(self.obs_dtype)

    def _infos(self, info: dict) -> dict:
        n_f = self.vec.n_f
        return {k: np.repeat(info[k], n_f) if k in PER_WORLD else np.asarray(info[k]).reshape(-1) for k in INFO_KEYS}


__all__ = ["FollowerVectorEnv", "SingleFollowerEnv"]

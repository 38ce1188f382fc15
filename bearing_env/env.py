"""PettingZoo ParallelEnv of bearing-only leader–follower formation tracking.

One agent per follower, named ``follower_{i}`` with ``i`` the agent's index in the scenario
(leaders are 0..n_l-1 and are not agents: they move with v_r(t) on their own);
``env.follower_index[agent]`` is its row among the followers, from 0 (the row of the batched env's
arrays, of ``info``'s per-follower values and of ``bearing_env.Rollout``).

Observation: a flat float32 ``Box`` (``obs_dtype``; the kernels compute in float64, and
``obs_dtype="float64"`` gives their values unrounded) identical for every follower, per neighbour slot
``[mask, g_ij, ġ_ij, g*_ij]`` padded to the largest degree, then own ``p_i, v_i``; named slices in
``env.layout`` (``env.layout.unpack(obs)``). No distances, no neighbour states, no leader velocity.
Action: force ``u_i ∈ R^d``, ``Box(-u_max, u_max)``; larger values are clipped and counted in
``info[agent]["clipped"]``.

Reward, termination (``collision``, ``diverged``) and truncation (``horizon``, after
``max_cycles`` steps) are those of :mod:`bearing_env.vector`. ``info[agent]`` has the keys of every
env form (``INFO_KEYS``, docs/integrations.md#info), flat and numeric so every adapter (TorchRL,
BenchMARL, RLlib, SuperSuit) takes it as is: ``reason`` an int code (``bearing_env.REASONS[code]``
names it: running, collision, diverged, horizon), ``clipped`` the number of clipped action
components, and the diagnostics a policy must not use, floats under the ``PRIVILEGED`` keys
(``privileged_position_error``, ``privileged_velocity_error``, ``privileged_bearing_error``,
``privileged_min_distance``, ``privileged_time``). ``state()`` is the full state (all positions,
then all velocities) for centralised critics.

Every agent has its own space objects (seeding one agent's action space leaves the others
alone) and the env has ``np_random`` (seeded by ``reset(seed)``) for wrappers that draw from it.

Arguments: ``scenario`` (a registered name or a Scenario), ``render_mode`` (``"rgb_array"`` or
``"human"``), ``reward`` (``"log"``, the default, ``"tracking"``, ``"bearing"`` or a RewardConfig), ``max_cycles``,
``normalized`` (learner-friendly spaces: observations in [-1, 1], ġ and v through tanh at
fixed scales, actions in [-1, 1] meaning ±u_max; :mod:`bearing_env.vector`; off by default and on
the leaderboard), ``obs_dtype`` (``"float32"``, the default, as PettingZoo's and TorchRL's own envs
and networks; or ``"float64"``), and any
Scenario field as an override (``control_dt=1e-4, substeps=1``). ``reset(seed, options)`` takes
``options={"follower_positions": (n_f, d), "follower_velocities": (n_f, d)}`` or ``{"start_scale": x}``
(drawn starts at x ∈ [0, 1] of their offset from the targets).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec

from .vector import INFO_KEYS, PER_WORLD, VectorBearingEnv, check_array, obs_dtype_of, observation_box


class BearingFormationEnv(ParallelEnv):
    """See the module docstring."""

    metadata: dict[str, Any] = {
        "render_modes": ["human", "rgb_array"],
        "name": "bearing_formation_v0",
        "is_parallelizable": True,
        "render_fps": 20,
    }

    def __init__(self, scenario="paper_case1", render_mode: str | None = None, obs_dtype="float32", **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; use one of {self.metadata['render_modes']}")
        self.obs_dtype = obs_dtype_of(obs_dtype)
        self.render_mode = render_mode
        self.vec = VectorBearingEnv(scenario, num_worlds=1, **kwargs)
        self.scenario = s = self.vec.scenario
        self.layout = self.vec.layout
        self.possible_agents = [f"follower_{i}" for i in range(s.n_l, s.n)]
        self.follower_index = {a: f for f, a in enumerate(self.possible_agents)}  # follower_{n_l + f} -> f
        self.agents: list[str] = []
        self.state_space = self.vec.state_space
        box = observation_box(self.vec.observation_space, self.obs_dtype), self.vec.action_space
        self._spaces = {a: tuple(copy.deepcopy(b) for b in box) for a in self.possible_agents}  # one per agent
        self.np_random = np.random.default_rng()
        self._renderer: Any = None  # a bearing_env.render.Renderer once render() is called

    @property
    def max_cycles(self) -> int:
        return self.vec.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.vec.set_max_cycles(value)
        box = self.vec.observation_space  # the position bounds follow the leaders' path over the horizon
        for obs_space, _ in self._spaces.values():
            obs_space.low[:], obs_space.high[:] = box.low, box.high

    def observation_space(self, agent):
        self._check_agent(agent)
        return self._spaces[agent][0]

    def action_space(self, agent):
        self._check_agent(agent)
        return self._spaces[agent][1]

    def _check_agent(self, agent):
        if agent not in self.follower_index:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")

    def reset(self, seed=None, options=None):
        options = dict(options or {})
        options.pop("options", None)  # pettingzoo's api test passes a dummy key
        obs, info = self.vec.reset(seed=seed, options=options)
        if seed is not None:
            self.np_random = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        if self._renderer is not None:
            self._renderer.clear()
        return self._per_agent_obs(obs[0]), self._per_agent_info(info)

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() before step()")
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict keyed by agent name, got {type(actions).__name__}")
        missing = set(self.agents) - set(actions)
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"unknown agent(s) {sorted(unknown)} in actions; agents are {self.agents}")
        if missing:
            raise ValueError(f"no action for agent(s) {sorted(missing)}")
        u = np.stack([check_array(actions[a], (self.scenario.d,), f"action of {a}") for a in self.agents])
        obs, rew, term, trunc, info = self.vec.step(u[None])
        agents = self.agents
        if term[0] or trunc[0]:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return (
            self._per_agent_obs(obs[0], agents),
            self._per_agent(rew[0].astype(float), agents),
            {a: bool(term[0]) for a in agents},
            {a: bool(trunc[0]) for a in agents},
            self._per_agent_info(info, agents),
        )

    def _per_agent(self, rows, agents=None):
        return {a: rows[self.follower_index[a]] for a in (agents or self.agents)}

    def _per_agent_obs(self, rows, agents=None):
        return self._per_agent(rows.astype(self.obs_dtype), agents)  # float64 kernels, obs_dtype out

    def _per_agent_info(self, info, agents=None):
        """The vector env's info of world 0, one dict per agent: the same keys, Python scalars."""
        return {
            a: {
                k: info[k][0].item() if k in PER_WORLD else info[k][0, self.follower_index[a]].item() for k in INFO_KEYS
            }
            for a in agents or self.agents
        }

    def state(self) -> np.ndarray:
        return self.vec.state()[0]

    def render(self, mode: str | None = None):
        """A frame in ``render_mode`` (``mode``, as RLlib passes it, must match it if given)."""
        if mode is not None and mode != self.render_mode:
            raise ValueError(
                f"render(mode={mode!r}) but the env was made with render_mode={self.render_mode!r}; "
                "pass render_mode to parallel_env()"
            )
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from .render import Renderer  # matplotlib only when rendering

            self._renderer = Renderer(self.scenario, self.render_mode)
        return self._renderer.draw(self.vec.positions()[0], self.vec.targets()[0], float(self.vec.sim.time[0]))

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def raw_env(scenario="paper_case1", **kwargs) -> BearingFormationEnv:
    """The ParallelEnv without wrappers."""
    return BearingFormationEnv(scenario, **kwargs)


def parallel_env(scenario="paper_case1", **kwargs) -> BearingFormationEnv:
    """The ParallelEnv (see the module docstring for arguments)."""
    return raw_env(scenario, **kwargs)


def env(scenario="paper_case1", **kwargs):
    """The AEC form, via ``parallel_to_aec`` (which adds PettingZoo's order-enforcing wrapper)."""
    return parallel_to_aec(raw_env(scenario, **kwargs))

"""A native stable-baselines3 VecEnv over the batched env, with parameter sharing.

Rows are (world, follower) pairs of one or several scenarios ("parts", each a
:class:`VectorBearingEnv` of ``num_worlds`` worlds, all padded to one observation layout): part k's
rows follow part k-1's, and within a part row r is follower ``r % n_f`` of world ``r // n_f``. One
policy acts for every follower of every scenario, so a VecEnv over a whole train split trains on
the distribution the test split draws from. All worlds of a part step in one batched call. A world
that ends is reset at once (SB3's autoreset): its rows get ``terminal_observation`` and
``TimeLimit.truncated`` (True for a horizon end, False for collision/divergence) in ``info``, so
bootstrapping treats truncation correctly.

Actions are in [-A, A]^d (``action_bound`` A, 1 by default) and become forces through
:class:`agents.features.ActionMap` (a scale, or a gated residual on a registered baseline); the
physical bound ``u_max`` still applies. With a
``decision_period`` (seconds, a multiple of every part's control period) an action is held for
that long (action repeat); the base of a residual still acts every control period; the reward is
the mean over the held steps. Observations are float32 copies of the env's; ``features=
"no_position"`` drops the agent's own absolute position (non-stationary while the formation
travels). ``integral=True`` (or "gated") appends each follower's memory z_i (agents.features, eq. integral),
kept per part by :class:`agents.memory.BearingIntegral` at every decision from the follower's own
observations and zeroed when its world restarts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from bearing_env import VectorBearingEnv, checks
from bearing_env.policy import spec_of
from bearing_env.registry import make_scenario
from bearing_env.scenarios import Scenario
from bearing_env.vector import DEFAULT_REWARD

from .features import ActionMap
from .memory import GATE_EPS, INTEGRAL_LIMIT, BearingIntegral, integral_mode


def repeats(decision_period: float | None, control_dt: float) -> int:
    """Control periods per decision: 1 without a decision period, else decision_period / control_dt."""
    if decision_period is None:
        return 1
    decision_period = checks.real(decision_period, "decision_period", positive=True)
    k = round(decision_period / control_dt)
    if k < 1 or abs(k * control_dt - decision_period) > 1e-9 * decision_period:
        raise ValueError(f"decision_period {decision_period} s is not a multiple of the control period {control_dt} s")
    return k


class FormationStream:
    """Fresh formations of one registered train distribution for :class:`FollowerVecEnv`, each used once
    (then the seeds again, counted in ``passes``): its members from seed index ``first`` on (the ones
    before are left to validation), kept in buckets by follower count so that a part always gets a
    formation of its own size. The VecEnv's layout holds :attr:`max_degree` neighbours, so none is
    skipped (one with more than a layout holds would be, counted in ``skipped``)."""

    def __init__(self, item, first: int):
        if item.distribution is None:
            raise ValueError(f"{item.name!r} is not a distribution: fresh formations come from a distribution")
        if first >= len(item.seeds):
            raise ValueError(f"{item.name!r} has {len(item.seeds)} formations; none left after the first {first}")
        self.item, self.first = item, int(first)
        self.buckets: dict[int, list] = {}
        self.episodes = self.drawn = self.skipped = self.passes = 0
        self._next = self.first

    @property
    def max_degree(self) -> int:
        """The most neighbours a member can have (every other agent): the layout that holds them all."""
        dist = self.item.distribution
        return dist.n_f[1] + dist.n_l[1] - 1

    def next(self, n_f: int, max_degree: int):
        from bearing_env.registry import _member

        while not self.buckets.get(n_f):
            if self._next == len(self.item.seeds):
                self._next, self.passes = self.first, self.passes + 1
            scenario = _member(self.item, self.item.seeds[self._next])
            self._next += 1
            self.drawn += 1
            if scenario.max_degree > max_degree:
                self.skipped += 1
                continue
            self.buckets.setdefault(scenario.n_f, []).append(scenario)
        self.episodes += 1
        return self.buckets[n_f].pop(0)

    def record(self) -> dict:
        return {
            "distribution": self.item.name,
            "first_seed_index": self.first,
            "episodes": self.episodes,
            "formations_drawn": self.drawn,
            "skipped_for_degree": self.skipped,
            "passes": self.passes,
        }


class FollowerVecEnv(VecEnv):
    """``num_worlds`` worlds of each of ``scenarios`` (a name, a Scenario or a list of them); see the
    module docstring. ``base``: a registered baseline name, for a residual policy. ``fresh``: for
    distribution names, a :class:`FormationStream` each; a part that is a member of one (``NAME@SEED``)
    plays a new formation of its size from the stream every episode, never the one it was listed with."""

    def __init__(
        self,
        scenarios="paper_case1",
        num_worlds: int = 8,
        *,
        action_scale: float = 20.0,
        action_bound: float = 1.0,
        reward=DEFAULT_REWARD,
        features: str = "all",
        obs_max_degree: int = 0,
        decision_period: float | None = None,
        base: str | None = None,
        gate_eps: float = GATE_EPS,
        integral: bool | str = False,
        max_cycles: int | None = None,
        fresh: dict | None = None,
        **overrides,
    ):
        self.render_mode = None
        listed = [scenarios] if isinstance(scenarios, (str, Scenario)) else list(scenarios)
        if not listed:
            raise ValueError("scenarios: give at least one scenario")
        built = [make_scenario(s, **overrides) for s in listed]
        self.fresh = dict(fresh or {})  # distribution name -> FormationStream: its parts change formation every episode
        if self.fresh and num_worlds != 1:
            raise ValueError("fresh formations need num_worlds=1 (one world per formation, a new one every episode)")
        self._overrides, self._max_cycles, self._reward = overrides, max_cycles, reward
        dims = sorted({s.d for s in built})
        if len(dims) > 1:
            raise ValueError(f"scenarios mix dimensions {dims} ({[s.name for s in built]}); one policy acts in one d")
        D = max(
            [checks.integer(obs_max_degree, "obs_max_degree", minimum=0)]
            + [s.max_degree for s in built]
            + [stream.max_degree for stream in self.fresh.values()]
        )
        self.parts = [
            VectorBearingEnv(s, num_worlds=num_worlds, reward=reward, obs_max_degree=D, max_cycles=max_cycles)
            for s in built
        ]
        self.repeat = [repeats(decision_period, s.control_dt) for s in built]
        if base is not None:
            from baselines import make_baseline
        self.maps = [
            ActionMap(action_scale, make_baseline(base) if base else None, gate_eps, action_bound) for _ in built
        ]
        self.num_worlds, self.d, self.layout = num_worlds, dims[0], self.parts[0].layout
        self.features, self.base, self.decision_period, self.gate_eps = features, base, decision_period, gate_eps
        self._keep = self.layout.features(features)
        rows = [num_worlds * v.n_f for v in self.parts]
        self._offsets = np.concatenate([[0], np.cumsum(rows)])
        low = np.min([v.observation_space.low for v in self.parts], axis=0)[self._keep]  # the union of the parts'
        high = np.max([v.observation_space.high for v in self.parts], axis=0)[self._keep]
        self.integrals = (
            [
                BearingIntegral(self.layout, num_worlds, v.n_f, k * s.control_dt, mode=integral)
                for v, k, s in zip(self.parts, self.repeat, built)
            ]
            if integral_mode(integral)
            else None
        )
        if self.integrals is not None:
            low, high = np.append(low, [-INTEGRAL_LIMIT] * self.d), np.append(high, [INTEGRAL_LIMIT] * self.d)
        observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        action_space = spaces.Box(-self.maps[0].bound, self.maps[0].bound, (self.d,), np.float32)
        super().__init__(int(self._offsets[-1]), observation_space, action_space)
        self._actions: np.ndarray | None = None
        self._obs: list[np.ndarray] = [None] * len(self.parts)
        self._starts = [np.ones(num_worlds, bool) for _ in self.parts]
        self.start_scale = 1.0  # < 1: starts drawn nearer the targets (a curriculum; every later reset)
        for k in range(len(self.parts)):  # a fresh part never trains on the formation it was listed with
            self._renew(k)

    def _stream(self, k: int):
        return self.fresh.get(self.parts[k].scenario.name.partition("@")[0]) if self.fresh else None

    def _renew(self, k: int) -> bool:
        """Give fresh part ``k`` its stream's next formation of the same size (False: not a fresh part)."""
        stream = self._stream(k)
        if stream is None:
            return False
        old = self.parts[k]
        scenario = make_scenario(stream.next(old.n_f, self.layout.max_degree), **self._overrides)
        self.parts[k] = VectorBearingEnv(
            scenario,
            num_worlds=1,
            reward=self._reward,
            obs_max_degree=self.layout.max_degree,
            max_cycles=self._max_cycles,
        )
        return True

    @property
    def scenarios(self) -> list[Scenario]:
        return [v.scenario for v in self.parts]

    # ------------------------------------------------------------------ core API

    def reset(self):
        """Reset every world; world w of a part takes the seed of its first row (``seed()`` sets them)."""
        for k, (vec, amap) in enumerate(zip(self.parts, self.maps)):
            lo = self._offsets[k]
            self._obs[k], _ = vec.reset(
                seed=self._seeds[lo : self._offsets[k + 1] : vec.n_f],
                options=self._options[lo] or self._start_options(),
            )
            amap.reset(spec_of(vec), self.num_worlds)
            self._starts[k][:] = True
        self._part_seeds = [
            k if self._seeds[lo] is None else int(self._seeds[lo]) for k, lo in enumerate(self._offsets[:-1])
        ]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([self._flat(k, o, self._starts[k]) for k, o in enumerate(self._obs)])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions.reshape(self.num_envs, self.d), None
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        rew, dones, obs = [], [], []
        for k, vec in enumerate(self.parts):
            lo, hi = self._offsets[k], self._offsets[k + 1]
            r, done, flat = self._step_part(k, actions[lo:hi].reshape(self.num_worlds, vec.n_f, self.d), infos, lo)
            rew.append(r)
            dones.append(done)
            obs.append(flat)
        return np.concatenate(obs), np.concatenate(rew).astype(np.float32), np.concatenate(dones), infos

    def _step_part(self, k: int, a: np.ndarray, infos: list, lo: int):
        vec, amap, n_f = self.parts[k], self.maps[k], self.parts[k].n_f
        total = np.zeros((self.num_worlds, n_f))
        steps = np.zeros(self.num_worlds)
        obs = self._obs[k]
        for _ in range(self.repeat[k]):
            running = ~vec.done
            obs, r, term, trunc, info = vec.step(amap.forces(obs, a, self._starts[k]), only_running=True)
            self._starts[k][:] = False
            total[running] += r[running]
            steps[running] += 1
            if vec.done.all():
                break
        done = vec.done.copy()
        flat = self._flat(k, obs, np.zeros_like(done), np.ones_like(done))  # every world observes this step
        for w in np.flatnonzero(done):
            for f in range(n_f):
                infos[lo + w * n_f + f] = {
                    "terminal_observation": flat[w * n_f + f].copy(),
                    "TimeLimit.truncated": bool(trunc[w] and not term[w]),
                    "reason": int(info["reason"][w]),
                }
        if done.any() and self._renew(k):  # a fresh part: its next formation, from its world's seed
            vec = self.parts[k]
            obs = vec.reset(
                seed=[self._part_seeds[k] + 7919 * self._stream(k).episodes], options=self._start_options()
            )[0]
            self.maps[k].reset(spec_of(vec), self.num_worlds)
            self._starts[k][:] = True
            flat = self._flat(k, obs, done)
        elif done.any():  # obs is the step's own array: only the reset worlds' rows are copied in
            obs[done] = vec.reset_worlds(done, options=self._start_options(), copy=False)[0][done]
            self._starts[k][done] = True
            rows = np.repeat(done, n_f)
            flat[rows] = self._flat(k, obs, done)[rows]
        self._obs[k] = obs
        return (total / steps[:, None]).reshape(-1), np.repeat(done, n_f), flat

    def _start_options(self) -> dict | None:
        return None if self.start_scale == 1.0 else {"start_scale": self.start_scale}

    def _flat(self, k: int, obs: np.ndarray, restart: np.ndarray, due: np.ndarray | None = None) -> np.ndarray:
        """Part k's rows as the policy reads them, float32; with the integral, z as this decision reads it,
        then integrated where ``due`` (the worlds that decide now; default those that restart)."""
        x = obs.reshape(-1, obs.shape[-1])[:, self._keep]
        if self.integrals is not None:
            z = self.integrals[k].step(obs, restart, restart if due is None else due)
            x = np.concatenate([x, z.reshape(-1, self.d)], 1)
        return x.astype(np.float32)

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ SB3 plumbing

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        target = self if attr_name in self.__dict__ or hasattr(type(self), attr_name) else self.parts[0]
        return [getattr(target, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for vec in self.parts:
            setattr(vec, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        results = [getattr(vec, method_name)(*method_args, **method_kwargs) for vec in self.parts]
        return [results[0] for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]

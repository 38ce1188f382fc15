"""The batched environment: B worlds of one scenario, arrays in and out.

This is the one place where physics, sensing, reward and termination meet; the PettingZoo
ParallelEnv (B = 1), the SB3 adapter and the benchmark runner only reshape what it returns.

Observation of follower i (``obs[b, f]``, float64, ``layout`` gives named slices): for each of
``max_degree`` neighbour slots ``[mask, g_ij (d), ġ_ij (d), g*_ij (d)]`` (zeros in unused slots),
then its own ``p_i (d)``, ``v_i (d)``. Action: force ``u_i ∈ R^d``, clipped to ``±u_max``.

Reward (per follower, per control step), :class:`RewardConfig`:
``tracking`` (default) ``exp(-(w_position ‖p_i - p*_i‖ + w_velocity ‖v_i - v_r‖)) - w_effort ‖u_i‖²``;
``bearing`` ``exp(-w_position Σ_j ‖g_ij - g*_ij‖) - w_effort ‖u_i‖²``; both minus ``failure_penalty``
on a step that ends in collision or divergence. The tracking term lies in (0, 1], so ending an
episode early never pays.

Termination: ``collision`` (two agents closer than ``collision_distance``) or ``diverged`` (a
non-finite state, or a follower farther than ``divergence_distance`` from its target; the state
is then kept at its last finite value). Truncation: ``horizon`` after ``max_cycles`` steps.

``info["privileged"]`` holds what a policy must never see: true position and velocity errors,
bearing errors, minimum inter-agent distance and time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from .core.geometry import min_pairwise_distance
from .core.sensing import ObservationLayout, observe
from .core.simulator import INTEGRATORS, Simulator
from .core.step import BEARING, COLLISION, DIVERGED, HORIZON, RUNNING, TRACKING, diagnose, step_kernel
from .scenarios import Scenario, make_scenario

REASONS = ("running", "collision", "diverged", "horizon")  # indexed by the codes of core.step

OBS_DTYPE = np.float64
_OPTION_KEYS = {"follower_positions", "follower_velocities"}

@dataclass(frozen=True)
class RewardConfig:
    """Per-step reward weights; ``kind`` is ``"tracking"`` or ``"bearing"``."""

    kind: str = "tracking"
    w_position: float = 1.0
    w_velocity: float = 0.1
    w_effort: float = 1e-4
    failure_penalty: float = 10.0

    def __post_init__(self):
        if self.kind not in ("tracking", "bearing"):
            raise ValueError(f"unknown reward kind {self.kind!r}; use 'tracking' or 'bearing'")

def check_array(x, shape: tuple[int, ...], what: str) -> np.ndarray:
    """x as float64 of the given shape, or ValueError naming ``what`` and the problem."""
    a = np.asarray(x)
    if a.dtype.kind not in "fiu":  # float, signed or unsigned int; not bool, complex, str, object
        raise ValueError(f"{what}: expected a real numeric array, got dtype {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: contains NaN or inf")
    return a.astype(np.float64)

class VectorBearingEnv:
    """B worlds of one scenario; see the module docstring for spaces, reward and termination."""

    def __init__(self, scenario: str | Scenario = "paper_case1", num_envs: int = 1, *,
                 reward: RewardConfig | str = "tracking", max_cycles: int | None = None,
                 obs_max_degree: int = 0, **overrides):
        self.scenario = s = make_scenario(scenario, **overrides)
        self.reward_config = RewardConfig(reward) if isinstance(reward, str) else reward
        self.sim = Simulator(s, num_envs, max_cycles)
        self.num_envs, self.n_f, self.d = self.sim.num_envs, s.n_f, s.d
        D = max(s.max_degree, int(obs_max_degree))  # pad further to share a layout across scenarios
        self.layout = ObservationLayout(D, s.d)
        self._followers = np.arange(s.n_l, s.n, dtype=np.int64)
        self._neighbours = np.zeros((s.n_f, D), dtype=np.int64)
        self._degree = np.zeros(s.n_f, dtype=np.int64)
        self._g_star = np.zeros((s.n_f, D, s.d))
        p = s.p_star_array
        for f, i in enumerate(self._followers):
            nb = s.neighbours[i]
            self._degree[f] = len(nb)
            self._neighbours[f, : len(nb)] = nb
            e = p[nb] - p[i]
            self._g_star[f, : len(nb)] = e / np.linalg.norm(e, axis=1, keepdims=True)
        self.observation_space = self._observation_space()
        self.action_space = spaces.Box(-s.u_max, s.u_max, (s.d,), np.float32)
        self.state_space = spaces.Box(-np.inf, np.inf, (2 * s.n * s.d,), np.float64)
        B = self.num_envs
        self._obs = np.zeros((B, s.n_f, self.layout.size), OBS_DTYPE)
        self._buffers = dict(rew=np.zeros((B, s.n_f)), pos_err=np.zeros((B, s.n_f)), vel_err=np.zeros((B, s.n_f)),
                             bear_err=np.zeros((B, s.n_f)), min_dist=np.zeros(B),
                             clipped=np.zeros((B, s.n_f), np.int64), reason=np.zeros(B, np.int64))
        self._noise_keys = np.zeros(B, np.uint64)
        self._sens = (self._followers, self._neighbours, self._degree, self._g_star, s.bearing_noise,
                      s.rate_noise, self._noise_keys)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self.done = np.ones(self.num_envs, dtype=bool)
        self._kargs = None

    @property
    def max_cycles(self) -> int:
        return self.sim.max_cycles

    def set_max_cycles(self, max_cycles: int) -> None:
        if int(max_cycles) < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        self.sim.set_horizon(max_cycles)
        self._kargs = None  # the leader tables changed

    def kernel_args(self):
        """(phys, sens, task) tuples for the compiled step (core.step), built once per horizon."""
        if self._kargs is None:
            self._kargs = self._build_kernel_args()
        return self._kargs

    def _build_kernel_args(self):
        s, sim, c = self.scenario, self.sim, self.reward_config
        phys = (s.n_l, s.model.kind, sim._theta, s.payload, s.friction, sim._disp, sim._vel, s.substeps,
                s.control_dt / s.substeps, INTEGRATORS[s.integrator])
        task = (sim._p_star, s.u_max, sim.max_cycles, s.collision_distance, s.divergence_distance,
                BEARING if c.kind == "bearing" else TRACKING, c.w_position, c.w_velocity, c.w_effort,
                c.failure_penalty)
        return phys, self._sens, task

    def _observation_space(self) -> spaces.Box:
        L, d = self.layout, self.d
        low = np.full(L.size, -np.inf, OBS_DTYPE)
        high = np.full(L.size, np.inf, OBS_DTYPE)
        for k in range(L.max_degree):
            sl = L.slot(k)
            lo, hi = low[sl], high[sl]
            lo[0], hi[0] = 0.0, 1.0                       # mask
            lo[1:1 + d], hi[1:1 + d] = -1.0, 1.0          # g
            lo[1 + 2 * d:], hi[1 + 2 * d:] = -1.0, 1.0    # g*
        return spaces.Box(low, high, dtype=OBS_DTYPE)

    # ------------------------------------------------------------------ reset

    def reset(self, seed: int | list[int] | None = None, options: dict | None = None):
        """Reset every world; an int seed gives world b the seed ``seed + b``; a list gives one seed
        per world (None continues that world's random stream)."""
        return self.reset_worlds(np.arange(self.num_envs), seed, options)

    def reset_worlds(self, worlds, seed=None, options: dict | None = None):
        """Reset the given worlds (indices or a boolean mask); returns (obs, info) for all worlds."""
        worlds = np.asarray(worlds)
        worlds = np.flatnonzero(worlds) if worlds.dtype == bool else worlds.astype(np.int64).ravel()
        if np.any((worlds < 0) | (worlds >= self.num_envs)):
            raise ValueError(f"world indices must be in 0..{self.num_envs - 1}, got {worlds}")
        seeds = self._seeds(seed, len(worlds))
        for w, sd in zip(worlds, seeds):
            if sd is not None or self._rngs[w] is None:
                self._rngs[w] = np.random.default_rng(sd)
        p_f, v_f = self._initial_followers(worlds, options or {})
        for w in worlds:  # after the starts, so noise-free scenarios draw the same starts
            self._noise_keys[w] = self._rngs[w].integers(2**63, dtype=np.uint64)
        self.sim.reset(worlds, p_f, v_f)
        self.done[worlds] = False
        obs = self.observe()
        buf = self._buffers
        buf["reason"][worlds] = RUNNING
        buf["clipped"][worlds] = 0
        return obs, self._info(buf["clipped"].copy(), buf["reason"].copy())

    def _seeds(self, seed, count: int) -> list:
        if seed is None:
            return [None] * count
        if np.ndim(seed) == 0:
            return [int(seed) + k for k in range(count)]
        seeds = [None if x is None else int(x) for x in seed]
        if len(seeds) != count:
            raise ValueError(f"got {len(seeds)} seeds for {count} worlds")
        return seeds

    def _initial_followers(self, worlds: np.ndarray, options: dict):
        s, w = self.scenario, len(worlds)
        unknown = set(options) - _OPTION_KEYS
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid: {sorted(_OPTION_KEYS)}")
        shape = (w, self.n_f, self.d)
        p_f = self._option(options, "follower_positions", shape)
        v_f = self._option(options, "follower_velocities", shape)
        if v_f is None:
            v_f = np.zeros(shape) if s.v_f0 is None else np.broadcast_to(np.asarray(s.v_f0), shape).copy()
        if p_f is None:
            p_f = np.empty(shape)
            for k, world in enumerate(worlds):
                p_f[k] = self._draw_start(self._rngs[world])
        leaders = s.p_star_array[: s.n_l]
        for k in range(w):
            if min_pairwise_distance(np.vstack([leaders, p_f[k]])) <= s.collision_distance:
                raise ValueError("follower_positions: two agents coincide or are closer than "
                                 f"collision_distance={s.collision_distance}")
        return p_f, v_f

    def _option(self, options, key, shape):
        if key not in options:
            return None
        a = np.asarray(options[key])
        if a.shape == shape[1:]:
            a = np.broadcast_to(a, shape)
        return check_array(a, shape, f"reset option {key!r}")

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        """Fixed starts, or uniform in balls of radius init_radius around the targets."""
        s = self.scenario
        targets = s.p_star_array[s.n_l:]
        if s.p_f0 is not None:
            return np.asarray(s.p_f0, dtype=np.float64)
        if s.init_radius == 0:
            return targets.copy()
        leaders = s.p_star_array[: s.n_l]
        for _ in range(1000):
            direction = rng.standard_normal((self.n_f, self.d))
            direction /= np.linalg.norm(direction, axis=1, keepdims=True)
            radius = s.init_radius * rng.uniform(size=(self.n_f, 1)) ** (1.0 / self.d)
            p = targets + radius * direction
            if min_pairwise_distance(np.vstack([leaders, p])) > 2 * s.collision_distance:
                return p
        raise RuntimeError("could not draw non-colliding follower starts in 1000 attempts")

    # ------------------------------------------------------------------ step

    def step(self, actions):
        """Advance every world one control period. actions: (B, n_f, d)."""
        u = check_array(actions, (self.num_envs, self.n_f, self.d), "actions")
        if np.any(self.done):
            raise RuntimeError(f"worlds {np.flatnonzero(self.done).tolist()} have ended (or were "
                               "never reset); call reset() or reset_worlds() first")
        sim, buf = self.sim, self._buffers
        step_kernel(self.num_envs)(~self.done, sim.p, sim.v, u, sim.step_count, *self.kernel_args(), self._obs, buf["rew"],
                 buf["pos_err"], buf["vel_err"], buf["bear_err"], buf["min_dist"], buf["clipped"], buf["reason"])
        reason = buf["reason"].copy()
        terminated = (reason == COLLISION) | (reason == DIVERGED)
        truncated = reason == HORIZON
        self.done = terminated | truncated
        return self.observe(compute=False), buf["rew"].copy(), terminated, truncated, self._info(buf["clipped"].copy(), reason)

    def observe(self, compute: bool = True) -> np.ndarray:
        """Current observations (B, n_f, size), float64, always finite. With ``compute`` they
        and the diagnostics are recomputed from the state (sensor noise is a function of each
        world's seed and time, so recomputing never changes it)."""
        if compute:
            buf = self._buffers
            observe(self.sim.p, self.sim.v, *self._sens[:4], self._obs)
            diagnose(np.arange(self.num_envs), self.sim.p, self.sim.v, self._obs, self.sim.step_count,
                     *self.kernel_args(), buf["pos_err"], buf["vel_err"], buf["bear_err"], buf["min_dist"])
        if not np.isfinite(self._obs).all():
            np.nan_to_num(self._obs, copy=False)
        return self._obs.copy()

    def diagnostics(self) -> dict:
        """What a policy must never see: true errors, bearing errors, min distance, time (copies)."""
        buf = self._buffers
        return {"position_error": buf["pos_err"].copy(), "velocity_error": buf["vel_err"].copy(),
                "bearing_error": buf["bear_err"].copy(), "min_distance": buf["min_dist"].copy(),
                "time": self.sim.time.astype(np.float64)}

    def _info(self, clipped, reason):
        return {"clipped": clipped, "reason": np.asarray(REASONS, dtype=object)[reason],
                "privileged": self.diagnostics()}

    def state(self) -> np.ndarray:
        """Full privileged state (B, 2 n d): all positions, then all velocities."""
        B = self.num_envs
        return np.concatenate([self.sim.p.reshape(B, -1), self.sim.v.reshape(B, -1)], axis=1)

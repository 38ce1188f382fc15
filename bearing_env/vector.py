"""The batched environment: B worlds of one scenario, arrays in and out.

Words used throughout: a *world* is one copy of the scenario (``num_worlds`` of them, batched); a
*step* is one control period; ``max_cycles`` is the number of steps in an episode (PettingZoo's
name); the *horizon* is the episode length in seconds (``Scenario.horizon``).

This is the one place where physics, sensing, reward and termination meet; the PettingZoo
ParallelEnv (B = 1), the SB3 adapter and the benchmark runner only reshape what it returns.

Observation of follower i (``obs[b, f]``, float64, ``layout`` gives named slices): for each of
``max_degree`` neighbour slots ``[mask, g_ij (d), ġ_ij (d), g*_ij (d)]`` (zeros in unused slots),
then its own ``p_i (d)``, ``v_i (d)``. Action: force ``u_i ∈ R^d``, clipped to ``±u_max``.

``normalized=True`` (for learners; the leaderboard never sets it): observations are float32 in
[-1, 1] (mask, g, g* as they are; ġ as tanh(ġ / NORMALIZED_RATE); p mapped linearly from its box,
the target paths ± divergence distance, onto [-1, 1]; v as tanh(v / NORMALIZED_SPEED)), and actions
are in [-1, 1], multiplied by u_max before the step (beyond ±1 clipped and counted as ever).

Reward (per follower, per control step), :class:`RewardConfig`:
``tracking`` ``exp(-(w_position ‖p_i - p*_i‖ + w_velocity ‖v_i - v_r‖)) - w_effort ‖u_i‖²``;
``bearing`` ``exp(-w_position Σ_j ‖g_ij - g*_ij‖) - w_effort ‖u_i‖²``;
``log`` (the default of every env form and trainer, :data:`DEFAULT_REWARD`)
``(L(‖p_i - p*_i‖) + w_velocity L(‖v_i - v_r‖)) / (1 + w_velocity) - w_effort ‖u_i‖²`` with
``L(e) = 1 - log10(e / 1 mm) / 4`` clipped to [0, 1] (decades of error removed between 10 m and 1 mm,
the unit the leaderboard scores in; ``w_position`` unused); all minus ``failure_penalty`` on a step
that ends in collision or divergence. The first terms lie in [0, 1], so ending an episode early
never pays.

Termination: ``collision`` (two agents closer than ``collision_distance``) or ``diverged`` (a
non-finite state, a follower farther than ``divergence_distance`` from its target or faster than
``max_speed``; the state is then kept at its last finite value). These limits make the observation
space finite (``_observation_space``); observations are clipped into it. Truncation: ``horizon`` after
``max_cycles`` steps.

Info (the one convention of every env form, docs/integrations.md#info): ``reason`` (B,) int, the
code of why each world stopped (``REASONS[code]``: running, collision, diverged, horizon);
``clipped`` (B, n_f) int, action components clipped this step; and what a policy must never see,
under the ``PRIVILEGED`` keys: ``privileged_position_error``, ``privileged_velocity_error``,
``privileged_bearing_error`` (B, n_f) float, ``privileged_min_distance``, ``privileged_time`` (B,) float.

Episodes: world b's start and sensor noise are functions of its seed and episode number only
(``core.starts``: a counter-based generator, no library call), so a seed gives the same episode in
any world of any batch on any machine; ``reset_worlds`` runs in one compiled call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from gymnasium import spaces

from . import checks
from .core.reward import BEARING, LOG, TRACKING
from .core.sensing import ObservationLayout, slot_offsets
from .core.simulator import Simulator
from .core.starts import MAX_ATTEMPTS
from .core.starts import reset_worlds as reset_kernel
from .core.step import COLLISION, DIVERGED, HORIZON, PARALLEL_MIN_WORLDS_FUSED, driver, refresh, resolve, step_kernel
from .core.types import Outputs, Sensing, Task, Trace, Work
from .registry import make_scenario
from .scenarios import Scenario

REASONS = ("running", "collision", "diverged", "horizon")  # indexed by the codes of core.step
_REASON_NAMES = np.asarray(REASONS, dtype=object)
PRIVILEGED = (
    "privileged_position_error",
    "privileged_velocity_error",
    "privileged_bearing_error",
    "privileged_min_distance",
    "privileged_time",
)
INFO_KEYS = ("reason", "clipped", *PRIVILEGED)
"""Every env form's info keys (per follower in the ParallelEnv/AEC/TorchRL forms; batched here)."""
_PRIVILEGED_FIELDS = ("position_error", "velocity_error", "bearing_error", "min_distance", "time")  # diagnostics()
PER_WORLD = ("reason", "privileged_min_distance", "privileged_time")  # one value per world; the rest per follower

OBS_DTYPE = np.float64
OBS_DTYPES = (
    "float32",
    "float64",
)  # what the PettingZoo and Gymnasium forms may emit (their obs_dtype; float32 default)


def obs_dtype_of(obs_dtype) -> np.dtype:
    """``obs_dtype`` as a numpy dtype, or ValueError unless it names one of :data:`OBS_DTYPES`."""
    try:
        dtype = None if obs_dtype is None else np.dtype(obs_dtype)
    except TypeError:
        dtype = None
    if dtype is None or dtype.name not in OBS_DTYPES:
        raise ValueError(f"obs_dtype must be one of {list(OBS_DTYPES)}, got {obs_dtype!r}")
    return dtype


def observation_box(box: spaces.Box, dtype) -> spaces.Box:
    """``box`` with its bounds in ``dtype`` (float32 rounds them; a bound beyond its range is infinite)."""
    with np.errstate(over="ignore"):
        return spaces.Box(box.low.astype(dtype), box.high.astype(dtype), dtype=dtype)


NORMALIZED_RATE = 1.0  # 1/s: with normalized=True, ġ_n = tanh(ġ / 1 s⁻¹) (typical rates 0.01-1 /s)
NORMALIZED_SPEED = 2.0  # m/s: v_n = tanh(v / 2 m/s)
NORMALIZED_POSITION = 10.0  # m: p_n = tanh(p / 10 m) where the scenario leaves p unbounded (else p's box to [-1, 1])


def normalization(layout: ObservationLayout, position_low, position_high) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, scale, squash) per entry of the normalized observation of ``layout``: x_n = (x - centre) /
    scale, through tanh where ``squash`` (ġ, v; p where its box is infinite), clipped to [-1, 1] where not
    (p from its box ``position_low``..``position_high``; mask, g, g* as they are). The env's
    ``normalized=True`` and a foreign actor that declares it (agents.foreign) both use it."""
    L, d = layout, layout.d
    centre, scale, squash = np.zeros(L.size), np.ones(L.size), np.zeros(L.size, dtype=bool)
    for k in range(L.max_degree):
        g_dot = slot_offsets(k, d)[2]
        scale[g_dot : g_dot + d], squash[g_dot : g_dot + d] = NORMALIZED_RATE, True
    low, high = np.asarray(position_low, dtype=float), np.asarray(position_high, dtype=float)
    finite = np.isfinite(low) & np.isfinite(high)
    centre[L.p] = np.where(finite, (low + high) / 2, 0.0)
    scale[L.p] = np.where(finite, (high - low) / 2, NORMALIZED_POSITION)
    squash[L.p] = ~finite
    scale[L.v], squash[L.v] = NORMALIZED_SPEED, True
    return centre, scale, squash


_OPTION_KEYS = {"follower_positions", "follower_velocities", "start_scale"}
_NONE = np.zeros((0, 0, 0))  # reset options not given: the reset kernel draws
REWARD_KINDS = {"tracking": TRACKING, "bearing": BEARING, "log": LOG}
DEFAULT_REWARD = "log"  # every env form's and trainer's default: the reward docs/rl.md found learners learn from


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True)
class RewardConfig:
    """Per-step reward weights; ``kind`` is one of :data:`REWARD_KINDS` (module docstring)."""

    kind: str = DEFAULT_REWARD
    w_position: float = 1.0
    w_velocity: float = 0.1
    w_effort: float = 1e-4
    failure_penalty: float = 10.0

    def __post_init__(self):
        if self.kind not in REWARD_KINDS:
            raise ValueError(f"unknown reward kind {self.kind!r}; use one of {list(REWARD_KINDS)}")
        for f in ("w_position", "w_velocity", "w_effort", "failure_penalty"):
            checks.real(getattr(self, f), f"RewardConfig.{f}", nonnegative=True)


def check_array(x, shape: tuple[int, ...], what: str) -> np.ndarray:
    """x as float64 of the given shape, or ValueError naming ``what`` and the problem."""
    a = np.asarray(x)
    if a.dtype.kind not in "fiu":  # float, signed or unsigned int; not bool, complex, str, object
        raise ValueError(f"{what}: expected a real numeric array, got dtype {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: contains NaN or inf")
    return np.array(a, dtype=np.float64, order="C")  # a C-contiguous copy: kernels clip it in place


class VectorBearingEnv:
    """``num_worlds`` worlds of one scenario; see the module docstring for spaces, reward and
    termination."""

    def __init__(
        self,
        scenario: str | Scenario = "paper_case1",
        num_worlds: int = 1,
        *,
        reward: RewardConfig | str = DEFAULT_REWARD,
        max_cycles: int | None = None,
        obs_max_degree: int = 0,
        normalized: bool = False,
        **overrides,
    ):
        self.scenario = s = make_scenario(scenario, **overrides)
        if not isinstance(normalized, bool):
            raise ValueError(f"normalized must be True or False, got {normalized!r}")
        self.normalized = normalized
        self.reward_config = RewardConfig(reward) if isinstance(reward, str) else reward
        if not isinstance(self.reward_config, RewardConfig):
            raise ValueError(f"reward must be a RewardConfig or a kind name, got {reward!r}")
        obs_max_degree = checks.integer(obs_max_degree, "obs_max_degree", minimum=0, maximum=checks.MAX_AGENTS - 1)
        self.sim = Simulator(s, num_worlds, max_cycles)
        self.num_worlds, self.n_f, self.d = self.sim.num_worlds, s.n_f, s.d
        D = max(s.max_degree, obs_max_degree)  # pad further to share a layout across scenarios
        self.layout = ObservationLayout(D, s.d)
        B = self.num_worlds
        checks.fits_in_memory(
            8.0 * B * s.n_f * self.layout.size * 3,
            f"the observations of {B} worlds x {s.n_f} followers x {self.layout.size} entries",
        )
        self._sens = self._sensing(s, D, B)
        bound = 1.0 if normalized else s.u_max
        self.action_space = spaces.Box(-bound, bound, (s.d,), np.float32)
        self.state_space = spaces.Box(-np.inf, np.inf, (2 * s.n * s.d,), np.float64)
        self._out = Outputs(
            obs=np.zeros((B, s.n_f, self.layout.size), OBS_DTYPE),
            rew=np.zeros((B, s.n_f)),
            pos_err=np.zeros((B, s.n_f)),
            vel_err=np.zeros((B, s.n_f)),
            bear_err=np.zeros((B, s.n_f)),
            min_dist=np.zeros(B),
            clipped=np.zeros((B, s.n_f), np.int64),
            reason=np.zeros(B, np.int64),
            obs_out=np.zeros((0, 0, 0), OBS_DTYPE),
        )
        self._work = Work(np.zeros((B, s.n, s.d)), np.zeros((B, s.n, s.d)), numba.get_num_threads())
        self._seed = np.zeros(B, np.uint64)  # each world's seed and episode: its keys (core.starts)
        self._episode = np.zeros(B, np.uint64)
        self._seeded = np.zeros(B, dtype=bool)
        self._all_seeded = False
        out = self._out  # read-only views of the buffers, what copy=False hands out
        self._obs_view, self._clipped_view, self._reason_view = map(_read_only, (out.obs, out.clipped, out.reason))
        self._privileged_views = {
            "position_error": _read_only(out.pos_err),
            "velocity_error": _read_only(out.vel_err),
            "bearing_error": _read_only(out.bear_err),
            "min_distance": _read_only(out.min_dist),
        }
        self._time = np.zeros(B)  # what copy=False hands out as the time, refilled at every call
        self._time_view = _read_only(self._time)
        views = {**self._privileged_views, "time": self._time_view}
        self._info_views = {
            "reason": self._reason_view,
            "clipped": self._clipped_view,
            **{f"privileged_{k}": views[k] for k in _PRIVILEGED_FIELDS},
        }
        self._reset_fn: Any = None  # the reset kernel, resolved at the first reset
        self.done = np.ones(B, dtype=bool)
        self._renderer: Any = None  # a bearing_env.render.Renderer once render() is called
        self._render_world = 0
        self._build_kernel_args()

    @staticmethod
    def _sensing(s: Scenario, D: int, B: int) -> Sensing:
        neighbours = np.zeros((s.n_f, D), dtype=np.int64)
        degree = np.zeros(s.n_f, dtype=np.int64)
        g_star = np.zeros((s.n_f, D, s.d))
        p = s.p_star_array
        for f, i in enumerate(range(s.n_l, s.n)):
            nb = s.neighbours[i]
            degree[f] = len(nb)
            neighbours[f, : len(nb)] = nb
            e = p[nb] - p[i]
            # clipped into the space's g* bounds
            g_star[f, : len(nb)] = np.clip(e / np.linalg.norm(e, axis=1, keepdims=True), -1.0, 1.0)
        size = ObservationLayout(D, s.d).size
        return Sensing(
            np.arange(s.n_l, s.n, dtype=np.int64),
            neighbours,
            degree,
            g_star,
            s.bearing_noise,
            s.rate_noise,
            np.zeros(B, np.uint64),
            np.full(size, -np.inf),
            np.full(size, np.inf),
        )

    @property
    def max_cycles(self) -> int:
        return self.sim.max_cycles

    def set_max_cycles(self, max_cycles: int) -> None:
        self.sim.set_max_cycles(max_cycles)  # validates it
        self._build_kernel_args()  # the leader tables changed

    def _build_kernel_args(self) -> None:
        """The kernel's Physics and Task (core.types), built once per horizon."""
        s, c = self.scenario, self.reward_config
        self._phys = self.sim.physics()
        self.raw_observation_space = self._observation_space()  # its p bounds follow the leaders' path
        if self.normalized:
            self._scales = normalization(self.layout, *self.position_box)
            size = self.layout.size
            if getattr(self, "observation_space", None) is None:
                self.observation_space = spaces.Box(-1.0, 1.0, (size,), np.float32)
        else:
            self.observation_space = self.raw_observation_space
        self._step_fn: Any = None  # resolved at the first step (core.step.resolve)
        self._task = Task(
            self.sim.p_star,
            s.u_max,
            self.sim.max_cycles,
            s.collision_distance,
            s.divergence_distance,
            s.max_speed,
            REWARD_KINDS[c.kind],
            c.w_position,
            c.w_velocity,
            c.w_effort,
            c.failure_penalty,
        )

    def _observation_space(self) -> spaces.Box:
        """The observation space, finite wherever the scenario bounds it (written into the kernel's
        Sensing too, with infinite sides as the largest float, and every observation clipped into
        it): mask [0, 1]; g, g* [-1, 1]; ġ by (max_speed + the faster of max_speed and the leaders'
        speed) / collision_distance (infinite without a collision distance); p by the followers'
        target paths over the horizon ± divergence_distance; v by ±max_speed. Past these the episode
        has ended (collision or divergence), so clipping changes only the last observation of such
        an episode, or noise."""
        s, L, d = self.scenario, self.layout, self.d
        low, high = self._sens.obs_low, self._sens.obs_high
        leader_speed = float(np.linalg.norm(self.sim.leader_vel, axis=-1).max())
        closing = s.max_speed + max(s.max_speed, leader_speed)
        rate = np.inf if s.collision_distance == 0 else closing / s.collision_distance
        for k in range(L.max_degree):
            m, g, g_dot, g_star = slot_offsets(k, d)
            low[m], high[m] = 0.0, 1.0  # mask
            low[g : g + d], high[g : g + d] = -1.0, 1.0  # g
            low[g_dot : g_dot + d], high[g_dot : g_dot + d] = -rate, rate  # ġ
            low[g_star : g_star + d], high[g_star : g_star + d] = -1.0, 1.0  # g*
        paths = s.p_star_array[s.n_l :][None] + np.asarray(self.sim.leader_disp)[:, None]  # (T, n_f, d)
        low[L.p] = paths.min(axis=(0, 1)) - s.divergence_distance
        high[L.p] = paths.max(axis=(0, 1)) + s.divergence_distance
        low[L.v], high[L.v] = -s.max_speed, s.max_speed
        space = getattr(self, "raw_observation_space", None)
        if space is None:
            space = spaces.Box(low.copy(), high.copy(), dtype=OBS_DTYPE)
        else:
            space.low[:], space.high[:] = low, high  # a new horizon: same object
        big = np.finfo(np.float64).max  # the kernel's clip bounds are finite (infinity: the largest float)
        np.clip(low, -big, big, out=low)
        np.clip(high, -big, big, out=high)
        return space

    # ------------------------------------------------------------------ reset

    def reset(self, seed: int | list[int] | None = None, options: dict | None = None):
        """Reset every world; an int seed gives world b the seed ``seed + b``; a list gives one seed
        per world (None continues that world's stream: its next episode). ``options``: ``follower_positions``
        and ``follower_velocities`` ((B, n_f, d) or (n_f, d)), or ``start_scale`` in [0, 1] (drawn
        starts moved to that share of their offset from the targets: a curriculum over start radius)."""
        return self.reset_worlds(np.arange(self.num_worlds), seed, options)

    def reset_worlds(self, worlds, seed=None, options: dict | None = None, copy: bool = True):
        """Reset the given worlds (indices or a boolean mask); returns (obs, info) for all worlds.
        A seeded world starts episode 0 of its seed; an unseeded one the next episode of its seed
        (a fresh random seed the first time): its start and noise depend on (seed, episode) only
        (core.starts). ``copy=False`` returns read-only views of the env's buffers, valid until
        the next step or reset (what a training loop that copies anyway wants: no copy of B
        worlds' observations per call)."""
        worlds = checks.indices(worlds, "reset_worlds: worlds", self.num_worlds)
        go_on = worlds
        if seed is not None:
            seeds = self._seeds(seed, len(worlds))
            given = np.array([x is not None for x in seeds], dtype=bool)
            self._seed[worlds[given]] = np.array([x for x in seeds if x is not None], dtype=np.uint64)
            self._episode[worlds[given]] = 0
            self._seeded[worlds[given]] = True
            go_on = worlds[~given]
        if not self._all_seeded:
            fresh = go_on[~self._seeded[go_on]]
            if len(fresh):  # never seeded: a random seed
                self._seed[fresh] = np.random.SeedSequence().generate_state(len(fresh), np.uint64)
                self._seeded[fresh] = True
                self._episode[fresh] = np.uint64(2**64 - 1)  # + 1 below: episode 0
            self._all_seeded = bool(self._seeded.all())
        advance = go_on is worlds  # the kernel moves every world on by one episode (else: those not seeded here)
        if not advance:
            self._episode[go_on] += np.uint64(1)
        scale, given_p, given_v = self._initial_followers(len(worlds), options) if options else (1.0, _NONE, _NONE)
        args = (
            worlds,
            self._seed,
            self._episode,
            advance,
            scale,
            given_p,
            given_v,
            self.scenario.start,
            self.sim.state(),
            self._phys,
            self._sens,
            self._task,
            self._out,
            self.done,
        )
        if self._reset_fn is None:
            self._reset_fn = resolve(reset_kernel, *args)
        failed = self._reset_fn(*args)  # clears done of the worlds it reset
        if failed >= 0:
            raise RuntimeError(
                f"{self.scenario.name}: could not draw non-colliding follower starts for world "
                f"{worlds[failed]} in {MAX_ATTEMPTS} attempts"
            )
        if self._renderer is not None and self._render_world in worlds:
            self._renderer.clear()
        if self.normalized:
            return self._emit(self._out.obs), self._info(copy)
        if not copy:
            return self._obs_view, self._info(copy=False)
        return self._out.obs.copy(), self._info()

    def _seeds(self, seed, count: int) -> list:
        if np.ndim(seed) == 0:
            first = checks.integer(seed, "seed", minimum=0, maximum=checks.SEED_MAX)
            checks.seed(first + count - 1, f"seed + {count - 1} (the last world's seed)")
            return [first + k for k in range(count)]
        seeds = [checks.seed(x, "seed[k]") for x in seed]
        if len(seeds) != count:
            raise ValueError(f"got {len(seeds)} seeds for {count} worlds")
        return seeds

    def _initial_followers(self, w: int, options: dict):
        """(start_scale, follower positions, follower velocities) of the reset options ((0, n_f, d)
        where not given: drawn by the reset kernel, Scenario.draw_start)."""
        s = self.scenario
        unknown = set(options) - _OPTION_KEYS
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid: {sorted(_OPTION_KEYS)}")
        shape = (w, self.n_f, self.d)
        p_opt = self._option(options, "follower_positions", shape)
        v_opt = self._option(options, "follower_velocities", shape)
        scale = checks.real(options.get("start_scale", 1.0), "reset option 'start_scale'", nonnegative=True)
        if scale > 1:
            raise ValueError(f"reset option 'start_scale' must be in [0, 1], got {scale}")
        if p_opt is not None:
            for p in p_opt:
                s.check_start(p)
        return (
            float(scale),
            _NONE if p_opt is None else np.ascontiguousarray(p_opt, dtype=np.float64),
            _NONE if v_opt is None else np.ascontiguousarray(v_opt, dtype=np.float64),
        )

    def _option(self, options, key, shape):
        if key not in options:
            return None
        a = np.asarray(options[key])
        if a.shape == shape[1:]:
            a = np.broadcast_to(a, shape)
        return check_array(a, shape, f"reset option {key!r}")

    # ------------------------------------------------------------------ step

    def step(self, actions, *, only_running: bool = False):
        """Advance every world one control period. actions: (B, n_f, d). With ``only_running``, worlds
        that have ended stay as they ended (their outputs repeat) instead of raising; the flags
        returned are each world's current ones."""
        u = check_array(actions, (self.num_worlds, self.n_f, self.d), "actions")
        if self.normalized:
            u = u * self.scenario.u_max  # [-1, 1] is ±u_max; the kernel clips beyond it and counts it
        if not only_running:
            self._check_running()
        active = ~self.done
        obs = np.empty_like(self._out.obs)  # the step writes its copy as it goes (cheaper than copying after)
        if not active.all():
            obs[~active] = self._out.obs[~active]  # ended worlds' observations repeat
        out = self._out._replace(obs_out=obs)
        args = (active, u, self.sim.state(), self._phys, self._sens, self._task, out, self._work)
        if self._step_fn is None:
            self._step_fn = resolve(step_kernel(self.num_worlds), *args)
        self._step_fn(*args)
        reason = self._out.reason
        terminated = (reason == COLLISION) | (reason == DIVERGED)
        truncated = reason == HORIZON
        self.done = terminated | truncated
        return self._emit(obs), self._out.rew.copy(), terminated, truncated, self._info()

    @property
    def position_box(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The observation space's bounds on p_i (low, high per axis; the target paths ± the divergence
        distance, or ±inf): what ``normalized=True`` maps onto [-1, 1]."""
        box, p = self.raw_observation_space, self.layout.p
        return tuple(map(float, box.low[p])), tuple(map(float, box.high[p]))

    def _emit(self, obs: np.ndarray) -> np.ndarray:
        """What the caller gets: the observation itself, or with ``normalized`` its float32 normal form."""
        if not self.normalized:
            return obs
        centre, scale, squash = self._scales
        x = (obs - centre) / scale
        x[..., squash] = np.tanh(x[..., squash])
        return np.clip(x, -1.0, 1.0).astype(np.float32)

    def _check_running(self) -> None:
        if self.done.any():
            raise RuntimeError(
                f"worlds {np.flatnonzero(self.done).tolist()} have ended (or were "
                "never reset); call reset() or reset_worlds() first"
            )

    def run_compiled(
        self, law, law_args: tuple, n_steps: int, record_every: int = 1, progress: str | None = None, cached_driver=None
    ) -> tuple[Trace, np.ndarray]:
        """Run a compiled policy kernel ``law(obs, u, *law_args)`` and the step alternately in
        compiled code for up to ``n_steps`` steps from the current state (call ``reset`` first).
        Returns the trace (samples every ``record_every`` steps and whenever a world ends, plus
        effort, chattering and steps per world) and the reason each world stopped; afterwards every
        world counts as ended (reset before stepping again). ``progress``: a tqdm label, or None;
        ``cached_driver``: the law's cached fused rollout (``core.step.driver``), if it has one."""
        self._check_running()
        B, s = self.num_worlds, self.scenario
        n, d, n_f = s.n, s.d, s.n_f
        n_max = n_steps // record_every + B + 2
        trace = Trace(
            t=np.zeros(n_max),
            p=np.zeros((n_max, B, n, d)),
            target=np.zeros((n_max, B, n, d)),
            pos_err=np.zeros((n_max, B, n_f)),
            vel_err=np.zeros((n_max, B, n_f)),
            bear_err=np.zeros((n_max, B, n_f)),
            u=np.zeros((n_max, B, n_f, d)),
            min_dist=np.zeros((n_max, B)),
            effort=np.zeros((B, n_f)),
            chattering=np.zeros((B, n_f)),
            steps=np.zeros(B, np.int64),
            u_last=np.zeros((B, n_f, d)),
        )
        active = np.ones(B, dtype=bool)
        u = np.zeros((B, n_f, d))
        run = driver(law, parallel=B >= PARALLEL_MIN_WORLDS_FUSED, cached=cached_driver)
        chunk = record_every * max(1, 20_000 // record_every)  # back in Python this often, for the bar
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=n_steps, desc=progress, unit="step", mininterval=0.5)
        done, n_rec = 0, 0
        while done < n_steps and active.any():
            k, n_rec = run(
                (
                    min(chunk, n_steps - done),
                    record_every,
                    law_args,
                    active,
                    u,
                    self.sim.state(),
                    self._phys,
                    self._sens,
                    self._task,
                    self._out,
                    self._work,
                    s.control_dt,
                    trace,
                    n_rec,
                    done > 0,
                )
            )
            done += k
            if bar is not None:
                bar.update(k)
        if bar is not None:
            bar.close()
        self.done[:] = True
        ended = ~active | (trace.steps >= self.max_cycles)
        reason = np.where(ended, _REASON_NAMES[self._out.reason], "running")
        return trace._replace(
            **{
                f: getattr(trace, f)[:n_rec]
                for f in ("t", "p", "target", "pos_err", "vel_err", "bear_err", "u", "min_dist")
            }
        ), reason

    def observe(self, compute: bool = True, worlds: np.ndarray | None = None) -> np.ndarray:
        """Current observations (B, n_f, size), float64, always finite. With ``compute`` they
        and the diagnostics of ``worlds`` (default: all) are recomputed from the state (sensor
        noise is a function of each world's seed and time, so recomputing never changes it)."""
        if compute:
            worlds = np.arange(self.num_worlds) if worlds is None else worlds
            refresh(worlds, self.sim.state(), self._phys, self._sens, self._task, self._out)
        return self._emit(self._out.obs.copy())  # finite: the kernels clip every entry into the space as they write it

    def diagnostics(self, copy: bool = True) -> dict:
        """What a policy must never see: true errors, bearing errors, min distance, time (copies,
        or read-only views with ``copy=False``)."""
        got = self._privileged_views
        if copy:
            return {**{k: a.copy() for k, a in got.items()}, "time": self.sim.time}
        self.sim.time_into(self._time)
        return {**got, "time": self._time_view}

    def _info(self, copy: bool = True) -> dict:
        """The info of a step or reset (``INFO_KEYS``): copies, or read-only views of the env's buffers."""
        if not copy:
            self.sim.time_into(self._time)
            return dict(self._info_views)
        priv = self.diagnostics()
        return {
            "reason": self._out.reason.copy(),
            "clipped": self._out.clipped.copy(),
            **{f"privileged_{k}": priv[k] for k in _PRIVILEGED_FIELDS},
        }

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_step_fn"] = state["_reset_fn"] = None  # compiled entry points; resolved again at the next call
        state["_renderer"] = None
        return state

    def render(self, world: int = 0, mode: str = "rgb_array") -> np.ndarray | None:
        """A frame of world ``world`` (bearing_env.render; 3-D scenarios in 3-D): an RGB array (480, 480, 3)
        uint8 with ``mode="rgb_array"``, a matplotlib window with ``"human"`` (returns None)."""
        world = checks.integer(world, "world", minimum=0)
        if world >= self.num_worlds:
            raise ValueError(f"world must be in 0..{self.num_worlds - 1}, got {world}")
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"unknown render mode {mode!r}; use 'rgb_array' or 'human'")
        if self._renderer is None or self._renderer.mode != mode:
            from .render import Renderer  # matplotlib only when rendering

            if self._renderer is not None:
                self._renderer.close()
            self._renderer = Renderer(self.scenario, mode)
        if world != self._render_world:
            self._renderer.clear()
            self._render_world = world
        return self._renderer.draw(self.positions()[world], self.targets()[world], float(self.sim.time[world]))

    def positions(self) -> np.ndarray:
        """All agents' positions (B, n, d) (privileged; a copy)."""
        return self.sim.p.copy()

    def targets(self) -> np.ndarray:
        """The target formation p*(t) of every world (B, n, d) (privileged)."""
        return self.sim.target()

    def state(self) -> np.ndarray:
        """Full privileged state (B, 2 n d): all positions, then all velocities."""
        B = self.num_worlds
        return np.concatenate([self.sim.p.reshape(B, -1), self.sim.v.reshape(B, -1)], axis=1)

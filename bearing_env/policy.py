"""The Policy protocol every controller implements, and one rollout loop for every env form.

A policy sees observations only: ``act(obs (B, n_f, size), episode_start (B,)) -> u (B, n_f, d)``,
keeping its memory (e.g. the adaptive law's η, Θ̂) inside and clearing it where
``episode_start`` is true. ``reset(spec, num_envs, seed)`` gives it a :class:`PolicySpec`: the
observation layout, d, the control period, the leader acceleration bound δ_a (a design input,
Assumption 2) and the follower model's *structure* (its regressor), never its parameters.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .core.models import _KINDS, _N_PARAMS, regressor_batch
from .core.sensing import ObservationLayout
from .core.step import PARALLEL_MIN_WORLDS_FUSED, fused_rollout, step_kernel
from .vector import REASONS


@dataclass(frozen=True)
class PolicySpec:
    """What a controller may know besides its observations."""

    layout: ObservationLayout
    d: int
    n_f: int
    control_dt: float
    u_max: float
    delta_a: float
    model_name: str

    @property
    def n_params(self) -> int:
        return _N_PARAMS[_KINDS[self.model_name]]

    @property
    def model_kind(self) -> int:
        return _KINDS[self.model_name]

    def regressor(self, p, v, x, x_dot) -> np.ndarray:
        """Y(p, ṗ, x, ẋ) for rows (N, d) → (N, d, n_params) (eq:linear_para), without Θ."""
        args = [np.ascontiguousarray(a, dtype=np.float64).reshape(-1, self.d) for a in (p, v, x, x_dot)]
        return regressor_batch(self.model_kind, self.n_params, *args)


def spec_of(env) -> PolicySpec:
    """The PolicySpec of a VectorBearingEnv or a ParallelEnv of this package."""
    vec = getattr(env, "vec", env)
    s = vec.scenario
    delta_a = s.design_delta_a if s.design_delta_a is not None else s.leader_motion.delta_a
    return PolicySpec(layout=vec.layout, d=s.d, n_f=s.n_f, control_dt=s.control_dt, u_max=s.u_max,
                      delta_a=float(delta_a), model_name=s.model.name)


@runtime_checkable
class Policy(Protocol):
    """Mirrors SB3's ``predict(obs, state, episode_start)`` with the state kept inside."""

    def reset(self, spec: PolicySpec, num_envs: int, seed: int | None = None) -> None: ...

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray: ...


class Uncompiled:
    """A policy without its compiled kernel: makes ``rollout`` take the step-by-step Python loop
    (the reference the fused loop is checked against)."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self, spec: PolicySpec, num_envs: int, seed: int | None = None) -> None:
        self.policy.reset(spec, num_envs, seed)

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        return self.policy.act(obs, episode_start)


class _ArrayView:
    """A ParallelEnv seen as a batched env of one world (the dict form reshaped, nothing else)."""

    def __init__(self, par_env):
        self.par, self.num_envs = par_env, 1
        self.vec = par_env.vec

    def reset(self, seed=None, options=None):
        obs, _ = self.par.reset(seed=seed, options=options)
        return np.stack([obs[a] for a in self.par.possible_agents])[None], None

    def step(self, u):
        agents = list(self.par.agents)
        obs, rew, term, trunc, info = self.par.step({a: u[0, f] for f, a in enumerate(agents)})
        a0 = agents[0]
        priv = {k: np.array([[info[a]["privileged"][k] for a in agents]]) for k in
                ("position_error", "velocity_error", "bearing_error")}
        priv["min_distance"] = np.array([info[a0]["privileged"]["min_distance"]])
        priv["time"] = np.array([info[a0]["privileged"]["time"]])
        info_arr = {"privileged": priv, "reason": np.array([info[a0]["reason"]], dtype=object),
                    "clipped": np.array([[info[a]["clipped"] for a in agents]])}
        return (np.stack([obs[a] for a in agents])[None], np.array([[rew[a] for a in agents]]),
                np.array([term[a0]]), np.array([trunc[a0]]), info_arr)

    def reset_worlds(self, worlds, seed=None, options=None):
        return self.reset(seed, options)


SUCCESS_THRESHOLD = 0.05  # m: final position error of a successful episode (no collision, no divergence)


@dataclass
class Rollout:
    """One episode per world; per-step series are sampled every ``record_every`` steps."""

    t: np.ndarray                 # (T,)
    p: np.ndarray                 # (T, B, n, d) all agents
    target: np.ndarray            # (T, B, n, d) p*(t)
    position_error: np.ndarray    # (T, B, n_f) ‖p_i - p*_i‖
    velocity_error: np.ndarray    # (T, B, n_f) ‖v_i - v_r‖
    bearing_error: np.ndarray     # (T, B, n_f) Σ_j ‖g_ij - g*_ij‖
    u: np.ndarray                 # (T, B, n_f, d) applied control (after clipping)
    min_distance: np.ndarray      # (T, B)
    effort: np.ndarray            # (B, n_f) ∫‖u_i‖² dt over every step
    chattering: np.ndarray        # (B, n_f) Σ_t ‖u(t+Δ) - u(t)‖ over every step
    steps: np.ndarray             # (B,) control steps until the episode ended
    reason: np.ndarray            # (B,) why it ended
    extras: dict = field(default_factory=dict)


def rollout(policy, env, seed=None, options=None, record_every: int = 1, max_steps: int | None = None,
            progress: bool = False) -> Rollout:
    """Run ``policy`` for one episode in every world of ``env`` (a VectorBearingEnv or a
    ParallelEnv) through the same loop; worlds that end early are masked (their later data is
    the frozen last value). A policy with a ``compiled(episode_start)`` kernel on a
    VectorBearingEnv runs in the fused compiled loop instead, with identical results."""
    if hasattr(policy, "compiled") and not hasattr(env, "possible_agents"):
        return _fused(policy, env, seed, options, record_every, max_steps, progress)
    view = _ArrayView(env) if hasattr(env, "possible_agents") else env
    vec = view.vec if isinstance(view, _ArrayView) else view
    B, s = view.num_envs, vec.scenario
    policy.reset(spec_of(vec), B, seed)
    obs, _ = view.reset(seed=seed, options=options)
    horizon = vec.max_cycles if max_steps is None else min(max_steps, vec.max_cycles)
    episode_start = np.ones(B, dtype=bool)
    live = np.ones(B, dtype=bool)
    steps = np.zeros(B, dtype=np.int64)
    reason = np.full(B, "running", dtype=object)
    effort = np.zeros((B, s.n_f))
    chatter = np.zeros((B, s.n_f))
    u_prev = None
    series: dict[str, list] = {k: [] for k in ("t", "p", "target", "position_error", "velocity_error",
                                               "bearing_error", "u", "min_distance")}
    _record(series, vec, vec.diagnostics(), np.zeros((B, s.n_f, s.d)))
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=horizon, desc=f"{s.name}", unit="step", mininterval=0.5)
    for k in range(horizon):
        u = np.clip(np.asarray(policy.act(obs, episode_start), dtype=np.float64), -s.u_max, s.u_max)
        episode_start = np.zeros(B, dtype=bool)
        obs, _, term, trunc, info = view.step(u)
        was_dead = ~live
        ended = (term | trunc) & live
        effort[live] += np.sum(u[live] ** 2, axis=-1) * s.control_dt
        if u_prev is not None:
            chatter[live] += np.linalg.norm(u[live] - u_prev[live], axis=-1)
        u_prev = u
        steps[live] += 1
        reason[ended] = info["reason"][ended]
        live &= ~ended
        if (k + 1) % record_every == 0 or ended.any():
            _record(series, vec, info["privileged"], u, frozen=was_dead)
        if bar is not None:
            bar.update(1)
        if not live.any() or k + 1 == horizon:
            break
        if np.any(term | trunc):  # reset ended worlds so the batch can go on; their data is masked
            obs, _ = view.reset_worlds(term | trunc)
            episode_start = term | trunc
    if bar is not None:
        bar.close()
    reason[live] = "horizon" if steps.max() >= vec.max_cycles else "running"
    arrays = {k: np.asarray(v) for k, v in series.items()}
    return Rollout(effort=effort, chattering=chatter, steps=steps, reason=reason, **arrays)


def _record(series, vec, priv, u, frozen=None):
    """Append one sample; worlds in ``frozen`` (already ended) repeat their previous sample."""
    sim = vec.sim
    sample = {"t": float(priv["time"].max()), "p": sim.p.copy(), "target": sim.target(),
              "position_error": priv["position_error"].copy(), "velocity_error": priv["velocity_error"].copy(),
              "bearing_error": priv["bearing_error"].copy(), "u": u.copy(),
              "min_distance": priv["min_distance"].copy()}
    if frozen is not None and frozen.any():
        for k, v in sample.items():
            if k != "t":
                v[frozen] = series[k][-1][frozen]
    for k, v in sample.items():
        series[k].append(v)


def _fused(policy, vec, seed, options, record_every, max_steps, progress) -> Rollout:
    """rollout() for compiled policies: law and env step alternate inside compiled code."""
    B, s = vec.num_envs, vec.scenario
    policy.reset(spec_of(vec), B, seed)
    vec.reset(seed=seed, options=options)
    horizon = vec.max_cycles if max_steps is None else min(max_steps, vec.max_cycles)
    n_max = horizon // record_every + B + 2
    n, d, n_f = s.n, s.d, s.n_f
    rec = (np.zeros(n_max), np.zeros((n_max, B, n, d)), np.zeros((n_max, B, n, d)), np.zeros((n_max, B, n_f)),
           np.zeros((n_max, B, n_f)), np.zeros((n_max, B, n_f)), np.zeros((n_max, B, n_f, d)), np.zeros((n_max, B)))
    priv, sim, buf = vec.diagnostics(), vec.sim, vec._buffers
    rec[0][0], rec[1][0], rec[2][0] = priv["time"].max(), sim.p, sim.target()
    rec[3][0], rec[4][0], rec[5][0], rec[7][0] = (priv["position_error"], priv["velocity_error"],
                                                  priv["bearing_error"], priv["min_distance"])
    active = np.ones(B, dtype=bool)
    u, u_last = np.zeros((B, n_f, d)), np.zeros((B, n_f, d))
    effort, chatter, steps = np.zeros((B, n_f)), np.zeros((B, n_f)), np.zeros(B, np.int64)
    fn, args = policy.compiled(np.ones(B, dtype=bool))
    chunk = record_every * max(1, 20_000 // record_every)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=horizon, desc=f"{s.name}", unit="step", mininterval=0.5)
    done, n_rec = 0, 1
    while done < horizon and active.any():
        k, n_rec = fused_rollout(min(chunk, horizon - done), record_every, fn, args,
                                 step_kernel(B, PARALLEL_MIN_WORLDS_FUSED), active,
                                 sim.p, sim.v, u,
                                 sim.step_count, *vec.kernel_args(), vec._obs, buf["rew"], buf["pos_err"],
                                 buf["vel_err"], buf["bear_err"], buf["min_dist"], buf["clipped"], buf["reason"],
                                 s.control_dt, u_last, done > 0, effort, chatter, steps, rec, n_rec)
        done += k
        if bar is not None:
            bar.update(k)
    if bar is not None:
        bar.close()
    vec.done[:] = True  # the episode is over for every world; reset before stepping again
    ended = ~active | (steps >= vec.max_cycles)
    reason = np.where(ended, np.asarray(REASONS, dtype=object)[buf["reason"]], "running")
    t, p, target, pos, vel, bear, uu, md = (r[:n_rec] for r in rec)
    return Rollout(t=t, p=p, target=target, position_error=pos, velocity_error=vel, bearing_error=bear, u=uu,
                   min_distance=md, effort=effort, chattering=chatter, steps=steps, reason=reason)

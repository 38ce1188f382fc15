"""Running a policy: one episode per world, on either env form, into a :class:`Rollout`.

``rollout(policy, env)`` takes a :class:`~bearing_env.vector.VectorBearingEnv` or a ParallelEnv.
A policy with a ``compiled(episode_start)`` kernel (not None) on a VectorBearingEnv runs in the env's
compiled loop (``VectorBearingEnv.run_compiled``); every other case goes step by step through
the env's public ``reset``/``step``. Both give identical results (tests/test_fused.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .checks import fits_in_memory, integer
from .core.step import account_step
from .core.types import Trace
from .policy import PolicySpec, spec_of
from .scoring import FAILURES, SUCCESS_THRESHOLD
from .vector import INFO_KEYS, PER_WORLD, REASONS


@dataclass
class Rollout:
    """One episode per world, the one record of an episode: per-step series sampled every
    ``record_every`` steps and whenever a world ends, and totals over every step. The compiled loop
    writes it as the kernel's Trace (:meth:`from_trace`); the step-by-step loop records the same
    series; both accumulate effort, chattering and steps with one function, ``core.step.account``."""

    t: np.ndarray  # (T,)
    p: np.ndarray  # (T, B, n, d) all agents
    target: np.ndarray  # (T, B, n, d) p*(t)
    position_error: np.ndarray  # (T, B, n_f) ‖p_i - p*_i‖
    velocity_error: np.ndarray  # (T, B, n_f) ‖v_i - v_r‖
    bearing_error: np.ndarray  # (T, B, n_f) Σ_j ‖g_ij - g*_ij‖
    u: np.ndarray  # (T, B, n_f, d) applied control (after clipping)
    min_distance: np.ndarray  # (T, B)
    effort: np.ndarray  # (B, n_f) ∫‖u_i‖² dt over every step
    chattering: np.ndarray  # (B, n_f) Σ_t ‖u(t+Δ) - u(t)‖ over every step
    steps: np.ndarray  # (B,) control steps until the episode ended
    reason: np.ndarray  # (B,) why it ended
    extras: dict = field(default_factory=dict)

    def ended_at(self, world: int = 0) -> float:
        """The time world ``world`` ended (t[-1] is the longest world's max(steps) control periods)."""
        return float(self.t[-1]) * int(self.steps[world]) / max(int(self.steps.max()), 1)

    def outcome(self, world: int = 0) -> str:
        """What happened to world ``world``, in words: "diverged at t = 2.1 s", "collision at t = …",
        "converged (final error 1.2e-04 m)" or "did not converge (final error 0.31 m)"."""
        reason = str(self.reason[world])
        if reason in FAILURES:
            return f"{reason} at t = {self.ended_at(world):.2f} s"
        final = float(self.position_error[-1, world].max())
        return (
            f"converged (final error {final:.2g} m)"
            if final < SUCCESS_THRESHOLD
            else f"did not converge (final error {final:.2g} m)"
        )

    @classmethod
    def from_trace(cls, tr: Trace, reason: np.ndarray) -> Rollout:
        """The Rollout of a fused rollout's Trace (the same arrays, the paper's names)."""
        return cls(
            t=tr.t,
            p=tr.p,
            target=tr.target,
            position_error=tr.pos_err,
            velocity_error=tr.vel_err,
            bearing_error=tr.bear_err,
            u=tr.u,
            min_distance=tr.min_dist,
            effort=tr.effort,
            chattering=tr.chattering,
            steps=tr.steps,
            reason=reason,
        )


class Uncompiled:
    """A policy without its compiled kernel: makes ``rollout`` take the step-by-step Python loop
    (the reference the compiled loop is checked against)."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None:
        self.policy.reset(spec, num_worlds, seed)

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        return self.policy.act(obs, episode_start)


class _ArrayView:
    """A ParallelEnv seen as a batched env of one world (the dict form reshaped, nothing else)."""

    def __init__(self, par_env):
        self.par, self.num_worlds = par_env, 1
        self.vec = par_env.vec

    def reset(self, seed=None, options=None):
        obs, _ = self.par.reset(seed=seed, options=options)
        return np.stack([obs[a] for a in self.par.possible_agents])[None], None

    def step(self, u):
        agents = list(self.par.agents)
        obs, rew, term, trunc, info = self.par.step({a: u[0, f] for f, a in enumerate(agents)})
        a0 = agents[0]
        info_arr = {
            k: np.array([info[a0][k]]) if k in PER_WORLD else np.array([[info[a][k] for a in agents]])
            for k in INFO_KEYS
        }
        return (
            np.stack([obs[a] for a in agents])[None],
            np.array([[rew[a] for a in agents]]),
            np.array([term[a0]]),
            np.array([trunc[a0]]),
            info_arr,
        )

    def reset_worlds(self, worlds, seed=None, options=None):
        return self.reset(seed, options)


def _check_steps(record_every, max_steps, vec) -> int:
    """The number of control steps to run; refuses bad counts and records that would not fit."""
    record_every = integer(record_every, "record_every", minimum=1, floats=False)
    n_steps = (
        vec.max_cycles
        if max_steps is None
        else min(integer(max_steps, "max_steps", minimum=1, floats=False), vec.max_cycles)
    )
    s = vec.scenario
    per_record = vec.num_worlds * (2 * s.n * s.d + s.n_f * (3 + s.d) + 1)  # p, target, errors, u, min distance
    fits_in_memory(
        8.0 * (n_steps // record_every + 2) * per_record,
        f"recording {n_steps} steps of {vec.num_worlds} worlds every {record_every} step(s)",
    )
    return n_steps


def rollout(
    policy, env, seed=None, options=None, record_every: int = 1, max_steps: int | None = None, progress: bool = False
) -> Rollout:
    """Run ``policy`` for one episode in every world of ``env`` (a VectorBearingEnv or a
    ParallelEnv); worlds that end early are masked (their later data is the frozen last value).
    ``max_steps`` caps the number of control steps (default: the episode's ``max_cycles``)."""
    if getattr(policy, "compiled", None) is not None and not hasattr(env, "possible_agents"):
        return _compiled(policy, env, seed, options, record_every, max_steps, progress)
    view = _ArrayView(env) if hasattr(env, "possible_agents") else env
    vec = view.vec if isinstance(view, _ArrayView) else view
    B, s = view.num_worlds, vec.scenario
    n_steps = _check_steps(record_every, max_steps, vec)
    policy.reset(spec_of(vec), B, seed)
    obs, _ = view.reset(seed=seed, options=options)
    episode_start = np.ones(B, dtype=bool)
    live = np.ones(B, dtype=bool)
    steps = np.zeros(B, dtype=np.int64)
    reason = np.full(B, "running", dtype=object)
    effort, chatter, u_last = np.zeros((B, s.n_f)), np.zeros((B, s.n_f)), np.zeros((B, s.n_f, s.d))
    series: dict[str, list] = {
        k: [] for k in ("t", "p", "target", "position_error", "velocity_error", "bearing_error", "u", "min_distance")
    }
    _record(series, vec, vec.diagnostics(), np.zeros((B, s.n_f, s.d)))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_steps, desc=f"{s.name}", unit="step", mininterval=0.5)
    for k in range(n_steps):
        u = np.asarray(policy.act(obs, episode_start), dtype=np.float64)
        u = np.ascontiguousarray(np.clip(u, -s.u_max, s.u_max))
        episode_start = np.zeros(B, dtype=bool)
        obs, _, term, trunc, info = view.step(u)
        was_dead = ~live
        ended = (term | trunc) & live
        account_step(live, u, effort, chatter, steps, u_last, float(s.control_dt), k > 0)
        reason[ended] = np.take(REASONS, info["reason"][ended])
        live &= ~ended
        if (k + 1) % record_every == 0 or ended.any():
            _record(series, vec, vec.diagnostics(copy=False), u, frozen=was_dead)
        if bar is not None:
            bar.update(1)
        if not live.any() or k + 1 == n_steps:
            break
        if np.any(term | trunc):  # reset ended worlds so the batch can go on; their data is masked
            obs, _ = view.reset_worlds(term | trunc)  # a copy: obs may be the ParallelEnv's
            episode_start = term | trunc
    if bar is not None:
        bar.close()
    reason[live] = "horizon" if steps.max() >= vec.max_cycles else "running"
    a = {k: np.asarray(v) for k, v in series.items()}
    return Rollout(
        t=a["t"],
        p=a["p"],
        target=a["target"],
        position_error=a["position_error"],
        velocity_error=a["velocity_error"],
        bearing_error=a["bearing_error"],
        u=a["u"],
        min_distance=a["min_distance"],
        effort=effort,
        chattering=chatter,
        steps=steps,
        reason=reason,
    )


def _record(series, vec, priv, u, frozen=None):
    """Append one sample; worlds in ``frozen`` (already ended) repeat their previous sample."""
    sample = {
        "t": float(priv["time"].max()),
        "p": vec.positions(),
        "target": vec.targets(),
        "position_error": priv["position_error"].copy(),
        "velocity_error": priv["velocity_error"].copy(),
        "bearing_error": priv["bearing_error"].copy(),
        "u": u.copy(),
        "min_distance": priv["min_distance"].copy(),
    }
    if frozen is not None and frozen.any():
        for k, v in sample.items():
            if k != "t":
                v[frozen] = series[k][-1][frozen]
    for k, v in sample.items():
        series[k].append(v)


def _compiled(policy, vec, seed, options, record_every, max_steps, progress) -> Rollout:
    """rollout() for compiled policies: law and env step alternate inside the env's compiled loop."""
    n_steps = _check_steps(record_every, max_steps, vec)
    policy.reset(spec_of(vec), vec.num_worlds, seed)
    vec.reset(seed=seed, options=options)
    law, law_args = policy.compiled(np.ones(vec.num_worlds, dtype=bool))
    tr, reason = vec.run_compiled(
        law,
        law_args,
        n_steps,
        record_every,
        progress=vec.scenario.name if progress else None,
        cached_driver=getattr(policy, "rollout_driver", None),
    )
    return Rollout.from_trace(tr, reason)

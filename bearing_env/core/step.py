"""The compiled environment step (physics, sensing, errors, termination, reward) and a fused
rollout driver that calls a compiled policy kernel in the same loop.

``env_step`` is the only implementation of a step: ``VectorBearingEnv.step`` calls it once per
control period; ``fused_rollout`` calls it ``n_steps`` times without returning to Python.
Arguments are the named structures of :mod:`bearing_env.core.types`.

The kernels that run the step (``env_step``, its parallel form, ``refresh``, the fused drivers)
compile without numba's runtime (``_nrt=False``): no reference counting of the ~30 arrays of the
kernel contract at every inlined call and view, which was half of a point-mass world-step
(docs/performance.md), and no allocation (a kernel that allocates does not compile).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .reward import reward_world
from .sensing import add_noise_world, clip_world, observe_world
from .simulator import advance_world
from .vec3 import dot, load, row, sub

RUNNING, COLLISION, DIVERGED, HORIZON = 0, 1, 2, 3


@njit(cache=True, inline="always", error_model="numpy")
def _finite(state, b):
    """Whether world b's p and v are finite."""
    ok = True
    for i in range(state.p.shape[1]):
        for a in range(state.p.shape[2]):
            ok = ok and np.isfinite(state.p[b, i, a]) and np.isfinite(state.v[b, i, a])
    return ok


@njit(cache=True, inline="always", error_model="numpy")
def diagnose_world(b, state, phys, task, out):
    """True position and velocity errors of world b's followers and its smallest inter-agent
    distance (the bearing errors come with the observation, sensing.observe_world)."""
    k = state.step[b]
    _, n, d = state.p.shape
    disp, v_r = row(phys.leader_disp, k, d), row(phys.leader_vel, k, d)
    for f in range(n - phys.n_l):
        i = phys.n_l + f
        e_p = sub(sub(load(state.p, b, i, 0, d), row(task.p_star, i, d)), disp)
        e_v = sub(load(state.v, b, i, 0, d), v_r)
        out.pos_err[b, f] = np.sqrt(dot(e_p, e_p))
        out.vel_err[b, f] = np.sqrt(dot(e_v, e_v))
    best = np.inf
    for i in range(n):
        p_i = load(state.p, b, i, 0, d)
        for j in range(i + 1, n):
            e = sub(p_i, load(state.p, b, j, 0, d))
            best = min(best, dot(e, e))
    out.min_dist[b] = np.sqrt(best)


@njit(cache=True, inline="always", error_model="numpy")
def _max_speed(state, b, n_l):
    """The largest follower speed ‖v_i‖ of world b."""
    best = 0.0
    for i in range(n_l, state.v.shape[1]):
        s = 0.0
        for a in range(state.v.shape[2]):
            s += state.v[b, i, a] ** 2
        best = max(best, s)
    return np.sqrt(best)


@njit(cache=True, inline="always", error_model="numpy")
def step_world(b, u, state, phys, sens, task, out, work):
    """One control period of world b: clip u, integrate, sense, diagnose, end the episode or not,
    reward (core.reward), and the copy of its observation into out.obs_out if one is wanted."""
    _, n, d = state.p.shape
    n_f = n - phys.n_l
    for i in range(n):
        for a in range(d):
            work.p_prev[b, i, a] = state.p[b, i, a]
            work.v_prev[b, i, a] = state.v[b, i, a]
    for f in range(n_f):
        out.clipped[b, f] = 0
        for a in range(d):
            if abs(u[b, f, a]) > task.u_max:
                out.clipped[b, f] = 1
                u[b, f, a] = task.u_max if u[b, f, a] > 0 else -task.u_max
    advance_world(b, state, u, phys)
    state.step[b] += 1
    finite = _finite(state, b)
    if not finite:  # keep the last finite state
        for i in range(n):
            for a in range(d):
                state.p[b, i, a] = work.p_prev[b, i, a]
                state.v[b, i, a] = work.v_prev[b, i, a]
    observe_world(b, state.p, state.v, sens, out.obs, out.bear_err)
    diagnose_world(b, state, phys, task, out)
    if sens.bearing_noise > 0.0 or sens.rate_noise > 0.0:  # after the bearing errors, which use true bearings
        add_noise_world(b, out.obs, sens, state.step[b])
        clip_world(b, out.obs, sens)
    r = RUNNING
    if state.step[b] >= task.max_cycles:
        r = HORIZON
    if out.min_dist[b] < task.collision_distance:
        r = COLLISION
    worst = 0.0
    for f in range(n_f):
        worst = max(worst, out.pos_err[b, f])
    if not finite or worst > task.divergence_distance or _max_speed(state, b, phys.n_l) > task.max_speed:
        r = DIVERGED
    out.reason[b] = r
    reward_world(b, u, r == COLLISION or r == DIVERGED, task, out)
    if out.obs_out.shape[0] > 0:
        for f in range(n_f):
            for k in range(out.obs.shape[2]):
                out.obs_out[b, f, k] = out.obs[b, f, k]


@njit(cache=True, error_model="numpy", _nrt=False)
def env_step(active, u, state, phys, sens, task, out, work):
    """One control period for every active world (step_world over the batch): what
    VectorBearingEnv.step calls from Python and every fused rollout calls once per period."""
    for b in range(state.p.shape[0]):
        if active[b]:
            step_world(b, u, state, phys, sens, task, out, work)


@njit(cache=True, error_model="numpy", _nrt=False)
def _step_worlds(lo, hi, active, u, state, phys, sens, task, out, work):
    """step_world for worlds lo..hi-1, a call per chunk of worlds. step_world inlined into a prange
    body instead computed wrong states (numba 0.68; now its array analysis rejects the 3-tuples);
    tests/test_simulator.py checks the parallel step against the serial one bit for bit."""
    for b in range(lo, hi):
        if active[b]:
            step_world(b, u, state, phys, sens, task, out, work)


# The same loop over cores, for large batches. A function of its own: numba's cache would
# otherwise serve one compiled variant for both (same source function).
@njit(cache=True, parallel=True, error_model="numpy", _nrt=False)
def env_step_parallel(active, u, state, phys, sens, task, out, work):
    """env_step with the worlds cut into one chunk per thread (``work.chunks``): numba's parallel
    loop counts references to the arrays it passes at each iteration, from every thread on the same
    counters (~10 µs per chunk on 2 threads), so the chunks are few and large."""
    B = state.p.shape[0]
    chunks = max(1, min(B, work.chunks))
    for c in prange(chunks):
        _step_worlds(c * B // chunks, (c + 1) * B // chunks, active, u, state, phys, sens, task, out, work)


# Measured on 2 cores (kernel alone, medians of 5): the parallel call costs a few µs of thread wake-up,
# so at B = 8-16 the serial step is as fast or faster; at 32 they are even for point masses and the
# parallel one is 1.2x for the two-link plant; at 64, 1.5-1.8x. The fused rollout (many steps in a row,
# often small B) switches later.
PARALLEL_MIN_WORLDS = 32
PARALLEL_MIN_WORLDS_FUSED = 64


def step_kernel(num_worlds: int, min_worlds: int = PARALLEL_MIN_WORLDS):
    """env_step_parallel for batches of at least ``min_worlds``, else the serial env_step."""
    return env_step_parallel if num_worlds >= min_worlds else env_step


def resolve(dispatcher, *args):
    """The compiled overload of ``dispatcher`` for the types of ``args`` (compiled or loaded from
    the cache now), callable without numba's per-call type dispatch, which costs ~8 µs for the
    NamedTuples of the kernel contract. Later calls must pass arguments of exactly these types
    (same dtypes, dimensions and C layout): the owner's buffers, fixed at construction."""
    sig = tuple(dispatcher.typeof_pyval(a) for a in args)
    return dispatcher.overloads[sig].entry_point if sig in dispatcher.overloads else dispatcher.compile(sig)


@njit(cache=True, error_model="numpy", _nrt=False)
def refresh(worlds, state, phys, sens, task, out):
    """Observations and diagnostics of the given worlds from their current state (after a reset),
    then their sensor noise; the other worlds' outputs stay as they are."""
    for b in worlds:
        observe_world(b, state.p, state.v, sens, out.obs, out.bear_err)
        diagnose_world(b, state, phys, task, out)
        if sens.bearing_noise > 0.0 or sens.rate_noise > 0.0:
            add_noise_world(b, out.obs, sens, state.step[b])
            clip_world(b, out.obs, sens)


@njit(cache=True, error_model="numpy")
def _record(trace, n_rec, state, phys, task, out, dt):
    """Write sample n_rec of every world into the trace."""
    B, n, d = state.p.shape
    t_max = 0.0
    for b in range(B):
        t_max = max(t_max, state.step[b] * dt)
        for i in range(n):
            for a in range(d):
                trace.p[n_rec, b, i, a] = state.p[b, i, a]
                trace.target[n_rec, b, i, a] = task.p_star[i, a] + phys.leader_disp[state.step[b], a]
        for f in range(n - phys.n_l):
            trace.pos_err[n_rec, b, f] = out.pos_err[b, f]
            trace.vel_err[n_rec, b, f] = out.vel_err[b, f]
            trace.bear_err[n_rec, b, f] = out.bear_err[b, f]
            for a in range(d):
                trace.u[n_rec, b, f, a] = trace.u_last[b, f, a]
        trace.min_dist[n_rec, b] = out.min_dist[b]
    trace.t[n_rec] = t_max


@njit(cache=True, inline="always", error_model="numpy")
def account(active, u, effort, chattering, steps, u_last, dt, has_last):
    """After a step with the applied control u: effort ∫‖u_i‖² dt and chattering Σ‖u(t+Δ) - u(t)‖
    (from the second step, ``has_last``) of every follower of the active worlds, their step
    counts, and u kept as u_last. The one place episode totals are computed, on either path."""
    B, n_f, d = u.shape
    for b in range(B):
        if not active[b]:
            continue
        for f in range(n_f):
            e = 0.0
            c = 0.0
            for a in range(d):
                e += u[b, f, a] ** 2
                c += (u[b, f, a] - u_last[b, f, a]) ** 2
                u_last[b, f, a] = u[b, f, a]
            effort[b, f] += e * dt
            if has_last:
                chattering[b, f] += np.sqrt(c)
        steps[b] += 1


@njit(cache=True, error_model="numpy", _nrt=False)
def account_step(active, u, effort, chattering, steps, u_last, dt, has_last):
    """account as a call of its own (the step-by-step rollout calls it from Python)."""
    account(active, u, effort, chattering, steps, u_last, dt, has_last)


@njit(inline="always", error_model="numpy", _nrt=False)
def fused_rollout(law, step, args):
    """Up to n_steps of law → step (env_step or env_step_parallel) for every active world, without
    leaving compiled code.

    Worlds that end stop (inactive) with their data frozen. Samples go into ``trace`` from index
    ``n_rec`` (n_rec = 0 records the current state first), every ``record_every`` steps and
    whenever a world ends. Returns (steps run, samples written so far). ``args`` is (n_steps,
    record_every, law_args, active, u, state, phys, sens, task, out, work, dt, trace, n_rec, has_last), one
    tuple so that a driver is one line (numba inlines no ``*args``).

    Called from Python with ``law`` and ``step`` dispatchers this is compiled in every process (numba
    cannot cache a function that takes functions as values); a law's own cached driver (a policy's
    ``rollout_driver``) inlines it with ``law`` and ``env_step`` fixed at compile time, so numba's
    on-disk cache serves it. ``step`` is called, not inlined: numba compiles the step's body once
    (env_step's, about a minute on a 2-core VM) instead of again in every driver, and the call per
    control period (its arguments are the kernel contract's NamedTuples) changes no arithmetic.
    The parallel step is never fixed into a cached driver: numba writes a broken entry for a cached
    function that links a ``parallel=True`` kernel loaded from the cache (the next process to load
    it crashes; tests/test_fused.py), so large batches compile their loop once per process."""
    (n_steps, record_every, law_args, active, u, state, phys, sens, task, out, work, dt, trace, n_rec, has_last) = args
    B = state.p.shape[0]
    if n_rec == 0:
        _record(trace, 0, state, phys, task, out, dt)
        n_rec = 1
    k = 0
    while k < n_steps:
        law(out.obs, u, *law_args)
        step(active, u, state, phys, sens, task, out, work)
        account(active, u, trace.effort, trace.chattering, trace.steps, trace.u_last, dt, has_last)
        any_ended = False
        for b in range(B):
            if active[b] and out.reason[b] != RUNNING:
                any_ended = True
        has_last = True
        k += 1
        if k % record_every == 0 or any_ended:
            _record(trace, n_rec, state, phys, task, out, dt)
            n_rec += 1
        n_active = 0
        for b in range(B):
            if active[b] and out.reason[b] != RUNNING:
                active[b] = False
            if active[b]:
                n_active += 1
        if n_active == 0:
            break
    return k, n_rec


def driver(law, parallel: bool = False, cached=None):
    """The fused rollout for ``law``: ``cached`` (the law's own cached serial driver, see
    ``fused_rollout``) where given and not ``parallel``, else the generic ``fused_rollout``
    compiled in this process (always for ``parallel``)."""
    if cached is not None and not parallel:
        return cached
    step = env_step_parallel if parallel else env_step
    return lambda args: fused_rollout(law, step, args)

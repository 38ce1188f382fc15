"""A set policy evaluated in compiled kernels: the same numbers on any x86-64 CPU, inside the fused rollout.

Evaluating a checkpoint through torch runs its matrix products in CPU-dispatched kernels (MKL and
ATen pick AVX-512, AVX2 or SSE code by the CPU), whose sums round differently; amplified by a
closed loop, episodes then differ between CPU models. :class:`CompiledSetNetwork` takes the weights
of a deep-sets checkpoint (``agents.features.BearingSetExtractor`` + tanh policy layers + a linear
action layer, the shipped recipe) and evaluates the same function in float64 in a numba kernel whose
sums run in one fixed order and whose tanh is arithmetic only (:func:`tanh`): bit-identical across
CPUs and C libraries (numba contracts no multiply-add without ``fastmath``). It agrees with the torch forward to float32
rounding (``tests/test_rl_policies.py``).

The whole policy is a kernel law ``law(obs, u, *args)`` of the env's compiled loop
(``bearing_env.rollout``), as the analytic baselines are: :func:`set_law` (``u = scale · a``) and the
residuals on the two compiled base laws, :func:`residual_pid_law` and :func:`residual_adaptive_law`
(``u = u_base + scale · σ · a``, ``agents.features``), each holding the network's decision for the
decision period. Each has its cached fused rollout (``*_rollout``). A set policy with the integral
memory (``agents.features``, eq. integral / gated integral) keeps each follower's z_i in the kernel's
buffers, zeroed where a world's episode starts, with the training env's update (:func:`integrate`).
Policies of another shape (MLP with VecNormalize, frame stacks, recurrent) stay on torch and the
step-by-step loop.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from baselines.adaptive import adaptive_law
from baselines.pid import integrate, pid_law
from bearing_env.core.elementary import exp, tanh
from bearing_env.core.sensing import slot_offsets
from bearing_env.core.step import env_step, fused_rollout

from .memory import GATE_EPS, INTEGRAL_LIMIT

SET_ENCODER = ("phi", "rho", "rate_scale", "velocity_scale", "memory")  # what it reads of a BearingSetExtractor


def _layers(module) -> list[tuple[np.ndarray, np.ndarray]]:
    """(W, b) of every Linear of an ``nn.Sequential`` of Linear + Tanh (ValueError for anything else)."""
    from torch import nn

    out = []
    for m in module:
        if isinstance(m, nn.Linear):
            out.append((m.weight.detach().double().numpy(), m.bias.detach().double().numpy()))
        elif not isinstance(m, nn.Tanh):
            raise ValueError(f"layer {type(m).__name__} is not Linear or Tanh")
    return out


def pack(layers) -> tuple[np.ndarray, np.ndarray]:
    """Dense layers [(W (out, in), b)] as :func:`dense` reads them: a table (layers, 3) of n_out, n_in and the
    layer's first entry, and one flat float64 array holding each layer's W^T (row j, n_out entries long: input
    j's weight on every output, the inner loop's vector) then b, every layer packed at its own width (no
    padding to the widest: the array holds the weights, not width² of zeros)."""
    table, blocks, first = [], [], 0
    for W, b in layers:
        n_out, n_in = W.shape
        table.append((n_out, n_in, first))
        blocks += [np.ascontiguousarray(W.T, dtype=np.float64).ravel(), np.asarray(b, dtype=np.float64).ravel()]
        first += (n_in + 1) * n_out
    return np.asarray(table, dtype=np.int64).reshape(-1, 3), np.ascontiguousarray(np.concatenate(blocks))


@njit(inline="always")
def _row(weights, first, n_out, j):
    """Row j of a layer packed at ``first`` (:func:`pack`): input j's weight on every output, then b at j = n_in."""
    return weights[first + j * n_out : first + (j + 1) * n_out]


class SetNet(NamedTuple):
    """A compiled set network's weights, the observation entries it reads, and its work buffers
    (rows: followers evaluated at once; slot rows: their real neighbour slots)."""

    keep: np.ndarray  # (inputs,) observation entries read (all but the own position)
    table: np.ndarray  # (layers, 3) n_out, n_in, first row in weights
    weights: np.ndarray  # flat (pack): a layer's W^T (row j: input j's weight on every output), then b
    ranges: np.ndarray  # (4, 2) layers of phi, rho, the policy net and the action layer
    d: int
    bound: float  # the action's bound A: actions are clipped to [-A, A]
    rate_scale: float
    velocity_scale: float
    memory: int  # d with the integral memory (z_i the inputs' last d entries), else 0
    gated: bool  # eq. (gated integral) rather than eq. (integral)
    period: float  # Δ, the decision period the memory integrates over
    eps: float  # ε of eq. (gated integral)
    limit: float  # Z, the anti-windup bound
    z: np.ndarray  # (rows, d) each follower's z_i (row b n_f + f)
    x: np.ndarray  # (rows, inputs) the inputs of the rows evaluated
    where: np.ndarray  # (rows, 3) their world, follower and first slot key (b n_f + f) D
    owner: np.ndarray  # (slot rows,) the row of each slot row
    key: np.ndarray  # (slot rows,) its slot key
    todo: np.ndarray  # (slot rows,) slot rows whose zero message is not cached
    g_star: np.ndarray  # (keys, d) the g* a key's zero message was computed for
    msg0: np.ndarray  # (keys, width) φ(0, 0, g*) per key: constant while g* is
    valid: np.ndarray  # (keys,) 1 where msg0 holds a value
    a: np.ndarray  # (slot rows, width) layer buffers
    b: np.ndarray
    msg: np.ndarray  # (slot rows, width) phi's output on the slots
    inp: np.ndarray  # (slot rows, width) inputs of a batch of rows
    inp0: np.ndarray
    feats: np.ndarray  # (rows, width) the extractor's features
    res: np.ndarray  # (slot rows, width) a batch's output


class CompiledSetNetwork:
    """The deterministic action of a deep-sets SB3 policy (see the module docstring)."""

    def __init__(self, policy, d: int, bound: float = 1.0, gated: bool = False):
        from torch import nn

        fx = policy.pi_features_extractor if hasattr(policy, "pi_features_extractor") else policy.features_extractor
        if not all(hasattr(fx, a) for a in SET_ENCODER):  # duck-typed: agents.features imports this module
            raise ValueError(f"features extractor {type(fx).__name__} is not BearingSetExtractor")
        if policy.mlp_extractor.policy_net is not None and any(
            not isinstance(m, (nn.Linear, nn.Tanh)) for m in policy.mlp_extractor.policy_net
        ):
            raise ValueError("policy layers other than Linear + Tanh")
        nets = [
            _layers(fx.phi),
            _layers(fx.rho),
            _layers(policy.mlp_extractor.policy_net),
            _layers([policy.action_net]),
        ]
        counts = np.cumsum([0] + [len(n) for n in nets])
        self.table, self.weights = pack([layer for net in nets for layer in net])
        self.ranges = np.asarray([(counts[k], counts[k + 1]) for k in range(4)], dtype=np.int64)
        self.d, self.rate_scale, self.velocity_scale = d, float(fx.rate_scale), float(fx.velocity_scale)
        self.bound, self.memory, self.gated = float(bound), int(fx.memory), gated

    def net(self, keep: np.ndarray, rows: int, period: float = 0.0) -> SetNet:
        """The kernel's argument for up to ``rows`` followers at once (a world's follower f is row
        b n_f + f of the cache) whose observation entries ``keep`` are the network's input (then z_i with
        the memory, integrated over decisions ``period`` seconds apart)."""
        width = int(max(self.table[:, 0].max(), self.table[:, 1].max())) + 3 * self.d
        slots = rows * max(1, (len(keep) - self.d) // (1 + 3 * self.d))

        def ints():
            return np.zeros(slots, np.int64)

        def wide(n=slots):
            return np.zeros((n, width))

        return SetNet(
            keep=np.ascontiguousarray(keep, dtype=np.int64),
            table=self.table,
            weights=self.weights,
            ranges=self.ranges,
            d=self.d,
            bound=self.bound,
            rate_scale=self.rate_scale,
            velocity_scale=self.velocity_scale,
            memory=self.memory,
            gated=self.gated,
            period=float(period),
            eps=GATE_EPS,
            limit=INTEGRAL_LIMIT,
            z=np.zeros((rows, self.d)),
            x=np.zeros((rows, len(keep) + self.memory)),
            where=np.zeros((rows, 3), np.int64),
            owner=ints(),
            key=ints(),
            todo=ints(),
            g_star=np.zeros((slots, self.d)),
            msg0=wide(),
            valid=ints(),
            a=wide(),
            b=wide(),
            msg=wide(),
            inp=wide(),
            inp0=wide(),
            feats=wide(rows),
            res=wide(),
        )

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """x (rows, inputs) float64 observations without position (then z_i with the memory) -> a (rows, d)
        in [-A, A] (A: the bound)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        net, out = self.net(np.arange(x.shape[1] - self.memory), len(x)), np.empty((len(x), self.d))
        net.x[:] = x
        net.where[:, 2] = np.arange(len(x)) * (len(net.key) // len(x))
        _set_actions(net, len(x), out)
        return out


@njit(cache=True, error_model="numpy")
def _affine(weights, first, n_out, j0, n_in, s, o):
    """o = b + Σ_{j ≥ j0} s_j W[:, j] for one row (s_j = 0 below j0: the centring terms' zeroed inputs).
    Each output sums its terms in the order j = j0, j0 + 1, ... (outputs are the vector lanes, never
    reassociated), four inputs per pass over the outputs."""
    bias = _row(weights, first, n_out, n_in)
    for i in range(n_out):
        o[i] = bias[i]
    j = j0
    while j + 4 <= n_in:
        w0, w1 = _row(weights, first, n_out, j), _row(weights, first, n_out, j + 1)
        w2, w3 = _row(weights, first, n_out, j + 2), _row(weights, first, n_out, j + 3)
        x0, x1, x2, x3 = s[j], s[j + 1], s[j + 2], s[j + 3]
        for i in range(n_out):
            o[i] = (((o[i] + w0[i] * x0) + w1[i] * x1) + w2[i] * x2) + w3[i] * x3
        j += 4
    while j < n_in:
        w, xj = _row(weights, first, n_out, j), s[j]
        for i in range(n_out):
            o[i] += w[i] * xj
        j += 1


@njit(cache=True, error_model="numpy")
def _affine4(weights, first, n_out, j0, n_in, s, o, r):
    """:func:`_affine` for rows r..r+3 of s into the same rows of o, each weight row loaded once for the
    four: every output sums its terms in the same order as :func:`_affine` (the same numbers)."""
    bias = _row(weights, first, n_out, n_in)
    o0, o1, o2, o3 = o[r], o[r + 1], o[r + 2], o[r + 3]
    s0, s1, s2, s3 = s[r], s[r + 1], s[r + 2], s[r + 3]
    for i in range(n_out):
        o0[i], o1[i], o2[i], o3[i] = bias[i], bias[i], bias[i], bias[i]
    j = j0
    while j + 4 <= n_in:
        w0, w1 = _row(weights, first, n_out, j), _row(weights, first, n_out, j + 1)
        w2, w3 = _row(weights, first, n_out, j + 2), _row(weights, first, n_out, j + 3)
        a0, a1, a2, a3 = s0[j], s0[j + 1], s0[j + 2], s0[j + 3]
        b0, b1, b2, b3 = s1[j], s1[j + 1], s1[j + 2], s1[j + 3]
        c0, c1, c2, c3 = s2[j], s2[j + 1], s2[j + 2], s2[j + 3]
        e0, e1, e2, e3 = s3[j], s3[j + 1], s3[j + 2], s3[j + 3]
        for i in range(n_out):
            u0, u1, u2, u3 = w0[i], w1[i], w2[i], w3[i]
            o0[i] = (((o0[i] + u0 * a0) + u1 * a1) + u2 * a2) + u3 * a3
            o1[i] = (((o1[i] + u0 * b0) + u1 * b1) + u2 * b2) + u3 * b3
            o2[i] = (((o2[i] + u0 * c0) + u1 * c1) + u2 * c2) + u3 * c3
            o3[i] = (((o3[i] + u0 * e0) + u1 * e1) + u2 * e2) + u3 * e3
        j += 4
    while j < n_in:
        w = _row(weights, first, n_out, j)
        a0, b0, c0, e0 = s0[j], s1[j], s2[j], s3[j]
        for i in range(n_out):
            u = w[i]
            o0[i] += u * a0
            o1[i] += u * b0
            o2[i] += u * c0
            o3[i] += u * e0
        j += 1


@njit(inline="always", error_model="numpy")
def activate(v, code):
    """The activation ``code`` of v: 0 tanh, 1 relu, 2 elu, 3 identity (agents.foreign.ACTIVATIONS), in
    arithmetic only (:mod:`bearing_env.core.elementary`)."""
    if code == 0:
        return tanh(v)
    if code == 1:
        return 0.0 if v < 0.0 else v  # -0.0 and NaN pass, as numpy's maximum(v, 0) passes them
    if code == 2:
        return exp(v) - 1.0 if v < 0.0 else v
    return v


@njit(cache=True, error_model="numpy")
def dense(table, weights, first, stop, x, rows, n, j0, net, tanh_last, activation=0):
    """Layers first..stop-1 on x[:rows, :n] into net.res (the first layer's inputs below j0 are zero);
    :func:`activate` after each but the last (tanh after the last only if ``tanh_last``); returns the
    result's width."""
    src, dst = net.a, net.b
    for r in range(rows):
        for k in range(n):
            src[r, k] = x[r, k]
    for layer in range(first, stop):
        n_out, n_in, row = table[layer, 0], table[layer, 1], table[layer, 2]
        start = j0 if layer == first else 0
        r = 0
        while r + 4 <= rows:
            _affine4(weights, row, n_out, start, n_in, src, dst, r)
            r += 4
        while r < rows:
            _affine(weights, row, n_out, start, n_in, src[r], dst[r])
            r += 1
        code = activation if layer < stop - 1 else (0 if tanh_last else 3)
        if code == 0:  # tanh's own loop: it vectorises (elementary.tanh has no branches)
            for r in range(rows):
                o = dst[r]
                for i in range(n_out):
                    o[i] = tanh(o[i])
        elif code != 3:
            for r in range(rows):
                o = dst[r]
                for i in range(n_out):
                    o[i] = activate(o[i], code)
        src, dst = dst, src
        n = n_out
    for r in range(rows):
        for k in range(n):
            net.res[r, k] = src[r, k]
    return n


@njit(cache=True, error_model="numpy")
def _set_actions(net, rows, out):
    """The BearingSetExtractor forward (agents.features), then the policy and action layers, for the
    inputs net.x[:rows]; writes the actions clipped to [-A, A] (A = net.bound) into out (rows, d)."""
    d, table, weights, ranges, x = net.d, net.table, net.weights, net.ranges, net.x
    inp, inp0, feats, res, msg0 = net.inp, net.inp0, net.feats, net.res, net.msg0
    mem = net.memory
    n_x = x.shape[1] - mem  # the observation's entries; z_i after them
    slot = 1 + 3 * d
    D = (n_x - d) // slot
    hidden = table[ranges[0, 1] - 1, 0]  # phi's output width
    m, t = 0, 0
    for r in range(rows):
        for k in range(2 * d):
            feats[r, k] = 0.0
        for s in range(D):
            base = s * slot
            if x[r, base] == 0.0:
                continue  # a padded slot
            key = net.where[r, 2] + s
            cached = net.valid[key] == 1
            for c in range(d):
                e = x[r, base + 1 + c] - x[r, base + 1 + 2 * d + c]
                rate = x[r, base + 1 + d + c] * net.rate_scale
                inp[m, c], inp[m, d + c], inp[m, 2 * d + c] = e, rate, x[r, base + 1 + 2 * d + c]
                inp0[t, c], inp0[t, d + c], inp0[t, 2 * d + c] = 0.0, 0.0, x[r, base + 1 + 2 * d + c]
                cached = cached and net.g_star[key, c] == x[r, base + 1 + 2 * d + c]
                feats[r, c] += e
                feats[r, d + c] += rate
            if not cached:
                net.todo[t] = m
                t += 1
            net.owner[m], net.key[m] = r, key
            m += 1
    n = dense(table, weights, ranges[0, 0], ranges[0, 1], inp, m, 3 * d, 0, net, True)
    _copy(res, net.msg, m, n)
    if t > 0:  # the zero messages φ(0, 0, g*) not cached yet
        dense(table, weights, ranges[0, 0], ranges[0, 1], inp0, t, 3 * d, 2 * d, net, True)
        for q in range(t):
            key = net.key[net.todo[q]]
            for k in range(n):
                msg0[key, k] = res[q, k]
            for c in range(d):
                net.g_star[key, c] = inp0[q, 2 * d + c]
            net.valid[key] = 1
    for r in range(rows):  # rho's inputs: [pooled, c_v v] and [0, c_v v]
        for k in range(hidden):
            inp[r, k], inp0[r, k] = 0.0, 0.0
        for c in range(d):
            v = x[r, n_x - d + c] * net.velocity_scale
            inp[r, hidden + c], inp0[r, hidden + c] = v, v
    for q in range(m):  # pooled: slot by slot, each slot's message then minus its zero message
        r = net.owner[q]
        for k in range(hidden):
            inp[r, k] += net.msg[q, k]
            inp[r, k] -= msg0[net.key[q], k]
    n = dense(table, weights, ranges[1, 0], ranges[1, 1], inp, rows, hidden + d, 0, net, True)
    for r in range(rows):
        for c in range(mem):
            feats[r, 2 * d + c] = x[r, n_x + c]
        for k in range(n):
            feats[r, 2 * d + mem + k] = res[r, k]
    dense(table, weights, ranges[1, 0], ranges[1, 1], inp0, rows, hidden + d, hidden, net, True)
    for r in range(rows):
        for k in range(n):
            feats[r, 2 * d + mem + k] -= res[r, k]
    n = 2 * d + mem + n
    src = feats
    if ranges[2, 1] > ranges[2, 0]:
        n = dense(table, weights, ranges[2, 0], ranges[2, 1], feats, rows, n, 0, net, True)
        src = res
    _copy(src, inp, rows, n)
    dense(table, weights, ranges[3, 0], ranges[3, 1], inp, rows, n, 0, net, False)
    for r in range(rows):
        for c in range(d):
            out[r, c] = min(max(res[r, c], -net.bound), net.bound)


@njit(cache=True, error_model="numpy")
def _copy(src, dst, rows, n):
    for r in range(rows):
        for k in range(n):
            dst[r, k] = src[r, k]


@njit(cache=True, error_model="numpy")
def decide(obs, net, held, count, repeat):
    """A new network action per follower of every world whose decision is due (every ``repeat``
    control steps from its episode's start), held in ``held`` (B, n_f, d) in between; with the memory,
    z_i is read as the last inputs, then integrated from this decision's Σ_j e_ij (zeroed at count 0)."""
    B, n_f, _ = obs.shape
    D = net.key.shape[0] // net.x.shape[0]  # slots per follower
    n_keep, mem = net.keep.shape[0], net.memory
    rows = 0
    for b in range(B):
        if count[b] == 0:  # a new episode: the memory starts empty
            for f in range(n_f):
                for c in range(mem):
                    net.z[b * n_f + f, c] = 0.0
        if count[b] % repeat == 0:
            for f in range(n_f):
                for k in range(n_keep):
                    net.x[rows, k] = obs[b, f, net.keep[k]]
                for c in range(mem):
                    net.x[rows, n_keep + c] = net.z[b * n_f + f, c]
                net.where[rows, 0], net.where[rows, 1], net.where[rows, 2] = b, f, (b * n_f + f) * D
                rows += 1
        count[b] += 1
    if rows == 0:
        return
    _set_actions(net, rows, net.res)  # res is free once the action layer has run: reused as the output
    for r in range(rows):
        b, f = net.where[r, 0], net.where[r, 1]
        for c in range(held.shape[2]):
            held[b, f, c] = net.res[r, c]
        if mem:  # the features' first d entries are this row's Σ_j e_ij
            i = b * n_f + f
            integrate(net.z[i : i + 1], net.feats[r : r + 1, :mem], net.period, net.eps, net.limit, net.gated)


@njit(cache=True, error_model="numpy")
def sigma(o, D, d, eps):
    """σ_i = s_i / (s_i + ε), s_i = Σ_j ‖g_ij - g*_ij‖ over the real slots of one observation (eq. residual)."""
    s = 0.0
    for k in range(D):
        m, g, _, g_star = slot_offsets(k, d)
        if o[m] != 0.0:
            sq = 0.0
            for c in range(d):
                sq += (o[g + c] - o[g_star + c]) ** 2
            s += math.sqrt(sq)
    return s / (s + eps)


@njit(cache=True, error_model="numpy")
def gated(obs, u, a, scale, eps, D):
    """u += scale · σ_i · a_i for every follower of every world (the residual correction, in place)."""
    B, n_f, d = u.shape
    for b in range(B):
        for f in range(n_f):
            w = scale * sigma(obs[b, f], D, d, eps)
            for c in range(d):
                u[b, f, c] = u[b, f, c] + w * a[b, f, c]


@njit(cache=True, error_model="numpy")
def set_law(obs, u, net, held, count, repeat, scale):
    """A policy from scratch: u = scale · a (a held for the decision period)."""
    decide(obs, net, held, count, repeat)
    B, n_f, d = u.shape
    for b in range(B):
        for f in range(n_f):
            for c in range(d):
                u[b, f, c] = scale * held[b, f, c]


@njit(cache=True, error_model="numpy")
def residual_pid_law(obs, u, net, held, count, repeat, scale, eps, D, base):
    """A residual on the bearing PD/PID law (baselines.pid.pid_law with its args ``base``)."""
    pid_law(obs, u, *base)
    decide(obs, net, held, count, repeat)
    gated(obs, u, held, scale, eps, D)


@njit(cache=True, error_model="numpy")
def residual_adaptive_law(obs, u, net, held, count, repeat, scale, eps, D, base):
    """A residual on the adaptive law (baselines.adaptive.adaptive_law with its args ``base``)."""
    adaptive_law(obs, u, *base)
    decide(obs, net, held, count, repeat)
    gated(obs, u, held, scale, eps, D)


@njit(cache=True, error_model="numpy", _nrt=False)
def set_rollout(args):  # the fused rollouts of the three laws, cached on disk (baselines.base)
    return fused_rollout(set_law, env_step, args)


@njit(cache=True, error_model="numpy", _nrt=False)
def residual_pid_rollout(args):
    return fused_rollout(residual_pid_law, env_step, args)


@njit(cache=True, error_model="numpy", _nrt=False)
def residual_adaptive_rollout(args):
    return fused_rollout(residual_adaptive_law, env_step, args)


RESIDUALS = {
    pid_law: (residual_pid_law, residual_pid_rollout),
    adaptive_law: (residual_adaptive_law, residual_adaptive_rollout),
}  # base law -> residual law, driver


__all__ = [
    "CompiledSetNetwork",
    "RESIDUALS",
    "SetNet",
    "activate",
    "decide",
    "dense",
    "gated",
    "integrate",
    "pack",
    "residual_adaptive_law",
    "residual_pid_law",
    "set_law",
    "set_rollout",
    "sigma",
]

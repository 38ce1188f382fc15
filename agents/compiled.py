"""A set policy's network evaluated in a compiled kernel: the same numbers on any x86-64 CPU.

Evaluating a checkpoint through torch runs its matrix products in CPU-dispatched kernels (MKL and
ATen pick AVX-512, AVX2 or SSE code by the CPU), whose sums round differently; amplified by a
closed loop, episodes then differ between CPU models. :class:`CompiledSetNetwork` takes the weights
of a deep-sets checkpoint (``agents.features.BearingSetExtractor`` + tanh policy layers + a linear
action layer, the shipped recipe) and evaluates the same function in float64 in a numba kernel whose
sums run in one fixed order and whose tanh is the C library's: bit-identical across CPUs (numba
contracts no multiply-add without ``fastmath``), and with no per-call torch overhead. It agrees with
the torch forward to float32 rounding (``tests/test_rl_policies.py``). Policies of another shape
(MLP with VecNormalize, frame stacks, recurrent) stay on torch.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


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


class CompiledSetNetwork:
    """The deterministic action of a deep-sets SB3 policy (see the module docstring)."""

    def __init__(self, policy, d: int):
        from torch import nn

        from .features import BearingSetExtractor

        fx = policy.pi_features_extractor if hasattr(policy, "pi_features_extractor") else policy.features_extractor
        if not isinstance(fx, BearingSetExtractor):
            raise ValueError(f"features extractor {type(fx).__name__} is not BearingSetExtractor")
        if policy.mlp_extractor.policy_net is not None and any(
                not isinstance(m, (nn.Linear, nn.Tanh)) for m in policy.mlp_extractor.policy_net):
            raise ValueError("policy layers other than Linear + Tanh")
        nets = [_layers(fx.phi), _layers(fx.rho), _layers(policy.mlp_extractor.policy_net),
                _layers([policy.action_net])]
        table, params = [], []
        offset = 0
        for net in nets:
            for W, b in net:
                table.append((W.shape[0], W.shape[1], offset))
                params += [W.T.ravel(), b]  # column-major: the kernel's inner loop runs over outputs
                offset += W.size + b.size
        counts = np.cumsum([0] + [len(n) for n in nets])
        self.table = np.asarray(table, dtype=np.int64)
        self.params = np.concatenate(params).astype(np.float64)
        self.ranges = np.asarray([(counts[k], counts[k + 1]) for k in range(4)], dtype=np.int64)
        self.d, self.rate_scale, self.velocity_scale = d, float(fx.rate_scale), float(fx.velocity_scale)
        self.width = int(max(self.table[:, 0].max(), self.table[:, 1].max()))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """x (rows, inputs) float64 observations without position -> a (rows, d) in [-1, 1]."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty((len(x), self.d))
        _set_actions(x, self.d, self.rate_scale, self.velocity_scale, self.table, self.params, self.ranges,
                     self.width, out)
        return out


@njit(cache=True, error_model="numpy")
def _dense(table, params, first, stop, x, n, buf_a, buf_b, tanh_last):
    """Layers first..stop-1 on x[:n]; tanh after each (after the last only if ``tanh_last``);
    returns (result buffer, its length)."""
    src, dst = buf_a, buf_b
    src[:n] = x[:n]
    for layer in range(first, stop):
        n_out, n_in, off = table[layer, 0], table[layer, 1], table[layer, 2]
        bias = off + n_out * n_in
        for i in range(n_out):
            dst[i] = params[bias + i]
        for j in range(n_in):  # every output sums its terms in the order j = 0, 1, ...: lanes, not reassociation
            col, xj = off + j * n_out, src[j]
            for i in range(n_out):
                dst[i] += params[col + i] * xj
        if layer < stop - 1 or tanh_last:
            for i in range(n_out):
                dst[i] = math.tanh(dst[i])
        src, dst = dst, src
        n = n_out
    return src, n


@njit(cache=True, error_model="numpy")
def _set_actions(x, d, rate_scale, velocity_scale, table, params, ranges, width, out):
    """The BearingSetExtractor forward (agents.features) then the policy and action layers, per row."""
    slot = 1 + 3 * d
    D = (x.shape[1] - d) // slot
    a, b = np.empty(width + 3 * d), np.empty(width + 3 * d)
    inp, zero_in = np.empty(width + 3 * d), np.empty(width + 3 * d)
    hidden = table[ranges[0, 1] - 1, 0]  # phi's output width
    pooled, feats = np.empty(hidden + d), np.empty(width + 3 * d)
    for r in range(x.shape[0]):
        pooled[:] = 0.0
        for k in range(2 * d):
            feats[k] = 0.0
        for s in range(D):
            base = s * slot
            if x[r, base] == 0.0:
                continue  # a padded slot
            for c in range(d):
                e = x[r, base + 1 + c] - x[r, base + 1 + 2 * d + c]
                rate = x[r, base + 1 + d + c] * rate_scale
                inp[c], inp[d + c], inp[2 * d + c] = e, rate, x[r, base + 1 + 2 * d + c]
                zero_in[c], zero_in[d + c], zero_in[2 * d + c] = 0.0, 0.0, x[r, base + 1 + 2 * d + c]
                feats[c] += e
                feats[d + c] += rate
            m, n = _dense(table, params, ranges[0, 0], ranges[0, 1], inp, 3 * d, a, b, True)
            for k in range(n):
                pooled[k] += m[k]
            m0, n = _dense(table, params, ranges[0, 0], ranges[0, 1], zero_in, 3 * d, a, b, True)
            for k in range(n):
                pooled[k] -= m0[k]
        for c in range(d):
            v = x[r, x.shape[1] - d + c] * velocity_scale
            inp[hidden + c], zero_in[hidden + c] = v, v
        for k in range(hidden):
            inp[k], zero_in[k] = pooled[k], 0.0
        h, n = _dense(table, params, ranges[1, 0], ranges[1, 1], inp, hidden + d, a, b, True)
        for k in range(n):
            feats[2 * d + k] = h[k]
        h0, n = _dense(table, params, ranges[1, 0], ranges[1, 1], zero_in, hidden + d, a, b, True)
        for k in range(n):
            feats[2 * d + k] -= h0[k]
        n = 2 * d + n
        if ranges[2, 1] > ranges[2, 0]:
            lat, n = _dense(table, params, ranges[2, 0], ranges[2, 1], feats, n, a, b, True)
            for k in range(n):
                inp[k] = lat[k]
        else:
            for k in range(n):
                inp[k] = feats[k]
        act, n = _dense(table, params, ranges[3, 0], ranges[3, 1], inp, n, a, b, False)
        for c in range(d):
            out[r, c] = min(max(act[c], -1.0), 1.0)


__all__ = ["CompiledSetNetwork"]

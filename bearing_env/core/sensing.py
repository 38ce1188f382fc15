"""Sensing: what follower i measures (feature F2): per neighbour slot [mask, g_ij, ġ_ij, g*_ij],
padded to the largest degree, then its own p_i, v_i. No distances, no neighbour states.

The layout is defined once, by :func:`slot_offsets` and :func:`own_offsets`; the compiled kernels,
the compiled baselines and :class:`ObservationLayout` all read offsets from them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit


_FLOAT_MAX = np.finfo(np.float64).max


@njit(cache=True, inline="always", error_model="numpy")
def slot_offsets(k, d):
    """Offsets of neighbour slot k's entries ``mask, g (d), ġ (d), g* (d)`` in one observation."""
    base = k * (1 + 3 * d)
    return base, base + 1, base + 1 + d, base + 1 + 2 * d


@njit(cache=True, inline="always", error_model="numpy")
def own_offsets(D, d):
    """Offsets of the follower's own ``p (d), v (d)`` after its D neighbour slots."""
    base = D * (1 + 3 * d)
    return base, base + d


@njit(cache=True, inline="always", error_model="numpy")
def bearing_sums(o, D, d, a):
    """Component a of Σ_j (g_ij - g*_ij) and of Σ_j ġ_ij over the real slots of one observation."""
    e = 0.0
    rate = 0.0
    for k in range(D):
        m, g, g_dot, g_star = slot_offsets(k, d)
        if o[m] != 0.0:
            e += o[g + a] - o[g_star + a]
            rate += o[g_dot + a]
    return e, rate


class Observation(NamedTuple):
    """Named views of a batch of observations (leading dims ``...``)."""

    mask: np.ndarray    # (..., D)        1 for a real neighbour slot, 0 for padding
    g: np.ndarray       # (..., D, d)     g_ij = (p_j - p_i)/‖p_j - p_i‖
    g_dot: np.ndarray   # (..., D, d)     ġ_ij = P_g_ij (v_j - v_i)/‖p_j - p_i‖
    g_star: np.ndarray  # (..., D, d)     desired bearing g*_ij
    p: np.ndarray       # (..., d)        own position
    v: np.ndarray       # (..., d)        own velocity


@dataclass(frozen=True)
class ObservationLayout:
    """Flat layout of one follower's observation: D slots of 1 + 3d entries, then p, v."""

    max_degree: int
    d: int

    @property
    def slot_size(self) -> int:
        return slot_offsets.py_func(1, self.d)[0]

    @property
    def size(self) -> int:
        return self.max_degree * self.slot_size + 2 * self.d

    @property
    def p(self) -> slice:
        start = own_offsets.py_func(self.max_degree, self.d)[0]
        return slice(start, start + self.d)

    @property
    def v(self) -> slice:
        start = own_offsets.py_func(self.max_degree, self.d)[1]
        return slice(start, start + self.d)

    def slot(self, k: int) -> slice:
        """Entries of neighbour slot k: [mask, g (d), ġ (d), g* (d)]."""
        return slice(k * self.slot_size, (k + 1) * self.slot_size)

    def unpack(self, obs: np.ndarray) -> Observation:
        """Split observations (..., size) into named views."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation has last dimension {obs.shape[-1]}, layout expects {self.size}")
        d, D = self.d, self.max_degree
        _, g, g_dot, g_star = slot_offsets.py_func(0, d)
        slots = obs[..., : D * self.slot_size].reshape(*obs.shape[:-1], D, self.slot_size)
        return Observation(slots[..., 0], slots[..., g:g + d], slots[..., g_dot:g_dot + d],
                           slots[..., g_star:g_star + d], obs[..., self.p], obs[..., self.v])

    def names(self) -> list[str]:
        """A name per entry, e.g. ``slot0.g[1]``, ``p[0]``."""
        out = []
        for k in range(self.max_degree):
            out.append(f"slot{k}.mask")
            out += [f"slot{k}.{q}[{a}]" for q in ("g", "g_dot", "g_star") for a in range(self.d)]
        return out + [f"{q}[{a}]" for q in ("p", "v") for a in range(self.d)]


@njit(cache=True, inline="always", error_model="numpy")
def _clip(x, lo, hi):
    """x clipped into [lo, hi]; NaN becomes 0 and an infinity left by an unbounded side the largest
    float (numpy.nan_to_num), so what the env emits is always finite."""
    x = 0.0 if x != x else min(max(x, lo), hi)
    return min(max(x, -_FLOAT_MAX), _FLOAT_MAX)


@njit(cache=True, inline="always", error_model="numpy")
def observe_world(p, v, sens, out):
    """Fill out (n_f, size) with one world's measurements g_ij, ġ_ij (eq:e_ij_g_ij and its rate),
    each clipped into the observation space as it is written (:func:`_clip`)."""
    d = p.shape[1]
    D = sens.neighbours.shape[1]
    lo, hi = sens.obs_low, sens.obs_high
    for f in range(out.shape[0]):
        i = sens.followers[f]
        o = out[f]
        o[:] = 0.0
        for s in range(sens.degree[f]):
            j = sens.neighbours[f, s]
            m, g, g_dot, g_star = slot_offsets(s, d)
            dist2 = 0.0
            for a in range(d):
                dist2 += (p[j, a] - p[i, a]) ** 2
            dist = max(np.sqrt(dist2), 1e-12)
            gv = 0.0
            for a in range(d):
                ga = (p[j, a] - p[i, a]) / dist
                o[g + a] = ga
                gv += ga * (v[j, a] - v[i, a])
            o[m] = 1.0
            for a in range(d):
                o[g_dot + a] = _clip(((v[j, a] - v[i, a]) - o[g + a] * gv) / dist, lo[g_dot + a], hi[g_dot + a])
                o[g + a] = _clip(o[g + a], lo[g + a], hi[g + a])
                o[g_star + a] = _clip(sens.g_star[f, s, a], lo[g_star + a], hi[g_star + a])
        p_at, v_at = own_offsets(D, d)
        for a in range(d):
            o[p_at + a] = _clip(p[i, a], lo[p_at + a], hi[p_at + a])
            o[v_at + a] = _clip(v[i, a], lo[v_at + a], hi[v_at + a])


@njit(cache=True, inline="always", error_model="numpy")
def clip_world(obs, sens):
    """Clip one world's observations (n_f, size) into the observation space (:func:`_clip`), after
    sensor noise (only noise or a step that ends the episode can reach past the bounds)."""
    for f in range(obs.shape[0]):
        for k in range(obs.shape[1]):
            obs[f, k] = _clip(obs[f, k], sens.obs_low[k], sens.obs_high[k])


@njit(cache=True, error_model="numpy")
def observe(p, v, sens, out):
    """observe_world for every world: out (B, n_f, size)."""
    for b in range(p.shape[0]):
        observe_world(p[b], v[b], sens, out[b])


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always", error_model="numpy")
def _uniform(key, step, index):
    """A uniform in (0, 1] from (world key, step, index) by SplitMix64: noise that depends on the
    world's seed and the time only, never on batch size or evaluation path."""
    z = key + np.uint64(step) * _GOLDEN + np.uint64(index) * _MIX2
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    z = z ^ (z >> np.uint64(31))
    return (float(z >> np.uint64(11)) + 1.0) * 2.0**-53


@njit(cache=True, inline="always", error_model="numpy")
def _normal(key, step, index):
    """A standard normal by Box–Muller from two uniforms."""
    u1 = _uniform(key, step, 2 * index)
    u2 = _uniform(key, step, 2 * index + 1)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


@njit(cache=True, error_model="numpy")
def add_noise_world(obs, sens, b, step):
    """Perturb world b's measurements (n_f, size) in place: g ← normalise(g + σ_g P_g ξ) (an
    angle error of about σ_g rad), ġ ← ġ + σ_ġ P_g ξ'; masks, g*, p and v stay exact."""
    d = sens.g_star.shape[2]
    key = sens.noise_keys[b]
    xi = np.empty(d)
    for f in range(obs.shape[0]):
        for s in range(sens.degree[f]):
            _, g_at, g_dot_at, _ = slot_offsets(s, d)
            g = obs[f, g_at: g_at + d]
            g_dot = obs[f, g_dot_at: g_dot_at + d]
            for which in range(2):
                sigma = sens.bearing_noise if which == 0 else sens.rate_noise
                if sigma == 0.0:
                    continue
                gx = 0.0
                for a in range(d):
                    xi[a] = _normal(key, step, ((f * 64 + s) * 2 + which) * 8 + a)
                    gx += g[a] * xi[a]
                for a in range(d):
                    xi[a] = sigma * (xi[a] - gx * g[a])  # P_g ξ
                if which == 1:
                    for a in range(d):
                        g_dot[a] += xi[a]
                else:
                    norm = 0.0
                    for a in range(d):
                        g[a] += xi[a]
                        norm += g[a] ** 2
                    norm = np.sqrt(norm)
                    for a in range(d):
                        g[a] /= norm

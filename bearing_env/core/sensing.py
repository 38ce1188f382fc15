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

from .elementary import cos, log
from .vec3 import dot, load, nan_to_zero, sub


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

    mask: np.ndarray  # (..., D)        1 for a real neighbour slot, 0 for padding
    g: np.ndarray  # (..., D, d)     g_ij = (p_j - p_i)/‖p_j - p_i‖
    g_dot: np.ndarray  # (..., D, d)     ġ_ij = P_g_ij (v_j - v_i)/‖p_j - p_i‖
    g_star: np.ndarray  # (..., D, d)     desired bearing g*_ij
    p: np.ndarray  # (..., d)        own position
    v: np.ndarray  # (..., d)        own velocity


FEATURES = ("all", "no_position")  # ObservationLayout.features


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

    def features(self, which: str = "all") -> np.ndarray:
        """Indices of the entries a policy reads: ``all``, or ``no_position`` (all but its own absolute
        position p_i, non-stationary while the formation travels)."""
        if which not in FEATURES:
            raise ValueError(f"unknown features {which!r}; use one of {FEATURES}")
        keep = np.arange(self.size)
        return np.delete(keep, keep[self.p]) if which == "no_position" else keep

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
        return Observation(
            slots[..., 0],
            slots[..., g : g + d],
            slots[..., g_dot : g_dot + d],
            slots[..., g_star : g_star + d],
            obs[..., self.p],
            obs[..., self.v],
        )

    def names(self) -> list[str]:
        """A name per entry, e.g. ``slot0.g[1]``, ``p[0]``."""
        out = []
        for k in range(self.max_degree):
            out.append(f"slot{k}.mask")
            out += [f"slot{k}.{q}[{a}]" for q in ("g", "g_dot", "g_star") for a in range(self.d)]
        return out + [f"{q}[{a}]" for q in ("p", "v") for a in range(self.d)]


@njit(cache=True, inline="always", error_model="numpy")
def _clip(x, sens, k):
    """x clipped into entry k's bounds [obs_low[k], obs_high[k]], NaN as 0: the bounds are finite
    (an unbounded side of the space is the largest float), so what the env emits is always finite."""
    return 0.0 if x != x else min(max(x, sens.obs_low[k]), sens.obs_high[k])


@njit(cache=True, inline="always", error_model="numpy")
def observe_world(b, p, v, sens, obs, bear_err):
    """Fill obs[b] (n_f, size) with world b's measurements g_ij, ġ_ij (eq:e_ij_g_ij and its rate)
    from p, v (B, n, d), clipped into the observation space as they are written (:func:`_clip`),
    and bear_err[b] (n_f) with each follower's bearing error Σ_j ‖g_ij - g*_ij‖ (noise-free).
    g needs no clip: with round-to-nearest, fl(√fl(x²)) = |x| and rounding is monotone, so every
    |e_a| <= the computed ‖e‖ and |g_a| <= 1 (tests/test_geometry.py); g* is in bounds already."""
    d = p.shape[2]
    D = sens.neighbours.shape[1]
    for f in range(obs.shape[1]):
        i = sens.followers[f]
        p_i, v_i = load(p, b, i, 0, d), load(v, b, i, 0, d)
        err = 0.0
        for s in range(D):
            m, g, g_dot, g_star = slot_offsets(s, d)
            if s >= sens.degree[f]:  # padding
                for k in range(m, g_star + d):
                    obs[b, f, k] = 0.0
                continue
            j = sens.neighbours[f, s]
            e, e_dot = sub(load(p, b, j, 0, d), p_i), sub(load(v, b, j, 0, d), v_i)
            dist = max(np.sqrt(dot(e, e)), 1e-12)
            g_ij = (e[0] / dist, e[1] / dist if d > 1 else 0.0, e[2] / dist if d > 2 else 0.0)  # none past d
            gv = dot(g_ij, e_dot)
            g_ok = nan_to_zero(g_ij)  # |g_a| <= 1 (above); NaN only from inf - inf
            g_s = load(sens.g_star, f, s, 0, d)  # within [-1, 1] by construction (VectorBearingEnv)
            obs[b, f, m] = 1.0
            for a in range(d):
                obs[b, f, g_dot + a] = _clip((e_dot[a] - g_ij[a] * gv) / dist, sens, g_dot + a)
                obs[b, f, g + a] = g_ok[a]
                obs[b, f, g_star + a] = g_s[a]
            diff = sub(g_ok, g_s)
            err += np.sqrt(dot(diff, diff))
        bear_err[b, f] = err
        p_at, v_at = own_offsets(D, d)
        for a in range(d):
            obs[b, f, p_at + a] = _clip(p_i[a], sens, p_at + a)
            obs[b, f, v_at + a] = _clip(v_i[a], sens, v_at + a)


@njit(cache=True, inline="always", error_model="numpy")
def clip_world(b, obs, sens):
    """Clip world b's observations obs[b] (n_f, size) into the observation space (:func:`_clip`),
    after sensor noise (only noise or a step that ends the episode can reach past the bounds)."""
    for f in range(obs.shape[1]):
        for k in range(obs.shape[2]):
            obs[b, f, k] = _clip(obs[b, f, k], sens, k)


@njit(cache=True, error_model="numpy", _nrt=False)
def observe(p, v, sens, obs, bear_err):
    """observe_world for every world: obs (B, n_f, size), bear_err (B, n_f) (compiled as the step
    kernels are, without reference counting: core.step)."""
    for b in range(p.shape[0]):
        observe_world(b, p, v, sens, obs, bear_err)


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always", error_model="numpy")
def mix64(key, step, index):
    """SplitMix64's finaliser of (key, step, index): a counter-based generator, the same 64 bits on
    any machine for the same three integers."""
    z = key + np.uint64(step) * _GOLDEN + np.uint64(index) * _MIX2
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always", error_model="numpy")
def _uniform(key, step, index):
    """A uniform in (0, 1] from (world key, step, index) (:func:`mix64`): noise that depends on the
    world's seed and the time only, never on batch size or evaluation path."""
    return (float(mix64(key, step, index) >> np.uint64(11)) + 1.0) * 2.0**-53


@njit(cache=True, inline="always", error_model="numpy")
def _normal(key, step, index):
    """A standard normal by Box–Muller from two uniforms."""
    u1 = _uniform(key, step, 2 * index)
    u2 = _uniform(key, step, 2 * index + 1)
    return np.sqrt(-2.0 * log(u1)) * cos(2.0 * np.pi * u2)


@njit(cache=True, error_model="numpy")
def add_noise_world(b, obs, sens, step):
    """Perturb world b's measurements obs[b] (n_f, size) in place: g ← normalise(g + σ_g P_g ξ) (an
    angle error of about σ_g rad), ġ ← ġ + σ_ġ P_g ξ'; masks, g*, p and v stay exact."""
    d = sens.g_star.shape[2]
    key = sens.noise_keys[b]
    for f in range(obs.shape[1]):
        for s in range(sens.degree[f]):
            _, g, g_dot, _ = slot_offsets(s, d)
            for which in range(2):
                sigma = sens.bearing_noise if which == 0 else sens.rate_noise
                if sigma == 0.0:
                    continue
                at = ((f * 64 + s) * 2 + which) * 8
                xi = (
                    _normal(key, step, at),
                    _normal(key, step, at + 1) if d > 1 else 0.0,
                    _normal(key, step, at + 2) if d > 2 else 0.0,
                )
                gx = 0.0
                for a in range(d):
                    gx += obs[b, f, g + a] * xi[a]
                if which == 1:
                    for a in range(d):
                        obs[b, f, g_dot + a] += sigma * (xi[a] - gx * obs[b, f, g + a])  # P_g ξ
                else:
                    norm = 0.0
                    for a in range(d):
                        obs[b, f, g + a] += sigma * (xi[a] - gx * obs[b, f, g + a])
                        norm += obs[b, f, g + a] ** 2
                    norm = np.sqrt(norm)
                    for a in range(d):
                        obs[b, f, g + a] /= norm

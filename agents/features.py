"""What an RL policy computes from one follower's observation, and how its action becomes a force.

:class:`BearingSetExtractor` is an SB3 features extractor over the bearing-only observation
(Hüttenrauch et al., JMLR 2019: a mean-embedding/deep-sets encoder). Per neighbour slot it reads
the bearing error ``e_ij = g_ij - g*_ij`` (never g and g* as separate inputs), the bearing rate
``ġ_ij`` and ``g*_ij`` as a role feature, all with fixed scales (no running statistics, so a
padded slot or an unseen degree cannot produce out-of-range inputs). Its output is

    [Σ_j e_ij, c_r Σ_j ġ_ij, ρ(Σ_j φ̃_ij, c_v v_i) - ρ(0, c_v v_i)],   φ̃_ij = φ(e_ij, c_r ġ_ij, g*_ij) - φ(0, 0, g*_ij)

with the sums over real neighbours only (a masked sum: permutation-invariant, any degree). With
``integral=True`` the follower also keeps a memory (``agents.memory``), the integral of its first feature

    z_i ← clip(z_i + Δ Σ_j e_ij, ±Z)   after each decision (Δ: the decision period, Z: anti-windup)    (integral)

or, with ``integral="gated"``, only near the target (conditional integration: the approach winds
nothing up), in units of ε·s so that z_i is of order 1 where it matters,

    z_i ← clip(z_i + Δ ε s_i / (ε² + ‖s_i‖²), ±Z),   s_i = Σ_j e_ij                        (gated integral)

(s_i/ε per second near the target, at most 1/2 at ‖s_i‖ = ε, ε/‖s_i‖ far from it; ε: GATE_EPS)

(:class:`agents.memory.BearingIntegral`, its own observation history only; a decision reads z_i of the earlier
decisions, as ``baselines.pid`` reads its ξ_i), read as an input after v and passed
to the action layer as a feature of its own, [Σ_j e_ij, c_r Σ_j ġ_ij, z_i, ρ(...)]: the bearing PID
law is then exactly representable, and a force held at the target (a follower's own weight) can be
learned as k_i z_i instead of one bias shared by every follower. Both
encoders are centred, so at zero bearing error and zero bearing rate every feature is exactly 0
and the action is the action layer's bias alone; with a linear action layer (``net_arch pi=[]``)
the bearing PD law u = k_p Σ e_ij + k_v Σ ġ_ij is exactly representable.

:class:`ActionMap` turns the network's action a ∈ [-A, A]^d (the action bound A, 1 unless the run set
it: ``scale · A`` is the largest force per axis) into a force: ``scale · a`` for a policy from scratch,
or, for a residual entry on a registered baseline,

    u_i = u_base,i + scale · σ_i · a_i,   σ_i = s_i / (s_i + ε),   s_i = Σ_j ‖e_ij‖     (residual)

so the correction is bounded by ``scale · A`` and vanishes at the target (σ_i = 0 where every bearing
error is 0): the base's equilibrium and its precision are kept. Training and evaluation both use
this one map, whose correction is the kernel ``agents.compiled.gated`` (the compiled loop's too).
"""

from __future__ import annotations

import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from bearing_env.core.sensing import ObservationLayout

from .compiled import gated
from .memory import GATE_EPS

RATE_SCALE = 1.0  # s: ġ is in 1/s; typical rates are 0.01-1
VELOCITY_SCALE = 1.0  # s/m: follower speeds are below a few m/s


def own_size(d: int, position: bool) -> int:
    return 2 * d if position else d


def degree_of(n_inputs: int, d: int, position: bool) -> int:
    """The number of neighbour slots in a flat input of ``n_inputs`` entries (ValueError if none fits)."""
    slot = 1 + 3 * d
    rest = n_inputs - own_size(d, position)
    if rest < 0 or rest % slot:
        raise ValueError(
            f"an input of {n_inputs} entries is not a {d}-D bearing observation "
            f"({slot} per neighbour slot, then {'p, v' if position else 'v'})"
        )
    return rest // slot


def _mlp(n_in: int, widths) -> nn.Sequential:
    layers = []
    for w in widths:
        layers += [nn.Linear(n_in, w), nn.Tanh()]
        n_in = w
    return nn.Sequential(*layers)


class BearingSetExtractor(BaseFeaturesExtractor):
    """The deep-sets encoder of the module docstring; the input is one follower's observation
    without its position (``features="no_position"``), with any number of neighbour slots, then
    z_i with ``integral``."""

    def __init__(
        self,
        observation_space,
        d: int,
        hidden: int = 64,
        width: int = 64,
        rate_scale: float = RATE_SCALE,
        velocity_scale: float = VELOCITY_SCALE,
        integral: bool = False,
    ):
        self.memory = d if integral else 0
        degree_of(observation_space.shape[0] - self.memory, d, position=False)
        super().__init__(observation_space, features_dim=2 * d + self.memory + width)
        self.d, self.rate_scale, self.velocity_scale = d, rate_scale, velocity_scale
        self.phi = _mlp(3 * d, [hidden, hidden])
        self.rho = _mlp(hidden + d, [width, width])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The features of the module docstring, by :func:`_centred`: φ on the real slots only (a padded
        slot is never read) with its centring term once per distinct g* of the batch, ρ's centring
        term's first layer on v alone; a third of the plain formula's work on the train suites (about
        half of their slots are padding, and few g* repeat)."""
        obs, z = _split(self, obs)
        d, n = self.d, len(obs)
        D = degree_of(obs.shape[-1], d, position=False)
        slots = obs[:, : D * (1 + 3 * d)].reshape(n, D, 1 + 3 * d)
        where = (slots[..., 0] != 0).nonzero(as_tuple=True)  # (row, slot) of every real slot
        real = slots[where]
        e = real[:, 1 : 1 + d] - real[:, 1 + 2 * d :]
        rate = real[:, 1 + d : 1 + 2 * d] * self.rate_scale
        er = torch.cat([e, rate], -1)
        terms = torch.cat([er, _centred(self.phi, er, *_distinct_rows(real[:, 1 + 2 * d :]))], -1)
        # the sums over a row's slots in slot order, not index_add_ (whose CPU kernel adds in parallel)
        placed = terms.new_zeros(n, D, terms.shape[1])
        placed[where] = terms
        sums = placed.sum(1)
        v = (obs[:, -d:] * self.velocity_scale).contiguous()  # a GEMM's rounding depends on its input's layout
        return torch.cat([sums[:, : 2 * d], z, _centred(self.rho, sums[:, 2 * d :], v)], -1)


def _split(ex: BearingSetExtractor, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(the observation, z_i): the input's last ``ex.memory`` entries are the integral (eq. integral)."""
    m = obs.shape[-1] - ex.memory
    return obs[:, :m], obs[:, m:]


def plain_features(ex: BearingSetExtractor, obs: torch.Tensor) -> torch.Tensor:
    """The module docstring's formula computed in full, the reference ``BearingSetExtractor.forward`` is
    tested and timed against (tests/test_rl_policies.py, speed/bench_train.py): φ and its centring
    term on every slot, padded ones included, masked sums, ρ on [pooled, v] and on [0, v]."""
    obs, z = _split(ex, obs)
    d = ex.d
    D = degree_of(obs.shape[-1], d, position=False)
    slots = obs[:, : D * (1 + 3 * d)].reshape(len(obs), D, 1 + 3 * d)
    real = slots[..., :1] != 0
    e = slots[..., 1 : 1 + d] - slots[..., 1 + 2 * d :]
    rate = slots[..., 1 + d : 1 + 2 * d] * ex.rate_scale
    g_star = slots[..., 1 + 2 * d :]
    msg = ex.phi(torch.cat([e, rate, g_star], -1)) - ex.phi(torch.cat([0 * e, 0 * rate, g_star], -1))
    pooled = torch.where(real, msg, 0.0).sum(1)
    v = obs[:, -d:] * ex.velocity_scale
    h = ex.rho(torch.cat([pooled, v], -1)) - ex.rho(torch.cat([0 * pooled, v], -1))
    return torch.cat([torch.where(real, e, 0.0).sum(1), torch.where(real, rate, 0.0).sum(1), z, h], -1)


def _centred(mlp: nn.Sequential, a: torch.Tensor, s: torch.Tensor, which: torch.Tensor | None = None):
    """mlp([a, s]) - mlp([0, s]) for rows (a_k, s[which_k]) (which=None: s row by row), the first
    layer's share of s computed once and shared by both terms: where a is 0 the two first-layer
    outputs are the same numbers, so the difference is exactly 0 (at zero bearing error and rate)."""
    first, k = mlp[0], a.shape[1]
    base = nn.functional.linear(s, first.weight[:, k:], first.bias)
    zero = mlp[1:](base)
    if which is not None:  # index_select: its gradient is index_add_, whose CPU kernel adds in index order
        base, zero = base.index_select(0, which), zero.index_select(0, which)  # (x[which]'s: atomic adds)
    return mlp[1:](base + nn.functional.linear(a, first.weight[:, :k])) - zero


def _distinct_rows(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(the distinct rows of x, each row's index among them): ``torch.unique(x, dim=0,
    return_inverse=True)`` by one stable sort per column (30× faster on the CPU)."""
    order = torch.arange(len(x), device=x.device)
    for c in reversed(range(x.shape[1])):
        order = order[torch.sort(x[order, c], stable=True).indices]
    ordered = x[order]
    new = torch.ones(len(x), dtype=torch.bool, device=x.device)
    new[1:] = (ordered[1:] != ordered[:-1]).any(1)
    which = torch.empty_like(order)
    which[order] = new.cumsum(0) - 1
    return ordered[new], which


def gate(obs: np.ndarray, layout: ObservationLayout, eps: float = GATE_EPS) -> np.ndarray:
    """σ_i = s_i / (s_i + ε), s_i = Σ_j ‖g_ij - g*_ij‖ over real slots (eq. residual): (..., size) -> (...),
    by the kernel the residual laws use (``agents.compiled.sigma``)."""
    rows = np.ascontiguousarray(obs, dtype=np.float64).reshape(-1, 1, layout.size)
    out = np.zeros((len(rows), 1, layout.d))
    gated(rows, out, np.ones_like(out), 1.0, float(eps), layout.max_degree)
    return out[:, 0, 0].reshape(np.shape(obs)[:-1])


class ActionMap:
    """Network action a ∈ [-A, A]^d -> force (module docstring): ``scale · a``, or a residual on
    ``base`` (a Policy) gated by :func:`gate`. ``reset``/``forces`` follow the Policy protocol."""

    def __init__(self, scale: float, base=None, eps: float = GATE_EPS, bound: float = 1.0):
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"action_scale must be positive and finite, got {scale}")
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"gate eps must be positive and finite, got {eps}")
        if not (np.isfinite(bound) and bound > 0):
            raise ValueError(f"action_bound must be positive and finite, got {bound}")
        self.scale, self.base, self.eps, self.bound = float(scale), base, float(eps), float(bound)
        self.layout: ObservationLayout | None = None

    def reset(self, spec, num_worlds: int) -> None:
        self.layout = spec.layout
        if self.base is not None:
            self.base.reset(spec, num_worlds)

    def forces(self, obs: np.ndarray, a: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        """obs (B, n_f, size), a (B, n_f, d) -> u (B, n_f, d), float64."""
        a = np.clip(np.asarray(a, dtype=np.float64), -self.bound, self.bound)
        if self.base is None:
            return self.scale * a
        u = np.array(self.base.act(obs, episode_start), dtype=np.float64)
        gated(np.ascontiguousarray(obs, dtype=np.float64), u, a, self.scale, self.eps, self.layout.max_degree)
        return u

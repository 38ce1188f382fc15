"""Scenarios: a frozen description of one formation-tracking world, and a generator.

A :class:`Scenario` fixes the target formation at t = 0 (``p_star``; the first ``n_l`` rows are
leaders), the sensing graph, the follower model, the leader motion, the timing, the limits and the
initial conditions, including how starts are drawn (:meth:`Scenario.draw_start`). It validates
itself at construction: the formation must be unique (B*_ff ≻ 0, Lemma 1), the graph connected,
targets distinct and every number finite. :func:`random_formation` generates bearing-rigid
formations. Named scenarios live in :mod:`bearing_env.registry`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .checks import MAX_AGENTS, SEED_MAX, integer
from .core import geometry
from .core.elementary import power
from .core.leaders import LeaderMotion, TanhSine
from .core.models import FollowerModel
from .core.sensing import mix64
from .core.simulator import INTEGRATORS
from .core.starts import MAX_ATTEMPTS, START, Start, draw_start

NO_SATURATION = float(np.finfo(np.float32).max)  # u_max that never clips a finite force (the paper's setting)


def _as_rows(x, name: str) -> tuple[tuple[float, ...], ...]:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (rows of coordinates), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    return tuple(tuple(float(c) for c in row) for row in a)


@dataclass(frozen=True)
class Scenario:
    """One world. Times in seconds, forces in the model's units. See the module docstring."""

    name: str
    p_star: tuple[tuple[float, ...], ...]  # (n, d) target formation at t = 0
    n_l: int  # leaders are agents 0..n_l-1
    edges: tuple[tuple[int, int], ...]  # undirected sensing graph
    model: FollowerModel = field(default_factory=FollowerModel)
    leader_motion: LeaderMotion = field(default_factory=TanhSine)
    control_dt: float = 0.01  # control period (zero-order hold)
    substeps: int = 10  # physics steps per control period
    integrator: str = "semi_implicit_euler"  # or "rk4"
    horizon: float = 100.0  # episode length (s)
    u_max: float = 100.0  # action bound per component (NO_SATURATION: none)
    collision_distance: float = 0.05  # episode ends if two agents come closer
    divergence_distance: float = 50.0  # episode ends if ‖p_i - p*_i‖ exceeds this
    max_speed: float = 100.0  # episode ends (diverged) if a follower moves faster (m/s)
    p_f0: tuple[tuple[float, ...], ...] | None = None  # fixed follower starts (n_f, d), or
    init_radius: float = 0.0  # random starts in balls around the targets
    v_f0: tuple[tuple[float, ...], ...] | None = None  # follower start velocities (default 0)
    theta_scale: tuple[float, ...] | None = None  # per-follower factor on Θ (followers that differ)
    payload: float = 0.0  # unmodelled mass added to M (stress tests)
    friction: float = 0.0  # unmodelled viscous friction (stress tests)
    bearing_noise: float = 0.0  # std of the line-of-sight angle error (rad)
    rate_noise: float = 0.0  # std of the bearing-rate error (1/s)
    design_delta_a: float | None = None  # δ_a the controller is told (default: the true one)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("p_star", _as_rows(self.p_star, "p_star"))
        n, d = self.n, self.d
        if n > MAX_AGENTS:
            raise ValueError(f"p_star has {n} agents; at most {MAX_AGENTS} (the limit this project sets)")
        set_("n_l", integer(self.n_l, "n_l"))
        edges = tuple((integer(i, "edge index"), integer(j, "edge index")) for i, j in self.edges)
        set_("edges", edges)
        for key in (
            "control_dt",
            "horizon",
            "u_max",
            "collision_distance",
            "divergence_distance",
            "max_speed",
            "init_radius",
            "payload",
            "friction",
            "bearing_noise",
            "rate_noise",
        ):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, (int, float, np.integer, np.floating)):
                raise ValueError(f"{key} must be a number, got {val!r}")
            val = float(val)
            if not np.isfinite(val):
                raise ValueError(f"{key} must be finite, got {val}")
            set_(key, val)
        for key in ("control_dt", "horizon", "u_max", "divergence_distance", "max_speed"):
            if getattr(self, key) <= 0:
                raise ValueError(f"{key} must be positive, got {getattr(self, key)}")
        if self.max_cycles < 1:
            raise ValueError(f"horizon ({self.horizon} s) must cover at least one control period ({self.control_dt} s)")
        for key in ("collision_distance", "init_radius", "payload", "friction", "bearing_noise", "rate_noise"):
            if not (np.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ValueError(f"{key} must be finite and non-negative, got {getattr(self, key)}")
        if self.design_delta_a is not None and not (np.isfinite(self.design_delta_a) and self.design_delta_a >= 0):
            raise ValueError(f"design_delta_a must be finite and >= 0, got {self.design_delta_a}")
        if not np.isfinite(self.delta_a):  # a user leader motion is asked now, not at the first control step
            raise ValueError(f"the leader acceleration bound delta_a is {self.delta_a}; it must be finite")
        if self.u_max > NO_SATURATION:
            raise ValueError(
                f"u_max must fit a float32 action space (at most NO_SATURATION = {NO_SATURATION:.3g}), got {self.u_max}"
            )
        set_("substeps", integer(self.substeps, "substeps"))
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {self.substeps}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; known: {sorted(INTEGRATORS)}")
        if d < 1:
            raise ValueError("p_star must have at least one column")
        if not (1 <= self.n_l < n):
            raise ValueError(f"need 1 <= n_l < n, got n_l={self.n_l}, n={n}")
        if d >= 2 and self.n_l < 2:
            raise ValueError(f"a formation in d={d} needs at least 2 leaders to fix scale, got n_l={self.n_l}")
        if self.theta_scale is not None:
            scale = tuple(float(x) for x in np.asarray(self.theta_scale, dtype=float).ravel())
            if len(scale) != self.n_f or not all(np.isfinite(x) and x > 0 for x in scale):
                raise ValueError(
                    f"theta_scale must be {self.n_f} positive finite factors (one per follower), got {self.theta_scale}"
                )
            set_("theta_scale", scale)
        for key in ("p_f0", "v_f0"):
            val = getattr(self, key)
            if val is not None:
                rows = _as_rows(val, key)
                if len(rows) != self.n_f or len(rows[0]) != d:
                    raise ValueError(f"{key} must have shape ({self.n_f}, {d}), got ({len(rows)}, {len(rows[0])})")
                set_(key, rows)
        for i, j in edges:
            if not (0 <= i < n and 0 <= j < n) or i == j:
                raise ValueError(f"edge ({i}, {j}) is not a pair of distinct agents in 0..{n - 1}")
        if len({frozenset(e) for e in edges}) != len(edges):
            raise ValueError("edges contain duplicates")
        if not geometry.is_connected(edges, n):
            raise ValueError("the sensing graph is disconnected")
        if not self.model.supports(d):
            raise ValueError(f"follower model {self.model.name!r} does not support d={d}")
        if self.leader_motion.d != d:
            raise ValueError(f"leader motion has d={self.leader_motion.d}, formation has d={d}")
        p = self.p_star_array
        sep = geometry.min_pairwise_distance(p)
        if sep <= self.collision_distance:
            raise ValueError(
                f"target positions coincide or are closer than collision_distance "
                f"({sep:.3g} <= {self.collision_distance})"
            )
        lam = geometry.lambda_min_Bff(p, edges, self.n_l)
        if lam <= 1e-9:
            raise ValueError(
                f"the formation is not bearing-rigid with these leaders: lambda_min(B*_ff) = {lam:.3g} <= 0 (Lemma 1)"
            )
        if self.p_f0 is not None:
            start = np.vstack([p[: self.n_l], np.asarray(self.p_f0)])
            if geometry.min_pairwise_distance(start) <= self.collision_distance:
                raise ValueError("p_f0 puts two agents closer than collision_distance")

    def __repr__(self) -> str:
        return (
            f"Scenario({self.name!r}: n_l={self.n_l}, n_f={self.n_f}, d={self.d}, {self.model.name}, "
            f"{type(self.leader_motion).__name__}, {1 / self.control_dt:g} Hz, {self.horizon:g} s)"
        )

    @property
    def n(self) -> int:
        return len(self.p_star)

    @property
    def d(self) -> int:
        return len(self.p_star[0])

    @property
    def n_f(self) -> int:
        return self.n - self.n_l

    @property
    def max_cycles(self) -> int:
        """Control steps in an episode (PettingZoo's name), horizon / control_dt."""
        return int(round(self.horizon / self.control_dt))

    @property
    def physics_dt(self) -> float:
        """The physics step h = control_dt / substeps."""
        return self.control_dt / self.substeps

    @property
    def delta_a(self) -> float:
        """δ_a the controller is told (Assumption 2): design_delta_a, else the true bound."""
        return float(self.leader_motion.delta_a if self.design_delta_a is None else self.design_delta_a)

    @cached_property
    def p_star_array(self) -> np.ndarray:
        return np.asarray(self.p_star, dtype=np.float64)

    @cached_property
    def neighbours(self) -> list[list[int]]:
        """N_i for every agent, in edge order."""
        out: list[list[int]] = [[] for _ in range(self.n)]
        for i, j in self.edges:
            out[i].append(j)
            out[j].append(i)
        return out

    @property
    def max_degree(self) -> int:
        return max(len(self.neighbours[i]) for i in range(self.n_l, self.n))

    @property
    def follower_theta(self) -> np.ndarray:
        """The true Θ of every follower (n_f, n_params): the model's, times theta_scale."""
        theta = np.tile(np.asarray(self.model.theta, dtype=np.float64), (self.n_f, 1))
        return theta if self.theta_scale is None else theta * np.asarray(self.theta_scale)[:, None]

    @cached_property
    def start(self) -> Start:
        """How episodes start, for the reset kernel (core.starts): the followers' targets, a fixed
        start's offset from them, start velocities, leaders at t = 0, radius and closest approach."""
        targets = np.ascontiguousarray(self.p_star_array[self.n_l :])
        fixed = self.p_f0 is not None
        offset = np.asarray(self.p_f0, dtype=np.float64) - targets if fixed else np.zeros_like(targets)
        return Start(
            targets,
            np.ascontiguousarray(offset),
            np.ascontiguousarray(self.start_velocity()),
            np.ascontiguousarray(self.p_star_array[: self.n_l]),
            0.0 if fixed else float(self.init_radius),
            2.0 * float(self.collision_distance),
        )

    def draw_start(self, seed: int, episode: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Follower start (p_f, v_f), each (n_f, d), of episode ``episode`` of a world seeded ``seed``
        (the env's reset draws the same, core.starts): ``p_f0`` if fixed, the targets if
        ``init_radius`` is 0, else uniform in balls of that radius around the targets, redrawn
        until no two agents are within 2 collision_distance; ``v_f0`` or zero."""
        p = np.zeros((self.n, self.d))
        seed, episode = integer(seed, "seed", minimum=0, maximum=SEED_MAX), integer(episode, "episode", minimum=0)
        key = np.uint64(mix64(np.uint64(seed), episode, START))
        if not draw_start(key, self.start, 1.0, p, self.n_l):
            raise RuntimeError(f"{self.name}: could not draw non-colliding follower starts in {MAX_ATTEMPTS} attempts")
        return p[self.n_l :], self.start_velocity()

    def start_velocity(self) -> np.ndarray:
        """Follower start velocities (n_f, d): ``v_f0`` or zero."""
        return np.zeros((self.n_f, self.d)) if self.v_f0 is None else np.asarray(self.v_f0, dtype=np.float64)

    def check_start(self, p_f: np.ndarray) -> None:
        """ValueError if follower positions p_f (n_f, d) put two agents within collision_distance."""
        start = np.vstack([self.p_star_array[: self.n_l], p_f])
        if geometry.min_pairwise_distance(start) <= self.collision_distance:
            raise ValueError(
                "follower_positions: two agents coincide or are closer than "
                f"collision_distance={self.collision_distance}"
            )

    def replace(self, **overrides) -> "Scenario":
        """A copy with fields replaced; unknown names raise ValueError."""
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = set(overrides) - valid
        if unknown:
            raise ValueError(f"unknown scenario field(s) {sorted(unknown)}; valid: {sorted(valid)}")
        return dataclasses.replace(self, **overrides)


# ----------------------------------------------------------------------------- generator


@dataclass(frozen=True)
class WellPosed:
    """What a generated formation must meet beyond rigidity, so that a bearing-only law can hold
    it: floors on λ_min(B*_ff) and on every follower's λ_min(Σ_j P_g*ij), and in 3-D a ceiling on
    the gravity compliance (geometry.conditioning). Thresholds from the study in
    docs/conditioning/conditioning.md (``make conditioning``)."""

    min_lambda: float = 0.05
    min_local: float = 0.1
    max_gravity_compliance: float = 3.0

    def violations(self, c: dict, d: int) -> list[str]:
        out = []
        if c["lambda_min"] < self.min_lambda:
            out.append(f"lambda_min(B*_ff) >= {self.min_lambda}")
        if c["local"] < self.min_local:
            out.append(f"every follower's lambda_min(sum_j P_g*ij) >= {self.min_local}")
        if d == 3 and c["gravity_compliance"] > self.max_gravity_compliance:
            out.append(f"gravity compliance <= {self.max_gravity_compliance}")
        return out


WELL_POSED = WellPosed()
RIGID_FLOOR = 1e-3  # λ_min(B*_ff) every generated formation exceeds, well-posed or not
SPARSE_TRIES = 5  # valid draws tried for a sparse graph before taking the sparsest


def random_formation(
    n_l: int = 3,
    n_f: int = 5,
    d: int = 2,
    seed: int = 0,
    *,
    spread: float = 4.0,
    min_separation: float = 1.0,
    degree: int = 3,
    well_posed: WellPosed | None = WELL_POSED,
    attempts: int = 100,
    name: str | None = None,
    **fields,
) -> Scenario:
    """A random formation: targets in a box, well separated; each follower sees its ``degree``
    nearest agents, then the shortest further edges are added until B*_ff ≻ 0 and the formation
    is ``well_posed`` (pass None for rigidity only). Draws are repeated until one needs at most
    (degree + 1) · n_f edges; after SPARSE_TRIES valid draws (or ``attempts`` draws in all) the
    sparsest valid one is taken (large formations are dense)."""
    n_l, n_f, d = integer(n_l, "n_l"), integer(n_f, "n_f"), integer(d, "d")
    degree, attempts = integer(degree, "degree", minimum=1), integer(attempts, "attempts", minimum=1)
    seed = integer(seed, "seed", minimum=0)
    if n_l < 2 or n_f < 1 or d not in (2, 3):
        raise ValueError(f"random_formation needs n_l >= 2, n_f >= 1, d in (2, 3); got n_l={n_l}, n_f={n_f}, d={d}")
    if not (np.isfinite(spread) and spread > 0 and np.isfinite(min_separation) and min_separation > 0):
        raise ValueError(f"spread and min_separation must be positive and finite, got {spread}, {min_separation}")
    rng = np.random.default_rng(seed)
    failures: dict[str, int] = {}
    best = None  # the sparsest valid draw, if none is sparse enough
    for attempt in range(attempts):
        if best is not None and attempt >= SPARSE_TRIES:
            break
        p, edges, bad = _draw_formation(rng, n_l, n_f, d, spread, min_separation, degree, well_posed)
        if edges is None:
            for b in bad:
                failures[b] = failures.get(b, 0) + 1
            continue
        if best is None or len(edges) < len(best[1]):
            best = (p, edges)
        if len(edges) <= (degree + 1) * n_f:  # about one edge per follower beyond its nearest: take it
            break
    if best is None:
        worst = max(failures, key=lambda k: failures[k])
        raise RuntimeError(
            f"could not draw a formation with n_l={n_l}, n_f={n_f}, d={d} in {attempts} attempts, "
            f"even with every edge: most often failed {worst} ({failures[worst]} draws)"
        )
    p, edges = best
    model = FollowerModel("point_mass_gravity") if d == 3 else FollowerModel()
    defaults: dict[str, Any] = dict(model=model, leader_motion=TanhSine(d=d), init_radius=1.0)
    defaults.update(fields)
    return Scenario(name=name or f"random_{d}d_l{n_l}_f{n_f}_s{seed}", p_star=p, n_l=n_l, edges=edges, **defaults)


def _draw_formation(rng, n_l, n_f, d, spread, min_separation, degree, well_posed):
    """Targets in a box, each follower linked to its nearest agents, then the shortest k further
    edges with k the smallest (bisection; rigidity and the floors only grow with edges) that make
    the formation rigid and well-posed. Returns (p, edges, []) or (p, None, violations)."""
    n = n_l + n_f
    half = spread * max(1.0, power(n / 6, 1 / d))  # core.elementary: no libm pow
    p = np.empty((0, d))
    tries = 0
    while len(p) < n:
        tries += 1
        if tries > 1000 * n:
            raise ValueError(
                f"cannot place {n} targets at least min_separation={min_separation} apart in a box of "
                f"half-width {half:.3g} (spread={spread}); lower min_separation or raise spread"
            )
        cand = rng.uniform(-half, half, size=d)
        if len(p) == 0 or np.min(np.linalg.norm(p - cand, axis=1)) >= min_separation:
            p = np.vstack([p, cand])
    dist = np.linalg.norm(p[:, None] - p[None], axis=-1)
    base: set[tuple[int, int]] = set()
    for i in range(n_l, n):
        for j in np.argsort(dist[i])[1 : degree + 1]:
            base.add((min(i, int(j)), max(i, int(j))))
    extra = [
        (i, j)
        for _, i, j in sorted((dist[i, j], i, j) for i in range(n) for j in range(max(i + 1, n_l), n))
        if (i, j) not in base
    ]

    def violations(k: int) -> tuple[tuple[int, int], ...] | list[str]:
        es = tuple(sorted(base | set(extra[:k])))
        if not geometry.is_connected(es, n) or geometry.lambda_min_Bff(p, es, n_l) <= RIGID_FLOOR:
            return ["bearing rigidity"]
        return [] if well_posed is None else well_posed.violations(geometry.conditioning(p, es, n_l), d)

    bad = violations(len(extra))
    if bad:
        return p, None, bad
    lo, hi = -1, len(extra)  # violations(lo) non-empty (or lo = -1), violations(hi) empty
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if violations(mid):
            lo = mid
        else:
            hi = mid
    return p, tuple(sorted(base | set(extra[:hi]))), []

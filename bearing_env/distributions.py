"""Formation distributions: a track that claims "other formations" draws them, one per episode.

A :class:`FormationDistribution` is data: the ranges every formation of it is drawn from (followers
and leaders, geometry and the well-posedness thresholds, per-follower parameter factors, the leader
motion family and its ranges, the start radius) and the scenario fields it shares. ``draw(seed)``
returns one :class:`~bearing_env.scenarios.Scenario` (``NAME@SEED``), the same one for the same seed
on every machine (its random numbers come from ``numpy.random.default_rng`` seeded by the name and the
seed, and the geometry from :func:`~bearing_env.scenarios.random_formation`).

Registered with ``bearing_env.register_distribution(name, dist, tags=..., seeds=...)``, a
distribution is a scenario of the registry whose seeds are formations: each seed is one formation
and one episode. ``make_scenario("gen2d@1000003")`` builds that member; ``bearing scenarios``
lists the distribution and its ranges.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .checks import integer
from .core.elementary import exp, log
from .core.geometry import unit_rows
from .core.leaders import ConstantVelocity, LeaderMotion, PiecewiseAcceleration, TanhSine
from .core.models import FollowerModel, model_info
from .scenarios import WELL_POSED, Scenario, WellPosed, random_formation

MOTIONS = ("tanh_sine", "constant", "piecewise")
Interval = tuple[float, float]


def _interval(x, name: str, *, positive: bool = True) -> Interval:
    lo, hi = (float(v) for v in x)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi and (lo > 0 or not positive and lo >= 0)):
        raise ValueError(
            f"{name} must be an interval (lo, hi) with {'0 <' if positive else '0 <='} lo <= hi, got {x!r}"
        )
    return lo, hi


def _counts(x, name: str, minimum: int) -> tuple[int, int]:
    lo, hi = (integer(v, name, minimum=minimum) for v in x)
    if lo > hi:
        raise ValueError(f"{name} must be (lo, hi) with lo <= hi, got {x!r}")
    return lo, hi


@dataclass(frozen=True)
class FormationDistribution:
    """Where the formations of a track come from (see the module docstring). Counts are inclusive
    integer ranges, drawn uniformly; ``theta_factor`` is a union of intervals, one drawn per follower
    (interval uniformly, then log-uniform inside it); leader motions are drawn from ``motions``
    (``tanh_sine``: the paper's Case 1 profile with speed, κ, period and τ drawn; ``constant``: a
    constant velocity in a random direction; ``piecewise``: a constant-acceleration segment every
    ``horizon / 4`` s, each of norm in ``acceleration``, from a random cruise velocity)."""

    name: str
    d: int = 2
    n_f: tuple[int, int] = (3, 8)
    n_l: tuple[int, int] = (2, 3)
    model: str = ""  # default: two_link in 2-D, point_mass_gravity in 3-D
    theta_factor: tuple[Interval, ...] = ((1.0, 1.0),)
    motions: tuple[str, ...] = ("tanh_sine", "constant")
    speed: Interval = (0.1, 0.3)  # m/s: the leaders' cruise speed
    acceleration: Interval = (0.02, 0.06)  # m/s²: norm of a piecewise segment's acceleration
    init_radius: Interval = (0.5, 1.0)  # m: followers start uniformly in balls of this radius
    spread: float = 4.0
    min_separation: float = 1.0
    degree: int = 3
    well_posed: WellPosed = WELL_POSED
    horizon: float = 30.0
    fields: tuple[tuple[str, Any], ...] = field(default=())  # further Scenario fields every member shares

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        if not isinstance(self.name, str) or not self.name or "@" in self.name or any(c.isspace() for c in self.name):
            raise ValueError(f"distribution name must be a non-empty string without spaces or '@', got {self.name!r}")
        set_("d", integer(self.d, "d"))
        if self.d not in (2, 3):
            raise ValueError(f"a formation distribution has d in (2, 3), got {self.d}")
        set_("n_f", _counts(self.n_f, "n_f", 1))
        set_("n_l", _counts(self.n_l, "n_l", 2))
        set_("model", self.model or ("two_link" if self.d == 2 else "point_mass_gravity"))
        if self.d not in model_info(self.model).dims:
            raise ValueError(f"follower model {self.model!r} does not support d={self.d}")
        factors = tuple(_interval(iv, "theta_factor interval") for iv in self.theta_factor)
        if not factors:
            raise ValueError("theta_factor needs at least one interval")
        set_("theta_factor", factors)
        motions = tuple(self.motions)
        if not motions or any(m not in MOTIONS for m in motions):
            raise ValueError(f"motions must be a non-empty subset of {MOTIONS}, got {self.motions!r}")
        set_("motions", motions)
        set_("speed", _interval(self.speed, "speed", positive=False))
        set_("acceleration", _interval(self.acceleration, "acceleration", positive=False))
        set_("init_radius", _interval(self.init_radius, "init_radius", positive=False))
        set_("fields", tuple((str(k), v) for k, v in dict(self.fields).items()))
        reserved = {
            "name",
            "p_star",
            "n_l",
            "edges",
            "model",
            "leader_motion",
            "init_radius",
            "theta_scale",
            "horizon",
            "p_f0",
        }
        if reserved & {k for k, _ in self.fields}:
            raise ValueError(
                f"fields may not set {sorted(reserved & {k for k, _ in self.fields})}: the distribution draws them"
            )
        self.draw(0)  # a declaration that cannot produce a formation is refused now, not at the first episode

    def rng(self, seed: int) -> np.random.Generator:
        """The generator of member ``seed``: seeded by the distribution's name and the seed."""
        return np.random.default_rng([zlib.crc32(self.name.encode()), integer(seed, "seed", minimum=0)])

    def draw(self, seed: int, name: str | None = None) -> Scenario:
        """Member ``seed``: one formation, a Scenario named ``name`` (default ``NAME@SEED``)."""
        rng = self.rng(seed)
        n_f = int(rng.integers(self.n_f[0], self.n_f[1] + 1))
        n_l = int(rng.integers(self.n_l[0], self.n_l[1] + 1))
        factors = []
        for _ in range(n_f):
            lo, hi = self.theta_factor[int(rng.integers(len(self.theta_factor)))]
            factors.append(exp(float(rng.uniform(log(lo), log(hi)))))  # core.elementary: no libm
        motion = self._motion(rng)
        radius = float(rng.uniform(*self.init_radius))
        geometry_seed = int(rng.integers(2**31))
        model = FollowerModel(self.model)
        return random_formation(
            n_l,
            n_f,
            self.d,
            seed=geometry_seed,
            spread=self.spread,
            min_separation=self.min_separation,
            degree=self.degree,
            well_posed=self.well_posed,
            name=name or f"{self.name}@{seed}",
            model=model,
            leader_motion=motion,
            init_radius=radius,
            theta_scale=None if all(f == 1.0 for f in factors) else tuple(factors),
            horizon=self.horizon,
            **dict(self.fields),
        )

    def _motion(self, rng: np.random.Generator) -> LeaderMotion:
        family = self.motions[int(rng.integers(len(self.motions)))]
        speed = float(rng.uniform(*self.speed))
        direction = unit_rows(rng.standard_normal((1, self.d)))[0]
        if family == "tanh_sine":
            return TanhSine(
                v0=speed,
                kappa=float(rng.uniform(0.3, 1.2)),
                omega=2 * np.pi / float(rng.uniform(30, 100)),
                tau=float(rng.uniform(5.0, 25.0)),
                d=self.d,
            )
        if family == "constant":
            return ConstantVelocity(tuple(float(x) for x in speed * direction))
        times = tuple(float(k * self.horizon / 4) for k in range(4))
        acc = []
        for _ in times:
            unit = unit_rows(rng.standard_normal((1, self.d)))[0]
            acc.append(tuple(float(x) for x in unit * rng.uniform(*self.acceleration)))
        return PiecewiseAcceleration(
            times=times, accelerations=tuple(acc), v0=tuple(float(x) for x in speed * direction)
        )

    def describe(self) -> dict:
        """The declaration as plain data (``bearing scenarios``, the leaderboard's scenario cards)."""
        out = asdict(self)
        out["well_posed"] = asdict(self.well_posed)
        out["fields"] = dict(self.fields)
        return out


__all__ = ["MOTIONS", "FormationDistribution"]

"""Follower models M(p) p̈ + C(p, ṗ) ṗ + G = u (eq:dym) with a regressor Y Θ = M ẋ + C x + G
(Property 2).

Each model is written once, as compiled kernels dispatched on an integer ``kind``; the simulator
calls them in its loop, and :class:`FollowerModel` exposes the same kernels to Python.

- ``two_link`` (d = 2), the paper's model (Section IV, from Zhang–Deng–Hong 2017),
  Θ = [ϑ1, ϑ2, ϑ3] = [1.301, 0.056, 0.296], G = 0.
- ``double_integrator`` (any d): M = m I, C = 0, G = 0, Θ = [m].
- ``point_mass_gravity`` (d = 3): M = m I, C = 0, G = (0, 0, m g0), Θ = [m, m g0].

Everything else about a model (its parameter count, dimensions, default Θ, the prior box used by
parameter projection) is one row of :data:`MODELS`; a new model is a row there plus its branches
in the five kernels below (:func:`mass_matrix`, :func:`coriolis`, :func:`gravity`,
:func:`regressor_rows`, :func:`acceleration`), each of which names every kind it handles (a zero C
or G is a branch too) and raises on any other, naming itself, instead of treating it as another model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .elementary import cos, sin, sincos
from .vec3 import vec

TWO_LINK, DOUBLE_INTEGRATOR, POINT_MASS_GRAVITY = 0, 1, 2
PAPER_THETA = (1.301, 0.056, 0.296)


MAX_PARAMS = MAX_DIM = 3  # a follower's Θ and vectors live on 3-tuples in the kernels (core.vec3)


@dataclass(frozen=True)
class ModelInfo:
    """What the code needs to know about a model structure (never the true Θ of a scenario)."""

    kind: int  # dispatch code of the kernels
    params: tuple[str, ...]  # names of the entries of Θ
    dims: tuple[int, ...]  # dimensions d it is defined for
    nominal: tuple[float, ...]  # nominal Θ: a scenario's default, a controller's prior
    theta_bounds: tuple[tuple[float, float], ...]  # prior box [lo, hi] per parameter (projection)

    def __post_init__(self):
        """Refuse what the kernels cannot carry: they hold Θ, p, v and u on 3-tuples (core.vec3)."""
        where = f"model kind {self.kind} ({', '.join(self.params) or 'no parameters'})"
        if not 1 <= len(self.params) <= MAX_PARAMS:
            raise ValueError(f"{where}: {len(self.params)} parameters; the kernels carry 1 to {MAX_PARAMS}")
        if not self.dims or not all(isinstance(d, int) and 1 <= d <= MAX_DIM for d in self.dims):
            raise ValueError(f"{where}: dims {self.dims}; the kernels carry d in 1..{MAX_DIM}")
        if len(self.nominal) != len(self.params) or len(self.theta_bounds) != len(self.params):
            raise ValueError(
                f"{where}: nominal {self.nominal} and theta_bounds {self.theta_bounds} need one entry per parameter"
            )
        if not all(lo <= th <= hi for th, (lo, hi) in zip(self.nominal, self.theta_bounds)):
            raise ValueError(f"{where}: nominal {self.nominal} lies outside theta_bounds {self.theta_bounds}")

    @property
    def n_params(self) -> int:
        return len(self.params)


MODELS: dict[str, ModelInfo] = {
    "two_link": ModelInfo(
        TWO_LINK, ("theta1", "theta2", "theta3"), (2,), PAPER_THETA, ((0.0, 5.0), (0.0, 1.0), (0.0, 2.0))
    ),
    "double_integrator": ModelInfo(DOUBLE_INTEGRATOR, ("m",), (1, 2, 3), (1.0,), ((0.0, 10.0),)),
    "point_mass_gravity": ModelInfo(POINT_MASS_GRAVITY, ("m", "m_g0"), (3,), (1.0, 9.81), ((0.0, 10.0), (0.0, 100.0))),
}


def model_info(name: str) -> ModelInfo:
    """The MODELS row of ``name``, or ValueError listing the known models."""
    if name not in MODELS:
        raise ValueError(f"unknown follower model {name!r}; known: {sorted(MODELS)}")
    return MODELS[name]


@njit(cache=True, error_model="numpy")
def mass_matrix(kind, theta, p, M):
    """M(p) into M (d, d)."""
    d = p.shape[0]
    M[:] = 0.0
    if kind == TWO_LINK:
        c = cos(p[1])
        M[0, 0] = theta[0] + 2.0 * theta[1] * c
        M[0, 1] = theta[2] + theta[1] * c
        M[1, 0] = M[0, 1]
        M[1, 1] = theta[2]
    elif kind == DOUBLE_INTEGRATOR or kind == POINT_MASS_GRAVITY:
        for a in range(d):
            M[a, a] = theta[0]
    else:
        raise ValueError("mass_matrix: a follower model kind without its branch (bearing_env.core.models)")


@njit(cache=True, error_model="numpy")
def coriolis(kind, theta, p, v, C):
    """C(p, ṗ) into C (d, d)."""
    C[:] = 0.0
    if kind == TWO_LINK:
        s = sin(p[1])
        C[0, 0] = -theta[1] * s * v[1]
        C[0, 1] = -theta[1] * s * (v[0] + v[1])
        C[1, 0] = theta[1] * s * v[0]
    elif kind != DOUBLE_INTEGRATOR and kind != POINT_MASS_GRAVITY:  # point masses: C = 0
        raise ValueError("coriolis: a follower model kind without its branch (bearing_env.core.models)")


@njit(cache=True, error_model="numpy")
def gravity(kind, theta, p, G):
    """G(p) into G (d,)."""
    G[:] = 0.0
    if kind == POINT_MASS_GRAVITY:
        G[2] = theta[1]
    elif kind != TWO_LINK and kind != DOUBLE_INTEGRATOR:  # no gravity term: G = 0
        raise ValueError("gravity: a follower model kind without its branch (bearing_env.core.models)")


@njit(cache=True, inline="always", error_model="numpy")
def regressor_rows(kind, p, v, x, x_dot):
    """Y(p, ṗ, x, ẋ) with Y Θ = M ẋ + C x + G (eq:linear_para) for 3-tuples p, v, x, ẋ (zero past
    d, :mod:`bearing_env.core.vec3`): three rows of three, zero past d and n_params."""
    if kind == TWO_LINK:
        s, c = sincos(p[1])
        return (
            (x_dot[0], 2.0 * c * x_dot[0] + c * x_dot[1] - s * v[1] * x[0] - s * (v[0] + v[1]) * x[1], x_dot[1]),
            (0.0, c * x_dot[0] + s * v[0] * x[0], x_dot[0] + x_dot[1]),
            (0.0, 0.0, 0.0),
        )
    if kind == DOUBLE_INTEGRATOR or kind == POINT_MASS_GRAVITY:
        gravity_column = 1.0 if kind == POINT_MASS_GRAVITY else 0.0
        return (x_dot[0], 0.0, 0.0), (x_dot[1], 0.0, 0.0), (x_dot[2], gravity_column, 0.0)
    raise ValueError("regressor_rows: a follower model kind without its branch (bearing_env.core.models)")


@njit(cache=True, inline="always", error_model="numpy")
def regressor(kind, p, v, x, x_dot, Y):
    """:func:`regressor_rows` of arrays p, v, x, ẋ (d,) into Y (d, n_params)."""
    d, n_params = Y.shape
    rows = regressor_rows(kind, vec(p, d), vec(v, d), vec(x, d), vec(x_dot, d))
    for a in range(d):
        for c in range(n_params):
            Y[a, c] = rows[a][c]


@njit(cache=True, inline="always", error_model="numpy")
def acceleration(kind, theta, payload, friction, p, v, u):
    """p̈ = (M + payload I)⁻¹ (u - C ṗ - G - friction ṗ) of one follower with parameters Θ = theta
    (eq:dym, plus unmodelled terms). theta, p, v, u and the result are 3-tuples, zero past their
    length, so that the simulator's inner loop keeps a follower on registers instead of going
    through rows of p and a 2×2 solve in scratch memory (docs/performance.md).
    Written out per model (M, C, G as :func:`mass_matrix`, :func:`coriolis`, :func:`gravity`;
    tests/test_models.py checks they agree)."""
    if kind == TWO_LINK:
        s, c = sincos(p[1])
        m00 = theta[0] + 2.0 * theta[1] * c + payload
        m01 = theta[2] + theta[1] * c
        m11 = theta[2] + payload
        ts = theta[1] * s
        r0 = u[0] - friction * v[0] + ts * (v[1] * v[0] + (v[0] + v[1]) * v[1])  # u - C ṗ - friction ṗ
        r1 = u[1] - friction * v[1] - ts * v[0] * v[0]
        det = m00 * m11 - m01 * m01
        return (m11 * r0 - m01 * r1) / det, (m00 * r1 - m01 * r0) / det, 0.0
    if kind == DOUBLE_INTEGRATOR or kind == POINT_MASS_GRAVITY:
        m = theta[0] + payload
        a2 = (u[2] - friction * v[2]) / m
        if kind == POINT_MASS_GRAVITY:
            a2 -= theta[1] / m
        return (u[0] - friction * v[0]) / m, (u[1] - friction * v[1]) / m, a2
    raise ValueError("acceleration: a follower model kind without its branch (bearing_env.core.models)")


@njit(cache=True, error_model="numpy")
def regressor_batch(kind, n_params, p, v, x, x_dot):
    """Y for rows of p, v, x, ẋ (N, d) → (N, d, n_params)."""
    N, d = p.shape
    Y = np.empty((N, d, n_params))
    for r in range(N):
        regressor(kind, p[r], v[r], x[r], x_dot[r], Y[r])
    return Y


@dataclass(frozen=True)
class FollowerModel:
    """An Euler–Lagrange follower model: a named structure plus its true parameters Θ
    (default: the MODELS row's)."""

    name: str = "two_link"
    theta: tuple[float, ...] | None = None

    def __post_init__(self):
        info = model_info(self.name)
        theta = tuple(float(x) for x in (info.nominal if self.theta is None else self.theta))
        object.__setattr__(self, "theta", theta)
        if len(theta) != self.n_params:
            raise ValueError(f"model {self.name!r} takes {self.n_params} parameters, got {len(theta)}")
        if not np.all(np.isfinite(theta)):
            raise ValueError(f"model {self.name!r}: parameters must be finite, got {theta}")
        if self.name == "two_link":
            t1, t2, t3 = theta
            if not (t3 > 0 and t1 * t3 - t3**2 - t2**2 > 0):
                raise ValueError(f"two_link parameters {theta} do not give a positive definite M")
        elif theta[0] <= 0:
            raise ValueError(f"model {self.name!r}: mass must be positive, got {theta[0]}")

    @property
    def info(self) -> ModelInfo:
        return MODELS[self.name]

    @property
    def kind(self) -> int:
        return self.info.kind

    @property
    def n_params(self) -> int:
        return self.info.n_params

    def supports(self, d: int) -> bool:
        return d in self.info.dims

    def _theta(self) -> np.ndarray:
        return np.asarray(self.theta, dtype=np.float64)

    def M(self, p: np.ndarray, theta=None) -> np.ndarray:
        """M(p) with this model's Θ, or with ``theta`` (e.g. one follower's scaled Θ)."""
        out = np.empty((len(p), len(p)))
        th = self._theta() if theta is None else np.asarray(theta, dtype=np.float64)
        mass_matrix(self.kind, th, np.asarray(p, float), out)
        return out

    def C(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        out = np.empty((len(p), len(p)))
        coriolis(self.kind, self._theta(), np.asarray(p, float), np.asarray(v, float), out)
        return out

    def G(self, p: np.ndarray) -> np.ndarray:
        out = np.empty(len(p))
        gravity(self.kind, self._theta(), np.asarray(p, float), out)
        return out

    def Y(self, p, v, x, x_dot) -> np.ndarray:
        """Regressor for one follower (d, n_params); Θ is not needed."""
        args = [np.atleast_2d(np.asarray(a, float)) for a in (p, v, x, x_dot)]
        return regressor_batch(self.kind, self.n_params, *args)[0]

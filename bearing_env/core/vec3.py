"""3-vectors on registers: tuples of three floats, zero past the dimension d ≤ 3.

The compiled inner loops (the simulator's follower update, the paper's law) keep a follower's
p, v, u, Θ and η̇ in such tuples instead of rows of arrays or scratch arrays, which go through
memory at every operation (the paper's law took 290 ns per step of the faithful run on scratch
arrays, 176 ns on tuples; docs/performance.md). Components past d are zero and stay zero through
every operation here, so sums over three components equal sums over d, bit for bit.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def load(x, b, i, at, d):
    """x[b, i, at:at + d] of a 3-D array (a state, an action or an observation)."""
    return x[b, i, at], x[b, i, at + 1] if d > 1 else 0.0, x[b, i, at + 2] if d > 2 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def row(x, i, d):
    """x[i, :d] of a 2-D array (a follower's Θ, a row of a table)."""
    return x[i, 0], x[i, 1] if d > 1 else 0.0, x[i, 2] if d > 2 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def vec(x, d):
    """x[:d] of a 1-D array."""
    return x[0], x[1] if d > 1 else 0.0, x[2] if d > 2 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def axpy(x, a, y):
    """x + a y."""
    return x[0] + a * y[0], x[1] + a * y[1], x[2] + a * y[2]


@njit(cache=True, inline="always", error_model="numpy")
def add(x, y):
    """x + y."""
    return x[0] + y[0], x[1] + y[1], x[2] + y[2]


@njit(cache=True, inline="always", error_model="numpy")
def sub(x, y):
    """x - y."""
    return x[0] - y[0], x[1] - y[1], x[2] - y[2]


@njit(cache=True, inline="always", error_model="numpy")
def scale(x, a):
    """a x."""
    return x[0] * a, x[1] * a, x[2] * a


@njit(cache=True, inline="always", error_model="numpy")
def dot(x, y):
    """x · y, summed from 0.0 in component order (as a loop over d would)."""
    return 0.0 + x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


@njit(cache=True, inline="always", error_model="numpy")
def nan_to_zero(x):
    """x with NaN components replaced by 0."""
    return (x[0] if x[0] == x[0] else 0.0, x[1] if x[1] == x[1] else 0.0, x[2] if x[2] == x[2] else 0.0)

"""The elementary functions every trajectory goes through, in IEEE additions, multiplications and
divisions only (and sqrt, floor, frexp, ldexp: exact operations).

The C library picks a version of sin, cos, exp, log, pow at load time by the CPU (glibc: FMA
variants on CPUs that have FMA), and numpy's loops by the SIMD extensions (AVX-512 ones round
differently); each differs from the others by an ulp on a small share of arguments, which a
chaotic closed loop turns into different episodes. These functions make no library call, so an
episode is the same bits on any x86-64 CPU, C library and numba target (numba never contracts
a·b + c into an FMA without fastmath). The algorithms are fdlibm's (Sun Microsystems, 1993; the
FreeBSD msun versions): Cody–Waite argument reduction and the same minimax polynomials, within
1 ulp of the correctly rounded result (tests/test_elementary.py compares them with the C
library's). tanh is expm1-based, within 3 ulp.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # ln 2, hi with 32 bits
_INV_LN2 = 1.44269504088896338700e00
_POW2 = np.array([2.0**k for k in range(64)])  # tanh's 2^k, k ≤ 57
_ROUND = 6755399441055744.0  # 1.5 · 2^52: x + _ROUND - _ROUND rounds x to an integer (|x| < 2^51)


@njit(cache=True, error_model="numpy")
def exp(x):
    """e^x (fdlibm's e_exp.c): x = k ln2 + r, |r| ≤ ln2/2, a degree-5 minimax rational for e^r, × 2^k."""
    if x != x:
        return x
    if x > 7.09782712893383973096e02:
        return math.inf
    if x < -7.45133219101941108420e02:
        return 0.0
    k = (x * _INV_LN2 + _ROUND) - _ROUND
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (
        1.66666666666666019037e-01
        + t
        * (
            -2.77777777770155933842e-03
            + t * (6.61375632143793436117e-05 + t * (-1.65339022054652515390e-06 + t * 4.13813679705723846039e-08))
        )
    )
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return math.ldexp(y, int(k))


@njit(cache=True, error_model="numpy")
def log(x):
    """ln x (fdlibm's e_log.c): x = 2^k (1 + f), √2/2 ≤ 1 + f < √2, s = f / (2 + f) and a minimax
    polynomial in s²."""
    if x != x or x == math.inf:
        return x
    if x <= 0.0:
        return -math.inf if x == 0.0 else math.nan
    m, k = math.frexp(x)  # x = m 2^k, m in [0.5, 1): exact
    if m < 0.70710678118654752440:
        m *= 2.0
        k -= 1
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (3.999999999940941908e-01 + w * (2.222219843214978396e-01 + w * 1.531383769920937332e-01))
    t2 = z * (
        6.666666666666735130e-01
        + w * (2.857142874366239149e-01 + w * (1.818357216161805012e-01 + w * 1.479819860511658591e-01))
    )
    r = t2 + t1
    hfsq = 0.5 * f * f
    dk = float(k)
    return dk * _LN2_HI - ((hfsq - (s * (hfsq + r) + dk * _LN2_LO)) - f)


@njit(cache=True, error_model="numpy")
def _kernel_sin(x, y):
    """sin(x + y) for |x + y| ≤ π/4, y the tail of x (fdlibm's k_sin.c)."""
    z = x * x
    v = z * x
    r = 8.33333333332248946124e-03 + z * (
        -1.98412698298579493134e-04
        + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10))
    )
    return x - ((z * (0.5 * y - v * r) - y) - v * -1.66666666666666324348e-01)


@njit(cache=True, error_model="numpy")
def _kernel_cos(x, y):
    """cos(x + y) for |x + y| ≤ π/4, y the tail of x (FreeBSD's k_cos.c)."""
    z = x * x
    w = z * z
    r = z * (
        4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * 2.48015872894767294178e-05)
    ) + w * w * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


_REDUCIBLE = 1.0e6  # |x| below which the three-part Cody–Waite reduction is exact (fdlibm: < 2^20 π/2)


@njit(cache=True, error_model="numpy")
def _rem_pio2(x):
    """(n mod 4, y0, y1): x = n π/2 + y0 + y1, |y0 + y1| ≤ π/4, with π/2 in three parts of 33 bits
    (fdlibm's e_rem_pio2.c medium path, all three steps always)."""
    fn = (x * 6.36619772367581382433e-01 + _ROUND) - _ROUND
    r = x - fn * 1.57079632673412561417e00  # exact: 33 bits × at most 20
    t = r
    w = fn * 6.07710050630396597660e-11
    r = t - w
    w = fn * 2.02226624879595063154e-21 - ((t - r) - w)
    t = r
    w = fn * 2.02226624871116645580e-21
    r = t - w
    w = fn * 8.47842766036889956997e-32 - ((t - r) - w)
    y0 = r - w
    return int(fn) & 3, y0, (r - y0) - w


@njit(cache=True, error_model="numpy")
def sincos(x):
    """(sin x, cos x) (fdlibm's s_sin.c and s_cos.c). Beyond |x| = 1e6 rad (no plant or leader gets
    there before its episode has diverged) the C library's."""
    if abs(x) <= 0.7853981633974483:  # π/4: no reduction (what _rem_pio2 gives there: n = 0, y1 = 0)
        return _kernel_sin(x, 0.0), _kernel_cos(x, 0.0)
    if not abs(x) < _REDUCIBLE:
        return math.sin(x), math.cos(x)  # also inf and NaN: NaN
    n, y0, y1 = _rem_pio2(x)
    s, c = _kernel_sin(y0, y1), _kernel_cos(y0, y1)
    if n == 0:
        return s, c
    if n == 1:
        return c, -s
    if n == 2:
        return -s, -c
    return -c, s


@njit(cache=True, error_model="numpy")
def sin(x):
    return sincos(x)[0]


@njit(cache=True, error_model="numpy")
def cos(x):
    return sincos(x)[1]


@njit(cache=True, inline="always", error_model="numpy")
def tanh(x):
    """tanh in additions, multiplications and one division (within 3 ulp of the C library's on
    [-25, 25]): expm1(2|x|) by Cody–Waite reduction and its Taylor series to r^13 (|r| ≤ ln2/2,
    truncation below 1e-17), then expm1/(expm1 + 2). Without branches (selects only), so that a loop
    of tanh vectorises: the same operations on each element, the same numbers as a scalar call."""
    a = abs(x)
    a = a if a < 19.5 else 19.5  # |x| >= 19.5 (and NaN): 19.5, where the formula gives 1.0 in double precision
    y = 2.0 * a
    k = math.floor(y * _INV_LN2 + 0.5)
    r = (y - k * _LN2_HI) - k * _LN2_LO
    p = r * (
        1.0
        + r
        * (
            1 / 2
            + r
            * (
                1 / 6
                + r
                * (
                    1 / 24
                    + r
                    * (
                        1 / 120
                        + r
                        * (
                            1 / 720
                            + r
                            * (
                                1 / 5040
                                + r
                                * (
                                    1 / 40320
                                    + r
                                    * (
                                        1 / 362880
                                        + r
                                        * (
                                            1 / 3628800
                                            + r * (1 / 39916800 + r * (1 / 479001600 + r * (1 / 6227020800)))
                                        )
                                    )
                                )
                            )
                        )
                    )
                )
            )
        )
    )
    scale = _POW2[int(k)]
    em = scale * p + (scale - 1.0)  # expm1(y) = 2^k (1 + p) - 1
    t = math.copysign(em / (em + 2.0), x)
    return t if x == x else x  # NaN passes


_LOG10_E = 4.34294481903251827651e-01


@njit(cache=True, error_model="numpy")
def log10(x):
    """log10 x as ln x · log10 e (within 2 ulp)."""
    return log(x) * _LOG10_E


@njit(cache=True, error_model="numpy")
def power(x, y):
    """x^y for x > 0 as e^(y ln x) (a few ulp: for shaping constants, not for exact powers)."""
    return exp(y * log(x))


__all__ = ["cos", "exp", "log", "log10", "power", "sin", "sincos", "tanh"]

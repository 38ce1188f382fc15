"""bearing_env.core.elementary: the library-free sin, cos, exp, log, tanh agree with the C library's
within their stated ulp on the arguments the simulator meets, keep the identities a chaotic loop
relies on (odd/even symmetry, sin² + cos² = 1, exp(log x) = x), and call no library function
(their machine code names no libm symbol)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bearing_env.core import elementary as em


def ulps(a: float, b: float) -> float:
    """|a - b| in units of the last place of b (0 where both are equal)."""
    return 0.0 if a == b else abs(a - b) / np.spacing(abs(b))


angles = st.floats(-2000.0, 2000.0) | st.floats(-1e-6, 1e-6) | st.floats(-1e6 + 1, 1e6 - 1)


@settings(max_examples=400, deadline=None)
@given(angles)
def test_sin_and_cos_are_the_libraries_within_one_ulp(x):
    s, c = em.sincos(x)
    assert ulps(s, math.sin(x)) <= 1 and ulps(c, math.cos(x)) <= 1
    assert (s, c) == (em.sin(x), em.cos(x))
    assert em.sincos(-x) == (-s, c)  # odd and even, exactly
    assert abs(s * s + c * c - 1.0) <= 4e-16


@pytest.mark.parametrize(
    "x", [0.0, math.pi / 4, math.pi / 2, math.pi, 1.5 * math.pi, 2 * math.pi, 1e5 * math.pi, 710.0, 355.0, 5e-324]
)
def test_sin_and_cos_at_multiples_of_pi_and_edges(x):
    s, c = em.sincos(x)
    assert ulps(s, math.sin(x)) <= 1 and ulps(c, math.cos(x)) <= 1


@settings(max_examples=400, deadline=None)
@given(st.floats(-745.5, 709.78) | st.floats(-1e-9, 1e-9))
def test_exp_is_the_librarys_within_one_ulp(x):
    ref = math.exp(x)
    assert ulps(em.exp(x), ref) <= 1 or (ref < 1e-300 and abs(em.exp(x) - ref) <= 5e-324)


@settings(max_examples=400, deadline=None)
@given(st.floats(5e-324, 1e308) | st.floats(0.5, 2.0))
def test_log_is_the_librarys_within_one_ulp_and_inverts_exp(x):
    assert ulps(em.log(x), math.log(x)) <= 1
    assert ulps(em.log10(x), math.log10(x)) <= 2 or abs(em.log10(x) - math.log10(x)) < 1e-16
    if 1e-300 < x < 1e300:
        assert ulps(em.exp(em.log(x)), x) <= 2 * max(1.0, abs(math.log(x)))


def test_special_values():
    assert math.isnan(em.log(-1.0)) and em.log(0.0) == -math.inf and em.log(math.inf) == math.inf
    assert em.exp(800.0) == math.inf and em.exp(-800.0) == 0.0 and em.exp(0.0) == 1.0 and em.log(1.0) == 0.0
    assert all(
        math.isnan(v)
        for v in (em.exp(math.nan), em.log(math.nan), em.tanh(math.nan), *em.sincos(math.nan), *em.sincos(math.inf))
    )
    assert em.tanh(30.0) == 1.0 and em.tanh(-30.0) == -1.0 and em.sin(0.0) == 0.0 and em.cos(0.0) == 1.0
    assert em.power(27.0, 1 / 3) == pytest.approx(3.0, rel=1e-15)


@settings(max_examples=300, deadline=None)
@given(st.floats(-40, 40) | st.floats(-1e-6, 1e-6))
def test_tanh_is_the_librarys_within_3_ulp(x):
    ref = math.tanh(x)
    assert abs(em.tanh(x) - ref) <= 3 * np.spacing(abs(ref)) or ref == em.tanh(x)
    assert math.copysign(1.0, em.tanh(x)) == math.copysign(1.0, x)


def test_a_loop_of_tanh_vectorises_and_gives_the_scalar_calls_numbers():
    """tanh has no branches, so a loop of it compiles to vector instructions (the compiled RL
    networks' activations), and each element is the scalar call's value bit for bit: NaN, ±0, the
    saturation at |x| >= 19.5 and the denormals included."""
    import re

    from numba import njit

    @njit(error_model="numpy")
    def loop(x, out):
        for i in range(x.shape[0]):
            out[i] = em.tanh(x[i])

    rng = np.random.default_rng(0)
    edges = [0.0, -0.0, math.nan, math.inf, -math.inf, 19.5, -19.5, np.nextafter(19.5, 0), 5e-324, -1e-300, 1e300]
    x = np.concatenate([rng.normal(0, 1, 50_000), rng.uniform(-30, 30, 50_000), np.linspace(-20, 20, 4001), edges])
    out = np.empty_like(x)
    loop(x, out)
    scalar = np.array([em.tanh(v) for v in x])
    assert np.array_equal(out.view(np.int64), scalar.view(np.int64))  # bit for bit, NaN payloads and signs too
    asm = "\n".join(loop.inspect_asm().values())
    assert re.search(r"v(mul|add|div)pd\s+%?[yz]mm", asm) or re.search(r"(mul|add|div)pd\s+%?xmm", asm), (
        "a loop of tanh did not vectorise"
    )


def test_no_library_call_in_the_machine_code():
    """The compiled functions call no C library function below |x| = 1e6 (sin, cos beyond it do):
    the LLVM IR of each names no libm symbol but frexp/ldexp (exact, the same on every CPU)."""
    libm = (
        "@sin",
        "@cos",
        "@exp",
        "@log",
        "@tanh",
        "@pow",
        "@expm1",
        "@llvm.sin",
        "@llvm.cos",
        "@llvm.exp",
        "@llvm.log",
        "@llvm.pow",
        "@llvm.fma",
        "@llvm.fmuladd",
    )
    from numba import njit

    for f in (em.exp, em.log, em.tanh, em._kernel_sin, em._kernel_cos, em._rem_pio2):
        fresh = njit(error_model="numpy")(f.py_func)  # not from numba's cache, which keeps no IR
        fresh(*(0.3,) * f.py_func.__code__.co_argcount)
        ir = "\n".join(fresh.inspect_llvm().values())
        assert "numba_ldexp" in ir or f is not em.exp  # the IR is real: exp's exact scaling is there
        assert not [s for s in libm if s + "(" in ir or s + "." in ir], f

"""Shared powers: one pow serves several exponents of a base, exactly enough and pow's edges kept.

The printer takes ``|e|^(mu1 - 1)`` of (15) from ``|e|^mu1`` of (2) and ``|e'|^(2 - mu2)``
from ``|e'|^mu2`` (:func:`fvsafc.codegen.printer.share_powers`). Each helper is checked
against the exact power of its real exponent and, wherever an operand or a result is not a
normal number, against pow itself bit for bit.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

from fvsafc.benchmarks.libm_floor import libm_calls_per_step
from fvsafc.codegen.printer import POWER_FROM_SHARED, share_powers
from fvsafc.control.laws import law_module
from fvsafc.derive import symbolic
from fvsafc.examples import paper as examples

# Exponents of the shared power for each helper, from the paper's ranges: 1 < mu2 < mu1 < 3
# for (2) and (15); 0 < gamma < 1 for the terminal surface (|e|^(gamma - 1) from |e|^gamma)
# and the same exponents mirrored.
SHARED_EXPONENT = {
    "_pow_over": st.floats(1.01, 3.0),      # a = mu1, c = mu1 - 1
    "_pow_times": st.floats(0.01, 2.0),     # a = mu1 - 1, c = mu1
    "_pow_mirror1": st.floats(0.01, 0.99),  # a = gamma, c = 1 - gamma
    "_pow_mirror2": st.floats(1.01, 1.99),  # a = mu2, c = 2 - mu2
}
# Ulps of the exact result: pow within 1 ulp, then one correctly rounded operation (two for
# _pow_mirror2), each a relative error of at most 2^-53, i.e. up to 2 ulps of the result.
BOUND_ULPS = {"_pow_over": 3, "_pow_times": 3, "_pow_mirror1": 3, "_pow_mirror2": 5}
TINY = 2.2250738585072014e-308


@njit
def _pow(b, c):
    # pow as the compiled loop calls it (Python's ** raises on overflow).
    return b ** c

#: Bases over every binade, from the smallest subnormal to the largest float, 0 and beyond.
bases = st.one_of(
    st.floats(min_value=0.0, max_value=1.7e308, allow_subnormal=True),
    st.sampled_from([0.0, 5e-324, TINY, 1e-310, 1.0, math.inf, math.nan, -2.0, -0.0]),
    st.floats(1e-3, 10.0),
)


def _relation(name: str, a: float) -> mpmath.mpf:
    form, k = POWER_FROM_SHARED[name]
    return mpmath.mpf(a) + k if form == "shift" else k - mpmath.mpf(a)


def _ulps(got: float, exact: mpmath.mpf) -> float:
    return float(abs(mpmath.mpf(got) - exact) / mpmath.mpf(math.ulp(float(exact))))


@pytest.mark.parametrize("name", sorted(POWER_FROM_SHARED))
def test_a_power_from_a_shared_one_is_exact_or_pow(name):
    helper = getattr(law_module(), name)

    @given(bases, SHARED_EXPONENT[name])
    def check(b, a):
        ba = _pow(b, a)
        normal = all(TINY <= v < math.inf for v in (b, ba))
        with mpmath.workprec(200):
            # The real exponent the sharing stands for (c below is it rounded to a float).
            c_exact = _relation(name, a)
            c = float(c_exact)
            got = helper(b, ba, c)
            exact = mpmath.mpf(b) ** c_exact if normal else None
            if normal and TINY <= exact < 1.7e308:
                assert _ulps(got, exact) <= BOUND_ULPS[name], (b, a, got, float(exact))
                return
        # 0, subnormal, inf, NaN, a negative base or a result out of range: pow's value.
        pw = _pow(b, c)
        assert (got == pw) or (math.isnan(got) and math.isnan(pw)), (b, a, got, pw)

    check()


@pytest.mark.parametrize("name", sorted(POWER_FROM_SHARED))
def test_the_shared_route_is_taken(name):
    # Were every value pow's (a guard that always fails), none would differ from it.
    helper = getattr(law_module(), name)
    rng = np.random.default_rng(11)
    lo, hi = {"_pow_over": (1.01, 3.0), "_pow_times": (0.01, 2.0),
              "_pow_mirror1": (0.01, 0.99), "_pow_mirror2": (1.01, 1.99)}[name]
    differ = 0
    for b, a in zip(10.0 ** rng.uniform(-3, 1, 400), rng.uniform(lo, hi, 400)):
        with mpmath.workprec(200):
            c = float(_relation(name, a))
        differ += helper(b, b ** a, c) != b ** c
    assert differ > 0


def test_the_paper_law_shares_two_of_its_six_powers():
    e, edot = symbolic.e, symbolic.edot
    s_expr, u_expr = symbolic.derive_control_law().step_outputs()
    shared = share_powers([s_expr, u_expr])
    pows = {p for x in shared for p in x.atoms(sp.Pow) if not p.exp.is_Integer}
    abs_s = sp.Abs(s_expr)
    assert pows == {sp.Abs(e) ** symbolic.mu1, sp.Abs(edot) ** symbolic.mu2,
                    abs_s ** symbolic.omega1, abs_s ** symbolic.omega2}
    calls = {f.func.__name__ for x in shared for f in x.atoms(sp.Function)
             if f.func.__name__ in POWER_FROM_SHARED}
    assert calls == {"_pow_over", "_pow_mirror2"}
    # Example 1: two loops of (2) + (15), each with the rate of (14): 2 x (4 + 1) pow calls.
    plant, controllers = examples.get_example("example1")
    assert libm_calls_per_step(plant, controllers)["pow"] == 2 * (4 + 1)


def test_every_relation_is_rewritten_and_evaluates_to_the_original():
    x, a = sp.Symbol("x", positive=True), sp.Symbol("a", positive=True)
    exprs = [x ** a, x ** (a - 1), x ** (a + 1), x ** (1 - a), x ** (2 - a), x ** (3 - a)]
    shared = share_powers(exprs)
    names = [next((f.func.__name__ for f in y.atoms(sp.Function)), None) for y in shared]
    # x**a is computed by pow, x**(3 - a) is no relation the helpers know: pow too.
    assert names == [None, "_pow_over", "_pow_times", "_pow_mirror1", "_pow_mirror2", None]
    mod = law_module()
    helpers = {name: getattr(mod, name).py_func for name in POWER_FROM_SHARED}
    for xv, av in [(0.37, 1.3), (2.9, 0.45), (1e-4, 1.9)]:
        for orig, new in zip(exprs, shared):
            want = float(orig.subs({x: xv, a: av}))
            got = sp.lambdify((x, a), new, [helpers, "math"])(xv, av)
            assert got == pytest.approx(want, rel=4e-16)


def test_powers_with_numbers_or_unrelated_exponents_are_left_alone():
    x, a, b = sp.symbols("x a b", positive=True)
    y = sp.Symbol("y", real=True)
    # Numbers for exponents, exponents with no integer relation, and two different bases
    # (y and |y|: y**a is NaN for y < 0, |y|**(a + 1) is not).
    exprs = [x ** sp.Float(1.5) + x ** sp.Float(0.5), x ** a + x ** b,
             y ** a * sp.Abs(y) ** (a + 1)]
    assert share_powers(exprs) == exprs

"""Lemma 1 settling times, reaching time and boundary layers (fvsafc.theory.bounds).

Oracles: mpmath quadrature at 30 digits (``settling_time_reference``, itself checked against
mpmath's hypergeometric function), the exact solution of the scalar ODE by scipy's solve_ivp at
tight tolerance, and the identities T + P = T_inf, T(V0*) = P(V0*) = T_inf/2.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import assume, find, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fvsafc.common.errors import ParameterError
from fvsafc.theory import bounds

RTOL = 1e-10  # the accuracy the module promises against 30-digit mpmath

# Example 1 of the paper, reaching laws of controllers 1 and 2 (the paper's (41)-(44)).
CONTROLLERS = {"ex1-c1": (170.0, 60.0, 1.1, 0.3), "ex1-c2": (250.0, 40.0, 1.1, 0.4)}


def rel(x, ref) -> float:
    return float(abs((mp.mpf(float(x)) - ref) / ref))


def v0_for(logz: float, beta1: float, beta2: float, a: float, b: float) -> float:
    """V0 with -z = (beta1/beta2) V0^(a-b) = 10^logz (inf or 0 beyond the float range)."""
    try:
        return math.exp((logz * math.log(10) - math.log(beta1 / beta2)) / (a - b))
    except OverflowError:
        return math.inf


def grid_v0(beta1, beta2, a, b):
    """V0 spanning z = -1e-12 .. -1e12 where representable, plus fixed decades of V0."""
    v0 = [v0_for(lz, beta1, beta2, a, b) for lz in LOGZ] + [1e-6, 1e-2, 1.0, 1e2, 1e6]
    return np.array([v for v in v0 if 1e-250 < v < 1e250])


def mp_hyp(V0, beta1, beta2, a, b, which):
    """Closed forms in mpmath's hyp2f1 (30 digits), to cross-check the quadrature reference."""
    with mp.workdps(30):
        V0, beta1, beta2, a, b = (mp.mpf(float(x)) for x in (V0, beta1, beta2, a, b))
        if which == "T":
            q = (1 - b) / (a - b)
            return V0 ** (1 - b) / (beta2 * (1 - b)) * mp.hyp2f1(
                1, q, 1 + q, -(beta1 / beta2) * V0 ** (a - b))
        p = (a - 1) / (a - b)
        return V0 ** (1 - a) / (beta1 * (a - 1)) * mp.hyp2f1(
            1, p, 1 + p, -(beta2 / beta1) * V0 ** (b - a))


# ----------------------------------------------------------------------------- accuracy
# Exponents including hypergeometric parameters within 1e-9 of an integer: q -> 1 as a -> 1,
# q -> 0 as b -> 1, and q = 1/2 (a + b = 2, scipy's betaincc shortcut).
EXPONENTS = [(1.05, 0.65), (1.05, 0.7), (1 + 1e-9, 0.5), (2.0, 1 - 1e-9), (1 + 1e-9, 1 - 1e-9),
             (1.2, 0.8), (3.0, 1e-3), (1.5, 0.01)]
LOGZ = [-12.0, -3.0, -0.5, 0.0, 0.7, 3.0, 12.0]


@pytest.mark.parametrize("a,b", EXPONENTS)
def test_settling_time_and_paper_formula_match_quadrature(a, b):
    beta1, beta2 = 351.99, 94.15
    V0 = grid_v0(beta1, beta2, a, b)
    T = bounds.settling_time(V0, beta1, beta2, a, b)
    P = bounds.settling_time_paper(V0, beta1, beta2, a, b)
    for i, v0 in enumerate(V0):
        assert rel(T[i], bounds.settling_time_reference(v0, beta1, beta2, a, b)) <= RTOL
        assert rel(P[i], bounds.settling_time_reference(v0, beta1, beta2, a, b, which="P")) <= RTOL


def test_quadrature_reference_agrees_with_hypergeometric_closed_form():
    for (a, b), lz in [((1.05, 0.65), 3.0), ((1 + 1e-9, 0.5), 12.0), ((2.0, 1 - 1e-9), -12.0),
                       ((1.2, 0.8), 0.0)]:
        V0 = v0_for(lz, 3.0, 0.5, a, b)
        for which in ("T", "P"):
            ref = bounds.settling_time_reference(V0, 3.0, 0.5, a, b, which=which)
            assert abs(ref / mp_hyp(V0, 3.0, 0.5, a, b, which) - 1) < 1e-20


near_one = st.floats(1e-10, 1e-8).map(lambda d: 1 + d)
a_strategy = st.one_of(st.floats(1.0 + 1e-6, 3.0), near_one)
b_strategy = st.one_of(st.floats(1e-3, 1 - 1e-6), st.floats(1e-10, 1e-8).map(lambda d: 1 - d))
gain = st.floats(-3, 3).map(lambda e: 10.0 ** e)


@settings(max_examples=25)
@given(a=a_strategy, b=b_strategy, beta1=gain, beta2=gain, logz=st.floats(-12, 12))
def test_settling_time_property_vs_quadrature(a, b, beta1, beta2, logz):
    V0 = v0_for(logz, beta1, beta2, a, b)
    assume(1e-250 < V0 < 1e250)
    T = bounds.settling_time(V0, beta1, beta2, a, b)
    P = bounds.settling_time_paper(V0, beta1, beta2, a, b)
    assert rel(T, bounds.settling_time_reference(V0, beta1, beta2, a, b)) <= RTOL
    assert rel(P, bounds.settling_time_reference(V0, beta1, beta2, a, b, which="P")) <= RTOL


@pytest.mark.parametrize("a,b", [(1.05, 0.65), (1 + 1e-9, 0.5), (2.0, 1 - 1e-9), (1.2, 0.8)])
def test_fixed_time_bound_matches_quadrature_and_is_T_plus_P(a, b):
    beta1, beta2 = 351.99, 94.15
    Tinf = bounds.fixed_time_bound(beta1, beta2, a, b)
    assert rel(Tinf, bounds.settling_time_reference(1.0, beta1, beta2, a, b, which="Tinf")) <= RTOL
    V0 = np.array([v for v in (v0_for(lz, beta1, beta2, a, b) for lz in np.linspace(-12, 12, 49))
                   if 1e-250 < v < 1e250] + [1e-6, 1.0, 1e6])
    total = bounds.settling_time(V0, beta1, beta2, a, b) + bounds.settling_time_paper(
        V0, beta1, beta2, a, b)
    np.testing.assert_allclose(total, Tinf, rtol=1e-13)


def test_extreme_arguments_stay_finite_and_accurate():
    # |log z| > 690, where X/(1+X) or 1/(1+X) leaves the normal range.
    for a, b in [(1 + 1e-9, 0.5), (2.0, 1 - 1e-9), (1.5, 0.5)]:
        for V0 in (1e-300, 1e300):
            for which, fn in (("T", bounds.settling_time), ("P", bounds.settling_time_paper)):
                ref = mp_hyp(V0, 1.0, 1.0, a, b, which)
                if mp.mpf("1e-300") < ref < mp.mpf("1e300"):
                    assert rel(fn(V0, 1.0, 1.0, a, b), ref) <= RTOL


def test_zero_initial_value_and_monotonicity():
    assert bounds.settling_time(0.0, 2.0, 3.0, 1.5, 0.5) == 0.0
    assert bounds.settling_time_paper(0.0, 2.0, 3.0, 1.5, 0.5) == pytest.approx(
        bounds.fixed_time_bound(2.0, 3.0, 1.5, 0.5), rel=1e-15)
    V0 = np.logspace(-8, 8, 200)
    T = bounds.settling_time(V0, 2.0, 3.0, 1.5, 0.5)
    P = bounds.settling_time_paper(V0, 2.0, 3.0, 1.5, 0.5)
    assert np.all(np.diff(T) > 0) and np.all(np.diff(P) < 0)


def test_broadcasting_and_scalar_return():
    out = bounds.settling_time(np.array([[1.0], [2.0]]), 1.0, np.array([1.0, 2.0, 3.0]), 1.5, 0.5)
    assert out.shape == (2, 3)
    assert out[1, 2] == bounds.settling_time(2.0, 1.0, 3.0, 1.5, 0.5)
    assert isinstance(bounds.settling_time(1.0, 1.0, 1.0, 1.5, 0.5), float)
    a = np.array([1.05, 1 + 1e-9, 2.0])
    b = np.array([0.65, 0.5, 1 - 1e-9])
    vec = bounds.settling_time(10.0, 3.0, 4.0, a, b)
    assert [bounds.settling_time(10.0, 3.0, 4.0, ai, bi) for ai, bi in zip(a, b)] == list(vec)


# ----------------------------------------------------------------------------- ODE oracle
@pytest.mark.parametrize("a,b,V0", [(1.05, 0.65, 50.0), (1.5, 0.5, 3.0), (2.5, 0.2, 1e3)])
def test_scalar_ode_attains_the_settling_time(a, b, V0):
    """V' = -beta1 V^a - beta2 V^b reaches V1 at exactly T(V0) - T(V1) (solve_ivp, rtol 1e-12)."""
    beta1, beta2 = 351.99, 94.15

    def rhs(t, V):
        Vp = np.maximum(V, 0.0)
        return -beta1 * Vp ** a - beta2 * Vp ** b

    for V1 in (V0 / 10, V0 * 1e-6):
        def hit(t, V, V1=V1):
            return V[0] - V1
        hit.terminal, hit.direction = True, -1
        with np.errstate(under="ignore"):  # solve_ivp's first step size: nextafter(0) - 0
            sol = solve_ivp(rhs, (0, 10 * bounds.fixed_time_bound(beta1, beta2, a, b)), [V0],
                            method="DOP853", rtol=1e-12, atol=1e-14 * V1, events=hit)
        t_hit = sol.t_events[0][0]
        exact = bounds.settling_time(V0, beta1, beta2, a, b) - bounds.settling_time(
            V1, beta1, beta2, a, b)
        assert t_hit == pytest.approx(exact, rel=1e-9)


# ----------------------------------------------------------------------------- crossover
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_crossover_is_where_paper_formula_stops_bounding(name):
    betas = bounds.reaching_betas(*CONTROLLERS[name])
    Vs = bounds.crossover_V0(*betas)
    Tinf = bounds.fixed_time_bound(*betas)
    assert bounds.settling_time(Vs, *betas) == pytest.approx(Tinf / 2, rel=1e-12)
    assert bounds.settling_time_paper(Vs, *betas) == pytest.approx(Tinf / 2, rel=1e-12)
    below, above = Vs * (1 - 1e-6), Vs * (1 + 1e-6)
    assert bounds.settling_time_paper(below, *betas) > bounds.settling_time(below, *betas)
    assert bounds.settling_time_paper(above, *betas) < bounds.settling_time(above, *betas)


def test_crossover_matches_high_precision_root():
    # The root is found to a few ulp (measured <= 5e-15), far inside the module's 1e-10
    # promise: hold it to 1e-13 so that a root finder stopping early is caught.
    for betas in [(351.99, 94.15, 1.05, 0.65), (2.0, 0.3, 1.7, 0.1), (1.0, 1.0, 1.2, 0.8),
                  bounds.reaching_betas(*CONTROLLERS["ex1-c1"])]:
        Vs = bounds.crossover_V0(*betas)
        with mp.workdps(30):
            g = lambda V: (bounds.settling_time_reference(V, *betas)  # noqa: E731
                           - bounds.settling_time_reference(V, *betas, which="P"))
            root = mp.findroot(g, mp.mpf(Vs) * (1 + mp.mpf("1e-4")), tol=mp.mpf("1e-25"))
        assert rel(Vs, root) <= 1e-13


def test_crossover_beyond_float_range_is_inf_or_zero():
    assert bounds.crossover_V0(1.0, 1.0, 1 + 1e-9, 0.5) == math.inf
    assert bounds.crossover_V0(1.0, 1.0, 2.0, 1 - 1e-6) == 0.0


def test_property_search_finds_a_counterexample_to_the_paper_bound():
    """Hypothesis searches for V0 with P(V0) < T(V0): the paper's (20) violated."""
    strat = st.tuples(st.floats(1.01, 3.0), st.floats(0.01, 0.99), gain, gain,
                      st.floats(-6, 6))

    def violates(args):
        a, b, beta1, beta2, logz = args
        V0 = v0_for(logz, beta1, beta2, a, b)
        if not 1e-200 < V0 < 1e200:
            return False
        return bounds.settling_time_paper(V0, beta1, beta2, a, b) < bounds.settling_time(
            V0, beta1, beta2, a, b)

    a, b, beta1, beta2, logz = find(strat, violates,
                                    settings=settings(database=None, derandomize=True,
                                                      max_examples=500))
    V0 = v0_for(logz, beta1, beta2, a, b)
    assert V0 > bounds.crossover_V0(beta1, beta2, a, b)
    # the scalar ODE attains T exactly, so the true settling time exceeds the paper's bound
    T_ref = bounds.settling_time_reference(V0, beta1, beta2, a, b)
    P_ref = bounds.settling_time_reference(V0, beta1, beta2, a, b, which="P")
    assert T_ref > P_ref


# ----------------------------------------------------------------------------- reaching law
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_reaching_time_equals_settling_time_with_betas(name):
    k1, k2, w1, w2 = CONTROLLERS[name]
    beta1, beta2, a, b = bounds.reaching_betas(k1, k2, w1, w2)
    assert (a, b) == ((1 + w1) / 2, (1 + w2) / 2)
    assert beta1 == 2 ** a * k1 and beta2 == 2 ** b * k2
    s0 = np.logspace(-6, 6, 61)
    np.testing.assert_allclose(bounds.reaching_time(s0, k1, k2, w1, w2),
                               bounds.settling_time(s0 ** 2 / 2, beta1, beta2, a, b), rtol=1e-13)
    np.testing.assert_array_equal(bounds.reaching_time(-s0, k1, k2, w1, w2),
                                  bounds.reaching_time(s0, k1, k2, w1, w2))


def mp_reaching(s0, k1, k2, w1, w2):
    with mp.workdps(30):
        s0, k1, k2, w1, w2 = (mp.mpf(float(x)) for x in (abs(s0), k1, k2, w1, w2))
        sc = (k2 / k1) ** (1 / (w1 - w2))
        pts = [0] + [sc * mp.mpf(10) ** k for k in range(-3, 40) if sc * mp.mpf(10) ** k < s0]
        return mp.quad(lambda s: 1 / (k1 * s ** w1 + k2 * s ** w2), pts + [s0])


@pytest.mark.parametrize("w1,w2", [(1.0, 0.3), (0.8, 0.3), (1 - 1e-9, 0.5), (0.3 + 1e-4, 0.3),
                                   (0.95, 0.05), (1.1, 0.3)])
def test_reaching_time_any_omega1_vs_quadrature(w1, w2):
    k1, k2 = 170.0, 60.0
    for s0 in (1e-6, 0.05, 0.3526, 1.0, 40.0, 1e6):
        exact = mp_reaching(s0, k1, k2, w1, w2)
        assert rel(bounds.reaching_time(s0, k1, k2, w1, w2), exact) <= RTOL


def test_reaching_time_solves_the_reaching_law_ode():
    k1, k2, w1, w2 = 170.0, 60.0, 0.8, 0.3

    def rhs(t, s):
        return -k1 * np.abs(s) ** w1 * np.sign(s) - k2 * np.abs(s) ** w2 * np.sign(s)

    def hit(t, s):
        return s[0] - 1e-4
    hit.terminal, hit.direction = True, -1
    with np.errstate(under="ignore"):  # solve_ivp's first step size: nextafter(0) - 0
        sol = solve_ivp(rhs, (0, 1), [2.0], method="DOP853", rtol=1e-12, atol=1e-16, events=hit)
    exact = bounds.reaching_time(2.0, k1, k2, w1, w2) - bounds.reaching_time(1e-4, k1, k2, w1, w2)
    assert sol.t_events[0][0] == pytest.approx(exact, rel=1e-9)


# ----------------------------------------------------------------------------- layers
def test_boundary_layer_formulas_and_sharp_root():
    D = np.array([0.0, 1e-6, 0.5, 3.0, 80.0, 1e4])
    layer = bounds.boundary_layer(D, 170.0, 60.0, 1.1, 0.3)
    np.testing.assert_allclose(layer.delta1, (D / 170.0) ** (1 / 1.1))
    np.testing.assert_allclose(layer.delta2, (D / 60.0) ** (1 / 0.3))
    np.testing.assert_array_equal(layer.delta, np.minimum(layer.delta1, layer.delta2))
    assert np.all(layer.delta_sharp <= layer.delta)
    r = layer.delta_sharp
    np.testing.assert_allclose(170.0 * r ** 1.1 + 60.0 * r ** 0.3, D, rtol=1e-14)
    assert layer.delta_sharp[0] == 0.0
    # Without the root: the same (33)-(34), to the bit, and no delta_sharp.
    plain = bounds.boundary_layer(D, 170.0, 60.0, 1.1, 0.3, sharp=False)
    for name in ("delta1", "delta2", "delta"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(layer, name))
    assert plain.delta_sharp is None


@settings(max_examples=40)
@given(D=gain, k1=gain, k2=gain, w1=st.floats(0.05, 3.0), w2=st.floats(0.05, 3.0))
def test_boundary_layer_property(D, k1, k2, w1, w2):
    layer = bounds.boundary_layer(D, k1, k2, w1, w2)
    assert 0 < layer.delta_sharp <= layer.delta
    r = layer.delta_sharp
    assert k1 * r ** w1 + k2 * r ** w2 == pytest.approx(D, rel=1e-12)
    bigger = bounds.boundary_layer(D, 2 * k1, 2 * k2, w1, w2)  # Remark 3
    assert bigger.delta < layer.delta and bigger.delta_sharp < layer.delta_sharp


def test_boundary_layer_decreases_in_each_gain():
    k = np.logspace(-1, 4, 60)
    for layer in (bounds.boundary_layer(5.0, k, 60.0, 1.1, 0.3),
                  bounds.boundary_layer(5.0, 170.0, k, 1.1, 0.3)):
        assert np.all(np.diff(layer.delta) <= 0) and np.all(np.diff(layer.delta_sharp) < 0)


def test_error_bounds_36_37_and_sharper_versions():
    delta = np.array([0.0, 1e-5, 0.01, 0.3, 2.0])
    eb = bounds.error_bounds(delta, 0.5, 0.01, 1.2, 1.1)
    e36 = (delta / 0.5) ** (1 / 1.2)
    np.testing.assert_allclose(eb.e, e36)
    np.testing.assert_allclose(eb.edot, ((2 * delta + e36) / 0.01) ** (1 / 1.1))
    r = eb.e_sharp
    np.testing.assert_allclose(r + 0.5 * r ** 1.2, delta, rtol=1e-14, atol=0)
    assert np.all(r <= np.minimum(delta, eb.e))
    np.testing.assert_allclose(eb.edot_sharp, ((2 * delta + r) / 0.01) ** (1 / 1.1))
    np.testing.assert_allclose(eb.edot_tight, (2 * delta / 0.01) ** (1 / 1.1))
    assert np.all(eb.edot_tight <= eb.edot_sharp) and np.all(eb.edot_sharp <= eb.edot)


# ----------------------------------------------------------------------------- bad input
BAD = [
    (bounds.settling_time, (1.0, 1.0, 1.0, 1.0, 0.5), "a must be > 1, got 1"),
    (bounds.settling_time, (1.0, 1.0, 1.0, 0.7, 0.5), "a must be > 1, got 0.7"),
    (bounds.settling_time, (1.0, 1.0, 1.0, 1.5, 1.2), "b must lie in (0, 1), got 1.2"),
    (bounds.settling_time, (1.0, 1.0, 1.0, 1.5, 0.0), "b must lie in (0, 1), got 0"),
    (bounds.settling_time, (-1.0, 1.0, 1.0, 1.5, 0.5), "V0 must be >= 0, got -1"),
    (bounds.settling_time, (1.0, 0.0, 1.0, 1.5, 0.5), "beta1 must be > 0, got 0"),
    (bounds.settling_time, (1.0, 1.0, -2.0, 1.5, 0.5), "beta2 must be > 0, got -2"),
    (bounds.settling_time, (math.nan, 1.0, 1.0, 1.5, 0.5), "V0 must be finite, got nan"),
    (bounds.settling_time, (1.0, math.inf, 1.0, 1.5, 0.5), "beta1 must be finite, got inf"),
    (bounds.settling_time, ("x", 1.0, 1.0, 1.5, 0.5), "V0 must be a real number"),
    (bounds.settling_time, (np.array([1.0, -3.0]), 1.0, 1.0, 1.5, 0.5),
     "V0 must be >= 0, got -3 (at index (1,))"),
    (bounds.settling_time_paper, (1.0, 1.0, 1.0, 1.0, 0.5), "a must be > 1, got 1"),
    (bounds.fixed_time_bound, (1.0, 1.0, 1.5, 1.0), "b must lie in (0, 1), got 1"),
    (bounds.crossover_V0, (1.0, 1.0, 0.9, 0.5), "a must be > 1, got 0.9"),
    (bounds.reaching_time, (1.0, 170.0, 60.0, 0.3, 0.3), "omega1 must be > omega2 = 0.3, got 0.3"),
    (bounds.reaching_time, (1.0, 170.0, 60.0, 1.1, 1.0), "omega2 must lie in (0, 1), got 1"),
    (bounds.reaching_time, (1.0, 0.0, 60.0, 1.1, 0.3), "k1 must be > 0, got 0"),
    (bounds.reaching_time, (math.inf, 1.0, 60.0, 1.1, 0.3), "s0 must be finite, got inf"),
    (bounds.reaching_betas, (1.0, -60.0, 1.1, 0.3), "k2 must be > 0, got -60"),
    (bounds.boundary_layer, (-1.0, 170.0, 60.0, 1.1, 0.3), "D must be >= 0, got -1"),
    (bounds.boundary_layer, (1.0, 170.0, 60.0, 0.0, 0.3), "omega1 must be > 0, got 0"),
    (bounds.error_bounds, (0.1, 0.0, 0.01, 1.2, 1.1), "sigma1 must be > 0, got 0"),
    (bounds.error_bounds, (math.nan, 0.5, 0.01, 1.2, 1.1), "delta must be finite, got nan"),
]


@pytest.mark.parametrize("fn,args,message", BAD, ids=[m for _, _, m in BAD])
def test_bad_input_raises_parameter_error_naming_constraint_and_value(fn, args, message):
    with pytest.raises(ParameterError) as info:
        fn(*args)
    assert message in str(info.value)
    assert isinstance(info.value, ValueError)


def test_unrepresentable_result_raises_instead_of_inf():
    with pytest.raises(OverflowError, match="not representable"):
        bounds.fixed_time_bound(1e-300, 1e-300, 1 + 1e-9, 0.5)

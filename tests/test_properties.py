"""Property tests of the paper's stability claims (Section 2), one group per claim.

Parameters are drawn by the hypothesis strategies of :mod:`fvsafc.audit.strategies` over the
admissible ranges (``strategies.RANGES``); each test asserts the claimed inequality itself.
The profile (``ci``: derandomized, 60 examples; ``thorough``: 3000) comes from conftest.py.
Where the paper is wrong the test asserts the refutation: Lemma 1's printed bound fails on a
shrunk counterexample, (32) is infinite wherever e' crosses zero while reaching, and s s' < 0
fails on e' = 0.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fvsafc.audit.boundary_layers import reduced_arrival, reduced_edot
from fvsafc.audit.interval import (
    boundary_layer_reduction_holds,
    certify_boundary_layer,
    certify_layer_state_space,
    certify_lemma2,
)
from fvsafc.audit.properties import (
    adaptive_jacobian_27,
    adaptive_jacobian_fd,
    closed_loop_sdot,
    find_mu2_singularity,
    find_terminal_singularity,
    holder_exponent,
    holder_sides,
    law_value,
    lemma2_sides,
)
from fvsafc.audit.settling_time import refute_lemma1_paper, simulate_reaching, simulate_settling
from fvsafc.audit.strategies import (
    adaptive_cases,
    dominated_cases,
    gains,
    holder_cases,
    law_cases,
    layer_cases,
    lemma1_cases,
    lemma2_cases,
    reaching_cases,
    reduced_cases,
)
from fvsafc.audit.traces import example_run, layer_invariance, reaching_analysis
from fvsafc.theory import bounds

#: Example 1 controller 1 (the paper's gains): sigma1, sigma2, mu1, mu2, k1, k2, omega1, omega2.
EX1_LOOP1 = (0.5, 0.01, 1.2, 1.1, 170.0, 60.0, 1.1, 0.3)


# ============================================================================= surface (2)
@given(reduced_cases())
def test_surface_attractor_reaches_zero_in_finite_time(case):
    """Below (4): on s = 0 the error reaches 0 no later than the finite bound T_b."""
    sg, *_, e0 = case
    run = reduced_arrival(sg, 0.0, 0.0, 0.0, 0.0, e0)
    assert math.isfinite(run["t_bound_full"])
    assert run["t_arrive"] <= run["t_bound"] * (1 + 1e-4)


# ============================================================================= Remark 2
@given(law_cases())
def test_singular_free_law_is_finite_at_every_state(case):
    """Remark 2: u of (15) is finite for every finite (e, e', s), zeros included."""
    g, z = case
    assert math.isfinite(law_value(g, *z))


@given(gains(), st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10))
def test_singular_free_law_on_the_switching_set_is_the_feedforward(g, fhat, ghat, xdd):
    """At e = e' = s = 0 every state term of (15) vanishes: u = -fhat - ghat + xdd."""
    assert law_value(g, 0.0, 0.0, 0.0, fhat, ghat, xdd) == pytest.approx(
        -fhat - ghat + xdd, abs=1e-12)


def test_singular_contrasts_are_found_and_shrunk():
    """The classic terminal law blows up as e -> 0 with e' != 0; (15) with mu2 = 2.5 (outside
    1 < mu2 < 2) blows up as e' -> 0. Both are found by search and shrunk."""
    tsm = find_terminal_singularity()
    assert tsm.holds and abs(tsm.counterexample["u"]) > 1e6
    assert abs(tsm.counterexample["e"]) < 1e-6 and abs(tsm.counterexample["edot"]) >= 0.5
    mu2 = find_mu2_singularity()
    assert mu2.holds and abs(mu2.counterexample["u"]) > 1e6
    assert 0 < abs(mu2.counterexample["edot"]) < 1e-6


@given(holder_cases())
def test_holder_modulus_at_and_near_the_switching_set(case):
    """Remark 2 (continuity): |u(z + h) - u(z)| <= C |h|^r, r = min(1, mu1-1, 2-mu2, omega2)."""
    lhs, rhs = holder_sides(case)
    assert lhs <= rhs


def test_holder_exponent_is_the_smallest_power():
    """Along e at e' = 1, s = 0 the increment scales exactly like |h|^(mu1-1) = |h|^r."""
    g = EX1_LOOP1
    r = holder_exponent(g)
    assert r == pytest.approx(g[2] - 1)
    base = law_value(g, 0.0, 1.0, 0.0)
    ratios = [abs(law_value(g, h, 1.0, 0.0) - base) / h ** r for h in (1e-2, 1e-4, 1e-6, 1e-8)]
    assert max(ratios) / min(ratios) < 1 + 1e-6           # C |h|^r is attained, not beaten
    faster = [abs(law_value(g, h, 1.0, 0.0) - base) / h ** (r + 0.05) for h in (1e-4, 1e-8)]
    assert faster[1] > 1.5 * faster[0]                       # no larger exponent works


# ============================================================================= layers
@given(layer_cases())
def test_remark3_layer_shrinks_as_the_gains_grow(case):
    """Remark 3 and (33)-(35): delta never grows with k1 or k2, falls when both grow, and the
    sharp layer is inside: delta_sharp <= delta."""
    g, D, _, _, rho, _ = case
    k1, k2, w1, w2 = g[4:]
    c = 1.0 + rho
    base = bounds.boundary_layer(D, k1, k2, w1, w2)
    assert bounds.boundary_layer(D, c * k1, k2, w1, w2).delta <= base.delta
    assert bounds.boundary_layer(D, k1, c * k2, w1, w2).delta <= base.delta
    assert bounds.boundary_layer(D, c * k1, c * k2, w1, w2).delta < base.delta
    assert base.delta_sharp <= base.delta * (1 + 1e-12)


@given(layer_cases())
def test_layer_s_sdot_negative_outside_the_sharp_layer(case):
    """(33)-(35) with (22): s s' < 0 for |s| > delta_sharp, every |Delta| <= D, e' != 0."""
    g, D, frac, edot, rho, sign = case
    layer = bounds.boundary_layer(D, *g[4:])
    s = sign * layer.delta_sharp * (1.0 + rho)
    assert s * closed_loop_sdot(g, 0.0, edot, s, frac * D) < 0


@given(gains(), st.floats(-10, 10), st.floats(-10, 10), st.floats(-100, 100))
def test_layer_s_sdot_vanishes_on_edot_zero(g, e, s, Delta):
    """The refutation of s s' < 0 as stated: on e' = 0, (22) gives s' = 0 whatever s is."""
    assert closed_loop_sdot(g, e, 0.0, s, Delta) == 0.0


def test_layer_interval_certificates():
    """Branch and bound: g > 0 over the whole normalised parameter box (reduction checked by
    sympy); for the paper's gains s s' < 0 on |e'| >= 1e-3, and the face e' = 0 is a
    counterexample box ([0, 0] enclosure)."""
    assert boundary_layer_reduction_holds()
    cert = certify_boundary_layer()
    assert cert.certified and cert.undecided == 0 and cert.counterexample is None
    res = certify_layer_state_space(EX1_LOOP1, 13.0)
    assert all(q.certified for q in res["quadrants"])
    assert res["edot_zero"].counterexample is not None


@given(reduced_cases())
def test_reduced_dynamics_enter_36_and_37(case):
    """(35)-(37): inside |s| <= delta, e e' < 0 beyond e_sharp; |e| reaches e_sharp <= (36) no
    later than the bound T_b; and on |e| <= (36), |e'| <= (37)."""
    sg, delta, theta, nu, phase, e0 = case
    run = reduced_arrival(sg, delta, theta, nu, phase, e0)
    s0 = theta * delta * math.cos(phase)
    if abs(e0) > run["e_sharp"]:
        assert e0 * reduced_edot(sg, e0, s0) < 0
        assert run["t_arrive"] <= run["t_bound"] * (1 + 1e-4)
        assert run["r_end"] <= run["e36"]
    assert run["e_sharp"] <= run["e36"] * (1 + 1e-12)
    e_in = e0 if abs(e0) <= run["e36"] else math.copysign(run["e36"], e0)
    assert abs(reduced_edot(sg, e_in, s0)) <= run["e37"] * (1 + 1e-12)


# ============================================================================= Lemma 1
@given(lemma1_cases())
def test_lemma1_simulated_settling_time_equals_the_corrected_bound(case):
    """Corrected Lemma 1: the scalar system attains T(V0) (to 1e-6) and never exceeds it."""
    T_sim = simulate_settling(*case)
    T = bounds.settling_time(*case)
    assert T_sim == pytest.approx(T, rel=1e-6, abs=0.0)
    assert T_sim <= T * (1 + 1e-9)


@given(dominated_cases())
def test_lemma1_dominated_system_settles_no_later(case):
    """Lemma 1 as stated, V' <= -beta1 V^a - beta2 V^b (an extra -gamma V): t_s <= T(V0)."""
    lemma, gamma = case
    assert simulate_settling(*lemma, gamma=gamma) <= bounds.settling_time(*lemma) * (1 + 1e-9)


@given(lemma1_cases())
def test_lemma1_paper_bound_holds_below_the_crossover(case):
    """The paper's (20) is an upper bound only for V0 <= V0*, where it equals T_inf/2."""
    V0, b1, b2, a, b = case
    Vstar = bounds.crossover_V0(b1, b2, a, b)
    V = min(V0, Vstar)
    if not 1e-200 < V < 1e200:
        return
    assert bounds.settling_time_paper(V, b1, b2, a, b) >= simulate_settling(
        V, b1, b2, a, b) * (1 - 1e-6)


def test_lemma1_paper_bound_is_refuted_by_a_shrunk_counterexample():
    """The search finds a case with t_s > (20) and shrinks it to simple numbers."""
    res = refute_lemma1_paper()
    assert not res.holds
    ce = res.counterexample
    assert ce["simulated"] > ce["paper_P"] * (1 + 1e-6)
    assert ce["simulated"] == pytest.approx(ce["exact_T"], rel=1e-9)
    assert ce["V0"] > ce["crossover_V0"]
    # Shrunk: every coordinate is a small integer or half-integer (V0=1, b1=b2=1, a=2, b=1/2).
    for key in ("V0", "beta1", "beta2", "a", "b"):
        assert (2 * ce[key]).is_integer() and ce[key] <= 10, (key, ce[key])


# ============================================================================= Lemma 2
@given(lemma2_cases())
def test_lemma2_holds_with_equality_cases(case):
    """(21) with <=, and equality with at most one nonzero a_i or at p = 2 (60 digits)."""
    a, p = case
    _, _, gap = lemma2_sides(a, p)
    assert gap >= -1e-50
    if sum(1 for x in a if x > 0) <= 1 or p == 2.0:
        assert abs(gap) <= 1e-50


@given(st.lists(st.floats(1e-3, 1e3), min_size=2, max_size=8), st.floats(0.01, 1.99))
def test_lemma2_strict_with_two_positive_terms(a, p):
    """The paper's strict '<' holds once two a_i are positive and p < 2."""
    lhs, rhs, gap = lemma2_sides(a, p)
    assert lhs < rhs and gap > 0


def test_lemma2_interval_certificates():
    """Branch and bound: (21) with <= certified for n = 2, 3 on all of [0,1]^(n-1) x [0, 2];
    strictly away from the equality set; and a counterexample box once p > 2."""
    for n in (2, 3):
        cert = certify_lemma2(n)
        assert cert.certified and cert.undecided == 0
    strict = certify_lemma2(2, x_range=(0.05, 1.0), p_range=(0.05, 1.95), strict=True)
    assert strict.certified and strict.boxes > 100      # genuinely subdivided
    beyond = certify_lemma2(2, p_range=(2.0, 2.5))
    assert not beyond.certified and beyond.counterexample is not None
    assert beyond.counterexample[-1][0] > 2.0


# ============================================================================= Remark 1
@given(adaptive_cases())
def test_jacobian_27_of_the_adaptive_law(case):
    """Remark 1, (27): d v_i'/d v_i of (14) by central differences, and |J| grows as
    |eps| shrinks (faster convergence near the minimum)."""
    eps, phi, l1, l2, (a1, a2) = case
    J = adaptive_jacobian_27(eps, phi, l1, l2, a1, a2)
    assert adaptive_jacobian_fd(eps, phi, l1, l2, a1, a2) == pytest.approx(J, rel=1e-6)
    assert abs(adaptive_jacobian_27(eps / 2, phi, l1, l2, a1, a2)) > abs(J)


# ============================================================================= reaching
@given(reaching_cases())
def test_pure_reaching_time_equals_the_bound(case):
    """(31)-(32) corrected: the pure reaching law reaches s = 0 exactly at the bound."""
    s0, k1, k2, w1, w2 = case
    assert simulate_reaching(s0, k1, k2, w1, w2) == pytest.approx(
        bounds.reaching_time(s0, k1, k2, w1, w2), rel=1e-6, abs=0.0)


@pytest.fixture(scope="module")
def example_runs():
    return {name: example_run(name) for name in ("example1", "example2")}


def test_closed_loop_reaching_against_bound_32(example_runs):
    """Examples 1-2: |s| <= delta is reached; (32) from the trajectory's k1bar_min, k2bar_min
    is infinite wherever e' crosses zero before reaching (k1bar = k2bar = 0 there), and bounds
    the reaching time wherever it is finite."""
    crossed = 0
    for run, ctrls in example_runs.values():
        for i in range(len(ctrls)):
            ra = reaching_analysis(run, ctrls, i)
            assert ra["reached"] and ra["t_reach"] < run.t[-1]
            if ra["edot_sign_changes"]:
                crossed += 1
                assert ra["k1bar_min"] == 0.0 and ra["k2bar_min"] == 0.0
                assert math.isinf(ra["bound32_paper"]) and math.isinf(ra["bound32_exact"])
            elif ra["k1bar_min"] > 0:
                assert ra["t_reach"] <= ra["bound32_exact"]
            else:  # the condition of (30) fails: no bound
                assert math.isinf(ra["bound32_paper"])
    assert crossed >= 1   # the finding: (32) is vacuous as stated on the paper's examples


def test_after_reaching_layer_and_error_bounds(example_runs):
    """After reaching, |s| <= delta and |e|, |e'| within (36), (37), with delta from the
    observed sup |Delta| (after t = 5 s; and over a 1 s trailing window, where the largest
    excursion measured is 0.2 %, reported in the ledger)."""
    for run, ctrls in example_runs.values():
        for i in range(len(ctrls)):
            li = layer_invariance(run, ctrls, i)
            assert li["holds_constant_D"], li
            assert li["window_s_ratio"] <= 1.01
            assert li["window_e_ratio"] <= 1.0 and li["window_edot_ratio"] <= 1.0


def test_closed_loop_signals_bounded(example_runs):
    """Theorem 1 (boundedness), on the paper's two examples over 10 s."""
    import numpy as np

    for run, _ in example_runs.values():
        assert np.isfinite(run.x).all() and np.abs(run.x).max() < 1e3
        assert np.isfinite(run.u).all() and np.isfinite(run.v_norm).all()

"""Symbolic core: derivation of s', (15), (22), and the generated numba/casadi code."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from fvsafc.codegen import casadi_export, printer
from fvsafc.control import laws as control_law
from fvsafc.derive import symbolic
from fvsafc.derive.symbolic import e, edot, s


def test_derived_law_is_the_papers_15_and_closed_loop_22():
    der = symbolic.derive_control_law()
    assert sp.expand(der.u - symbolic.paper_control_law()) == 0
    assert symbolic.equal_in_all_cases(der.closed_loop, symbolic.paper_closed_loop())
    assert symbolic.equal_in_all_cases(der.sdot, symbolic.paper_sdot())


def test_case_check_detects_a_wrong_formula():
    wrong = symbolic.paper_control_law() + symbolic.sig(edot, 2 - symbolic.mu2) / 1000
    assert not symbolic.equal_in_all_cases(symbolic.derive_control_law().u, wrong)
    # |e'| in place of sig(e') is wrong for e' < 0 only: the case split must see it.
    flipped = symbolic.paper_control_law().subs(sp.sign(edot), 1)
    assert not symbolic.equal_in_all_cases(symbolic.derive_control_law().u, flipped)


def test_linear_surface_law_is_the_textbook_one():
    der = symbolic.derive_control_law("linear", "saturation")
    c, K, Phi = symbolic.c_lin, symbolic.K, symbolic.Phi
    expected = (-symbolic.fhat - symbolic.ghat + symbolic.xdd - c * edot
                - K * symbolic.sat(s / Phi))
    assert sp.simplify(der.u - expected) == 0


def test_adaptive_jacobian_matches_27():
    diff = symbolic.adaptive_law_jacobian() - symbolic.paper_adaptive_jacobian()
    assert symbolic.equal_in_all_cases(diff, sp.Integer(0)) or sp.simplify(diff) == 0


def test_unknown_surface_or_reaching_law_is_rejected():
    with pytest.raises(ValueError, match="surface must be one of"):
        symbolic.derive_control_law("spiral", "two_power")
    with pytest.raises(ValueError, match="reaching must be one of"):
        symbolic.derive_control_law("linear", "teleport")


# Strategies over the admissible set of (2), (15): one range per parameter symbol, so a law
# added to REACHING_LAWS (or a surface to SURFACES) is drawn from its own symbols.
state_st = st.floats(-3.0, 3.0)
PARAM_RANGES = {
    symbolic.sigma1: (0.01, 2.0), symbolic.sigma2: (0.005, 1.0), symbolic.mu2: (1.01, 1.99),
    symbolic.beta: (0.1, 5.0), symbolic.gamma_tsm: (0.1, 0.99), symbolic.c_lin: (0.1, 20.0),
    symbolic.k1: (0.1, 300.0), symbolic.k2: (0.1, 300.0), symbolic.omega1: (1.01, 2.99),
    symbolic.omega2: (0.01, 0.99), symbolic.k_lin: (0.1, 300.0), symbolic.K: (0.1, 300.0),
    symbolic.Phi: (0.001, 1.0),
}


def pair_params(pair) -> tuple[sp.Symbol, ...]:
    """Parameter symbols of a pair's surface, then of its reaching law."""
    return symbolic.SURFACES[pair[0]][1] + symbolic.REACHING_LAWS[pair[1]][1]


@st.composite
def law_point(draw, pair):
    vals = {e: draw(state_st), edot: draw(state_st), s: draw(state_st),
            symbolic.fhat: draw(st.floats(-5, 5)), symbolic.ghat: draw(st.floats(-5, 5)),
            symbolic.xdd: draw(st.floats(-5, 5))}
    if pair[0] == "terminal":
        # The classic terminal law carries |e|^(gamma - 1): singular at e = 0 (Remark 2's
        # contrast), so e is drawn away from 0.
        vals[e] = draw(st.floats(1e-3, 3.0)) * draw(st.sampled_from((1.0, -1.0)))
    for sym in pair_params(pair):
        if sym is not symbolic.mu1:
            vals[sym] = draw(st.floats(*PARAM_RANGES[sym]))
    if symbolic.mu1 in pair_params(pair):
        # (2) needs mu1 > mu2.
        vals[symbolic.mu1] = vals[symbolic.mu2] + draw(st.floats(0.01, 1.0))
    return vals


@pytest.mark.parametrize("pair", control_law.PAIRS)
def test_every_parameter_of_every_pair_has_a_range(pair):
    """A law added with a symbol of its own needs a range here (the check names it)."""
    missing = [sym.name for sym in pair_params(pair)
               if sym is not symbolic.mu1 and sym not in PARAM_RANGES]
    assert not missing, f"{pair}: give {missing} a range in PARAM_RANGES"
    assert set(pair_params(pair)) == set(control_law.law_arguments(*pair)[6:])


@pytest.mark.parametrize("pair", control_law.PAIRS)
def test_compiled_law_equals_sympy_to_1e12(pair):
    fn = control_law.law_function(*pair)
    args = control_law.law_arguments(*pair)
    exact = symbolic.derive_control_law(*pair).u

    @given(law_point(pair))
    def check(vals):
        with mpmath.workdps(30):
            ref = float(exact.subs(vals).evalf(30))
        got = fn(*[float(vals[a]) for a in args])
        assert abs(got - ref) <= 1e-12 * max(1.0, abs(ref))

    check()


@pytest.mark.parametrize("pair", control_law.PAIRS)
def test_compiled_step_and_its_dispatch_equal_sympy_to_1e12(pair):
    """The loop's one-pass (s, u), shared powers and all, is the derivation's (2) and (15)."""
    deriv = symbolic.derive_control_law(*pair)
    mod = control_law.law_module()
    step = getattr(mod, f"step_{pair[0]}_{pair[1]}")
    code = control_law.LAW_IDS[pair]
    n_s = len(symbolic.SURFACES[pair[0]][1])

    @given(law_point(pair))
    def check(vals):
        with mpmath.workdps(30):
            s_ref = float(deriv.s.subs(vals).evalf(30))
            u_ref = float(deriv.u.subs({**vals, s: deriv.s.subs(vals)}).evalf(30))
        args = [float(vals[a]) for a in deriv.step_inputs]
        params = np.array(args[5:])
        for s_got, u_got in (step(*args),
                             mod.law_dispatch(code, *args[:5], params[:n_s], params[n_s:])):
            assert abs(s_got - s_ref) <= 1e-12 * max(1.0, abs(s_ref))
            assert abs(u_got - u_ref) <= 1e-12 * max(1.0, abs(u_ref))

    check()


def test_compiled_law_is_finite_at_the_switching_set():
    fn = control_law.law_function()
    params = (0.5, 0.01, 1.2, 1.1, 170.0, 60.0, 1.1, 0.3)
    step = control_law.law_module().step_fast_terminal_two_power
    for z in [(0.0, 0.0, 0.0), (0.0, 1e-300, 0.0), (-1e-300, 0.0, 1e-300), (5e-324, -5e-324, 0)]:
        assert np.isfinite(fn(*z, 0.0, 0.0, 0.0, *params))
        assert np.all(np.isfinite(step(*z[:2], 0.0, 0.0, 0.0, *params)))


def test_casadi_law_equals_numba_law():
    F = control_law.casadi_law()
    fn = control_law.law_function()
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = [*rng.uniform(-2, 2, 6), 0.5, 0.01, 1.2, 1.1, 170.0, 60.0, 1.1, 0.3]
        assert abs(float(F(*x, 0.0)[1]) - fn(*x)) <= 1e-12 * max(1.0, abs(fn(*x)))


def test_generated_source_is_inspectable():
    import inspect

    mod = control_law.law_module()
    src = inspect.getsource(mod.u_fast_terminal_two_power.py_func)
    assert "def u_fast_terminal_two_power" in src
    assert "Control law (fast_terminal, two_power)" in mod.u_fast_terminal_two_power.__doc__


def test_function_source_rejects_unbound_symbols():
    x, y = sp.symbols("x y")
    with pytest.raises(ValueError, match="no inputs"):
        printer.function_source("f", [("x", x)], x + y)


def test_to_casadi_refuses_unknown_nodes():
    x = sp.Symbol("x")
    with pytest.raises(NotImplementedError, match="no casadi translation"):
        casadi_export.to_casadi(sp.gamma(x), {x: 1.0})

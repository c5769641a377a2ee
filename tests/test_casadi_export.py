"""casadi translation: a number that is not finite, an input that is not a symbol or two inputs
of one name are refused by what they are; the law's casadi function is the derivation's."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

pytest.importorskip("casadi")

from fvsafc.codegen.casadi_export import casadi_function, to_casadi  # noqa: E402

X = sp.Symbol("x", real=True)


@pytest.mark.parametrize("expr, shown", [(sp.nan * X, "nan"), (sp.oo + X, "oo"),
                                         (X * sp.Float("inf"), "oo")])
def test_numbers_that_are_not_finite_are_refused(expr, shown):
    import casadi as ca

    with pytest.raises(ValueError, match=f"no finite value for the number {shown}"):
        to_casadi(expr, {X: ca.SX.sym("x")})


def test_inputs_must_be_distinct_symbols():
    with pytest.raises(TypeError, match=r"inputs must be sympy symbols, got Add x \+ 1"):
        casadi_function("f", [X + 1], {"y": X})
    with pytest.raises(ValueError, match=r"inputs must have distinct names, got \['x'\]"):
        casadi_function("f", [X, sp.Symbol("x")], {"y": X})


def test_the_casadi_law_is_the_derived_law_at_sampled_points():
    from fvsafc.control.laws import casadi_law, law_arguments
    from fvsafc.derive.symbolic import derive_control_law

    fun = casadi_law()
    deriv = derive_control_law()
    args = law_arguments("fast_terminal", "two_power")
    u = sp.lambdify(args, deriv.u, "numpy")
    rng = np.random.default_rng(0)
    gains = (0.06, 0.01, 1.4, 1.3, 230.0, 185.0, 1.1, 0.4)
    for e, edot, fh, gh, xdd in rng.normal(size=(50, 5)) * [1, 1, 2, 2, 2]:
        s = e + 0.06 * abs(e) ** 1.4 * np.sign(e) + 0.01 * abs(edot) ** 1.3 * np.sign(edot)
        out = fun(e, edot, s, fh, gh, xdd, *gains, 0.0)
        assert float(out[0]) == pytest.approx(s, rel=1e-14, abs=1e-15)
        assert float(out[1]) == pytest.approx(u(e, edot, s, fh, gh, xdd, *gains), rel=1e-13)

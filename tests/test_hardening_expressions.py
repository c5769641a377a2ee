"""Hardening of the expression grammar (issue #13): sizes bounded before sympy computes,
constant subexpressions real-valued, ASCII numbers only, no sympy names, smooth references."""

from __future__ import annotations

import time

import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.experiment import ExperimentError, parse_experiment
from fvsafc.experiments.expressions import ExpressionError, parse_expression
from fvsafc.model.plant import state, t
from fvsafc.simulation.setup import check_smooth_reference, reference_table

SYMS = {s.name: s for s in (*state(2), t)}


def P(text: str) -> sp.Expr:
    return parse_expression(text, SYMS, where="w")


@pytest.mark.parametrize("text, fragments", [
    ("1e999999999*x1", ["numeric literal beyond 1e+-308", "'1e999999999'"]),
    ("1e-999999999*x1", ["numeric literal beyond 1e+-308"]),
    ("1e400", ["numeric literal beyond"]),
    ("1" * 5000, ["numeric literal with 5000 digits, more than 300"]),
    ("0." + "1" * 5000 + "*x1", ["numeric literal with 5001 digits"]),
    ("((9^999)^999)^999", ["constant subexpression '9^999' is too large", "float range"]),
    ("((x1 - x1 + 9)^999)^999", ["is too large"]),
    ("exp(exp(exp(1000)))", ["constant subexpression 'exp(1000)' is too large"]),
    ("cosh(800)*x1", ["'cosh(800)' is too large"]),
    ("9e308", ["'9e308' is too large"]),
    ("(1e300)^2", ["'(1e300)^2' is too large"]),
    ("1e-300*1e-300*1e-300*1e-300*1e-300", ["more than 4096 bits"]),
])
def test_huge_numbers_refused_fast(text, fragments):
    start = time.perf_counter()
    with pytest.raises(ExpressionError) as info:
        P(text)
    assert time.perf_counter() - start < 2.0
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 600
    for fragment in fragments:
        assert fragment in msg, msg


@pytest.mark.parametrize("text, sub", [
    ("sqrt(-1)", "sqrt(-1)"), ("log(-1)", "log(-1)"), ("(-8)^(1/3)", "(-8)^(1/3)"),
    ("asin(2)", "asin(2)"), ("acos(-1.5)*x1", "acos(-1.5)"), ("x1 + (-1)^0.5", "(-1)^0.5"),
    ("sqrt(x1 - x1 - 4)", "sqrt(x1 - x1 - 4)"),
])
def test_constants_not_real_refused(text, sub):
    with pytest.raises(ExpressionError, match="not real-valued") as info:
        P(text)
    assert repr(sub) in str(info.value)


@pytest.mark.parametrize("text, expected", [
    ("1e308", sp.Integer(10) ** 308), ("(-2)^3", sp.Integer(-8)), ("(-8)^2*x1", 64 * SYMS["x1"]),
    ("sqrt(4)", sp.Integer(2)), ("log(1)", sp.Integer(0)), ("asin(1)", sp.pi / 2),
    ("sqrt(x1)", sp.sqrt(SYMS["x1"])), ("1e-300*x1", SYMS["x1"] / sp.Integer(10) ** 300),
])
def test_valid_constants_kept(text, expected):
    assert P(text) == expected


@pytest.mark.parametrize("text", ["\u0663", "\u0663*x1", "x1 + \u0661.5", "\uff11"])
def test_unicode_digits_are_not_numbers(text):
    with pytest.raises(ExpressionError, match="unexpected character"):
        P(text)


@pytest.mark.parametrize("name", ["I", "E", "oo", "zoo", "nan", "Symbol", "__import__",
                                  "sympy", "inf", "exp"])
def test_sympy_names_stay_unknown(name):
    with pytest.raises(ExpressionError, match="unknown name|needs arguments"):
        P(f"{name} + x1")


@pytest.mark.parametrize("text, name", [
    ("abs(t - 0.5)", "abs"), ("step(t - 1)", "step"), ("sign(sin(t))", "sign"),
    ("max(t, 1)", "max"), ("min(sin(t), 0.5)", "min"),
])
def test_non_smooth_reference_refused(text, name):
    ref = parse_expression(text, {"t": t}, where="r")
    with pytest.raises(ParameterError, match=f"must be smooth, it uses {name}.*xd''"):
        check_smooth_reference(ref, "r")
    # The simulator refuses it too (not a NameError: DiracDelta from lambdify).
    class C:
        reference = ref
    with pytest.raises(ParameterError, match="must be smooth"):
        reference_table([C()], 10, 1e-3)


def test_non_smooth_reference_refused_at_load():
    text = '''
[plant]
example = "example1"
[controller]
reference = ["abs(t - 0.5)", "sin(t)"]
[simulation]
t_final = 0.1
'''
    with pytest.raises(ExperimentError) as info:
        parse_experiment(text, "x.toml")
    msg = str(info.value)
    assert msg.startswith("x.toml: controller.reference[0] (loop 1): 'abs(t - 0.5)'")
    assert "smooth" in msg and "(15)" in msg


def test_smooth_reference_kept():
    check_smooth_reference(parse_expression("abs(2)*sin(t) + max(1, 2)", {"t": t}), "r")

"""The whitelist expression grammar: parses to the sympy tree built directly, rejects the rest
with where/why/column, and never evaluates text."""

from __future__ import annotations

import builtins
import sys

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from fvsafc.experiments.expressions import ExpressionError, parse_expression
from fvsafc.model.plant import delayed, state, t

X1, X1D, X2, X2D = state(2)
A1 = sp.Symbol("a1", real=True)
SYMS = {s.name: s for s in (*state(2), *delayed(2), t, A1)}


def P(text: str) -> sp.Expr:
    return parse_expression(text, SYMS, where="test.toml: plant.f[0]")


@pytest.mark.parametrize("text, expected", [
    ("0.7*cos(t) + 2", sp.Rational(7, 10) * sp.cos(t) + 2),
    ("a1*sin(x1)*x2dot", A1 * sp.sin(X1) * X2D),
    ("-x1^2", -(X1 ** 2)),                       # unary minus binds looser than ^
    ("2^3^2", sp.Integer(512)),                  # ^ is right-associative
    ("x1^-2", X1 ** -2),
    ("x1**2", X1 ** 2),
    ("x1/x2/t", X1 / X2 / t),                    # / is left-associative
    ("x1-x2-t", X1 - X2 - t),
    ("1e-3*t + .5", t / 1000 + sp.Rational(1, 2)),
    ("exp(-0.5*t^2)", sp.exp(-t ** 2 / 2)),
    ("abs(x1) + sign(x1dot) + sqrt(t) + tanh(x2)", sp.Abs(X1) + sp.sign(X1D) + sp.sqrt(t)
     + sp.tanh(X2)),
    ("atan2(x1, x2) + max(x1, t) - min(t, 1)", sp.atan2(X1, X2) + sp.Max(X1, t) - sp.Min(t, 1)),
    ("2*step(t - 5)", 2 * sp.Piecewise((1, t - 5 >= 0), (0, True))),
    ("pi*x1_tau", sp.pi * SYMS["x1_tau"]),
    ("  ( x1 )  ", X1),
])
def test_parses_to_the_direct_tree(text, expected):
    assert sp.simplify(P(text) - expected) == 0
    assert P(text) == expected


def test_numbers_are_exact_rationals():
    assert P("0.1") == sp.Rational(1, 10)
    assert P("2.5e2") == sp.Integer(250)
    assert P("3") == sp.Integer(3)


@pytest.mark.parametrize("text, fragments", [
    ("__import__('os').system('true')", ["unexpected character \"'\"", "column 12"]),
    ("x1 +", ["expected a number", "end of text"]),
    ("sin x1", ["needs arguments in parentheses", "'sin'"]),
    ("foo(x1)", ["unknown function 'foo'", "column 1"]),
    ("x3 + 1", ["unknown name 'x3'", "allowed:"]),
    ("1/0", ["not finite"]),
    ("x1; x2", ["unexpected character ';'", "column 3"]),
    ("sin(x1, x2)", ["sin takes 1 argument(s), got 2"]),
    ("", ["empty expression"]),
    ("x1 if t else 2", ["expected an operator or the end", "'if'"]),
    ("lambda: 1", ["unexpected character ':'"]),
    ("((x1)", ["expected ')'"]),
    ("x1 x2", ["expected an operator", "'x2'"]),
    ("x1.real", ["unexpected character '.'", "column 3"]),
    ("10^10^10", ["numeric exponent"]),
    ("(" * 200 + "x1" + ")" * 200, ["nesting deeper"]),
    ("x1 @ x2", ["unexpected character '@'"]),
])
def test_rejects_with_where_reason_and_position(text, fragments):
    with pytest.raises(ExpressionError) as info:
        P(text)
    msg = str(info.value)
    assert msg.startswith("test.toml: plant.f[0]: ")
    for fragment in fragments:
        assert fragment in msg, msg


def test_non_string_rejected():
    with pytest.raises(ExpressionError, match="must be a string, got int"):
        parse_expression(3, SYMS, where="w")


def test_never_evaluates_text(monkeypatch):
    real = sys.modules["sympy.core.sympify"].sympify

    def forbidden(*a, **k):
        raise AssertionError("text was evaluated")

    def no_text(a, *args, **kw):
        # sympy converts numbers internally; text must never reach it.
        if isinstance(a, str):
            raise AssertionError(f"sympify of text {a!r}")
        return real(a, *args, **kw)

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    monkeypatch.setattr(sp, "sympify", no_text)
    monkeypatch.setattr(sys.modules["sympy.core.sympify"], "sympify", no_text)
    assert P("a1*sin(x1)*x2dot + 0.5*exp(-t)") == A1 * sp.sin(X1) * X2D + sp.exp(-t) / 2


# --------------------------------------------------------------------------- property
_leaves = st.sampled_from([("x1", X1), ("x2dot", X2D), ("t", t), ("a1", A1), ("2", sp.Integer(2)),
                           ("0.5", sp.Rational(1, 2))])


def _combine(children):
    unary = st.tuples(st.sampled_from(["sin", "cos", "exp", "tanh", "-"]), children).map(
        lambda p: (f"{p[0]}({p[1][0]})", {"sin": sp.sin, "cos": sp.cos, "exp": sp.exp,
                                          "tanh": sp.tanh, "-": lambda e: -e}[p[0]](p[1][1])))
    ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
           "/": lambda a, b: a / b}
    binary = st.tuples(children, st.sampled_from(list(ops)), children).map(
        lambda p: (f"({p[0][0]}) {p[1]} ({p[2][0]})", ops[p[1]](p[0][1], p[2][1])))
    power = st.tuples(children, st.integers(-3, 3)).map(
        lambda p: (f"({p[0][0]})^({p[1]})", p[0][1] ** p[1]))
    return unary | binary | power


@given(st.recursive(_leaves, _combine, max_leaves=12))
def test_printed_tree_parses_back_to_itself(pair):
    text, expected = pair
    try:
        got = P(text)
    except ExpressionError as exc:
        # Only a genuine 1/0 may be refused.
        assert "not finite" in str(exc)
        return
    assert got == expected

"""A step is written back as the grammar's own ``step(...)`` (validate, report and show print
the expressions this way), not as ``1*step(...)``; the text reads back to the same function."""

from __future__ import annotations

import sympy as sp

from fvsafc.experiments.expressions import parse_expression
from fvsafc.experiments.subject import expression_text

T = sp.Symbol("t", real=True)


def _same(a, b):
    return all(abs(float(a.subs(T, v)) - float(b.subs(T, v))) < 1e-12 for v in (0.5, 1.5, 2.5))


def test_a_step_reads_as_written():
    for text, shown in [("0.1*step(t - 2)", "step(-2 + t)/10"), ("-step(t-1)", "-step(-1 + t)"),
                        ("sin(t)*step(t-1)", "step(-1 + t)*sin(t)")]:
        expr = parse_expression(text, {"t": T})
        assert expression_text(expr) == shown
        assert _same(parse_expression(shown, {"t": T}), expr)


def test_a_power_of_a_scaled_step_reads_back():
    expr = parse_expression("0.1*(2*step(t-1))^t", {"t": T})
    text = expression_text(expr)
    assert text == "(2*step(-1 + t))**t/10", text
    assert _same(parse_expression(text, {"t": T}), expr)

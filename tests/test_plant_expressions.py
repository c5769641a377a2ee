"""A plant's f, g, d and tau must be expressions: None, a truth value or a relation is refused
by its place when the plant is built, not by an AttributeError deep in a run; a coefficient
may not take the name of a state or of t (symbols are matched by name)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant, delayed, state, t

X1, X1DOT = state(1)
X1_TAU, _ = delayed(1)


def _plant(**kw):
    args = dict(name="one", f=(-X1 - X1DOT,), g=(0.2 * X1_TAU,), tau=(sp.Rational(1, 5),),
                x0=(0.1, 0.0))
    return Plant(**{**args, **kw})


@pytest.mark.parametrize("field, value, shown", [
    ("tau", None, "NoneType None"),
    ("tau", True, "bool True"),
    ("f", np.bool_(False), "bool"),
    ("f", X1 > 0, "StrictGreaterThan x1 > 0"),
    ("g", sp.true, "BooleanTrue True"),
    ("d", sp.Eq(t, 1), r"Equality Eq\(t, 1\)"),
    ("f", "x1 > 0", "str 'x1 > 0'"),
])
def test_non_expressions_are_refused_by_their_place(field, value, shown):
    with pytest.raises(ParameterError, match=rf"{field}\[0\] must be a sympy expression, got "
                                             rf"{shown}"):
        _plant(**{field: (value,)})


def test_numbers_and_text_expressions_still_accepted():
    p = _plant(f=("-x1 - x1dot",), g=(0,), tau=(1,), d=(0.5,))
    assert str(p.f[0]) == "-x1 - x1dot" and p.g[0] == 0 and p.tau[0] == 1 and p.d[0] == 0.5


@pytest.mark.parametrize("name", ["x1", "x1dot_tau", "t"])
def test_a_coefficient_may_not_take_a_state_or_time_name(name):
    with pytest.raises(ParameterError, match=rf"coefficient names must differ from the state, "
                                             rf"delayed-state and time symbols .*got {name}$"):
        _plant(coefficients={name: 2.0})
    # Another loop's state name is free on a one-loop plant, as any other name.
    assert _plant(coefficients={"x2": 2.0, "lam": 1.0}).coefficients == {"x2": 2.0, "lam": 1.0}

"""The continuity check of a file takes seconds, not minutes, whatever sympy makes of it.

``fvsafc validate`` on a disturbance ``1/(sin(t)^7 + cos(3*t)^5 - 0.3)`` ran for minutes:
sympy's ``continuous_domain`` tried to solve the denominator. Sign changes of what must not
vanish are now found on the grid first, and sympy has a bounded time per expression.
"""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest
import sympy as sp
from conftest import one_loop_file  # noqa: E402
from scipy.optimize import brentq

from fvsafc.experiments import continuity
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment
from fvsafc.model.plant import t

R = sp.Rational


def _file(d: str) -> str:
    return one_loop_file(d=d)


def test_a_pole_sympy_cannot_solve_in_time_is_found_in_seconds():
    start = time.perf_counter()
    with pytest.raises(ExperimentError, match=r"plant\.d\[0\]: .* not continuous at t = "):
        parse_experiment(_file("1/(sin(t)^7 + cos(3*t)^5 - 0.3)"), "p.toml")
    assert time.perf_counter() - start < 15.0


def test_the_break_is_the_first_root_to_the_grid():
    h = lambda x: np.sin(x) ** 7 + np.cos(3 * x) ** 5 - 0.3  # noqa: E731
    root = brentq(h, 0.0, 0.5)
    start = time.perf_counter()
    at = continuity.first_break(1 / (sp.sin(t) ** 7 + sp.cos(3 * t) ** 5 - R(3, 10)), 3.0, 6001)
    assert time.perf_counter() - start < 3 * continuity.SYMPY_SECONDS + 2.0
    assert at == pytest.approx(root, abs=5e-4) and at <= root


def test_a_continuous_function_sympy_is_slow_on_passes_within_the_limit():
    start = time.perf_counter()
    expr = 1 / (sp.sin(t) ** 7 + sp.cos(3 * t) ** 5 + R(5, 2) + R(1, 7))
    assert continuity.first_break(expr, 3.0, 6001) is None
    assert time.perf_counter() - start < 3 * continuity.SYMPY_SECONDS + 2.0
    # The limit leaves no timer and no handler behind.
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0
    assert signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, signal.default_int_handler,
                                                None)

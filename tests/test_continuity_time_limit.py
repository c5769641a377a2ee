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


def _stubborn(swallow):
    """A ``continuous_domain`` that runs for 8 s, catching exceptions as ``swallow`` says
    (sympy catches ``Exception`` in places); it returns the run: continuous."""
    def domain(expr, symbol, run):
        caught = 0
        end = time.perf_counter() + 8.0
        while time.perf_counter() < end:
            try:
                sum(range(1000))
            except Exception:
                caught += 1
            except BaseException:
                if swallow == "once" and caught == 0:
                    caught += 1
                    continue
                raise
        return run
    return domain


@pytest.mark.parametrize("swallow", ["exceptions", "once"])
def test_a_limit_the_analysis_catches_still_ends_it(monkeypatch, swallow):
    # The limit once derived from Exception and fired once: sympy's solver swallowed it in CI
    # and the check ran for more than an hour.
    monkeypatch.setattr(continuity, "continuous_domain", _stubborn(swallow))
    monkeypatch.setattr(continuity, "SYMPY_SECONDS", 0.2)
    start = time.perf_counter()
    assert continuity._sympy_break(1 / (t - 5), sp.Interval(0, 3), np.linspace(0, 3, 31)) is None
    assert time.perf_counter() - start < 2.0
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)

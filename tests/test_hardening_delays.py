"""Hardening of the delays (issue #13): tau(t) < 0 and d tau/dt >= 1 are refused before the
run, naming the time; a delay below the step stays DelayTooShort."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import open_loop
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation.result import DelayTooShort
from fvsafc.simulation.simulator import simulate, simulate_batch


def _plant(tau) -> Plant:
    x1, x1dot = state(1)
    return Plant("p", f=(-x1 - x1dot,), g=(0.1 * delayed(1)[0],), tau=(tau,), x0=(0.1, 0.0))


def _both(plant, t_final=1.0, **kw):
    """Run ``simulate`` and ``simulate_batch``; return the two errors."""
    out = []
    with pytest.raises(ParameterError) as a:
        simulate(plant, [open_loop()], t_final, **kw)
    out.append(a.value)
    with pytest.raises(ParameterError) as b:
        simulate_batch(plant, [open_loop()], np.zeros((1, 2)), np.zeros((1, 1, 2, 1)), t_final,
                       **kw)
    out.append(b.value)
    return out


def test_negative_delay_refused_with_its_time():
    for err in _both(_plant(sp.Rational(1, 10) - t)):
        assert not isinstance(err, DelayTooShort)
        msg = str(err)
        assert "delay tau_1(t) must be >= 0" in msg and "at t = 0.1" in msg, msg
        assert "substeps" not in msg


def test_delay_growing_as_fast_as_time_refused():
    # tau = 0.1 + 2 (t - 0.5) for t > 0.5: t - tau(t) runs backwards from t = 0.5.
    tau = sp.Rational(1, 10) + sp.Piecewise((2 * (t - sp.Rational(1, 2)), t > sp.Rational(1, 2)),
                                            (0, True))
    for err in _both(_plant(tau)):
        msg = str(err)
        assert "d tau/dt < 1" in msg and "got d tau/dt = 2" in msg and "at t = 0.5" in msg, msg


def test_delay_with_unit_rate_refused():
    (err, _) = _both(_plant(t + sp.Rational(1, 10)))
    assert "got d tau/dt = 1 at t = 0 s" in str(err)


def test_admissible_delays_still_run():
    assert simulate(_plant(sp.Rational(7, 10) * sp.cos(t) + 2), [open_loop()], 0.5).success
    # Rate just below one: the delayed time still advances.
    assert simulate(_plant(sp.Rational(1, 10) + sp.Rational(9, 10) * t), [open_loop()], 0.5).success


def test_delay_below_the_step_stays_delay_too_short():
    # tau = 0 is a delay-free loop (an ordinary ODE term); 0 < tau < h somewhere is refused.
    with pytest.raises(DelayTooShort, match="must be >= the integration step"):
        simulate(_plant(sp.Rational(1, 4000) * (1 + sp.sin(t))), [open_loop()], 0.1)
    # Positive but short: more substeps help, and the message says how far.
    with pytest.raises(DelayTooShort, match=r"got min 0.0005 at t = 0 \(use more substeps: "
                                            r"h <= 0.0005 s\)"):
        simulate(_plant(sp.Rational(1, 2000) * (1 + t)), [open_loop()], 0.1)
    # Reaching 0 (sin^2 at t = 0): no number of substeps helps, which it had advised.
    with pytest.raises(DelayTooShort, match=r"got min 0 at t = 0 \(a delay that reaches 0 "
                                            r"cannot be looked up"):
        simulate(_plant(sp.sin(t) ** 2 / 10), [open_loop()], 0.1)


@pytest.mark.parametrize("tau, free", [
    (sp.Integer(0), True),
    (sp.sin(t) ** 2 + sp.cos(t) ** 2 - 1, True),        # zero, though not syntactically
    (sp.Float(0.1) + 0.05 * sp.sin(t), False),
    (1e-12 * (1 + sp.sin(t) ** 2), False),               # tiny at every probe: simplify decides
    (sp.Piecewise((0, t < 100), (0.1, True)), False),    # zero at every probe time, not after
])
def test_delay_free_loops_are_found_exactly(tau, free):
    # The delay-free form replaces x(t - tau) by x(t): a nonzero delay taken for zero would
    # silently change the plant, a zero one taken for nonzero only costs the history.
    assert _plant(tau).delay_free == (free,)


def test_a_negative_delay_names_its_minimum_too():
    # tau = 0.01 - 0.02 sin(t) first dips below 0 by 7e-6 at t = 0.524 s, which read as a
    # rounding matter; it goes down to -0.01 at t = pi/2.
    for err in _both(_plant(sp.Rational(1, 100) - sp.sin(t) / 50), t_final=3.0):
        msg = str(err)
        assert "at t = 0.524 s" in msg and "(min -0.01 at t = 1.571 s)" in msg, msg


def test_a_delay_that_jumps_up_is_named_a_jump_not_a_rate():
    # A step up rises within one sample: its "d tau/dt = 40" was the rise over the sample
    # spacing, a number of the grid and not of the delay.
    tau = sp.Rational(1, 20) + sp.Rational(1, 50) * sp.Heaviside(t - 1)
    for err in _both(_plant(tau), t_final=2.0):
        msg = str(err)
        # Heaviside(0) = 1/2: the sample at t = 1 holds half the jump.
        assert "d tau/dt < 1" in msg and "got a jump up of 0.01 s between t = " in msg, msg
        assert "unbounded" in msg and "d tau/dt = 20" not in msg
    # A continuous delay rising as fast keeps its rate (the test above: d tau/dt = 2).
    steep = sp.Rational(1, 20) + 20 * sp.Max(0, t - 1)
    for err in _both(_plant(steep), t_final=2.0):
        assert "got d tau/dt = 20 at t = 1 s" in str(err), str(err)


def test_a_delay_far_below_the_step_is_advised_to_be_zero():
    for err in _both(_plant(sp.Float(1e-12))):
        assert isinstance(err, DelayTooShort)
        msg = str(err)
        assert "1e+09 substeps" in msg and "tau = 0 runs the loop without delay" in msg, msg
    # A delay a few substeps resolve keeps the plain advice.
    (err, _) = _both(_plant(sp.Float(2.5e-4)))
    assert str(err).endswith("(use more substeps: h <= 0.00025 s)")

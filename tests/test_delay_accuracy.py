"""Accuracy of the delay integration: exact method-of-steps solutions and an independent solver.

x'' = -x(t - tau(t)) with constant history x(t) = x0 (t <= 0), x'(0) = v0, run open loop.
Method of steps gives the exact solution as piecewise polynomials, built here with sympy:
- constant delay tau = 1 (breakpoints on the grid);
- time-varying delay tau(t) = 1 + t/2, so t - tau(t) = t/2 - 1 and the delayed argument falls
  between nodes (the Hermite interpolation is exercised).
The fitted order of the error at the final time must be close to four (RK4 + cubic Hermite).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.control.controller import open_loop
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation.simulator import DelayLookupFailed, DelayTooShort, simulate, simulate_batch

X0, V0 = 0.7, -0.3
x1, x1dot = state(1)
x1_tau, _ = delayed(1)


def method_of_steps(lag, pieces: list[tuple[float, float]]):
    """Exact solution of x'' = -x(lag(t)) on consecutive intervals; lag maps t to t - tau(t)."""

    x_prev, v_prev = sp.Float(X0), sp.Float(V0)
    s = sp.Symbol("s", real=True)
    funcs = []
    for a, b in pieces:
        # On [a, b] the delayed argument stays in one earlier piece: find it at the midpoint.
        mid = lag((a + b) / 2)
        src = X0 if mid <= 0 else next(f for (pa, pb, f) in funcs if pa <= mid <= pb)
        forcing = -(sp.Float(src) if not isinstance(src, sp.Expr) else src.subs(t, lag(t)))
        vel = v_prev + sp.integrate(forcing.subs(t, s), (s, a, t))
        pos = x_prev + sp.integrate(vel.subs(t, s), (s, a, t))
        funcs.append((a, b, sp.expand(pos)))
        x_prev, v_prev = pos.subs(t, b), vel.subs(t, b)
    return funcs


def _plant(tau_expr) -> Plant:
    return Plant(name="dde", f=(sp.Integer(0),), g=(-x1_tau,), tau=(tau_expr,), x0=(X0, V0))


def _final_error(plant, exact_value, t_final, dt):
    res = simulate(plant, [open_loop()], t_final + dt, dt=dt)
    # x at t_final is the state recorded at the last control instant.
    return abs(res.x[-1, 0] - exact_value)


def _order(plant, exact_value, t_final, dts):
    errs = np.array([_final_error(plant, exact_value, t_final, dt) for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    return slope, errs


def test_constant_delay_matches_method_of_steps_with_order_four():
    pieces = method_of_steps(lambda tt: tt - 1, [(0, 1), (1, 2), (2, 3)])
    exact = float(pieces[-1][2].subs(t, 3))
    slope, errs = _order(_plant(sp.Integer(1)), exact, 3.0, [0.1, 0.05, 0.025, 0.0125])
    assert errs[-1] < 1e-7
    assert 3.6 < slope < 4.6, (slope, errs)


def test_time_varying_delay_matches_method_of_steps_with_order_four():
    # t - tau(t) = t/2 - 1: history on [0, 2], then pieces of degree 4, 4 and 8; on [6, 8] the
    # delayed argument reads the quartic piece between nodes, so neither RK4 nor the cubic
    # Hermite interpolant is exact there.
    pieces = method_of_steps(lambda tt: tt / 2 - 1, [(0, 2), (2, 4), (4, 6), (6, 8)])
    exact = float(pieces[-1][2].subs(t, 8))
    slope, errs = _order(_plant(1 + t / 2), exact, 8.0, [0.1, 0.05, 0.025, 0.0125])
    assert errs[-1] < 1e-7
    assert 3.5 < slope < 4.6, (slope, errs)


def test_substeps_refine_like_a_smaller_step():
    # Up to t = 3 the solution has degree 6, so RK4 is not exact; 4 substeps ~ 4^4 smaller.
    pieces = method_of_steps(lambda tt: tt - 1, [(0, 1), (1, 2), (2, 3)])
    exact = float(pieces[-1][2].subs(t, 3))
    plant = _plant(sp.Integer(1))
    coarse = simulate(plant, [open_loop()], 3.1, dt=0.1, substeps=1).x[-1, 0]
    fine = simulate(plant, [open_loop()], 3.1, dt=0.1, substeps=4).x[-1, 0]
    assert abs(fine - exact) < abs(coarse - exact) / 50


def test_delay_shorter_than_step_is_rejected():
    with pytest.raises(DelayTooShort, match="must be >= the integration step"):
        simulate(_plant(sp.Rational(1, 2000)), [open_loop()], 1.0, dt=1e-3)


def test_a_failed_delay_lookup_is_its_own_status_not_a_divergence():
    """A delay of exactly one step: the last RK4 stage asks for the newest node, and the query
    time carries rounding that grows with t, until it falls past the node's snap tolerance
    (at t = 8.008 s here). The run stops there with "delay_lookup_failed"."""
    plant = _plant(sp.Rational(1, 1000))
    res = simulate(plant, [open_loop()], 10.0, dt=1e-3)
    assert (res.success, res.status) == (False, "delay_lookup_failed")
    assert res.message == ("delay lookup failed at t = 8.0080 s: loop 1, delayed state "
                           "x(t - tau_1(t)) queried at 8.007 s is outside the stored history "
                           "(control step 8007)")
    # The failing lookup is in the step from t_k = 8.007 s, after that sample was taken.
    assert res.t.shape == (8008,) and res.t[-1] == pytest.approx(8.007)
    assert np.all(np.isfinite(res.x)) and res.metrics is None
    with pytest.raises(DelayLookupFailed, match="delay lookup failed at t = 8.0080 s") as info:
        simulate(plant, [open_loop()], 10.0, dt=1e-3, throw=True)
    # Also a DelayTooShort, as this failure was reported before it had a status.
    assert isinstance(info.value, DelayTooShort) and info.value.loop == 0
    batch = simulate_batch(plant, [open_loop()], np.array([[X0, V0], [0.0, 0.0]]),
                           np.zeros((2, 1, 2, 1)), 10.0, dt=1e-3)
    assert batch.status.tolist() == ["delay_lookup_failed"] * 2
    assert not batch.diverged.any() and batch.message[0] == res.message
    assert batch.fail_step.tolist() == [8007, 8007]


def test_user_history_is_used_for_t_le_0():
    # With history x(t) = X0 + V0 t (consistent with x'(0) = V0), x'' = -x(t-1) on [0, 1]
    # gives x = X0 + V0 t - (X0 - V0) t^2/2 - V0 t^3/6.
    hist = lambda times: np.column_stack([X0 + V0 * times, np.full_like(times, V0)])  # noqa: E731
    res = simulate(_plant(sp.Integer(1)), [open_loop()], 1.0 + 0.01, dt=0.01, history=hist)
    tt = 1.0
    exact = X0 + V0 * tt - (X0 - V0) * tt ** 2 / 2 - V0 * tt ** 3 / 6
    assert abs(res.x[-1, 0] - exact) < 1e-9


def test_agrees_with_jitcdde_on_a_smooth_delayed_closed_loop():
    """An independent adaptive DDE solver (jitcdde, tolerances 1e-11) on
    x'' = -x - 0.5 x' + 0.4 sin(x(t - tau(t))) + u, tau = 0.5 + sin(t)/5, with the linear feedback
    u = xd'' - c e' - k (e' + c e) applied continuously. Our run holds u over each control period
    (ZOH), so the difference must be small and fall like dt (first order).

    (ddeint was tried first: its own error on this loop is about 1e-3, too coarse for an oracle.)
    """
    jitcdde_mod = pytest.importorskip("jitcdde")
    import symengine as se

    from fvsafc.control.controller import LoopController

    jt, y = jitcdde_mod.t, jitcdde_mod.y
    c, k = 1.0, 1.5
    e = y(0) - 0.5 * se.sin(jt)
    ed = y(1) - 0.5 * se.cos(jt)
    u = -0.5 * se.sin(jt) - c * ed - k * (ed + c * e)
    rhs = [y(1), -y(0) - 0.5 * y(1) + 0.4 * se.sin(y(0, jt - (0.5 + se.sin(jt) / 5))) + u]
    dde = jitcdde_mod.jitcdde(rhs, max_delay=0.7, verbose=False)
    dde.constant_past([0.8, 0.0], time=0.0)
    dde.set_integration_parameters(atol=1e-11, rtol=1e-11, first_step=1e-4, max_step=1e-2)
    dde.integrate_blindly(0.7, 1e-4)
    checkpoints = np.arange(1.0, 4.01, 0.5)
    ref_sol = np.array([dde.integrate(T) for T in checkpoints])

    tau = sp.Rational(1, 2) + sp.sin(t) / 5
    plant = Plant(name="smooth", f=(-x1 - x1dot / 2,), g=(sp.Rational(2, 5) * sp.sin(x1_tau),),
                  tau=(tau,), x0=(0.8, 0.0))
    # The linear-linear pair: s = e' + c e, u = xd'' - c e' - k s.
    ctrl = LoopController("lin", "linear", "linear", (c,), (k,), sp.sin(t) / 2)
    errors = []
    for dt in (1e-3, 1e-4):
        res = simulate(plant, [ctrl], 4.01, dt=dt)
        idx = np.round(checkpoints / dt).astype(int)
        errors.append(np.max(np.abs(res.x[idx, 0] - ref_sol[:, 0])))
    assert errors[-1] < 2e-5, errors
    assert errors[0] / errors[-1] > 5, errors  # first order in dt: about 10 expected

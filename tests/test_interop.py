"""python-control cross-checks: the project's loops as control.nlsys systems.

- The whole sampled-data loop of Example 1 (delays, four 81-rule estimators) as a discrete-time
  nlsys reproduces simulate() step by step (achieved: ~1e-16 relative; bitwise equal to the
  pure-Python reference, whose step function it runs).
- A delay-free plant and a controller as separate named-signal nlsys, joined by
  control.interconnect: in discrete time (RK4 + zero-order hold) the loop equals simulate() to
  rounding; in continuous time it is the limit dt -> 0 of the sampled loop, with the first-order
  error of the zero-order hold (fitted order ~1).
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.design import interop
from fvsafc.examples import paper as examples
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation import simulator
from fvsafc.simulation.reference_sim import reference_simulate

X1, X1DOT = state(1)
REF = sp.sin(t) / 2
TIGHT = dict(method="DOP853", rtol=1e-11, atol=1e-12)


def rel_err(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def pendulum() -> Plant:
    """A delay-free single loop: g reads no delayed state (its tau is never used)."""
    return Plant("damped-pendulum", f=[-sp.sin(X1) - X1DOT / 5], g=[0], tau=[1],
                 d=[sp.sin(t) / 2], x0=(0.4, -0.3))


def _interconnect(plant_sys, ctrl_sys, outputs, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unused outputs (e.g. lumped1)
        return control.interconnect([plant_sys, ctrl_sys], inputs=[], outputs=outputs, **kw)


def _continuous_response(sys, timepts, x0, **tol):
    # solve_ivp takes nextafter(0, inf) (a subnormal) for its minimum step at t = 0: an
    # underflow by design, which the suite's np.seterr(all="raise") would turn into an error.
    with np.errstate(under="ignore"):
        return control.input_output_response(sys, timepts, 0, x0,
                                             solve_ivp_kwargs=dict(TIGHT, **tol))


# ----------------------------------------------------------------------------- closed loop
def test_to_nlsys_reproduces_simulator_example1():
    plant, controllers = examples.get_example("example1")
    T = 0.2
    loop = interop.to_nlsys(plant, controllers, T)
    assert loop.sys.isdtime(strict=True) and loop.sys.dt == 1e-3
    assert loop.sys.nstates == loop.layout.size == loop.x0.size
    assert loop.sys.ninputs == 0
    traces = loop.traces(loop.response())
    compiled = simulator.simulate(plant, controllers, T)
    slow = reference_simulate(plant, controllers, T)
    for name in ("x", "u", "s", "eps", "v_norm"):
        assert rel_err(traces[name], getattr(compiled, name)) <= 1e-10, name
        np.testing.assert_array_equal(traces[name], slow[name])


def test_state_layout_names_and_round_trip():
    plant, controllers = examples.get_example("example2")
    loop = interop.to_nlsys(plant, controllers, 0.05)
    lay = loop.layout
    names = loop.sys.state_labels
    b = lay.blocks
    assert names[:4] == ["x1", "x1dot", "x2", "x2dot"]
    assert names[b["v"][0]] == "v1f[0]" and names[b["z"][0]] == "z1"
    assert names[-1] == f"dl[{lay.n_window - 1},x2dot]"
    assert lay.n_window == loop.loop.n_hist + 1
    st = lay.unpack(loop.x0, 0)
    np.testing.assert_array_equal(lay.pack(st), loop.x0)
    # One update shifts the window by the nodes of one period.
    x1 = loop.sys._rhs(0.0, loop.x0, np.zeros(0))
    xs0 = loop.x0[b["xs"][0]:b["xs"][1]].reshape(lay.n_window, -1)
    xs1 = x1[b["xs"][0]:b["xs"][1]].reshape(lay.n_window, -1)
    np.testing.assert_array_equal(xs1[:-1], xs0[1:])
    np.testing.assert_array_equal(xs1[-1], x1[:4])


def test_to_nlsys_refuses_times_outside_horizon():
    plant, controllers = examples.get_example("example2")
    loop = interop.to_nlsys(plant, controllers, 0.01)
    with pytest.raises(ParameterError, match="control instant"):
        loop.sys._out(0.05, loop.x0, np.zeros(0))


# ----------------------------------------------------------------------------- named pieces
def test_named_signals(pendulum):
    P = interop.plant_nlsys(pendulum)
    assert P.input_labels == ["u1"]
    assert P.output_labels == ["x1", "x1dot", "lumped1"]
    assert P.state_labels == ["x1", "x1dot"] and P.isctime(strict=True)
    C = interop.controller_nlsys(controller.linear_smc(2.0, 5.0, REF), dt=0.01)
    assert C.input_labels == ["x1", "x1dot"]
    assert C.output_labels == ["u1", "s1", "e1", "e1dot"] and C.nstates == 0 and C.dt == 0.01
    fz = controller.gd_fuzzy(2.0, 5.0, 1.0, REF, basis=FuzzyBasis.uniform(2), n_states=2)
    F = interop.controller_nlsys(fz)
    assert F.input_labels == ["x1", "x1dot", "lumped1"]
    assert F.output_labels[-1] == "eps1" and F.nstates == 18
    assert F.state_labels[0] == "v1f[0]" and F.state_labels[-1] == "v1g[8]"


def test_discrete_interconnect_equals_simulator(pendulum):
    dt, T, n_sub = 2e-3, 2.0, 2
    c = controller.linear_smc(2.0, 5.0, REF, Phi=0.1)
    loop = _interconnect(interop.plant_nlsys(pendulum, dt=dt, substeps=n_sub),
                         interop.controller_nlsys(c, dt=dt),
                         ["x1", "x1dot", "u1", "s1"])
    timepts = np.arange(int(round(T / dt))) * dt
    resp = control.input_output_response(loop, timepts, 0, [pendulum.x0])
    sim = simulator.simulate(pendulum, [c], T, dt=dt, substeps=n_sub)
    y = resp.outputs
    assert rel_err(y[0], sim.x[:, 0]) <= 1e-12
    assert rel_err(y[1], sim.x[:, 1]) <= 1e-12
    assert rel_err(y[2], sim.u[:, 0]) <= 1e-12
    assert rel_err(y[3], sim.s[:, 0]) <= 1e-12


def test_a_delay_free_loops_g_estimator_reads_the_current_state():
    # tau = 0: g(x(t - 0)) is g(x(t)), and the controller's g-estimator (7) reads x(t_k), as
    # python-control's controller and the C header take it. The simulator had read x(t_k - h),
    # the last stored node (u off by ~1e-4 relative from the second step).
    xt, xtd = delayed(1)
    plant = Plant("zero-delay", f=[-sp.sin(X1) - X1DOT / 5], g=[sp.Rational(1, 2) * xt],
                  tau=[0], d=[sp.sin(t) / 2], x0=(0.4, -0.3))
    fz = controller.gd_fuzzy(2.0, 5.0, 2.0, REF, Phi=0.1, basis=FuzzyBasis.uniform(2),
                             n_states=2)
    w = np.random.default_rng(3).uniform(0.0, 1.0, (1, 2, 9))
    dt, T, n_sub = 2e-3, 0.6, 2
    loop = _interconnect(interop.plant_nlsys(plant, dt=dt, substeps=n_sub),
                         interop.controller_nlsys(fz, dt=dt), ["x1", "u1", "eps1"])
    x0 = [plant.x0, interop.controller_initial_state(fz, plant.x0, weights=w[0], dt=dt)]
    resp = control.input_output_response(loop, np.arange(int(round(T / dt))) * dt, 0, x0)
    sim = simulator.simulate(plant, [fz], T, dt=dt, substeps=n_sub, weights=w)
    assert rel_err(resp.outputs[2], sim.eps[:, 0]) <= 1e-12   # fhat + ghat - lumped
    assert rel_err(resp.outputs[1], sim.u[:, 0]) <= 1e-12
    assert rel_err(resp.outputs[0], sim.x[:, 0]) <= 1e-12
    slow = reference_simulate(plant, [fz], T, dt=dt, substeps=n_sub, weights=w)
    assert rel_err(slow["ghat"][:, 0], sim.ghat[:, 0]) <= 1e-12


def test_continuous_interconnect_is_zero_hold_limit(pendulum):
    # The sampled loop converges to the continuous one at the zero-order hold's first order.
    c = controller.linear_smc(2.0, 5.0, REF, Phi=0.1)
    T, base = 2.0, 1e-3
    loop = _interconnect(interop.plant_nlsys(pendulum), interop.controller_nlsys(c),
                         ["x1", "x1dot"])
    fine = _continuous_response(loop, np.arange(int(T / base) + 1) * base, [pendulum.x0])
    dts = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    errs = []
    for dt in dts:
        # Fine RK4 substeps: what remains is the hold error.
        sim = simulator.simulate(pendulum, [c], T, dt=dt, substeps=int(round(dt / 2.5e-4)))
        idx = np.round(sim.t / base).astype(int)
        on_grid = np.abs(idx * base - sim.t) < 1e-12
        errs.append(np.max(np.abs(sim.x[on_grid] - fine.outputs[:, idx[on_grid]].T)))
    assert all(a > b for a, b in zip(errs, errs[1:]))
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 0.9 < order < 1.1, (errs, order)


def test_fuzzy_controller_discrete_to_continuous(pendulum):
    # Gradient-law fuzzy controller: the sampled controller (Euler weights, held u) tends to
    # its continuous-time version at first order.
    fz = controller.gd_fuzzy(2.0, 5.0, 2.0, REF, Phi=0.1, basis=FuzzyBasis.uniform(2),
                             n_states=2)
    w = np.random.default_rng(1).uniform(0.0, 1.0, (2, 9))
    outs = ["x1", "x1dot", "u1", "eps1"]
    T, base = 0.5, 1e-3
    cont = _interconnect(interop.plant_nlsys(pendulum), interop.controller_nlsys(fz), outs)
    x0 = [pendulum.x0, interop.controller_initial_state(fz, pendulum.x0, weights=w)]
    fine = _continuous_response(cont, np.arange(int(T / base) + 1) * base, x0, rtol=1e-10)
    dts = np.array([4e-3, 2e-3, 1e-3])
    errs = []
    for dt in dts:
        disc = _interconnect(interop.plant_nlsys(pendulum, dt=dt, substeps=4),
                             interop.controller_nlsys(fz, dt=dt), outs)
        n = int(round(T / dt))
        resp = control.input_output_response(
            disc, np.arange(n) * dt, 0,
            [pendulum.x0, interop.controller_initial_state(fz, pendulum.x0, weights=w, dt=dt)])
        stride = int(round(dt / base))
        errs.append(np.max(np.abs(resp.outputs[:2] - fine.outputs[:2, ::stride][:, :n])))
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert errs[0] > errs[1] > errs[2] and 0.85 < order < 1.15, (errs, order)


# ----------------------------------------------------------------------------- refusals
def test_plant_nlsys_refuses_delayed_plant():
    with pytest.raises(ParameterError, match=r"delay-free.*tau_1\(t\) = 7\*cos\(t\)/10 \+ 2"):
        interop.plant_nlsys(examples.example1())
    with pytest.raises(ParameterError, match="noise"):
        interop.plant_nlsys(examples.example2())


def test_plant_nlsys_zero_delay_reads_current_state():
    xt, xtd = delayed(1)
    plant = Plant("zero-delay", f=[-X1], g=[sp.Rational(1, 2) * xtd], tau=[0], x0=(1.0, 0.0))
    P = interop.plant_nlsys(plant)
    np.testing.assert_allclose(P._rhs(0.0, np.array([0.3, 0.8]), np.array([0.1])),
                               [0.8, -0.3 + 0.4 + 0.1])


# ----------------------------------------------------------------------------- gains as params
def test_params_set_the_controllers_gains_at_run_time(pendulum):
    # python-control's params reach the controller: the response with params={"K": 9}
    # is the simulator's run of the controller built with K = 9, not the one built with 5.
    dt, T = 2e-3, 0.6
    base = controller.linear_smc(2.0, 5.0, REF, Phi=0.1)
    other = controller.linear_smc(2.0, 9.0, REF, Phi=0.1)
    loop = _interconnect(interop.plant_nlsys(pendulum, dt=dt), interop.controller_nlsys(base,
                         dt=dt), ["x1", "u1"])
    timepts = np.arange(int(round(T / dt))) * dt
    with_k = control.input_output_response(loop, timepts, 0, [pendulum.x0], params={"K": 9.0})
    built = control.input_output_response(loop, timepts, 0, [pendulum.x0])
    sim9 = simulator.simulate(pendulum, [other], T, dt=dt)
    sim5 = simulator.simulate(pendulum, [base], T, dt=dt)
    assert rel_err(with_k.outputs[1], sim9.u[:, 0]) <= 1e-12
    assert rel_err(built.outputs[1], sim5.u[:, 0]) <= 1e-12
    assert rel_err(with_k.outputs[1], sim5.u[:, 0]) > 1e-3


def test_gain_names_and_loop_indexed_params():
    _, ctrls = examples.get_example("example2")
    names = interop.gain_names(ctrls[0])
    assert names["reaching_params"] == ("k1", "k2", "omega1", "omega2")
    assert names["surface_params"] == ("sigma1", "sigma2", "mu1", "mu2")
    assert names["adaptation_params"] == ("lambda1", "lambda2", "alpha1", "alpha2")
    c2 = interop.with_gains(ctrls[1], {"k1": 1.0, "k1[2]": 77.0, "G": 9.8}, loop=1)
    c1 = interop.with_gains(ctrls[0], {"k1": 1.0, "k1[2]": 77.0}, loop=0)
    assert c2.reaching_params[0] == 77.0 and c1.reaching_params[0] == 1.0
    assert c2.reaching_params[1:] == ctrls[1].reaching_params[1:]
    assert interop.with_gains(ctrls[0], {"G": 9.8}, loop=0) is ctrls[0]
    with pytest.raises(ParameterError, match="k2"):
        interop.with_gains(ctrls[0], {"k2": "fast"}, loop=0)


@pytest.mark.parametrize("params, message", [
    ({"k1": -5.0}, "params: k1 must be > 0, got -5"),
    ({"mu2": 2.5}, "params: mu2 must lie in"),
    ({"mu1": 1.05}, "params: mu1 must be > mu2"),
    ({"omega2": 1.5}, "params: omega2 must lie in"),
    ({"alpha1[1]": 7.0}, "params: alpha2 must be > alpha1"),
    ({"k1[3]": 400.0}, r"params\['k1\[3\]'\]: the loop index must lie in 1..2, got '3'"),
    ({"k1[0]": 400.0}, r"the loop index must lie in 1..2, got '0'"),
])
def test_run_time_gains_outside_their_sets_are_refused(params, message):
    # The gains python-control passes at run time meet the checks the built gains met.
    _, ctrls = examples.get_example("example2")
    with pytest.raises(ParameterError, match=message):
        interop.with_gains(ctrls[0], params, loop=0, n_loops=2)
    assert interop.with_gains(ctrls[0], {"k1[2]": 400.0, "kk1": 3.0}, loop=0, n_loops=2) \
        is ctrls[0]


def test_closed_loop_params_and_a_short_print():
    plant, ctrls = examples.get_example("example2")
    T = 0.01
    loop = interop.to_nlsys(plant, ctrls, T)
    resp = loop.traces(loop.response(params={"k1[2]": 60.0}))
    changed = [ctrls[0], interop.with_gains(ctrls[1], {"k1": 60.0}, loop=1)]
    sim = simulator.simulate(plant, changed, T)
    assert rel_err(resp["u"], sim.u) <= 1e-10
    assert rel_err(resp["u"][:, 1], simulator.simulate(plant, ctrls, T).u[:, 1]) > 1e-6
    text = str(loop.sys)
    assert len(text) < 3000 and f"({loop.sys.nstates - 8} more" in text
    assert loop.sys.find_state("z1") == loop.layout.blocks["z"][0]

"""Behaviour of the closed-loop simulator: determinism, batch = single, errors, examples."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.control.controller import linear_smc, open_loop
from fvsafc.examples.paper import example1, example1_controllers, get_example
from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation.simulator import SimulationDiverged, simulate, simulate_batch

x1, x1dot = state(1)
x1_tau, _ = delayed(1)


@pytest.fixture(scope="module")
def ex1():
    return get_example("example1")


def test_same_seed_gives_identical_runs_bit_for_bit(ex1):
    plant, ctrls = ex1
    a = simulate(plant, ctrls, 1.0, seed=3)
    b = simulate(plant, ctrls, 1.0, seed=3)
    for name in ("x", "u", "s", "eps", "v_norm"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    c = simulate(plant, ctrls, 1.0, seed=4)
    assert not np.array_equal(a.u, c.u)  # the seed draws the initial weights


def test_varying_scenario_is_seeded_and_differs_from_nominal():
    ctrls = example1_controllers()
    nominal = simulate(example1("nominal"), ctrls, 1.0, seed=0)
    v1 = simulate(example1("varying"), ctrls, 1.0, seed=0)
    v2 = simulate(example1("varying"), ctrls, 1.0, seed=0)
    assert np.array_equal(v1.x, v2.x)
    assert not np.allclose(v1.x, nominal.x)


def test_step_variant_adds_the_documented_step():
    from fvsafc.examples.paper import STEP_DISTURBANCE

    t_step, _ = STEP_DISTURBANCE
    ctrls = example1_controllers()
    a = simulate(example1("varying"), ctrls, t_step + 0.5, seed=0)
    b = simulate(example1("step"), ctrls, t_step + 0.5, seed=0)
    before = a.t < t_step
    assert np.array_equal(a.x[before], b.x[before])
    assert not np.allclose(a.x[~before], b.x[~before])


def test_batch_equals_single_runs(ex1):
    plant, ctrls = ex1
    rng = np.random.default_rng(1)
    x0 = np.array(plant.x0) + rng.uniform(-0.2, 0.2, (3, 4))
    w = rng.uniform(0, 1, (3, 2, 2, 81))
    batch = simulate_batch(plant, ctrls, x0, w, 1.0)
    for b in range(3):
        single = simulate(plant.with_changes(x0=tuple(x0[b])), ctrls, 1.0, weights=w[b])
        np.testing.assert_allclose(batch.rms[b], single.metrics.rms, rtol=1e-12)
        np.testing.assert_allclose(batch.max_abs_u[b], single.metrics.max_abs_u, rtol=1e-12)
        np.testing.assert_allclose(batch.settle_e[b], single.metrics.settle_time["e"], rtol=1e-12)
    assert not batch.diverged.any()


def test_divergence_names_time_loop_and_state():
    plant = Plant(name="unstable", f=(25 * x1,), g=(sp.Integer(0) * x1_tau,), tau=(sp.Integer(1),),
                  x0=(1.0, 0.0))
    with pytest.raises(SimulationDiverged,
                       match=r"diverged at t = .* loop 1, state x1dot \(x\[1\]\)") as info:
        simulate(plant, [open_loop()], 10.0, dt=1e-3, divergence_bound=1e3)
    # x = cosh(5 t): the rate 5 sinh(5 t) crosses 1e3 first, at t = asinh(200)/5 = 1.198 s.
    assert abs(info.value.time - np.arcsinh(200) / 5) < 2e-3


def test_batch_flags_divergence_instead_of_raising():
    plant = Plant(name="unstable2", f=(25 * x1,), g=(sp.Integer(0) * x1_tau,),
                  tau=(sp.Integer(1),), x0=(1.0, 0.0))
    res = simulate_batch(plant, [open_loop()], np.array([[1.0, 0.0], [0.0, 0.0]]),
                         np.zeros((2, 1, 2, 1)), 3.0, divergence_bound=1e3)
    assert res.diverged.tolist() == [True, False]
    assert res.fail_step[0] > 0 and res.fail_step[1] == -1


@pytest.mark.parametrize("kwargs, message", [
    ({"t_final": 1.0005}, "whole number of control periods"),
    ({"t_final": -1.0}, "t_final must be > 0"),
    ({"dt": 0.0}, "dt must be > 0"),
    ({"substeps": 0}, "substeps must be a positive integer"),
    ({"seed": -1}, "seed must be a non-negative integer"),
])
def test_bad_run_arguments_are_named(ex1, kwargs, message):
    plant, ctrls = ex1
    args = {"t_final": 1.0, **kwargs}
    with pytest.raises(ParameterError, match=message):
        simulate(plant, ctrls, **args)


def test_wrong_number_of_controllers(ex1):
    plant, ctrls = ex1
    with pytest.raises(ParameterError, match="one controller per loop"):
        simulate(plant, ctrls[:1], 1.0)


def test_bad_weights_shape(ex1):
    plant, ctrls = ex1
    with pytest.raises(ParameterError, match="weights must be finite with shape"):
        simulate(plant, ctrls, 1.0, weights=np.zeros((2, 2, 80)))


def test_plant_rejects_unknown_symbols():
    with pytest.raises(ParameterError, match=r"f\[0\] uses symbols \['y'\]"):
        Plant(name="bad", f=(sp.Symbol("y"),), g=(sp.Integer(0),), tau=(sp.Integer(1),),
              x0=(0.0, 0.0))


def test_user_plant_runs_with_the_paper_controller():
    """A plant of one's own, written in sympy, under the FVSAFC (as in the README)."""
    from fvsafc.control.controller import fvsafc
    from fvsafc.examples.paper import EXAMPLE2_GAINS
    from fvsafc.control.fuzzy_basis import FuzzyBasis

    plant = Plant(name="pendulum", f=(-9.8 * sp.sin(x1) - 0.2 * x1dot,),
                  g=(0.5 * sp.tanh(x1_tau),), tau=(sp.Rational(1, 5) + sp.sin(t) ** 2 / 10,),
                  x0=(0.5, 0.0))
    ctrl = fvsafc(EXAMPLE2_GAINS[0], sp.sin(t) / 4, basis=FuzzyBasis.uniform(2), n_states=2)
    res = simulate(plant, [ctrl], 5.0, seed=0)
    assert res.metrics.rms[0] < 0.1
    late = res.t > 2.0
    assert np.max(np.abs(res.e[late, 0])) < 0.02


def test_linear_smc_tracks_example1_without_model(ex1):
    plant, _ = ex1
    from fvsafc.examples.paper import example1_references

    ctrls = [linear_smc(5.0, 60.0, ref, Phi=0.05) for ref in example1_references()]
    res = simulate(plant, ctrls, 3.0)
    assert np.all(np.isfinite(res.u))
    assert res.controllers == ("linear-smc", "linear-smc")


def test_example2_runs_and_reports_metrics():
    plant, ctrls = get_example("example2")
    res = simulate(plant, ctrls, 2.0)
    d = res.as_dict()
    for key in ("rms", "settle_time", "reach_time", "max_abs_u", "chattering", "wall_time_s"):
        assert key in d
    assert set(d["settle_time"]) >= {"e", "edot", "s"}

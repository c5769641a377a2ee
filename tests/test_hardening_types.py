"""Hardening of the API types (issue #13): booleans and strings are not numbers, a bad band or
seed fails at once in simulate/simulate_batch, seeds are integers in [0, 2^63)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import open_loop
from fvsafc.control.params import AdaptiveLawParams, FVSAFCParams
from fvsafc.experiments.experiment import ExperimentError, parse_experiment
from fvsafc.model.plant import (
    CoefficientVariation,
    DisturbanceNoise,
    Plant,
    delayed,
    state,
    t,
)
from fvsafc.simulation.simulator import simulate, simulate_batch

GAINS = dict(sigma1=0.5, sigma2=0.01, mu1=1.2, mu2=1.1, k1=170, k2=60, omega1=1.1, omega2=0.3,
             lambda1=0.05, lambda2=0.05)


@pytest.mark.parametrize("key, value", [
    ("sigma1", True), ("k1", False), ("mu2", "1.1"), ("lambda2", np.bool_(True)),
    ("alpha1", "3"), ("alpha2", True), ("alpha1", "x"), ("alpha1", float("nan")),
])
def test_from_flat_refuses_booleans_and_strings(key, value):
    with pytest.raises(ParameterError, match=f"{key} must be"):
        FVSAFCParams.from_flat(**{**GAINS, key: value})


def test_numbers_of_every_kind_still_accepted():
    p = FVSAFCParams.from_flat(**{**GAINS, "k1": np.float64(170.0), "sigma1": np.int64(1),
                                  "alpha1": 3.0, "alpha2": np.int64(5)})
    assert p.reaching.k1 == 170.0 and p.adaptive.alpha1 == 3 and p.adaptive.alpha2 == 5
    assert AdaptiveLawParams(0.1, 0.1).ratio == pytest.approx(0.6)


def _plant():
    x1, x1dot = state(1)
    return Plant("p", f=(-x1 - x1dot,), g=(0.1 * delayed(1)[0],), tau=(sp.Float(0.01),),
                 x0=(0.1, 0.0))


@pytest.mark.parametrize("kwargs, message", [
    ({"substeps": True}, "substeps must be a positive integer, got True"),
    ({"substeps": 2.0}, "substeps must be a positive integer"),
    ({"dt": True}, "dt must be a real number, got bool True"),
    ({"dt": "1e-3"}, "dt must be a real number, got str '1e-3'"),
    ({"band": "x"}, "band must be a real number, got str 'x'"),
    ({"band": -1}, "band must be a finite number > 0, got -1"),
    ({"band": float("nan")}, "band must be a finite number > 0, got nan"),
    ({"band": True}, "band must be a real number"),
    ({"divergence_bound": 0}, "divergence_bound must be > 0"),
    ({"seed": True}, r"seed must be a non-negative integer below 2\^63, got bool True"),
    ({"seed": -1}, r"seed must be a non-negative integer below 2\^63, got -1"),
    ({"seed": 2 ** 70}, r"seed must be a non-negative integer below 2\^63, got 11805916"),
    ({"seed": 1.0}, r"seed must be a non-negative integer"),
])
def test_simulate_refuses_bad_arguments_at_once(kwargs, message):
    plant, ctrl = _plant(), [open_loop()]
    with pytest.raises(ParameterError, match=message):
        simulate(plant, ctrl, 0.01, **kwargs)
    if "substeps" in kwargs or "dt" in kwargs:
        return
    with pytest.raises(ParameterError, match=message):
        simulate_batch(plant, ctrl, np.zeros((1, 2)), np.zeros((1, 1, 2, 1)), 0.01, **kwargs)


def test_seed_at_the_limit_runs():
    # On a plant the suite compiles anyway (a plant of its own cost a 20-s compile).
    from fvsafc.examples.paper import get_example

    plant, ctrls = get_example("example2")
    res = simulate(plant, ctrls, 0.01, seed=2 ** 63 - 1, weights_seed=2 ** 63 - 1)
    assert res.success and res.seed == res.weights_seed == 2 ** 63 - 1


@pytest.mark.parametrize("key, value", [
    ("simulation.seed", "-1"), ("simulation.seed", str(2 ** 63)),
    ("simulation.weights_seed", str(2 ** 63)), ("simulation.seed", "true"),
])
def test_experiment_seeds_in_range(key, value):
    table, name = key.split(".")
    text = f'[plant]\nexample = "example1"\n[{table}]\nt_final = 0.1\n{name} = {value}\n'
    with pytest.raises(ExperimentError, match=f"{key}: must be"):
        parse_experiment(text, "x.toml")


def test_experiment_seed_at_the_limit_loads():
    text = f'[plant]\nexample = "example1"\n[simulation]\nt_final = 0.1\nseed = {2 ** 63 - 1}\n'
    assert parse_experiment(text, "x.toml").config["simulation"]["seed"] == 2 ** 63 - 1


def test_time_symbol_is_shared():
    assert t.name == "t"


@pytest.mark.parametrize("kwargs, message", [
    ({"x0": (True, 0.0)}, r"x0\[0\] must be a real number, got bool True"),
    ({"x0": ("0.1", 0.0)}, r"x0\[0\] must be a real number, got str '0.1'"),
    ({"coefficients": {"a": True}}, "coefficient a must be a real number, got bool True"),
    ({"f": (sp.sqrt(-1) * state(1)[0],)}, r"f\[0\] must be real-valued and finite"),
    ({"tau": (sp.zoo,)}, r"tau\[0\] must be real-valued and finite"),
    ({"x0": None}, r"x0 must be a sequence \(list or tuple\), got NoneType None"),
    ({"x0": 0.1}, r"x0 must be a sequence \(list or tuple\), got float 0.1"),
    # A string is a sequence of characters: "x1" would have been a plant of two loops.
    ({"f": "x1"}, r"f must be a sequence \(list or tuple\), got str 'x1'"),
    ({"g": None}, r"g must be a sequence"),
    ({"d": {"a": 1}}, r"d must be a sequence"),
    ({"f": (object(),)}, r"f\[0\] must be a sympy expression, got object"),
    ({"coefficients": [("a", 1.0)]}, r"coefficients must map names to numbers, got list"),
    ({"variation": 0.5}, r"variation must be a CoefficientVariation or None, got float 0.5"),
    ({"noise": (0, 1)}, r"noise must be a DisturbanceNoise or None, got tuple"),
    ({"name": 3}, r"name must be a non-empty string, got 3"),
])
def test_plant_refuses_non_numbers(kwargs, message):
    x1, x1dot = state(1)
    base = dict(name="p", f=(-x1,), g=(sp.Integer(0),), tau=(sp.Integer(1),), x0=(0.1, 0.0))
    with pytest.raises(ParameterError, match=message):
        Plant(**{**base, **kwargs})


@pytest.mark.parametrize("build, message", [
    (lambda: CoefficientVariation(amplitude="0.5"), "amplitude must be a real number"),
    (lambda: CoefficientVariation(order=True), "order must be a positive integer"),
    (lambda: DisturbanceNoise(high="x"), "high must be a real number"),
])
def test_scenario_models_refuse_non_numbers(build, message):
    with pytest.raises(ParameterError, match=message):
        build()


@pytest.mark.parametrize("value", ["yes", "false", 1, None])
def test_throw_is_a_flag(value):
    # bool("false") is True: a string flag would have raised on the first failure.
    with pytest.raises(ParameterError, match=f"throw must be True or False, got .*{value!r}"):
        simulate(_plant(), [open_loop()], 0.01, throw=value)


def test_plant_argument_must_be_a_plant():
    with pytest.raises(ParameterError, match="plant must be a Plant .*got str 'example1'"):
        simulate("example1", [open_loop()], 0.01)
    with pytest.raises(ParameterError, match="plant must be a Plant"):
        simulate_batch(None, [open_loop()], np.zeros((1, 2)), np.zeros((1, 1, 2, 1)), 0.01)


@pytest.mark.parametrize("gains, message", [
    ({**GAINS, "sigma_1": 0.5}, "unknown gain 'sigma_1'; the gains are sigma1, sigma2"),
    ({k: v for k, v in GAINS.items() if k not in ("k2", "mu1")}, r"missing gain\(s\) mu1, k2$"),
])
def test_from_flat_names_unknown_and_missing_gains(gains, message):
    with pytest.raises(ParameterError, match=message):
        FVSAFCParams.from_flat(**gains)


def test_from_flat_defaults_alphas_and_takes_them():
    assert (FVSAFCParams.from_flat(**GAINS).adaptive.alpha1,
            FVSAFCParams.from_flat(**GAINS).adaptive.alpha2) == (3, 5)
    assert FVSAFCParams.from_flat(**GAINS, alpha1=5, alpha2=7).adaptive.ratio == 5 / 7


def test_controller_params_must_be_params():
    from fvsafc.control.controller import fvsafc_controller

    with pytest.raises(ParameterError, match="params must be FVSAFCParams .*got dict"):
        fvsafc_controller(dict(GAINS), sp.Integer(0))


@pytest.mark.parametrize("value, shown", [("1", "str '1'"), (None, "NoneType None"),
                                          (True, "bool True"), ([1.0, "2"], "list")])
def test_bounds_take_numbers_not_text(value, shown):
    # np.asarray("1", float) is 1.0, and None became nan ("V0 must be finite, got nan").
    from fvsafc.theory.bounds import boundary_layer, reaching_time, settling_time

    for call, name in ((lambda v: settling_time(v, 1, 1, 2, 0.5), "V0"),
                       (lambda v: reaching_time(v, 1, 1, 2, 0.5), "s0"),
                       (lambda v: boundary_layer(v, 1, 1, 2, 0.5), "D")):
        with pytest.raises(ParameterError, match=f"{name} must be a real number or array, "
                                                 f"got {shown}"):
            call(value)
    assert settling_time(np.array([1.0]), 1, 1, 2, 0.5)[0] == settling_time(1, 1, 1, 2, 0.5)


def test_studies_take_an_example_not_a_plant():
    from fvsafc.examples import paper as examples
    from fvsafc.studies.compare import compare
    from fvsafc.studies.tuning import tune

    plant, _ = examples.get_example("example1")
    for call in (lambda: tune(plant, "linear-smc"), lambda: compare(plant, seeds=1),
                 lambda: compare(examples.get_example("example1"), seeds=1)):
        with pytest.raises(ParameterError, match=r"example must be one of \['example1', "
                                                 r"'example2'\] or an Example"):
            call()
    with pytest.raises(ParameterError, match="controllers must be a sequence .*str 'fvsafc'"):
        compare("example1", controllers="fvsafc", seeds=1)
    with pytest.raises(ParameterError, match="tuning t_final must be a real number, got str"):
        tune("example1", "linear-smc", t_final="5")


@pytest.mark.parametrize("kwargs, message", [
    ({"reference": None}, "reference must be a sympy expression in t, got NoneType None"),
    ({"basis": 3}, r"basis must be a FuzzyBasis \(FuzzyBasis.uniform\(n\) is the paper's\), "
                   r"got int 3"),
    ({"n_states": "2"}, "n_states must be a positive integer, got str '2'"),
    ({"eps_source": "measured", "filter_time": "0.01"},
     "filter_time must be a real number, got str '0.01'"),
    ({"f_inputs": "01"}, r"f_inputs must be a sequence \(list or tuple\), got str '01'"),
    ({"g_inputs": (0, 1.0, 2, 3)}, r"g_inputs must hold state indices \(integers >= 0\)"),
    ({"f_inputs": (0, 1, 2, -1)}, r"f_inputs must hold state indices \(integers >= 0\)"),
])
def test_controller_arguments_are_named(kwargs, message):
    from fvsafc.control.controller import fvsafc_controller

    kwargs = {"reference": sp.Integer(0), **kwargs}
    with pytest.raises(ParameterError, match=message):
        fvsafc_controller(FVSAFCParams.from_flat(**GAINS), **kwargs)


def test_example_options_are_numbers_of_the_example_that_has_them():
    from fvsafc.examples.paper import get_example

    with pytest.raises(ParameterError, match="spring_k must be a real number, got str '1'"):
        get_example("example2", spring_k="1")
    with pytest.raises(ParameterError, match=r"spring_k is an option of \['example2'\] only, "
                                             r"not of example1"):
        get_example("example1", spring_k=2.0)
    assert get_example("example2", spring_k=2.0)[0].name == "example2-k2"


def test_python_control_helpers_name_their_arguments():
    from fvsafc.control.estimator_inputs import estimator_inputs
    from fvsafc.design import interop
    from fvsafc.examples.paper import get_example

    plant, ctrls = get_example("example2")
    delay_free = _plant().sampled_data_form(1.0)   # tau = 0.01 < 1: a delay-free plant
    cases = [
        (lambda: interop.to_nlsys(plant, ctrls[0], 0.1),
         r"controllers must be a sequence \(list or tuple\), got LoopController$"),
        (lambda: interop.plant_nlsys(delay_free, dt="1e-3"), "dt must be a real number"),
        (lambda: interop.plant_nlsys(delay_free, dt=-1e-3),
         r"dt must be a finite number > 0 \(or None: continuous time\), got -0.001"),
        (lambda: interop.controller_nlsys(plant, dt=1e-3),
         "controller must be a LoopController, got Plant"),
        (lambda: interop.controller_initial_state(ctrls[0], None), "x0 must be a sequence"),
        (lambda: interop.controller_initial_state(ctrls[0], (0.5,)),
         r"x0 must hold the plant state \(at least x1, x1dot: 2 numbers\), got 1"),
        (lambda: estimator_inputs("loop", "2"), "n_loops must be a positive integer, got str"),
        (lambda: estimator_inputs("loop", 0), "n_loops must be a positive integer, got int 0"),
    ]
    for call, message in cases:
        with pytest.raises(ParameterError, match=message):
            call()


def test_build_controllers_names_a_setup_that_is_not_one_and_gains_that_are_none():
    from fvsafc.control.registry import build_controllers
    from fvsafc.examples.paper import get_example
    from fvsafc.examples.registry import EXAMPLES

    with pytest.raises(ParameterError, match="setup must be an Example .*got tuple"):
        build_controllers(get_example("example1"), "fvsafc", {}, basis="loop")
    with pytest.raises(ParameterError, match=r"controller 'fvsafc': gains must be a mapping or "
                                             r"one mapping per loop \(2\), got \[None\]"):
        build_controllers(EXAMPLES["example1"], "fvsafc", None)
    assert len(build_controllers(EXAMPLES["example1"], "fvsafc", {})) == 2

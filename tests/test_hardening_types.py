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
    res = simulate(_plant(), [open_loop()], 0.01, seed=2 ** 63 - 1)
    assert res.success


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

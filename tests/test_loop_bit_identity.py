"""The allocation-free compiled loop gives the bits of the loop it replaced.

The oracle is the loop as it was before the rewrite (``tests/data/loop_template_views.py``:
array views, scratch allocated inside, reference counted), compiled here from the same generated
plant, law and kernel functions. Both run the same cases through :func:`simulate` and
:func:`simulate_batch`; every trace and metric must agree bit for bit, so a scratch array that
starts dirty, a swapped index or a reordered sum in the new loop fails here even when it stays
within the reference tests' 1e-10.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from fvsafc.codegen import loader
from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.examples import paper as examples
from fvsafc.model.plant import DisturbanceNoise
from fvsafc.simulation import compiled, simulator

FROZEN = Path(__file__).with_name("data") / "loop_template_views.py"
T_FINAL = 0.6
TRACES = ("t", "x", "u", "s", "e", "edot", "eps", "fhat", "ghat", "v_norm", "x_final")


def _linear_smc():
    plant = examples.example1()
    return plant, [controller.linear_smc(5.0, 50.0, r) for r in examples.example1_references()]


def _gradient_law():
    basis = FuzzyBasis.uniform(4, centres=(-1.0, 0.0, 1.0), width=1.0)
    ref = sp.sin(sp.Symbol("t", real=True)) / 10
    return examples.example2(), [controller.gd_fuzzy(8.0, 20.0, 0.5, ref, basis=basis)
                                 for _ in range(2)]


def _noise_every_step():
    plant, controllers = examples.get_example("example2")
    return plant.with_changes(noise=DisturbanceNoise(0.0, 0.5, 0.0)), controllers


CASES = {
    "example1": (lambda: examples.get_example("example1"), {"seed": 1}),
    "example1-varying": (lambda: examples.get_example("example1", variant="varying"),
                         {"seed": 2}),
    "example1-measured-eps": (lambda: examples.get_example("example1", eps_source="measured"),
                              {"seed": 3}),
    "example2-noise": (_noise_every_step, {"seed": 5}),
    "example2-substeps": (lambda: examples.get_example("example2"), {"substeps": 3, "seed": 7}),
    "linear-smc": (_linear_smc, {}),
    "gradient-law": (_gradient_law, {}),
}


def _frozen_module(plant):
    source = compiled.module_source(plant, template=FROZEN.read_text(encoding="utf-8"))
    return loader.load_module("sim_views", source)


def _assert_same_bits(a, b, name):
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, name
    assert a.tobytes() == b.tobytes(), (name, float(np.max(np.abs(a - b))))


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_traces_equal_the_frozen_loop_bit_for_bit(case, monkeypatch):
    make, kwargs = CASES[case]
    plant, controllers = make()
    new = simulator.simulate(plant, controllers, T_FINAL, **kwargs)
    frozen = _frozen_module(plant)
    assert frozen is not simulator.plant_module(plant)
    monkeypatch.setattr(simulator, "plant_module", lambda _plant: frozen)
    old = simulator.simulate(plant, controllers, T_FINAL, **kwargs)
    for name in TRACES:
        _assert_same_bits(getattr(new, name), getattr(old, name), name)
    assert new.metrics.values
    for name, value in new.metrics.values.items():
        _assert_same_bits(value, old.metrics.values[name], f"metrics.{name}")


@pytest.mark.slow
def test_batch_equals_the_frozen_loop_bit_for_bit(monkeypatch):
    plant, controllers = examples.get_example("example1")
    rng = np.random.default_rng(11)
    x0 = np.asarray(plant.x0) + rng.uniform(-0.5, 0.5, (5, plant.n_states))
    weights = rng.uniform(0.0, 1.0, (5, plant.n_loops, 2, controllers[0].basis_f.n_rules))
    # Over 2 s the layers come from the runs (delta > band): the new loop's record lows
    # against the frozen loop's replays.
    new = simulator.simulate_batch(plant, controllers, x0, weights, 2.0, seed=4)
    assert np.all(new.delta > new.band)
    frozen = _frozen_module(plant)
    monkeypatch.setattr(simulator, "plant_module", lambda _plant: frozen)
    old = simulator.simulate_batch(plant, controllers, x0, weights, 2.0, seed=4)
    assert new.values and new.status.tolist() == old.status.tolist()
    for name, value in new.values.items():
        _assert_same_bits(value, old.values[name], name)
    _assert_same_bits(new.fail_step, old.fail_step, "fail_step")

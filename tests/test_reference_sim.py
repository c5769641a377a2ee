"""Oracle: the slow pure-Python loop (fvsafc.simulation.reference_sim) against the compiled one.

Both run the same sampled-data algorithm from the same sympy expressions (lambdified here,
printed to numba there) with the same seeds, so they must agree to rounding. Achieved over 0.3 s:
relative error ~1e-16 on x and s, <= 4e-14 on u (the linear SMC's saturation amplifies the last
bit of s by K/Phi); the bound asserted, RTOL, leaves four orders of margin.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.laws import PAIRS
from fvsafc.derive import symbolic
from fvsafc.examples import paper as examples
from fvsafc.model.plant import DisturbanceNoise
from fvsafc.simulation import simulator
from fvsafc.simulation.reference_sim import NodeHistory, reference_simulate, rk4_step

RTOL = 1e-10
T_SHORT = 0.3


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b| over the whole trace."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _linear_smc_example1():
    plant = examples.example1()
    refs = examples.example1_references()
    return plant, [controller.linear_smc(5.0, 50.0, r) for r in refs]


def _gd_fuzzy_example2():
    plant = examples.example2()
    basis = FuzzyBasis.uniform(4, centres=(-1.0, 0.0, 1.0), width=1.0)
    ref = sp.sin(sp.Symbol("t", real=True)) / 10
    return plant, [controller.gd_fuzzy(8.0, 20.0, 0.5, ref, basis=basis) for _ in range(2)]


def _example2_noise_from_start():
    # Noise held per control period from t = 0 (the paper's starts at 3 s): the coefficient and
    # noise tables change every step, which exercises their per-step handling.
    plant, controllers = examples.get_example("example2")
    return plant.with_changes(noise=DisturbanceNoise(0.0, 0.5, 0.0)), controllers


CASES = {
    "example1-varying": (lambda: examples.get_example("example1", variant="varying"),
                         {"seed": 2}),
    "example2-noise": (_example2_noise_from_start, {"seed": 5}),
    "example1": (lambda: examples.get_example("example1"), {}),
    "example1-measured-eps": (lambda: examples.get_example("example1", eps_source="measured"),
                              {"seed": 3}),
    "example2": (lambda: examples.get_example("example2"), {}),
    "example2-substeps": (lambda: examples.get_example("example2"), {"substeps": 3, "seed": 7}),
    "linear-smc": (_linear_smc_example1, {}),
    "gd-fuzzy": (_gd_fuzzy_example2, {"seed": 1}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_reference_equals_compiled(case):
    build, kw = CASES[case]
    plant, controllers = build()
    compiled = simulator.simulate(plant, controllers, T_SHORT, **kw)
    slow = reference_simulate(plant, controllers, T_SHORT, **kw)
    np.testing.assert_array_equal(slow["t"], compiled.t)
    for name in ("x", "u", "s", "e", "edot", "eps", "v_norm"):
        err = rel_err(slow[name], getattr(compiled, name))
        assert err <= RTOL, f"{case}: {name} differs by {err:.3g} (relative)"
    assert rel_err(slow["x_final"], compiled.x_final) <= RTOL


#: One admissible value per parameter symbol of the surfaces and reaching laws.
PAIR_GAINS = {"sigma1": 0.5, "sigma2": 0.1, "mu1": 1.8, "mu2": 1.2, "beta": 2.0, "gamma": 0.6,
              "c": 10.0, "k1": 150.0, "k2": 60.0, "omega1": 1.1, "omega2": 0.4, "k": 20.0,
              "K": 30.0, "Phi": 0.05}


@pytest.mark.parametrize("pair", PAIRS, ids="-".join)
def test_reference_equals_compiled_every_pair(pair):
    """Every compiled (surface, reaching law), not only the registry's controllers: the
    reference simulator evaluates each pair's own derivation too."""
    surface, reaching = pair
    plant = examples.example1()
    gains = [[PAIR_GAINS[p.name] for p in family[name][1]]
             for family, name in ((symbolic.SURFACES, surface), (symbolic.REACHING_LAWS, reaching))]
    controllers = [controller.sliding_controller(surface, reaching, *gains, (0.05, 0.05, 3, 5), r)
                   for r in examples.example1_references()]
    compiled = simulator.simulate(plant, controllers, 0.2, seed=4)
    slow = reference_simulate(plant, controllers, 0.2, seed=4)
    assert compiled.status == "ok"
    for name in ("x", "u", "s", "eps", "v_norm"):
        err = rel_err(slow[name], getattr(compiled, name))
        assert err <= RTOL, f"{pair}: {name} differs by {err:.3g} (relative)"


@pytest.mark.slow
def test_reference_equals_compiled_full_example1():
    # The paper's whole run, 10 s at 1 ms; achieved 1e-12 on x, 2e-11 on u.
    plant, controllers = examples.get_example("example1")
    compiled = simulator.simulate(plant, controllers, 10.0)
    slow = reference_simulate(plant, controllers, 10.0)
    for name in ("x", "u", "s"):
        assert rel_err(slow[name], getattr(compiled, name)) <= 1e-9, name


def test_reference_given_weights_and_history():
    plant, controllers = examples.get_example("example2")
    w = np.full((2, 2, 81), 0.25)

    def history(times):
        return np.outer(np.cos(times), plant.x0)

    compiled = simulator.simulate(plant, controllers, 0.2, weights=w, history=history)
    slow = reference_simulate(plant, controllers, 0.2, weights=w, history=history)
    for name in ("x", "u", "s"):
        assert rel_err(slow[name], getattr(compiled, name)) <= RTOL


def test_hermite_lookup_is_exact_on_cubics():
    # The interpolant of (x_j, x'_j, x_{j+1}, x'_{j+1}) reproduces a cubic exactly.
    h, n_hist = 0.1, 5
    times = (np.arange(12) - n_hist) * h
    cubic = lambda t: np.stack([t ** 3 - 2 * t, 0.5 * t ** 2 + 1], axis=-1)  # noqa: E731
    deriv = lambda t: np.stack([3 * t ** 2 - 2, t], axis=-1)  # noqa: E731
    hist = NodeHistory(cubic(times), deriv(times), deriv(times), 0, times.size, n_hist, h)
    for tq in np.linspace(times[0], times[-1], 37):
        np.testing.assert_allclose(hist.lookup(tq), cubic(tq), rtol=0, atol=1e-13)


def test_rk4_step_fourth_order():
    # x' = -x + sin(t) from x(0) = 1 over [0, 1]; exact x = 1.5 e^-t + (sin t - cos t)/2.
    def solve(n):
        h, x = 1.0 / n, np.array([1.0])
        for j in range(n):
            t0 = j * h
            f = lambda t, z: -z + np.sin(t)  # noqa: E731
            x = rk4_step(x, h, f(t0, x), lambda z: f(t0 + h / 2, z), lambda z: f(t0 + h, z))
        return x[0]

    exact = 1.5 * np.exp(-1.0) + (np.sin(1.0) - np.cos(1.0)) / 2
    ns = np.array([4, 8, 16, 32])
    errs = [abs(solve(n) - exact) for n in ns]
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert 3.8 < order < 4.2

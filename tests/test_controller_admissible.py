"""A controller's gains are held to the admissible sets of its laws before any run: a baseline
built by its factory, a surface and reaching law chosen by name, or a LoopController written
directly, with booleans and strings refused as numbers and the parameter count of the pair
checked at construction."""

from __future__ import annotations

from dataclasses import replace

import pytest
import sympy as sp
from conftest import QUICK_GAINS  # noqa: E402

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import (
    LoopController,
    _check_gains,
    check_admissible,
    fvsafc_controller,
    fvsafc_linear_reach,
    gain_names,
    gd_fuzzy,
    linear_smc,
    sliding_controller,
)
from fvsafc.control.params import FVSAFCParams
from fvsafc.control.registry import build_controllers
from fvsafc.examples.paper import get_example
from fvsafc.examples.registry import EXAMPLES
from fvsafc.model.plant import t
from fvsafc.simulation.simulator import simulate, simulate_batch

GAINS = FVSAFCParams.from_flat(sigma1=0.06, sigma2=0.01, mu1=1.4, mu2=1.3, k1=230, k2=185,
                               omega1=1.1, omega2=0.4, lambda1=0.01, lambda2=0.01)
REF = sp.sin(t) / 4


@pytest.fixture(scope="module")
def plant():
    return get_example("example2")[0]


@pytest.mark.parametrize("bad, message", [
    (lambda: linear_smc(-5.0, 20.0, REF), "c must be > 0, got -5"),
    (lambda: linear_smc(5.0, -20.0, REF), "K must be > 0, got -20"),
    (lambda: linear_smc(5.0, 20.0, REF, Phi=0.0), "Phi must be > 0, got 0"),
    (lambda: gd_fuzzy(5.0, -1.0, 1.0, REF), "K must be > 0, got -1"),
    (lambda: fvsafc_linear_reach(GAINS, REF, k=-3.0), "k must be > 0, got -3"),
    (lambda: sliding_controller("fast_terminal", "two_power", (0.06, 0.01, 3.0, 2.5),
                                (230, 185, 1.1, 0.4), (0.01, 0.01, 3, 5), REF),
     r"mu2 must lie in \(1, 2\), got 2.5"),
    (lambda: sliding_controller("terminal", "sign", (1.0, 1.5), (20,), (0.01, 0.01, 3, 5), REF),
     r"gamma of the terminal surface must lie in \(0, 1\), got 1.5"),
    (lambda: sliding_controller("fast_terminal", "two_power", (0.06, 0.01, 1.4, 1.3),
                                (230, 185, 1.1, 0.4), (0.01, 0.01, 2, 5), REF),
     "alpha1 must be an odd positive integer, got 2"),
])
def test_a_run_refuses_gains_outside_their_sets_before_any_work(plant, bad, message):
    ctrls = [bad(), linear_smc(5.0, 20.0, REF)]
    with pytest.raises(ParameterError, match=f"controller of loop 1 .*{message}"):
        simulate(plant, ctrls, 0.1)
    with pytest.raises(ParameterError, match=message):
        simulate_batch(plant, ctrls, [plant.x0], [[[[0.0]], [[0.0]]]], 0.1)


@pytest.mark.parametrize("build, message", [
    (lambda: linear_smc(True, 20.0, REF), "surface_params.0. must be a real number, got bool"),
    (lambda: linear_smc("5", 20.0, REF), "surface_params.0. must be a real number, got str"),
    (lambda: gd_fuzzy(5.0, 20.0, True, REF), "adaptation_params.0. must be a real number"),
    (lambda: sliding_controller("linear", "sign", ("5",), (20,), (0.01, 0.01, 3, 5), REF),
     "surface_params.0. must be a real number, got str"),
    (lambda: sliding_controller("fast_terminal", "two_power", (0.06, 0.01), (230, 185, 1.1, 0.4),
                                (0.01, 0.01, 3, 5), REF),
     r"surface_params of \(fast_terminal, two_power\) must hold 4 value\(s\) "
     r"\(sigma1, sigma2, mu1, mu2\), got \(0.06, 0.01\)"),
    (lambda: LoopController("lin", "linear", "saturation", (1.0,), (20.0,), REF),
     r"reaching_params of \(linear, saturation\) must hold 2 value\(s\) \(K, Phi\)"),
    (lambda: LoopController("lin", "linear", "sign", 5.0, (20.0,), REF),
     "surface_params must be a sequence"),
])
def test_a_controller_refuses_non_numbers_and_the_wrong_number_of_gains(build, message):
    with pytest.raises(ParameterError, match=message):
        build()


def test_gain_names_are_the_derivations_parameters_without_deriving():
    from fvsafc.control.laws import law_arguments

    ctrl = fvsafc_controller(GAINS, REF)
    names = gain_names(ctrl)
    assert names["surface_params"] + names["reaching_params"] == tuple(
        x.name for x in law_arguments("fast_terminal", "two_power")[6:])
    assert names["adaptation_params"] == ("lambda1", "lambda2", "alpha1", "alpha2")
    assert gain_names(linear_smc(5.0, 20.0, REF))["reaching_params"] == ("K", "Phi")


@pytest.mark.parametrize("part", ["surface", "reaching", "adaptive"])
def test_fvsafc_params_built_from_parts_takes_only_the_parts_types(part):
    parts = {"surface": GAINS.surface, "reaching": GAINS.reaching, "adaptive": GAINS.adaptive}
    with pytest.raises(ParameterError, match=f"{part} must be a [A-Za-z]+Params .or build all "
                                             f"three with FVSAFCParams.from_flat., got dict"):
        FVSAFCParams(**{**parts, part: {"k1": 1.0}})
    assert FVSAFCParams(**parts) == GAINS


def test_a_remembered_verdict_is_that_of_the_values_alone():
    # check_admissible remembers the gain sets that passed, by value: a controller with one
    # gain changed is checked again (and refused with its message every time), whatever was
    # checked before it, and values of other types than float are checked afresh.
    good = fvsafc_controller(GAINS, REF)
    bad = replace(good, reaching_params=(230.0, 185.0, 3.5, 0.4))
    for _ in range(2):
        check_admissible(good)
        with pytest.raises(ParameterError, match=r"omega1 must lie in \(1, 3\), got 3.5"):
            check_admissible(bad)
    odd = replace(good)
    object.__setattr__(odd, "adaptation_params", (0.01, 0.01, 3.0, True))   # not a float
    for check in (check_admissible, lambda c: _check_gains(
            c.surface, c.reaching, c.adaptation, c.surface_params, c.reaching_params,
            c.adaptation_params)):
        with pytest.raises(ParameterError, match="alpha2 must be an odd positive integer, "
                                                 "got True"):
            check(odd)
    # Every controller of the registry passes both ways.
    for name, gains in QUICK_GAINS.items():
        for c in build_controllers(EXAMPLES["example2"], name, gains):
            check_admissible(c)
            _check_gains(c.surface, c.reaching, c.adaptation, c.surface_params,
                         c.reaching_params, c.adaptation_params)

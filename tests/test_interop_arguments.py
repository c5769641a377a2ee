"""The python-control helpers take a loop index and count as integers, a seed as simulate
does and initial weights as finite numbers of their shape, each named when it is not."""

from __future__ import annotations

import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.design.interop import controller_initial_state, controller_nlsys
from fvsafc.examples.paper import get_example


@pytest.fixture(scope="module")
def ctrl():
    return get_example("example2")[1][0]


@pytest.mark.parametrize("kw, message", [
    ({"loop": True, "n_loops": 2}, "loop must be an integer >= 0, got bool True"),
    ({"loop": 0.5, "n_loops": 2}, "loop must be an integer >= 0, got float 0.5"),
    ({"loop": -1, "n_loops": 2}, "loop must be an integer >= 0, got int -1"),
    ({"loop": 0, "n_loops": "2"}, "n_loops must be an integer >= 1, got str '2'"),
    ({"loop": 0, "n_loops": 0}, "n_loops must be an integer >= 1, got int 0"),
    ({"loop": 2, "n_loops": 2}, r"loop must lie in 0..1, got 2"),
])
def test_controller_nlsys_names_a_bad_loop(ctrl, kw, message):
    with pytest.raises(ParameterError, match=message):
        controller_nlsys(ctrl, dt=1e-3, **kw)


@pytest.mark.parametrize("kw, message", [
    ({"weights": np.full((2, 81), np.nan)}, r"weights must be finite, got nan at index \(0, 0\)"),
    ({"weights": np.zeros((2, 80))}, r"weights must have shape \(2, 81\), got \(2, 80\)"),
    ({"weights": "abc"}, r"weights must be an array of numbers of shape \(2, 81\)"),
    ({"seed": -1}, "seed must be a non-negative integer below 2.63, got -1"),
    ({"seed": 1.5}, "seed must be a non-negative integer below 2.63, got float 1.5"),
    ({"loop": -1}, "loop must be an integer >= 0, got int -1"),
    ({"loop": True}, "loop must be an integer >= 0, got bool True"),
])
def test_controller_initial_state_names_bad_weights_seed_and_loop(ctrl, kw, message):
    with pytest.raises(ParameterError, match=message):
        controller_initial_state(ctrl, (0.5, 0.5, -1.0, 2.0), **kw)


def test_controller_initial_state_is_the_seeded_draw_or_the_weights(ctrl):
    x0 = (0.5, 0.5, -1.0, 2.0)
    w = np.random.default_rng(3).uniform(0.0, 1.0, (2, 81))
    assert np.array_equal(controller_initial_state(ctrl, x0, seed=3), w.ravel())
    assert np.array_equal(controller_initial_state(ctrl, x0, loop=np.int64(1), weights=w),
                          w.ravel())


@pytest.mark.parametrize("weights, got", [(np.ones((2, 81), bool), "ndarray of bool"),
                                          (np.ones((2, 81), complex), "ndarray of complex128")])
def test_weights_of_booleans_or_complex_numbers_are_refused(ctrl, weights, got):
    from fvsafc.simulation.setup import checked_weights

    with pytest.raises(ParameterError, match=rf"weights must be an array of real numbers of "
                                             rf"shape \(2, 81\), got {got}"):
        controller_initial_state(ctrl, (0.5, 0.5, -1.0, 2.0), weights=weights)
    with pytest.raises(ParameterError, match=f"got {got}"):
        checked_weights(weights[None], (1, 2, 81))
    assert checked_weights(np.ones((1, 2, 81), int), (1, 2, 81)).dtype == float

"""simulate_batch names an x0 it cannot use (ragged, None, a scalar, booleans, text) by the
shape it needs, before the run-size estimate and any allocation."""

from __future__ import annotations

import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.examples.paper import get_example
from fvsafc.simulation.simulator import simulate_batch


@pytest.fixture(scope="module")
def example2():
    return get_example("example2")


WANT = r"x0 must be an array of numbers of shape \(B, 4\) with B >= 1 cases, got "


@pytest.mark.parametrize("x0, got", [
    ([[0, 0, 0, 0], [0, 0]], "rows of different lengths"),
    (None, "NoneType None"),
    (3.0, r"shape \(\)"),
    ("abc", "str 'abc'"),
    (np.ones((2, 4), bool), "ndarray of bool"),
    ([["a", "b", "c", "d"]], "list of <U1"),
    (np.zeros((0, 4)), r"shape \(0, 4\)"),
    (np.zeros(4), r"shape \(4,\)"),
    (np.zeros((2, 3)), r"shape \(2, 3\)"),
    (np.ones((1, 4), complex), "ndarray of complex128"),
    ([[object()] * 4], "list of objects"),
])
def test_batch_initial_states_that_cannot_run_are_named(example2, x0, got):
    plant, ctrls = example2
    with pytest.raises(ParameterError, match=WANT + got):
        simulate_batch(plant, ctrls, x0, np.zeros((2, 2, 2, 81)), 0.1)


def test_batch_initial_states_of_every_number_type_get_to_the_weights_check(example2):
    from decimal import Decimal

    plant, ctrls = example2
    for x0 in ([[0, 1, 2, 3]], np.arange(4, dtype=np.int32)[None], [[Decimal(1)] * 4]):
        # One case: the (2, ...) weights are the next thing refused, so x0 was read.
        with pytest.raises(ParameterError, match=r"weights must have shape \(1, 2, 2, 81\)"):
            simulate_batch(plant, ctrls, x0, np.zeros((2, 2, 2, 81)), 0.1)

"""A delay or disturbance that is not finite somewhere on the run is refused naming where:
the message said "not finite on [0, 3.0]" and left the user to find t = 1 s of 1/(t - 1)."""

from __future__ import annotations

import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.examples import paper as examples
from fvsafc.simulation.delay_tables import time_tables

t = sp.Symbol("t", real=True)


@pytest.mark.parametrize("change, message", [
    ({"d": (sp.sin(t), 1 / (t - 1))}, r"disturbance d_2\(t\) is not finite on \[0, 2.0\]: "
                                      r"(inf|nan) at t = 1 s"),
    ({"tau": (sp.Integer(2), sp.log(t))}, r"delay tau_2\(t\) is not finite on \[0, 2.0\]: "
                                          r"-inf at t = 0 s"),
])
def test_the_first_non_finite_time_is_named(change, message):
    plant = examples.example1().with_changes(**change)
    with pytest.raises(ParameterError, match=message):
        time_tables(plant, 2.0, 1e-3, 4001)

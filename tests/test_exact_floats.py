"""Numbers in printed expressions run as the doubles they are.

sympy's Python printers print a double-precision Float with 15 significant digits, which need
not read back as the same double: a drawn delay coefficient tau_a = 0.4457733733479362 (the
value the store records) ran as 0.445773373347936 in the delay tables, the reference
simulator and the compiled functions. Every printer of the simulator now prints such a Float
with ``repr``; a Float of another precision keeps its own digits."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from fvsafc.codegen.printer import NumbaPrinter, exact_float_text, exact_lambdify
from fvsafc.experiments.experiment import build, parse_experiment
from fvsafc.simulation.delay_tables import time_tables

#: 15 significant digits of it read back as another double.
TAU_A = 0.4457733733479362

FILE = f"""
[plant]
example = "example1"
tau = ["tau_a*cos(t) + 2", "tau_a*cos(t) + 2"]
d = ["tau_a*sin(t)", "0"]
[plant.parameters]
tau_a = {TAU_A!r}
[simulation]
t_final = 1.0
"""


def test_the_chosen_value_is_one_that_fifteen_digits_lose():
    assert float(f"{TAU_A:.15g}") != TAU_A and float(repr(TAU_A)) == TAU_A


@pytest.mark.parametrize("value", [TAU_A, 0.1, 2.5, -1e-300, 1e300, 5e-324])
def test_a_double_prints_as_the_text_that_reads_back_as_it(value):
    text = exact_float_text(sp.Float(value))
    assert float(text) == value and text == repr(value)
    assert NumbaPrinter().doprint(sp.Float(value) * sp.Symbol("x")).count(repr(abs(value))) == 1


def test_other_precisions_and_non_finite_values_keep_their_printer():
    assert exact_float_text(sp.Float("0.12345678901234567890123", 25)) is None
    assert exact_float_text(sp.Float("inf")) is None
    # A typed 30-digit number keeps its digits, as sympy prints them.
    wide = sp.Float("0.123456789012345678901234567890", 30)
    assert "0.123456789012345678901234567890" in NumbaPrinter().doprint(wide)


@pytest.mark.parametrize("module", ["math", "numpy"])
def test_lambdified_functions_use_the_exact_double(module):
    t = sp.Symbol("t", real=True)
    fn = exact_lambdify(t, sp.Float(TAU_A) * sp.cos(t) + 2, module)
    for tq in (0.0, 0.3, 1.7):
        assert fn(tq) == TAU_A * math.cos(tq) + 2


def test_a_drawn_delay_and_disturbance_are_tabulated_with_the_value_stored():
    b = build(parse_experiment(FILE, "exact.toml").config)
    h, n_half = 1e-3, 2001
    tautab, dtab, _ = time_tables(b.plant, 1.0, h, n_half)
    grid = np.arange(n_half) * (0.5 * h)
    assert np.array_equal(tautab[:, 0], TAU_A * np.cos(grid) + 2)
    assert np.array_equal(tautab[:, 1], tautab[:, 0])
    assert np.array_equal(dtab[:, 0], TAU_A * np.sin(grid)) and not dtab[:, 1].any()


def test_the_reference_simulator_reads_the_same_delay():
    from fvsafc.simulation.reference_sim import ReferenceLoop

    b = build(parse_experiment(FILE, "exact.toml").config)
    loop = ReferenceLoop(b.plant, list(b.controllers), 0.1)
    for tq in (0.0, 0.05, 0.1):
        assert loop._tau[0](tq) == TAU_A * math.cos(tq) + 2

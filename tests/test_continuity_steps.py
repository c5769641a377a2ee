"""A step next to a pole no longer hides the pole from the file check.

Any ``step`` or ``sign`` in a delay, disturbance or reference turned the whole continuity
analysis off, so ``d = 0.2*tan(t) + 0.2*tan(t)*step(t - 10)`` or ``step(t - 0.5)/(t - 1.50025)``
passed ``fvsafc validate`` and the run stepped over the pole. The steps are now folded out and
each piece is analysed where it holds; the jumps themselves stay allowed.
"""

from __future__ import annotations

import math

import pytest
from conftest import one_loop_file  # noqa: E402

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment


def _file(d: str) -> str:
    return one_loop_file(d=d)


@pytest.mark.parametrize("d, at", [
    ("0.2*tan(t) + 0.2*tan(t)*step(t - 10)", math.pi / 2),
    ("step(t - 0.5)/(t - 1.50025)", 1.50025),
    ("0.1*step(t - 1) + 0.01*tan(t)", math.pi / 2),
    ("sign(t - 1)/(t - 2.50025)", 2.50025),
    ("step(t - 2)/(t - 2.50025)", 2.50025),
])
def test_a_pole_beside_a_step_is_refused(d, at):
    with pytest.raises(ExperimentError) as info:
        parse_experiment(_file(d), "p.toml")
    msg = str(info.value)
    assert msg.startswith("p.toml: plant.d[0]: ") and "is not continuous at t = " in msg
    assert float(msg.split("at t = ")[1].split(" s")[0]) == pytest.approx(at, abs=5e-4)


@pytest.mark.parametrize("d", [
    "0.5*step(t - 1) - 0.2*sign(t - 2)",         # jumps alone: a disturbance by design
    "step(t - 2)/(t - 1.50025)",                 # 0 until t = 2: the pole is never reached
    "(1 - step(t - 1))*tan(t)",                  # tan only before t = 1
    "step(t - 1)/(t + 1)",
])
def test_steps_and_poles_outside_their_piece_pass(d):
    assert parse_experiment(_file(d), "p.toml").config["plant"]["d"] == [d]


def test_messages_write_functions_as_files_do():
    # The printer is the grammar's: sympy's Abs, Min, Max and E could not be read back.
    from fvsafc.experiments.expressions import expression_text, parse_expression
    from fvsafc.model.plant import t

    for text in ("abs(t - 1)", "min(t, 1)", "max(2, max(t, sin(t)))",
                 "min(3, min(t, max(1, t**2)))", "exp(1)*t", "2*sqrt(abs(t))"):
        expr = parse_expression(text, {"t": t})
        written = expression_text(expr)
        assert not any(name in written for name in ("Abs", "Min", "Max", "E*", "*E"))
        assert parse_expression(written, {"t": t}) == expr, written

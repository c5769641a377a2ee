"""A sweep's first case is the run ``fvsafc simulate FILE`` makes, and ``fvsafc validate``
shows it: a grid value of the initial state that makes f not finite there (x1 = 0 in
``1/x1``) passed as valid, and the run then "diverged at t = 0.001 s" naming a state instead
of the key. It is refused when the file is read, as the file's own initial state is."""

from __future__ import annotations

import pytest
from conftest import one_loop_file

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment

F = "-2*x1 - 0.5*x1dot + 0.1/(x1 + 1)"


def test_a_grid_value_of_the_first_case_is_checked():
    text = one_loop_file(f=F) + '\n[sweep.grid]\n"plant.x1" = [-1.0, 0.2]\n'
    with pytest.raises(ExperimentError) as info:
        parse_experiment(text, "s.toml")
    message = str(info.value)
    assert "plant.f[0] (loop 1) at the first case (case seed 0, plant.x1 = -1)" in message
    assert "is not finite at the initial state (x1 = -1" in message


def test_a_parameter_of_f_in_the_grid_is_checked():
    text = (one_loop_file(f="-2*x1 - 0.5*x1dot + sqrt(c)", plant_tables=(
        "[plant.parameters]\nc = 1.0\n")) + '\n[sweep.grid]\n"plant.c" = [-1.0, 1.0]\n')
    with pytest.raises(ExperimentError, match=r"plant.f\[0\] \(loop 1\) at the first case "
                                              r"\(case seed 0, plant.c = -1\).*complex"):
        parse_experiment(text, "s.toml")


def test_later_cases_and_good_first_cases_pass():
    text = one_loop_file(f=F) + '\n[sweep.grid]\n"plant.x1" = [0.2, -1.0]\n'
    assert parse_experiment(text, "s.toml").n_cases == 2

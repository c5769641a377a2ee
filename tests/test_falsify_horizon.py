"""``falsify.t_final`` is checked as a horizon when the file is read: one that is not a whole
number of control periods (0.0015 s at dt = 1 ms) passed, and every evaluation of the search was
then refused by the simulator; one over the memory ceiling was named ``simulation`` although
``simulation.t_final`` was fine."""

from __future__ import annotations

import pytest

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.experiment import parse_experiment

EXPERIMENT = """\
[experiment]
name = "horizon"

[plant]
example = "example1"

[simulation]
t_final = 0.01

[falsify]
maxiter = 1
popsize = 1
t_final = {t_final}

[falsify.bounds]
"plant.x1" = [-0.1, 0.1]
"""


@pytest.mark.parametrize("t_final, message", [
    ("0.0015", "falsify.t_final: must be a whole number of control periods dt = 0.001, got "
               "0.0015"),
    ("1e-300", "falsify.t_final: must be a whole number of control periods dt = 0.001, got "
               "1e-300"),
    ("1e6", "falsify.t_final: run needs ~"),
])
def test_a_search_horizon_a_run_refuses_is_named(t_final, message):
    with pytest.raises(ExperimentError) as info:
        parse_experiment(EXPERIMENT.format(t_final=t_final), "h.toml")
    assert message in str(info.value), info.value


def test_a_whole_number_of_periods_is_taken():
    exp = parse_experiment(EXPERIMENT.format(t_final="0.002"), "h.toml")
    assert exp.falsify["t_final"] == 0.002

"""A label names only what acts on the runs it heads.

``[plant.noise] start = 5`` over 1-s runs, or ``[plant.variation]`` on a plant whose f and g
hold no parameter (no coefficient to vary), change no run, yet compare's table, figure titles
and budget line read "nominal (noise U[-0.2, 0.2] on d from t = 5 s; coefficients x (1 + 0.3
r(t)))" over runs identical to the plain plant's.
"""

from __future__ import annotations

from conftest import FILE_GAINS  # noqa: E402

from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.subject import subject_from_experiment
from fvsafc.studies.compare import scenario_note


def _plant(f: str, parameters: str = "", start: float = 5.0, amplitude: float = 0.3):
    text = f"""
[plant]
loops = 1
f = ["{f}"]
g = ["0.2*tanh(x1_tau)"]
tau = ["0.1"]
x0 = [0.2, 0.0]
{parameters}
[plant.noise]
low = -0.2
high = 0.2
start = {start}
[plant.variation]
amplitude = {amplitude}
[controller]
reference = ["0.2*sin(t)"]
{FILE_GAINS}
[simulation]
t_final = 1.0
"""
    return subject_from_experiment(parse_experiment(text, "p.toml")).plant("nominal")


def test_noise_after_the_horizon_and_a_variation_of_nothing_are_not_named():
    plant = _plant("-2*x1 - 0.5*x1dot")
    assert scenario_note(plant, 1.0) == ""
    # Noise within the runs is named; so is it when no horizon is given.
    assert scenario_note(plant, 6.0) == "noise U[-0.2, 0.2] on d from t = 5 s"
    assert scenario_note(plant) == "noise U[-0.2, 0.2] on d from t = 5 s"


def test_a_variation_is_named_where_the_plant_has_coefficients():
    varied = _plant("-a*x1 - 0.5*x1dot", "[plant.parameters]\na = 2.0", start=0.5)
    assert scenario_note(varied, 1.0) == (
        "noise U[-0.2, 0.2] on d from t = 0.5 s; coefficients x (1 + 0.3 r(t))")
    still = _plant("-a*x1 - 0.5*x1dot", "[plant.parameters]\na = 2.0", amplitude=0.0)
    assert scenario_note(still, 1.0) == ""

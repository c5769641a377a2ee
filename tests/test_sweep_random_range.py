"""A ``[sweep.random]`` draw over a range beyond the float range is refused by name.

numpy cannot draw uniformly over ``hi - lo`` = inf (``OverflowError``); the file is refused when
it is read, naming the draw, instead of a traceback from ``fvsafc validate`` or a sweep.
"""

from __future__ import annotations

import pytest

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment

FILE = """\
[plant]
loops = 1
f = ["-damp*x1dot"]
g = ["0"]
tau = ["0"]
x0 = [0.5, 0.0]

[plant.parameters]
damp = 0.2

[controller]
kind = "linear-smc"
reference = ["0"]
c = 5.0
K = 20.0
Phi = 0.05

[simulation]
t_final = 0.01

[sweep]
seeds = 2

[sweep.random]
{draw}
"""


@pytest.mark.parametrize("draw", [
    '"plant.damp" = {uniform = [-1e308, 1e308]}',
    '"plant.damp" = {spread = 1e308}',
    '"plant.x0" = {spread = [0.1, 1e308]}',
])
def test_an_infinite_range_is_refused(draw):
    with pytest.raises(ExperimentError, match="range to draw from must be finite"):
        parse_experiment(FILE.format(draw=draw), "huge.toml")


@pytest.mark.parametrize("draw", [
    '"plant.damp" = {uniform = [-1e307, 1e307]}',
    '"plant.damp" = {spread = 0.1}',
    '"plant.damp" = {normal = [0.2, 0.01]}',
])
def test_a_finite_range_is_kept(draw):
    exp = parse_experiment(FILE.format(draw=draw), "fine.toml")
    assert len(exp.draw(0)) == 1

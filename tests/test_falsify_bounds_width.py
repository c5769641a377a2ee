"""A search box wider than a float is refused when the file is read: [-1e308, 1e308] passed
lo < hi, scipy's differential evolution overflowed computing its width (a RuntimeWarning), every
point became -inf, and ``falsify --json`` printed ``"plant.x1": -Infinity`` as the worst case.
``[sweep.random]`` uniform ranges were refused so already."""

from __future__ import annotations

import pytest

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.experiment import parse_experiment

EXPERIMENT = """\
[experiment]
name = "wide"

[plant]
example = "example1"

[simulation]
t_final = 0.01

[falsify]
maxiter = 1
popsize = 1

[falsify.bounds]
"plant.x1" = {box}
"""


@pytest.mark.parametrize("box", ["[-1e308, 1e308]", "[-1.7e308, 1e308]"])
def test_a_box_of_infinite_width_is_named(box):
    message = r"falsify\.bounds\.'plant\.x1': needs lo < hi, hi - lo finite \(below 1\.8e308\)"
    with pytest.raises(ExperimentError, match=message):
        parse_experiment(EXPERIMENT.format(box=box), "wide.toml")


def test_a_wide_finite_box_is_taken():
    exp = parse_experiment(EXPERIMENT.format(box="[-1e300, 1e300]"), "wide.toml")
    assert exp.falsify["bounds"]["plant.x1"] == [-1e300, 1e300]

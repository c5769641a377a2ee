"""A refusal of a per-loop expression names the loop as well as the array index: on a
three-loop file loop 3's bad reference was refused as 'controller.reference[2]' (0-based) and
its bad gain table as 'controller.loop[3]' (1-based), so one of the two read as the wrong
loop."""

from __future__ import annotations

import pytest

from fvsafc.experiments.experiment import ExperimentError, parse_experiment

BASE = """
[plant]
loops = 3
f = ["-x1dot", "-x2dot", "{f3}"]
g = ["0", "0", "0"]
tau = ["0", "0", "0"]
x0 = [0.1, 0.0, 0.1, 0.0, 0.5, 0.0]
[controller]
reference = ["0", "0", "{ref3}"]
sigma1 = 0.5
sigma2 = 0.05
mu1 = 1.3
mu2 = 1.2
k1 = 120
k2 = 60
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05
"""


@pytest.mark.parametrize("f3, ref3, where", [
    ("-x3dot", "abs(t - 1)", "x.toml: controller.reference[2] (loop 3): 'abs(t - 1)'"),
    ("-x3dot", "sin(", "x.toml: controller.reference[2] (loop 3): cannot parse"),
    ("-x3dot - x4", "0", "x.toml: plant.f[2] (loop 3): cannot parse"),
    ("-1/x3dot", "0", "x.toml: plant.f[2] (loop 3): "),
])
def test_the_loop_of_a_bad_expression_is_named(f3, ref3, where):
    with pytest.raises(ExperimentError) as info:
        parse_experiment(BASE.format(f3=f3, ref3=ref3), "x.toml")
    assert str(info.value).startswith(where), str(info.value)

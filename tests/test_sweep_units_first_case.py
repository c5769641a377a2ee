"""The units a sweep's store records do not hang on its first case's random draws: a draw
refused (a case stored as invalid) left every metric of the summary without its unit."""

from __future__ import annotations

from fvsafc.experiments.schema import load_experiment
from fvsafc.experiments.sweep_units import metric_units, units_info

FILE = """\
[experiment]
name = "one_mass"

[plant]
loops = 1
units = "m"
f = ["-2*x1 - 0.3*x1dot"]
g = ["0.2*x1_tau"]
tau = ["0.1"]
x0 = [0.4, 0.0]

[controller]
kind = "fvsafc"
reference = ["0.5*sin(t)"]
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

[simulation]
t_final = 0.05

[sweep]
seeds = 4

[sweep.random]
"controller.mu2" = { normal = [1.2, 0.5] }
"""


def test_a_refused_first_draw_keeps_the_units(tmp_path):
    path = tmp_path / "f.toml"
    path.write_text(FILE)
    exp = load_experiment(path)
    assert not 1 < exp.draw(next(exp.cases(limit=1)).seed)["controller.mu2"] < 2
    info = units_info(exp)
    assert info == {"output": ["m"], "surface_per_s": [0]}
    units = metric_units(info, 1)
    assert (units["rms"], units["max_abs_u"], units["delta"]) == ("m", "m/s^2", "m")

"""falsify refuses, before the search, an objective of the two-power law (15) on a controller
with none: every evaluation would score 0 and the "worst case" of 0 would be no finding."""

from __future__ import annotations

import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.falsify import falsify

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
kind = "linear-smc"
reference = ["0.5*sin(t)"]
c = 5.0
K = 20.0
Phi = 0.05

[simulation]
t_final = 0.05

[falsify]
objective = "{objective}"
maxiter = 1
popsize = 1

[falsify.bounds]
"plant.x1" = [-0.5, 0.5]
"""


@pytest.mark.parametrize("objective", ["reaching_ratio", "theta_ratio", "layer_invariance",
                                       "error_bounds"])
def test_a_two_power_objective_on_a_saturation_law_is_refused(tmp_path, objective):
    path = tmp_path / "f.toml"
    path.write_text(FILE.format(objective=objective))
    with pytest.raises(ParameterError, match=rf"falsify.objective '{objective}': needs a loop "
                       r"on the two-power reaching law \(15\), and controller kind "
                       r"'linear-smc' has reaching law 'saturation'"):
        falsify(path)
    assert not (tmp_path / "f_worst.toml").exists()


def test_an_override_is_named_and_layer_exit_runs(tmp_path):
    path = tmp_path / "f.toml"
    path.write_text(FILE.format(objective="layer_exit"))
    with pytest.raises(ParameterError, match=r": objective 'theta_ratio': needs a loop"):
        falsify(path, objective="theta_ratio")
    res = falsify(path)
    assert res.evaluations >= 1 and res.evaluation.layer_exit > 0


def test_validate_refuses_the_file_the_search_would_refuse(tmp_path, capsys):
    from fvsafc.cli import main

    path = tmp_path / "f.toml"
    path.write_text(FILE.format(objective="theta_ratio"))
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fvsafc validate: ") and err.count("\n") == 1
    assert "falsify.objective 'theta_ratio': needs a loop on the two-power reaching law" in err
    path.write_text(FILE.format(objective="layer_exit"))
    assert main(["validate", str(path)]) == 0

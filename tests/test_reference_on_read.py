"""A reference that is not finite on the run's grid is refused when the file is read."""

from __future__ import annotations

import pytest

from fvsafc.cli import main
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment

PLANT = """
[plant]
loops = 1
f = ["-x1 - 0.2*x1dot"]
g = ["0.5*tanh(x1_tau)"]
tau = ["0.1"]
x0 = [0.5, 0.0]
[controller]
reference = ["{ref}"]
sigma1 = 0.06
sigma2 = 0.01
mu1 = 1.4
mu2 = 1.3
k1 = 230
k2 = 185
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.01
lambda2 = 0.01
[simulation]
t_final = 2.0
"""


@pytest.mark.parametrize("ref, what, when", [
    ("log(t - 10)", "xd", "0"),          # off the real line from the start
    ("1/(t - 1)", "xd", "1"),            # a pole on the grid
    ("sqrt(1.5 - t)", "xd'", "1.5"),     # xd finite up to 1.5 s, xd' not there
])
def test_a_reference_not_finite_on_the_grid_is_refused_with_its_key(ref, what, when):
    msg = (rf"controller\.reference: the reference of loop 1 \(.*\): {what} is not finite at "
           rf"t = {when} s")
    with pytest.raises(ExperimentError, match=msg):
        parse_experiment(PLANT.format(ref=ref))


def test_bound_and_validate_name_the_reference_instead_of_a_traceback(tmp_path, capsys):
    path = tmp_path / "bad_ref.toml"
    path.write_text(PLANT.format(ref="log(t - 10)"))
    assert main(["validate", str(path)]) == 1
    assert main(["bound", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("controller.reference: the reference of loop 1") == 2


def test_a_finite_reference_still_reads():
    exp = parse_experiment(PLANT.format(ref="sin(t)/4"))
    assert exp.config["controller"]["reference"] == ["sin(t)/4"]

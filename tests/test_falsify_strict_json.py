"""``fvsafc falsify --json`` prints strict JSON: a worst case that diverged scores inf on every
objective, which was printed as the token ``Infinity`` (not JSON; ``json.loads`` with
``parse_constant`` refusing it, or any strict parser, failed); now ``null``, as every other
``--json`` of the command line."""

from __future__ import annotations

import json

from fvsafc.cli import main

#: A pendulum started so far out that every run of the search diverges.
EXPERIMENT = """\
[experiment]
name = "far-out"

[plant]
loops = 1
f = ["-a*sin(x1)"]
g = ["-c*x1dot_tau"]
tau = ["0.5 + 0.2*sin(t)"]
x0 = [0.5, 0.0]

[plant.parameters]
a = 9.81
c = 0.5

[controller]
kind = "fvsafc"
reference = ["sin(t)/4"]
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
t_final = 0.05

[falsify]
maxiter = 1
popsize = 1

[falsify.bounds]
"plant.x1" = [1e5, 1e6]
"""


def _refuse(token: str):
    raise ValueError(f"not JSON: {token}")


def test_a_diverged_worst_case_is_strict_json(tmp_path, capsys):
    exp = tmp_path / "far.toml"
    exp.write_text(EXPERIMENT)
    assert main(["falsify", str(exp), "--json", "--save", str(tmp_path / "w.toml")]) == 0
    out = json.loads(capsys.readouterr().out, parse_constant=_refuse)
    ev = out["evaluation"]
    assert ev["diverged"] is True and "diverged" in ev["error"]
    assert ev["reaching_ratio"] is None and ev["layer_exit"] is None
    assert (tmp_path / "w.toml").is_file()

"""A plant claim on a loop that never enters its tail-based layer says "never", not
"at inf s" and "max |s|/delta = inf" (ratios of a check that never started)."""

from __future__ import annotations

import json

from fvsafc.cli import main

# One loop whose tail-based layer is far below anything sampled: with omega2 = 0.02,
# delta2 = (D/k2)^(1/omega2) is about 1e-28, so |s| never enters it.
STIFF = """
[plant]
loops = 1
f = ["-a*sin(3*x1)*(1 + 0.01*abs(x1dot)) - c*x1dot*abs(x1dot)"]
g = ["b*tanh(5*x1_tau)"]
tau = ["0.001"]
d = ["50*sin(20*t)"]
x0 = [1.5, 0.0]

[plant.parameters]
a = 2000.0
b = 800.0
c = 5.0

[controller]
reference = ["sin(2*t)"]
sigma1 = 0.02
sigma2 = 0.005
mu1 = 1.02
mu2 = 1.01
k1 = 3000
k2 = 2000
omega1 = 2.95
omega2 = 0.02
lambda1 = 0.001
lambda2 = 0.001

[simulation]
t_final = 1.0
"""


def test_a_loop_that_never_enters_is_said_to_never_enter(tmp_path, capsys):
    path = tmp_path / "stiff.toml"
    path.write_text(STIFF)
    assert main(["verify", str(path), "--only", "theorem1.reaching,layers.closed-loop",
                 "--json", "-q"]) == 0
    claims = {c["id"]: c for c in json.loads(capsys.readouterr().out)["claims"]}
    reach, layer = claims["theorem1.reaching"], claims["layers.closed-loop"]
    assert reach["verdict"] == layer["verdict"] == "refuted"
    assert "reached: loop 1 never (delta " in reach["evidence"], reach["evidence"]
    assert "loop 1: never enters |s| <= delta = " in layer["evidence"], layer["evidence"]
    for c in (reach, layer):
        assert "inf" not in c["evidence"].split("; self-consistent")[0], c["evidence"]

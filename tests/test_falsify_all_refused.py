"""A search whose every point is refused (a delay negative over the whole box) is an error
naming the first point and its reason, and writes no replay file: it had reported a "worst
case" of 0 on every objective, exited 0 and saved a replay file that ``fvsafc simulate``
refuses."""

from __future__ import annotations

from fvsafc.cli import main

EXPERIMENT = """\
[experiment]
name = "negative-delay"

[plant]
loops = 1
f = ["-a*sin(x1)"]
g = ["-c*x1dot_tau"]
tau = ["tau_b + 0.2*sin(t)"]
x0 = [0.5, 0.0]

[plant.parameters]
a = 9.81
c = 0.5
tau_b = 0.5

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
"plant.tau_b" = {box}
"""


def _file(tmp_path, box: str):
    path = tmp_path / "neg.toml"
    path.write_text(EXPERIMENT.format(box=box))
    return path


def test_a_box_of_refused_points_is_an_error_and_writes_nothing(tmp_path, capsys):
    path = _file(tmp_path, "[-5.0, -4.0]")
    assert main(["falsify", str(path), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, (out, err)
    assert ("falsify.bounds: every one of the 10 points of the search was refused, so there is "
            "no worst case (nothing written); the first, plant.tau_b = -4." in err), err
    assert "tau_1(t) must be >= 0" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["neg.toml"]


def test_a_box_with_runnable_points_still_gives_its_worst_case(tmp_path, capsys):
    path = _file(tmp_path, "[-5.0, 1.0]")
    assert main(["falsify", str(path)]) == 0
    assert "wrote " in capsys.readouterr().out
    assert (tmp_path / "neg_worst.toml").is_file()

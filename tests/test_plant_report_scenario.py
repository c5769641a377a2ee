"""The plant report's "Plant and controller studied" names the file's disturbance noise and
coefficient variation: it had listed f, g, tau, d and the gains only and said "every number
above is the one the runs below use", while the runs added [plant.noise] to d and varied the
coefficients by [plant.variation]."""

from __future__ import annotations

from fvsafc.experiments.schema import load_experiment
from fvsafc.experiments.subject import subject_from_experiment
from fvsafc.report.plant_report import _studied

FILE = """
[plant]
loops = 1
f = ["-a*sin(x1) - 0.2*x1dot"]
g = ["0.1*x1_tau"]
tau = ["0.02 + 0.01*sin(t)"]
x0 = [0.1, 0.0]
[plant.parameters]
a = 9.81
[plant.noise]
low = -0.1
high = 0.1
start = 1.0
[plant.variation]
amplitude = 0.2
cutoff_hz = 0.5
[controller]
reference = ["0.5*sin(t)"]
sigma1 = 0.5
sigma2 = 0.05
mu1 = 1.4
mu2 = 1.3
k1 = 150
k2 = 80
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05
"""


def _studied_of(tmp_path, text: str):
    path = tmp_path / "p.toml"
    path.write_text(text)
    subject = subject_from_experiment(load_experiment(path))
    return _studied(subject, subject.controllers(subject.eps_source))


def test_noise_and_variation_are_stated_in_the_text_and_the_data(tmp_path):
    lines, data = _studied_of(tmp_path, FILE)
    text = "\n".join(lines)
    assert ("Disturbance noise (plant.noise): uniform on [-0.1, 0.1] added to each d_i after "
            "t = 1 s") in text, text
    assert "Coefficient variation (plant.variation): every coefficient times 1 + 0.2 r(t)" in text
    assert "cut-off 0.5 Hz" in text and "order 2" in text, text
    assert data["noise"] == {"low": -0.1, "high": 0.1, "start": 1.0}
    assert data["variation"] == {"amplitude": 0.2, "cutoff_hz": 0.5, "order": 2}


def test_a_plant_without_them_says_nothing_of_them(tmp_path):
    plain = FILE.split("[plant.noise]")[0] + "[controller]" + FILE.split("[controller]")[1]
    lines, data = _studied_of(tmp_path, plain)
    text = "\n".join(lines)
    assert "noise" not in text and "variation" not in text, text
    assert data["noise"] is None and data["variation"] is None


def test_validate_states_them_in_the_report_s_words(tmp_path, capsys):
    # One wording (CoefficientVariation.describe, DisturbanceNoise.describe) for validate and
    # the report; validate had printed the raw tables ({'low': -0.1, ...}).
    from fvsafc.cli import main

    path = tmp_path / "p.toml"
    path.write_text(FILE + '\n[falsify]\nobjective = "layer_exit"\n[falsify.bounds]\n'
                           '"plant.a" = [5.0, 12.5]\n')
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    lines, _ = _studied_of(tmp_path, FILE)
    report = "\n".join(lines)
    noise = next(line for line in out.splitlines() if "disturbance noise" in line)
    variation = next(line for line in out.splitlines() if "coefficient variation" in line)
    assert noise.split(": ", 1)[1] in report and "{" not in noise, noise
    assert variation.split(": ", 1)[1] in report and "{" not in variation, variation
    assert "falsify: objective layer_exit, box plant.a in [5, 12.5]" in out, out

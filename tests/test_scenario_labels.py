"""A variant's label says what its plant adds: a user plant's only variant is "nominal" (the
file as written) even with noise on, and the tables, figures and budget line called it just
that."""

from __future__ import annotations

from conftest import FILE_GAINS  # noqa: E402

from fvsafc.examples import paper
from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.subject import subject_from_experiment
from fvsafc.studies.compare import scenario_note
from fvsafc.studies.compare_result import ComparisonResult
from fvsafc.studies.compare_tables import format_table

NOISY = """
[experiment]
name = "noisy"
[plant]
loops = 1
f = ["-a*x1 - 0.5*x1dot"]
g = ["0.2*tanh(x1_tau)"]
tau = ["0.1"]
x0 = [0.2, 0.0]
[plant.parameters]
a = 2.0
[plant.noise]
low = -0.2
high = 0.3
start = 1.5
[plant.variation]
amplitude = 0.25
[controller]
reference = ["0.2*sin(t)"]
""" + FILE_GAINS


def test_the_note_names_noise_and_variation():
    assert scenario_note(paper.example1()) == ""
    assert scenario_note(paper.get_example("example1", variant="varying")[0]) \
        == "coefficients x (1 + 0.5 r(t))"
    assert scenario_note(paper.example2()) == "noise U[0, 0.5] on d from t = 3 s"
    subject = subject_from_experiment(parse_experiment(NOISY, "noisy.toml"))
    assert scenario_note(subject.plant("nominal")) == (
        "noise U[-0.2, 0.3] on d from t = 1.5 s; coefficients x (1 + 0.25 r(t))")


def test_the_table_heads_its_variant_with_the_note():
    plain = ComparisonResult("p", ("nominal",), (), (0,), 1.0, "oracle", [], {})
    assert plain.label("nominal") == "nominal"
    assert format_table(plain).startswith("**p / nominal** (")
    noisy = ComparisonResult("p", ("nominal",), (), (0,), 1.0, "oracle", [], {},
                             scenarios={"nominal": "noise U[0, 0.5] on d from t = 3 s"})
    assert format_table(noisy).startswith("**p / nominal (noise U[0, 0.5] on d from t = 3 s)**")
    assert noisy.as_dict()["scenarios"] == {"nominal": "noise U[0, 0.5] on d from t = 3 s"}

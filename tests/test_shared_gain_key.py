"""An inadmissible gain of ``[controller]`` (shared by every loop) is named by its own key.

``mu2 = 2.3`` was refused under "controller.k1, k2, lambda1, lambda2, mu1, mu2, omega1,
omega2, sigma1, sigma2": every shared gain of the file, whichever the admissible sets refused.
"""

from __future__ import annotations

import pytest
from conftest import FILE_GAINS, one_loop_file  # noqa: E402

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment


@pytest.mark.parametrize("written, replaced, key, words", [
    ("mu2 = 1.2", "mu2 = 2.3", "controller.mu2", "mu2 must lie in (1, 2), got 2.3"),
    ("omega1 = 1.1", "omega1 = 3.5", "controller.omega1",
     "omega1 must lie in (1, 3), got 3.5"),
    ("k1 = 120", "k1 = -5", "controller.k1", "k1 must be > 0, got -5"),
    ("lambda2 = 0.05", "lambda2 = 0.05\nalpha1 = 4", "controller.alpha1",
     "alpha1 must be an odd positive integer, got 4"),
    # A constraint between two gains names both.
    ("mu2 = 1.2", "mu2 = 1.35", "controller.mu1, mu2", "mu1 must be > mu2 = 1.35, got 1.3"),
])
def test_the_refused_shared_gain_is_named(written, replaced, key, words):
    text = one_loop_file()
    assert written in text
    with pytest.raises(ExperimentError) as err:
        parse_experiment(text.replace(written, replaced), "g.toml")
    message = str(err.value)
    assert message.startswith(f"g.toml: {key}: the shared gains must be admissible")
    assert message.endswith(words)


def _two_loop_file(loop1: str, loop2: str) -> str:
    shared = "\n".join(line for line in FILE_GAINS.splitlines()
                       if not line.startswith(("k1", "k2")))
    return f"""
[plant]
loops = 2
f = ["-2*x1 - 0.5*x1dot", "-x2 - x2dot"]
g = ["0.2*tanh(x1_tau)", "0"]
tau = ["0.1", "0"]
x0 = [0.2, 0.0, -0.1, 0.0]

[controller]
reference = ["0.2*sin(t)", "0.1*cos(t)"]
{shared}

[[controller.loop]]
{loop1}

[[controller.loop]]
{loop2}

[simulation]
t_final = 2.0
"""


@pytest.mark.parametrize("loop1, loop2, key, words", [
    # Loop 1's own k1 was refused as "controller.lambda1, lambda2, mu1, ...: the shared gains
    # must be admissible", naming every shared gain and none of the one refused.
    ("k1 = -200\nk2 = 60", "k1 = 100\nk2 = 50", "controller.loop[1]",
     "k1 must be > 0, got -200"),
    ("k1 = 120\nk2 = 0", "k1 = 100\nk2 = 50", "controller.loop[1]", "k2 must be > 0, got 0"),
])
def test_a_refused_loop_override_is_named_by_its_loop(loop1, loop2, key, words):
    with pytest.raises(ExperimentError) as err:
        parse_experiment(_two_loop_file(loop1, loop2), "g.toml")
    assert str(err.value) == f"g.toml: {key}: {words}"


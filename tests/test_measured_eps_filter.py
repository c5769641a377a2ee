"""The measured eps source differentiates the velocity by a forward-Euler dirty derivative
stepped once per control period: its error decays by 1 - dt/filter_time per step, so a time
constant of dt/2 or less never settles (at dt/2) or grows geometrically (below). Such a run is
refused before it starts, naming the key and the value, instead of diverging."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import fvsafc_controller
from fvsafc.control.params import FVSAFCParams
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation.simulator import simulate, simulate_batch

GAINS = FVSAFCParams.from_flat(sigma1=0.1, sigma2=0.02, mu1=1.3, mu2=1.2, k1=150, k2=80,
                               omega1=1.1, omega2=0.4, lambda1=0.05, lambda2=0.05)

FILE = """
[plant]
loops = 1
f = ["-x1 - 0.1*x1dot"]
g = ["0.3*cos(x1_tau)"]
tau = ["0.2"]
x0 = [1.0, 0.0]

[controller]
eps_source = "{source}"
filter_time = {filter_time}
reference = ["0.5*sin(2*t)"]
sigma1 = 0.1
sigma2 = 0.02
mu1 = 1.3
mu2 = 1.2
k1 = 150
k2 = 80
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05

[simulation]
t_final = 1.0
"""


def _plant() -> Plant:
    x1, x1dot = state(1)
    return Plant("p", f=(-x1 - x1dot / 10,), g=(sp.cos(delayed(1)[0]) * 3 / 10,),
                 tau=(sp.Rational(1, 5),), x0=(1.0, 0.0))


def _ctrl(filter_time: float, eps_source: str = "measured"):
    return fvsafc_controller(GAINS, sp.sin(2 * t) / 2, n_states=2, eps_source=eps_source,
                             filter_time=filter_time)


@pytest.mark.parametrize("filter_time", [4e-4, 5e-4, 1e-6])
def test_simulate_refuses_a_filter_time_of_half_the_period_or_less(filter_time):
    msg = (r"loop 1: filter_time of the measured eps must be > dt/2 = 0.0005 s \(its "
           r"forward-Euler dirty derivative is unstable at or below it\), got "
           f"{filter_time:g}")
    with pytest.raises(ParameterError, match=msg):
        simulate(_plant(), [_ctrl(filter_time)], 1.0, dt=1e-3)
    with pytest.raises(ParameterError, match=msg):
        simulate_batch(_plant(), [_ctrl(filter_time)], np.zeros((1, 2)),
                       np.zeros((1, 1, 2, 9)), 1.0, dt=1e-3)


def test_the_bound_follows_the_period():
    # At dt = 0.5 ms the bound is 2.5e-4 s: 2e-4 s is refused there, naming that bound.
    with pytest.raises(ParameterError, match=r"> dt/2 = 0.00025 s .*got 0.0002"):
        simulate(_plant(), [_ctrl(2e-4)], 0.01, dt=5e-4)


def test_a_file_with_such_a_filter_time_is_refused_at_its_key():
    with pytest.raises(ExperimentError, match=r"controller.filter_time: .*must be > dt/2 = "
                                              r"0.0005 s.*got 1e-06"):
        parse_experiment(FILE.format(source="measured", filter_time=1e-6), "f.toml")
    # Just above dt/2 the filter is stable; an oracle-eps loop never steps the filter.
    parse_experiment(FILE.format(source="measured", filter_time=6e-4), "f.toml")
    parse_experiment(FILE.format(source="oracle", filter_time=1e-6), "f.toml")

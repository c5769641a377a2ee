"""Shared test configuration.

- Hypothesis profiles: ``ci`` (default; derandomized, no database, no deadline) and ``thorough``
  (many more examples), chosen with ``--thorough`` or ``FVSAFC_HYPOTHESIS_PROFILE``.
- ``np.seterr(all="raise")`` in every test, so a silent NaN or overflow fails.
- ``slow`` tests run by default; ``-m "not slow"`` skips them for a quick loop.
- ``synthetic_run``: a factory of two-loop :class:`SimResult` objects of seeded random traces,
  for tests of what a result does with its data (saving, plotting, checks), not of a run.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

#: Hand-picked gains (not tuned) of every named controller, for quick baseline runs.
QUICK_GAINS = {
    "fvsafc": {},
    "fvsafc-tuned": {"k1": 200.0, "sigma2": 0.04},
    "linear-smc": {"c": 10.0, "K": 100.0, "Phi": 0.2},
    "linear-smc-sgn": {"c": 10.0, "K": 100.0},
    "gd-fuzzy": {"c": 10.0, "K": 100.0, "Phi": 0.2, "gamma": 300.0},
    "fvsafc-gd": {"gamma": 100.0},
    "fvsafc-linear-reach": {"k": 200.0},
    # The paper's pair by name: the gains of (2), (15) and (14) of Example 2's first cart.
    "sliding": {"sigma1": 0.06, "sigma2": 0.01, "mu1": 1.4, "mu2": 1.3, "k1": 230.0,
                "k2": 185.0, "omega1": 1.1, "omega2": 0.4, "lambda1": 0.01, "lambda2": 0.01},
}

#: FVSAFC gains of a user plant's [controller] table (those of analysis/plants/coupled.toml),
#: for experiment-file texts in tests.
FILE_GAINS = """sigma1 = 0.5
sigma2 = 0.05
mu1 = 1.3
mu2 = 1.2
k1 = 120
k2 = 60
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05
"""


def tiny_sweep(grid: str | None = None) -> str:
    """A sweep file of Example 1 over 2 seeds at 0.1 s, for store and sweep checks; ``grid``
    (TOML text of an array) sweeps ``controller.k1`` over it too."""
    text = ('[experiment]\nname = "tiny"\n[plant]\nexample = "example1"\n[simulation]\n'
            't_final = 0.1\n[sweep]\nseeds = 2\n')
    return text if grid is None else text + f'[sweep.grid]\n"controller.k1" = {grid}\n'


def one_loop_file(*, d: str = "0.1*sin(3*t)", reference: str = "0.2*sin(t)", tau: str = "0.1",
                  t_final: float = 3.0, f: str = "-2*x1 - 0.5*x1dot", plant_tables: str = ""
                  ) -> str:
    """An experiment file of a one-loop user plant with :data:`FILE_GAINS`, for file checks.

    ``plant_tables`` is TOML placed after the plant's keys (``[plant.parameters]``,
    ``[plant.noise]``, ...).
    """
    return f"""
[plant]
loops = 1
f = ["{f}"]
g = ["0.2*tanh(x1_tau)"]
tau = ["{tau}"]
d = ["{d}"]
x0 = [0.2, 0.0]
{plant_tables}
[controller]
reference = ["{reference}"]
{FILE_GAINS}
[simulation]
t_final = {t_final}
"""


settings.register_profile(
    "ci", derandomize=True, database=None, deadline=None, max_examples=60, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile(
    "thorough", derandomize=False, database=None, deadline=None, max_examples=3000,
    print_blob=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def pytest_addoption(parser):
    parser.addoption("--thorough", action="store_true",
                     help="use the 'thorough' hypothesis profile (many more examples)")


def pytest_configure(config):
    profile = "thorough" if config.getoption("--thorough") else os.environ.get(
        "FVSAFC_HYPOTHESIS_PROFILE", "ci")
    settings.load_profile(profile)


@pytest.fixture(autouse=True)
def _raise_on_float_errors():
    old = np.seterr(all="raise")
    yield
    np.seterr(**old)


@pytest.fixture(scope="session")
def synthetic_run():
    """Factory ``make(n, **fields)``: a two-loop, four-state SimResult of ``n`` samples.

    The traces are seeded normal draws (seed 0), units ("m", "rad"); ``fields`` override any
    field (``status``, ``message``, ...).
    """
    from fvsafc.simulation.result import SimResult

    def make(n: int, **fields):
        rng = np.random.default_rng(0)

        def loop():
            return rng.normal(size=(n, 2))

        base = dict(t=np.arange(n) * 1e-3, x=rng.normal(size=(n, 4)), xd=loop(), e=loop(),
                    edot=loop(), s=loop(), u=loop(), eps=loop(), fhat=loop(), ghat=loop(),
                    v_norm=loop(), x_final=np.zeros(4), metrics=None, delta=None, plant="p",
                    controllers=("a", "b"), eps_source=("oracle", "oracle"), seed=0,
                    dt=1e-3, substeps=1, wall_time_s=0.0, units=("m", "rad"))
        return SimResult(**{**base, **fields})

    return make

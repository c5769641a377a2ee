"""The disturbance noise and the history for t <= 0 refuse what they cannot use, by name and
value, before the run: infinite noise bounds (the uniform draw overflowed), a NaN start (noise
from t = 0, silently), a history that is neither 'constant' nor a callable, or whose values
are not numbers."""

from __future__ import annotations

import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.examples.paper import get_example
from fvsafc.model.plant import DisturbanceNoise
from fvsafc.simulation.delay_history import history_buffers
from fvsafc.simulation.simulator import simulate


@pytest.mark.parametrize("kw, message", [
    ({"low": -np.inf, "high": np.inf}, "low must be finite, got -inf"),
    ({"high": np.inf}, "high must be finite, got inf"),
    ({"start": float("nan")}, "start must be finite, got nan"),
    ({"low": float("nan")}, "low must be finite, got nan"),
])
def test_noise_refuses_non_finite_bounds_and_start(kw, message):
    with pytest.raises(ParameterError, match=message):
        DisturbanceNoise(**kw)


def test_finite_noise_still_draws_after_its_start():
    noise = DisturbanceNoise(0.0, 0.5, 0.002).table(2, 5, 1e-3, np.random.default_rng(0))
    assert np.all(noise[:3] == 0) and np.all(noise[3:] > 0)


@pytest.mark.parametrize("history, message", [
    (5, "history must be 'constant' or a callable, got int 5"),
    (np.zeros(3), "history must be 'constant' or a callable, got ndarray"),
    (lambda ts: [["a"] * 2] * len(ts), r"history\(t\) must return an array of numbers of shape "
                                       r"\(len\(t\), 2\), got list"),
])
def test_history_of_the_wrong_kind_is_named(history, message):
    with pytest.raises(ParameterError, match=message):
        history_buffers(history, np.zeros(2), 1e-3, 4, 10)


def test_simulate_names_a_history_that_is_not_callable():
    plant, ctrls = get_example("example2")
    with pytest.raises(ParameterError, match="history must be 'constant' or a callable, got int"):
        simulate(plant, ctrls, 0.1, history=5)


def test_a_history_that_does_not_end_at_x0_is_refused():
    x0 = np.array([0.5, 0.0])
    with pytest.raises(ParameterError, match=r"history\(0\) must equal the plant's initial "
                                             r"state x0 .*got history\(0\)\[0\] = 1.5 against "
                                             r"x0\[0\] = 0.5"):
        history_buffers(lambda ts: np.tile(x0 + [1.0, 0.0], (len(ts), 1)), x0, 1e-3, 4, 10)
    # One ending at x0 (to round-off) is taken as given.
    xs, _, _, x_init = history_buffers(
        lambda ts: np.column_stack([0.5 + 0.2 * np.sin(ts) + 1e-15, 0.2 * np.cos(ts) - 0.2]),
        x0, 1e-3, 4, 10)
    assert x_init[0] == 0.5 + 1e-15 and xs[0, 0] == pytest.approx(0.5 + 0.2 * np.sin(-4e-3))

"""The disturbance noise and the history for t <= 0 refuse what they cannot use, by name and
value, before the run: infinite noise bounds (the uniform draw overflowed), a NaN start (noise
from t = 0, silently)."""

from __future__ import annotations

import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import DisturbanceNoise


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

"""``fvsafc export c --check`` judges each loop's trace against its own scale: a loop whose
values are small (a cart in m beside a wheel in deg, u of 30 m/s^2 beside 7000 deg/s^2) must
not pass a deviation beyond the tolerance because another loop's values are large."""

from __future__ import annotations

import math

import numpy as np

from fvsafc.deploy.check import TOLERANCE, _deviation, verdict


def _traces():
    t = np.linspace(0.0, 1.0, 1001)
    sim = np.column_stack([30.0 * np.sin(t), 40.0 * np.cos(t), 7000.0 * np.exp(-t)])
    return sim


def test_a_small_loop_is_judged_against_its_own_scale():
    sim = _traces()
    c = sim.copy()
    c[:, 0] += 1e-7                                  # loop 1: 1e-7 / 30 = 3.3e-9 of its scale
    d = _deviation(sim, c)
    assert d["column"] == 0
    assert math.isclose(d["relative"], 1e-7 / np.max(np.abs(sim[:, 0])), rel_tol=1e-6)
    assert d["relative"] > TOLERANCE
    assert math.isclose(d["relative"], d["max_abs"] / d["scale"])
    dev = {key: _deviation(sim, sim) for key in ("s", "v_norm")}
    shadow = {"u": d, **dev}
    assert verdict(shadow, shadow, shadow)[0] == "failed"


def test_round_off_on_every_loop_still_passes():
    sim = _traces()
    c = sim * (1 + 1e-15)
    d = _deviation(sim, c)
    assert d["relative"] <= 1e-14
    same = {key: d for key in ("u", "s", "v_norm")}
    assert verdict(same, same, same)[0] == "passed"


def test_a_non_finite_column_is_the_worst_and_a_zero_column_is_absolute():
    sim = _traces()
    c = sim.copy()
    c[5, 1] = np.nan
    assert math.isnan(_deviation(sim, c)["relative"]) and _deviation(sim, c)["column"] == 1
    c = sim.copy()
    c[5, 2] = np.inf
    assert _deviation(sim, c)["relative"] == math.inf
    zero = np.zeros((10, 2))
    other = zero.copy()
    other[3, 1] = 1e-20
    assert _deviation(zero, other) == {"max_abs": 1e-20, "scale": 0.0, "relative": 1e-20,
                                       "column": 1}
    assert _deviation(np.zeros((0, 2)), np.zeros((0, 2)))["relative"] == 0.0
    # One-dimensional traces (one loop) are one column.
    assert _deviation(np.ones(4), np.ones(4) * 2)["relative"] == 1.0

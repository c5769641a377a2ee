"""Metrics on signals with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fvsafc.simulation.metrics import Metrics, band_settle_time, chattering_index, compute_metrics, control_energy, first_entry_time, max_abs, reaching_time, rms

DT = 1e-3
T = np.arange(0.0, 10.0, DT)  # the paper's 1 ms sampling over 10 s


# ---------------------------------------------------------------------------- RMS (38)
@pytest.mark.parametrize("amplitude, periods", [(1.0, 1), (0.3, 5), (2.0, 20)])
def test_rms_of_sine_over_whole_periods(amplitude, periods):
    n = 1000 * periods
    t = np.arange(n) / 1000.0
    err = amplitude * np.sin(2 * np.pi * t)
    assert rms(t, err) == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)


def test_rms_per_loop_and_is_sample_mean():
    err = np.stack([np.full(T.size, 0.1), np.where(np.arange(T.size) % 2, 3.0, -3.0)], axis=1)
    np.testing.assert_allclose(rms(T, err), [0.1, 3.0], rtol=1e-12)
    # Sample RMS: a non-uniform grid does not weight samples by their spacing.
    t = np.array([0.0, 0.1, 5.0])
    assert rms(t, [1.0, 1.0, 4.0]) == pytest.approx(math.sqrt(6.0))


# ---------------------------------------------------------------------------- band times
@pytest.mark.parametrize("a, band", [(2.0, 5e-3), (0.5, 5e-3), (1.0, 1e-2)])
def test_settle_time_of_exponential_decay(a, band):
    sig = a * np.exp(-T)
    expected = math.log(a / band)
    assert abs(band_settle_time(T, sig, band) - expected) <= DT
    assert abs(band_settle_time(T, -sig, band) - expected) <= DT
    # A monotone decay enters once and stays: entry one sample after the last exit.
    assert first_entry_time(T, sig, band) == pytest.approx(band_settle_time(T, sig, band) + DT)


def test_settle_time_is_last_exit_not_first_entry():
    sig = np.exp(-T) * np.cos(2 * np.pi * T)
    settle = band_settle_time(T, sig, 5e-3)
    first = first_entry_time(T, sig, 5e-3)
    # Near the first zero of the cosine, where |cos(2 pi t)| = 5e-3 e^t.
    assert abs(first - (0.25 - math.asin(5e-3 * math.exp(0.25)) / (2 * math.pi))) <= DT
    assert first < settle <= math.log(1 / 5e-3)
    assert np.all(np.abs(sig[T > settle]) <= 5e-3)
    assert abs(sig[T == settle][0]) > 5e-3


def test_settle_time_edge_cases_and_loops():
    inside = np.full(T.size, 1e-3)
    never = np.full(T.size, 1.0)
    assert band_settle_time(T, inside) == 0.0
    assert band_settle_time(T, never) == math.inf
    # Outside only at the last sample: not settled within the run.
    late = inside.copy()
    late[-1] = 1.0
    assert band_settle_time(T, late) == math.inf
    res = band_settle_time(T, np.stack([inside, never, np.exp(-T)], axis=1), 5e-3)
    assert res[0] == 0.0 and res[1] == math.inf
    assert abs(res[2] - math.log(200)) <= DT
    # Per-loop bands.
    res = band_settle_time(T, np.stack([np.exp(-T)] * 2, axis=1), [1e-2, 1e-3])
    np.testing.assert_allclose(res, [math.log(100), math.log(1000)], atol=DT)


def test_first_entry_of_cosine():
    assert first_entry_time(T, np.cos(T), 0.5) == pytest.approx(math.pi / 3, abs=DT)
    assert first_entry_time(T, np.full(T.size, 2.0), 0.5) == math.inf
    assert first_entry_time(T, np.zeros(T.size), 0.5) == 0.0


def test_reaching_time_with_per_loop_layer():
    s = np.stack([np.exp(-T), 2 * np.exp(-2 * T)], axis=1)
    res = reaching_time(T, s, np.array([1e-2, 1e-1]))
    np.testing.assert_allclose(res, [math.log(100), math.log(20) / 2], atol=DT)


# ---------------------------------------------------------------------------- control effort
def test_chattering_of_square_wave():
    k, f = 3.0, 5.0
    u = k * (-1.0) ** np.floor(2 * f * T + 0.5)  # switches at odd multiples of 1/(4f)
    switches = int(np.count_nonzero(np.diff(u)))
    assert chattering_index(T, u) == pytest.approx(2 * k * switches / T[-1], rel=1e-12)
    assert chattering_index(T, u) == pytest.approx(4 * k * f, rel=1e-3)


def test_chattering_of_smooth_control_is_mean_abs_derivative():
    a, w = 2.0, 2 * np.pi
    u = a * np.sin(w * T)
    assert chattering_index(T, u) == pytest.approx(2 * a * w / np.pi, rel=1e-3)
    assert chattering_index(T, np.full(T.size, 7.0)) == 0.0


def test_energy_and_peak():
    t = np.linspace(0.0, 2.0, 2001)
    assert control_energy(t, np.full(t.size, 3.0)) == pytest.approx(18.0, rel=1e-14)
    # Trapezoid rule is exact for sin^2 on a uniform grid over whole periods.
    assert control_energy(t, 2 * np.sin(2 * np.pi * t)) == pytest.approx(4.0, rel=1e-12)
    u = np.stack([np.sin(t), -5 * np.cos(t)], axis=1)
    np.testing.assert_allclose(max_abs(u), [1.0, 5.0])
    assert max_abs(-np.linspace(0, 4, 9)) == 4.0


# ---------------------------------------------------------------------------- summary
def _run(n_loops=2):
    e = np.stack([0.5 * np.exp(-3 * T), 0.2 * np.exp(-T)], axis=1)[:, :n_loops]
    edot = np.stack([-1.5 * np.exp(-3 * T), -0.2 * np.exp(-T)], axis=1)[:, :n_loops]
    s = e + 0.5 * edot
    u = np.stack([np.sin(T), np.ones(T.size)], axis=1)[:, :n_loops]
    return e, edot, s, u


def test_compute_metrics_and_json_round_trip():
    e, edot, s, u = _run()
    s = s.copy()
    s[:, 1] = 1.0  # never reaches nor settles
    m = compute_metrics(T, e, edot, s, u, delta=[1e-2, 1e-2])
    assert isinstance(m, Metrics) and m.n_loops == 2
    assert m.rms == pytest.approx(tuple(rms(T, e)))
    assert abs(m.settle_time["e"][0] - math.log(100) / 3) <= DT
    assert m.settle_time["s"][1] == math.inf and m.reach_time[1] == math.inf
    assert m.first_entry["edot"][1] == pytest.approx(math.log(40), abs=DT)
    assert m.energy[1] == pytest.approx(T[-1])
    assert m.band == 5e-3 and m.delta == (1e-2, 1e-2)
    data = json.loads(json.dumps(m.as_dict(), allow_nan=False))
    assert data["settle_time"]["s"][1] is None and data["reach_time"][1] is None
    assert Metrics.from_dict(data) == m


def test_compute_metrics_single_loop_and_default_delta():
    e, edot, s, u = _run(1)
    m = compute_metrics(T, e[:, 0], edot[:, 0], s[:, 0], u[:, 0], band=1e-2)
    assert m.n_loops == 1 and m.delta == (1e-2,)
    assert m.reach_time[0] == first_entry_time(T, s[:, 0], 1e-2)


# ---------------------------------------------------------------------------- validation
def test_shape_and_value_errors():
    sig = np.exp(-T)
    with pytest.raises(ValueError, match="9999 samples but t has 10000"):
        rms(T, sig[:-1])
    with pytest.raises(ValueError, match="strictly increasing"):
        band_settle_time(np.array([0.0, 1.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="strictly increasing"):
        rms(np.array([0.0, 2.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        rms(T, np.where(T > 5, np.nan, sig))
    with pytest.raises(ValueError, match="inf"):
        control_energy(T, np.where(T > 5, np.inf, sig))
    with pytest.raises(ValueError, match="t must be finite"):
        rms([0.0, np.nan], [1.0, 1.0])
    with pytest.raises(ValueError, match="one-dimensional"):
        rms(T.reshape(100, 100), sig)
    with pytest.raises(ValueError, match="n_steps, n_loops"):
        rms(T, np.zeros((T.size, 2, 2)))
    with pytest.raises(ValueError, match="at least 2"):
        chattering_index([0.0], [1.0])
    with pytest.raises(ValueError, match="band must be finite and > 0"):
        band_settle_time(T, sig, 0.0)
    with pytest.raises(ValueError, match="one value per loop"):
        reaching_time(T, np.stack([sig, sig], axis=1), [1e-2, 1e-2, 1e-2])
    e, edot, s, u = _run()
    with pytest.raises(ValueError, match="same shape"):
        compute_metrics(T, e, edot[:, 0], s, u)
    with pytest.raises(ValueError, match="band must be a scalar"):
        compute_metrics(T, e, edot, s, u, band=[1e-2, 1e-2])

"""Metrics on signals with known answers; the metric table and its stream evaluation."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from fvsafc.simulation.metrics import (
    METRIC_NAMES,
    METRICS,
    STREAMS,
    Metrics,
    band_settle_time,
    chattering_index,
    compute_metrics,
    control_energy,
    empirical_reaching_time,
    first_entry_time,
    max_abs,
    max_abs_tail,
    metrics_from_streams,
    new_streams,
    reaching_layer,
    rms,
    stream_column,
)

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
    res = empirical_reaching_time(T, s, np.array([1e-2, 1e-1]))
    np.testing.assert_allclose(res, [math.log(100), math.log(20) / 2], atol=DT)


# ---------------------------------------------------------------------------- control effort
def test_chattering_of_square_wave():
    k, f = 3.0, 5.0
    u = k * (-1.0) ** np.floor(2 * f * T + 0.5)  # switches at odd multiples of 1/(4f)
    switches = int(np.count_nonzero(np.diff(u)))
    assert chattering_index(T, u) == pytest.approx(2 * k * switches / T[-1], rel=1e-12)
    assert chattering_index(T, u) == pytest.approx(4 * k * f, rel=1e-3)


def test_chattering_divides_by_the_duration_not_by_the_last_time():
    # The same square wave on [t0, t0 + 10]: the index must not change with t0 (a division by
    # t[-1] instead of t[-1] - t[0] would halve it at t0 = 10).
    k, f = 3.0, 5.0
    u = k * (-1.0) ** np.floor(2 * f * T + 0.5)
    ref = chattering_index(T, u)
    for t0 in (10.0, -4.0, 1e3):
        assert chattering_index(T + t0, u) == pytest.approx(ref, rel=1e-9)


def test_chattering_of_smooth_control_is_mean_abs_derivative():
    a, w = 2.0, 2 * np.pi
    u = a * np.sin(w * T)
    assert chattering_index(T, u) == pytest.approx(2 * a * w / np.pi, rel=1e-3)
    assert chattering_index(T, np.full(T.size, 7.0)) == 0.0


def test_energy_is_exact_for_the_held_control():
    # u[k] held on [t_k, t_k+1): a constant 3 over [0, 2) has energy 9 * 2, where the trapezoid
    # rule over the samples would give 9 * (2 - dt).
    t = np.arange(2000) * 1e-3
    assert control_energy(t, np.full(t.size, 3.0)) == pytest.approx(18.0, rel=1e-12)
    # Whole periods of sin^2 sampled uniformly: the held samples integrate to the mean 1/2.
    assert control_energy(t, 2 * np.sin(2 * np.pi * t)) == pytest.approx(4.0, rel=1e-12)
    # Non-uniform samples: each value counts for its own hold, the last one until t_end.
    assert control_energy([0.0, 1.0], [1.0, 2.0], t_end=3.0) == pytest.approx(1.0 + 4.0 * 2.0)
    with pytest.raises(ValueError, match="t_end must be finite and > t"):
        control_energy([0.0, 1.0], [1.0, 2.0], t_end=1.0)


def test_peak_and_late_peak():
    t = np.linspace(0.0, 2.0, 2001)
    u = np.stack([np.sin(t), -5 * np.cos(t)], axis=1)
    np.testing.assert_allclose(max_abs(u), [1.0, 5.0])
    assert max_abs(-np.linspace(0, 4, 9)) == 4.0
    # The tail starts at the first sample at or after t_start.
    tt, sig = np.array([0.0, 1.0, 2.0, 3.0]), np.array([5.0, 1.0, -3.0, 2.0])
    assert max_abs_tail(tt, sig, 2.0) == 3.0
    assert max_abs_tail(tt, sig, 2.5) == 2.0
    assert max_abs_tail(tt, sig, 10.0) == 0.0


def test_reaching_layer_per_reaching_law():
    from fvsafc.theory.bounds import boundary_layer

    band = 5e-3
    two = SimpleNamespace(reaching="two_power", reaching_params=(150.0, 20.0, 0.5, 1.5))
    sat = SimpleNamespace(reaching="saturation", reaching_params=(60.0, 0.05))
    lin = SimpleNamespace(reaching="linear", reaching_params=(10.0,))
    d = np.array([[13.0, 13.0, 13.0], [0.0, 0.0, 0.0], [1e-9, 1.0, 1.0]])
    out = reaching_layer([two, sat, lin], d, band)
    assert out[0, 0] == float(boundary_layer(13.0, 150.0, 20.0, 0.5, 1.5).delta) > band
    assert out[1, 0] == band and out[2, 0] == band      # D = 0, and a layer inside the band
    np.testing.assert_array_equal(out[:, 1], 0.05)
    np.testing.assert_array_equal(out[:, 2], band)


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
    m = compute_metrics(T, e, edot, s, u, eps=u, delta=[1e-2, 1e-2])
    assert isinstance(m, Metrics) and m.n_loops == 2
    assert tuple(m.values) == METRIC_NAMES
    assert m.rms == pytest.approx(tuple(rms(T, e)))
    assert m.rms_edot == pytest.approx(tuple(rms(T, edot)))
    assert abs(m.settle_time["e"][0] - math.log(100) / 3) <= DT
    assert m.settle_time["s"][1] == math.inf and m.reach_time[1] == math.inf
    assert m.first_entry["edot"][1] == pytest.approx(math.log(40), abs=DT)
    assert m.energy[1] == pytest.approx(T[-1] + DT)
    assert m.max_abs_eps_tail == (pytest.approx(1.0, abs=1e-6), 1.0)
    assert m.band == 5e-3 and m.delta == (1e-2, 1e-2)
    data = json.loads(json.dumps(m.as_dict(), allow_nan=False))
    assert data["settle_time"]["s"][1] is None and data["reach_time"][1] is None
    assert set(data["settle_time"]) == {"e", "edot", "s"} and "settle_e" not in data
    assert Metrics.from_dict(data) == m


def test_compute_metrics_single_loop_and_default_delta():
    e, edot, s, u = _run(1)
    m = compute_metrics(T, e[:, 0], edot[:, 0], s[:, 0], u[:, 0], eps=u[:, 0], band=1e-2)
    assert m.n_loops == 1 and m.delta == (1e-2,)
    assert m.reach_time[0] == first_entry_time(T, s[:, 0], 1e-2)


def test_the_table_is_complete():
    assert len(set(METRIC_NAMES)) == len(METRICS)
    for spec in METRICS:
        assert spec.unit and spec.description and spec.computation, spec.name
    # Attributes of Metrics follow the table.
    e, edot, s, u = _run()
    m = compute_metrics(T, e, edot, s, u, eps=u)
    for name in METRIC_NAMES:
        assert getattr(m, name) == m.values[name]
    with pytest.raises(ValueError, match="missing"):
        Metrics(values={k: v for k, v in m.values.items() if k != "energy"}, band=m.band)


def _streams_of(e, edot, s, u, eps, *, band, layer, tail_step):
    """The compiled loop's accumulation (fvsafc/simulation/loop_template.py), in Python."""
    met = new_streams((e.shape[1],))
    c = stream_column
    for k in range(e.shape[0]):
        for i in range(e.shape[1]):
            row = met[i]
            row[c("sum_e2")] += e[k, i] ** 2
            row[c("sum_edot2")] += edot[k, i] ** 2
            for sig, name in ((e, "e"), (edot, "edot"), (s, "s")):
                if abs(sig[k, i]) > band:
                    row[c(f"last_out_{name}")] = k
                if row[c(f"first_in_{name}")] < 0 and abs(sig[k, i]) <= band:
                    row[c(f"first_in_{name}")] = k
            if row[c("first_in_layer")] < 0 and abs(s[k, i]) <= layer[i]:
                row[c("first_in_layer")] = k
            row[c("max_abs_u")] = max(row[c("max_abs_u")], abs(u[k, i]))
            if k > 0:
                row[c("tv_u")] += abs(u[k, i] - u[k - 1, i])
            row[c("sum_u2")] += u[k, i] ** 2
            if k >= tail_step:
                row[c("max_abs_eps_tail")] = max(row[c("max_abs_eps_tail")], abs(eps[k, i]))
    return met


def test_streams_give_the_trace_metrics():
    """metrics_from_streams converts the accumulators to the same values as the traces give:
    the index -> time conversions, the never/always cases and the energy's hold."""
    dt = 1e-2
    t = np.arange(300) * dt
    rng = np.random.default_rng(3)
    e = np.stack([np.exp(-2 * t) * np.cos(9 * t), np.full(t.size, 1e-3), np.ones(t.size)], 1)
    edot = np.gradient(e, dt, axis=0)
    s = e + 0.1 * edot
    s[-1, 2] = 0.0     # enters the band at the last sample only
    u = rng.normal(size=e.shape)
    eps = rng.normal(size=e.shape)
    band, layer = 5e-3, np.array([2e-2, 5e-3, 1.0])
    tail_step = int(np.searchsorted(t, 0.5 * t.size * dt))
    met = _streams_of(e, edot, s, u, eps, band=band, layer=layer, tail_step=tail_step)
    got = metrics_from_streams(met[None], t, dt, layer[None])
    want = compute_metrics(t, e, edot, s, u, eps=eps, band=band, delta=layer)
    for spec in METRICS:
        np.testing.assert_allclose(got[spec.name][0], want.values[spec.name], rtol=1e-12,
                                   err_msg=spec.name)
    assert want.settle_time["e"][1] == 0.0 and want.first_entry["s"][2] == t[-1]
    # A failed case has NaN metrics, the others keep theirs.
    both = metrics_from_streams(np.stack([met, met]), t, dt, np.stack([layer, layer]),
                                np.array([True, False]))
    assert np.isnan(both["rms"][0]).all()
    np.testing.assert_array_equal(both["rms"][1], got["rms"][0])
    assert [name for name, _, _ in STREAMS][stream_column("first_in_s")] == "first_in_s"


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
        empirical_reaching_time(T, np.stack([sig, sig], axis=1), [1e-2, 1e-2, 1e-2])
    e, edot, s, u = _run()
    with pytest.raises(ValueError, match="same shape"):
        compute_metrics(T, e, edot[:, 0], s, u, eps=u)
    with pytest.raises(ValueError, match="one value per loop"):
        compute_metrics(T, e, edot, s, u, eps=u, band=[1e-2, 1e-2, 1e-2])


def test_a_band_per_loop_is_each_loop_s_own():
    """Loop 2's settle and entry times against its own band, loop 1's unchanged; the metrics
    keep the bands as given and read them back from JSON."""
    e, edot, s, u = _run()
    shared = compute_metrics(T, e, edot, s, u, eps=u, band=1e-2)
    wide = compute_metrics(T, e, edot, s, u, eps=u, band=[1e-2, 0.1])
    assert wide.band == (1e-2, 0.1) and shared.band == 1e-2
    for key in ("e", "edot", "s"):
        assert wide.settle_time[key][0] == shared.settle_time[key][0]
        assert wide.settle_time[key][1] == float(band_settle_time(T, getattr(
            SimpleNamespace(e=e, edot=edot, s=s), key)[:, 1], 0.1))
        assert wide.settle_time[key][1] < shared.settle_time[key][1]
        assert wide.first_entry[key][1] <= shared.first_entry[key][1]
    # The reaching layer defaults to the band, loop by loop.
    assert wide.delta == (1e-2, 0.1)
    assert Metrics.from_dict(json.loads(json.dumps(wide.as_dict()))) == wide
    assert Metrics.from_dict(json.loads(json.dumps(shared.as_dict()))) == shared


def test_traced_run_metrics_on_a_checked_grid_are_those_of_the_checked_call(monkeypatch):
    # simulate skips the check of its own time grid (t_checked=True); the metrics are those
    # of the call that checks it, on runs of two-power, saturation and linear reaching loops,
    # and the checked call still refuses a t that is not a grid.
    import sympy as sp

    from fvsafc.control import controller
    from fvsafc.examples import paper
    from fvsafc.simulation import simulator
    from fvsafc.simulation.metrics import traced_run_metrics

    plant, two = paper.get_example("example1")
    ref = sp.sin(sp.Symbol("t", real=True))
    loops = [two, [controller.linear_smc(5.0, 50.0, ref, Phi=3.0), two[1]],
             [controller.fvsafc_linear_reach(paper.EXAMPLE1_GAINS[0], ref, k=5.0), two[1]]]
    seen = []
    real = simulator.traced_run_metrics

    def record(*args, **kw):
        seen.append((args, kw))
        return real(*args, **kw)

    monkeypatch.setattr(simulator, "traced_run_metrics", record)
    for ctrls in loops:
        for band in (5e-3, 2.0):
            res = simulator.simulate(plant, ctrls, 1.0, band=band, seed=2)
            args, kw = seen[-1]
            assert kw == {"t_checked": True}
            assert res.metrics == traced_run_metrics(*args) == traced_run_metrics(*args, **kw)
    met, t, s, dt, delta, band = seen[-1][0]
    bad = t.copy()
    bad[5] = bad[4]
    with pytest.raises(ValueError, match=r"t must be strictly increasing, got t\[4\]"):
        traced_run_metrics(met, bad, s, dt, delta, band)
    with pytest.raises(ValueError, match="t must be finite"):
        traced_run_metrics(met, np.where(t > 0.5, np.nan, t), s, dt, delta, band)

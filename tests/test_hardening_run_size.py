"""Hardening of the run size (issue #13): runs whose memory would exceed the ceiling
(FVSAFC_MAX_MEMORY_GB) are refused before anything is allocated, at load and in simulate."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from numba import get_num_threads

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import open_loop
from fvsafc.experiments.experiment import ExperimentError, parse_experiment
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.simulation.budget import (
    CASE_OVERHEAD_S,
    DEFAULT_MAX_SWEEP_SECONDS,
    MEMORY_ENV,
    SWEEP_TIME_ENV,
    TIME_ENV,
    TRACED_CALL_S,
    duration,
    memory_limit_gb,
    run_memory,
    run_seconds,
    run_time_limit_s,
    sweep_seconds,
    typical_run_seconds,
)
from fvsafc.simulation.simulator import simulate, simulate_batch


@pytest.fixture(autouse=True)
def _default_ceiling(monkeypatch):
    monkeypatch.delenv(MEMORY_ENV, raising=False)


def _plant(tau=sp.Rational(1, 100)) -> Plant:
    x1, x1dot = state(1)
    return Plant("p", f=(-x1 - x1dot,), g=(0.1 * delayed(1)[0],), tau=(tau,), x0=(0.1, 0.0))


@pytest.mark.parametrize("kwargs, plant_tau, fragment", [
    ({"t_final": 1e9}, None, "n_steps = 1e+12"),
    ({"t_final": 1.0, "dt": 1e-300}, None, "more than 1e300 GB"),
    ({"t_final": 1.0, "substeps": 10 ** 9}, None, "substeps = 1000000000"),
    ({"t_final": 1.0}, sp.Integer(10 ** 6), "history nodes = 1e+09"),
])
def test_oversized_runs_refused_at_once(kwargs, plant_tau, fragment):
    plant = _plant() if plant_tau is None else _plant(plant_tau)
    for run in (lambda: simulate(plant, [open_loop()], **kwargs),
                lambda: simulate_batch(plant, [open_loop()], np.zeros((2, 2)),
                                       np.zeros((2, 1, 2, 1)), **kwargs)):
        start = time.perf_counter()
        with pytest.raises(ParameterError) as info:
            run()
        assert time.perf_counter() - start < 5.0
        msg = str(info.value)
        assert "\n" not in msg and fragment in msg, msg
        assert f"over the limit of 4 GB ({MEMORY_ENV})" in msg, msg


def test_huge_ratio_of_t_final_and_dt_refused():
    with pytest.raises(ParameterError, match="t_final / dt must be finite"):
        simulate(_plant(), [open_loop()], 1e300, dt=1e-300)


def test_ceiling_is_configurable(monkeypatch):
    # A 2e4 s delay at h = 1 ms needs ~0.96 GB of history.
    monkeypatch.setenv(MEMORY_ENV, "0.5")
    assert memory_limit_gb() == 0.5
    with pytest.raises(ParameterError, match=r"needs ~0.96 GB .* over the limit of 0.5 GB"):
        simulate(_plant(sp.Integer(20_000)), [open_loop()], 1.0)
    monkeypatch.setenv(MEMORY_ENV, "lots")
    with pytest.raises(ParameterError, match=f"{MEMORY_ENV} must be a number of GB > 0"):
        memory_limit_gb()
    monkeypatch.delenv(MEMORY_ENV)
    assert memory_limit_gb() == 4.0
    assert simulate(_plant(sp.Integer(1)), [open_loop()], 1.0).success


def test_estimate_counts_the_parts():
    parts = run_memory(n_loops=2, n_steps=10_000, substeps=1, n_rules=81, n_hist=2700)
    assert parts["traces"] == 8 * 10_000 * (8 * 2 + 4) * 2
    assert parts["history"] == 8 * 3 * (2700 + 10_000 + 1) * 4
    batch = run_memory(n_loops=2, n_steps=10_000, substeps=1, n_rules=81, traced=False,
                       batch=500, threads=2)
    assert batch["traces"] == 0 and batch["weights"] == 8 * 2 * 2 * 81 * (2 * 500 + 2 * 2)


FORTY = ", ".join(str(float(i)) for i in range(40))
BASE = '[plant]\nexample = "example1"\n'


@pytest.mark.parametrize("extra, fragment", [
    ("[simulation]\nt_final = 1e9\n", "run needs ~"),
    ("[simulation]\nt_final = 1.0\ndt = 1e-300\n", "more than 1e300 GB"),
    (f"[controller]\ncentres = [{FORTY}]\n[simulation]\nt_final = 0.01\n[sweep]\nseeds = 500\n",
     "a sweep batch of 500 cases needs"),
])
def test_oversized_experiments_refused_at_load(extra, fragment):
    with pytest.raises(ExperimentError) as info:
        parse_experiment(BASE + extra, "x.toml")
    msg = str(info.value)
    assert msg.startswith("x.toml: simulation: ") and fragment in msg, msg
    assert "FVSAFC_MAX_MEMORY_GB" in msg


@pytest.mark.parametrize("sim, key", [
    ("[simulation]\nt_final = 1e300\ndt = 1e-300\n", "simulation.t_final"),
    ("[simulation]\nt_final = 1.0\ndt = 5e-324\n", "simulation.t_final"),
    ("[simulation]\nt_final = 1.0\n[falsify]\nt_final = 1e308\n"
     "bounds = {\"plant.x1\" = [0.0, 1.0]}\n", "falsify.t_final"),
])
def test_overflowing_step_counts_refused_at_load(sim, key):
    with pytest.raises(ExperimentError, match=f"x.toml: {key}: t_final / dt must be finite"):
        parse_experiment(BASE + sim, "x.toml")


def test_user_plant_with_a_huge_delay_refused_at_load():
    text = '''
[plant]
loops = 1
f = ["-x1"]
g = ["0"]
tau = ["1e6"]
x0 = [0.1, 0.0]
[controller]
kind = "linear-smc"
c = 2.0
K = 1.0
Phi = 0.05
reference = ["sin(t)"]
[simulation]
t_final = 1.0
'''
    with pytest.raises(ExperimentError, match="history nodes = 1e\\+09"):
        parse_experiment(text, "x.toml")


def test_exact_history_checked_before_the_buffers(monkeypatch):
    # Were the coarse delay probe to miss the largest delay, the tabulated one still counts.
    from fvsafc.simulation import budget

    monkeypatch.setattr(budget, "_largest_delay", lambda plant, t_final: 0.0)
    with pytest.raises(ParameterError, match=r"for the delay history .* largest delay 1e\+06 s"):
        simulate(_plant(sp.Integer(10 ** 6)), [open_loop()], 1.0)


FORTY_CENTRES = """
[plant]
example = "example1"
[controller]
centres = [{centres}]
"""


def test_a_run_that_would_take_hours_is_refused_by_its_time_estimate(monkeypatch):
    # 40 sets on 4 inputs: 2.56M rules per estimator, ~80 ns per rule and step measured, so
    # a 10 s run at 1 ms would take over an hour; its memory (~0.1 GB) is within the ceiling.
    monkeypatch.delenv(TIME_ENV, raising=False)
    text = FORTY_CENTRES.format(centres=", ".join(f"{c:.2f}" for c in np.linspace(-2, 2, 40)))
    start = time.perf_counter()
    msg = (r"is expected to take ~5\.1e\+03 s .*rules = 2\.56e\+06.*over the limit of 3600 s "
           r"\(FVSAFC_MAX_RUN_SECONDS\)")
    with pytest.raises(ExperimentError, match=msg):
        parse_experiment(text)
    assert time.perf_counter() - start < 2.0
    monkeypatch.setenv(TIME_ENV, "1e5")      # the ceiling is the user's to raise
    parse_experiment(text)


def test_a_run_is_refused_by_its_expected_time_not_the_upper_side_one(monkeypatch):
    # 4 loops of 6,561 rules, 1,500 s at 1 ms: expected ~43 s (measured 45 s), while the
    # upper-side estimate is over an hour. It was refused as "would take ~3.9e+03 s".
    monkeypatch.delenv(TIME_ENV, raising=False)
    text = (Path(__file__).parent / "data" / "four_masses.toml").read_text()
    long = text.replace("t_final = 5.0", "t_final = 1500.0")
    assert long != text
    size = dict(n_loops=4, n_steps=1_500_000, substeps=1, n_rules=6561)
    assert typical_run_seconds(**size) < 3600 < run_seconds(**size)
    assert parse_experiment(long).config["simulation"]["t_final"] == 1500.0
    monkeypatch.setenv(MEMORY_ENV, "1000")   # its traces need ~170 GB: the time is asked
    with pytest.raises(ExperimentError, match=r"is expected to take ~4\.3e\+03 s"):
        parse_experiment(text.replace("t_final = 5.0", "t_final = 150000.0"))


def test_the_time_estimate_scales_with_steps_rules_and_batch():
    base = dict(n_loops=2, n_steps=10_000, substeps=1, n_rules=81)
    one = run_seconds(**base)
    assert 0 < one < 1.0   # Example 1 (measured ~0.01 s): far below any ceiling
    assert run_seconds(**{**base, "n_steps": 20_000}) == pytest.approx(2 * one)
    assert run_seconds(**{**base, "n_rules": 810}) > 5 * one
    assert run_seconds(**base, batch=100, threads=2) == pytest.approx(50 * one)
    assert run_seconds(**base, batch=1, threads=2) == pytest.approx(one)


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf", "soon"])
def test_a_bad_time_ceiling_is_named(monkeypatch, value):
    monkeypatch.setenv(TIME_ENV, value)
    with pytest.raises(ParameterError, match=f"{TIME_ENV} must be a number of seconds > 0"):
        run_time_limit_s()


def test_a_sweep_s_expected_time_counts_the_python_work_and_the_reaching_run():
    # validate had said ~0.61 s for 450 two-second cases with the reaching columns (4.9 s
    # measured) and ~0.068 s for 200 half-second cases (0.7 s): only the compiled loops.
    run = typical_run_seconds(n_loops=2, n_steps=500, substeps=1, n_rules=81)
    plain = sweep_seconds(200, run, 2)
    assert plain == pytest.approx(100 * (run + CASE_OVERHEAD_S)) and plain > 3 * 100 * run
    with_reaching = sweep_seconds(200, run, 2, reaching=True)
    assert with_reaching == pytest.approx(plain + 100 * (run + TRACED_CALL_S))


def test_a_sweep_that_could_never_finish_is_refused_and_the_ceiling_is_the_user_s(monkeypatch):
    # 10^9 Example 1 cases at its typical ~5 ms per case on the machine's threads: months.
    monkeypatch.delenv(SWEEP_TIME_ENV, raising=False)
    text = "[plant]\nexample = 'example1'\n[sweep]\nseeds = {n}\n"
    threads = get_num_threads()
    per_case = typical_run_seconds(n_loops=2, n_steps=10_000, substeps=1, n_rules=81)
    per_case += CASE_OVERHEAD_S                                   # the Python work of a case
    n = int(DEFAULT_MAX_SWEEP_SECONDS * threads / per_case) + 1   # just over 30 days
    with pytest.raises(ExperimentError, match=rf"sweep: {n} cases would take ~30 days on "
                                              rf"{threads} thread\(s\), over the ceiling of "
                                              rf"30 days \({SWEEP_TIME_ENV}\)"):
        parse_experiment(text.format(n=n))
    assert parse_experiment(text.format(n=n - 2)).n_cases == n - 2
    monkeypatch.setenv(SWEEP_TIME_ENV, str(60 * 86400))
    assert parse_experiment(text.format(n=n)).n_cases == n
    monkeypatch.setenv(SWEEP_TIME_ENV, "never")
    with pytest.raises(ExperimentError, match=f"{SWEEP_TIME_ENV} must be a number of seconds"):
        parse_experiment(text.format(n=n))


@pytest.mark.parametrize("seconds, text", [(0.5, "0.5 s"), (59.0, "59 s"), (90.0, "1.5 min"),
                                           (7200.0, "2 h"), (86400.0 * 3, "3 days"),
                                           (86400.0 * 365.25 * 12, "12 years")])
def test_durations_are_written_in_the_largest_unit_that_keeps_them_at_least_1(seconds, text):
    assert duration(seconds) == text


def test_a_comparison_or_a_search_that_would_run_for_days_is_refused_at_once(monkeypatch):
    # Both started at once and ran silently until killed; neither can be resumed, so the run
    # ceiling applies to the whole study.
    from pathlib import Path

    from fvsafc.experiments.falsify import falsify
    from fvsafc.studies.compare import compare

    monkeypatch.delenv(TIME_ENV, raising=False)
    start = time.perf_counter()
    # Example 1 has three variants: 3 x 10^8 runs.
    with pytest.raises(ParameterError, match=r"compare on example1: 300000000 closed-loop runs "
                                             r"would take ~.* over the limit of 1 h "
                                             r"\(FVSAFC_MAX_RUN_SECONDS\)"):
        compare("example1", seeds=100_000_000, controllers=["fvsafc"])
    root = Path(__file__).resolve().parents[1]
    with pytest.raises(ParameterError, match=r"falsify pendulum_falsify: \d+ closed-loop runs "
                                             r"would take ~.* years"):
        falsify(root / "analysis/experiments/pendulum_falsify.toml", maxiter=100_000_000,
                popsize=100_000)
    # Each evaluation is a traced call (~10 ms measured on short runs), not the compiled loop
    # alone: popsize 100,000 had been accepted at "~16 min" for a 4.5-h search.
    monkeypatch.setenv(TIME_ENV, "3600")
    with pytest.raises(ParameterError, match=r"falsify pendulum_falsify: \d+ closed-loop runs "
                                             r"would take ~\d+(\.\d+)? h"):
        falsify(root / "analysis/experiments/pendulum_falsify.toml", popsize=100_000)
    assert time.perf_counter() - start < 10.0

"""Behaviour of the closed-loop simulator: determinism, batch = single on every metric, statuses
of failed runs, errors, examples."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import linear_smc, open_loop
from fvsafc.examples.paper import example1, example1_controllers, get_example
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation.metrics import METRIC_NAMES, METRICS, compute_metrics
from fvsafc.simulation.result import SimulationFailed
from fvsafc.simulation.simulator import SimulationDiverged, simulate, simulate_batch

x1, x1dot = state(1)
x1_tau, _ = delayed(1)


@pytest.fixture(scope="module")
def ex1():
    return get_example("example1")


def test_same_seed_gives_identical_runs_bit_for_bit(ex1):
    plant, ctrls = ex1
    a = simulate(plant, ctrls, 1.0, seed=3)
    b = simulate(plant, ctrls, 1.0, seed=3)
    for name in ("x", "u", "s", "eps", "v_norm"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    c = simulate(plant, ctrls, 1.0, seed=4)
    assert not np.array_equal(a.u, c.u)  # the seed draws the initial weights


@pytest.mark.parametrize("seed", [0, 1, 7, 2**32, 2**63 - 1])
def test_each_stream_alone_is_the_child_spawn_gives(seed):
    # run_tables makes only the streams a run draws from, each from its spawn key.
    from fvsafc.simulation.setup import random_stream, random_streams

    spawned = [np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(3)]
    for name, want, got in zip(("weights", "variation", "noise"), spawned,
                               random_streams(seed)):
        for rng in (got, random_stream(seed, name)):
            assert rng.bit_generator.state == want.bit_generator.state
    assert np.array_equal(random_stream(seed, "noise").uniform(size=50),
                          spawned[2].uniform(size=50))


def test_varying_scenario_is_seeded_and_differs_from_nominal():
    ctrls = example1_controllers()
    nominal = simulate(example1("nominal"), ctrls, 1.0, seed=0)
    v1 = simulate(example1("varying"), ctrls, 1.0, seed=0)
    v2 = simulate(example1("varying"), ctrls, 1.0, seed=0)
    assert np.array_equal(v1.x, v2.x)
    assert not np.allclose(v1.x, nominal.x)


def test_step_variant_adds_the_documented_step():
    from fvsafc.examples.paper import STEP_DISTURBANCE

    t_step, _ = STEP_DISTURBANCE
    ctrls = example1_controllers()
    a = simulate(example1("varying"), ctrls, t_step + 0.5, seed=0)
    b = simulate(example1("step"), ctrls, t_step + 0.5, seed=0)
    before = a.t < t_step
    assert np.array_equal(a.x[before], b.x[before])
    assert not np.allclose(a.x[~before], b.x[~before])


def _linear_smc_example1():
    from fvsafc.examples.paper import example1_references

    return [linear_smc(5.0, 60.0, ref, Phi=0.05) for ref in example1_references()]


@pytest.mark.parametrize("controllers", ["fvsafc", "linear-smc"])
def test_batch_and_simulate_agree_on_every_metric(ex1, controllers):
    """Every entry of the metric table: simulate and simulate_batch agree bit for bit (both
    evaluate the compiled loop's streams; a sweep row reproduces ``fvsafc simulate``), and the
    evaluation from traces (compute_metrics) agrees to rounding: one definition, two
    evaluations. Two-power laws exercise the replay for the layer delta, the saturation law
    the layer Phi known beforehand."""
    plant, ctrls = ex1
    if controllers == "linear-smc":
        ctrls = _linear_smc_example1()
    rng = np.random.default_rng(1)
    x0 = np.array(plant.x0) + rng.uniform(-0.2, 0.2, (3, 4))
    w = rng.uniform(0, 1, (3, 2, 2, 81))
    if controllers == "linear-smc":
        w = np.zeros((3, 2, 2, 1))
    batch = simulate_batch(plant, ctrls, x0, w, 2.0)
    assert batch.success.all() and set(batch.values) == set(METRIC_NAMES)
    finite = set()
    for b in range(3):
        single = simulate(plant.with_changes(x0=tuple(x0[b])), ctrls, 2.0, weights=w[b])
        traced = compute_metrics(single.t, single.e, single.edot, single.s, single.u,
                                 eps=single.eps, band=single.metrics.band, delta=single.delta,
                                 t_end=2.0)
        for spec in METRICS:
            got, want = batch.values[spec.name][b], np.array(single.metrics.values[spec.name])
            np.testing.assert_array_equal(got, want, err_msg=spec.name)
            np.testing.assert_allclose(np.array(traced.values[spec.name]), want, rtol=1e-12,
                                       atol=0, err_msg=spec.name)
            # Attribute access follows the same table.
            assert np.array_equal(getattr(batch, spec.name)[b], got)
            if np.isfinite(want).any():
                finite.add(spec.name)
    # Each metric was compared on a finite value at least once (an inf = inf match proves
    # little about an index conversion).
    never = {"settle_e", "settle_edot"} if controllers == "fvsafc" else set()
    assert finite >= set(METRIC_NAMES) - never
    if controllers == "fvsafc":
        assert np.all(batch.delta > batch.band)   # the layer came from the run: replayed


class _CountingModule:
    """A plant module whose run counts the runs of a batch (first runs and replays)."""

    def __init__(self, mod):
        import threading

        self.mod, self.runs, self._lock = mod, 0, threading.Lock()

    def __getattr__(self, name):
        return getattr(self.mod, name)

    def run(self, *args):
        with self._lock:    # the batch calls it from several threads
            self.runs += 1
        return self.mod.run(*args)


@pytest.mark.parametrize("t_final", [0.25, 0.2405, 1.0])
def test_the_layer_s_d_is_the_streamed_tail_max_of_the_eps_trace(ex1, t_final):
    # simulate takes D from the loop's stream over k >= tail_step, as the batch does; it is
    # the max |eps| of the trace's samples with t_k >= t_final / 2, bit for bit (an odd
    # horizon puts t_final / 2 between samples).
    from fvsafc.simulation.metrics import reaching_layer
    from fvsafc.simulation.signals import max_abs_tail

    plant, ctrls = ex1
    run = simulate(plant, ctrls, t_final, dt=5e-4 if t_final == 0.2405 else 1e-3)
    d_tail = max_abs_tail(run.t, run.eps, 0.5 * t_final)
    assert np.all(d_tail > 0)
    np.testing.assert_array_equal(run.delta, reaching_layer(ctrls, d_tail, run.metrics.band))


def test_reaching_layers_come_from_the_record_lows_without_a_second_run(ex1, monkeypatch):
    """delta of a two-power loop is known at the end of a run; the first entry into it comes
    from the record lows of |s| the run kept, and equals the replay's bit for bit, for every
    case and loop, also when some loops overflow the records and are replayed."""
    from fvsafc.simulation import simulator

    plant, ctrls = ex1
    rng = np.random.default_rng(7)
    x0 = np.array(plant.x0) + rng.uniform(-0.4, 0.4, (6, 4))
    w = rng.uniform(0, 1, (6, 2, 2, 81))
    counting = _CountingModule(simulator.plant_module(plant))
    monkeypatch.setattr(simulator, "plant_module", lambda _plant: counting)
    records = simulate_batch(plant, ctrls, x0, w, 3.0)
    assert counting.runs == 6                       # no replay
    reach = records.values["reach_time"]
    assert np.all(records.delta > records.band) and np.isfinite(reach).all()
    # The same batch with no records at all: every loop replayed.
    monkeypatch.setattr(simulator, "RECORD_LOWS", 0)
    counting.runs = 0
    replayed = simulate_batch(plant, ctrls, x0, w, 3.0)
    assert counting.runs == 12
    # Records too few for loop 1 only (it reaches its layer in 0.7-1.1 s, loop 2 in 50 ms):
    # loop 1 is replayed, loop 2 read from its records.
    # (Loop 2 enters the band within 0.15 s, so it keeps at most 151 records.)
    assert records.values["first_entry_s"][:, 1].max() < 0.15 < 0.5 < reach[:, 0].min()
    monkeypatch.setattr(simulator, "RECORD_LOWS", 200)
    counting.runs = 0
    mixed = simulate_batch(plant, ctrls, x0, w, 3.0)
    assert 6 < counting.runs <= 12
    for name, value in records.values.items():
        assert value.tobytes() == replayed.values[name].tobytes(), name
        assert value.tobytes() == mixed.values[name].tobytes(), name
    # A chunk of cases at a time gives the same numbers.
    monkeypatch.setattr(simulator, "RECORD_LOWS", 4096)
    monkeypatch.setattr(simulator, "RECORD_BYTES", 1)
    chunked = simulate_batch(plant, ctrls, x0, w, 3.0)
    for name, value in records.values.items():
        assert value.tobytes() == chunked.values[name].tobytes(), name


def test_the_compiled_loop_is_the_template_file(ex1):
    import inspect

    from fvsafc.simulation.compiled import TEMPLATE_PATH, loop_source, module_source, plant_module

    plant, _ = ex1
    text = TEMPLATE_PATH.read_text()
    assert module_source(plant).endswith(text)
    assert loop_source().endswith(text)
    loop = plant_module(plant).loop_module
    for fn in (loop.run, loop.run_core):
        assert inspect.getsource(fn.py_func) in text
    # The plant's half of the step is imported by the template, not retyped in it.
    from fvsafc.simulation import plant_step

    assert loop.step_plant is plant_step.step_plant and "def step_plant" not in text


def test_energy_is_the_integral_of_the_held_control(ex1):
    plant, ctrls = ex1
    res = simulate(plant, ctrls, 0.5)
    np.testing.assert_allclose(res.metrics.energy, np.sum(res.u ** 2, axis=0) * res.dt,
                               rtol=1e-12)


def test_divergence_names_time_loop_and_state():
    plant = Plant(name="unstable", f=(25 * x1,), g=(sp.Integer(0) * x1_tau,), tau=(sp.Integer(1),),
                  x0=(1.0, 0.0))
    with pytest.raises(SimulationDiverged,
                       match=r"diverged at t = .* loop 1, state x1dot \(x\[1\]\)") as info:
        simulate(plant, [open_loop()], 10.0, dt=1e-3, divergence_bound=1e3, throw=True)
    # x = cosh(5 t): the rate 5 sinh(5 t) crosses 1e3 first, at t = asinh(200)/5 = 1.198 s.
    assert abs(info.value.time - np.arcsinh(200) / 5) < 2e-3
    assert str(info.value) == ("simulation diverged at t = 1.1990 s: loop 1, state x1dot (x[1]) "
                               "= 1004 (bound 1000)")
    assert isinstance(info.value, SimulationFailed) and info.value.status == "diverged"


def test_a_diverged_run_returns_its_status_and_the_traces_before_the_failure():
    plant = Plant(name="unstable", f=(25 * x1,), g=(sp.Integer(0) * x1_tau,), tau=(sp.Integer(1),),
                  x0=(1.0, 0.0))
    res = simulate(plant, [open_loop()], 10.0, dt=1e-3, divergence_bound=1e3)
    assert (res.success, res.status) == (False, "diverged")
    assert res.message == str(res.error) and res.message.startswith(
        "simulation diverged at t = 1.1990 s: loop 1, state x1dot")
    # The state beyond the bound is at t = 1.199 s; the samples up to t = 1.198 s are kept.
    n = 1199
    for name in ("t", "x", "xd", "e", "edot", "s", "u", "eps", "fhat", "ghat", "v_norm"):
        arr = getattr(res, name)
        assert arr.shape[0] == n, name
        assert np.all(np.isfinite(arr)), name
    assert res.t[-1] == pytest.approx(1.198)
    assert np.all(np.abs(res.x) <= 1e3) and abs(res.x_final[1]) > 1e3
    assert res.metrics is None and res.delta is None
    d = res.as_dict()
    assert d["diverged"] is True and d["status"] == "diverged" and "rms" not in d
    assert d["failure"] == {"time": res.error.time, "loop": 1, "state": 1}
    with pytest.raises(SimulationDiverged, match="1.1990 s"):
        res.raise_for_status()


def test_a_non_finite_control_keeps_only_the_samples_before_it(ex1):
    plant, ctrls = ex1
    w = np.random.default_rng(0).uniform(0, 1, (2, 2, 81))
    w[1] = 1e308   # the estimates of loop 2 overflow at the first step
    res = simulate(plant, ctrls, 0.1, weights=w)
    assert res.status == "diverged" and res.error.state == -1 and res.error.loop == 1
    # A value that is not finite did not cross the bound: the message does not name one.
    assert res.message == ("simulation diverged at t = 0.0000 s: loop 2, control u = -inf "
                           "(not finite)")
    assert res.t.shape == (0,) and res.u.shape == (0, 2) and res.x.shape == (0, 4)
    np.testing.assert_array_equal(res.x_final, plant.x0)
    batch = simulate_batch(plant, ctrls, np.array([plant.x0]), w[None], 0.1)
    assert batch.status.tolist() == ["diverged"] and batch.message[0] == res.message


def test_a_state_beyond_the_bound_at_t0_diverges_at_t0():
    # It was reported after the first step ("diverged at t = 0.0010 s ... = 0.4999").
    from fvsafc.simulation.reference_sim import reference_simulate

    # The unstable plant of the tests above (one compiled module): x(0) alone decides here,
    # and the second case, x = 0.01 cosh(5 t), stays within 0.1 over the 0.1 s.
    plant = Plant(name="outside", f=(25 * x1,), g=(sp.Integer(0) * x1_tau,),
                  tau=(sp.Integer(1),), x0=(0.5, 0.0))
    res = simulate(plant, [open_loop()], 0.1, divergence_bound=0.1)
    assert res.message == ("simulation diverged at t = 0.0000 s: loop 1, state x1 (x[0]) = 0.5 "
                           "(bound 0.1)")
    assert res.t.shape == (0,) and res.error.time == 0.0
    batch = simulate_batch(plant, [open_loop()], np.array([[0.5, 0.0], [0.01, 0.0]]),
                           np.zeros((2, 1, 2, 1)), 0.1, divergence_bound=0.1)
    assert batch.message[0] == res.message and batch.status.tolist() == ["diverged", "ok"]
    with pytest.raises(SimulationDiverged) as info:
        reference_simulate(plant, [open_loop()], 0.1, divergence_bound=0.1)
    assert str(info.value) == res.message


def test_batch_reports_divergence_per_case_instead_of_raising():
    plant = Plant(name="unstable2", f=(25 * x1,), g=(sp.Integer(0) * x1_tau,),
                  tau=(sp.Integer(1),), x0=(1.0, 0.0))
    res = simulate_batch(plant, [open_loop()], np.array([[1.0, 0.0], [0.0, 0.0]]),
                         np.zeros((2, 1, 2, 1)), 3.0, divergence_bound=1e3)
    assert res.status.tolist() == ["diverged", "ok"]
    assert res.diverged.tolist() == [True, False] and res.success.tolist() == [False, True]
    assert res.fail_step[0] > 0 and res.fail_step[1] == -1
    single = simulate(plant, [open_loop()], 3.0, divergence_bound=1e3)
    assert res.message[0] == single.message
    assert res.message[1] == "the run reached t_final = 3 s"
    # A failed case has no metrics (NaN), the other its own.
    for name in METRIC_NAMES:
        assert np.isnan(res.values[name][0]).all(), name
        assert np.isfinite(res.values[name][1]).all() or name.startswith("settle"), name


@pytest.mark.parametrize("kwargs, message", [
    ({"t_final": 1.0005}, "whole number of control periods"),
    ({"t_final": -1.0}, "t_final must be > 0"),
    ({"dt": 0.0}, "dt must be > 0"),
    ({"substeps": 0}, "substeps must be a positive integer"),
    ({"seed": -1}, "seed must be a non-negative integer"),
])
def test_bad_run_arguments_are_named(ex1, kwargs, message):
    plant, ctrls = ex1
    args = {"t_final": 1.0, **kwargs}
    with pytest.raises(ParameterError, match=message):
        simulate(plant, ctrls, **args)


def test_wrong_number_of_controllers(ex1):
    plant, ctrls = ex1
    with pytest.raises(ParameterError, match="one controller per loop"):
        simulate(plant, ctrls[:1], 1.0)


def test_bad_weights_shape(ex1):
    plant, ctrls = ex1
    with pytest.raises(ParameterError, match=r"weights must have shape \(2, 2, 81\), got "
                                             r"\(2, 2, 80\)"):
        simulate(plant, ctrls, 1.0, weights=np.zeros((2, 2, 80)))


def test_bad_weights_and_initial_states_are_named_by_what_is_wrong(ex1):
    # A NaN weight was reported as a wrong shape ("got (2, 2, 81)"); text, a batch of no case
    # and NaN initial states failed inside numpy.
    plant, ctrls = ex1
    w = np.zeros((2, 2, 81))
    w[1, 0, 7] = np.nan
    with pytest.raises(ParameterError, match=r"weights must be finite, got nan at index "
                                             r"\(1, 0, 7\)"):
        simulate(plant, ctrls, 0.1, weights=w)
    with pytest.raises(ParameterError, match="weights must be an array of numbers"):
        simulate(plant, ctrls, 0.1, weights="abc")
    with pytest.raises(ParameterError, match=r"x0 must be an array of numbers of shape \(B, 4\) "
                                             r"with B >= 1 cases, got shape \(0, 4\)"):
        simulate_batch(plant, ctrls, np.zeros((0, 4)), np.zeros((0, 2, 2, 81)), 0.1)
    x0 = np.zeros((2, 4))
    x0[1, 3] = np.inf
    with pytest.raises(ParameterError, match="x0 must be finite, got inf for case 1, state 3"):
        simulate_batch(plant, ctrls, x0, np.zeros((2, 2, 2, 81)), 0.1)


def test_plants_and_references_the_simulator_cannot_evaluate_are_refused():
    # An undefined function, an unevaluated derivative and a NaN coefficient were accepted
    # and failed in a printer or ran to a NaN divergence.
    from fvsafc.model.plant import delayed, state, t
    from fvsafc.simulation.setup import check_smooth_reference

    x1, _ = state(1)
    x1_tau, _ = delayed(1)
    a = sp.Symbol("a", real=True)
    base = dict(name="p", g=(x1_tau,), tau=(sp.Rational(1, 5),), x0=(0.5, 0.0))
    for f, msg in ((sp.Function("h")(x1), r"f\[0\] uses function\(s\) \['h'\] without a "
                                          r"definition"),
                   (sp.Derivative(x1, t), "unevaluated derivative or integral"),
                   (sp.Integral(x1, t), "unevaluated derivative or integral")):
        with pytest.raises(ParameterError, match=msg):
            Plant(f=(f,), **base)
    with pytest.raises(ParameterError, match="coefficient a must be finite, got nan"):
        Plant(f=(-a * x1,), coefficients={"a": float("nan")}, **base)
    with pytest.raises(ParameterError, match=r"uses function\(s\) \['r'\]"):
        check_smooth_reference(sp.Function("r")(t), "reference of loop 1")
    with pytest.raises(ParameterError, match="must be real-valued and finite, got zoo"):
        check_smooth_reference(sp.zoo * t, "reference of loop 1")


def test_plant_rejects_unknown_symbols():
    with pytest.raises(ParameterError, match=r"f\[0\] uses symbols \['y'\]"):
        Plant(name="bad", f=(sp.Symbol("y"),), g=(sp.Integer(0),), tau=(sp.Integer(1),),
              x0=(0.0, 0.0))


def test_user_plant_runs_with_the_paper_controller():
    """A plant of one's own, written in sympy, under the FVSAFC (as in the README)."""
    from fvsafc.control.controller import fvsafc_controller
    from fvsafc.control.fuzzy_basis import FuzzyBasis
    from fvsafc.examples.paper import EXAMPLE2_GAINS

    plant = Plant(name="pendulum", f=(-9.8 * sp.sin(x1) - 0.2 * x1dot,),
                  g=(0.5 * sp.tanh(x1_tau),), tau=(sp.Rational(1, 5) + sp.sin(t) ** 2 / 10,),
                  x0=(0.5, 0.0))
    ctrl = fvsafc_controller(EXAMPLE2_GAINS[0], sp.sin(t) / 4, basis=FuzzyBasis.uniform(2),
                             n_states=2)
    res = simulate(plant, [ctrl], 5.0, seed=0)
    assert res.metrics.rms[0] < 0.1
    late = res.t > 2.0
    assert np.max(np.abs(res.e[late, 0])) < 0.02


def test_linear_smc_tracks_example1_without_model(ex1):
    plant, _ = ex1
    from fvsafc.examples.paper import example1_references

    ctrls = [linear_smc(5.0, 60.0, ref, Phi=0.05) for ref in example1_references()]
    res = simulate(plant, ctrls, 3.0)
    assert np.all(np.isfinite(res.u))
    assert res.controllers == ("linear-smc", "linear-smc")


def test_example2_runs_and_reports_metrics():
    plant, ctrls = get_example("example2")
    res = simulate(plant, ctrls, 2.0)
    d = res.as_dict()
    for key in ("rms", "settle_time", "reach_time", "max_abs_u", "chattering", "wall_time_s",
                "rms_edot", "max_abs_eps_tail", "energy", "delta"):
        assert key in d
    assert set(d["settle_time"]) >= {"e", "edot", "s"}
    assert (d["success"], d["status"], d["diverged"]) == (True, "ok", False)


def test_run_figures_go_into_a_folder_that_does_not_exist_yet(tmp_path):
    from fvsafc.simulation.plots import PANELS, plot_run

    plant, ctrls = get_example("example2")
    res = simulate(plant, ctrls, 0.05, seed=0, throw=True)
    paths = plot_run(res, tmp_path / "new" / "figs", prefix="ex2_")
    assert sorted(p.name for p in paths) == sorted(f"ex2_{p}.png" for p in PANELS)
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in paths)


def test_a_basis_shared_or_equal_is_reused_and_a_different_one_is_not():
    # loop_arrays lets a loop reuse an earlier loop's basis when the sets, inputs and delay
    # agree: the same object (no comparison needed) and an equal copy alike.
    from dataclasses import replace

    from fvsafc.control.fuzzy_basis import FuzzyBasis
    from fvsafc.simulation.setup import loop_arrays

    plant, (a, b) = get_example("example1")
    assert a.basis_f is b.basis_f and a.basis_g is b.basis_g
    shared = loop_arrays(plant, [a, b])
    copy = FuzzyBasis(a.basis_f.centres.copy(), a.basis_f.widths.copy())
    equal = loop_arrays(plant, [a, replace(b, basis_f=copy, basis_g=copy)])
    for arr in (shared, equal):
        assert arr["f_src"].tolist() == [0, 0] and arr["g_src"].tolist() == [0, 0]
    moved = FuzzyBasis(a.basis_f.centres + 0.5, a.basis_f.widths.copy())
    other = loop_arrays(plant, [a, replace(b, basis_f=moved, basis_g=moved)])
    assert other["f_src"].tolist() == [0, 1] and other["g_src"].tolist() == [0, 1]

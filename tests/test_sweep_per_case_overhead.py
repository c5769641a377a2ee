"""What a sweep pays per configuration: one plant per plant table, no new threads per batch.

A sweep whose cases each draw their own gains runs one batch per case. Each batch started a
thread pool (1-4 ms, as long as a short run) and each configuration built its plant again from
the file's text, although a gain draw leaves the plant as it is. The plant is now built once per
plant table (`fvsafc.experiments.build`), the batch threads are kept between batches
(`fvsafc.simulation.simulator._thread_pool`) and a one-case batch runs in the calling thread.
The gain in cases per second is `fvsafc bench`'s to show; these tests pin the mechanisms.
"""

from __future__ import annotations

import threading
import time

import numpy as np
from conftest import one_loop_file  # noqa: E402

from fvsafc.examples import paper as examples
from fvsafc.experiments import build as build_module
from fvsafc.experiments.build import build
from fvsafc.experiments.experiment import parse_experiment
from fvsafc.experiments.expressions import parse_expression
from fvsafc.simulation import simulator
from fvsafc.simulation.simulator import simulate, simulate_batch


def test_a_gain_draw_shares_the_plant_and_a_plant_draw_does_not(monkeypatch):
    exp = parse_experiment(one_loop_file(f="-gain*x1 - 0.5*x1dot",
                                         plant_tables="[plant.parameters]\ngain = 2.0\n"),
                           "shared.toml")
    a = build(exp.resolve({"controller.k1": 100.0}))
    b = build(exp.resolve({"controller.k1": 140.0}))
    assert a.controllers != b.controllers
    assert a.plant is b.plant
    # A plant draw builds a plant, from expressions parsed once for every case.
    calls = []
    monkeypatch.setattr(build_module, "parse_expression",
                        lambda *args, **kw: calls.append(args) or parse_expression(*args, **kw))
    c = build(exp.resolve({"plant.gain": 3.0}))
    d = build(exp.resolve({"plant.gain": 4.0}))
    assert c.plant is not a.plant and c.plant.coefficients["gain"] == 3.0
    assert d.plant.coefficients["gain"] == 4.0
    plant_texts = {"-gain*x1 - 0.5*x1dot", "0.2*tanh(x1_tau)", "0.1", "0.1*sin(3*t)"}
    assert calls and not plant_texts & {args[0] for args in calls}   # the reference's only
    # ... and one module key (the expressions' srepr) for both.
    from fvsafc.simulation import compiled

    hits = compiled._module_key.cache_info().hits
    assert compiled.plant_module(c.plant) is compiled.plant_module(d.plant)
    assert compiled._module_key.cache_info().hits > hits


def test_batches_reuse_their_threads_and_one_case_runs_here(monkeypatch):
    plant, ctrls = examples.get_example("example1")
    rng = np.random.default_rng(4)
    x0 = plant.x0 + rng.uniform(-0.1, 0.1, (3, 4))
    w = rng.uniform(0, 1, (3, 2, 2, 81))
    where = []
    original = simulator.run_case

    def spy(*args, **kwargs):
        where.append(threading.current_thread().name)
        return original(*args, **kwargs)

    monkeypatch.setattr(simulator, "run_case", spy)
    first = simulate_batch(plant, ctrls, x0, w, 0.2)
    pool = simulator._thread_pool(simulator.get_num_threads())
    n_threads = threading.active_count()
    where.clear()   # the first call may also have loaded the loop with a one-case run, here
    again = simulate_batch(plant, ctrls, x0, w, 0.2)
    assert simulator._thread_pool(simulator.get_num_threads()) is pool
    assert threading.active_count() == n_threads
    assert len(where) == 3 and all(name.startswith("fvsafc-batch") for name in where)
    for name, value in first.values.items():
        assert value.tobytes() == again.values[name].tobytes(), name
    where.clear()
    one = simulate_batch(plant, ctrls, x0[1:2], w[1:2], 0.2)
    assert where == [threading.current_thread().name]
    # The case run alone is the batch's case, and the single run's.
    single = simulate(plant.with_changes(x0=tuple(x0[1])), ctrls, 0.2, weights=w[1])
    for name, value in one.values.items():
        assert value[0].tobytes() == first.values[name][1].tobytes(), name
    for name in ("rms", "rms_edot", "max_abs_u"):
        assert one.values[name][0].tolist() == list(single.metrics.values[name]), name


def test_small_groups_run_on_threads_with_the_rows_of_one_thread(monkeypatch):
    # Drawn gains: one configuration (group) per case. With two threads the groups overlap;
    # the rows must be those of one thread, bit for bit and in the same order.
    from fvsafc.experiments import sweep_chunk

    text = one_loop_file(t_final=0.5) + """
[sweep]
seeds = 6

[sweep.random]
"controller.k1" = {uniform = [100.0, 140.0]}
"""
    exp = parse_experiment(text, "drawn.toml")
    cases = [(c.index, c.seed, c.params, c.key) for c in exp.cases(None)]
    where = []
    original = sweep_chunk._group_rows

    def spy(exp, group):
        where.append(threading.current_thread().name)
        return original(exp, group)

    monkeypatch.setattr(sweep_chunk, "_group_rows", spy)
    one = sweep_chunk.run_cases(exp.source, exp.file, cases, 1)
    assert set(where) == {threading.current_thread().name}
    where.clear()
    two = sweep_chunk.run_cases(exp.source, exp.file, cases, 2)
    assert len(where) == 6 and all(name.startswith("fvsafc-group") for name in where)
    assert [r["key"] for r in two] == [r["key"] for r in one] == [c[3] for c in cases]
    for a, b in zip(one, two):
        assert repr(a) == repr(b)   # floats by repr: bit for bit, NaN (no reaching run) too
    assert {r["status"] for r in two} == {"ok"}


def test_compiled_time_is_counted_once_where_batches_overlap():
    # What a sweep reports as its time in the compiled batches: with groups on two threads,
    # the sum of their walls would exceed the sweep's own time (a negative "serial share").
    busy0 = simulator.compiled_busy_seconds()
    t0 = time.perf_counter()
    a, b = simulator._CompiledBusy(), simulator._CompiledBusy()
    a.__enter__()
    time.sleep(0.02)
    b.__enter__()          # a second batch starts while the first runs
    t_b = time.perf_counter()
    time.sleep(0.02)
    a.__exit__(None, None, None)
    t_a = time.perf_counter()
    time.sleep(0.02)
    b.__exit__(None, None, None)
    span = time.perf_counter() - t0
    busy = simulator.compiled_busy_seconds() - busy0
    own_a, own_b = t_a - t0, span - (t_b - t0)
    assert busy <= span + 1e-6 and busy > span - 2e-3
    assert busy < own_a + own_b - 0.015   # the 20 ms of overlap counted once

"""The traces of a run are allocated uninitialised: every value a result holds was written.

:func:`fvsafc.simulation.traced_run.traced_run` takes its trace arrays from
``_trace_buffer`` (``np.empty``) instead of zeroing them. Here the buffers are filled with NaN
and then with 7.0 before the run: a result that held any value the run did not write would
differ between the two, or from the run on zeroed buffers. The cases cover a full run and
every way a run stops (the state beyond the bound at t_0 and within the run, a non-finite
control, a non-finite plant term, a failed delay lookup), for ``simulate`` and for the traces
``batch_reaching`` reads.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.examples import paper
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation import traced_run
from fvsafc.simulation.batch_reaching import batch_reaching
from fvsafc.simulation.simulator import simulate

T_FINAL = 0.6


def _inf_plant():
    # f_2 infinite after 0.3002 s (as in test_divergence_culprit): a non-finite state.
    x, xt = state(2), delayed(2)
    big = sp.Piecewise((sp.Float(1e300), t_sym > sp.Float(0.3002)), (0, True))
    f = (-2 * x[0] - x[1] + x[3] / 2, -2 * x[2] - x[3] + x[1] / 2 + big * big)
    g = (sp.tanh(xt[0]) / 10, sp.tanh(xt[2]) / 10)
    plant = Plant(name="inf-f2", f=f, g=g, tau=(sp.Rational(1, 50),) * 2,
                  x0=(0.2, 0.0, -0.1, 0.0))
    basis = FuzzyBasis.uniform(2, centres=(-1.0, 0.0, 1.0), width=1.0)
    return plant, [controller.gd_fuzzy(8.0, 20.0, 0.5, sp.sin(t_sym) / 10, basis=basis,
                                       n_states=4, f_inputs=(2 * i, 2 * i + 1),
                                       g_inputs=(2 * i, 2 * i + 1)) for i in range(2)]


def _blowup_plant():
    # Finite states up to inf, no bound: the control is the first value that is not finite.
    x = state(1)
    plant = Plant(name="blowup", f=(50 * x[1],), g=(sp.Integer(0),),
                  tau=(sp.Rational(1, 50),), x0=(1e300, 1e300))
    return plant, [controller.linear_smc(5.0, 50.0, sp.Integer(0))]


def _lookup_plant():
    # A delay of exactly one step: the lookup fails at t = 0.4 s here (test_delay_accuracy).
    x, xt = state(1), delayed(1)
    plant = Plant(name="one-step-delay", f=(-x[0] - x[1],), g=(xt[0] / 2,),
                  tau=(sp.Rational(1, 1000),), x0=(0.3, 0.0))
    return plant, [controller.open_loop()]


CASES = {
    "full": (lambda: paper.get_example("example1"), {}),
    "full-substeps": (lambda: paper.get_example("example2"), {"substeps": 2, "seed": 3}),
    "beyond-bound-at-t0": (lambda: paper.get_example("example1"), {"divergence_bound": 0.5}),
    "beyond-bound": (lambda: paper.get_example("example1"), {"divergence_bound": 10.0}),
    "non-finite-state": (_inf_plant, {}),
    "non-finite-control": (_blowup_plant, {"divergence_bound": np.inf}),
    "lookup-failed": (_lookup_plant, {"t_final": 10.0}),
}


def _filled(value):
    return lambda shape: np.full(shape, value)


def _fields(result):
    out = {}
    for f in dataclasses.fields(result):
        if f.name not in ("wall_time_s", "error"):
            v = getattr(result, f.name)
            out[f.name] = (v.dtype, v.shape, v.tobytes()) if isinstance(v, np.ndarray) else v
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_value_of_a_result_was_written_by_the_run(case, monkeypatch):
    make, kwargs = CASES[case]
    plant, controllers = make()
    kwargs = {"t_final": T_FINAL, **kwargs}
    runs = []
    for fill in (np.zeros, _filled(np.nan), _filled(7.0)):
        monkeypatch.setattr(traced_run, "_trace_buffer", fill)
        runs.append(simulate(plant, controllers, **kwargs))
    if case.startswith("full"):
        assert runs[0].success
    else:
        assert not runs[0].success and runs[0].status != "ok"
    want = _fields(runs[0])
    for res in runs[1:]:
        assert _fields(res) == want


def test_batch_reaching_reads_only_written_traces(monkeypatch):
    plant, controllers = paper.get_example("example1")
    x0 = np.array([plant.x0, np.array(plant.x0) * 0.5, np.array(plant.x0) * 100.0])
    weights = np.random.default_rng(2).uniform(size=(3, 2, 2, 81))
    runs = []
    for fill in (np.zeros, _filled(np.nan), _filled(7.0)):
        monkeypatch.setattr(traced_run, "_trace_buffer", fill)
        runs.append(batch_reaching(plant, controllers, x0, weights, T_FINAL,
                                   divergence_bound=50.0))
    assert [case.status for case in runs[0]] == ["ok", "ok", "diverged"]
    assert runs[1] == runs[0] and runs[2] == runs[0]

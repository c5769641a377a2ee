"""Reaching figures of many cases: one traced run per case on a setup shared by the group.

A sweep batch (:func:`fvsafc.simulation.simulator.simulate_batch`) keeps no traces, but the
self-consistent layer of :mod:`fvsafc.simulation.reaching` needs the whole trace of s, e, e'
and eps of each loop (D = sup |Delta| over [t_r, T_end], t_r its own entry). For cases that
differ only in initial state and initial weights (the groups of a sweep), :func:`batch_reaching`
builds what :func:`~fvsafc.simulation.simulator.simulate` builds once (time grid, delay and
disturbance tables, references, seeded scenario tables, the compiled module) and then runs the
compiled traced loop (:func:`~fvsafc.simulation.traced_run.traced_run`, as ``simulate`` runs
it) once per case, with that case's history buffers and weights, and hands the traces to
:func:`~fvsafc.simulation.reaching.reaching_report` exactly as
:meth:`~fvsafc.simulation.result.SimResult.as_dict` does (layer floored at the settle band).
Each case's figures are those of ``simulate(...)`` + ``reaching_report`` for that case, bit for
bit: the same inputs reach the same compiled function.

The loop is single-threaded (``run`` holds the GIL), so cases run one after another; the cost
is about one traced run plus one reaching analysis per case.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.model.plant import Plant, state
from fvsafc.simulation.budget import check_run_size
from fvsafc.simulation.compiled import plant_module
from fvsafc.simulation.delay_history import history_buffers
from fvsafc.simulation.reaching import loop_law, reaching_report
from fvsafc.simulation.result import STATUS_OK, loop_failure
from fvsafc.simulation.setup import (
    check_run_options,
    control_grid,
    loop_arrays,
    run_tables,
)
from fvsafc.simulation.signals import checked_band, loop_bands
from fvsafc.simulation.traced_run import traced_run

__all__ = ["CaseReaching", "batch_reaching"]


class CaseReaching(NamedTuple):
    """The reaching figures of one case.

    Attributes
    ----------
    status : str
        ``"ok"`` or the failure's status (:data:`fvsafc.simulation.result.STATUSES`).
    reaching : list of dict or None
        One object per loop of :func:`fvsafc.simulation.reaching.reaching_report`; None for a
        failed run (its traces stop mid-way, as ``simulate --json`` has no ``reaching`` then).
    """

    status: str
    reaching: list[dict] | None


def batch_reaching(
    plant: Plant,
    controllers: Sequence[LoopController],
    x0: np.ndarray,
    weights: np.ndarray,
    t_final: float = 10.0,
    *,
    dt: float = 1e-3,
    substeps: int = 1,
    seed: int = 0,
    band: float | Sequence[float] = 5e-3,
    divergence_bound: float = 1e6,
) -> list[CaseReaching]:
    """Reaching report (N-time (22), self-consistent layer (33)-(37)) of each of B cases.

    The cases share the plant (except its initial state), the controllers, the scenario
    ``seed`` and a constant history, as a group of
    :func:`~fvsafc.simulation.simulator.simulate_batch`.

    Parameters
    ----------
    plant : Plant
        The plant (1); its own ``x0`` is not used.
    controllers : sequence of LoopController
        One per loop.
    x0 : ndarray (B, n_x)
        Initial state of each case.
    weights : ndarray (B, n_loops, 2, N)
        Initial weights of each case.
    t_final, dt, substeps, seed, band, divergence_bound
        As in :func:`~fvsafc.simulation.simulator.simulate`; ``band`` also floors the
        self-consistent layer (:func:`~fvsafc.simulation.reaching.loop_reaching`).

    Returns
    -------
    list of CaseReaching
        One per case, in order: equal to
        ``simulate(plant.replace(x0=x0[b]), controllers, ..., weights=weights[b]).as_dict()
        ["reaching"]`` before its JSON conversion.

    Raises
    ------
    ParameterError
        For invalid arguments (those of ``simulate``), all found before the first run.
    """
    check_run_options(plant, band, divergence_bound, seed)
    n_steps, h = control_grid(t_final, dt, substeps)
    arr = loop_arrays(plant, controllers)   # of the plant as given: its delay-free loops
    plant = plant.sampled_data_form(h)   # tau = 0: an ordinary sampled-data loop
    n_loops, n_rules = plant.n_loops, arr["n_rules"]
    bands = loop_bands(checked_band(band, n_loops), n_loops)
    x0 = np.asarray(x0, dtype=float)
    weights = np.asarray(weights, dtype=float)
    if x0.ndim != 2 or x0.shape[1] != plant.n_states:
        raise ParameterError(f"x0 must have shape (B, {plant.n_states}), got {x0.shape}")
    want = (x0.shape[0], n_loops, 2, n_rules)
    if weights.shape != want:
        raise ParameterError(f"weights must have shape {want}, got {weights.shape}")
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(weights))):
        raise ParameterError("x0 and weights must be finite")
    check_run_size(plant, n_steps, dt, substeps, n_rules, traced=True)
    # The shared setup, built by the call simulate makes.
    tables, _ = run_tables(plant, controllers, t_final, dt, substeps, seed)
    n_hist, times = tables.n_hist, tables.times
    n_nodes = n_hist + n_steps * substeps + 1
    mod = plant_module(plant)
    laws = tuple(loop_law(c) for c in controllers)
    names = tuple(x.name for x in state(n_loops))
    out = []
    for b in range(x0.shape[0]):
        xs, dr, dl, x = history_buffers("constant", x0[b], h, n_hist, n_nodes)
        run = traced_run(mod, arr, tables, x.copy(), xs, dr, dl, weights[b].copy(), band=bands,
                         divergence_bound=divergence_bound)
        code, tr, fail, fail_value = run.code, run.traces, run.fail, run.fail_value
        error = loop_failure(code, fail, fail_value, dt=dt, bound=divergence_bound,
                             state_names=names, delay_free=tuple(map(bool, arr["g_now"])))
        if error is not None:
            out.append(CaseReaching(error.status, None))
            continue
        out.append(CaseReaching(STATUS_OK, reaching_report(
            laws, times, tr["s"], tr["e"], tr["ed"], tr["eps"], floor=bands,
            tail_start=0.5 * float(t_final))))
    return out

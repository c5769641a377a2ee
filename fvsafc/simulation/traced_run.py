"""Calls of the compiled closed loop (22), on tables built by the caller.

:func:`traced_run` is the single place that calls the compiled ``run`` of
:mod:`fvsafc.simulation.loop_template` with its traces stored: :func:`fvsafc.simulation.
simulator.simulate` calls it once, :func:`fvsafc.simulation.batch_reaching.batch_reaching` once
per case of a group on shared tables. :func:`run_case` is the single place that calls it
without traces, once per case of :func:`fvsafc.simulation.simulator.simulate_batch`. A change
of the loop's signature is made here alone.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from fvsafc.simulation.metrics import new_streams
from fvsafc.simulation.setup import RunTables

__all__ = ["TRACES", "TracedRun", "traced_run", "run_case"]

#: Trace arrays of a traced run, per loop, in the order ``run`` takes them.
TRACES = ("u", "s", "e", "ed", "eps", "fh", "gh", "vn")


class TracedRun(NamedTuple):
    """The outcome of :func:`traced_run`.

    Attributes
    ----------
    code : int
        0 (ok), 1 (diverged) or 2 (delay lookup failed).
    traces : dict of str to ndarray (n_steps, n_loops)
        The traces named in :data:`TRACES`; after a failure, the rows past its valid samples
        hold whatever the memory held (see ``_trace_buffer``).
    x_trace : ndarray (n_steps, n_x)
        The state at the control instants, the same way.
    met : ndarray (n_loops, N_STREAMS)
        The metric streams.
    fail, fail_value : ndarray
        The failure record (see ``run``).
    wall_time_s : float
        Time of the compiled call alone.
    """

    code: int
    traces: dict
    x_trace: np.ndarray
    met: np.ndarray
    fail: np.ndarray
    fail_value: np.ndarray
    wall_time_s: float


#: Allocates the traces uninitialised: zeroing them took 0.15 ms of a 10-s run, and every
#: row a caller reads is written by ``run``. Row k of each trace is written during step k,
#: and a run that stops keeps only complete rows (the valid samples of ``_valid_samples`` in
#: :mod:`fvsafc.simulation.simulator`): none for a state beyond the bound at t_0, rows before
#: k for a non-finite control at step k, rows 0..k for a failure in the plant's step from t_k.
#: A test runs every case with buffers full of NaN and of another value.
_trace_buffer = np.empty


def traced_run(mod, arr: dict, tables: RunTables, x: np.ndarray, xs: np.ndarray,
               dr: np.ndarray, dl: np.ndarray, v: np.ndarray, *, band: np.ndarray,
               divergence_bound: float) -> TracedRun:
    """Run the compiled loop once with its traces stored.

    Parameters
    ----------
    mod : module
        The plant's compiled module (:func:`fvsafc.simulation.compiled.plant_module`).
    arr : dict
        Controller arrays of :func:`fvsafc.simulation.setup.loop_arrays`.
    tables : RunTables
        The shared tables of the time grid (:func:`fvsafc.simulation.setup.run_tables`).
    x : ndarray (n_x,)
        State at t = 0; holds the last state computed on return.
    xs, dr, dl : ndarray (n_nodes, n_x)
        History buffers, history nodes filled (:func:`fvsafc.simulation.delay_history.
        history_buffers`); the run's nodes are written.
    v : ndarray (n_loops, 2, N)
        Initial weights, updated in place.
    band : ndarray (n_loops,)
        Band of each loop's settle and entry streams (also its ``first_in_layer``
        threshold; :func:`fvsafc.simulation.setup.loop_bands`).
    divergence_bound : float
        Bound on |x| beyond which the run stops as diverged.

    Returns
    -------
    TracedRun
    """
    n_steps, n_loops = tables.n_steps, v.shape[0]
    traces = {name: _trace_buffer((n_steps, n_loops)) for name in TRACES}
    x_trace = _trace_buffer((n_steps, x.shape[0]))
    met = new_streams((n_loops,))
    fail = np.full(4, -1, np.int64)
    fail_value = np.full(2, np.nan)
    start = time.perf_counter()
    code = mod.run(
        x, n_steps, tables.substeps, tables.dt, tables.n_hist, xs, dr, dl, tables.ref,
        tables.tautab, tables.dtab, tables.ptab, tables.p_stride, tables.dntab, tables.dn_stride,
        arr["law_id"], arr["surf_p"], arr["reach_p"], arr["adapt_kind"], arr["adapt_p"],
        arr["eps_kind"], arr["tf"], arr["f_idx"], arr["g_idx"], arr["f_src"], arr["g_src"],
        arr["g_now"], arr["cf"], arr["wf"], arr["cg"], arr["wg"], v, band, band.copy(),
        divergence_bound, tables.tail_step, True, False, x_trace,
        *(traces[name] for name in TRACES), met, fail, fail_value,
        # No record lows: the traces give every first entry.
        np.zeros((n_loops, 0)), np.zeros((n_loops, 0), np.int32), np.full(n_loops, -1))
    wall = time.perf_counter() - start
    return TracedRun(int(code), traces, x_trace, met, fail, fail_value, wall)


def run_case(mod, tables: RunTables, arr: dict, x0: np.ndarray, v0: np.ndarray, n_steps: int,
             layer: np.ndarray, stop_in_layer: bool, met: np.ndarray, fail: np.ndarray,
             fail_value: np.ndarray, rec_s: np.ndarray, rec_k: np.ndarray, n_rec: np.ndarray, *,
             band: np.ndarray, divergence_bound: float) -> None:
    """One case of a batch: the compiled loop without traces, constant history, metrics only.

    The same compiled ``run`` as :func:`traced_run` (one compilation serves both), called
    without holding the GIL, so a thread pool runs cases in parallel.

    Parameters
    ----------
    mod : module
        The plant's compiled module.
    tables : RunTables
        The shared tables of the time grid.
    arr : dict
        Controller arrays of :func:`fvsafc.simulation.setup.loop_arrays`.
    x0 : ndarray (n_x,)
        Initial state, also the constant history.
    v0 : ndarray (n_loops, 2, N)
        Initial weights (not modified).
    n_steps : int
        Control steps to run (a prefix of the grid's).
    layer : ndarray (n_loops,)
        ``first_in_layer`` thresholds.
    stop_in_layer : bool
        Stop once every loop is inside its layer.
    met, fail, fail_value, rec_s, rec_k, n_rec : ndarray
        The case's accumulators and records, written in place (``run`` of the loop template).
    band : ndarray (n_loops,)
        As in :func:`traced_run`.
    divergence_bound : float
        As in :func:`traced_run`.

    Returns
    -------
    None
    """
    n_x, n_loops = x0.shape[0], v0.shape[0]
    xs = np.zeros((tables.n_hist + n_steps * tables.substeps + 1, n_x))
    xs[: tables.n_hist + 1] = x0
    no_trace = np.zeros((1, n_loops))
    mod.run(
        x0.copy(), n_steps, tables.substeps, tables.dt, tables.n_hist, xs, np.zeros_like(xs),
        np.zeros_like(xs), tables.ref, tables.tautab, tables.dtab, tables.ptab,
        tables.p_stride, tables.dntab, tables.dn_stride, arr["law_id"], arr["surf_p"],
        arr["reach_p"], arr["adapt_kind"], arr["adapt_p"], arr["eps_kind"], arr["tf"],
        arr["f_idx"], arr["g_idx"], arr["f_src"], arr["g_src"], arr["g_now"], arr["cf"],
        arr["wf"], arr["cg"], arr["wg"], v0.copy(), band, layer, divergence_bound,
        tables.tail_step, False, stop_in_layer, np.zeros((1, n_x)), *([no_trace] * len(TRACES)),
        met, fail, fail_value, rec_s, rec_k, n_rec)

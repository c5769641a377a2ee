"""Sampled-data simulator for plants of class (1) under one controller per loop.

The controllers run at the control period ``dt`` (1 ms in the paper) with zero-order hold; the
plant is integrated by classical RK4 with ``substeps`` steps per control period; delayed states
come from the stored history by cubic Hermite interpolation
(:mod:`fvsafc.simulation.delay_history`). The adaptive law (14) is integrated by explicit Euler
at the control period, as a sampled-data controller does. The closed loop (22) runs compiled by
numba from generated source (:mod:`fvsafc.simulation.compiled`,
:mod:`fvsafc.simulation.loop_template`), cached on disk, so only the first run of a plant pays
for compilation.

:func:`simulate` returns a :class:`~fvsafc.simulation.result.SimResult` with traces and
:class:`~fvsafc.simulation.metrics.Metrics`; :func:`simulate_batch` runs many initial states and
weights in parallel and returns a :class:`~fvsafc.simulation.result.BatchResult` of the same
metrics, without traces. Both report a failed run by its status (``throw=True`` makes
:func:`simulate` raise it instead).

The pieces live in :mod:`fvsafc.simulation.result` (statuses, exceptions, results),
:mod:`fvsafc.simulation.setup` (tables and arrays) and :mod:`fvsafc.simulation.compiled`
(generated module); their public names are importable from here as well.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np
from numba import get_num_threads

from fvsafc.common.checks import boolean
from fvsafc.common.errors import ParameterError
from fvsafc.common.progress import activity
from fvsafc.control.controller import LoopController
from fvsafc.model.plant import Plant, state
from fvsafc.simulation.budget import check_run_size
from fvsafc.simulation.compiled import (
    generator_digest,
    loop_cached,
    module_source,
    plant_module,
)
from fvsafc.simulation.delay_history import history_buffers
from fvsafc.simulation.export import controller_gains
from fvsafc.simulation.metrics import (
    metrics_from_streams,
    new_streams,
    reaching_layer,
    stream_column,
    traced_run_metrics,
)
from fvsafc.simulation.reaching import loop_law
from fvsafc.simulation.result import (
    STATUS_OK,
    BatchResult,
    DelayLookupFailed,
    DelayTooShort,
    SimResult,
    SimulationDiverged,
    SimulationFailed,
    loop_failure,
    ok_message,
)
from fvsafc.simulation.setup import (
    check_run_options,
    check_seed,
    checked_weights,
    control_grid,
    loop_arrays,
    random_streams,
    run_tables,
)
from fvsafc.simulation.signals import checked_band, loop_bands
from fvsafc.simulation.traced_run import run_case, traced_run

__all__ = ["simulate", "simulate_batch", "SimResult", "BatchResult", "SimulationFailed",
           "SimulationDiverged", "DelayLookupFailed", "DelayTooShort", "plant_module",
           "module_source"]

#: The generator digest under its former name (the tuning cache keys on it).
_cached_generator_digest = generator_digest

#: Record lows of |s| kept per case and loop by :func:`simulate_batch` (a loop with more before
#: its first entry into the band is replayed instead), and the memory of a chunk of cases.
RECORD_LOWS = 4096
RECORD_BYTES = 64 * 2**20


def _first_record_within(rec_s: np.ndarray, rec_k: np.ndarray, n_rec: np.ndarray,
                         delta: np.ndarray) -> np.ndarray:
    """First step with |s| <= delta per case and loop, from the record lows of |s|.

    The records are the strictly decreasing lows of |s| up to its first entry into the band,
    kept by the compiled loop (``rec_s`` and ``rec_k`` of ``run`` in
    ``fvsafc/simulation/loop_template.py``). For delta >= band the first sample inside delta
    is the first record <= delta, and no such record means the run never entered delta.

    Parameters
    ----------
    rec_s, rec_k : ndarray (B, n_loops, R)
        Values and steps of the records.
    n_rec : ndarray (B, n_loops)
        Records per case and loop (-1: too many, not usable).
    delta : ndarray (B, n_loops)
        The layers.

    Returns
    -------
    ndarray (B, n_loops)
        The step as a float sample index, -1.0 if none (as the ``first_in_layer`` stream).
    """
    if rec_s.shape[2] == 0:
        return np.full(n_rec.shape, -1.0)
    valid = np.arange(rec_s.shape[2]) < n_rec[:, :, None]
    inside = valid & (rec_s <= delta[:, :, None])
    first = np.argmax(inside, axis=2)
    step = np.take_along_axis(rec_k, first[:, :, None], axis=2)[:, :, 0]
    return np.where(inside.any(axis=2), step.astype(float), -1.0)


_POOL: tuple[int, int, ThreadPoolExecutor] | None = None
_POOL_LOCK = threading.Lock()   # also guards _BUSY


def _thread_pool(n_threads: int) -> ThreadPoolExecutor:
    """The process's pool of batch threads, kept between batches.

    Starting the threads of a new pool took 1-4 ms per batch, as long as a short run: a sweep
    whose cases each have their own configuration (drawn gains) runs one batch per case. A
    pool is kept per process (a forked child starts its own) and thread count.
    """
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL[:2] != (os.getpid(), n_threads):
            if _POOL is not None and _POOL[0] == os.getpid():
                _POOL[2].shutdown(wait=False)
            _POOL = (os.getpid(), n_threads,
                     ThreadPoolExecutor(max_workers=n_threads, thread_name_prefix="fvsafc-batch"))
        return _POOL[2]


_BUSY = {"active": 0, "since": 0.0, "seconds": 0.0}


class _CompiledBusy:
    """Counts the wall time during which at least one batch of this process is in its
    compiled runs, whatever the number of threads running batches at once."""

    def __enter__(self) -> None:
        with _POOL_LOCK:
            if _BUSY["active"] == 0:
                _BUSY["since"] = time.perf_counter()
            _BUSY["active"] += 1

    def __exit__(self, *exc) -> None:
        with _POOL_LOCK:
            _BUSY["active"] -= 1
            if _BUSY["active"] == 0:
                _BUSY["seconds"] += time.perf_counter() - _BUSY["since"]


def compiled_busy_seconds() -> float:
    """Wall time (s) this process has spent with a batch in its compiled runs, so far.

    The difference over a piece of work is the wall time of that work inside the compiled
    loop, counted once where batches on several threads overlap (a sweep's groups of cases,
    :mod:`fvsafc.experiments.sweep_chunk`).

    Returns
    -------
    float
    """
    with _POOL_LOCK:
        extra = time.perf_counter() - _BUSY["since"] if _BUSY["active"] else 0.0
        return _BUSY["seconds"] + extra


def _valid_samples(code: int, fail: np.ndarray) -> int:
    """Control instants whose state and control were computed before a failure."""
    if code == 1:
        # A state beyond the bound at t_k (fail[1] = k), or a non-finite control at t_k.
        return int(fail[1])
    # A delay lookup in the step from t_k (fail[1] = k) after that sample was taken; half-step
    # index 0 is the lookup before the first sample.
    return int(fail[1]) + 1 if int(fail[3]) > 0 else 0


def _loop_loaded(mod) -> bool:
    """Whether this process has the machine code of ``mod``'s loop (a PlantLoop shares its
    loop module's ``run``; a module compiled for one plant has its own)."""
    run = getattr(mod, "loop_module", mod).run
    # A numba dispatcher's signatures are list(overloads), a list that took 0.03 ms to make.
    overloads = getattr(run, "overloads", None)
    return bool(getattr(run, "signatures", True) if overloads is None else overloads)


@lru_cache(maxsize=16)
def _state_names(n_loops: int) -> tuple[str, ...]:
    """Names of the state symbols of ``n_loops`` loops, for the messages of a failed run (made
    once: building the sympy symbols took a hundredth of a millisecond per run)."""
    return tuple(x.name for x in state(n_loops))


def _loading_message(mod, plant: Plant) -> str:
    """What the first call of a plant's loop in a process does, for the progress line."""
    return (f"loading the compiled loop of {plant.name} (compiled once, cached)"
            if loop_cached(mod) else "compiling the closed loop (the first run in this cache: "
            "seconds to a minute, once for every plant, then cached)")


def _as_python(t_final, dt, substeps, band, divergence_bound, n_loops: int):
    """The checked run options as Python floats and int (the band as given, a float or one
    per loop: :func:`~fvsafc.simulation.setup.checked_band`): the compiled loop is specialised
    on its argument types, so a numpy float32 would compile it once more."""
    return (float(t_final), float(dt), int(substeps), checked_band(band, n_loops),
            float(divergence_bound))


def _batch_states(x0, n_x: int) -> np.ndarray:
    """``x0`` of :func:`simulate_batch` as a C-contiguous float array (B, n_x), B >= 1."""
    want = f"x0 must be an array of numbers of shape (B, {n_x}) with B >= 1 cases"
    if x0 is None or isinstance(x0, (str, bytes, bool, np.bool_)):
        raise ParameterError(f"{want}, got {type(x0).__name__} {x0!r}")
    try:
        arr = np.array(x0)
    except ValueError:   # ragged rows
        raise ParameterError(f"{want}, got rows of different lengths") from None
    if arr.dtype == object:   # numbers of other types (Decimal, sympy Float), or not numbers
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError):
            raise ParameterError(f"{want}, got {type(x0).__name__} of objects") from None
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.number)
                                 and not np.issubdtype(arr.dtype, np.complexfloating)):
        raise ParameterError(f"{want}, got {type(x0).__name__} of {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != n_x or arr.shape[0] == 0:
        raise ParameterError(f"{want}, got shape {arr.shape}")
    return np.ascontiguousarray(arr, dtype=float)


def simulate(
    plant: Plant,
    controllers: Sequence[LoopController],
    t_final: float = 10.0,
    *,
    dt: float = 1e-3,
    substeps: int = 1,
    seed: int = 0,
    history: str | Callable[[np.ndarray], np.ndarray] = "constant",
    weights: np.ndarray | None = None,
    band: float | Sequence[float] = 5e-3,
    divergence_bound: float = 1e6,
    throw: bool = False,
    weights_seed: int | None = None,
) -> SimResult:
    """Simulate ``plant`` under one controller per loop: the closed loop (22) with the control
    law (15) and the adaptive law (14), sampled at ``dt``.

    Parameters
    ----------
    plant : Plant
        The plant (1).
    controllers : sequence of LoopController
        One per loop.
    t_final : float
        Length of the run (s), a whole number of control periods.
    dt : float
        Control period (zero-order hold), 1 ms in the paper.
    substeps : int
        RK4 steps per control period.
    seed : int
        Seeds the initial weights (U[0, 1], as in the paper), the coefficient variation and
        the disturbance noise, from independent streams.
    history : "constant" or callable
        State for t <= 0: constant initial state, or ``history(times) -> (len, n_x)``, which
        must end at the plant's ``x0`` (``history(0) == x0``).
    weights : ndarray (n_loops, 2, N), optional
        Initial weights ``[v1; v2]`` per loop instead of the seeded U[0, 1] draw.
    band : float or sequence of float
        Band of the settle times (Table 1 uses 5e-3): one for every loop, or one per loop in
        each loop's own unit.
    divergence_bound : float
        |x| above this stops the run with the status ``"diverged"``.
    throw : bool
        Raise the failure (:class:`SimulationDiverged`, :class:`DelayLookupFailed`) instead of
        returning a result with ``success`` False.
    weights_seed : int, optional
        Seeds the U[0, 1] initial weights instead of ``seed`` (the same draw ``seed`` would
        make, from this seed): an experiment file's ``simulation.weights_seed``. Not with
        ``weights``.

    Returns
    -------
    SimResult
        Traces, metrics and status; a failed run holds the traces up to the failure (see
        :class:`SimResult`).

    Raises
    ------
    SimulationFailed
        With ``throw=True``, if the run stopped early.
    ParameterError
        For invalid arguments, all found before the run: a delay shorter than the step
        (:class:`DelayTooShort`), negative or with d tau/dt >= 1, a run whose estimated memory
        exceeds the ceiling (:func:`fvsafc.simulation.budget.check_run_size`).
    """
    check_run_options(plant, band, divergence_bound, seed)
    if weights_seed is not None:
        if weights is not None:
            raise ParameterError("give weights or weights_seed, not both")
        check_seed(weights_seed, "weights_seed")
    throw = boolean("throw", throw)
    n_steps, h = control_grid(t_final, dt, substeps)
    t_final, dt, substeps, band, divergence_bound = _as_python(t_final, dt, substeps, band,
                                                               divergence_bound, plant.n_loops)
    bands = loop_bands(band, plant.n_loops)
    arr = loop_arrays(plant, controllers)   # of the plant as given: its delay-free loops
    plant = plant.sampled_data_form(h)   # tau = 0: an ordinary sampled-data loop
    check_run_size(plant, n_steps, dt, substeps, arr["n_rules"], traced=True)
    tables, rng_w = run_tables(plant, controllers, t_final, dt, substeps, seed)
    n_loops, n_rules = plant.n_loops, arr["n_rules"]
    if weights is None:
        if weights_seed is not None:
            rng_w = random_streams(weights_seed)[0]
        v = rng_w.uniform(0.0, 1.0, size=(n_loops, 2, n_rules))
    else:
        v = checked_weights(weights, (n_loops, 2, n_rules))
    v0 = v.copy()   # the run updates v in place
    times, ref, n_hist = tables.times, tables.ref, tables.n_hist
    n_nodes = n_hist + n_steps * substeps + 1
    xs, dr, dl, x_init = history_buffers(history, np.array(plant.x0), h, n_hist, n_nodes)
    x = x_init.copy()
    mod = plant_module(plant)
    if not _loop_loaded(mod):
        # First call in this process: load (or compile) the machine code outside the timing,
        # with a zero-step run on copies (same types, nothing computed).
        with activity(_loading_message(mod, plant)):
            traced_run(mod, arr, tables._replace(n_steps=0), x.copy(), xs.copy(), dr.copy(),
                       dl.copy(), v.copy(), band=bands, divergence_bound=divergence_bound)
    run = traced_run(mod, arr, tables, x, xs, dr, dl, v, band=bands,
                     divergence_bound=divergence_bound)
    code, tr, tr_x, fail, fail_value, wall = (run.code, run.traces, run.x_trace, run.fail,
                                              run.fail_value, run.wall_time_s)
    error = loop_failure(code, fail, fail_value, dt=dt, bound=divergence_bound,
                         state_names=_state_names(n_loops),
                         delay_free=tuple(map(bool, arr["g_now"])))
    if error is not None and throw:
        raise error
    if error is None:
        n, status, message = n_steps, STATUS_OK, ok_message(t_final)
        # D of the layer, as the batch takes it: the loop's stream over k >= tail_step (the
        # samples with t_k >= t_final/2), not a second pass over the eps trace.
        d_tail = run.met[:, stream_column("max_abs_eps_tail")]
        delta = reaching_layer(controllers, d_tail, band)
        metrics = traced_run_metrics(run.met, times, tr["s"], dt, delta, band, t_checked=True)
    else:
        n, status, message = _valid_samples(code, fail), error.status, str(error)
        delta = metrics = None
    cut = {name: a[:n].copy() if n < n_steps else a for name, a in tr.items()}
    return SimResult(
        t=times[:n], x=tr_x[:n].copy() if n < n_steps else tr_x, xd=ref[:n, :, 0].copy(),
        e=cut["e"], edot=cut["ed"], s=cut["s"], u=cut["u"], eps=cut["eps"], fhat=cut["fh"],
        ghat=cut["gh"], v_norm=cut["vn"], x_final=x, metrics=metrics, delta=delta,
        plant=plant.name, controllers=tuple(c.name for c in controllers),
        eps_source=tuple(c.eps_source for c in controllers), seed=int(seed), dt=dt,
        substeps=int(substeps), wall_time_s=wall, status=status, message=message, error=error,
        laws=tuple(loop_law(c) for c in controllers),
        gains=tuple(controller_gains(c) for c in controllers), t_final=float(t_final),
        units=plant.units, weights=v0,
        weights_seed=None if weights is not None else int(
            seed if weights_seed is None else weights_seed))


def simulate_batch(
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
) -> BatchResult:
    """Run B cases that differ in initial state and initial weights, in parallel, metrics only.

    The same closed loop (22) as :func:`simulate`, case by case on a pool of
    :func:`numba.get_num_threads` threads (the compiled loop releases the GIL). The scenario
    tables (coefficient variation, disturbance noise) are drawn once from ``seed`` and shared by
    the batch; the history is constant. Failed cases are reported by their status, not raised.

    The reaching time needs the layer delta, which for a two-power law depends on the late
    sup of ``|eps|`` (:func:`fvsafc.simulation.metrics.reaching_layer`), known only at the end
    of the run. The run keeps the record lows of each ``|s|`` until its first entry into the
    band (delta >= band), and the first entry into delta is the first record inside it. A loop
    with more than :data:`RECORD_LOWS` records is replayed instead (the run is deterministic,
    so the replay is the same run, an exact prefix) until it has entered its delta.

    Parameters
    ----------
    plant : Plant
        The plant (1).
    controllers : sequence of LoopController
        One per loop.
    x0 : ndarray (B, n_x)
        Initial state of each case.
    weights : ndarray (B, n_loops, 2, N)
        Initial weights of each case.
    t_final, dt, substeps, seed, band, divergence_bound
        As in :func:`simulate`.

    Returns
    -------
    BatchResult
        Every metric of :data:`~fvsafc.simulation.metrics.METRICS` per case (NaN for a failed
        case), the status and message of each case.
    """
    check_run_options(plant, band, divergence_bound, seed)
    n_steps, h = control_grid(t_final, dt, substeps)
    t_final, dt, substeps, band, divergence_bound = _as_python(t_final, dt, substeps, band,
                                                               divergence_bound, plant.n_loops)
    bands = loop_bands(band, plant.n_loops)
    arr = loop_arrays(plant, controllers)   # of the plant as given: its delay-free loops
    plant = plant.sampled_data_form(h)   # tau = 0: an ordinary sampled-data loop
    x0 = _batch_states(x0, plant.n_states)
    n_cases = x0.shape[0]
    check_run_size(plant, n_steps, dt, substeps, arr["n_rules"], traced=False, batch=n_cases,
                   threads=get_num_threads(), what=f"batch of {n_cases} cases")
    n_loops = plant.n_loops
    if not np.all(np.isfinite(x0)):
        b, j = (int(i) for i in np.argwhere(~np.isfinite(x0))[0])
        raise ParameterError(f"x0 must be finite, got {x0[b, j]} for case {b}, state {j}")
    weights = np.ascontiguousarray(checked_weights(weights, (x0.shape[0], n_loops, 2,
                                                             arr["n_rules"])))
    tb, _ = run_tables(plant, controllers, t_final, dt, substeps, seed)
    times = tb.times
    mod = plant_module(plant)
    B = x0.shape[0]

    def run(X0, V0, n_run, layer, stop_in_layer, n_records=0, timed=True):
        b = X0.shape[0]
        met = new_streams((b, n_loops))
        fail = np.full((b, 4), -1, np.int64)
        fail_value = np.full((b, 2), np.nan)
        rec_s = np.zeros((b, n_loops, n_records))
        rec_k = np.zeros((b, n_loops, n_records), np.int32)
        n_rec = np.full((b, n_loops), 0 if n_records else -1, np.int64)
        def case(c: int) -> None:
            run_case(mod, tb, arr, X0[c], V0[c], int(n_run[c]), layer[c], stop_in_layer,
                     met[c], fail[c], fail_value[c], rec_s[c], rec_k[c], n_rec[c], band=bands,
                     divergence_bound=divergence_bound)

        start = time.perf_counter()
        with _CompiledBusy() if timed else contextlib.nullcontext():
            if b == 1:
                case(0)
            else:
                # The compiled run releases the GIL: one case per call, on all threads.
                list(_thread_pool(get_num_threads()).map(case, range(b)))
        return met, fail, fail_value, (rec_s, rec_k, n_rec), time.perf_counter() - start

    # The layer each loop's reaching time uses when it does not depend on the run.
    layer0 = reaching_layer(controllers, np.zeros(n_loops), band)
    # A loop whose layer depends on the run keeps its record lows of |s| (at most one per step
    # before the band), so its first entry into the layer needs no second run; a chunk of
    # cases at a time bounds their memory.
    n_records = min(n_steps, RECORD_LOWS)
    chunk = max(1, RECORD_BYTES // max(1, 12 * n_loops * n_records))
    if not _loop_loaded(mod):
        # First call in this process: load (or compile) the machine code outside the timing,
        # as simulate does, with a zero-step case of the same types.
        with activity(_loading_message(mod, plant)):
            run(x0[:1], weights[:1], np.zeros(1, np.int64),
                np.ascontiguousarray(layer0[None]), False, n_records, timed=False)
    parts = []
    for a in range(0, B, chunk):
        rows = slice(a, min(a + chunk, B))
        n = rows.stop - a
        parts.append((rows, *run(x0[rows], weights[rows], np.full(n, n_steps, np.int64),
                                 np.ascontiguousarray(np.tile(layer0, (n, 1))), False,
                                 n_records)))
    met, fail, fail_value = (np.concatenate([p[j] for p in parts]) for j in (1, 2, 3))
    wall = sum(p[5] for p in parts)
    codes = np.maximum(fail[:, 0], 0)
    failed = codes != 0
    d_tail = np.where(failed[:, None], 0.0, met[:, :, stream_column("max_abs_eps_tail")])
    delta = np.where(failed[:, None], np.nan, reaching_layer(controllers, d_tail, band))
    replay = ~failed[:, None] & (delta != layer0)
    col = stream_column("first_in_layer")
    for rows, _, _, _, (rec_s, rec_k, n_rec), _ in parts:
        found = _first_record_within(rec_s, rec_k, n_rec, delta[rows])
        use = replay[rows] & (n_rec >= 0)
        met[rows, :, col] = np.where(use, found, met[rows, :, col])
        replay[rows] &= ~use
    cases = np.flatnonzero(replay.any(axis=1))
    if cases.size:
        entered = met[cases][:, :, stream_column("first_in_s")]
        steps = np.where(entered >= 0, entered + 1, n_steps)
        n_run = np.max(np.where(replay[cases], steps, 1), axis=1).astype(np.int64)
        # Loops that need no replay get an infinite layer (inside at once), so the replay
        # stops as soon as the replayed loops have entered theirs.
        layer = np.where(replay[cases], delta[cases], np.inf)
        met2, fail2, _, _, wall2 = run(np.ascontiguousarray(x0[cases]),
                                       np.ascontiguousarray(weights[cases]), n_run,
                                       np.ascontiguousarray(layer), True)
        if np.any(fail2[:, 0] >= 0):
            raise RuntimeError("a replayed case failed where its first run did not")
        met[cases, :, col] = np.where(replay[cases], met2[:, :, col], met[cases, :, col])
        wall += wall2
    values = metrics_from_streams(met, times, dt, delta, failed)
    names = _state_names(n_loops)
    free = tuple(map(bool, arr["g_now"]))
    errors = [loop_failure(c, fail[b], fail_value[b], dt=dt, bound=divergence_bound,
                           state_names=names, delay_free=free) for b, c in enumerate(codes)]
    return BatchResult(
        values=values,
        status=np.array([STATUS_OK if e is None else e.status for e in errors], dtype=str),
        message=np.array([ok_message(t_final) if e is None else str(e) for e in errors],
                         dtype=str),
        fail_step=np.where(failed, fail[:, 1], -1), band=band, wall_time_s=wall)

"""One chunk of a sweep: its cases grouped by configuration, each group run as one batch.

:func:`run_cases` is what a sweep runs per chunk, locally or on a dask worker
(:mod:`fvsafc.experiments.sweep`). Cases that share a configuration share one compiled batch
(:func:`fvsafc.simulation.simulator.simulate_batch`). A chunk of many small groups (drawn gains:
a group per case) runs its groups on as many threads as the batch has: while one thread is in
a compiled run, which releases the GIL, another builds the next group's controllers and
tables, so the Python work per configuration overlaps the runs instead of following them.
The rows come back in the order of the groups, whatever the order they finished in.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.continuity import check_continuous
from fvsafc.experiments.experiment import (
    Experiment,
    build,
    initial_weights,
    n_rules,
    parse_experiment,
)
from fvsafc.experiments.store import SWEEP_COLUMNS
from fvsafc.experiments.sweep_groups import Group, group_cases, invalid_row, split_unrunnable
from fvsafc.experiments.sweep_reaching import bound_columns, reaching_columns
from fvsafc.simulation.metrics import METRIC_NAMES
from fvsafc.simulation.result import STATUS_OK

__all__ = ["ChunkRows", "run_cases", "GROUP_THREADS_BELOW"]

#: Groups of fewer cases than this run on several threads at once; a larger group fills the
#: batch's threads by itself.
GROUP_THREADS_BELOW = 8


@lru_cache(maxsize=8)
def _experiment(source: str, file: str) -> Experiment:
    return parse_experiment(source, file)


class ChunkRows(list):
    """The store rows of a chunk, with ``batch_seconds``: the time in its compiled batches."""

    batch_seconds: float = 0.0


def run_cases(source: str, file: str, cases: Sequence[tuple], threads: int | None = None
              ) -> ChunkRows:
    """Simulate cases of the experiment ``source`` and return one store row per case.

    Parameters
    ----------
    source, file : str
        The experiment's TOML text and file name (parsed again here: the function runs on
        cluster workers as it runs locally).
    cases : sequence of (index, seed, params, key)
    threads : int, optional
        Threads of the batch, set as numba's thread count (default: its current setting).

    Returns
    -------
    ChunkRows
        Rows for :meth:`fvsafc.experiments.store.ResultStore.commit`: one per case, a case
        whose configuration is refused (``ParameterError`` while resolving, building or setting
        up its run) with status :data:`~fvsafc.experiments.store.STATUS_INVALID` and the reason;
        ``batch_seconds`` is the time spent in the compiled batches.
    """
    import numba

    from fvsafc.simulation.simulator import compiled_busy_seconds

    busy = compiled_busy_seconds()
    exp = _experiment(source, file)
    if threads is not None:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    groups, invalid = group_cases(exp, cases)
    rows = ChunkRows(invalid)
    n_threads = numba.get_num_threads()
    small = [g for g in groups if len(g.cases) < GROUP_THREADS_BELOW]
    if n_threads > 1 and len(small) > 1:
        # numba's thread count is per thread: the group threads run their batches with it.
        def group_rows(group: Group) -> list:
            numba.set_num_threads(n_threads)
            return _group_rows(exp, group)

        with ThreadPoolExecutor(max_workers=n_threads, thread_name_prefix="fvsafc-group") as pool:
            results = list(pool.map(group_rows, groups))
    else:
        results = [_group_rows(exp, group) for group in groups]
    for group_rows_ in results:
        rows.extend(group_rows_)
    # Wall time with a batch in its compiled runs, once where groups overlapped.
    rows.batch_seconds = compiled_busy_seconds() - busy
    return rows


def _group_rows(exp: Experiment, group: Group) -> list:
    """The rows of one group of cases (one configuration)."""
    from fvsafc.simulation.simulator import simulate_batch

    rows: list = []
    try:
        b = build(group.cfg)
        check_continuous(b)   # a swept parameter may move a pole into the run
        group, refused = split_unrunnable(exp, group, b.plant)
        rows.extend(refused)
        group, refused, extra = _split_infinite_s0(exp, group, b)
        rows.extend(refused)
        if not group.cases:
            return rows
        s = b.simulation
        x0 = np.array(group.x0, dtype=float)
        weights = np.stack([initial_weights(c.seed, b.plant.n_loops, n_rules(b))
                            for c in group.cases])
        res = simulate_batch(b.plant, list(b.controllers), x0, weights, s["t_final"],
                             dt=s["dt"], substeps=s["substeps"], seed=s["seed"],
                             band=s["band"], divergence_bound=s["divergence_bound"])
    except ParameterError as exc:
        # The cases of a group share their configuration: refused together.
        rows.extend(invalid_row(exp, case, exc, drawn)
                    for case, drawn in zip(group.cases, group.drawn))
        return rows
    extra.update(reaching_columns(b, x0, weights) if exp.reaching else {})
    rows.extend(_case_rows(group, res, extra))
    return rows


def _split_infinite_s0(exp: Experiment, group: Group, b) -> tuple[Group, list, dict]:
    """The cases of ``group`` whose s(0) is finite in every loop with a surface, the rows of
    the others (``invalid``, naming the loop) and the runnable cases' bound columns.

    An initial state that is finite but huge (a grid value of 1e300) overflows s(0): the bound
    (32) of it raised outside the group's refusal and stopped the whole sweep with "s0 must be
    finite, got inf", naming no case, at every resume.
    """
    x0 = np.array(group.x0, dtype=float).reshape(len(group.cases), -1)
    extra = bound_columns(b, x0)
    surfaces = [i for i, c in enumerate(b.controllers) if c.surface != "none"]
    bad = [next((i for i in surfaces if not np.isfinite(extra["s0"][j, i])), None)
           for j in range(len(group.cases))]
    if all(i is None for i in bad):
        return group, [], extra
    refused = [invalid_row(exp, case, ParameterError(
                   f"s(0) of loop {i + 1} is not finite at the initial state "
                   f"{list(group.x0[j])} (the surface overflows there)"), drawn)
               for j, (case, drawn, i) in enumerate(zip(group.cases, group.drawn, bad))
               if i is not None]
    keep = [j for j, i in enumerate(bad) if i is None]
    kept = dataclasses.replace(group, cases=[group.cases[j] for j in keep],
                               x0=[group.x0[j] for j in keep],
                               drawn=[group.drawn[j] for j in keep])
    return kept, refused, {k: v[keep] for k, v in extra.items()}


def _case_rows(group: Group, res, extra: dict[str, np.ndarray]) -> Iterator[dict]:
    """Store rows of a group's cases from its batch result and its extra columns."""
    columns = [(m, np.asarray(extra[m] if m in extra else res.values[m], float).tolist())
               for m in (*METRIC_NAMES, *SWEEP_COLUMNS)]
    for j, (case, drawn) in enumerate(zip(group.cases, group.drawn)):
        status = str(res.status[j])
        failed = status != STATUS_OK
        row = {"key": case.key, "case_index": case.index, "seed": case.seed,
               "params": case.params, "drawn": drawn, "status": status,
               "message": str(res.message[j]) if failed else "",
               "fail_step": int(res.fail_step[j])}
        for m, values in columns:
            # A failed run's metrics stop mid-way: stored as NULL, never as numbers.
            row[m] = [None] * len(values[j]) if failed else values[j]
        yield row

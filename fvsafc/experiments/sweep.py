"""Sweeps: run every case of an experiment file, locally or on a dask.distributed cluster.

A sweep walks the cases of an :class:`~fvsafc.experiments.experiment.Experiment` lazily (grid
points outer, seeds inner) in chunks of ``sweep.batch_size``, skips the cases already in the
result store (:mod:`fvsafc.experiments.store`), and runs each chunk with :func:`run_cases`: cases
of a chunk that differ only in initial state and initial weights share one configuration and go
into one :func:`fvsafc.simulation.simulator.simulate_batch` call, i.e. the compiled loop once per
case on a thread pool, grouped by :mod:`fvsafc.experiments.sweep_groups`. Each finished chunk is
committed in one transaction, so a sweep killed at any instant resumes with only the missing
cases and ends with every case exactly once.

A case whose configuration is refused (``ParameterError`` while resolving it, building its
plant and controllers or setting up its run: a gain <= 0, a delay below the step) is stored as
``"invalid"`` with the one-line reason, and the sweep goes on; report and summary count them.

Executors:

- the embedded local pool (default): chunks run in this process, each spread over ``workers``
  threads (numba's thread count, default: every core). Measured faster here than a process
  pool, which pays an import and a compiled-module load per process and ships results between
  processes;
- ``scheduler=ADDRESS``: chunks are dask tasks on a dask.distributed cluster (the optional
  ``distributed`` extra), at most a few per worker thread in flight so memory stays flat; each
  task parses the experiment text again (cached per worker) and runs single-threaded numba,
  the cluster's worker threads being the parallelism. Results come back to this process, which
  alone writes the store.

:func:`summarize` turns a store into heatmaps (RMS, settle time, max |u| over two swept
parameters), the distribution of the empirical reaching time against the analytic bound, and
a table of the worst cases. :func:`fvsafc.benchmarks.sweep.bench_sweep` measures throughput.
"""

from __future__ import annotations

import itertools
import json
import re
import resource
import sys
import time
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from fvsafc.common.files import staged_folder, write_json_atomic, write_text_atomic
from fvsafc.common.formatting import in_unit
from fvsafc.common.progress import bar as progress_bar
from fvsafc.common.progress import enabled as progress_enabled
from fvsafc.experiments.experiment import Experiment, load_experiment
from fvsafc.experiments.store import (
    STATUS_INVALID,
    ResultStore,
    StoreBusy,
    StoreEmpty,
    StoreMismatch,
    StoreReadOnly,
    code_digest,
    open_read_only,
    read_rows,
)
from fvsafc.experiments.store_export import writing_to
from fvsafc.experiments.sweep_chunk import ChunkRows, _experiment, run_cases
from fvsafc.experiments.sweep_figures import summary_figures
from fvsafc.experiments.sweep_reaching import case_values, reaching_summary, worst_cases_lines
from fvsafc.experiments.sweep_units import (
    loop_metric_units,
    metric_units,
    metrics_in_other_units,
    units_info,
)
from fvsafc.simulation.result import STATUS_DIVERGED, STATUS_OK

__all__ = ["run_sweep", "run_cases", "ChunkRows", "SweepReport", "summarize", "default_store_path"]

#: Chunks in flight per cluster worker thread: enough to hide the round trip, few enough that
#: memory does not grow with the sweep.
IN_FLIGHT_PER_THREAD = 2
#: The summary's manifest in its folder: a report published there keeps its own.
SUMMARY_MANIFEST = ".fvsafc-summary-files"


@dataclass
class SweepReport:
    """What a sweep did (the ``--json`` object of ``fvsafc sweep``)."""

    experiment: str
    store: str
    executor: str
    cases_total: int      # cases in the sweep (or the --limit)
    cases_done: int       # of those, stored at the end
    cases_run_now: int    # stored by this invocation (simulated, or refused as invalid)
    seconds: float
    cases_per_s: float    # cases_run_now / seconds
    cpu_seconds: float    # CPU time of this process (all its threads) during the sweep
    diverged: int         # diverged cases among those run now
    peak_rss_mb: float    # peak resident memory of this process
    failed: int = 0       # cases among those run now that did not reach t_final (any status)
    statuses: dict = field(default_factory=dict)  # status -> count among those run now
    invalid: int = 0      # cases among those run now whose configuration was refused
    batch_seconds: float = 0.0  # of ``seconds``, in the compiled batches (the rest: Python)
    statuses_stored: dict = field(default_factory=dict)  # status -> count over the whole store

    def as_dict(self) -> dict:
        """The report as a JSON-ready dict.

        Returns
        -------
        dict
        """
        return asdict(self)


def default_store_path(exp: Experiment) -> Path:
    """``<file stem>.sqlite`` beside the experiment file.

    Parameters
    ----------
    exp : Experiment
        The experiment.

    Returns
    -------
    Path
    """
    return Path(exp.file).with_suffix(".sqlite")


# ----------------------------------------------------------------------------- the sweep
def _pending(exp: Experiment, store: ResultStore, limit: int | None,
             counts: dict) -> Iterator[list[tuple]]:
    """Chunks of cases not yet stored, generated lazily; counts the ones skipped."""
    cases = exp.cases(limit)
    while True:
        chunk = list(itertools.islice(cases, exp.batch_size))
        if not chunk:
            return
        store.check_cases([(c.index, c.seed, c.key) for c in chunk])
        done = store.done(c.key for c in chunk)
        counts["skipped"] += len(done)
        todo = [(c.index, c.seed, c.params, c.key) for c in chunk if c.key not in done]
        if todo:
            yield todo


def run_sweep(experiment: Experiment | str | Path, *, store: str | Path | None = None,
              workers: int | None = None, scheduler: str | None = None,
              limit: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> SweepReport:
    """Run the cases of an experiment that are not yet in its store.

    Parameters
    ----------
    experiment : Experiment or path
    store : path, optional
        SQLite result store (default :func:`default_store_path`).
    workers : int, optional
        numba threads of the embedded local pool (default: all cores). Ignored with
        ``scheduler``.
    scheduler : str, optional
        Address of a dask.distributed scheduler (``tcp://host:8786``); runs there instead.
    limit : int, optional
        Only the first ``limit`` cases.
    progress : callable(done, total), optional
        Called after each committed chunk.

    Returns
    -------
    SweepReport
    """
    exp = experiment if isinstance(experiment, Experiment) else load_experiment(experiment)
    if limit is not None and limit < 0:
        raise ValueError(f"limit must be >= 0, got {limit}")
    total = exp.n_cases if limit is None else min(limit, exp.n_cases)
    store_path = Path(store) if store is not None else default_store_path(exp)
    counts = {"skipped": 0, "run": 0, "batch_seconds": 0.0}
    statuses: dict[str, int] = {}
    start, cpu_start = time.perf_counter(), time.process_time()
    sim = exp.config["simulation"]
    n_loops = exp.config["plant"]["loops"]
    if total == 0 and not store_path.exists():
        # --limit 0 asks for nothing: a store it would create holds nothing either.
        return SweepReport(experiment=exp.name, store=str(store_path), executor="none",
                           cases_total=0, cases_done=0, cases_run_now=0, seconds=0.0,
                           cases_per_s=0.0, cpu_seconds=0.0, diverged=0,
                           peak_rss_mb=_peak_rss_mb())
    code = code_digest()
    try:
        db = ResultStore(store_path, exp.fingerprint, n_loops, exp.name,
                         {"band": sim["band"], "t_final": sim["t_final"], "file": exp.file,
                          "cases": exp.case_set, "code": code, "units": units_info(exp)})
    except (StoreReadOnly, StoreBusy) as refused:  # a finished store needs no writing
        if not store_path.exists():
            # Nothing to read either: the refusal to create it ("run the sweep first" was the
            # advice to a sweep that could not create its store).
            raise refused from None
        db = ResultStore(store_path, exp.fingerprint, n_loops, exp.name, read_only=True)
        if _count_done(exp, db, limit) < total:
            db.close()
            raise refused from None
    _refuse_other_cases(exp, db)
    db.refuse_other_code(code, pending=_count_done(exp, db, limit) < total)
    # The stored cases count as done from the start, so the rate and ETA cover the rest only.
    already = _count_done(exp, db, limit) if progress_enabled() else 0
    with db, progress_bar(total, exp.name, unit="case", initial=already) as shown:
        chunks = _pending(exp, db, limit, counts)

        def commit(rows):
            db.commit(rows)
            counts["run"] += len(rows)
            counts["batch_seconds"] += getattr(rows, "batch_seconds", 0.0)
            for r in rows:
                statuses[r["status"]] = statuses.get(r["status"], 0) + 1
            shown.update(max(0, already + counts["run"] - shown.n))
            if progress is not None:
                progress(counts["run"] + counts["skipped"], total)

        if scheduler is None:
            executor = _local_executor(workers)
            for chunk in chunks:
                commit(run_cases(exp.source, exp.file, chunk, workers))
        else:
            address = scheduler if isinstance(scheduler, str) else scheduler.scheduler.address
            executor = f"dask {address}"
            _run_on_cluster(exp, scheduler, chunks, commit)
        seconds = time.perf_counter() - start
        done = _count_done(exp, db, limit)
        stored = db.status_counts()   # a resumed sweep: the earlier invocations' cases too
    return SweepReport(
        experiment=exp.name, store=str(store_path), executor=executor, cases_total=total,
        cases_done=done, cases_run_now=counts["run"], seconds=seconds,
        cases_per_s=counts["run"] / seconds if seconds > 0 else 0.0,
        cpu_seconds=time.process_time() - cpu_start,
        diverged=statuses.get(STATUS_DIVERGED, 0), peak_rss_mb=_peak_rss_mb(),
        failed=counts["run"] - statuses.get(STATUS_OK, 0), statuses=statuses,
        invalid=statuses.get(STATUS_INVALID, 0), batch_seconds=counts["batch_seconds"],
        statuses_stored=stored)


def _refuse_other_cases(exp: Experiment, db: ResultStore) -> None:
    """Refuse a store without a recorded set of cases that holds cases the file does not list.

    Such a store (written before the set was recorded, or whose ``meta`` entry was removed)
    passed the set check: a file with a smaller grid had its summary and export mixed with the
    cases it no longer lists.
    """
    if "cases" in db.meta:
        return
    stored, mine = db.count(), _count_done(exp, db, None)
    if stored > mine:
        db.close()
        raise StoreMismatch(
            f"store {db.path} holds {stored} cases, {stored - mine} of them not among this "
            f"file's {exp.n_cases} (it records no set of cases: written before stores did, or "
            f"its meta entry was removed); its summary and export would mix them: give "
            f"another --store")


def _local_executor(workers: int | None) -> str:
    """The embedded pool as it runs: numba's threads never exceed those it started with (one
    per core unless NUMBA_NUM_THREADS says otherwise), whatever ``workers`` asks."""
    import numba

    cap = numba.config.NUMBA_NUM_THREADS
    used = cap if workers is None else max(1, min(int(workers), cap))
    asked = f", {workers} asked: numba has {cap}" if workers is not None and workers > cap else ""
    return f"local ({used} thread{'s' if used > 1 else ''}{asked})"


def _count_done(exp: Experiment, db: ResultStore, limit: int | None) -> int:
    cases = exp.cases(limit)
    n = 0
    while chunk := list(itertools.islice(cases, 10_000)):
        n += len(db.done(c.key for c in chunk))
    return n


def _warm_worker(source: str, file: str) -> bool:
    """Load the compiled module on a cluster worker (one short case)."""
    exp = _experiment(source, file)
    case = next(exp.cases(limit=1))
    run_cases(source, file, [(case.index, case.seed, case.params, case.key)], 1)
    return True


def _run_on_cluster(exp: Experiment, scheduler, chunks: Iterator, commit) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - depends on the optional extra
        raise SystemExit("fvsafc sweep --scheduler needs dask.distributed: "
                         "pip install 'fvsafc[distributed]'") from None
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        threads = sum(client.nthreads().values()) or 1
        pending = as_completed()
        submit = lambda chunk: pending.add(client.submit(  # noqa: E731
            run_cases, exp.source, exp.file, chunk, 1, pure=False))
        for chunk in itertools.islice(chunks, IN_FLIGHT_PER_THREAD * threads):
            submit(chunk)
        for future in pending:
            rows = future.result()
            future.release()
            commit(rows)
            nxt = next(chunks, None)
            if nxt is not None:
                submit(nxt)
    finally:
        if client is not scheduler:
            client.close()


def _peak_rss_mb() -> float:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1024.0 if sys.platform != "darwin" else peak / 2 ** 20


# ----------------------------------------------------------------------------- summaries
def _load(store_path: Path) -> tuple[dict, list[dict]]:
    """Meta and rows of a sound store, read-only (a running sweep may be writing it)."""
    db, meta = open_read_only(store_path)
    try:
        rows = list(read_rows(db, store_path))
    finally:
        db.close()
    if not rows:
        raise StoreEmpty(f"store {store_path} holds no cases of experiment "
                         f"{meta.get('name')!r} yet: nothing to summarize (run the sweep first)")
    return meta, rows


def _column(rows: list[dict], metric: str, loop: int) -> np.ndarray:
    return np.array([np.nan if r[f"{metric}_{loop + 1}"] is None else r[f"{metric}_{loop + 1}"]
                     for r in rows], float)


def summarize(store: str | Path, out_dir: str | Path | None = None, *,
              x: str | None = None, y: str | None = None, top: int = 10,
              units: dict | None = None) -> dict:
    """Summaries of a result store; figures and ``summary.json`` into ``out_dir`` if given.

    - heatmaps of the mean RMS, settle time of e, max |u| and layer delta (worst loop; Remark
      3 sets delta against max |u|) over two swept parameters ``x``, ``y`` (default: the
      first two grid paths), averaged over seeds and any other swept parameter;
    - the ratio of the time to stay within |s| <= band to the exact reaching time of the
      two-power law from s(0) (:func:`fvsafc.theory.bounds.reaching_time`, the value behind (32)),
      per loop: its distribution and counts. The stay time is at least the first entry into
      the band, so a ratio <= 1 certifies the bound for that case; a ratio > 1 is a candidate
      (the first entry may still be earlier), for :mod:`fvsafc.experiments.falsify` to check on
      traces.
      ``inf``: never stayed in the band, which the theory allows when the layer delta
      (33)-(34) is wider than the band (counted too);
    - the worst cases by RMS and by the largest finite ratio (``worst_cases.md``);
    - with ``[sweep] reaching = true``, the distributions of the reaching columns
      (:func:`fvsafc.experiments.sweep_reaching.reaching_summary`) and their figure.

    Only the cases with status ``"ok"`` enter the statistics; the others are counted per status,
    ``invalid`` and ``diverged`` ones listed with their messages (``worst_cases.md`` too). A
    heatmap cell counts its diverged cases (``diverged`` of ``cases``): its mean is over the
    others, and the figures mark it; without any ``"ok"`` case, only the counts and the lists are
    written.

    Parameters
    ----------
    store : str or Path
        The result store (read-only; a running sweep may be writing it).
    out_dir : str or Path, optional
        Folder for ``summary.json``, ``worst_cases.md`` and the figures (written atomically).
    x, y : str, optional
        Swept parameters of the heatmaps.
    top : int
        Number of worst cases listed.
    units : dict, optional
        :func:`~fvsafc.experiments.sweep_units.units_info` of the file the summary is for (its
        units are labels, outside the fingerprint, so they may have been edited since the
        store was written); default the units the store recorded.

    Returns
    -------
    dict
        ``experiment``, ``cases``, ``failed``, ``diverged``, ``invalid``, ``statuses``,
        ``loops``, ``units`` (of each metric, shared by the loops; "" where not stated or
        where the loops' differ), ``per_loop``, ``invalid_cases`` and ``diverged_cases`` (the
        first ``top`` of each; a diverged one also with its ``drawn`` values and ``t_diverged``,
        the time of the divergence in s), ``worst_rms``, ``worst_reaching_ratio``,
        ``heatmaps``, ``reaching_n_time`` and ``figures``.

    Raises
    ------
    StoreError
        Naming the file: not a sound store (:func:`~fvsafc.experiments.store.open_read_only`),
        or ``StoreEmpty`` without any case.
    """
    meta, rows = _load(Path(store))
    n_loops = int(meta["n_loops"])
    ok = [r for r in rows if r["status"] == STATUS_OK]
    statuses = dict(Counter(r["status"] for r in rows))
    out: dict = {"experiment": meta.get("name"), "cases": len(rows),
                 "diverged": statuses.get(STATUS_DIVERGED, 0), "failed": len(rows) - len(ok),
                 "invalid": statuses.get(STATUS_INVALID, 0), "statuses": statuses,
                 "loops": n_loops, "per_loop": [], "invalid_cases": [
                     {k: r[k] for k in ("case_index", "seed", "params", "message")}
                     for r in rows if r["status"] == STATUS_INVALID][:top]}
    diverged = [r for r in rows if r["status"] == STATUS_DIVERGED]
    out["diverged_cases"] = [_diverged_case(r) for r in diverged[:top]]
    recorded = json.loads(meta.get("units", "null")) if units is None else units
    units = out["units"] = metric_units(recorded, n_loops)
    if not ok:
        return _write_summary(out, out_dir, [])
    other_units = metrics_in_other_units(recorded, n_loops)
    rms_loops = np.stack([_column(ok, "rms", i) for i in range(n_loops)])
    if "rms" in other_units:
        # Metres beside radians: each loop's RMS over its median across the cases, so that the
        # worst case is the worst relative to what the loop usually does, in no unit.
        with np.errstate(divide="ignore", invalid="ignore"):
            rms_loops = rms_loops / np.median(rms_loops, axis=1, keepdims=True)
    worst_rms = _worst_over_loops(rms_loops)
    rms_score = "rms_over_median_worst_loop" if "rms" in other_units else "rms_worst_loop"
    ratios = []
    for i in range(n_loops):
        rms = _column(ok, "rms", i)
        settle_s, bound = _column(ok, "settle_s", i), _column(ok, "reach_bound", i)
        delta = _column(ok, "delta", i)
        band = json.loads(meta.get("band", "0.005"))
        band = float(band[i] if isinstance(band, list) else band)   # one per loop, or shared
        entry = {"loop": i + 1, "rms_mean": float(np.mean(rms)), "rms_min": float(np.min(rms)),
                 "rms_max": float(np.max(rms)),
                 "max_abs_u_max": float(np.max(_column(ok, "max_abs_u", i))),
                 "settle_e_never": int(np.sum(np.isinf(_column(ok, "settle_e", i))))}
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(bound > 0, settle_s / bound, np.nan)
        has = np.isfinite(bound) & (bound > 0)
        r = ratio[has]
        entry["reaching"] = {
            "cases_with_bound": int(has.sum()),
            "bound_certified": int(np.sum(r <= 1)),
            "candidates_above_bound": int(np.sum(np.isfinite(r) & (r > 1))),
            "never_stayed_in_band": int(np.sum(np.isinf(r))),
            "layer_wider_than_band": int(np.sum(has & (delta > band))),
            "ratio_median": float(np.median(r)) if r.size else None,
            "ratio_max_finite": float(np.max(r[np.isfinite(r)])) if np.isfinite(r).any()
            else None,
        } if has.any() else None
        ratios.append(np.where(has, ratio, np.nan))
        out["per_loop"].append(entry)
    # Ranked by the largest finite ratio: "never stayed in the band" is counted per loop above.
    stacked = np.stack(ratios)
    finite = np.where(np.isfinite(stacked), stacked, -np.inf)
    worst_ratio = np.where(np.isfinite(finite).any(axis=0), finite.max(axis=0), np.nan)
    out["worst_rms"] = _worst(ok, worst_rms, top, rms_score)
    out["worst_rms_by"] = rms_score
    out["worst_reaching_ratio"] = _worst(ok, worst_ratio, top, "reaching_ratio")
    # A grid point whose every case diverged or was refused keeps its cells: marked, not
    # dropped.
    invalid = [r for r in rows if r["status"] == STATUS_INVALID]
    grid_paths = sorted({p for r in ok + diverged + invalid for p in r["params"]})
    x = x or (grid_paths[0] if len(grid_paths) >= 1 else None)
    y = y or (grid_paths[1] if len(grid_paths) >= 2 else None)
    if x and y:
        # A grid of more than two paths is averaged over the others too: named, as the
        # seeds are, so that a cell's mean is not read as one grid point's.
        out["heatmaps"] = (_heatmaps(ok, n_loops, x, y, other_units, diverged, invalid)
                           | {"units": units, "pooled": [p for p in grid_paths if p not in (x, y)],
                              "loop_units": loop_metric_units(recorded, n_loops)})
    out["reaching_n_time"] = reaching_summary(ok, n_loops, top)  # None without reaching
    return _write_summary(out, out_dir, ratios)


def _write_summary(out: dict, out_dir: str | Path | None, ratios: list[np.ndarray]) -> dict:
    """Figures (none without ratios), ``worst_cases.md`` and ``summary.json`` into out_dir."""
    if out_dir is not None:
        out_dir = Path(out_dir)
        # Published at once, with a manifest: a summary with other figures (fewer grid
        # parameters) removes the previous one's instead of leaving them beside its own.
        with writing_to(out_dir), staged_folder(out_dir, SUMMARY_MANIFEST) as stage:
            figures = summary_figures(out, ratios, stage) if ratios else []
            out["figures"] = [str(out_dir / Path(f).relative_to(stage)) for f in figures]
            write_text_atomic(stage / "worst_cases.md", _worst_table(out))
            write_json_atomic(stage / "summary.json", out, indent=2, sort_keys=False)
    return out


def _diverged_case(row: dict) -> dict:
    """A diverged case as ``invalid_cases`` lists one, with its draws and when it diverged.

    The time is the one the message names (:class:`~fvsafc.simulation.result.SimulationDiverged`);
    the store keeps the step, not the step size.
    """
    at = re.search(r"diverged at t = (\S+) s", row["message"] or "")
    return {"case_index": row["case_index"], "seed": row["seed"], "params": row["params"],
            "drawn": row["drawn"], "t_diverged": float(at.group(1)) if at else None,
            "message": row["message"]}


def _worst(rows: list[dict], score: np.ndarray, top: int, name: str) -> list[dict]:
    finite = np.where(np.isnan(score), -np.inf, score)
    order = np.argsort(-finite, kind="stable")[:top]
    out = []
    for j in order:
        if not np.isfinite(score[j]) and np.isnan(score[j]):
            continue
        r = rows[j]
        out.append({name: float(score[j]), "case_index": r["case_index"], "seed": r["seed"],
                    "params": r["params"], "drawn": r["drawn"], "key": r["key"]})
    return out


def _worst_table(summary: dict) -> str:
    """The worst cases as Markdown tables (one per criterion)."""
    lines = [f"# Worst cases of {summary['experiment']} ({summary['cases']} cases, "
             f"{summary['failed']} failed, {summary['diverged']} of them diverged, "
             f"{summary['invalid']} invalid)"]
    if summary["cases"] == summary["failed"]:
        lines += ["", "No case ran to t_final: no statistics."]
    if invalid := summary.get("invalid_cases"):
        lines += ["", f"## invalid (configuration refused; the first {len(invalid)})", "",
                  "| case | seed | params | reason |", "| --- | --- | --- | --- |"]
        lines += [f"| {r['case_index']} | {r['seed']} | "
                  f"{case_values(r['params'])} | "
                  f"{r['message'].replace('|', '/')} |" for r in invalid]
    if diverged := summary.get("diverged_cases"):
        lines += ["", f"## diverged (stopped before t_final; the first {len(diverged)} of "
                  f"{summary['diverged']})", "",
                  "| case | seed | params | drawn | t [s] | message |",
                  "| --- | --- | --- | --- | --- | --- |"]
        lines += [f"| {r['case_index']} | {r['seed']} | {case_values(r['params'])} | "
                  f"{case_values(r['drawn'])} | "
                  f"{'-' if r['t_diverged'] is None else format(r['t_diverged'], '.4g')} | "
                  f"{r['message'].replace('|', '/')} |" for r in diverged]
    for name, score in (("worst_rms", summary.get("worst_rms_by", "rms_worst_loop")),
                        ("worst_reaching_ratio", "reaching_ratio")):
        rows = summary.get(name) or []
        head = in_unit(score, summary.get("units", {}).get(score, ""))
        if name == "worst_reaching_ratio" and not rows and summary["cases"] > summary["failed"]:
            # A table of no row would read as a lost result: say why there is none.
            lines += ["", f"## by {score}", "", f"No case has a finite {score} (the time to "
                      "stay in |s| <= band over the reaching time (32) of the two-power law "
                      "(15)): no loop is on that law, or none stays in the band."]
            continue
        lines += ["", f"## by {score}", "", f"| {head} | case | seed | params | drawn |",
                  "| --- | --- | --- | --- | --- |"]
        lines += [f"| {r[score]:.4g} | {r['case_index']} | {r['seed']} | "
                  f"{case_values(r['params'])} | {case_values(r['drawn'])} |" for r in rows]
    return "\n".join(lines + worst_cases_lines(summary)) + "\n"


def _worst_over_loops(values: np.ndarray) -> np.ndarray:
    """The largest value over the loops of each case (axis 0), NaN where every loop's is NaN.

    A case whose loops all lack a figure (a layer never entered) has no worst value: NaN,
    without numpy's all-NaN warning on the user's terminal.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(values, axis=0)


def _heatmaps(rows: list[dict], n_loops: int, x: str, y: str,
              other_units: set[str] = frozenset(), diverged: list[dict] | None = None,
              invalid: list[dict] | None = None) -> dict:
    """Means over seeds on the (x, y) grid: of the worst loop, or loop by loop for a metric
    whose loops are in different units (``mean_per_loop``); per cell, its cases that ran
    (``cases``: ``rows``, the ``ok`` ones, and ``diverged``), the diverged ones among them
    (``diverged``) and the cases whose configuration was refused (``invalid``, which did not
    run). A cell without an ``ok`` case has no mean (NaN) but stays on the grid."""
    diverged, invalid = diverged or [], invalid or []
    xs = sorted({r["params"][x] for r in [*rows, *diverged, *invalid] if x in r["params"]})
    ys = sorted({r["params"][y] for r in [*rows, *diverged, *invalid] if y in r["params"]})

    def count(of: list[dict]) -> list:
        n = np.zeros((len(ys), len(xs)), int)
        for r in of:
            if r["params"].get(x) in xs and r["params"].get(y) in ys:
                n[ys.index(r["params"][y]), xs.index(r["params"][x])] += 1
        return n.tolist()

    def grid_of(values: np.ndarray) -> list:
        grid = np.full((len(ys), len(xs)), np.nan)
        for iy, vy in enumerate(ys):
            for ix, vx in enumerate(xs):
                sel = [j for j, r in enumerate(rows)
                       if r["params"].get(x) == vx and r["params"].get(y) == vy]
                if sel:
                    grid[iy, ix] = float(np.mean(values[sel]))
        return grid.tolist()

    worst, per_loop = {}, {}
    for metric in ("rms", "settle_e", "max_abs_u", "delta"):
        loops = np.stack([_column(rows, metric, i) for i in range(n_loops)])
        if metric in other_units:
            per_loop[metric] = [grid_of(loops[i]) for i in range(n_loops)]
        else:
            worst[metric] = grid_of(_worst_over_loops(loops))
    n_diverged = count(diverged)
    cases = (np.array(count(rows)) + n_diverged).tolist()
    return {"x": x, "y": y, "x_values": xs, "y_values": ys, "mean_of_worst_loop": worst,
            "mean_per_loop": per_loop, "cases": cases, "diverged": n_diverged,
            "invalid": count(invalid)}

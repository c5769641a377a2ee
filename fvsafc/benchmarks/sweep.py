"""Sweep throughput: cases per second of a 10,000-case Example 1 sweep, local pool or dask.

The target (issue 16): the 10,000-case ``example1_seeds`` sweep in at most
:data:`TARGET_SECONDS` on the embedded pool, memory flat in the number of cases. Beside the
time it reports the share spent outside the compiled batches (grouping, draws, s(0) and bound
columns, store commits): the sweep's serial Python overhead.

The stores it writes are fresh SQLite result stores (:mod:`fvsafc.experiments.store`), in a
temporary folder unless one is given.
"""

from __future__ import annotations

import time
from pathlib import Path

from fvsafc.benchmarks.suite import TARGETS
from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.sweep import _warm_worker, run_sweep

__all__ = ["bench_sweep", "TARGET_CASES", "TARGET_SECONDS"]

#: The sweep target: TARGET_CASES cases of ``example1_seeds`` in TARGET_SECONDS on 2 cores
#: (the figure ``sweep_10000_s`` of :data:`fvsafc.benchmarks.suite.TARGETS`).
TARGET_CASES = 10_000
TARGET_SECONDS = TARGETS["sweep_10000_s"][1]


# ----------------------------------------------------------------------------- benchmark
#: The sweep of the target: the repository's ``example1_seeds`` (parents[2]: the root above
#: the fvsafc package).
DEFAULT_SWEEP_FILE = (Path(__file__).resolve().parents[2] / "analysis" / "sweeps"
                      / "example1_seeds.toml")


def bench_sweep(n_cases: int = 10_000, *, file: str | Path | None = None,
                workers: int | None = None, cluster_workers: int = 2,
                store_dir: str | Path | None = None, cluster: bool = True,
                judged: bool = True) -> dict:
    """Throughput of a sweep: the embedded local pool, then a ``cluster_workers``-worker
    dask LocalCluster (one thread each), on fresh stores. Prints and returns cases/s.

    Parameters
    ----------
    n_cases : int
        The first ``n_cases`` cases of ``file``.
    file : path, optional
        Experiment file (default ``analysis/sweeps/example1_seeds.toml`` of the repository:
        Example 1, 10 s runs).
    workers : int, optional
        numba threads of the local pool (default: all cores).
    cluster_workers : int
        Processes of the LocalCluster.
    store_dir : path, optional
        Folder of the fresh stores, kept (default: a new temporary folder, removed at the end).
    cluster : bool
        Also measure the LocalCluster (needs the ``distributed`` extra).
    judged : bool
        Print the time against the target (False: a file other than ``example1_seeds``, to
        which the target does not apply).

    Returns
    -------
    dict
        ``file``, ``n_cases``, ``local`` (cases, seconds, cases/s, CPU time per case, the
        time in the compiled batches and its ratio to the sweep's, the time scaled to
        :data:`TARGET_CASES` cases, peak memory after a tenth and after all cases) and, with
        ``cluster``, ``cluster`` (the :class:`~fvsafc.experiments.sweep.SweepReport` with the
        workers' CPU time).
    """
    import tempfile

    if store_dir is None:
        # Removed with its stores: every bench --sweep had left one in the temporary folder.
        with tempfile.TemporaryDirectory(prefix="fvsafc-bench-") as tmp:
            return bench_sweep(n_cases, file=file, workers=workers,
                               cluster_workers=cluster_workers, store_dir=tmp, cluster=cluster,
                               judged=judged)
    file = Path(file) if file else DEFAULT_SWEEP_FILE
    exp = load_experiment(file)
    store_dir = Path(store_dir)
    out = {"file": str(file), "n_cases": n_cases}
    # Warm the compiled module outside the timing (a sweep pays it once per process).
    run_sweep(exp, store=store_dir / "warm.sqlite", limit=2, workers=workers)
    # A tenth first, then the rest into the same store: the peak memory after each part shows
    # whether memory grows with the case count.
    first = run_sweep(exp, store=store_dir / "local.sqlite", limit=max(1, n_cases // 10),
                      workers=workers)
    rest = run_sweep(exp, store=store_dir / "local.sqlite", limit=n_cases, workers=workers)
    seconds = first.seconds + rest.seconds
    cpu = first.cpu_seconds + rest.cpu_seconds
    n_run = first.cases_run_now + rest.cases_run_now
    batch = first.batch_seconds + rest.batch_seconds
    scaled = seconds * TARGET_CASES / n_run
    out["local"] = {"cases": n_run, "seconds": seconds, "cases_per_s": n_run / seconds,
                    "cpu_seconds": cpu, "cpu_ms_per_case": 1e3 * cpu / n_run,
                    "batch_seconds": batch, "seconds_over_batch": seconds / batch,
                    "serial_share": 1.0 - batch / seconds,
                    f"seconds_per_{TARGET_CASES}": scaled,
                    "peak_rss_mb_after": {first.cases_run_now: first.peak_rss_mb,
                                          n_run: rest.peak_rss_mb}}
    print(f"local pool: {n_run} cases in {seconds:.1f} s = {n_run / seconds:.0f} cases/s "
          f"({cpu:.1f} CPU s, {1e3 * cpu / n_run:.1f} ms per case); peak RSS "
          f"{first.peak_rss_mb:.0f} MB after {first.cases_run_now} cases, "
          f"{rest.peak_rss_mb:.0f} MB after {n_run}")
    scale = "" if n_run == TARGET_CASES else f" (scaled from {n_run} cases)"
    verdict = (f"against the target of {TARGET_SECONDS:g} s: "
               f"{'pass' if scaled <= TARGET_SECONDS else 'FAIL'}" if judged
               else "(the target is example1_seeds': not judged on this file)")
    print(f"  {TARGET_CASES} cases in {scaled:.1f} s{scale} {verdict}; "
          f"compiled batches {batch:.1f} s, sweep / batches = {seconds / batch:.3f} "
          f"(serial Python {100 * (1 - batch / seconds):.1f} %)")
    if cluster:
        import logging

        from distributed import Client, LocalCluster

        # The cluster's own start-up and shutdown logs would interleave with the figures.
        with LocalCluster(n_workers=cluster_workers, threads_per_worker=1, processes=True,
                          dashboard_address=None, silence_logs=logging.ERROR) as lc, \
                Client(lc) as client:
            # Warm every worker: import and load the compiled module (once per process).
            client.run(_warm_worker, exp.source, exp.file)
            cpu0 = client.run(time.process_time)
            dist = run_sweep(exp, store=store_dir / "cluster.sqlite", limit=n_cases,
                             scheduler=client)
            cpu1 = client.run(time.process_time)
        worker_cpu = sum(cpu1[w] - cpu0[w] for w in cpu0)
        out["cluster"] = {**dist.as_dict(), "worker_cpu_seconds": worker_cpu,
                          "cpu_ms_per_case": 1e3 * worker_cpu / max(1, dist.cases_run_now)}
        print(f"LocalCluster ({cluster_workers} workers x 1 thread): {dist.cases_run_now} cases "
              f"in {dist.seconds:.1f} s = {dist.cases_per_s:.0f} cases/s ({worker_cpu:.1f} "
              f"worker CPU s)")
    return out


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    print(json.dumps(bench_sweep(n), indent=2))

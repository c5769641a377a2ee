"""``fvsafc bench``: time the compiled simulator on Example 1 against its speed targets."""

from __future__ import annotations

import argparse
import contextlib
import inspect
import json
import os
import sys

from fvsafc.cli import _args

NAME = "bench"
HELP = ("time Example 1 (10 s at 1 ms): one run, a fresh process, a 1000-case batch, the "
        "python-control and plain-Python peers and settling_time, against the speed targets")


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--batch", type=_args.count, default=1000, metavar="N",
                   help="cases in the batch benchmark (default 1000; other sizes are scaled)")
    p.add_argument("--repeat", type=_args.count, default=20, metavar="R",
                   help="runs of the single-run benchmark, best taken (default 20)")
    p.add_argument("--t-final", type=_args.positive, default=10.0, help="horizon in s (default 10)")
    p.add_argument("--pc-horizon", type=_args.positive, default=0.5, metavar="S",
                   help="horizon simulated by the peers (python-control, reference), scaled to "
                        "--t-final (default 0.5)")
    p.add_argument("--jitcdde-horizon", type=_args.number(0.0, strict=False), default=0.1,
                   metavar="S",
                   help="horizon simulated by the jitcdde peer, scaled to --t-final (default "
                        "0.1; 0 skips it; it needs the jitcdde extra)")
    p.add_argument("--no-fresh", action="store_true", help="skip the fresh-process benchmark")
    p.add_argument("--no-bounds", action="store_true", help="skip the bounds benchmark")
    p.add_argument("--strict", action="store_true", help="exit 1 if a target is missed")
    p.add_argument("--sweep", type=_args.non_negative, default=0, metavar="N",
                   help="also time an N-case Example 1 sweep, embedded pool and a 2-worker dask "
                        "LocalCluster (target: 10000 cases in 20 s on the embedded pool; "
                        "other sizes are scaled)")
    p.add_argument("--sweep-file", type=_args.path, default=None, metavar="FILE",
                   help="time --sweep N on this sweep file instead of "
                        "analysis/sweeps/example1_seeds.toml (e.g. example1_drawn_gains.toml: "
                        "one configuration per case); the target is then not judged")


@contextlib.contextmanager
def stdout_to_stderr():
    """Send everything written to stdout to stderr, file descriptor 1 included.

    Under ``--json`` stdout carries one JSON object. The sweep benchmark's dask cluster starts
    worker processes that inherit descriptor 1 and may log to it whatever the logging levels
    of this process say (a 10,000-case run once put 33 lines of them before the JSON), so
    redirecting ``sys.stdout`` alone is not enough.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved, 1)
        os.close(saved)


#: Measured costs (README, Performance) of the peers, which are not the compiled loop: the
#: python-control and plain-Python peers per control step, the jitcdde peer per step before
#: and after its delay of 2.7 s has passed.
PEER_STEP_S = 0.34e-3 + 0.82e-3
JITCDDE_STEP_S, JITCDDE_LATE_STEP_S, JITCDDE_DELAY_S = 0.74e-3, 0.14, 2.7


def expected_seconds(args: argparse.Namespace, dt: float) -> float:
    """The benchmark's expected wall time, from its sizes and the measured costs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of ``fvsafc bench``.
    dt : float
        The benchmark's control period (s).

    Returns
    -------
    float
        Seconds.
    """
    from fvsafc.simulation.budget import TRACED_CALL_S, typical_run_seconds

    run = dict(n_loops=2, n_steps=max(1, round(args.t_final / dt)), substeps=1, n_rules=81)
    threads = os.cpu_count() or 1
    total = args.repeat * (TRACED_CALL_S + typical_run_seconds(**run))
    total += typical_run_seconds(**run, batch=args.batch, threads=threads)
    total += PEER_STEP_S * args.pc_horizon / dt
    early = min(args.jitcdde_horizon, JITCDDE_DELAY_S)
    total += (JITCDDE_STEP_S * early
              + JITCDDE_LATE_STEP_S * (args.jitcdde_horizon - early)) / dt
    # The sweep's cases are 10 s Example 1 runs, on the embedded pool and on the cluster.
    sweep = dict(run, n_steps=max(1, round(10.0 / dt)))
    return total + 2 * typical_run_seconds(**sweep, batch=args.sweep, threads=threads)


def _check_time(args: argparse.Namespace, dt: float) -> None:
    """Refuse sizes whose benchmark would outlast the run-time ceiling, before it starts.

    ``--batch 1000000000000`` or ``--t-final 1e9`` started the benchmarks, to run for years.
    """
    from fvsafc.simulation.budget import TIME_ENV, duration, run_time_limit_s

    total, limit = expected_seconds(args, dt), run_time_limit_s()
    if total > limit:
        raise _args.UsageError(
            f"the benchmark of --batch {args.batch}, --repeat {args.repeat}, --t-final "
            f"{args.t_final:g}, --pc-horizon {args.pc_horizon:g}, --jitcdde-horizon "
            f"{args.jitcdde_horizon:g} and --sweep {args.sweep} would take ~{duration(total)}, "
            f"over the limit of {duration(limit)} ({TIME_ENV}): smaller sizes, or raise it")


def _check_sweep_cases(args: argparse.Namespace) -> None:
    """Refuse a sweep file that is no experiment, or has fewer cases than ``--sweep N``.

    A file that is not UTF-8 text showed a UnicodeDecodeError traceback; one with fewer cases
    was timed on those (a file without a sweep on its one case) and scaled up without a word,
    after every other benchmark had run.
    """
    if args.sweep_file is None:
        from fvsafc.benchmarks.sweep import DEFAULT_SWEEP_FILE

        option, file = "--sweep", DEFAULT_SWEEP_FILE
    else:
        option, file = "--sweep-file", args.sweep_file
    exp = _args.experiment_file(option, os.fspath(file))
    if exp.n_cases < args.sweep:
        raise _args.UsageError(f"--sweep {args.sweep}: more cases than the {exp.n_cases} of "
                               f"the sweep file {os.fspath(file)!r}: give --sweep at most "
                               f"{exp.n_cases}")


def run(args: argparse.Namespace) -> int:
    from fvsafc.benchmarks.suite import format_table, run_bench

    # Counts and times are checked by their types; both horizons must also be whole numbers
    # of the benchmark's control period.
    dt = inspect.signature(run_bench).parameters["dt"].default
    _args.horizon("--t-final", args.t_final, dt)
    _args.horizon("--pc-horizon", args.pc_horizon, dt)
    if args.pc_horizon < 2 * dt:
        # python-control's input_output_response needs two time points.
        raise _args.UsageError(f"--pc-horizon {args.pc_horizon:g}: must be at least two "
                               f"control periods ({2 * dt:g} s)")
    if args.jitcdde_horizon > 0:
        _args.horizon("--jitcdde-horizon", args.jitcdde_horizon, dt)
    if args.sweep_file is not None and args.sweep == 0:
        raise _args.UsageError("--sweep-file: times the sweep of --sweep N, which is 0")
    if args.sweep > 0:
        _check_sweep_cases(args)
    _check_time(args, dt)
    result = run_bench(batch=args.batch, repeat=args.repeat, t_final=args.t_final,
                       python_control_horizon=args.pc_horizon, fresh=not args.no_fresh,
                       bounds=not args.no_bounds, jitcdde_horizon=args.jitcdde_horizon)
    if args.sweep > 0:
        from fvsafc.benchmarks.suite import check_targets, figures_with_targets
        from fvsafc.benchmarks.sweep import TARGET_CASES, bench_sweep

        # Its progress lines go to stderr under --json, which prints one JSON object.
        with stdout_to_stderr() if args.json else contextlib.nullcontext():
            result["sweep"] = (bench_sweep(args.sweep) if args.sweep_file is None
                               else bench_sweep(args.sweep, file=args.sweep_file, judged=False))
        if args.sweep_file is None:
            result["sweep_10000_s"] = result["sweep"]["local"][f"seconds_per_{TARGET_CASES}"]
            if args.sweep != TARGET_CASES:
                result["notes"].append(f"sweep_10000_s scaled linearly from {args.sweep} cases")
        else:
            result["notes"].append(f"sweep of {args.sweep_file}: the example1_seeds target is "
                                   "not judged on another file")
        result["checks"] = check_targets(result)
        result["figures"] = figures_with_targets(result)
    if args.json:
        print(json.dumps(result, indent=2, default=str))
    else:
        print(format_table(result))
    missed = [row["figure"] for row in result["checks"] if row["passed"] is False]
    return 1 if args.strict and missed else 0

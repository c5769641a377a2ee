"""``fvsafc bench``: time the compiled simulator on Example 1 against its speed targets."""

from __future__ import annotations

import argparse
import json

NAME = "bench"
HELP = ("time Example 1 (10 s at 1 ms): one run, a fresh process, a 1000-case batch and the "
        "python-control version, against the speed targets")


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--batch", type=int, default=1000, metavar="N",
                   help="cases in the batch benchmark (default 1000; other sizes are scaled)")
    p.add_argument("--repeat", type=int, default=20, metavar="R",
                   help="runs of the single-run benchmark, best taken (default 20)")
    p.add_argument("--t-final", type=float, default=10.0, help="horizon in s (default 10)")
    p.add_argument("--pc-horizon", type=float, default=0.5, metavar="S",
                   help="horizon simulated by python-control, scaled to --t-final (default 0.5)")
    p.add_argument("--no-fresh", action="store_true", help="skip the fresh-process benchmark")
    p.add_argument("--no-bounds", action="store_true", help="skip the bounds benchmark")
    p.add_argument("--strict", action="store_true", help="exit 1 if a target is missed")
    p.add_argument("--sweep", type=int, default=0, metavar="N",
                   help="also time an N-case Example 1 sweep, embedded pool and a 2-worker dask "
                        "LocalCluster (issue target: 10000 cases in 60 s)")


def run(args: argparse.Namespace) -> int:
    from fvsafc.benchmarks.suite import format_table, run_bench

    if args.batch < 1 or args.repeat < 1:
        raise SystemExit(f"fvsafc bench: --batch and --repeat must be >= 1, got "
                         f"{args.batch} and {args.repeat}")
    result = run_bench(batch=args.batch, repeat=args.repeat, t_final=args.t_final,
                       python_control_horizon=args.pc_horizon, fresh=not args.no_fresh,
                       bounds=not args.no_bounds)
    if args.sweep > 0:
        from fvsafc.benchmarks.sweep import bench_sweep

        result["sweep"] = bench_sweep(args.sweep)
    if args.json:
        print(json.dumps(result, indent=2, default=str))
    else:
        print(format_table(result))
    missed = [row["figure"] for row in result["checks"] if row["passed"] is False]
    return 1 if args.strict and missed else 0

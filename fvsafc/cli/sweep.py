"""``fvsafc sweep FILE.toml``: run every case of an experiment file into its result store."""

from __future__ import annotations

import argparse
import json
import sys

NAME = "sweep"
HELP = "run the cases of an experiment file (grids, random draws, seeds) into a result store"


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc sweep``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("file", help="experiment file (TOML)")
    p.add_argument("--workers", type=int, default=None,
                   help="threads of the embedded local pool (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on this dask.distributed scheduler instead (tcp://host:8786)")
    p.add_argument("--store", metavar="PATH", default=None,
                   help="SQLite result store (default: FILE with the suffix .sqlite)")
    p.add_argument("--limit", type=int, default=None, metavar="N",
                   help="only the first N cases")
    p.add_argument("--summary", metavar="DIR", default=None,
                   help="write heatmaps, the reaching-time distribution and the worst cases "
                        "into DIR")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: cases_total, cases_done, cases_run_now, "
                        "cases_per_s, ...")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc sweep`` and print the report (or one JSON object).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status 0 (ok) or 2 (invalid file or option).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.experiments.experiment import load_experiment
    from fvsafc.experiments.sweep import run_sweep, summarize

    if args.workers is not None and args.workers < 1:
        print(f"fvsafc sweep: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    if args.limit is not None and args.limit < 0:
        print(f"fvsafc sweep: --limit must be >= 0, got {args.limit}", file=sys.stderr)
        return 2
    try:
        exp = load_experiment(args.file)
        progress = None
        if not args.json:
            def progress(done: int, total: int) -> None:
                print(f"\r{done}/{total} cases", end="", file=sys.stderr, flush=True)
        report = run_sweep(exp, store=args.store, workers=args.workers,
                           scheduler=args.scheduler, limit=args.limit, progress=progress)
        if not args.json:
            print(file=sys.stderr)
        out = report.as_dict()
        if args.summary:
            summary = summarize(report.store, args.summary)
            out["summary"] = {"dir": args.summary, "figures": summary.get("figures", [])}
    except ParameterError as exc:
        print(f"fvsafc sweep: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{report.experiment}: {report.cases_done}/{report.cases_total} cases in "
          f"{report.store}; ran {report.cases_run_now} now in {report.seconds:.1f} s "
          f"({report.cases_per_s:.3g} cases/s, {report.executor}); {report.diverged} diverged")
    if args.summary:
        print("summary: " + ", ".join([f"{args.summary}/summary.json",
                                       *out["summary"]["figures"]]))
    return 0

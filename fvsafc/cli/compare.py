"""``fvsafc compare``: every controller on an example over seeds, as a table, JSON or plots."""

from __future__ import annotations

import argparse
import json

NAME = "compare"
HELP = ("compare FVSAFC with the baselines and ablations (tuned by one procedure, same "
        "max|u| budget) on example1 or example2 over seeds")


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc compare``.

    The example, variant, controller and eps choices come from the registries.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    from fvsafc.control.controller import EPS_SOURCES
    from fvsafc.control.registry import CONTROLLERS
    from fvsafc.examples.registry import EXAMPLE_NAMES, EXAMPLES

    variants = list(dict.fromkeys(v for ex in EXAMPLES.values() for v in ex.variants))
    p.add_argument("example", choices=EXAMPLE_NAMES)
    p.add_argument("--seeds", type=int, default=5, metavar="N",
                   help="number of seeds 0..N-1 (initial weights, scenario noise); default 5")
    p.add_argument("--variant", action="append", choices=variants, dest="variants",
                   help="example1 variant(s) to run (repeatable; default: all)")
    p.add_argument("--controller", action="append", choices=list(CONTROLLERS), dest="controllers",
                   help="controller(s) to run (repeatable; default: all)")
    p.add_argument("--t-final", type=float, default=10.0, help="horizon (s); default 10")
    p.add_argument("--eps-source", choices=list(EPS_SOURCES), default="oracle",
                   help="source of eps (9) for the fuzzy controllers; default oracle")
    p.add_argument("--tuning-t-final", type=float, default=10.0,
                   help="horizon (s) of the tuning runs; default 10")
    p.add_argument("--retune", action="store_true", help="ignore cached tuning results")
    p.add_argument("--json", action="store_true",
                   help="print JSON: one object per controller (and variant) under 'results'")
    p.add_argument("--plot", metavar="DIR", help="write error and control plots into DIR")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc compare`` and print the tables (or one JSON object).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status 0.
    """
    from fvsafc.studies.compare import (
        compare,
        format_linear_checks,
        format_table,
        format_tuning_table,
        paper_reference,
        plot_comparison,
    )

    result = compare(args.example, seeds=args.seeds, variants=args.variants,
                     controllers=args.controllers, t_final=args.t_final,
                     eps_source=args.eps_source, tuning_t_final=args.tuning_t_final,
                     retune=args.retune)
    plots = [str(p) for p in plot_comparison(result, args.plot)] if args.plot else []
    if args.json:
        print(json.dumps({**result.as_dict(), "plots": plots}, indent=2))
        return 0
    for variant in result.variants:
        print(format_table(result, variant))
        print()
        print(paper_reference(result.example, variant))
        print()
    print("**Gains** (procedure: fvsafc.studies.tuning, grid-per-loop; budget = max|u| of "
          "fvsafc with the paper's gains, nominal, seed 0)")
    print()
    print(format_tuning_table(result))
    if result.linear_checks:
        print()
        print("**Linear SMC in its boundary layer** (python-control margins; the delay by "
              "control.pade and exactly)")
        print()
        print(format_linear_checks(result))
    for path in plots:
        print(f"wrote {path}")
    return 0

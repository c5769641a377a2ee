"""``fvsafc compare``: every controller on an example over seeds, as a table, JSON or plots."""

from __future__ import annotations

import argparse
import inspect
import json

from fvsafc.cli import _args

NAME = "compare"
HELP = ("compare FVSAFC with the baselines and ablations (tuned by one procedure, same "
        "max|u| budget) on a built-in example or an experiment file's plant, over seeds")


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
    from fvsafc.examples.registry import EXAMPLES

    variants = list(dict.fromkeys(v for ex in EXAMPLES.values() for v in ex.variants))
    _args.add_subject(p)
    p.add_argument("--seeds", type=_args.count, default=5, metavar="N",
                   help="number of seeds S..S+N-1 (initial weights, scenario noise)")
    p.add_argument("--seed", type=_args.seed, default=None, metavar="S",
                   help="first seed, of the scenario and the weights alike (default: 0, or "
                        "the file's simulation.seed and weights_seed, so the first run is "
                        "`fvsafc simulate FILE`'s)")
    p.add_argument("--variant", action="append", choices=variants, dest="variants",
                   help="example1 variant(s) to run (repeatable; default: all)")
    p.add_argument("--controller", action="append", choices=list(CONTROLLERS), dest="controllers",
                   help="controller(s) to run (repeatable; default: all)")
    p.add_argument("--t-final", type=_args.positive, default=None,
                   help="horizon (s) (default: 10, or the file's)")
    p.add_argument("--eps-source", choices=list(EPS_SOURCES), default=None,
                   help="source of eps (9) for the fuzzy controllers (default: oracle, or the "
                        "file's)")
    p.add_argument("--tuning-t-final", type=_args.positive, default=None,
                   help="horizon (s) of the tuning runs (default: 10, or the file's t_final)")
    p.add_argument("--retune", action="store_true", help="ignore cached tuning results")
    p.add_argument("--json", action="store_true",
                   help="print JSON: one object per controller (and variant) under 'results'")
    _args.add_plot(p, "the error and control figures of every controller")


def check(args: argparse.Namespace):
    """Check the arguments before any tuning or simulation.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (counts and times already checked by their types).

    Returns
    -------
    Example
        The study subject; ``args`` gets the file's horizon and eps source where no flag
        gave them.

    Raises
    ------
    UsageError
        For a horizon that is not a whole number of control periods, a variant the example
        does not have, or a ``--plot`` folder that cannot be made.
    """
    from fvsafc.simulation.simulator import simulate

    subject = _args.study_subject(args.subject)
    dt = subject.run.get("dt", inspect.signature(simulate).parameters["dt"].default)
    default_t = subject.run.get("t_final", 10.0)
    args.t_final = default_t if args.t_final is None else args.t_final
    args.tuning_t_final = default_t if args.tuning_t_final is None else args.tuning_t_final
    args.eps_source = args.eps_source or subject.eps_source
    _args.horizon("--t-final", args.t_final, dt)
    _args.horizon("--tuning-t-final", args.tuning_t_final, dt)
    # A name given twice is run once (it had run, and printed, four times).
    if args.variants:
        args.variants = list(dict.fromkeys(args.variants))
    if args.controllers:
        args.controllers = list(dict.fromkeys(args.controllers))
    have = subject.variants
    for v in args.variants or ():
        if v not in have:
            raise _args.UsageError(f"--variant {v!r}: not a variant of {subject.name} "
                                   f"(its variants: {', '.join(have)})")
    if args.plot:
        _args.output_dir("--plot", args.plot)
    return subject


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

    Raises
    ------
    UsageError
        For invalid arguments (:func:`check`), before any work.
    """
    from fvsafc.studies.compare import (
        compare,
        format_linear_checks,
        format_table,
        format_tuning_table,
        paper_reference,
        plot_comparison,
    )

    subject = check(args)
    # Without --seed the subject's own runs: a file's seed and weights seed, each + k.
    seeds = args.seeds if args.seed is None else range(args.seed, args.seed + args.seeds)
    result = compare(subject, seeds=seeds,
                     variants=args.variants,
                     controllers=args.controllers, t_final=args.t_final,
                     eps_source=args.eps_source, tuning_t_final=args.tuning_t_final,
                     retune=args.retune)
    plots = ([str(p) for p in plot_comparison(result, args.plot, fmt=args.fig_format)]
             if args.plot else [])
    if args.json:
        print(json.dumps({**result.as_dict(), "plots": plots}, indent=2))
        return 0
    for variant in result.variants:
        print(format_table(result, variant))
        print()
        print(paper_reference(result.example, variant))
        print()
    from fvsafc.examples.registry import EXAMPLES
    from fvsafc.studies.compare import scenario_note
    from fvsafc.studies.tuning import TUNING_SEED

    procedures = ", ".join(sorted({r.procedure for r in result.tuning.values()})) or "none"
    own = "the paper's gains" if result.example in EXAMPLES else "the file's gains"
    seed, w_seed = subject.study_seeds(TUNING_SEED + 1)[TUNING_SEED]
    horizon = next((r.t_final for r in result.tuning.values()), None)   # the budget run's
    note = scenario_note(subject.plant("nominal"), horizon)
    print(f"**Gains** (procedure: fvsafc.studies.tuning, {procedures}; budget = max|u| of "
          f"fvsafc with {own}, nominal{f' ({note})' if note else ''}, seed {seed}"
          + (f", weights seed {w_seed}" if w_seed != seed else "") + ")")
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

"""``fvsafc simulate``: run a paper's example (or an experiment file) and print its metrics."""

from __future__ import annotations

import argparse
import json
import os
import sys

from fvsafc.cli import _args

NAME = "simulate"
HELP = "simulate example1|example2 under a controller and print the metrics"


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc simulate``.

    The example, variant and controller choices come from :mod:`fvsafc.examples.registry` and
    :mod:`fvsafc.control.registry`.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    from fvsafc.control.controller import EPS_SOURCES
    from fvsafc.control.registry import CONTROLLERS
    from fvsafc.examples.registry import EXAMPLE_NAMES, EXAMPLES

    variants = list(dict.fromkeys(v for ex in EXAMPLES.values() for v in ex.variants))
    p.add_argument("example", help=f"{' or '.join(EXAMPLE_NAMES)}, or an experiment file "
                                   f"FILE.toml")
    p.add_argument("--variant", default="nominal", choices=variants,
                   help="Example 1 scenario (Figs. 2-4)")
    p.add_argument("--controller", default="fvsafc", choices=list(CONTROLLERS),
                   help="controller of fvsafc.control.registry; the baselines with tuned gains")
    p.add_argument("--eps", default="oracle", choices=list(EPS_SOURCES),
                   help="source of the approximation error eps (9)")
    p.add_argument("--spring-k", type=_args.finite, default=None,
                   help="Example 2 spring constant k in N/m (not given in the paper)")
    p.add_argument("--seed", type=_args.seed, default=0, help="scenario seed (>= 0)")
    p.add_argument("--t-final", type=_args.positive, default=10.0, help="horizon (s)")
    p.add_argument("--dt", type=_args.positive, default=1e-3, help="control period (s)")
    p.add_argument("--substeps", type=_args.count, default=1, help="RK4 steps per control period")
    p.add_argument("--plot", metavar="DIR", help="write the figure panels as PNG into DIR")
    p.add_argument("--save", metavar="FILE", help="write every trace with units and the run's "
                   "metadata to FILE (.csv, .npz, .mat or .parquet with pyarrow)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def build(args: argparse.Namespace):
    """Plant and controllers for the arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of ``fvsafc simulate EXAMPLE``.

    Returns
    -------
    plant : Plant
        The example's plant for the variant (and spring constant).
    controllers : list of LoopController
        The named controller: the paper's FVSAFC loops (15) for ``fvsafc``, the tuned gains
        for the others (:func:`fvsafc.studies.controllers.controllers_for`).
    """
    from fvsafc.examples.registry import EXAMPLES, example_spec
    from fvsafc.studies.controllers import controllers_for

    spec = example_spec(args.example)
    options = {}
    if args.spring_k is not None:
        if "spring_k" not in spec.options:
            owners = " and ".join(n for n, ex in EXAMPLES.items() if "spring_k" in ex.options)
            raise _args.UsageError(f"--spring-k {args.spring_k:g}: applies to {owners} only, "
                                   f"not {args.example}")
        options["spring_k"] = args.spring_k
    plant = spec.plant(args.variant, **options)
    return plant, controllers_for(args.example, args.controller, eps_source=args.eps)


def run_and_report(make_run, *, json_out: bool, header: list[str],
                   extra: dict | None = None) -> int:
    """Run ``make_run() -> SimResult`` and print its metrics (or one JSON object).

    Shared by the examples and by experiment files.

    Parameters
    ----------
    make_run : callable
        ``() -> SimResult``; may raise SimulationDiverged or ParameterError.
    json_out : bool
        Print one JSON object instead of the table.
    header : list of str
        Lines printed above the table.
    extra : dict, optional
        Keys added to the JSON object; ``_plot_dir`` and ``_prefix`` ask for figures.

    Returns
    -------
    int
        Exit status 0 (ok), 1 (diverged: the message names time, loop and state), 2 (invalid
        parameters).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.common.formatting import fmt
    from fvsafc.simulation.simulator import SimulationDiverged

    try:
        res = make_run()
    except SimulationDiverged as exc:
        if json_out:
            print(json.dumps({"diverged": True, "error": str(exc), "time": exc.time,
                              "loop": exc.loop + 1, "state": exc.state}))
        else:
            print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 1
    except ParameterError as exc:
        print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 2
    out = {**(extra or {}), **res.as_dict()}
    plot_dir = out.pop("_plot_dir", None)
    if plot_dir:
        from fvsafc.simulation.plots import plot_run

        out["plots"] = [str(p) for p in plot_run(res, plot_dir, prefix=out.pop("_prefix", ""))]
    out.pop("_prefix", None)
    if out.get("_save"):
        out["saved"] = str(res.save(out["_save"]))
    out.pop("_save", None)
    if json_out:
        print(json.dumps(out))
        return 0
    m = res.metrics
    for line in header:
        print(line)
    print(f"compiled loop {res.wall_time_s * 1e3:.1f} ms")
    rows = [("RMS e (38) [rad]", m.rms), ("settle |e| <= band [s]", m.settle_time["e"]),
            ("settle |e'| <= band [s]", m.settle_time["edot"]),
            ("settle |s| <= band [s]", m.settle_time["s"]),
            ("reach |s| <= delta [s]", m.reach_time), ("delta", res.delta),
            ("max |u|", m.max_abs_u), ("chattering [TV(u)/s]", m.chattering),
            ("energy int u^2 dt", m.energy)]
    print(f"{'metric':<26} " + "  ".join(f"loop {i + 1:<6}" for i in range(len(m.rms))))
    for name, vals in rows:
        print(f"{name:<26} {'  '.join(fmt(x) for x in vals)}")
    if out.get("plots"):
        print("figures: " + ", ".join(out["plots"]))
    if out.get("saved"):
        print(f"wrote {out['saved']}")
    return 0


def check(args: argparse.Namespace) -> None:
    """Check the arguments of a run of an example before building (and tuning) its controllers.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (numbers already checked by their types).

    Raises
    ------
    UsageError
        For a horizon that is not a whole number of control periods, ``--spring-k`` for an
        example without a spring, or a ``--plot`` folder that cannot be made.
    """
    from fvsafc.examples.registry import EXAMPLES, example_spec

    spec = example_spec(args.example)
    _args.horizon("--t-final", args.t_final, args.dt)
    if args.spring_k is not None and "spring_k" not in spec.options:
        owners = " and ".join(n for n, ex in EXAMPLES.items() if "spring_k" in ex.options)
        raise _args.UsageError(f"--spring-k {args.spring_k:g}: applies to {owners} only, "
                               f"not {args.example}")
    if args.variant not in spec.variants:
        raise _args.UsageError(f"--variant {args.variant!r}: not a variant of {args.example} "
                               f"(its variants: {', '.join(spec.variants)})")
    if args.plot:
        _args.output_dir("--plot", args.plot)
    if args.save:
        save_target("--save", args.save)


def save_target(option: str, value: str) -> None:
    """Refuse a ``--save`` file before the run: its folder, its suffix, pyarrow for Parquet.

    Parameters
    ----------
    option : str
        The option to name.
    value : str
        The path given.

    Raises
    ------
    UsageError
        If the file cannot be written, has another suffix or needs a missing pyarrow.
    """
    import importlib.util
    from pathlib import Path

    from fvsafc.simulation.export import SAVE_FORMATS

    _args.output_file(option, value)
    suffix = Path(value).suffix.lower()
    if suffix not in SAVE_FORMATS:
        raise _args.UsageError(f"{option} {value!r}: the suffix must be one of "
                               f"{', '.join(SAVE_FORMATS)}, got {suffix or 'none'!r}")
    if suffix == ".parquet" and importlib.util.find_spec("pyarrow") is None:
        raise _args.UsageError(f"{option} {value!r}: .parquet needs pyarrow, which is not "
                               f"installed (pip install pyarrow), or use .csv, .npz or .mat")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status, as :func:`run_and_report`.
    """
    from fvsafc.examples.registry import EXAMPLE_NAMES

    if args.example not in EXAMPLE_NAMES:
        if args.save:
            save_target("--save", args.save)
        return run_experiment_file(args.example, args.json, save=args.save)
    from fvsafc.common.errors import ParameterError
    from fvsafc.simulation.simulator import simulate

    check(args)
    try:
        plant, ctrls = build(args)
    except ParameterError as exc:
        print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 2
    header = [plant.description,
              f"controller {args.controller}, eps {args.eps}, seed {args.seed}, "
              f"{args.t_final:g} s at dt = {args.dt:g} s"]
    extra = {"_plot_dir": args.plot, "_prefix": f"{args.example}_{args.variant}_",
             "_save": args.save}
    return run_and_report(
        lambda: simulate(plant, ctrls, args.t_final, dt=args.dt, substeps=args.substeps,
                         seed=args.seed, throw=True),
        json_out=args.json, header=header, extra=extra)


def run_experiment_file(path: str, json_out: bool = False, *, save: str | None = None) -> int:
    """``fvsafc simulate FILE.toml``: run the experiment's first case and print its metrics.

    A file with a sweep runs its first grid point with its first seed here; ``fvsafc sweep``
    runs them all.

    Parameters
    ----------
    path : str
        The experiment file.
    json_out : bool
        Print one JSON object.
    save : str, optional
        Write the run's traces to this file (``--save``).

    Returns
    -------
    int
        Exit status 0 (ok), 1 (diverged), 2 (invalid file).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.examples.registry import EXAMPLE_NAMES
    from fvsafc.experiments.experiment import simulate_config

    if not path.endswith(".toml") and not os.path.exists(path):
        raise _args.UsageError(f"EXAMPLE {path!r}: neither an example ({', '.join(EXAMPLE_NAMES)}) "
                               f"nor an experiment file FILE.toml")
    exp = _args.experiment_file("FILE", path)
    try:
        case = next(exp.cases(limit=1))
        cfg = exp.resolve(case.params, case.seed)
    except ParameterError as exc:
        print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 2
    header = [f"{exp.name}: {cfg['controller']['kind']} (eps {cfg['controller']['eps_source']}), "
              f"case seed {case.seed}, scenario seed {cfg['simulation']['seed']}, "
              f"{cfg['simulation']['t_final']:g} s"]
    if exp.n_cases > 1:
        header.append(f"first of {exp.n_cases} cases; `fvsafc sweep {path}` runs them all")
    extra = {"experiment": exp.name, "file": str(path),
             "case": {"seed": case.seed, "params": case.params, "drawn": exp.draw(case.seed)},
             "cases_in_sweep": exp.n_cases, "_save": save}
    return run_and_report(lambda: simulate_config(cfg), json_out=json_out, header=header,
                          extra=extra)

"""``fvsafc simulate``: run a paper's example (or an experiment file) and print its metrics."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable

from fvsafc.cli import _args

NAME = "simulate"
HELP = "simulate a built-in example or an experiment file under a controller and print the metrics"


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc simulate``.

    The example, variant and controller choices come from :mod:`fvsafc.examples.registry` and
    :mod:`fvsafc.control.registry`. Every option defaults to the file's value for an
    experiment file (and to the value shown for a built-in example); given, it applies over
    the file's.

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
    p.add_argument("--variant", default=None, choices=variants,
                   help="Example 1 scenario (Figs. 2-4) (default: nominal, or the file's)")
    p.add_argument("--controller", default=None, choices=list(CONTROLLERS),
                   help="controller of fvsafc.control.registry; the baselines with tuned gains "
                        "(default: fvsafc, or the file's controller.kind)")
    p.add_argument("--eps-source", dest="eps_source", default=None,
                   choices=list(EPS_SOURCES),
                   help="source of the approximation error eps (9) (default: oracle, or the "
                        "file's)")
    p.add_argument("--spring-k", type=_args.finite, default=None,
                   help="Example 2 spring constant k in N/m, not given in the paper "
                        "(default: 1)")
    p.add_argument("--seed", type=_args.seed, default=None,
                   help="seed of the initial weights and the scenario (default: 0, or the "
                        "file's)")
    p.add_argument("--t-final", type=_args.positive, default=None,
                   help="horizon in s (default: 10, or the file's)")
    p.add_argument("--dt", type=_args.positive, default=None,
                   help="control period in s (default: 0.001, or the file's)")
    p.add_argument("--substeps", type=_args.count, default=None,
                   help="RK4 steps per control period (default: 1, or the file's)")
    _args.add_plot(p, "the figure panels (tracking, error, surface, control)")
    p.add_argument("--save", metavar="FILE", type=_args.path,
                   help="write every trace with units and the run's metadata (the initial "
                        "weights v0 among it) to FILE (.csv, .npz, .mat or .parquet with "
                        "pyarrow)")
    p.add_argument("--harness", action="store_true",
                   help="with --save: also the exported C library's inputs at every step "
                        "(x, x_tau, ref, lumped), replayed from the run (docs/deploying.md; "
                        "the first time for a plant compiles the replay, ~15 s)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: the metrics and what ran (plant, controller, "
                        "gains, seed, t_final, dt)")


#: Defaults of the options of a built-in example (a file gives its own).
EXAMPLE_DEFAULTS = {"variant": "nominal", "controller": "fvsafc", "eps_source": "oracle",
                    "seed": 0, "t_final": 10.0, "dt": 1e-3, "substeps": 1}


def run_and_report(make_run, *, json_out: bool, header: list[str],
                   extra: dict | None = None) -> int:
    """Run ``make_run() -> SimResult`` and print its metrics (or one JSON object).

    Shared by the examples and by experiment files.

    Parameters
    ----------
    make_run : callable
        ``() -> SimResult``, failed or not (a failed run's traces up to the failure are
        plotted and saved as asked for); may raise ParameterError.
    json_out : bool
        Print one JSON object instead of the table.
    header : list of str
        Lines printed above the table.
    extra : dict, optional
        Keys added to the JSON object; ``_plot_dir`` and ``_prefix`` ask for figures,
        ``_save`` a file, with ``_harness(res) -> dict`` the C library's inputs in it.

    Returns
    -------
    int
        Exit status 0 (ok), 1 (diverged: the message names time, loop and state), 2 (invalid
        parameters).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.simulation.simulator import SimulationDiverged

    written: dict = {}
    try:
        res = make_run()
        if not res.success:
            # The traces up to the failure are what a user needs to see why: written as
            # asked for, then the failure is reported.
            written = _write_partial(res, extra or {})
            res.raise_for_status()
    except SimulationDiverged as exc:
        if json_out:
            # What ran (the keys a successful run prints before its metrics), then the
            # failure as a SimResult states it (success, status, message) and where.
            culprit = {"function": exc.function, "at": exc.at} if exc.function else {}
            out = {k: v for k, v in (extra or {}).items() if not k.startswith("_")}
            out.update({"diverged": True, "success": False, "status": exc.status,
                        "message": str(exc), "error": str(exc), "time": exc.time,
                        "loop": exc.loop + 1, "state": exc.state, **culprit, **written})
            print(json.dumps(out))
        else:
            print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 1
    except ParameterError as exc:
        print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 2
    out = {**(extra or {}), **res.as_dict()}
    plot_dir = out.pop("_plot_dir", None)
    if plot_dir and res.t.size < 2:
        # One sample (t_final = dt) draws no line: say so rather than write empty panels.
        print(f"fvsafc simulate: no figures: the run holds {res.t.size} sample (t_final = dt);"
              " a line needs two", file=sys.stderr)
        out["plots"], plot_dir = [], None
    if plot_dir:
        from fvsafc.simulation.plots import plot_run

        out["plots"] = [str(p) for p in plot_run(res, plot_dir, prefix=out.pop("_prefix", ""),
                                                 fmt=out.pop("_format", "png"))]
    out.pop("_format", None)
    out.pop("_prefix", None)
    if out.get("_save"):
        out["saved"] = str(_save(res, out["_save"], out.get("_harness")))
    out.pop("_save", None)
    out.pop("_basis", None)
    out.pop("_harness", None)
    if json_out:
        print(json.dumps(out))
        return 0
    for line in header:
        print(line)
    print(f"compiled loop {res.wall_time_s * 1e3:.1f} ms")
    for line in metrics_table(res.metrics, res.delta, res.units, float(res.t[-1]),
                              laws=res.laws):
        print(line)
    for path in out.get("plots", []):
        print(f"wrote {path}")
    if out.get("saved"):
        print(f"wrote {out['saved']}")
    return 0


#: A settle time later than this share of the run is marked: inside for its last tenth or less,
#: the run shows no more than that the signal was inside when it stopped.
LATE_SETTLE_SHARE = 0.9


def _value(m, key: tuple[str, ...]):
    """The metric at ``key`` of :class:`~fvsafc.simulation.metrics.MetricSpec` in ``m``."""
    value = getattr(m, key[0])
    for k in key[1:]:
        value = value[k]
    return value


def metrics_table(m, delta, units, t_end: float | None = None, *, laws=None) -> list[str]:
    """The lines of simulate's metrics table, one column per loop.

    Parameters
    ----------
    m : Metrics
        The run's metrics.
    delta : sequence of float
        The layer of each loop's reach time (delta (33)-(34), never below the band; Phi).
    units : str, sequence of str or None
        The outputs' units (:func:`fvsafc.common.formatting.loop_units`).
    t_end : float, optional
        The run's last sample time: a settle time after :data:`LATE_SETTLE_SHARE` of it is
        marked ``*`` and explained below the table.
    laws : sequence of LoopLaw, optional
        Each loop's law (:func:`fvsafc.simulation.reaching.loop_law`): the layer is in the unit
        of its surface, that of e for (2) (the default), of e' for the linear and terminal
        surfaces (:func:`fvsafc.simulation.reaching.surface_per_s`).

    Returns
    -------
    list of str
        Where every loop has the same unit, it is in the rows' names (``max |u| [m/s^2]``);
        where they differ, each loop's column is headed by its output's unit and every cell
        of a quantity with a unit carries it (``131.2 rad/s^2``), so that no value of u is
        read in the unit of q.
    """
    from fvsafc.common.formatting import fmt, loop_units, shared_unit
    from fvsafc.simulation.metrics import METRICS, metric_unit
    from fvsafc.simulation.reaching import surface_per_s

    units = loop_units(units, len(m.rms))
    same = shared_unit(units)
    surface = [surface_per_s(law) for law in laws] if laws else [0] * len(units)
    # (name, values, the metric of METRICS whose unit it takes, or None for seconds): the
    # metrics with a table row, in the order of METRICS; the layer row shows ``delta``.
    rows = [(spec.table + (" [s]" if spec.unit == "s" else ""),
             delta if spec.name == "delta" else _value(m, spec.key),
             None if spec.unit == "s" else spec.name)
            for spec in METRICS if spec.table is not None]
    names, cells = [], []
    # A time that does not exist was never reached; a quantity without a value (the
    # total variation of a run of one sample) is not available: "n/a", not "never".
    value = lambda x: fmt(x, none="n/a")  # noqa: E731

    def late(name: str, x: float) -> bool:
        return (t_end is not None and name.startswith("settle")
                and LATE_SETTLE_SHARE * t_end < x <= t_end)

    marked = False
    for name, vals, metric in rows:
        if metric is None:
            names.append(name)
            cells.append([fmt(x) + ("*" if late(name, x) else "") for x in vals])
            marked = marked or any(late(name, x) for x in vals)
            continue
        row = [metric_unit(metric, u, k) for u, k in zip(units, surface)]
        if len(set(row)) == 1:
            names.append(f"{name} [{row[0]}]" if row[0] else name)
            cells.append([value(x) for x in vals])
        else:
            names.append(name)
            cells.append([value(x) + (" " + r if r and value(x) != "n/a" else "")
                          for x, r in zip(vals, row)])
    heads = [f"loop {i + 1}" if same or not u else f"loop {i + 1} ({u})"
             for i, u in enumerate(units)]
    width = max(len(c) for line in cells for c in [*line, *heads])
    wide = max(len(name) for name in names)
    lines = [f"{'metric':<{wide}} " + "  ".join(f"{h:<{width}}" for h in heads).rstrip()]
    for name, line in zip(names, cells):
        lines.append(f"{name:<{wide}} " + "  ".join(f"{c:<{width}}" for c in line).rstrip())
    if marked:
        lines.append(f"* inside the band only over the run's last {1 - LATE_SETTLE_SHARE:.0%} "
                     "or less: a longer run (--t-final) tells whether it stays")
    return lines


def _write_partial(res, extra: dict) -> dict:
    """Figures and the saved traces of a failed run, up to its failure (named on stderr).

    Returns
    -------
    dict
        ``plots`` (the figures' paths) and ``saved`` (the file's), as the JSON of a
        successful run names them; empty when the run failed at its first step.
    """
    written: dict = {}
    if res.t.size < 2:
        # Failed at its first step: nothing to draw or save, and the user is told so.
        asked = [what for key, what in (("_plot_dir", "no figures"), ("_save", "no file"))
                 if extra.get(key)]
        if asked:
            print(f"fvsafc simulate: {' and '.join(asked)} written: the run failed at its "
                  f"first step ({res.t.size} sample before the failure)", file=sys.stderr)
        return written
    if extra.get("_plot_dir"):
        from fvsafc.simulation.plots import plot_run

        written["plots"] = [str(p) for p in plot_run(
            res, extra["_plot_dir"], prefix=extra.get("_prefix", ""),
            fmt=extra.get("_format", "png"))]
        for path in written["plots"]:
            print(f"wrote {path} (up to the failure)", file=sys.stderr)
    if extra.get("_save"):
        written["saved"] = str(_save(res, extra["_save"], extra.get("_harness")))
        print(f"wrote {written['saved']} (up to the failure)", file=sys.stderr)
    return written


def _save(res, path: str, harness: Callable | None) -> os.PathLike:
    """``res`` saved to ``path``, with the C library's inputs if ``harness`` gives them."""
    from fvsafc.common.progress import activity

    if harness is None:
        return res.save(path)
    with activity("replaying the run for the C library's inputs (x_tau, ref, lumped)"):
        inputs = harness(res)
    return res.save(path, harness=inputs)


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


def loop_record(ctrl) -> dict:
    """What a loop's controller is, for ``--json``: name, surface, reaching law and gains.

    Parameters
    ----------
    ctrl : LoopController
        One loop's controller.

    Returns
    -------
    dict
        ``controller``, ``surface``, ``reaching`` and ``gains`` (the loop's gains as the
        registry names them, or its surface, reaching and adaptation parameters).
    """
    gains = dict(ctrl.info.get("params", {}))
    gains.update({k: v for k, v in ctrl.info.items() if k != "params"})
    if not gains:
        gains = {"surface_params": list(ctrl.surface_params),
                 "reaching_params": list(ctrl.reaching_params),
                 "adaptation_params": list(ctrl.adaptation_params)}
    return {"controller": ctrl.name, "surface": ctrl.surface, "reaching": ctrl.reaching,
            "gains": gains}


def _example_run(args: argparse.Namespace) -> tuple:
    """(plant, controllers, run options, header) of ``fvsafc simulate EXAMPLE``."""
    from fvsafc.examples.registry import EXAMPLES, example_spec
    from fvsafc.studies.controllers import controllers_for

    opts = {k: (getattr(args, k) if getattr(args, k) is not None else v)
            for k, v in EXAMPLE_DEFAULTS.items()}
    spec = example_spec(args.subject)
    _args.horizon("--t-final", opts["t_final"], opts["dt"],
                  "--dt" if args.dt is not None else None)
    options = {}
    if args.spring_k is not None:
        if "spring_k" not in spec.options:
            owners = " and ".join(n for n, ex in EXAMPLES.items() if "spring_k" in ex.options)
            raise _args.UsageError(f"--spring-k {args.spring_k:g}: applies to {owners} only, "
                                   f"not {args.subject}")
        options["spring_k"] = args.spring_k
    if opts["variant"] not in spec.variants:
        raise _args.UsageError(f"--variant {opts['variant']!r}: not a variant of {args.subject} "
                               f"(its variants: {', '.join(spec.variants)})")
    if args.plot:
        _args.output_dir("--plot", args.plot)
    plant = spec.plant(opts["variant"], **options)
    ctrls = controllers_for(args.subject, opts["controller"], eps_source=opts["eps_source"])
    run = {"t_final": opts["t_final"], "dt": opts["dt"], "substeps": opts["substeps"],
           "seed": opts["seed"]}
    header = [plant.description,
              f"controller {opts['controller']}, eps {opts['eps_source']}, seed {opts['seed']}, "
              f"{opts['t_final']:g} s at dt = {opts['dt']:g} s"]
    prefix = f"{args.subject}_{opts['variant']}_"
    return plant, ctrls, run, header, prefix, {}


def _file_run(args: argparse.Namespace) -> tuple:
    """(plant, controllers, run options, header) of ``fvsafc simulate FILE``, flags applied."""
    from fvsafc.examples.registry import EXAMPLES
    from fvsafc.experiments.build import build
    from fvsafc.experiments.subject import subject_from_experiment
    from fvsafc.studies.controllers import controllers_for

    path = args.subject
    exp = _args.experiment_file(_args.SUBJECT_METAVAR, path)
    case = next(exp.cases(limit=1))
    cfg = exp.resolve(case.params, case.seed)
    sim, plant_cfg = cfg["simulation"], cfg["plant"]
    for key in ("t_final", "dt", "substeps"):
        if getattr(args, key) is not None:
            sim[key] = getattr(args, key)
    if args.seed is not None:
        sim["seed"] = sim["weights_seed"] = args.seed
    _args.horizon("--t-final" if args.t_final is not None else "simulation.t_final",
                  sim["t_final"], sim["dt"], "--dt" if args.dt is not None else None)
    example = plant_cfg.get("example")
    if args.variant is not None or args.spring_k is not None:
        flag = "--variant" if args.variant is not None else "--spring-k"
        value = args.variant if args.variant is not None else args.spring_k
        if example is None:
            raise _args.UsageError(f"{flag} {value}: applies to a file whose plant is a built-in "
                                   f"example (plant.example), not to the user plant of {path}")
        spec = EXAMPLES[example]
        if args.variant is not None:
            if args.variant not in spec.variants:
                raise _args.UsageError(f"--variant {args.variant!r}: not a variant of {example} "
                                       f"(its variants: {', '.join(spec.variants)})")
            plant_cfg["variant"] = args.variant
        if args.spring_k is not None:
            if "spring_k" not in spec.options:
                raise _args.UsageError(f"--spring-k {args.spring_k:g}: {example} has no spring")
            plant_cfg["spring_k"] = args.spring_k
    if args.eps_source is not None:
        cfg["controller"]["eps_source"] = args.eps_source
    if args.plot:
        _args.output_dir("--plot", args.plot)
    built = build(cfg)
    kind = cfg["controller"]["kind"]
    ctrls = list(built.controllers)
    if args.controller is not None and args.controller != kind:
        # Another controller on the file's plant: the gains of the tuning procedure, budgeted
        # against FVSAFC with the file's gains, over the file's horizon as compare and report
        # tune them (a 5-s default had given other gains, so no row of compare reproduced).
        subject = subject_from_experiment(exp)
        ctrls = controllers_for(subject, args.controller,
                                eps_source=cfg["controller"]["eps_source"],
                                tuning_t_final=subject.run.get("t_final"))
        kind = args.controller
    # The file's weights seed for any controller (a fuzzy baseline's draw too), as compare
    # takes it, so that compare's first row is this run.
    run = {k: sim[k] for k in ("t_final", "dt", "substeps", "seed", "band", "divergence_bound",
                               "weights_seed")}
    # The case seed only seeds the file's random draws (its weights seed is sim's, which
    # --seed replaces): named only where there are draws.
    draws = f"draws of case seed {case.seed}, " if exp.random else ""
    header = [f"{exp.name}: {kind} (eps {cfg['controller']['eps_source']}), {draws}scenario "
              f"seed {sim['seed']}, weights seed {sim['weights_seed']}, "
              f"{sim['t_final']:g} s at dt = {sim['dt']:g} s"]
    if exp.n_cases > 1:
        header.append(f"first of {exp.n_cases} cases; `fvsafc sweep {path}` runs them all")
    extra = {"experiment": exp.name, "file": str(path),
             "case": {"seed": case.seed, "params": case.params, "drawn": exp.draw(case.seed)},
             "cases_in_sweep": exp.n_cases, "_basis": cfg["controller"].get("basis")}
    return built.plant, ctrls, run, header, f"{exp.name}_", extra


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

    Raises
    ------
    UsageError
        For a flag that cannot apply (``--variant`` on a user plant...) or an invalid value,
        before any run.
    """
    from fvsafc.experiments.subject import is_example_name
    from fvsafc.simulation.simulator import simulate

    if args.save:
        save_target("--save", args.save)
    elif args.harness:
        raise _args.UsageError("--harness writes the C library's inputs into the --save file; "
                               "add --save FILE")
    if is_example_name(args.subject):
        plant, ctrls, opts, header, prefix, extra = _example_run(args)
    else:
        if not os.path.exists(args.subject) and not args.subject.endswith(".toml"):
            from fvsafc.examples.registry import EXAMPLE_NAMES

            raise _args.UsageError(f"{_args.SUBJECT_METAVAR} {args.subject!r}: neither a "
                                   f"built-in example ({', '.join(EXAMPLE_NAMES)}) nor an "
                                   f"experiment file FILE.toml")
        plant, ctrls, opts, header, prefix, extra = _file_run(args)
    if args.eps_source is not None and not any(c.uses_fuzzy for c in ctrls):
        # The run would go as without it, yet its header and saved metadata name the source.
        raise _args.UsageError(f"--eps-source {args.eps_source}: controller {ctrls[0].name} "
                               f"has no fuzzy estimators, so no adaptive law reads eps (9); "
                               f"it applies to the fuzzy controllers")
    from fvsafc.cli._rules import cost_line, rule_cost

    # No flop count here: it needs the symbolic derivation, ~1 s that a warm run never spends
    # (fvsafc validate and fvsafc bench print it).
    cost = rule_cost(plant, ctrls, n_steps=round(opts["t_final"] / opts["dt"]),
                     substeps=opts["substeps"], flops=False, basis=extra.get("_basis"))
    header = [*header, cost_line(cost)]
    extra = {**extra, "_plot_dir": args.plot, "_prefix": prefix, "_save": args.save,
             "_format": args.fig_format,
             "t_final": opts["t_final"], "loops": [loop_record(c) for c in ctrls],
             "rules": cost}
    t_final = opts.pop("t_final")

    def harness(res):
        # What the simulator's controller read at every step: the check's shadow replay.
        from fvsafc.deploy.closed_loop import harness_inputs

        return harness_inputs(plant, ctrls, res, t_final=t_final,
                              divergence_bound=opts.get("divergence_bound", 1e6))

    if args.harness:
        extra["_harness"] = harness
    return run_and_report(lambda: simulate(plant, ctrls, t_final, **opts),
                          json_out=args.json, header=header, extra=extra)

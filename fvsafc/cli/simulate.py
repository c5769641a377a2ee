"""``fvsafc simulate``: run one of the paper's examples (or an experiment file) and print metrics."""

from __future__ import annotations

import argparse
import json
import sys

NAME = "simulate"
HELP = "simulate example1|example2 under a controller and print the metrics"

CONTROLLER_NAMES = ("fvsafc", "linear-smc", "linear-smc-sgn", "gd-fuzzy", "fvsafc-gd",
                    "fvsafc-linear-reach")


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("example", help="example1 or example2")
    p.add_argument("--variant", default="nominal", choices=("nominal", "varying", "step"),
                   help="Example 1 scenario (Figs. 2-4)")
    p.add_argument("--controller", default="fvsafc", choices=CONTROLLER_NAMES)
    p.add_argument("--eps", default="oracle", choices=("oracle", "measured"),
                   help="source of the approximation error eps (9)")
    p.add_argument("--spring-k", type=float, default=None,
                   help="Example 2 spring constant k in N/m (not given in the paper)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--t-final", type=float, default=10.0)
    p.add_argument("--dt", type=float, default=1e-3, help="control period (s)")
    p.add_argument("--substeps", type=int, default=1, help="RK4 steps per control period")
    p.add_argument("--plot", metavar="DIR", help="write the figure panels as PNG into DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def build(args: argparse.Namespace):
    """Plant and controllers for the arguments."""
    from fvsafc.examples import paper as examples

    kw = {}
    if args.spring_k is not None:
        if args.example != "example2":
            raise SystemExit("fvsafc simulate: --spring-k applies to example2 only")
        kw["spring_k"] = args.spring_k
    plant, ctrls = examples.get_example(args.example, variant=args.variant,
                                        eps_source=args.eps, **kw)
    if args.controller != "fvsafc":
        from fvsafc.studies.controllers import controllers_for

        ctrls = controllers_for(args.example, args.controller, eps_source=args.eps)
    return plant, ctrls


def run_and_report(make_run, *, json_out: bool, header: list[str],
                   extra: dict | None = None) -> int:
    """Run ``make_run() -> SimResult`` and print its metrics (or one JSON object).

    Shared by the examples and by experiment files. Exit status 0 (ok), 1 (diverged: the
    message names time, loop and state), 2 (invalid parameters).
    """
    from fvsafc.common.errors import ParameterError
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
    if json_out:
        print(json.dumps(out))
        return 0
    m = res.metrics
    for line in header:
        print(line)
    print(f"compiled loop {res.wall_time_s * 1e3:.1f} ms")
    fmt = lambda xs: "  ".join("never" if x is None or x == float("inf") else f"{x:.4g}"  # noqa: E731
                               for x in xs)
    rows = [("RMS e (38) [rad]", m.rms), ("settle |e| <= band [s]", m.settle_time["e"]),
            ("settle |e'| <= band [s]", m.settle_time["edot"]),
            ("settle |s| <= band [s]", m.settle_time["s"]),
            ("reach |s| <= delta [s]", m.reach_time), ("delta", res.delta),
            ("max |u|", m.max_abs_u), ("chattering [TV(u)/s]", m.chattering),
            ("energy int u^2 dt", m.energy)]
    print(f"{'metric':<26} " + "  ".join(f"loop {i + 1:<6}" for i in range(len(m.rms))))
    for name, vals in rows:
        print(f"{name:<26} {fmt(vals)}")
    if out.get("plots"):
        print("figures: " + ", ".join(out["plots"]))
    return 0


def run(args: argparse.Namespace) -> int:
    if args.example.endswith(".toml"):
        return run_experiment_file(args.example, args.json)
    from fvsafc.common.errors import ParameterError
    from fvsafc.simulation.simulator import simulate

    try:
        plant, ctrls = build(args)
    except ParameterError as exc:
        print(f"fvsafc simulate: {exc}", file=sys.stderr)
        return 2
    header = [plant.description,
              f"controller {args.controller}, eps {args.eps}, seed {args.seed}, "
              f"{args.t_final:g} s at dt = {args.dt:g} s"]
    extra = {"_plot_dir": args.plot, "_prefix": f"{args.example}_{args.variant}_"}
    return run_and_report(
        lambda: simulate(plant, ctrls, args.t_final, dt=args.dt, substeps=args.substeps,
                         seed=args.seed),
        json_out=args.json, header=header, extra=extra)


def run_experiment_file(path: str, json_out: bool = False) -> int:
    """``fvsafc simulate FILE.toml``: run the experiment's first case and print its metrics.

    A file with a sweep runs its first grid point with its first seed here; ``fvsafc sweep``
    runs them all. Exit status 0 (ok), 1 (diverged), 2 (invalid file).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.experiments.experiment import load_experiment, simulate_config

    try:
        exp = load_experiment(path)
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
             "cases_in_sweep": exp.n_cases}
    return run_and_report(lambda: simulate_config(cfg), json_out=json_out, header=header,
                          extra=extra)

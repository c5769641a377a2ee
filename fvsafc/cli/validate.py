"""``fvsafc validate FILE``: check an experiment file without running it; say what it would run."""

from __future__ import annotations

import argparse
import json
import sys

from fvsafc.cli import _args

NAME = "validate"
HELP = ("check an experiment file without running it and print what it would run (loops, "
        "expressions after substitution, rules, cases of a sweep); exit 1 if invalid, 2 if "
        "it cannot be read as a file (missing, a folder, not UTF-8)")

#: Cases of a sweep listed in full (the rest are counted).
SHOWN_CASES = 5


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc validate``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("file", metavar="FILE", help="experiment file (TOML)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def describe(exp) -> dict:
    """What an experiment would run, without running it.

    Parameters
    ----------
    exp : Experiment
        A validated experiment file.

    Returns
    -------
    dict
        ``experiment``, ``plant`` (per loop f, g, tau, d after substituting the parameters
        into tau and d, the coefficients and x0), ``controller`` (kind, eps source, per loop
        reference and gains, rules per estimator and ``rules``: the basis, weights, flops
        per step and expected time of :func:`fvsafc.cli._rules.rule_cost`), ``simulation``,
        ``run`` (control periods, expected and upper-side seconds and memory of one run,
        ``loop_compiled``: whether its loop is compiled already) and
        ``sweep`` (cases, grid and random paths, the first cases); all of them for ``case``
        (its seed, grid values and draws): the first case of the file's sweep.
    """
    from numba import get_num_threads

    from fvsafc.cli._rules import rule_cost
    from fvsafc.derive.verdicts import law_verdicts
    from fvsafc.experiments.build import build, n_rules
    from fvsafc.experiments.falsify import check_objective
    from fvsafc.experiments.subject import FVSAFC_FAMILY
    from fvsafc.experiments.subject import expression_text as text
    from fvsafc.simulation.budget import run_memory, run_seconds, sweep_seconds
    from fvsafc.simulation.compiled import first_run_compiles

    case = next(exp.cases(limit=1))
    cfg = exp.resolve(case.params, case.seed)
    built = build(cfg)
    if exp.falsify:
        # The search itself refuses it; a file that validate passes must not fail there.
        check_objective(exp, built, exp.falsify["objective"])
    plant = built.plant
    sim = cfg["simulation"]
    loops = []
    for i in range(plant.n_loops):
        f, g, d = plant.lumped(i)
        c = built.controllers[i]
        loops.append({"f": text(f), "g": text(g), "tau": text(plant.delay(i)), "d": text(d),
                      "reference": text(c.reference),
                      "gains": dict(cfg["controller"]["loop"][i]),
                      "law": law_verdicts(c.surface, c.reaching, c.surface_params,
                                          c.reaching_params)})
    rules = n_rules(built)
    n_steps = round(sim["t_final"] / sim["dt"])
    cost = rule_cost(plant, built.controllers, n_steps=n_steps, substeps=sim["substeps"],
                     basis=cfg["controller"].get("basis"))
    memory = run_memory(n_loops=plant.n_loops, n_steps=n_steps, substeps=sim["substeps"],
                        n_rules=rules)
    out = {
        "file": exp.file, "experiment": exp.name,
        # What follows is this case's (grid values and draws applied), as simulate runs it.
        "case": {"seed": case.seed, "params": dict(case.params), "drawn": exp.draw(case.seed)},
        "plant": {"name": plant.name, "loops": plant.n_loops, "x0": list(plant.x0),
                  "units": list(plant.units),
                  "coefficients": dict(plant.coefficients),
                  "variation": cfg["plant"].get("variation"), "noise": cfg["plant"].get("noise"),
                  "per_loop": loops},
        "controller": {"kind": cfg["controller"]["kind"],
                       "eps_source": cfg["controller"]["eps_source"],
                       "centres": cfg["controller"]["centres"],
                       "width": cfg["controller"]["width"], "rules_per_estimator": rules,
                       "rules": cost},
        "simulation": dict(sim),
        "run": {"control_periods": n_steps,
                "expected_seconds": cost["expected_seconds"],
                "estimated_seconds": run_seconds(n_loops=plant.n_loops, n_steps=n_steps,
                                                 substeps=sim["substeps"], n_rules=rules),
                "estimated_memory_bytes": float(sum(memory.values())),
                # A first run compiles what the cache lacks: the loop shared by every plant
                # (tens of seconds, once), the plant's f and g (about a second).
                **dict(zip(("compiles_loop", "compiles_plant"), first_run_compiles(plant))),
                "loop_compiled": not any(first_run_compiles(plant))},
        "sweep": {"cases": exp.n_cases, "seeds": [exp.seeds.start, exp.seeds.stop],
                  "threads": get_num_threads(),
                  "expected_seconds": sweep_seconds(exp.n_cases, cost["expected_seconds"],
                                                    get_num_threads(), reaching=exp.reaching),
                  "grid": {k: list(v) for k, v in exp.grid.items()},
                  "random": dict(exp.random), "reaching_columns": exp.reaching,
                  "first_cases": [{"seed": c.seed, "params": c.params}
                                  for c in exp.cases(limit=SHOWN_CASES)]},
        "falsify": exp.falsify,
        # A study (compare, report, bound) takes a file of the FVSAFC family only.
        "tuning": (_objective(exp, plant.units or ("",) * plant.n_loops)
                   if exp.config["controller"]["kind"] in FVSAFC_FAMILY else None),
    }
    return out


def _objective(exp, units) -> dict:
    """The objective a study of the file tunes and ranks by (fvsafc.studies.objective)."""
    from fvsafc.studies.objective import objective_text, weighting

    given = list((exp.tuning or {}).get("weights", ()))
    rule = weighting(units, given)
    # FVSAFC's RMS per loop is known only after its budget run: no numbers here then.
    weights = given or ([1.0] * len(units) if rule == "sum" else None)
    return {"weighting": rule, "weights": weights,
            "objective": objective_text(weights or [], units, rule)}


def render(d: dict) -> str:
    """The text form of :func:`describe`.

    Parameters
    ----------
    d : dict
        From :func:`describe`.

    Returns
    -------
    str
        One block per part, the expressions one line each.
    """
    from fvsafc.cli._rules import cost_line
    from fvsafc.common.formatting import band_text
    from fvsafc.model.plant import CoefficientVariation, DisturbanceNoise
    from fvsafc.simulation.budget import duration

    p, c, s, r, w = d["plant"], d["controller"], d["simulation"], d["run"], d["sweep"]
    lines = [f"{d['file']}: valid experiment {d['experiment']!r}",
             f"plant {p['name']}: {p['loops']} loop(s), x0 = {p['x0']}"
             + (f", outputs in {', '.join(p['units'])}" if p["units"] else "")]
    if d["sweep"]["cases"] > 1:
        # The loops, gains and run below are the first case's, not the file's own values.
        case = d["case"]
        values = ", ".join(f"{k} = {_number(v)}" for k, v in {**case["params"],
                                                               **case["drawn"]}.items())
        lines.insert(1, f"shown: the first of {d['sweep']['cases']} cases (case seed "
                        f"{case['seed']}{': ' + values if values else ''}), the run `fvsafc "
                        "simulate` makes; `fvsafc sweep` runs them all")
    if p["coefficients"]:
        lines.append("  coefficients: " + ", ".join(f"{k} = {v:g}"
                                                    for k, v in p["coefficients"].items()))
    for i, loop in enumerate(p["per_loop"], 1):
        lines += [f"  loop {i}: q{i}'' = f + g(x(t - tau)) + d + u",
                  f"    f   = {loop['f']}", f"    g   = {loop['g']}",
                  f"    tau = {loop['tau']}", f"    d   = {loop['d']}",
                  f"    xd  = {loop['reference']}",
                  "    gains: " + ", ".join(f"{k} = {v:g}" for k, v in loop["gains"].items()),
                  "    law: " + _law_line(loop["law"])]
    if p["variation"]:
        variation = CoefficientVariation(**p["variation"])
        lines.append(f"  coefficient variation: {variation.describe()}")
    if p["noise"]:
        lines.append(f"  disturbance noise: {DisturbanceNoise(**p['noise']).describe()}")
    lines.append(f"controller {c['kind']} (eps {c['eps_source']}): basis centres {c['centres']}, "
                 f"width {c['width']:g}")
    lines.append("  " + cost_line(c["rules"], seconds=False))
    lines.append(f"run: {s['t_final']:g} s at dt = {s['dt']:g} s ({r['control_periods']} control "
                 f"periods, {s['substeps']} RK4 step(s) each), band {band_text(s['band'])}, seed "
                 f"{s['seed']}, weights seed {s['weights_seed']}; expected "
                 f"~{r['expected_seconds']:.2g} s (at most ~{r['estimated_seconds']:.2g} s) and "
                 f"{r['estimated_memory_bytes'] / 1e6:.3g} MB per traced run"
                 + ("; the first run also compiles the closed loop (10-60 s, once for every "
                    "plant: then cached)" if r["compiles_loop"] else
                    "; the first run also compiles the plant's f and g (about a second, then "
                    "cached)" if r["compiles_plant"] else ""))
    lines.append(f"sweep: {w['cases']} case(s), seeds {w['seeds'][0]}..{w['seeds'][1] - 1}"
                 + (f", expected ~{duration(w['expected_seconds'])} in all on {w['threads']} "
                    "thread(s)" if w["cases"] > 1 else "")
                 + (f", grid {w['grid']}" if w["grid"] else "")
                 + (f", random {w['random']}" if w["random"] else "")
                 + (", reaching columns (one traced run per case)" if w["reaching_columns"]
                    else ""))
    if w["cases"] > 1:
        for case in w["first_cases"]:
            lines.append(f"  case seed {case['seed']}: {case['params'] or '(no grid)'}")
        if w["cases"] > len(w["first_cases"]):
            lines.append(f"  ... and {w['cases'] - len(w['first_cases'])} more")
    if d["falsify"]:
        f = d["falsify"]
        box = ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in f["bounds"].items())
        lines.append(f"falsify: objective {f['objective']}, box {box}")
    if d["tuning"] and d["tuning"]["weighting"] != "sum":
        why = (" (loops in different units: each scaled by FVSAFC's own RMS on the budget run)"
               if d["tuning"]["weighting"] == "fvsafc_rms" else "")
        lines.append(f"study objective: {d['tuning']['objective']}{why}")
    return "\n".join(lines)


def _number(v) -> str:
    """A grid value or a draw (a number, or the components of ``plant.x0``) in ``%g``."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_number(x) for x in v) + "]"
    return f"{v:g}"


def _law_line(v: dict) -> str:
    """One line of the law's verdicts (:func:`fvsafc.derive.verdicts.law_verdicts`)."""
    if not v["nonsingular"]:
        where = ", ".join(f"{x} = 0 (power {p:g})" for x, p in v["singular_at"].items())
        cont = f"SINGULAR: u is unbounded as {where}"
    elif not v["continuous"]:
        cont = f"non-singular, DISCONTINUOUS: u jumps at {', '.join(v['jumps_at'])} = 0"
    else:
        cont = f"non-singular and continuous (Hoelder r = {v['holder_exponent']:.4g})"
    return (f"surface {v['surface']}, reaching law {v['reaching']}: {cont}; Lemma 1: "
            f"{v['lemma1_reason']}")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc validate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 for a valid file, 1 for an invalid one (one line naming file, key and reason).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.common.jsonsafe import json_safe

    try:
        exp = _args.experiment_file("FILE", args.file)
        d = describe(exp)
    except _args.UsageError:
        raise
    except ParameterError as exc:
        line = _args.one_line(str(exc))
        if args.json:
            print(json.dumps({"file": args.file, "valid": False, "error": line}))
        print(f"fvsafc validate: {line}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(json_safe({"valid": True, **d})))
    else:
        print(render(d))
    return 0

"""``fvsafc bound``: analytic reaching-phase report for the two-power reaching law.

For ``s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2`` from s0, with V = s^2/2 and the gains of
(31): the exact reaching time, the paper's bound (20)/(32), the fixed-time bound, the crossover
V0* beyond which (20) is not an upper bound, and optionally a plot of all three against V0.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from decimal import Decimal

import numpy as np

from fvsafc.cli import _args
from fvsafc.common.errors import ParameterError
from fvsafc.common.files import save_figure_atomic
from fvsafc.common.formatting import loop_units, unit_of
from fvsafc.common.jsonsafe import json_safe
from fvsafc.theory import bounds

NAME = "bound"
HELP = ("reaching-time report for s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2: exact time, the "
        "paper's (20), fixed-time bound and crossover V0*")


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc bound``.

    Either a subject (every loop at its own gains and s(0)) or the five numbers of one
    reaching law.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("subject", metavar=_args.SUBJECT_METAVAR, nargs="?", default=None,
                   help=_args.subject_help() + "; every loop at its gains and s(0). Without "
                        "it, give --k1 --k2 --omega1 --omega2 --s0")
    p.add_argument("--k1", type=float, default=None, help="gain of sig(s)^omega1 (> 0)")
    p.add_argument("--k2", type=float, default=None, help="gain of sig(s)^omega2 (> 0)")
    p.add_argument("--omega1", type=float, default=None,
                   help="exponent omega1 > omega2 (> 1 for the paper's bound (20))")
    p.add_argument("--omega2", type=float, default=None,
                   help="exponent omega2 in (0, 1)")
    p.add_argument("--s0", type=float, default=None, help="initial sliding variable s(0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _args.add_plot(p, "the figure of T, P and T_inf against V0")


#: The numbers of one reaching law (the mode without a subject).
LAW_OPTIONS = ("k1", "k2", "omega1", "omega2", "s0")


def reaching_report(k1: float, k2: float, omega1: float, omega2: float, s0: float) -> dict:
    """All figures of the report; the Lemma 1 entries are None when omega1 <= 1.

    Raises
    ------
    ParameterError
        For gains or exponents outside the admissible set.
    """
    V0 = s0 * s0 / 2
    if math.isfinite(s0) and not math.isfinite(V0):
        # V0 = s0^2/2 overflows first: name the value the user gave.
        raise ParameterError(f"s0 must satisfy s0^2/2 < 1.8e308 (V0 finite), got {s0:g}")
    exact = bounds.reaching_time(s0, k1, k2, omega1, omega2)
    beta1, beta2, a, b = bounds.reaching_betas(k1, k2, omega1, omega2)
    out = {"k1": k1, "k2": k2, "omega1": omega1, "omega2": omega2, "s0": s0, "V0": V0,
           "beta1": beta1, "beta2": beta2, "a": a, "b": b,
           "q": (1 - b) / (a - b), "p": (a - 1) / (a - b) if a > 1 else None, "exact": exact,
           "paper": None, "fixed_time": None, "crossover_V0": None, "crossover_s0": None,
           "paper_valid": None, "paper_over_exact": None}
    if a > 1:
        paper = bounds.settling_time_paper(V0, beta1, beta2, a, b)
        Vs = bounds.crossover_V0(beta1, beta2, a, b)
        out.update(paper=paper, fixed_time=bounds.fixed_time_bound(beta1, beta2, a, b),
                   crossover_V0=Vs, crossover_s0=math.sqrt(2 * Vs),
                   paper_valid=bool(paper >= exact),
                   paper_over_exact=paper / exact if exact > 0 else None)
    return out


def _fmt(x) -> str:
    return "undefined (omega1 <= 1: a <= 1, the paper's (20) divides by a - 1)" if x is None \
        else f"{x:.10g}"


def _v0_text(s0: float, V0: float) -> str:
    """V0 as printed: s0^2/2 exactly when the float underflowed (subnormal or 0 for s0 != 0),
    since T is computed from s0 and stays exact there."""
    if s0 == 0 or abs(V0) >= sys.float_info.min:
        return f"{V0:.10g}"
    exact = Decimal(s0) * Decimal(s0) / 2
    return (f"{exact:.9e} (below float64's normal range, held as {V0:g}; "
            "T is computed from s0)")


def render(rep: dict, s_unit: str = "") -> str:
    # s in the unit of the loop's surface (2), the error's; V = s^2/2 in its square.
    su = f" {s_unit}" if s_unit else ""
    vu = f" {unit_of(s_unit, power=2)}" if s_unit else ""
    lines = [
        "Reaching phase  s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2  (Lemma 1 with (31)-(32))",
        f"  k1 = {rep['k1']:g}, k2 = {rep['k2']:g}, omega1 = {rep['omega1']:g}, "
        f"omega2 = {rep['omega2']:g}, s0 = {rep['s0']:g}{su}",
        f"  beta1 = 2^((1+omega1)/2) k1 = {rep['beta1']:.10g}    a = (1+omega1)/2 = {rep['a']:g}",
        f"  beta2 = 2^((1+omega2)/2) k2 = {rep['beta2']:.10g}    b = (1+omega2)/2 = {rep['b']:g}",
        f"  q = (1-b)/(a-b) = {rep['q']:.10g}    p = (a-1)/(a-b) = "
        + ("-" if rep["p"] is None else f"{rep['p']:.10g}"),
        f"  V0 = s0^2/2 = {_v0_text(rep['s0'], rep['V0'])}{vu}",
        "",
        f"  exact reaching time        T(V0)  = {rep['exact']:.10g} s",
        f"  paper's bound (20)/(32)    P(V0)  = {_fmt(rep['paper'])}" +
        (" s" if rep["paper"] is not None else ""),
        f"  fixed-time bound           T_inf  = {_fmt(rep['fixed_time'])}" +
        (" s" if rep["fixed_time"] is not None else ""),
    ]
    if rep["crossover_V0"] is not None:
        lines.append(f"  crossover (T = P = T_inf/2) V0*   = {rep['crossover_V0']:.10g}{vu}"
                     f"   (|s0*| = {rep['crossover_s0']:.6g}{su})")
        verdict = ("yes: P >= T (V0 <= V0*)" if rep["paper_valid"]
                   else "NO: P < T (V0 > V0*), the paper's bound is violated")
        lines.append(f"  paper's formula is an upper bound at this V0: {verdict}")
    return "\n".join(lines)


def write_plot(rep: dict, path: str) -> None:
    """PNG of T, P and T_inf against V0 (log axes), V0* marked; written atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    beta = (rep["beta1"], rep["beta2"], rep["a"], rep["b"])
    anchors = [v for v in (rep["V0"], rep["crossover_V0"]) if v and math.isfinite(v)] or [1.0]
    lo = max(min(anchors) * 1e-4, 1e-300)
    hi = min(max(anchors) * 1e4, 1e300)
    V = np.logspace(math.log10(lo), math.log10(hi), 400)
    s = np.sqrt(2 * V)
    fig = Figure(figsize=(7.0, 4.5), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.loglog(V, bounds.reaching_time(s, rep["k1"], rep["k2"], rep["omega1"], rep["omega2"]),
              label="exact T(V0) = int_0^V0 (corrected Lemma 1)")
    if rep["paper"] is not None:
        ax.loglog(V, bounds.settling_time_paper(V, *beta), "--",
                  label="paper's (20): P(V0) = int_V0^inf")
        ax.axhline(rep["fixed_time"], color="0.4", lw=1, label="fixed-time bound T_inf")
        Vs = rep["crossover_V0"]
        if Vs and lo <= Vs <= hi:
            ax.axvline(Vs, color="C3", lw=1, ls=":", label=f"crossover V0* = {Vs:.4g}")
    if rep["V0"] > 0:
        ax.plot([rep["V0"]], [rep["exact"]], "o", color="k", label=f"this s0 = {rep['s0']:g}")
    ax.set_xlabel("initial Lyapunov value V0 = s0^2/2")
    ax.set_ylabel("reaching time (s)")
    ax.set_title(f"k1 = {rep['k1']:g}, k2 = {rep['k2']:g}, omega1 = {rep['omega1']:g}, "
                 f"omega2 = {rep['omega2']:g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    save_figure_atomic(fig, path)


def _check(args: argparse.Namespace) -> None:
    given = [k for k in LAW_OPTIONS if getattr(args, k) is not None]
    if args.subject is not None and given:
        raise _args.UsageError(f"--{given[0].replace('_', '-')}: cannot be combined with "
                               f"{_args.SUBJECT_METAVAR} {args.subject!r} (its loops give "
                               f"their own gains and s(0))")
    if args.subject is None:
        missing = [f"--{k}" for k in LAW_OPTIONS if getattr(args, k) is None]
        if missing:
            raise _args.UsageError(f"give {_args.SUBJECT_METAVAR} or all of --k1 --k2 --omega1 "
                                   f"--omega2 --s0 (missing: {' '.join(missing)})")
    if args.plot:
        _args.output_dir("--plot", args.plot)


def _run_subject(args: argparse.Namespace) -> int:
    from fvsafc.studies.loop_bounds import loop_bounds, plot_loop_bounds

    subject = _args.study_subject(args.subject)
    rows = []
    for r in loop_bounds(subject):
        rep = reaching_report(r["k1"], r["k2"], r["omega1"], r["omega2"], r["s0"])
        rows.append({"loop": r["loop"], "e0": r["e0"], "edot0": r["edot0"], **rep})
    # e(0) in the unit of the loop's output, e'(0) in it per second (plant.units).
    units = loop_units(subject.plant().units, len(rows))
    out = {"subject": subject.name, "file": subject.source or None, "units": units,
           "loops": rows}
    if args.plot:
        from pathlib import Path

        Path(args.plot).mkdir(parents=True, exist_ok=True)
        path = plot_loop_bounds(loop_bounds(subject),
                                Path(args.plot) / f"lemma1_{subject.name}.{args.fig_format}",
                                title=f"{subject.name}: Lemma 1 per loop at s(0)", units=units)
        out["plot"] = os.path.abspath(path)
    if args.json:
        print(json.dumps(json_safe(out)))
        return 0
    print(f"{subject.name}: {subject.description}")
    for r, unit in zip(rows, units):
        e, edot = (f" {unit_of(unit, k)}" if unit else "" for k in (0, 1))
        print(f"\nloop {r['loop']}: e(0) = {r['e0']:.6g}{e}, e'(0) = {r['edot0']:.6g}{edot}")
        print(render(r, unit))
    if args.plot:
        print(f"\nwrote {out['plot']}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc bound``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0, or 2 for gains outside the admissible set (one line).
    """
    _check(args)
    if args.subject is not None:
        return _run_subject(args)
    try:
        rep = reaching_report(args.k1, args.k2, args.omega1, args.omega2, args.s0)
    except (ParameterError, OverflowError) as exc:
        print(f"fvsafc {NAME}: error: {exc}", file=sys.stderr)
        return 2
    if args.plot:
        from pathlib import Path

        Path(args.plot).mkdir(parents=True, exist_ok=True)
        path = Path(args.plot) / f"reaching_bound.{args.fig_format}"
        try:
            write_plot(rep, str(path))
        except OSError as exc:
            print(f"fvsafc {NAME}: error: cannot write plot {str(path)!r}: {exc}",
                  file=sys.stderr)
            return 2
        rep["plot"] = os.path.abspath(path)
    if args.json:
        print(json.dumps(json_safe(rep)))
    else:
        print(render(rep))
        if args.plot:
            print(f"wrote {rep['plot']}")
    return 0

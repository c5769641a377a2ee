"""The whole study for one plant of one's own: ``fvsafc report FILE.toml --out DIR``.

:func:`build_plant_report` writes, for the subject of an experiment file (or a built-in
example taken as a subject), ``index.md``, ``data.json``, ``ledger.json`` / ``ledger.md`` and
``figures/`` into one folder. Stages, in order (the summary and the bottom line come first in
the page):

1. derivation -- the surface and control law derived by the symbolic core for the subject's
   surface and reaching law, and the non-singularity verdict (Remark 2) for its gains;
2. bounds -- Lemma 1 per loop at its s(0): exact T, the paper's (20), T_inf and V0*, with a
   figure;
3. simulation -- the subject's run over the seeds (mean and range of the metrics), the
   boundary layers (33)-(37) with D = sup |Delta| over the second half of the run and their
   invariance after reaching, and the run's figures;
4. ledger -- the claims ledger evaluated on the plant (:mod:`fvsafc.audit.plant_claims`);
5. baselines -- every controller of the registry tuned on the plant under FVSAFC's max |u|
   budget (:mod:`fvsafc.studies.tuning`) and compared over the seeds;
6. reproducibility -- the file's digest, the commands, versions and seeds.

``quick`` (CI, a first look) uses 2 seeds, the ``ci`` ledger profile, tuning runs of at
most 2 s and one comparison figure per variant (the whole run, symmetric-log axes).
"""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import json
import os
import platform
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvsafc.common.files import write_text_atomic
from fvsafc.common.formatting import fmt, in_unit, loop_units, shared_unit, unit_of
from fvsafc.common.jsonsafe import json_safe, without_keys
from fvsafc.report.html import table_cell
from fvsafc.studies.objective import weighted_objective

__all__ = ["PlantReportConfig", "build_plant_report", "QUICK_TUNING_T_FINAL"]

#: Horizon (s) of the tuning runs of a quick report (the comparison keeps the file's horizon).
QUICK_TUNING_T_FINAL = 2.0
#: Packages whose versions the reproducibility section lists.
_PACKAGES = ("fvsafc", "numpy", "scipy", "sympy", "mpmath", "numba", "casadi", "control",
             "matplotlib", "hypothesis")


@dataclass
class PlantReportConfig:
    """What the report of one subject runs.

    Attributes
    ----------
    subject : Example
        From :func:`fvsafc.experiments.subject.study_subject`.
    out : Path
        Folder of ``index.md``, ``data.json``, the ledger and ``figures/``.
    quick : bool
        2 seeds at most, the ``ci`` ledger profile and short tuning runs.
    seeds : int
        Number of runs of the subject and the comparison: the file's seed and weights seed
        plus 0 .. seeds-1 (:meth:`fvsafc.examples.registry.Example.study_seeds`).
    command : str
        The command line that regenerates the report (quoted in captions).
    progress : callable
        Receives one line per stage.
    """

    subject: object
    out: Path
    quick: bool = False
    seeds: int = 5
    command: str = ""
    progress: Callable[[str], None] = field(default=lambda msg: print(msg, file=sys.stderr))

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        if self.quick:
            self.seeds = min(self.seeds, 2)


@dataclass
class _Ctx:
    config: PlantReportConfig
    data: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    @property
    def subject(self):
        return self.config.subject

    @property
    def fig_dir(self) -> Path:
        return self.config.out / "figures"

    def rel(self, path) -> str:
        return os.path.relpath(path, self.config.out)

    def caption(self, what: str) -> str:
        return f"*{what}. Regenerate: `{self.config.command}`.*"


def _yes(flag) -> str:
    return "-" if flag is None else ("yes" if flag else "**no**")


def _range(values) -> str:
    a = np.asarray(values, float)
    if a.size == 0:
        return "n/a"
    fin = a[np.isfinite(a)]
    if fin.size == 0:
        return "never"
    text = f"{fmt(fin.mean())} [{fmt(fin.min())}, {fmt(fin.max())}]"
    return text if fin.size == a.size else f"{text} ({a.size - fin.size}/{a.size} never)"


def theta_row(r: dict, unit: str = "") -> str:
    """One loop's row of the plant report's table of reaching in N-time and the layers.

    Parameters
    ----------
    r : dict
        The loop's record of :meth:`SimResult.reaching` (``applicable``, ``t_r``, ``layer``...).
    unit : str, optional
        The unit of the loop's surface s, written after its two layers delta (loops may
        differ in unit, so the header cannot carry it); empty: none.

    Returns
    -------
    str
        A Markdown table row of 12 cells. The texts (a reason, why there is no bound) are
        written with :func:`~fvsafc.report.html.table_cell`, so a ``|s(0)|`` in them stays in
        its cell instead of splitting the row.
    """
    if not r["applicable"]:
        return f"| {r['loop']} | {table_cell(r['reason'])} |" + " |" * 10
    lay, tl = r["layer"], r["tail_layer"]
    bound = (fmt(r["t_bound"]) if r.get("t_bound") is not None
             else table_cell(r.get("no_bound") or "-"))
    # s(0) inside its layer: no reaching phase, no ratio (0/0).
    ratio = "-" if r.get("inside_at_start") else fmt(r["ratio"])
    u = f" {table_cell(unit)}" if unit else ""
    return (f"| {r['loop']} | {fmt(r['t_r'])} | {fmt(r['theta_r'])} | "
            f"{fmt(r['T_to_delta'])} | {ratio} | {fmt(r['N_min'])} | {bound} | "
            f"{fmt(lay['delta'])}{u} | {_yes(lay.get('invariant'))} | "
            f"{_yes(lay.get('e36_holds'))} / {_yes(lay.get('e37_holds'))} | "
            f"{fmt(tl['delta'])}{u} | {_yes(tl.get('invariant'))} |")


# ----------------------------------------------------------------------------- stages
def _studied(subject, ctrls) -> tuple[list[str], dict]:
    """The plant (1) and the controllers as the study runs them: every expression after
    substitution, x0, the coefficients, and each loop's reference, gains and basis."""
    from fvsafc.control.controller import gain_names
    from fvsafc.experiments.subject import expression_text as text

    plant = subject.plant()
    loops = []
    lines = ["## Plant and controller studied", "",
             f"Plant (1), {plant.n_loops} loop(s): q_i'' = f_i(x, t) + g_i(x(t - tau_i(t)), t) "
             f"+ d_i(t) + u_i, x0 = {list(plant.x0)}"
             + (", coefficients " + ", ".join(f"{k} = {fmt(v, 6)}" for k, v in
                                             plant.coefficients.items())
                if plant.coefficients else "")
             + (", outputs q_i in " + ", ".join(plant.units) if plant.units
                else ", no units stated (plant.units)") + ".", "",
             "| loop | f | g | tau | d | reference xd | gains | fuzzy basis |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for i, c in enumerate(ctrls):
        f, g, d = plant.lumped(i)
        gains = {name: value for part, names in gain_names(c).items()
                 for name, value in zip(names, getattr(c, part))}
        basis = "none"
        if c.uses_fuzzy:
            b = c.basis_f
            sets = ("centres " + ", ".join(fmt(v, 4) for v in b.centres[0]) + "; width "
                    + ", ".join(fmt(v, 4) for v in np.unique(b.widths))
                    if np.all(b.centres == b.centres[0]) else "per-input sets")
            basis = (f"{b.n_rules} rules per estimator ({sets}); f_hat reads x["
                     f"{', '.join(map(str, c.f_inputs))}], g_hat x_tau["
                     f"{', '.join(map(str, c.g_inputs))}]")
        row = {"loop": i + 1, "f": text(f), "g": text(g), "tau": text(plant.delay(i)),
               "d": text(d), "reference": text(c.reference), "gains": gains,
               "eps_source": c.eps_source, "basis": basis}
        loops.append(row)
        lines.append(f"| {i + 1} | `{row['f']}` | `{row['g']}` | `{row['tau']}` | `{row['d']}` "
                     f"| `{row['reference']}` | "
                     + ", ".join(f"{k} = {fmt(v, 6)}" for k, v in gains.items())
                     + f" | {basis} |")
    lines.append("")
    v, nz = plant.variation, plant.noise
    variation = None if v is None else {"amplitude": v.amplitude, "cutoff_hz": v.cutoff_hz,
                                        "order": v.order}
    noise = None if nz is None else {"low": nz.low, "high": nz.high, "start": nz.start}
    if v is not None:
        lines += [f"Coefficient variation (plant.variation): {v.describe()}"
                  + ("" if plant.coefficients else " (the plant has no coefficients: "
                     "nothing varies)") + ".", ""]
    if nz is not None:
        lines += [f"Disturbance noise (plant.noise): {nz.describe()}.", ""]
    lines += [f"eps source of (14): {ctrls[0].eps_source}; every number above is the one "
              "the runs below use (defaults of the file's schema included).", ""]
    return lines, {"loops": loops, "x0": list(plant.x0),
                   "coefficients": dict(plant.coefficients), "units": list(plant.units),
                   "variation": variation, "noise": noise}


def _derivation(ctx: _Ctx) -> str:
    from fvsafc.derive.symbolic import derive_control_law

    subject = ctx.subject
    ctrls = subject.controllers(subject.eps_source)
    pairs = sorted({(c.surface, c.reaching) for c in ctrls})
    lines, ctx.data["studied"] = _studied(subject, ctrls)
    lines += ["## Derivation and non-singularity", ""]
    for surface, reaching in pairs:
        d = derive_control_law(surface, reaching)
        lines += [f"Surface `{surface}`, reaching law `{reaching}` (the paper's pair: (2), (15)); "
                  "the symbolic core derives:", "", "```", *d.steps, "```", ""]
    from fvsafc.derive.verdicts import law_verdicts

    rows = []
    for i, c in enumerate(ctrls):
        v = law_verdicts(c.surface, c.reaching, c.surface_params, c.reaching_params)
        w = c.reaching_params
        rows.append({"loop": i + 1, "surface": c.surface, "reaching": c.reaching,
                     "mu1": c.surface_params[2], "mu2": c.surface_params[3],
                     "omega1": w[2] if len(w) == 4 else None,
                     "omega2": w[3] if len(w) == 4 else None,
                     "holder_exponent": v["holder_exponent"],
                     "nonsingular": v["nonsingular"] and v["continuous"],
                     "lemma1_defined": v["lemma1_applicable"], "verdicts": v})
    ctx.data["derivation"] = {"pairs": [list(p) for p in pairs], "loops": rows}
    lines += ["| loop | mu1, mu2 | omega1, omega2 | Hoelder exponent r of (15) | non-singular "
              "and continuous (Remark 2) | (20) defined (omega1 > 1) |",
              "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['loop']} | {fmt(r['mu1'], 6)}, {fmt(r['mu2'], 6)} | "
                     f"{fmt(r['omega1'], 6)}, {fmt(r['omega2'], 6)} | "
                     f"{fmt(r['holder_exponent'], 4)} | {'yes' if r['nonsingular'] else '**no**'}"
                     f" | {'yes' if r['lemma1_defined'] else 'no'} |")
    lines += ["", "Read from the derived law at these gains (fvsafc.derive.verdicts): no negative "
              "power of abs(e), abs(e') or abs(s) (non-singular), no sign without a vanishing "
              "factor (continuous); r is the smallest power, for (15) Remark 2's "
              "min(1, mu1 - 1, 2 - mu2, omega2) (claim remark2 of the ledger below tests the "
              "bound at these gains)."]
    return "\n".join(lines)


def _bounds(ctx: _Ctx) -> str:
    from fvsafc.studies.loop_bounds import loop_bounds, plot_loop_bounds

    rows = loop_bounds(ctx.subject)
    ctx.data["bounds"] = rows
    units = loop_units(ctx.subject.plant().units, len(rows))
    path = plot_loop_bounds(rows, ctx.fig_dir / "lemma1_bounds.png",
                            title=f"{ctx.subject.name}: Lemma 1 per loop at s(0)", units=units)
    lines = ["## Analytic settling-time analysis (Lemma 1, (31)-(32))", "",
             "For the pure reaching law s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2 from the loop's "
             "s(0): the exact reaching time T(V0) (corrected Lemma 1), the paper's (20) P(V0), the "
             "fixed-time bound T_inf and the crossover V0* above which (20) is no upper bound.", "",
             "| loop | k1, k2, omega1, omega2 | s(0) | exact T [s] | paper's (20) [s] | T_inf [s] "
             "| V0* | (20) >= T? |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r, unit in zip(rows, units):
        ok = r["paper_is_bound"]
        # s of (2) in the loop's unit, V0* = s0*^2/2 in its square (loops may differ).
        su = f" {table_cell(unit)}" if unit else ""
        vu = f" {table_cell(unit_of(unit, power=2))}" if unit else ""
        v0 = fmt(r["crossover_V0"], none="-")
        lines.append(f"| {r['loop']} | {fmt(r['k1'], 6)}, {fmt(r['k2'], 6)}, "
                     f"{fmt(r['omega1'], 6)}, {fmt(r['omega2'], 6)} | {fmt(r['s0'])}{su} | "
                     f"{fmt(r['exact'])} | {fmt(r['paper'], none='undefined')} | "
                     f"{fmt(r['fixed_time'], none='-')} | {v0}{vu if v0 != '-' else ''} | "
                     f"{'-' if ok is None else ('yes' if ok else '**no**')} |")
    lines += ["", f"![Lemma 1 per loop]({ctx.rel(path)})", "",
              ctx.caption("Lemma 1 per loop: exact T, the paper's (20) and T_inf against V0")]
    return "\n".join(lines)


def _simulation(ctx: _Ctx) -> str:
    from fvsafc.audit import traces
    from fvsafc.report.reaching_section import theta_figure as _figure
    from fvsafc.simulation.plots import plot_run
    from fvsafc.simulation.reaching import surface_per_s
    from fvsafc.studies.compare_tables import seeds_text

    subject = ctx.subject
    seeds = subject.study_seeds(ctx.config.seeds)
    runs = [traces.subject_run(subject, k) for k in range(ctx.config.seeds)]
    res, ctrls = runs[0]
    n = len(ctrls)
    metrics = {name: [[getattr(r.metrics, name)[i] for r, _ in runs] for i in range(n)]
               for name in ("rms", "max_abs_u", "chattering", "energy", "reach_time")}
    settle = {k: [[r.metrics.settle_time[k][i] for r, _ in runs] for i in range(n)]
              for k in ("e", "edot", "s")}
    theta = res.reaching(floor=res.metrics.band, curve=True)
    paths = plot_run(res, ctx.fig_dir, prefix="run_")
    ctx.data["simulation"] = {"seeds": ctx.config.seeds, "run_seeds": [list(p) for p in seeds],
                              "units": list(res.units),
                              "metrics": metrics, "settle": settle,
                              "reaching": [{k: v for k, v in r.items() if k != "curve"}
                                           for r in theta]}
    t_final = subject.run.get("t_final", 10.0)
    note = subject.subject_note
    lines = ["## Closed-loop runs", "",
             *([f"Note: {note}.", ""] if note else []),
             f"FVSAFC with the file's gains, {fmt(t_final)} s at dt = "
             f"{fmt(subject.run.get('dt', 1e-3))} s, eps {subject.eps_source}, "
             f"{seeds_text(seeds)}: mean [min, max] over the seeds.", "",
             "| metric | " + " | ".join(f"loop {i + 1}" for i in range(n)) + " |",
             "| --- | " + " | ".join("---" for _ in range(n)) + " |"]
    # RMS e in the outputs' unit: in the row's name when the loops share it, else per cell.
    units = loop_units(res.units, n)
    same = shared_unit(units)
    # The powers (per_s, power) of unit_of for each metric's unit; reach times are in s.
    powers = {"rms": (0, 1), "max_abs_u": (2, 1), "chattering": (3, 1), "energy": (3, 2)}
    labels = {"rms": "RMS e (38)", "max_abs_u": "max abs(u)", "chattering": "TV(u)/s",
              "energy": "int u^2 dt",
              "reach_time": "reach abs(s) <= delta (tail D, >= band) [s]"}
    for key, label in labels.items():
        p = powers.get(key)
        if p:
            label = in_unit(label, same, p[0], power=p[1])
        cells = [_range(v) + (f" {unit_of(u, *p)}" if p and u and not same else "")
                 for v, u in zip(metrics[key], units)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for key, label in (("e", "settle abs(e) <= band [s]"), ("edot", "settle abs(e') <= band [s]"),
                       ("s", "settle abs(s) <= band [s]")):
        lines.append(f"| {label} | " + " | ".join(_range(v) for v in settle[key]) + " |")
    lines += ["", "### Reaching in N-time and the boundary layers (33)-(37)", "",
              "Closed loop (22) is ds/dtheta = -R(s) + Delta in the N-time theta = int N dt, "
              "N = mu2 sigma2 abs(e')^(mu2-1): theta(t_r) is held against the corrected Lemma 1 "
              "time T of the pure law from abs(s0) to the layer (ratio <= 1 expected), and "
              "t_r <= T / N_min where N_min > 0. The layer delta of (33)-(34) takes "
              "D = sup abs(Delta) over [t_r, T] (a fixed point in t_r, never below the settle "
              "band); invariance and (36)-(37) are checked after t_r. The tail-based layer "
              "(D from the second half, applied from t = 0) is the paper's reading.", "",
              "| loop | t_r [s] | theta(t_r) | T to delta | ratio | N_min | T / N_min [s] | "
              "delta (self-consistent) | invariant after t_r | (36) / (37) hold | tail delta | "
              "tail invariant |", "|" + " --- |" * 12]
    def s_unit(r) -> str:
        i = r["loop"] - 1
        return unit_of(units[i], surface_per_s(res.laws[i] if res.laws else None))

    lines += [theta_row(r, s_unit(r)) for r in theta]
    for r in theta:
        if r["applicable"] and r["reached"]:
            fig = _figure(ctx, subject.name, r, s_unit(r))
            lines += ["", f"![reaching in N-time, loop {r['loop']}]({ctx.rel(fig)})", "",
                      ctx.caption(f"Loop {r['loop']}: abs(s) against theta beside the pure "
                                  "law from the same abs(s0)")]
    lines += [""]
    for p in paths:
        lines += [f"![{p.stem}]({ctx.rel(p)})", ""]
    first, w_first = seeds[0]
    weights = f", weights seed {w_first}" if w_first != first else ""
    lines.append(ctx.caption(f"Seed {first}{weights}: tracking, error, surface and control"))
    return "\n".join(lines)


def _ledger(ctx: _Ctx) -> str:
    from fvsafc.audit.ledger import build_ledger, ledger_markdown_section, write_ledger

    profile = "ci" if ctx.config.quick else "thorough"
    ledger = build_ledger(profile, subject=ctx.subject,
                          progress=lambda m: ctx.config.progress(f"  {m}"))
    write_ledger(ledger, ctx.config.out)
    ctx.data["ledger"] = {c.id: {"verdict": c.verdict, "evidence": c.evidence}
                          for c in ledger.claims}
    return "\n".join([ledger_markdown_section(ledger), "",
                      "The claims that concern a plant are judged on this plant's gains and "
                      "runs; the plant-independent ones keep their proofs. Full records: "
                      "[ledger.md](ledger.md), [ledger.json](ledger.json)."])


def _baselines(ctx: _Ctx) -> str:
    from fvsafc.studies.compare import (
        QUICK_FIGURES,
        compare,
        format_table,
        format_tuning_table,
        plot_comparison,
    )

    subject = ctx.subject
    t_final = float(subject.run.get("t_final", 10.0))
    tuning_t = min(t_final, QUICK_TUNING_T_FINAL) if ctx.config.quick else t_final
    from fvsafc.studies.tuning import QUICK_SEARCH_SETTINGS, SEARCH_SETTINGS

    result = compare(subject, seeds=ctx.config.seeds, t_final=t_final,
                     eps_source=subject.eps_source, tuning_t_final=tuning_t,
                     tuning_settings=QUICK_SEARCH_SETTINGS if ctx.config.quick
                     else SEARCH_SETTINGS)
    paths = plot_comparison(result, ctx.fig_dir, **QUICK_FIGURES if ctx.config.quick else {})
    data = result.as_dict()
    ctx.data["comparison"] = data
    rank = rms_rank(data)
    ctx.data["rank"] = rank
    lines = ["## Tuned baselines and ablations", "",
             f"Every controller of the registry, its gains found by the tuning procedure on this "
             f"plant (tuning runs of {fmt(tuning_t)} s) under FVSAFC's max abs(u) budget "
             "(docs/tuning.md), then run over the seeds.", "",
             format_table(result, subject.variants[0]), "", "**Gains**", "",
             format_tuning_table(result), ""]
    for p in paths:
        lines += [f"![{Path(p).stem}]({ctx.rel(p)})", ""]
    lines.append(ctx.caption("Every controller on the same run"))
    return "\n".join(lines)


def rms_rank(data: dict) -> dict:
    """FVSAFC's rank by ``J = sum_i w_i RMS_i`` of the mean RMS (38) per loop, among the
    controllers that finished and kept the max abs(u) budget on their tuning runs.

    The weights are the comparison's (``data["objective"]``, those that tuned the gains): 1
    on loops of one unit, so the plain sum; on loops of different units see
    :mod:`fvsafc.studies.objective`.

    A baseline over the budget bought its precision with more control than FVSAFC's: it is
    listed under ``over_budget``, not ranked.

    Parameters
    ----------
    data : dict
        :meth:`fvsafc.studies.compare.ComparisonResult.as_dict`.

    Returns
    -------
    dict
        ``order`` (best first), ``scores`` (J), ``fvsafc`` (its rank from 1, or None), ``of``
        (controllers ranked), ``over_budget`` (names) and ``objective`` (J as a formula).
    """
    over = sorted(name for name, tuned in data.get("tuning", {}).items()
                  if not all(tuned["feasible"]))
    scores = {}
    weights = data.get("objective", {}).get("weights") or None
    for s in data["results"]:
        rms = s.get("rms")
        if (s["controller"] not in over and rms is not None
                and all(v is not None and np.isfinite(v) for v in rms)):
            scores[s["controller"]] = weighted_objective(rms, weights or [1.0] * len(rms))
    order = sorted(scores, key=scores.get)
    return {"order": order, "scores": scores,
            "fvsafc": order.index("fvsafc") + 1 if "fvsafc" in order else None,
            "of": len(order), "over_budget": over,
            "objective": data.get("objective", {}).get("text", "J = sum RMS")}


def _reproducibility(ctx: _Ctx) -> str:
    subject = ctx.subject
    versions = {}
    for p in _PACKAGES:
        try:
            versions[p] = md.version(p)
        except md.PackageNotFoundError:
            versions[p] = "not installed"
    digest = None
    if subject.source and os.path.exists(subject.source):
        digest = hashlib.sha256(Path(subject.source).read_bytes()).hexdigest()
    ctx.data["reproducibility"] = {"file": subject.source, "sha256": digest,
                                   "versions": {"python": platform.python_version(), **versions},
                                   "seeds": ctx.config.seeds, "quick": ctx.config.quick,
                                   "gains": [g.as_dict() for g in subject.paper_gains],
                                   "run": dict(subject.run)}
    lines = ["## Reproducibility", "", f"Regenerate: `{ctx.config.command}`.", ""]
    if subject.source:
        lines += [f"Experiment file `{subject.source}`, sha256 `{digest}`.", ""]
    lines += ["| package | version |", "| --- | --- |",
              f"| python | {platform.python_version()} |",
              *[f"| {k} | {v} |" for k, v in versions.items()], "",
              "Wall times per stage are in `timings.json` (they differ between runs; the "
              "numbers above do not)."]
    return "\n".join(lines)


_STAGES = [("derivation", _derivation), ("bounds", _bounds), ("simulation", _simulation),
           ("ledger", _ledger), ("baselines", _baselines)]


def _summary(ctx: _Ctx) -> str:
    subject, d = ctx.subject, ctx.data
    lines = [f"# fvsafc study: {subject.name}", "", subject.description, "", "## Summary", ""]
    if subject.subject_note:
        lines += [f"**Studied:** {subject.subject_note}.", ""]
    rank = d.get("rank", {})
    if rank.get("fvsafc"):
        over = rank.get("over_budget", [])
        # Loops in different units are not summed raw (fvsafc.studies.objective).
        by = ("RMS tracking error (38)" if rank.get("objective", "J = sum RMS") == "J = sum RMS"
              else f"{rank['objective']}, RMS tracking errors (38) weighted per loop,")
        lines.append(f"**Bottom line:** FVSAFC ranks {rank['fvsafc']} of {rank['of']} "
                     f"controllers by {by} on this plant (best: "
                     f"{rank['order'][0]}), all within the same max abs(u) budget"
                     + (f"; not ranked, over that budget on their tuning runs: "
                        f"{', '.join(over)}." if over else "."))
        lines.append("")
    if "ledger" in d:
        counts: dict[str, int] = {}
        for entry in d["ledger"].values():
            counts[entry["verdict"]] = counts.get(entry["verdict"], 0) + 1
        lines.append(f"- Claims ledger on this plant: {len(d['ledger'])} claims, "
                     + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) + ".")
    if "derivation" in d:
        bad = [r["loop"] for r in d["derivation"]["loops"] if not r["nonsingular"]]
        lines.append("- Remark 2 (non-singular, continuous u): "
                     + ("holds for every loop's gains." if not bad
                        else f"fails on loop(s) {bad}."))
    if "bounds" in d:
        lines.append("- Lemma 1 at s(0): " + "; ".join(
            f"loop {r['loop']} exact T = {fmt(r['exact'])} s, (20) = "
            f"{fmt(r['paper'], none='undefined')} s" for r in d["bounds"]) + ".")
    if "simulation" in d:
        rms = d["simulation"]["metrics"]["rms"]
        units = loop_units(d.get("studied", {}).get("units"), len(rms))
        lines.append("- RMS e (38) over the seeds: " + "; ".join(
            f"loop {i + 1} {_range(v)}" + (f" {u}" if u else "")
            for i, (v, u) in enumerate(zip(rms, units))) + ".")
    return "\n".join(lines)


def build_plant_report(config: PlantReportConfig) -> Path:
    """Run every stage for the subject and write its report into ``config.out``.

    Parameters
    ----------
    config : PlantReportConfig
        The subject, the folder and the amount of evidence.

    Returns
    -------
    Path
        The path of ``index.md``.
    """
    _check_time(config)
    ctx = _Ctx(config)
    ctx.fig_dir.mkdir(parents=True, exist_ok=True)
    bodies = []
    total = len(_STAGES)
    for n, (name, fn) in enumerate(_STAGES, 1):
        config.progress(f"[{n}/{total}] {name} ...")
        start = time.perf_counter()
        bodies.append(fn(ctx))
        ctx.timings[name] = time.perf_counter() - start
        config.progress(f"[{n}/{total}] {name} done in {ctx.timings[name]:.1f} s")
    bodies.append(_reproducibility(ctx))
    text = "\n\n".join([_summary(ctx), *bodies]) + "\n"
    write_text_atomic(config.out / "data.json",
                      json.dumps(json_safe(without_keys(ctx.data)), indent=1, sort_keys=True))
    index = config.out / "index.md"
    write_text_atomic(index, text)
    write_text_atomic(config.out / "timings.json", json.dumps(ctx.timings, indent=1))
    _html_page(ctx, text)
    return index


def _check_time(config: PlantReportConfig) -> None:
    """The comparison's runs, the bulk of the study, held against the run ceiling before any
    stage: a report is not resumed, so one that could never finish is refused at once."""
    from fvsafc.control.registry import CONTROLLER_NAMES
    from fvsafc.studies.study_budget import check_compare_time

    subject = config.subject
    subject.study_seeds(config.seeds)   # the runs' seeds within [0, 2^63), before any stage
    check_compare_time(subject, config.seeds, subject.variants, CONTROLLER_NAMES,
                       float(subject.run.get("t_final", 10.0)), what="report")


def _html_page(ctx: _Ctx, text: str) -> Path:
    """``index.html`` beside ``index.md``: the same page, the summary and bottom line first."""
    from fvsafc.report.html import write_html_report

    # The Markdown captions a group of figures once, under its last: the others of the group
    # are captioned on the page by the report's command too, not by their file names alone.
    captions = {src: ctx.config.command
                for src in re.findall(r"^!\[[^\]]*\]\(([^)\s]+)\)$", text, flags=re.M)}
    return write_html_report(text, ctx.config.out / "index.html", captions=captions,
                             title=f"fvsafc study: {ctx.subject.name}")

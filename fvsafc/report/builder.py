"""The main job: one reproducible report of the whole study, written into ``reports/``.

:func:`build_report` runs the stages in order, shows progress, and writes ``index.md`` (with
PNG figures beside it), the same as one page ``index.html`` (:mod:`fvsafc.report.html`), the
proofs' certificates (``certificates/``), the stages' wall times (``timings.json``, untracked)
plus ``data.json``, which holds every number printed in the tables so
tests and users can check them against the library. Every file is written atomically, so an
interrupted run leaves the previous files intact, and a rerun regenerates everything.
Results are seeded, so two runs give identical numbers.

Stages (each a function returning Markdown and adding to ``data``):

1. summary -- verdicts of the proofs and the headline numbers;
2. bounds -- analytic reaching-phase bounds, Lemma 1 erratum, T/P/T_inf plots;
3. example1 -- Figs. 2-4 and the RMS table beside the paper's;
4. example2 -- Fig. 5 panels, Table 1 beside the paper's, sensitivity to the spring constant;
   sensitivity -- the paper's open choices against its RMS and Table 1;
5. baselines -- the fair comparison harness and what it says of the comparative claims;
6. verification -- the claims ledger (property tests, interval certificates);
7. sections registered in :data:`EXTRA_SECTIONS`;
8. reproducibility -- versions, seeds, parameters, commands.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvsafc.common.files import save_figure_atomic, write_json_atomic, write_text_atomic
from fvsafc.common.formatting import fmt as _fmt
from fvsafc.common.jsonsafe import json_safe, without_keys
from fvsafc.common.progress import activity
from fvsafc.report.html import report_page, table_cell
from fvsafc.report.plant_report import rms_rank
from fvsafc.studies.loop_bounds import initial_surface

__all__ = ["ReportConfig", "build_report", "EXTRA_SECTIONS"]



@dataclass
class ReportConfig:
    """What the report runs.

    Attributes
    ----------
    out : Path
        Folder of ``index.md``, ``data.json``, the ledger and ``figures/``.
    quick : bool
        Fewer seeds (at most 2), a shorter spring-constant study, the ``ci`` ledger profile and
        one comparison figure per variant (:data:`fvsafc.studies.compare.QUICK_FIGURES`), for
        CI; otherwise the ``thorough`` profile.
    seeds : int
        Seeds 0 .. seeds-1 of the Example 1 and 2 runs and the comparison.
    spring_k : tuple of float
        Spring constants of Example 2's sensitivity study ((43)-(44) give no k), N/m.
    progress : callable
        Receives one line per stage.
    """

    out: Path = Path("reports")
    quick: bool = False
    seeds: int = 10
    spring_k: tuple[float, ...] = (0.0, 0.1, 1.0, 10.0, 100.0)
    progress: Callable[[str], None] = field(default=lambda msg: print(msg, file=sys.stderr))

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        if self.quick:
            self.seeds = min(self.seeds, 2)
            self.spring_k = (0.0, 1.0, 10.0)


@dataclass
class _Context:
    config: ReportConfig
    data: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    certificates: dict = field(default_factory=dict)

    @property
    def fig_dir(self) -> Path:
        return self.config.out / "figures"

    def rel(self, path: Path) -> str:
        return os.path.relpath(path, self.config.out)


def _mean_std(values) -> str:
    """Mean ± std [min, max] over seeds: the spread, not one seed's value."""
    arr = np.asarray(values, float)
    if not np.all(np.isfinite(arr)):
        finite = arr[np.isfinite(arr)]
        tail = f" ({arr.size - finite.size}/{arr.size} never)"
        return (f"{_fmt(finite.mean())} ± {_fmt(finite.std(), 2)} [{_fmt(finite.min())}, "
                f"{_fmt(finite.max())}]" if finite.size else "never") + tail
    return f"{_fmt(arr.mean())} ± {_fmt(arr.std(), 2)} [{_fmt(arr.min())}, {_fmt(arr.max())}]"


# ----------------------------------------------------------------------------- stages
def _section_proofs(ctx: _Context) -> str:
    from fvsafc.audit.proof_runner import run_proofs

    results = run_proofs()
    ctx.certificates = dict(results)
    ctx.data["proofs"] = {name: cert.as_dict() for name, cert in results}
    # One file per certificate, so that every claim of the summary links to its proof.
    for name, cert in results:
        write_text_atomic(ctx.config.out / "certificates" / f"{name}.txt", cert.render() + "\n",
                          parents=True)
    lines = ["## Proofs of the paper's analytic claims", "",
             "Each row is a script in `proofs/` (run `fvsafc prove -v` for the certificates).", "",
             "| claim | where | verdict | finding | steps |", "| --- | --- | --- | --- | --- |"]
    for _, cert in results:
        status = "" if cert.passed else " (**a step FAILED**)"
        lines.append(f"| {table_cell(cert.claim)} | {table_cell(cert.reference)} | "
                     f"**{cert.verdict}**{status} | {table_cell(cert.summary)} | "
                     f"{sum(s.ok for s in cert.steps)}/{len(cert.steps)} |")
    return "\n".join(lines)



def _section_bounds(ctx: _Context) -> str:
    import matplotlib.pyplot as plt

    from fvsafc.examples.paper import get_example
    from fvsafc.theory import bounds

    rows, data = [], []
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), squeeze=False, constrained_layout=True)
    for ex_i, name in enumerate(("example1", "example2")):
        plant, ctrls = get_example(name)
        for i, c in enumerate(ctrls):
            k1, k2, w1, w2 = c.reaching_params
            beta1, beta2, a, b = (float(v) for v in bounds.reaching_betas(k1, k2, w1, w2))
            s0, e0, ed0 = initial_surface(plant, c, i)
            V0 = 0.5 * s0 ** 2
            T = float(bounds.settling_time(V0, beta1, beta2, a, b))
            P = float(bounds.settling_time_paper(V0, beta1, beta2, a, b))
            Tinf = float(bounds.fixed_time_bound(beta1, beta2, a, b))
            Vstar = float(bounds.crossover_V0(beta1, beta2, a, b))
            entry = {"example": name, "loop": i + 1, "k1": k1, "k2": k2, "omega1": w1,
                     "omega2": w2, "beta1": beta1, "beta2": beta2, "a": a, "b": b, "s0": s0,
                     "V0": V0, "exact": T, "paper": P, "fixed_time": Tinf, "crossover_V0": Vstar,
                     "paper_is_bound": bool(P >= T)}
            data.append(entry)
            rows.append(f"| {name} loop {i + 1} | {_fmt(k1, 6)}, {_fmt(k2, 6)}, "
                        f"{_fmt(w1, 6)}, {_fmt(w2, 6)} | {_fmt(beta1)}, {_fmt(beta2)}, "
                        f"{_fmt(a, 3)}, {_fmt(b, 3)} | {_fmt(s0)} | {_fmt(T)} | "
                        f"{_fmt(P)} | {_fmt(Tinf)} | {_fmt(Vstar)} | "
                        f"{'yes' if P >= T else '**no**'} |")
            ax = axes[ex_i, i]
            V = np.logspace(-8, 8, 400)
            ax.loglog(V, bounds.settling_time(V, beta1, beta2, a, b),
                      label="exact T(V0) (corrected)")
            ax.loglog(V, bounds.settling_time_paper(V, beta1, beta2, a, b), "--",
                      label="paper's (20) P(V0)")
            ax.axhline(Tinf, color="k", lw=0.8, ls=":", label=r"fixed-time bound $T_\infty$")
            ax.axvline(Vstar, color="tab:red", lw=0.8, label=f"crossover V0* = {_fmt(Vstar, 3)}")
            ax.axvline(V0, color="tab:green", lw=0.8, ls="-.", label=f"this run V0 = {_fmt(V0, 3)}")
            ax.set_xlabel(r"$V_0 = s_0^2/2$")
            ax.set_ylabel("settling time [s]")
            ax.set_title(f"{name} loop {i + 1}: k1={_fmt(k1, 6)}, k2={_fmt(k2, 6)}, "
                         rf"$\omega$=({_fmt(w1, 6)}, {_fmt(w2, 6)})", fontsize=9)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.suptitle("Lemma 1 for the pure reaching law s' = -k1 sig(s)^w1 - k2 sig(s)^w2")
    path = save_figure_atomic(fig, ctx.fig_dir / "lemma1_bounds.png", parents=True, dpi=110,
                              bbox_inches="tight")
    plt.close(fig)
    ctx.data["bounds"] = data
    cert = ctx.certificates.get("lemma1")
    lines = [
        "## Analytic settling-time analysis (Lemma 1, (31)-(32))", "",
        "For the pure reaching law s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2, V = s^2/2 obeys "
        "V' = -beta1 V^a - beta2 V^b with beta1 = 2^a k1, a = (1+omega1)/2, beta2 = 2^b k2, "
        "b = (1+omega2)/2 (31). The exact time to reach s = 0 from V0 is "
        "T(V0) = integral_0^V0 dV/(beta1 V^a + beta2 V^b). The paper's (20), P(V0), is the "
        "integral from V0 to infinity instead: it *decreases* in V0, and T + P = T_inf, the "
        "fixed-time bound. P is an upper bound only below the crossover V0*, where P = T = "
        "T_inf/2. Above V0* the paper's bound is violated.", "",
        "s0 is the surface at t = 0 for the paper's initial state and reference.", "",
        "| loop | k1, k2, omega1, omega2 | beta1, beta2, a, b | s0 | exact T [s] | paper P [s] | "
        "T_inf [s] | V0* | P >= T? |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |", *rows, "",
        f"![Lemma 1 bounds]({ctx.rel(path)})", "",
        "These are bounds for the *pure* reaching law. Under control law (15) the closed loop (22) "
        "multiplies the reaching law by N = mu2 sigma2 |e'|^(mu2-1). N vanishes wherever e' = 0, "
        "so the k1bar_min and k2bar_min of (30)-(32) are 0, and (32) gives no finite bound as "
        "stated. With sigma2 = 0.01 (Example 1, loop 1) N is about 0.011, and reaching is about "
        "90 times slower than k1 and k2 suggest."]
    if cert is not None:
        lines += ["", "<details><summary>Lemma 1 certificate</summary>", "", "```",
                  cert.render(), "```", "", "</details>"]
    from fvsafc.report.reaching_section import reaching_block  # N-time check of (32)-(35)
    lines += ["", reaching_block(ctx)]
    return "\n".join(lines)


def _runs_over_seeds(plant, ctrls, seeds: int, **kw):
    from fvsafc.simulation.simulator import simulate

    return [simulate(plant, ctrls, 10.0, seed=k, throw=True, **kw) for k in range(seeds)]


def _section_example1(ctx: _Context) -> str:
    from fvsafc.examples.paper import PAPER_RMS, STEP_DISTURBANCE, get_example
    from fvsafc.simulation.plots import plot_run

    seeds = ctx.config.seeds
    lines = ["## Example 1: two coupled loops with time-varying delay (Figs. 2-4)", "",
             "Plant (39)-(40), tau(t) = 0.7 cos t + 2, references (41), the paper's gains, three "
             "Gaussian sets per input at -1.5, 0, 1.5 (42), initial weights U[0, 1] drawn from the "
             f"seed. eps source: **oracle** (true f + g + d). Seeds 0..{seeds - 1}. "
             f"Step variant: +{_fmt(STEP_DISTURBANCE[1][0], 6)} on both loops at t = "
             f"{_fmt(STEP_DISTURBANCE[0], 6)} s (the paper gives neither size nor time).", "",
             "| variant | paper RMS e1, e2 [rad] | ours seed 0 | ours mean ± std [range] over "
             "seeds (e1) | (e2) | reproduced? |", "| --- | --- | --- | --- | --- | --- |"]
    data = {}
    figures = []
    for variant in ("nominal", "varying", "step"):
        plant, ctrls = get_example("example1", variant=variant)
        runs = _runs_over_seeds(plant, ctrls, seeds)
        rms = np.array([r.metrics.rms for r in runs])
        paper = PAPER_RMS[variant]
        close = bool(np.all(np.abs(rms[0] - np.array(paper)) <= 0.05 * np.array(paper)))
        data[variant] = {"paper_rms": list(paper), "rms_seed0": rms[0].tolist(),
                         "rms_mean": rms.mean(0).tolist(), "rms_std": rms.std(0).tolist(),
                         "settle_e_seed0": list(runs[0].metrics.settle_time["e"]),
                         "max_abs_u_seed0": list(runs[0].metrics.max_abs_u),
                         "chattering_seed0": list(runs[0].metrics.chattering),
                         "reach_time_seed0": list(runs[0].metrics.reach_time),
                         "delta_seed0": runs[0].delta.tolist(),
                         "wall_time_s": [r.wall_time_s for r in runs]}
        lines.append(f"| {variant} | {paper[0]:.4f}, {paper[1]:.4f} | {rms[0, 0]:.4f}, "
                     f"{rms[0, 1]:.4f} | {_mean_std(rms[:, 0])} | {_mean_std(rms[:, 1])} | "
                     f"{'yes (within 5 %)' if close else 'no'} |")
        paths = plot_run(runs[0], ctx.fig_dir, prefix=f"example1_{variant}_")
        figures.append((variant, paths))
    # eps of (9) needs the unknown f + g (docs/errata.md, E8): show what the oracle buys.
    plant, ctrls = get_example("example1", eps_source="measured")
    meas = _runs_over_seeds(plant, ctrls, 1)[0]
    data["nominal_measured_eps"] = {"rms_seed0": list(meas.metrics.rms)}
    lines += ["", f"With eps **measured** (filtered-derivative acceleration minus u, no oracle), "
              f"nominal, seed 0: RMS {meas.metrics.rms[0]:.4f}, {meas.metrics.rms[1]:.4f} rad.", ""]
    nominal = data["nominal"]
    lines += ["Seed 0, nominal, per loop: settle time |e| <= 5e-3 "
              f"{', '.join(_fmt(x) for x in nominal['settle_e_seed0'])} s; reaching time to "
              f"|s| <= delta {', '.join(_fmt(x) for x in nominal['reach_time_seed0'])} s "
              f"(delta = {', '.join(_fmt(x) for x in nominal['delta_seed0'])}, sized from "
              "the run's second half and applied from t = 0: not invariant, see Reaching in "
              "N-time for the self-consistent layer); max |u| "
              f"{', '.join(_fmt(x) for x in nominal['max_abs_u_seed0'])}; chattering index "
              f"(total variation of u per second) "
              f"{', '.join(_fmt(x) for x in nominal['chattering_seed0'])}.", ""]
    for variant, paths in figures:
        lines.append(f"### {variant}")
        lines.append("")
        lines += [f"![{variant} {p.stem}]({ctx.rel(p)})" for p in paths]
        lines.append("")
    ctx.data["example1"] = data
    return "\n".join(lines)


def _section_example2(ctx: _Context) -> str:
    from fvsafc.examples.paper import (
        DEFAULT_SPRING_K,
        PAPER_TABLE1,
        PAPER_TABLE1_REF19,
        get_example,
    )
    from fvsafc.simulation.plots import plot_run
    from fvsafc.simulation.simulator import SimulationDiverged, simulate

    seeds = ctx.config.seeds
    plant, ctrls = get_example("example2")
    runs = _runs_over_seeds(plant, ctrls, seeds)
    keys = ("e1", "e1dot", "e2", "e2dot")

    def table1(run) -> dict:
        st = run.metrics.settle_time
        return {"e1": st["e"][0], "e1dot": st["edot"][0], "e2": st["e"][1], "e2dot": st["edot"][1]}

    ours = [table1(r) for r in runs]
    data = {"spring_k": DEFAULT_SPRING_K, "paper": PAPER_TABLE1, "ref19": PAPER_TABLE1_REF19,
            "ours_seed0": ours[0], "ours_all": ours,
            "rms_seed0": list(runs[0].metrics.rms),
            "s_settle_seed0": list(runs[0].metrics.settle_time["s"])}
    lines = ["## Example 2: two inverted pendulums on carts (Fig. 5, Table 1)", "",
             f"Plant (43)-(44), delays 0.3 s and 0.2 s, U[0, 0.5] disturbance after t = 3 s, "
             f"spring constant k = {_fmt(DEFAULT_SPRING_K, 6)} N/m (**not given in the "
             "paper**). "
             f"eps oracle, seeds 0..{seeds - 1}. Table 1 reports the time after which |.| stays "
             "within 5e-3.", "",
             "| method | t e1 [s] | t e1' [s] | t e2 [s] | t e2' [s] |",
             "| --- | --- | --- | --- | --- |",
             "| paper: proposed | " + " | ".join(_fmt(PAPER_TABLE1[k], 6) for k in keys) + " |",
             "| paper: ref. [19] | " + " | ".join(_fmt(PAPER_TABLE1_REF19[k], 6) for k in keys)
             + " |",
             "| ours: FVSAFC, seed 0 | " + " | ".join(_fmt(ours[0][k]) for k in keys) + " |",
             "| ours: FVSAFC, mean ± std [range] | " + " | ".join(_mean_std([o[k] for o in ours])
                                                          for k in keys) + " |", ""]
    lines += [f"The paper says |s| <= 5e-3 by t = 0.30 s. Ours, seed 0: "
              f"{', '.join(_fmt(x) for x in data['s_settle_seed0'])} s (loops 1, 2). "
              f"RMS e, seed 0: {', '.join(f'{x:.4f}' for x in data['rms_seed0'])} rad.", ""]
    # The paper gives no spring constant (docs/errata.md, E9): show how Table 1 moves with it.
    sens = []
    lines += ["### Sensitivity to the spring constant k (seed 0)", "",
              "| k [N/m] | t e1 | t e1' | t e2 | t e2' | RMS e1 | RMS e2 | max abs u1 | "
              "max abs u2 |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for k in ctx.config.spring_k:
        p_k, c_k = get_example("example2", spring_k=k)
        try:
            r = simulate(p_k, c_k, 10.0, seed=0, throw=True)
        except SimulationDiverged as exc:
            sens.append({"k": k, "diverged": str(exc)})
            lines.append(f"| {_fmt(k, 6)} | diverged: {exc} | | | | | | | |")
            continue
        t1 = table1(r)
        sens.append({"k": k, **t1, "rms": list(r.metrics.rms),
                     "max_abs_u": list(r.metrics.max_abs_u)})
        lines.append(f"| {_fmt(k, 6)} | " + " | ".join(_fmt(t1[key]) for key in keys) + " | "
                     + " | ".join(f"{x:.4f}" for x in r.metrics.rms) + " | "
                     + " | ".join(_fmt(x) for x in r.metrics.max_abs_u) + " |")
    data["spring_sensitivity"] = sens
    paths = plot_run(runs[0], ctx.fig_dir, prefix="example2_",
                     loop_names=("pendulum 1", "pendulum 2"))
    lines += [""] + [f"![example2 {p.stem}]({ctx.rel(p)})" for p in paths]
    ctx.data["example2"] = data
    return "\n".join(lines)


def _claims_from_comparison(ex1, ex2) -> list[str]:
    """Sentences on the paper's comparative claims, computed from the comparison numbers."""
    def m(res, name, variant="nominal"):
        return res.summary(name, variant).mean

    out = []
    # Faster convergence than ref. [19]: Table 1 entries of FVSAFC against the GD fuzzy SMC.
    keys = (("e", 0, "e1"), ("edot", 0, "e1'"), ("e", 1, "e2"), ("edot", 1, "e2'"))
    wins = []
    for sig, loop, label in keys:
        a = m(ex2, "fvsafc")["settle_time"][sig][loop]
        b = m(ex2, "gd-fuzzy")["settle_time"][sig][loop]
        a = float("inf") if a is None else a
        b = float("inf") if b is None else b
        wins.append((label, a, b, a < b))
    n_win = sum(w[3] for w in wins)
    out.append(f"**Faster convergence than ref. [19]** (Example 2, Table 1 entries, FVSAFC with "
               f"the paper's gains against the GD fuzzy SMC tuned to the same max |u|): FVSAFC "
               f"is faster on {n_win} of 4 entries ("
               + "; ".join(f"{lab} {_fmt(a)} vs {_fmt(b)} s" for lab, a, b, _ in wins) + "). "
               + ("Supported." if n_win == 4 else "Not supported as a general claim."))
    # Chattering: FVSAFC against the sgn and saturated linear SMC.
    c_f = m(ex1, "fvsafc")["chattering"]
    c_sgn = m(ex1, "linear-smc-sgn")["chattering"]
    c_sat = m(ex1, "linear-smc")["chattering"]
    ratio = min(b / a for a, b in zip(c_f, c_sgn))
    vs_sat = ", ".join(_fmt(a / b, 2) for a, b in zip(c_f, c_sat))
    out.append(f"**Chattering-free** (Example 1 nominal, total variation of u per second): "
               f"FVSAFC {', '.join(_fmt(x, 3) for x in c_f)} against "
               f"{', '.join(_fmt(x, 3) for x in c_sgn)} for the sgn law (at least {ratio:.0f} "
               f"times lower) and {', '.join(_fmt(x, 3) for x in c_sat)} for the saturated "
               f"linear SMC (FVSAFC / saturated: {vs_sat}). u of (15) is continuous (proved): "
               "supported against the sgn law; against a boundary-layer law, compare the ratios.")
    # Precision: RMS rank of FVSAFC.
    for res, name in ((ex1, "Example 1 nominal"), (ex2, "Example 2")):
        ranking = rms_rank(res.as_dict())
        total, ranked, rank = ranking["scores"], ranking["order"], ranking["fvsafc"]
        over = ranking["over_budget"]
        out.append(f"**Higher precision** ({name}, RMS e1 + e2): FVSAFC with the paper's gains "
                   f"ranks {rank} of {len(ranked)} (best: {ranked[0]} with "
                   f"{total[ranked[0]]:.4f} rad against {total.get('fvsafc', float('nan')):.4f})"
                   + (f"; over the max abs(u) budget, not ranked: {', '.join(over)}"
                      if over else "") + "."
                   + (" Supported." if rank == 1 else " Not supported."))
    return out


def _section_baselines(ctx: _Context) -> str:
    from fvsafc.studies.compare import (
        QUICK_FIGURES,
        compare,
        format_linear_checks,
        format_table,
        format_tuning_table,
        paper_reference,
        plot_comparison,
    )

    seeds = ctx.config.seeds
    results = {}
    lines = ["## Baselines and ablations (fair comparison)", "",
             "Every controller runs on the same plant, seeds, sampling and fuzzy basis. The "
             "baselines' gains come from the documented tuning procedure "
             "(`fvsafc.studies.tuning`: a fixed grid of at most 60 points per controller, "
             "minimising RMS e1 + RMS e2 on the nominal run with seed 0 under the max |u| "
             "budget of FVSAFC with the paper's "
             "gains). `fvsafc-tuned` is FVSAFC passed through the same procedure. Linear "
             "surfaces are designed with `control.place`. Means ± std over "
             f"{seeds} seeds; reproduce with `fvsafc compare example1 --seeds {seeds}`.", ""]
    for example in ("example1", "example2"):
        res = compare(example, seeds=seeds)
        results[example] = res
        ctx.data.setdefault("comparison", {})[example] = {
            "tuning": {k: v.as_dict() if hasattr(v, "as_dict") else str(v)
                       for k, v in res.tuning.items()},
            "summaries": [sm.as_dict() for sm in res.summaries]}
        lines += [f"### {example}", "", paper_reference(example), "", format_table(res), "",
                  "Tuned gains:", "", format_tuning_table(res), ""]
        if res.linear_checks is not None:
            lines += ["Linear robustness of the tuned linear SMC (python-control):", "",
                      format_linear_checks(res), ""]
        for path in plot_comparison(res, ctx.fig_dir / f"compare_{example}",
                                    **QUICK_FIGURES if ctx.config.quick else {}):
            lines.append(f"![{example} {path.stem}]({ctx.rel(path)})")
        lines.append("")
    claims = _claims_from_comparison(results["example1"], results["example2"])
    ctx.data["comparative_claims"] = claims
    lines += ["### What the numbers say about the paper's comparative claims", ""]
    lines += [f"- {c}" for c in claims]
    return "\n".join(lines)


def _section_verification(ctx: _Context) -> str:
    from fvsafc.audit.ledger import build_ledger, ledger_markdown_section, write_ledger

    profile = "ci" if ctx.config.quick else "thorough"
    ledger = build_ledger(profile)
    jpath, mpath = write_ledger(ledger, ctx.config.out)
    # Verdicts only: the evidence is in ledger.json, written beside data.json.
    ctx.data["ledger"] = {c.id: {"verdict": c.verdict, "condition": c.condition}
                          for c in ledger.claims}
    return "\n".join([
        f"## Verification: the claims ledger (hypothesis profile `{profile}`)", "",
        f"Machine-readable: [{jpath.name}]({ctx.rel(jpath)}), table: [{mpath.name}]"
        f"({ctx.rel(mpath)}). Reproduce with `fvsafc verify --profile {profile}`.", "",
        ledger_markdown_section(ledger)])


def _section_reproducibility(ctx: _Context) -> str:
    import importlib.metadata as md

    from fvsafc.examples.paper import EXAMPLE1_GAINS, EXAMPLE2_GAINS

    pkgs = ["fvsafc", "numpy", "scipy", "sympy", "mpmath", "numba", "casadi", "control",
            "matplotlib", "hypothesis"]
    versions = {}
    for p in pkgs:
        try:
            versions[p] = md.version(p)
        except md.PackageNotFoundError:
            versions[p] = "not installed"
    ctx.data["versions"] = {"python": platform.python_version(), **versions}
    ctx.data["gains"] = {"example1": [g.as_dict() for g in EXAMPLE1_GAINS],
                         "example2": [g.as_dict() for g in EXAMPLE2_GAINS]}
    lines = ["## Reproducibility", "",
             f"Generated by `fvsafc report{' --quick' if ctx.config.quick else ''}` "
             f"(seeds 0..{ctx.config.seeds - 1}; 10 s at dt = 1 ms, RK4 with one step per control "
             "period; constant history for t <= 0). Every number above is in `data.json`.", "",
             "| package | version |", "| --- | --- |",
             f"| python | {platform.python_version()} |",
             *[f"| {k} | {v} |" for k, v in versions.items()], "",
             "Controller gains (alpha1/alpha2 = 3/5 is ours; the paper gives none):", "",
             "| example, loop | gains |", "| --- | --- |"]
    for ex, gains in ctx.data["gains"].items():
        for i, g in enumerate(gains):
            lines.append(f"| {ex}, {i + 1} | "
                         + ", ".join(f"{k}={_fmt(v, 6)}" for k, v in g.items()) + " |")
    # Wall times differ between runs: kept out of the tracked files, in timings.json.
    lines += ["", "Wall time per stage: `timings.json` beside this file (not tracked: it "
              "changes with every run)."]
    return "\n".join(lines)


def _section_sensitivity(ctx: _Context) -> str:
    from fvsafc.report.sensitivity_section import sensitivity_block

    return sensitivity_block(ctx)


#: Sections added by other modules: (name, function(ctx) -> markdown). Appended in order.
EXTRA_SECTIONS: list[tuple[str, Callable[[_Context], str]]] = []

_STAGES: list[tuple[str, Callable[[_Context], str]]] = [
    ("proofs", _section_proofs),
    ("bounds", _section_bounds),
    ("example1", _section_example1),
    ("example2", _section_example2),
    ("sensitivity", _section_sensitivity),
    ("baselines", _section_baselines),
    ("verification", _section_verification),
]


def _summary(ctx: _Context) -> str:
    d = ctx.data
    lines = ["# fvsafc report: Montazeri et al. (2022), checked", "",
             "Fast variable-structure adaptive fuzzy control (FVSAFC) for nonlinear state-delay "
             "systems, re-derived, proved, simulated and compared. Regenerate with "
             "`fvsafc report`.", "", "## Summary", "", "| claim | verdict |", "| --- | --- |"]
    for name, cert in d.get("proofs", {}).items():
        lines.append(f"| [{table_cell(cert['claim'])}](certificates/{name}.txt) | "
                     f"{cert['verdict']}: {table_cell(cert['summary'])} |")
    if "ledger" in d:
        counts: dict[str, int] = {}
        for entry in d["ledger"].values():
            counts[entry["verdict"]] = counts.get(entry["verdict"], 0) + 1
        lines.append(f"| claims ledger ({len(d['ledger'])} claims of the paper) | "
                     + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) + " |")
    if "example1" in d:
        e1 = d["example1"]["nominal"]
        lines.append(f"| Example 1 RMS (nominal) {e1['paper_rms'][0]:.4f} / "
                     f"{e1['paper_rms'][1]:.4f} rad | ours {e1['rms_seed0'][0]:.4f} / "
                     f"{e1['rms_seed0'][1]:.4f} rad (seed 0) |")
    if "example2" in d:
        e2 = d["example2"]
        keys = ("e1", "e1dot", "e2", "e2dot")
        lines.append("| Example 2 Table 1 (proposed) "
                     + " / ".join(_fmt(e2['paper'][k], 6) for k in keys)
                     + " s | ours " + " / ".join(_fmt(e2['ours_seed0'][k]) for k in keys)
                     + f" s (seed 0, k = {_fmt(e2['spring_k'], 6)} N/m) |")
    if d.get("comparative_claims"):
        # The bottom line first: what the comparison says of the paper's claims.
        lines += ["", "### Bottom line", "", *[f"- {c}" for c in d["comparative_claims"]]]
    return "\n".join(lines)


def build_report(config: ReportConfig | None = None) -> Path:
    """Run every stage and write ``index.md``, figures and ``data.json`` into ``config.out``.

    Parameters
    ----------
    config : ReportConfig, optional
        Default: the full report into ``reports/``.

    Returns
    -------
    Path
        The path of ``index.md``.
    """
    config = config or ReportConfig()
    from fvsafc.control.registry import CONTROLLER_NAMES
    from fvsafc.examples.registry import example_spec
    from fvsafc.studies.study_budget import check_compare_time

    for name in ("example1", "example2"):   # the comparisons, before any stage: not resumed
        example = example_spec(name)
        check_compare_time(example, config.seeds, example.variants, CONTROLLER_NAMES, 10.0,
                           what="report")
    ctx = _Context(config)
    stages = _STAGES + EXTRA_SECTIONS
    bodies = []
    total = len(stages) + 1
    for n, (name, fn) in enumerate(stages, 1):
        config.progress(f"[{n}/{total}] {name} ...")
        start = time.perf_counter()
        with activity(f"[{n}/{total}] {name}"):
            bodies.append(fn(ctx))
        ctx.timings[name] = time.perf_counter() - start
        config.progress(f"[{n}/{total}] {name} done in {ctx.timings[name]:.1f} s")
    config.progress(f"[{total}/{total}] reproducibility")
    bodies.append(_section_reproducibility(ctx))
    text = "\n\n".join([_summary(ctx), *bodies]) + "\n"
    # No trailing newline (unlike write_json_atomic): data.json stays byte-identical to the
    # reports already committed.
    write_text_atomic(config.out / "data.json",
                      json.dumps(json_safe(without_keys(ctx.data)), indent=1, sort_keys=True))
    index = config.out / "index.md"
    write_text_atomic(index, text)
    write_json_atomic(config.out / "timings.json", ctx.timings)
    report_page(text, config.out / "index.html", seeds=config.seeds, quick=config.quick)
    return index

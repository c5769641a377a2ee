"""Tables of a comparison (:func:`fvsafc.studies.compare.compare`): the runs, the tuned gains
and their budget, and the linear SMC's margins, as Markdown.

A baseline is tuned within FVSAFC's max |u| on the tuning run (docs/tuning.md); on the runs of
the comparison (other seeds, a longer horizon, other variants) it may use more. The runs table
marks such a cell (:func:`fvsafc.studies.compare_result.over_fvsafc_u`, which the JSON form
gives as ``max_abs_u_over_fvsafc``).
"""

from __future__ import annotations

import math

from fvsafc.common.formatting import band_text, fmt, in_unit, loop_units
from fvsafc.examples.registry import EXAMPLES
from fvsafc.studies.compare_result import ComparisonResult, ControllerSummary, over_fvsafc_u
from fvsafc.studies.objective import objective_note, objective_text

__all__ = ["format_table", "format_tuning_table", "format_linear_checks", "OVER_MARK",
           "seeds_text"]

#: Marks a max |u| cell above FVSAFC's on the same runs.
OVER_MARK = " †"


#: Format of the cells whose values span decades (RMS and energy): significant digits, so a
#: controller at 1e-4 does not read 0.0001 beside one at 1.4e-4; the spread to 2 digits.
SIGNIFICANT = "sig"


def _cell(mean, std, n_fin, n_ok, spec: str) -> str:
    if mean is None:
        return "diverged"
    if math.isinf(mean):
        return "never" if n_fin == 0 else f"never in {n_ok - n_fin}/{n_ok}"
    if spec == SIGNIFICANT:
        return f"{mean:.4g} ± {std:.2g}"
    return f"{mean:{spec}} ± {std:{spec}}"


def _span(values) -> str:
    # Consecutive seeds as a range, others as a bracketed list: in a caption's "(2 seeds 2, 3,
    # 3 s, ...)" the seeds ran into the horizon.
    values = list(values)
    if len(values) == 1:
        return str(values[0])
    if values == list(range(values[0], values[0] + len(values))):
        return f"{values[0]}..{values[-1]}"
    return "[" + ", ".join(str(v) for v in values) + "]"


def seeds_text(pairs) -> str:
    """The runs' seeds in a few words: ``5 seeds 0..4`` (``3 seeds [1, 5, 9]``), and the weights
    seeds where they differ.

    Parameters
    ----------
    pairs : sequence of (int, int)
        (scenario seed, weights seed) of every run
        (:attr:`~fvsafc.studies.compare_result.ComparisonResult.run_seeds`).

    Returns
    -------
    str
    """
    scenario, weights = [p[0] for p in pairs], [p[1] for p in pairs]
    n = len(pairs)
    text = f"{n} seed{'s' if n != 1 else ''} {_span(scenario)}"
    return text if weights == scenario else f"{text}, weights seeds {_span(weights)}"


def _cells(s: ControllerSummary, key: str, spec: str, n_ok: int) -> list[str]:
    """Per-loop cells of one metric of a summary."""
    return [_cell(s.mean[key][i], s.std[key][i], s.n_finite[key][i], n_ok, spec)
            for i in range(s.n_loops)]


def format_table(result: ComparisonResult, variant: str | None = None) -> str:
    """Markdown table(s), one row per controller: mean ± std over seeds.

    Columns: RMS of e per loop, Table-1 settle times (|.| <= band for good) of e and e' per
    loop, reaching time of s, max |u|, chattering index (total variation of u per second),
    control energy, diverged seeds. One table per variant unless ``variant`` is given.
    The reaching time is into each controller's own layer (``Phi`` for saturation laws, the
    delta of (33)-(34) for two-power laws, the band otherwise), so it compares a controller
    with its own design, not across surfaces; the settle times share one band.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare`.
    variant : str, optional
        Only this variant.

    Returns
    -------
    str
        Markdown, the rows in the registry's order.
    """
    variants = (variant,) if variant else result.variants
    n = result.summaries[0].n_loops if result.summaries else 0
    loops = range(1, n + 1)
    units = loop_units(result.units, n)
    head = (["controller"] + [in_unit(f"RMS e{i}", units[i - 1], brackets="()") for i in loops]
            + [f"settle {sig}{i} (s)" for i in loops for sig in ("e", "e'")]
            + [f"reach s{i} (s)" for i in loops]
            + [in_unit(f"max abs u{i}", units[i - 1], 2, brackets="()") for i in loops]
            + [in_unit(f"chatter u{i}", units[i - 1], 3, brackets="()") for i in loops]
            + [in_unit(f"energy u{i}", units[i - 1], 3, power=2, brackets="()") for i in loops]
            + ["diverged"])
    out = []
    for v in variants:
        rows = [s for s in result.summaries if s.variant == v]
        lines = [f"**{result.example} / {result.label(v)}** ({seeds_text(result.run_seeds)}, "
                 f"{result.t_final:g} s, eps: {result.eps_source})", "",
                 "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        marked = False
        for s in rows:
            n_ok = len(s.seeds) - s.n_diverged
            settle = []
            for i in range(s.n_loops):
                for sig in ("e", "edot"):
                    settle.append(_cell(s.mean["settle_time"][sig][i],
                                        s.std["settle_time"][sig][i],
                                        s.n_finite["settle_time"][sig][i], n_ok, ".3f"))
            over = over_fvsafc_u(result.summaries, s) or [False] * s.n_loops
            umax = [c + (OVER_MARK if o else "")
                    for c, o in zip(_cells(s, "max_abs_u", ".1f", n_ok), over)]
            marked = marked or any(over)
            row = ([s.controller] + _cells(s, "rms", SIGNIFICANT, n_ok) + settle
                   + _cells(s, "reach_time", ".3f", n_ok) + umax
                   + _cells(s, "chattering", ".1f", n_ok) + _cells(s, "energy", SIGNIFICANT, n_ok)
                   + [f"{s.n_diverged}/{len(s.seeds)}"])
            lines.append("| " + " | ".join(row) + " |")
        lines += ["", "reach: time into the controller's own layer (Phi for sat laws, delta of "
                      "(33)-(34) for two-power laws); settle: last exit from |.| <= "
                      f"{band_text(rows[0].per_seed[0].get('band', 5e-3) if rows else 5e-3)}; "
                      "chatter: "
                      "total variation of u per second."]
        if marked:
            lines[-1] += (f" {OVER_MARK.strip()} max abs u above FVSAFC's on these runs: the "
                          "tuning kept it within FVSAFC's on the tuning run only.")
        if result.eps_source == "oracle":
            # What the comparison grants the adaptive controllers, said where it is read.
            lines[-1] += (" eps oracle: the adaptive laws of FVSAFC and of the fuzzy baselines "
                          "read the true f + g + d (the paper's (9)), a model the linear SMC "
                          "does without; --eps-source measured gives them a filtered "
                          "measurement instead.")
        out.append("\n".join(lines))
    return "\n\n".join(out)


def format_tuning_table(result: ComparisonResult) -> str:
    """Markdown table of the gains used, their tuning objective and the max |u| budget.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare`.

    Returns
    -------
    str
        One row per tuned controller.
    """
    n_loops = max((len(r.gains) for r in result.tuning.values()), default=2)
    head = ["controller", *(f"gains loop {i + 1}" for i in range(n_loops)),
            f"{objective_text(result.objective_weights, result.units, result.weighting)} "
            "(tuning run)", "max abs u / budget", "grid edge", "simulations"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    # A controller run with its subject's own gains: the paper's, or a user file's.
    own = "paper" if result.example in EXAMPLES else "the file's"
    for name, r in result.tuning.items():
        gains = [", ".join(f"{k} {fmt(v)}" for k, v in g.items()) or own for g in r.gains]
        ratio = " / ".join(f"{u:.1f} ≤ {b:.1f}" if u <= b else f"{u:.1f} > {b:.1f}"
                           for u, b in zip(r.max_abs_u, r.budget))
        edge = "; ".join(", ".join(e) or "-" for e in r.at_grid_edge)
        fallback = " (shared point)" if r.shared_fallback else ""
        gains = (gains + ["-"] * n_loops)[:n_loops]
        lines.append("| " + " | ".join([name, *gains, f"{r.objective:.4g}{fallback}", ratio,
                                        edge, str(r.n_simulations)]) + " |")
    note = objective_note(result.objective_weights, result.units, result.weighting)
    return "\n".join(lines + (["", f"Note: {note}."] if note else []))


def format_linear_checks(result: ComparisonResult) -> str:
    """Markdown table of the linear SMC's margins (python-control) with and without delay.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare`, with ``linear-smc`` among its controllers.

    Returns
    -------
    str
        One row per loop and the frozen-time linearisation; empty without linear checks.
    """
    checks = result.linear_checks
    if not checks:
        return ""

    def num(v, fmt):
        return "inf" if v is None else f"{v:{fmt}}"

    head = ["loop", "c (1/s)", "K/Phi (1/s)", "PM no delay (deg)", "delay margin (ms)",
            "PM, ZOH dt/2 (deg)", "GM, ZOH dt/2", "tau_max (s)", "feedback delayed tau_max",
            "plant path (a, b)", "plant path GM, tau_max"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, lp in enumerate(checks["loops"], start=1):
        zoh, fb, pl = lp["zoh"], lp["feedback"], lp["plant"]
        a, b = lp["coupling"]
        lines.append("| " + " | ".join([
            str(i), f"{lp['c']:.4g}", f"{lp['lam']:.4g}",
            num(zoh["without_delay"]["phase_margin_deg"], ".1f"),
            num(None if zoh["delay_margin"] is None else 1e3 * zoh["delay_margin"], ".3f"),
            num(zoh["with_delay"]["phase_margin_deg"], ".1f"),
            num(zoh["with_delay"]["gain_margin"], ".2f"), f"{lp['tau_max']:.3g}",
            "stable" if fb["stable_with_delay"] else "unstable",
            f"({a:.3g}, {b:.3g})",
            ("no own delayed state" if a == b == 0 else "not checked (a, b not finite)")
            if pl is None else
            num(pl["with_delay"]["gain_margin"], ".3g")
            + ("" if pl["stable_with_delay"] else " (unstable)")]) + " |")
    lin = checks["linearisation"]
    lines += ["", f"The loops linearised around the reference with every delay set to 0 "
                  f"(control.linearize, frozen t = 0..{result.t_final:g} s; the delays are in "
                  f"the margins above): largest pole real part "
                  f"{lin['max_real_part']:.4g} 1/s (design poles "
                  + ", ".join(f"({p[0]:.4g}, {p[1]:.4g})" for p in lin["design_poles"]) + ")."]
    return "\n".join(lines)



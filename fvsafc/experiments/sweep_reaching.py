"""Reaching over a sweep: the stored analytic columns and their distributions.

Every sweep stores s(0) and the reaching bound (32) from it (:func:`bound_columns`).

A sweep whose file sets ``[sweep] reaching = true`` stores, per case and loop, the columns of
:data:`fvsafc.experiments.store_columns.REACHING_COLUMNS`: the figures of
:func:`fvsafc.simulation.reaching.loop_reaching` (entry time t_r into the self-consistent layer,
theta(t_r) against the corrected Lemma 1 time T of the pure law (15) from |s0| to delta, N_min
over the reaching phase, the layer (33)-(34) with D = sup |Delta| over [t_r, T_end], its
invariance and (36)-(37) after t_r). :func:`reaching_columns` computes them for a group of
cases with one traced run each (:func:`fvsafc.simulation.batch_reaching.batch_reaching`), the
figures ``fvsafc simulate --json`` gives for that case.

:func:`reaching_summary` reads them back from the stored rows: per loop, quantiles (min, 5 %,
median, 95 %, max) of each figure, the share of cases with ``theta(t_r) / T > 1``, with the
layer left after t_r and with (36)-(37) violated, and the histogram of ``theta(t_r) / T``;
:func:`reaching_figures` draws that histogram with the line ratio = 1, and
:func:`format_reaching_summary` prints it.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.files import save_figure_atomic
from fvsafc.experiments.store_columns import REACHING_COLUMNS, REACHING_NAMES, SWEEP_COLUMNS

__all__ = ["bound_columns", "reaching_columns", "reaching_summary", "reaching_figures",
           "format_reaching_summary", "worst_cases_lines", "QUANTILES", "DISTRIBUTED",
           "HISTOGRAM_BINS"]

#: Quantiles of each distribution, by name (numpy's default linear interpolation).
QUANTILES = (("min", 0.0), ("p5", 0.05), ("p50", 0.5), ("p95", 0.95), ("max", 1.0))
#: The columns summarised by their distribution (the others are flags or times of checks).
DISTRIBUTED = ("t_r", "theta_r", "T_to_delta", "theta_ratio", "theta_ratio_low", "N_min",
               "t_bound", "layer_D", "layer_delta", "max_s_over_delta", "max_e_over_e36",
               "max_edot_over_e37")
#: Bins of the histogram of theta(t_r) / T over all loops.
HISTOGRAM_BINS = 40


def _value(loop: dict, path: tuple[str, ...]) -> float:
    """One figure of a loop object as a column value: NaN (stored NULL) where it is None."""
    v = loop
    for k in path:
        v = v.get(k) if isinstance(v, dict) else None
    if v is None:
        return math.nan
    return float(v)   # booleans as 1.0 / 0.0


@lru_cache(maxsize=64)
def _reference_start(reference) -> tuple[float, float]:
    """xd(0) and xd'(0) of a reference expression (lambdified once per process)."""
    import sympy as sp

    from fvsafc.model.plant import t as t_sym

    xd = sp.sympify(reference)
    return tuple(float(exact_lambdify(t_sym, e, "numpy")(0.0)) for e in (xd, sp.diff(xd, t_sym)))


def bound_columns(built, x0: np.ndarray) -> dict[str, np.ndarray]:
    """s(0) of surface (2) and the reaching-time bound (32) from it, per case and loop.

    Parameters
    ----------
    built : Built
        The group's configuration (:func:`fvsafc.experiments.build.build`).
    x0 : ndarray (B, n_x)
        Initial state of each case.

    Returns
    -------
    dict of str to ndarray (B, n_loops)
        One array per name of :data:`~fvsafc.experiments.store_columns.SWEEP_COLUMNS`, NaN
        (stored NULL) but ``s0`` (a loop with a surface) and ``reach_bound`` (the exact time of
        the two-power law (15) from |s0|, :func:`fvsafc.theory.bounds.reaching_time`; NaN
        where ``s0`` is not finite).
    """
    from fvsafc.control.laws import surface_function
    from fvsafc.theory.bounds import reaching_time

    B, n = x0.shape[0], built.plant.n_loops
    out = {k: np.full((B, n), np.nan) for k in SWEEP_COLUMNS}
    for i, c in enumerate(built.controllers):
        if c.surface == "none":
            continue
        xd, xd1 = _reference_start(c.reference)
        surf = surface_function(c.surface)
        params = tuple(c.surface_params)
        e, edot = x0[:, 2 * i] - xd, x0[:, 2 * i + 1] - xd1
        s0 = np.array([surf(a, ad, *params) for a, ad in zip(e.tolist(), edot.tolist())])
        out["s0"][:, i] = s0
        # A huge initial state overflows s(0): no bound there (the caller refuses the case),
        # and the others' bounds still computed.
        finite = np.isfinite(s0)
        if c.reaching == "two_power" and finite.any():
            k1, k2, w1, w2 = c.reaching_params
            out["reach_bound"][finite, i] = reaching_time(np.abs(s0[finite]), k1, k2, w1, w2)
    return out


def reaching_columns(built, x0: np.ndarray, weights: np.ndarray) -> dict[str, np.ndarray]:
    """The reaching columns of a group of sweep cases, one traced run per case.

    Parameters
    ----------
    built : Built
        The group's configuration (:func:`fvsafc.experiments.build.build`), its plant's own
        x0 unused.
    x0 : ndarray (B, n_x)
        Initial state of each case.
    weights : ndarray (B, n_loops, 2, N)
        Initial weights of each case.

    Returns
    -------
    dict of str to ndarray (B, n_loops)
        One array per name of :data:`~fvsafc.experiments.store_columns.REACHING_NAMES`; NaN
        (stored NULL) where the figure does not exist: a failed run, a loop whose reaching law
        is not (15), a time never reached.
    """
    from fvsafc.simulation.batch_reaching import batch_reaching

    s = built.simulation
    cases = batch_reaching(built.plant, list(built.controllers), x0, weights, s["t_final"],
                           dt=s["dt"], substeps=s["substeps"], seed=s["seed"], band=s["band"],
                           divergence_bound=s["divergence_bound"])
    n_loops = built.plant.n_loops
    out = {name: np.full((len(cases), n_loops), np.nan) for name in REACHING_NAMES}
    for b, case in enumerate(cases):
        for loop in case.reaching or ():
            if not loop["applicable"]:
                continue
            for name, path, _ in REACHING_COLUMNS:
                out[name][b, loop["loop"] - 1] = _value(loop, path)
    return out


def _column(rows: list[dict], name: str, loop: int) -> np.ndarray:
    key = f"{name}_{loop + 1}"
    return np.array([math.nan if r[key] is None else r[key] for r in rows], float)


def _quantiles(values: np.ndarray) -> dict | None:
    """Quantiles of the finite values (None without any) and how many there are."""
    v = values[np.isfinite(values)]
    if not v.size:
        return None
    q = np.quantile(v, [p for _, p in QUANTILES])
    return {"n": int(v.size), **{name: float(x) for (name, _), x in zip(QUANTILES, q)}}


def _share(flags: np.ndarray, among: np.ndarray) -> dict:
    """How many of the cases ``among`` have ``flags``: count, of, share (None of none)."""
    n, k = int(among.sum()), int((flags & among).sum())
    return {"count": k, "of": n, "share": k / n if n else None}


def reaching_summary(rows: list[dict], n_loops: int, top: int = 10) -> dict | None:
    """Distributions of the stored reaching columns, per loop.

    Parameters
    ----------
    rows : list of dict
        Stored cases (status ``"ok"``), with the columns ``<name>_<loop>``.
    n_loops : int
    top : int
        Number of worst cases listed.

    Returns
    -------
    dict or None
        None if no row holds reaching columns (a sweep without ``[sweep] reaching = true``).
        Otherwise ``quantiles`` (their names, from :data:`QUANTILES`), ``per_loop`` (per loop:
        ``cases`` analysed (law (15)), ``reached`` and ``never_reached`` (the self-consistent
        layer), a distribution per name of :data:`DISTRIBUTED` (``n``, ``min``, ``p5``,
        ``p50``, ``p95``, ``max`` of the finite values, None without any), and the shares
        ``theta_ratio_above_1``, ``theta_ratio_low_above_1`` (slower than the bound beyond
        the sampling), ``layer_invariance_violated`` (among the cases reaching),
        ``error_bounds_violated`` ((36) or (37), among those whose |e| entered (36)),
        ``t_bound_violated`` (among those with a finite bound) and
        ``never_reached_end_ratio_above_1``) and ``histogram`` (``edges`` and one list of
        ``counts`` per loop of the finite theta(t_r) / T) and ``worst`` (the ``top`` cases
        by their largest theta(t_r) / T over the loops: ``theta_ratio``, ``loop``,
        ``theta_ratio_low``, ``case_index``, ``seed``, ``params``, ``drawn``, ``key``).
    """
    per_loop, ratios = [], []
    for i in range(n_loops):
        col = {name: _column(rows, name, i) for name in REACHING_NAMES}
        analysed = np.isfinite(col["T_to_delta"])
        reached = analysed & np.isfinite(col["t_r"])
        never = analysed & ~reached
        e36 = reached & np.isfinite(col["e36_entry"])
        entry = {"loop": i + 1, "cases": int(analysed.sum()), "reached": int(reached.sum()),
                 "never_reached": int(never.sum())}
        entry["distributions"] = {name: _quantiles(col[name][reached]) for name in DISTRIBUTED}
        with np.errstate(invalid="ignore"):
            entry["shares"] = {
                "theta_ratio_above_1": _share(col["theta_ratio"] > 1.0, reached),
                "theta_ratio_low_above_1": _share(col["theta_ratio_low"] > 1.0, reached),
                "layer_invariance_violated": _share(col["layer_invariant"] == 0.0, reached),
                "error_bounds_violated": _share((col["e36_holds"] == 0.0)
                                                | (col["e37_holds"] == 0.0), e36),
                "t_bound_violated": _share(col["bound_holds"] == 0.0,
                                           reached & np.isfinite(col["bound_holds"])),
                "never_reached_end_ratio_above_1": _share(col["theta_end_ratio"] > 1.0, never)}
        per_loop.append(entry)
        r = col["theta_ratio"][reached]
        ratios.append(r[np.isfinite(r)])
    if not any(e["cases"] for e in per_loop):
        return None
    both = np.concatenate(ratios)
    lo, hi = (min(float(both.min()), 1.0), max(float(both.max()), 1.0)) if both.size else (0, 2)
    edges = np.linspace(lo, hi, HISTOGRAM_BINS + 1) if hi > lo else np.array([lo - 0.5, hi + 0.5])
    return {"quantiles": [name for name, _ in QUANTILES], "per_loop": per_loop,
            "histogram": {"of": "theta_ratio", "edges": edges.tolist(),
                          "counts": [np.histogram(r, edges)[0].tolist() for r in ratios]},
            "worst": _worst(rows, n_loops, top)}


def _worst(rows: list[dict], n_loops: int, top: int) -> list[dict]:
    """The cases with the largest theta(t_r) / T over their loops, largest first."""
    ratio = np.stack([_column(rows, "theta_ratio", i) for i in range(n_loops)], axis=1)
    low = np.stack([_column(rows, "theta_ratio_low", i) for i in range(n_loops)], axis=1)
    has = np.isfinite(ratio).any(axis=1)
    loop = np.argmax(np.where(np.isfinite(ratio), ratio, -np.inf), axis=1)
    score = np.where(has, ratio[np.arange(len(rows)), loop], -np.inf)
    out = []
    for j in np.argsort(-score, kind="stable")[:top]:
        if not has[j]:
            break
        r = rows[j]
        out.append({"theta_ratio": float(score[j]), "loop": int(loop[j]) + 1,
                    "theta_ratio_low": (float(low[j, loop[j]]) if np.isfinite(low[j, loop[j]])
                                        else None), "case_index": r["case_index"],
                    "seed": r["seed"], "params": r["params"], "drawn": r["drawn"],
                    "key": r["key"]})
    return out


def case_values(d: dict) -> str:
    """``path = value, ...`` of a case's grid values or draws, as the worst-case tables print
    them (an integer path such as ``simulation.seed`` too; a draw per loop: a list).

    Parameters
    ----------
    d : dict
        Path -> number, or -> list of numbers (one per loop).

    Returns
    -------
    str
        ``"-"`` for no value.
    """
    return ", ".join(f"{k} = " + (f"{v:.4g}" if isinstance(v, (int, float))
                                  else "[" + ", ".join(f"{x:.4g}" for x in v) + "]")
                     for k, v in d.items()) or "-"


def worst_cases_lines(summary: dict) -> list[str]:
    """The table of ``worst_cases.md`` by theta(t_r) / T (none without reaching columns).

    Parameters
    ----------
    summary : dict
        A sweep summary with its ``reaching_n_time`` (:func:`reaching_summary`).

    Returns
    -------
    list of str
        Markdown lines, starting with an empty one.
    """
    worst = (summary.get("reaching_n_time") or {}).get("worst")
    if not worst:
        return []

    def fmt_low(v: float | None) -> str:
        return "-" if v is None else f"{v:.4g}"

    lines = ["", "## by theta_ratio (theta(t_r) / T, N-time against the corrected Lemma 1 "
             "time; the ratio at the sample before t_r beside it)", "",
             "| theta_ratio | loop | before t_r | case | seed | params | drawn |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {r['theta_ratio']:.4g} | {r['loop']} | {fmt_low(r['theta_ratio_low'])} | "
              f"{r['case_index']} | {r['seed']} | {case_values(r['params'])} | "
              f"{case_values(r['drawn'])} |"
              for r in worst]
    return lines


def reaching_figures(summary: dict, out_dir: str | Path) -> list[str]:
    """The histogram of theta(t_r) / T per loop, with the line ratio = 1 (the bound).

    Parameters
    ----------
    summary : dict
        A sweep summary; its ``reaching_n_time`` (:func:`reaching_summary`) is drawn.
    out_dir : str or Path
        Folder of ``theta_ratio.png`` (written atomically).

    Returns
    -------
    list of str
        The figure's path; empty without reaching columns. The legend stands above the bars
        (:func:`fvsafc.simulation.figure_layout.legend_clear_of_bars`).
    """
    rs = summary.get("reaching_n_time")
    if not rs or not any(sum(c) for c in rs["histogram"]["counts"]):
        return []
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from fvsafc.simulation.figure_layout import legend_clear_of_bars

    edges = np.array(rs["histogram"]["edges"])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for entry, counts in zip(rs["per_loop"], rs["histogram"]["counts"]):
        if sum(counts):
            ax.stairs(counts, edges, fill=True, alpha=0.5, label=f"loop {entry['loop']}")
    ax.axvline(1.0, color="k", lw=1, ls="--", label="ratio = 1 (bound)")
    ax.set_xlabel("theta(t_r) / T: N-time of the entry against the corrected Lemma 1 time")
    ax.set_ylabel("cases")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))   # counts of cases
    # A fixed upper-left legend over a fixed 30 % of headroom covered the tallest bars where
    # they stood on the left: the legend takes the corner over the lower bars off the bound's
    # line, and the axis rises until the bars under it end below it.
    legend_clear_of_bars(ax, edges, [c for c in rs["histogram"]["counts"] if sum(c)],
                         vlines=[1.0], fontsize="small", framealpha=0.9)
    path = Path(out_dir) / "theta_ratio.png"
    save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return [str(path)]


def format_reaching_summary(rs: dict | None) -> list[str]:
    """Lines of the printed sweep summary: per loop, the ratio's quantiles and the shares.

    Parameters
    ----------
    rs : dict or None
        :func:`reaching_summary`.

    Returns
    -------
    list of str
        One line per loop (none without reaching columns).
    """
    lines = []
    for e in (rs or {}).get("per_loop", []):
        if not e["cases"]:
            continue
        d, sh = e["distributions"]["theta_ratio"], e["shares"]
        # A case whose |s(0)| lies in its layer enters at t = 0: T = 0, no ratio to give.
        inside = e["reached"] - (d["n"] if d else 0)
        q = ("theta(t_r)/T " + " ".join(f"{k} {d[k]:.4g}" for k in rs["quantiles"])
             if d else "theta(t_r)/T: none")
        if inside:
            q += f" ({inside} of {e['reached']} entering with |s(0)| in the layer: no ratio)"
        elif not d:
            q += " (no entry)"
        frac = lambda s: f"{s['count']}/{s['of']}"  # noqa: E731
        lines.append(f"reaching loop {e['loop']} ({e['cases']} cases, {e['never_reached']} "
                     f"never in the layer): {q}; ratio > 1 in "
                     f"{frac(sh['theta_ratio_above_1'])} (at the sample before t_r in "
                     f"{frac(sh['theta_ratio_low_above_1'])}), layer left after t_r in "
                     f"{frac(sh['layer_invariance_violated'])}, (36)-(37) violated in "
                     f"{frac(sh['error_bounds_violated'])}")
    return lines

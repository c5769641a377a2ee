"""The report's sensitivity study: which of the paper's open choices moves Example 1's RMS and
Example 2's Table 1 towards the published values (:mod:`fvsafc.studies.sensitivity`)."""

from __future__ import annotations

import math

from fvsafc.common.formatting import fmt

__all__ = ["sensitivity_block"]


def _f(x, digits: int = 4) -> str:
    return fmt(x, digits, none="n/a", inf="never")


def sensitivity_block(ctx) -> str:
    """Markdown of the sensitivity study; its numbers go to ``ctx.data["sensitivity"]``.

    Parameters
    ----------
    ctx : report context
        Gives ``config.seeds`` and ``data``.

    Returns
    -------
    str
    """
    from fvsafc.examples.paper import PAPER_RMS, PAPER_TABLE1
    from fvsafc.studies.sensitivity import RMS_WINDOWS, sensitivity_study

    seeds = tuple(range(ctx.config.seeds))
    rows = sensitivity_study(seeds)
    ctx.data["sensitivity"] = rows
    paper = PAPER_RMS["nominal"]
    head1 = " | ".join(f"RMS e1, e2 over [{_f(t0)}, 10] s (distance)" for t0 in RMS_WINDOWS)
    ex1 = [f"| choice | reading | {head1} |",
           "| --- | --- | " + " | ".join("---" for _ in RMS_WINDOWS) + " |"]
    ex2 = ["| choice | reading | t e1 | t e1' | t e2 | t e2' | distance | before the noise: "
           "t e1, e1', e2, e2' | distance |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    best1 = best2 = None
    for r in rows:
        e1 = r.get("example1")
        if e1 is not None and "status" in e1:
            ex1.append(f"| {r['choice']} | {r['label']} | {e1['status']} |"
                       + " |" * (len(RMS_WINDOWS) - 1))
        elif e1 is not None:
            cells = []
            for t0 in RMS_WINDOWS:
                v, d = e1["rms"][t0], e1["distance"][t0]
                cells.append(f"{v[0]:.4f}, {v[1]:.4f} ({100 * d:.1f} %)")
                if best1 is None or d < best1[0]:
                    best1 = (d, r, t0)
            ex1.append(f"| {r['choice']} | {r['label']} | " + " | ".join(cells) + " |")
        e2 = r["example2"]
        if "status" in e2:
            ex2.append(f"| {r['choice']} | {r['label']} | {e2['status']} | | | | | | |")
            continue
        t, q = e2["table1"], e2["table1_before_noise"]
        ex2.append(f"| {r['choice']} | {r['label']} | "
                   + " | ".join(_f(t[k]) for k in PAPER_TABLE1) + f" | {_f(e2['distance'], 3)} | "
                   + ", ".join(_f(q[k]) for k in PAPER_TABLE1)
                   + f" | {_f(e2['distance_before_noise'], 3)} |")
        for d, window in ((e2["distance"], "whole run"),
                          (e2["distance_before_noise"], "before the noise")):
            if math.isfinite(d) and (best2 is None or d < best2[0]):
                best2 = (d, r, window)
    lines = [
        "## Why the paper's numbers are not reproduced: a sensitivity study", "",
        "Each of the paper's open choices is varied alone from the suite's reading (alpha1/alpha2 "
        "= 3/5, x(t) = x0 for t <= 0, eps oracle, spring k = 1 N/m, RMS over [0, 10] s, "
        f"dt = 1 ms); values are means over seeds 0..{len(seeds) - 1}. Removing N from (22) "
        "would need a control law that divides the reaching part of (15) by N, which no "
        "controller of the registry is, so that reading is not here.", "",
        f"Example 1, nominal: RMS against the paper's {paper[0]:.4f}, {paper[1]:.4f} rad; the "
        "distance is the larger relative gap of the two loops (reproduced: <= 5 %).", "",
        *ex1, "",
        "Example 2: settle times into 5e-3 against Table 1 ("
        + ", ".join(f"{k} {_f(v)}" for k, v in PAPER_TABLE1.items()) + " s); the distance is "
        "max |t - t_paper| / max(0.05 s, 20 % t_paper) (reproduced: <= 1).", "",
        *ex2, ""]
    verdict = []
    if best1 is not None:
        d, r, t0 = best1
        verdict.append(f"Closest Example 1 reading: {r['choice']} = {r['label']} with the RMS "
                       f"over [{_f(t0)}, 10] s, {100 * d:.1f} % from the paper's "
                       f"({'reproduced' if d <= 0.05 else 'not reproduced'}).")
    if best2 is not None:
        d, r, window = best2
        verdict.append(f"Closest Example 2 reading: {r['choice']} = {r['label']}, settle times "
                       f"over the {window}, distance "
                       f"{_f(d, 3)} ({'reproduced' if d <= 1 else 'not reproduced'}).")
    ctx.data["sensitivity_closest"] = {
        "example1": None if best1 is None else {"choice": best1[1]["choice"],
                                                "label": best1[1]["label"],
                                                "rms_window_start": best1[2],
                                                "distance": best1[0]},
        "example2": None if best2 is None else {"choice": best2[1]["choice"],
                                                "label": best2[1]["label"],
                                                "window": best2[2], "distance": best2[0]}}
    return "\n".join(lines + [" ".join(verdict)])

"""The self-consistent boundary layer in the claims ledger, beside the tail-based one.

The claims ``theorem1.reaching`` ((30)-(34)) and ``layers.closed-loop`` ((33)-(37)) are judged
in the paper's reading: delta of (33)-(34) from D = sup |Delta| over the tail of the run,
applied from t = 0 (:mod:`fvsafc.audit.traces`). Their judges (on the paper's examples,
:mod:`fvsafc.audit.simulation_claims`, and on a user's plant, :mod:`fvsafc.audit.plant_claims`)
also give the verdict of the same checks for the self-consistent layer of
:func:`fvsafc.simulation.reaching.reaching_report` (D = sup |Delta| over [t_r, T_end], t_r its
own entry, floored at the run's band): whether every loop enters it (:func:`reaching_check`)
and whether, after t_r, it is invariant and (36)-(37) hold (:func:`layer_checks`). The
tail-based numbers and verdicts are left as they are.
"""

from __future__ import annotations

from collections.abc import Callable

from fvsafc.common.formatting import fmt

__all__ = ["self_consistent_loops", "reaching_check", "layer_checks", "NOTE_HEAD"]

#: How the evidence names the layer.
NOTE_HEAD = "self-consistent layer (D = sup |Delta| over [t_r, T_end], t_r its own entry)"


def _fmt(x, digits: int = 4) -> str:
    return fmt(x, digits, none="n/a")


def self_consistent_loops(runs: list[tuple[str, object]]) -> list[dict]:
    """The self-consistent layer of every two-power loop of the runs ``(label, run)``.

    Parameters
    ----------
    runs : list of (str, SimResult)
        Labelled successful runs with their loops' laws.

    Returns
    -------
    list of dict
        Per loop of (15): ``run``, ``loop``, ``reached``, ``t_r``, ``D``, ``delta`` and the
        checks after t_r (``invariant``, ``max_s_over_delta``, ``first_exit``, ``e36_holds``,
        ``e37_holds``, ``max_e_over_e36``, ``max_edot_over_e37``; None where not reached).
    """

    out = []
    for label, run in runs:
        for r in run.reaching(floor=run.metrics.band):
            if r["applicable"]:
                lay = r["layer"]
                out.append({"run": label, "loop": r["loop"], "reached": r["reached"],
                            "t_r": r["t_r"], "D": lay["D"], "delta": lay["delta"],
                            **{k: lay.get(k) for k in (
                                "invariant", "max_s_over_delta", "first_exit", "e36_holds",
                                "e37_holds", "max_e_over_e36", "max_edot_over_e37")}})
    return out


def reaching_check(sc: list[dict], *, label: Callable[[dict], str] | None = None
                   ) -> tuple[str, str]:
    """Theorem 1's (30)-(34) for the self-consistent layers: every loop enters its layer.

    Parameters
    ----------
    sc : list of dict
        From :func:`self_consistent_loops`.
    label : callable, optional
        Names a loop in the evidence (default ``"RUN loop N"``).

    Returns
    -------
    verdict : str
        ``"holds"`` or ``"refuted"`` (a loop never enters).
    note : str
        The evidence sentence.
    """
    label = label or (lambda r: f"{r['run']} loop {r['loop']}")
    ok = all(r["reached"] for r in sc)
    verdict = "holds" if ok else "refuted"
    loops = ", ".join(f"{label(r)}: " + (f"{_fmt(r['t_r'])} s (delta {_fmt(r['delta'], 3)})"
                                         if r["reached"] else "never")
                      for r in sc)
    return verdict, (f"{NOTE_HEAD}: {verdict}, reached on {sum(r['reached'] for r in sc)}/"
                     f"{len(sc)} loops ({loops})")


def layer_checks(sc: list[dict]) -> tuple[str, str]:
    """(33)-(37) after t_r for the self-consistent layers: invariance, then (36)-(37).

    Parameters
    ----------
    sc : list of dict
        From :func:`self_consistent_loops`.

    Returns
    -------
    verdict : str
        ``"holds"`` if every loop enters its layer, stays in it after t_r, and keeps |e|
        within (36) and |e'| within (37) once |e| is inside (36); else ``"refuted"``. A loop
        whose |e| never enters (36) in the run is counted apart, not as a violation.
    note : str
        The evidence sentence, naming each loop that leaves its layer and when.
    """
    reached = [r for r in sc if r["reached"]]
    inside = [r for r in reached if r["invariant"]]
    e_in = [r for r in reached if r["e36_holds"] is not None]
    e_ok = [r for r in e_in if r["e36_holds"] and r["e37_holds"]]
    ok = len(reached) == len(sc) and len(inside) == len(reached) and len(e_ok) == len(e_in)

    def worst(key: str):
        return max((r[key] for r in reached if r[key] is not None), default=None)

    note = (f"{NOTE_HEAD}: {'holds' if ok else 'refuted'}, entered on {len(reached)}/{len(sc)} "
            f"loops, invariant after t_r on {len(inside)}/{len(reached)} (max |s|/delta = "
            f"{_fmt(worst('max_s_over_delta'), 4)}), (36)-(37) once |e| is inside (36) on "
            f"{len(e_ok)}/{len(e_in)} (max |e|/(36) = {_fmt(worst('max_e_over_e36'), 3)}, "
            f"|e'|/(37) = {_fmt(worst('max_edot_over_e37'), 3)})")
    bad = [f"{r['run']} loop {r['loop']} leaves it at t = {_fmt(r['first_exit'])} s"
           for r in reached if not r["invariant"]]
    if bad:
        note += " -- " + ", ".join(bad)
    return ("holds" if ok else "refuted"), note

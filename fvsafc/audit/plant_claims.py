"""The claims of the paper that concern one plant, judged on a user's plant and gains.

``fvsafc verify FILE`` evaluates the claims ledger on the plant of an experiment file. The
claims that hold for any plant of class (1) (the derivation (15) <=> (22), Lemma 2 as a
statement, Remark 1, the layers (36)-(37) as statements) keep their judges of
:mod:`fvsafc.audit.analytic_claims`; the claims the paper makes about *its* gains and runs are
judged here on the subject's gains and runs instead:

- ``layers.33-35`` -- s s' < 0 outside the layer: the normalised-gain certificate (any plant)
  and the state-space faces at the subject's loops' gains and observed D;

- ``remark2`` -- u of (15) is non-singular and continuous for the subject's gains: the
  exponent conditions of Remark 2 per loop, and the Hoelder bound
  ``|u(z + h) - u(z)| <= C |h|^r`` property-tested at the loop's gains;
- ``lemma1`` -- at each loop's initial ``V0 = s(0)^2/2`` the paper's (20) is an upper bound on
  the exact reaching time of the pure law only if ``V0 <= V0*``;
- ``theorem1.bounded``, ``theorem1.reaching``, ``reaching.32``, ``layers.closed-loop`` --
  the closed-loop runs of the subject over the profile's seeds, with the analyses of
  :mod:`fvsafc.audit.traces` (sup |Delta| over the second half of the run for (33)-(34)),
  with the self-consistent layer's verdict beside the tail-based one in ``theorem1.reaching``
  and ``layers.closed-loop`` (:mod:`fvsafc.audit.self_consistent`);
- ``sim.chattering`` -- FVSAFC against the sgn law on the same plant.

The numbers the paper reports for its own examples (RMS (38), Table 1, Fig. 5c, the overlap
time) have no counterpart on another plant and are not judged.
"""

from __future__ import annotations

import math

import numpy as np

from fvsafc.audit import chattering, settling_time, traces
from fvsafc.audit.analytic_claims import layers_outside_outcome, remark3_outcome
from fvsafc.audit.evidence import ClaimContext, ClaimSpec, Outcome
from fvsafc.audit.properties import check_holder, holder_exponent
from fvsafc.audit.self_consistent import layer_checks, reaching_check, self_consistent_loops
from fvsafc.audit.strategies import finite_floats, fmt_num, st
from fvsafc.common.formatting import fmt
from fvsafc.simulation.reaching import fixed_point_note
from fvsafc.theory import bounds

__all__ = ["plant_claims", "PLANT_INDEPENDENT"]

#: Claims whose judges do not depend on the plant (kept as they are for any subject).
PLANT_INDEPENDENT = ("surface.2", "law.15-22", "lemma2", "remark1", "layers.36-37")

_T = "pytest tests/test_properties.py -k "


def _label(subject) -> str:
    return subject.name


def _tail(subject) -> float:
    """Start of the window of sup |Delta| for (33)-(34): the second half of the run."""
    return 0.5 * float(subject.run.get("t_final", 10.0))


def _runs(ctx: ClaimContext, subject):
    return [(seed, *traces.subject_run(subject, seed)) for seed in ctx.profile.seeds]


def judge_remark2(ctx: ClaimContext, subject) -> Outcome:
    """Remark 2 on the subject's gains: (15) has no singularity and is Hoelder continuous.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        ``holds`` when every loop has r = min(1, mu1 - 1, 2 - mu2, omega2) > 0 and the
        property check finds no violation of the bound; ``refuted`` otherwise.
    """
    rows, checks = [], []
    near = st.one_of(st.just(0.0), finite_floats(-1e-3, 1e-3), finite_floats(-1.0, 1.0))
    step = st.one_of(finite_floats(-1.0, 1.0), finite_floats(-1e-6, 1e-6), st.just(0.0))
    for i, params in enumerate(subject.paper_gains):
        g = (params.surface.sigma1, params.surface.sigma2, params.surface.mu1,
             params.surface.mu2, params.reaching.k1, params.reaching.k2,
             params.reaching.omega1, params.reaching.omega2)
        r = holder_exponent(g)
        strategy = st.tuples(st.just(g), st.tuples(near, near, near),
                             st.tuples(step, step, step))
        res = ctx.prop(f"{_label(subject)} loop {i + 1}: |u(z+h) - u(z)| <= C |h|^r",
                       strategy, check_holder)
        checks.append(res.as_dict())
        rows.append({"loop": i + 1, "holder_exponent": r, "mu1": g[2], "mu2": g[3],
                     "omega2": g[7], "conditions": bool(r > 0), "property_ok": res.holds})
    ok = all(r["conditions"] and r["property_ok"] for r in rows)
    evidence = (f"{_label(subject)}: Hoelder exponent r = min(1, mu1 - 1, 2 - mu2, omega2) = "
                + ", ".join(f"{fmt_num(r['holder_exponent'], 3)} (loop {r['loop']})"
                            for r in rows)
                + f"; the bound C |h|^r checked on {sum(c['n_cases'] for c in checks)} sampled "
                  f"points per the profile")
    if ok:
        return Outcome("holds", evidence, len(rows), ours={"loops": rows}, checks=checks)
    bad = next(r for r in rows if not (r["conditions"] and r["property_ok"]))
    return Outcome("refuted", evidence, len(rows), counterexample=bad, ours={"loops": rows},
                   checks=checks)


def judge_remark3(ctx: ClaimContext, subject) -> Outcome:
    """Remark 3 on the subject: larger k1, k2 give a smaller layer delta and a larger input.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        As :func:`fvsafc.audit.analytic_claims.remark3_outcome`, the gain scan run on the
        subject's own plant and gains.
    """
    return remark3_outcome(ctx, _label(subject), lambda scale: traces.subject_run(
        subject, ctx.profile.seeds[0], gain_scale=scale), tail_start=_tail(subject))


def judge_lemma1(ctx: ClaimContext, subject) -> Outcome:
    """Lemma 1 at the subject's initial surface values: is (20) an upper bound there?

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        ``holds`` when every loop's V0 is at most V0* (where (20) is still an upper bound)
        and the exact T(V0) agrees with a simulation of the pure law; ``refuted`` with the
        loop where (20) lies below the exact time.
    """
    _, run, ctrls = _runs(ctx, subject)[0]
    rows = []
    for i, c in enumerate(ctrls):
        k1, k2, w1, w2 = c.reaching_params
        s0 = float(run.s[0, i])
        V0 = 0.5 * s0 ** 2
        b = bounds.reaching_betas(k1, k2, w1, w2)
        T = float(bounds.settling_time(V0, *b))
        P = float(bounds.settling_time_paper(V0, *b)) if b[2] > 1 else math.inf
        Vs = float(bounds.crossover_V0(*b)) if b[2] > 1 else math.nan
        simulated = float(settling_time.simulate_reaching(s0, k1, k2, w1, w2))
        rows.append({"loop": i + 1, "s0": s0, "V0": V0, "exact": T, "paper_20": P,
                     "crossover_V0": Vs, "simulated_pure_law": simulated,
                     "paper_is_bound": bool(P >= T),
                     "exact_matches_simulation": bool(abs(simulated - T) <= 1e-3 * max(T, 1e-3))})
    evidence = f"{_label(subject)}: " + "; ".join(
        f"loop {r['loop']}: s0 = {fmt_num(r['s0'], 4)}, exact T = {fmt_num(r['exact'], 4)} s, "
        f"(20) = {fmt_num(r['paper_20'], 4)} s, V0 = {fmt_num(r['V0'], 3)} vs V0* = "
        f"{fmt_num(r['crossover_V0'], 3)}, simulated pure law {fmt_num(r['simulated_pure_law'], 4)}"
        f" s" for r in rows)
    bad = [r for r in rows if not r["paper_is_bound"]]
    mismatch = [r for r in rows if not r["exact_matches_simulation"]]
    if mismatch:
        return Outcome("refuted", evidence + "; the exact T disagrees with the simulated law",
                       len(rows), counterexample=mismatch[0], ours={"loops": rows})
    if bad:
        return Outcome("refuted", evidence + "; (20) is below the exact reaching time on "
                       f"{len(bad)}/{len(rows)} loops (V0 > V0*)", len(rows),
                       counterexample=bad[0], ours={"loops": rows})
    return Outcome("holds under", evidence, len(rows), ours={"loops": rows},
                   condition="V0 <= V0* on every loop of this plant (Lemma 1's (20) is not an "
                             "upper bound above V0*: claim lemma1 of the paper's ledger)")


def judge_bounded(ctx: ClaimContext, subject) -> Outcome:
    """Theorem 1 on the subject: all closed-loop signals stay bounded over its runs.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        ``holds`` (simulation evidence) or ``refuted``.
    """
    from fvsafc.simulation.result import SimulationFailed

    rows = []
    for k in ctx.profile.seeds:
        # Run k of the subject: its scenario and weights seeds, as the evidence names them.
        seed, w_seed = subject.study_seeds(k + 1)[k]
        try:
            run, _ = traces.subject_run(subject, k)
        except SimulationFailed as exc:
            rows.append({"seed": seed, "weights_seed": w_seed, "finite": False,
                         "failure": str(exc)})
            continue
        rows.append({"seed": seed, "weights_seed": w_seed,
                     "finite": bool(np.isfinite(run.x).all()
                                                  and np.isfinite(run.u).all()),
                     "max_abs_x": float(np.abs(run.x).max()),
                     "max_abs_u": float(max(run.metrics.max_abs_u)),
                     "max_v_norm": float(run.v_norm.max()),
                     # Per loop and apart for q and q': a max over m and m/s (or over
                     # loops in m and rad) has no unit.
                     "max_abs_q_loop": [float(v) for v in np.abs(run.x[:, 0::2]).max(axis=0)],
                     "max_abs_qdot_loop": [float(v) for v in
                                           np.abs(run.x[:, 1::2]).max(axis=0)],
                     "max_abs_u_loop": [float(v) for v in run.metrics.max_abs_u]})
    ok = all(r["finite"] for r in rows)
    fine = [r for r in rows if "max_abs_x" in r]
    pairs = [(r["seed"], r["weights_seed"]) for r in rows]
    seeds = f"seeds {[p[0] for p in pairs]}" + (
        "" if all(a == b for a, b in pairs) else f", weights seeds {[p[1] for p in pairs]}")
    evidence = (f"{_label(subject)}: {len(rows)} run{'s' if len(rows) != 1 else ''} of "
                f"{fmt(subject.run.get('t_final', 10.0))} s "
                f"({seeds}): "
                + (_bounded_text(fine, subject.plant().units) if fine else "none finished")
                + ("" if ok else "; " + next(r.get("failure", "non-finite signal")
                                            for r in rows if not r["finite"])))
    if ok:
        return Outcome("holds", evidence, len(rows), ours={"runs": rows})
    return Outcome("refuted", evidence, len(rows), counterexample=next(
        r for r in rows if not r["finite"]), ours={"runs": rows})


def _bounded_text(rows: list[dict], units: tuple[str, ...]) -> str:
    """The largest |q|, |q'|, |u| and ||v|| over the runs: one figure each where the loops
    share a unit (or state none), else per loop, each in its unit (q in the unit, q' in
    unit/s, u in unit/s^2)."""
    def largest(key: str, loops) -> str:
        return fmt_num(max(max(r[key][i] for i in loops) for r in rows), 3)

    def figures(loops, unit: str) -> str:
        of = (lambda suffix: f" {unit}{suffix}") if unit else (lambda suffix: "")
        return (f"max |q| = {largest('max_abs_q_loop', loops)}{of('')}, max |q'| = "
                f"{largest('max_abs_qdot_loop', loops)}{of('/s')}, max |u| = "
                f"{largest('max_abs_u_loop', loops)}{of('/s^2')}")

    n = len(rows[0]["max_abs_u_loop"])
    v = f"max |v| = {fmt_num(max(r['max_v_norm'] for r in rows), 3)}"
    if len(set(units)) <= 1:
        return f"{figures(range(n), units[0] if units else '')}, {v}"
    return "; ".join(f"loop {i + 1} {figures([i], u)}" for i, u in enumerate(units)) + f"; {v}"


def judge_reaching(ctx: ClaimContext, subject) -> Outcome:
    """Theorem 1; (30)-(34) on the subject: each loop reaches |s| <= delta in finite time.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        ``holds`` or ``refuted`` (a loop that never enters its tail-based layer); the
        self-consistent layer's verdict beside it (:mod:`fvsafc.audit.self_consistent`).
    """
    _, run, ctrls = _runs(ctx, subject)[0]
    rows = [traces.reaching_analysis(run, ctrls, i, tail_start=_tail(subject))
            for i in range(len(ctrls))]
    sc = self_consistent_loops([(_label(subject), run)])
    sc_verdict, sc_note = reaching_check(sc, label=lambda r: f"loop {r['loop']}")
    evidence = (f"{_label(subject)}: |s| <= delta of (33)-(34) (D = sup |Delta| over the second "
                "half of the run) reached: " + ", ".join(
                    f"loop {r['loop']} " + (f"at {fmt_num(r['t_reach'], 4)} s" if r["reached"]
                                            else "never")
                    + f" (delta {fmt_num(r['delta'], 3)})" for r in rows) + f"; {sc_note}")
    ours = {"loops": rows, "self_consistent": sc, "self_consistent_verdict": sc_verdict}
    if all(r["reached"] for r in rows):
        return Outcome("holds", evidence, len(rows), ours=ours)
    return Outcome("refuted", evidence, len(rows),
                   counterexample=next(r for r in rows if not r["reached"]), ours=ours)


def judge_bound32(ctx: ClaimContext, subject) -> Outcome:
    """(31)-(32) on the subject, in N-time: theta(t_r) against the corrected Lemma 1 time.

    The check of :func:`fvsafc.simulation.reaching.reaching_report`: (22) is
    ``ds/dtheta = -R(s) + Delta`` in ``theta = integral N dt``, so the corrected Lemma 1 time
    T of the pure law from |s0| to the self-consistent layer is the bound; in physical time
    ``t_r <= T / N_min`` where N_min > 0.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        ``refuted`` if theta exceeds T one sample before the entry, a loop never enters, or
        ``t_r > T / N_min``; ``holds under`` N_min > 0 when e' = 0 while reaching, and
        vacuously when |s(0)| lies in its layer on every loop; ``holds``.
    """

    _, run, ctrls = _runs(ctx, subject)[0]
    loops = [r for r in run.reaching(floor=run.metrics.band) if r["applicable"]]
    if not loops:
        return Outcome("holds under", f"{_label(subject)}: no loop uses the two-power law (15)",
                       0, condition="(32) concerns the two-power reaching law only")
    # (32) as printed, with the infima k1bar_min, k2bar_min along the reaching phase: the
    # paper ledger's test of the same claim, shown beside the N-time reading it is judged by.
    printed = [traces.reaching_analysis(run, ctrls, r["loop"] - 1, tail_start=_tail(subject))
               for r in loops]

    def reading(r: dict) -> str:
        choice = fixed_point_note(r["layer"])
        return _reading(r) + (f" ({choice})" if choice else "")

    def _reading(r: dict) -> str:
        if not r["reached"]:
            return f"loop {r['loop']}: never reaches"
        if r["inside_at_start"]:
            return f"loop {r['loop']}: t_r = 0, {r['no_bound']}"
        # Past the bound at the entry sample but not one sample before: the entry, somewhere
        # in (t_r_low, t_r], is within it; both ends are shown.
        ratio = fmt_num(r["ratio"], 4)
        if None not in (r["ratio"], r["ratio_low"]) and r["ratio"] > 1.0 >= r["ratio_low"]:
            ratio = f"{ratio}, {fmt_num(r['ratio_low'], 4)} one sample before"
        t_r = fmt_num(r["t_r"], 4)
        if r["t_bound"] is not None and r["t_r"] > r["t_bound"]:
            t_r = f"in ({fmt_num(r['t_r_low'], 4)}, {t_r}]"
        return (f"loop {r['loop']}: {fmt_num(r['theta_r'], 4)}/{fmt_num(r['T_to_delta'], 4)} = "
                f"{ratio} (t_r {t_r} s; physical bound "
                + (f"{fmt_num(r['t_bound'], 4)} s)" if r["t_bound"] is not None else
                   f"none: {r['no_bound']})"))

    evidence = f"{_label(subject)}, theta(t_r) / T(abs(s0) -> delta): " + "; ".join(
        reading(r) for r in loops) + (
        "; (32) as printed, with k1bar_min, k2bar_min: " + "; ".join(
            f"loop {p['loop']}: " + ("not exercised" if r["inside_at_start"] else
                                     "vacuous (e' = 0 while reaching makes k1bar_min = 0)"
                                     if p.get("vacuous") else
                                     f"{fmt_num(p['bound32_paper'], 4)} s" if p["reached"]
                                     else "never reaches") for p, r in zip(printed, loops))
        + " (docs/errata.md: why the N-time reading)")
    bad = [r for r in loops if not r["reached"]
           or (r["ratio_low"] is not None and r["ratio_low"] > 1.0)
           or r["bound_holds"] is False]
    if bad:
        return Outcome("refuted", evidence, len(loops), ours={"loops": loops,
                                                              "printed_32": printed},
                       counterexample={k: bad[0].get(k) for k in (
                           "loop", "s0", "t_r", "theta_r", "T_to_delta", "ratio",
                           "ratio_low", "N_min", "t_bound")})
    exercised = [r for r in loops if not r["inside_at_start"]]
    if not exercised:
        return Outcome("holds under", evidence, len(loops),
                       ours={"loops": loops, "printed_32": printed},
                       condition="vacuously: |s(0)| lies in its self-consistent layer on every "
                                 "loop (D over the whole run), so this run does not exercise "
                                 "(32)")
    if any(r["t_bound"] is None for r in exercised):
        return Outcome("holds under", evidence, len(loops),
                       ours={"loops": loops, "printed_32": printed},
                       condition="in N-time on every loop; in physical time only where "
                                 "N_min > 0 (e' = 0 while reaching makes (32) vacuous)")
    return Outcome("holds", evidence, len(loops), ours={"loops": loops, "printed_32": printed})


def judge_layers_outside(ctx: ClaimContext, subject) -> Outcome:
    """(33)-(35) on the subject: s s' < 0 outside |s| <= delta, certified at its loops' gains.

    The normalised-gain certificate holds for any plant; the state-space faces are those of
    the subject's loops with their observed D, not the paper's.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        As :func:`fvsafc.audit.analytic_claims.judge_layers_outside`.
    """
    seed = ctx.profile.seeds[0]
    return layers_outside_outcome(ctx, f"{_label(subject)}'s",
                                  [(_label(subject), *traces.subject_run(subject, seed),
                                    _tail(subject))])


def judge_layers(ctx: ClaimContext, subject) -> Outcome:
    """Theorem 1; (33)-(37) on the subject: after reaching, |s| <= delta and (36)-(37) hold.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        ``holds`` or ``refuted`` with the loop and the largest ratio to its bound (the
        tail-based D, from the first entry after the tail's start); the self-consistent
        layer's verdict beside it
        (:mod:`fvsafc.audit.self_consistent`).
    """
    _, run, ctrls = _runs(ctx, subject)[0]
    rows = [traces.layer_invariance(run, ctrls, i, t_after=_tail(subject),
                                    window=0.2 * float(subject.run.get("t_final", 10.0)))
            for i in range(len(ctrls))]
    sc = self_consistent_loops([(_label(subject), run)])
    sc_verdict, sc_note = layer_checks(sc)
    evidence = (f"{_label(subject)}, D = sup |Delta| over the second half, checked from the "
                "first entry into |s| <= delta after its start (simulate's and the report's "
                "tail layer is checked from its first entry at any time, where an entry during "
                "the transient may leave it again): ") + "; ".join(
        f"loop {r['loop']}: max |s|/delta = {fmt_num(r['s_ratio'], 3)}, |e|/(36) = "
        f"{fmt_num(r['e_ratio'], 3)}, |e'|/(37) = {fmt_num(r['edot_ratio'], 3)}"
        if math.isfinite(r["entry"]) else
        f"loop {r['loop']}: never enters |s| <= delta = {fmt_num(r['delta'], 3)}" for r in rows
    ) + f"; {sc_note}"
    ours = {"loops": rows, "self_consistent": sc, "self_consistent_verdict": sc_verdict}
    if all(r["holds_constant_D"] for r in rows):
        return Outcome("holds", evidence, len(rows), ours=ours)
    return Outcome("refuted", evidence, len(rows),
                   counterexample=next(r for r in rows if not r["holds_constant_D"]), ours=ours)


def judge_chattering(ctx: ClaimContext, subject) -> Outcome:
    """Fig. 2's claim on the subject: FVSAFC's control is chattering-free against the sgn law.

    Parameters
    ----------
    ctx : ClaimContext
    subject : Example

    Returns
    -------
    Outcome
        :func:`fvsafc.audit.chattering.chattering_verdict` over every loop, second half of the
        run: ``refuted`` when the high-frequency RMS of u exceeds 5 % of the sgn law's or u
        switches at the sampling rate over half of it, ``holds under`` (outside the bursts)
        when it switches less, else ``holds``.
    """
    seed = ctx.profile.seeds[0]
    run, ctrls = traces.subject_run(subject, seed)
    base, _ = traces.subject_run(subject, seed, "sgn")
    rows = [chattering.chattering_row(run, base, ctrls, i, t_from=_tail(subject))
            for i in range(run.u.shape[1])]
    verdict, condition, counterexample = chattering.chattering_verdict(rows)
    evidence = (f"{_label(subject)}, second half of the run, high-frequency RMS of u (u minus its "
                f"20 ms moving average), FVSAFC vs {chattering.sgn_yardstick()}: " + "; ".join(
                    f"loop {r['loop']}: {chattering.chattering_measures(r)}" for r in rows)
                + "; " + chattering.chattering_criterion())
    return Outcome(verdict, evidence, len(rows), condition=condition, ours={"loops": rows},
                   counterexample=counterexample)


def _bind(judge, subject):
    def build(ctx: ClaimContext) -> Outcome:
        return judge(ctx, subject)

    return build


def plant_claims(subject) -> tuple[ClaimSpec, ...]:
    """The claims ledger's table for one subject, in paper order.

    Parameters
    ----------
    subject : Example
        A user plant or a built-in example (:func:`fvsafc.experiments.subject.study_subject`).

    Returns
    -------
    tuple of ClaimSpec
        The plant-independent claims with their judges, and the claims above judged on the
        subject's gains and runs.
    """
    from fvsafc.audit.claims import CLAIMS

    test = "pytest tests/test_plant_study.py"
    own = {
        "theorem1.bounded": ClaimSpec("theorem1.bounded", "Theorem 1",
                                      "All closed-loop signals stay bounded",
                                      _bind(judge_bounded, subject), test),
        "theorem1.reaching": ClaimSpec("theorem1.reaching", "Theorem 1; (30)-(34)",
                                       "|s| <= delta is reached in finite time",
                                       _bind(judge_reaching, subject), test),
        "lemma1": ClaimSpec("lemma1", "Lemma 1, (16)-(20)",
                            "At this plant's V0, (20) bounds the pure law's reaching time",
                            _bind(judge_lemma1, subject), test),
        "reaching.32": ClaimSpec("reaching.32", "(31)-(32)",
                                 "The reaching time is bounded by (32), read in N-time (the "
                                 "printed (32) beside it)",
                                 _bind(judge_bound32, subject), test),
        "layers.33-35": ClaimSpec("layers.33-35", "(33)-(35)",
                                  "Outside |s| <= delta, s s' < 0 at this plant's gains",
                                  _bind(judge_layers_outside, subject), test),
        "layers.closed-loop": ClaimSpec("layers.closed-loop", "Theorem 1; (33)-(37)",
                                        "After reaching, the loop stays in |s| <= delta and "
                                        "(36)-(37)", _bind(judge_layers, subject), test),
        "remark2": ClaimSpec("remark2", "Remark 2",
                             "u of (15) is continuous and non-singular for these gains",
                             _bind(judge_remark2, subject), _T + "'singular or holder'"),
        "remark3": ClaimSpec("remark3", "Remark 3",
                             "Larger k1, k2 give a smaller layer delta and a larger control "
                             "input",
                             _bind(judge_remark3, subject), test),
        "sim.chattering": ClaimSpec("sim.chattering", "Section 3 (Fig. 2)",
                                    "The control signals are chattering-free",
                                    _bind(judge_chattering, subject), test),
    }
    out = []
    for spec in CLAIMS:
        if spec.id in own:
            out.append(own[spec.id])
        elif spec.id in PLANT_INDEPENDENT:
            out.append(spec)
    return tuple(out)

"""Judges of the analytic claims of Section 2: surface (2), (15) <=> (22), Lemmas 1-2,
Remarks 1-3 and the boundary layers (33)-(37).

Each ``judge_*`` function takes the :class:`~fvsafc.audit.evidence.ClaimContext` of a ledger
build and returns the :class:`~fvsafc.audit.evidence.Outcome`: sampled properties
(:mod:`fvsafc.audit.properties`, :mod:`fvsafc.audit.boundary_layers`,
:mod:`fvsafc.audit.settling_time`), interval certificates (:mod:`fvsafc.audit.interval`) and
the proof scripts of ``proofs/``. Where a claim concerns the paper's gains, the runs of
:func:`fvsafc.audit.traces.example_run` supply the observed bound D on |Delta|.
"""

from __future__ import annotations

import numpy as np

from fvsafc.audit import boundary_layers, interval, properties, settling_time, strategies, traces
from fvsafc.audit.evidence import ClaimContext, Outcome, interval_record
from fvsafc.audit.strategies import fmt_num

__all__ = ["judge_surface_attractor", "judge_law_closed_loop", "judge_lemma1", "judge_lemma2",
           "judge_remark1", "judge_remark2", "judge_remark3", "remark3_outcome",
           "layers_outside_outcome",
           "judge_layers_outside",
           "judge_layers_inside"]


def judge_surface_attractor(ctx: ClaimContext) -> Outcome:
    """Below (4): surface (2) has a finite-time attractor at e = 0.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` with the largest bound T_b sampled, or ``refuted``.
    """
    check = ctx.prop("on s = 0, e reaches 0 in finite time, by the bound T_b",
                     strategies.reduced_cases().map(lambda c: (c[0], 0.0, 0.0, 0.0, 0.0, c[5])),
                     boundary_layers.check_surface_attractor)
    worst = check.numbers.get("worst", {}).get("T_b", float("nan"))
    return Outcome("holds" if check.holds else "refuted",
                   f"on s = 0, e' = -sig((e + sigma1 sig(e)^mu1)/sigma2)^(1/mu2), 1/mu2 < 1: "
                   f"simulated arrival no later than the finite bound T_b on "
                   f"{check.n_cases} examples (largest T_b {fmt_num(worst, 3)} s: as mu2 -> 1 "
                   f"the attractor is only just finite-time)", check.n_cases,
                   counterexample=check.counterexample, checks=[check.as_dict()])


def judge_law_closed_loop(ctx: ClaimContext) -> Outcome:
    """(15) <=> (22): control law (15) gives the closed loop (22) of surface (2).

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``proved`` when ``proofs/control_law.py`` passes.

    Raises
    ------
    RuntimeError
        If the proof script is missing.
    """
    certs: list = []
    note = ctx.proof_note("control_law", certs)
    cert = ctx.proof("control_law")
    if cert is None:
        raise RuntimeError("proofs/control_law.py not found")
    return Outcome("proved" if cert.passed else "refuted",
                   f"{cert.summary}{note}", len(cert.steps), certificates=certs)


def judge_lemma1(ctx: ClaimContext) -> Outcome:
    """Lemma 1 (16)-(20): the settling-time bound (17)/(20).

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``refuted`` with the shrunk counterexample to (20), and the corrected T(V0) checked.
    """
    checks = [ctx.prop("simulated settling time of V' = -b1 V^a - b2 V^b equals T(V0) to 1e-6",
                       strategies.lemma1_cases(), settling_time.check_lemma1_exact),
              ctx.prop("V' <= -b1 V^a - b2 V^b (extra -gamma V) settles no later than T(V0)",
                       strategies.dominated_cases(), settling_time.check_lemma1_dominated)]
    ref = settling_time.refute_lemma1_paper(ctx.profile.search_examples)
    checks.append(ref)
    certs: list = []
    note = ctx.proof_note("lemma1", certs)
    n = sum(c.n_cases for c in checks)
    corrected = all(c.holds for c in checks[:2])
    base = (f"corrected T(V0) = int_0^V0 dV/(b1 V^a + b2 V^b): {checks[0].summary}; "
            f"dominated systems: {checks[1].summary}{note}")
    if not ref.holds:
        return Outcome("refuted", f"{ref.summary}; {base}", n,
                       counterexample=ref.counterexample, certificates=certs,
                       checks=[c.as_dict() for c in checks])
    verdict = "holds" if corrected else "refuted"
    return Outcome(verdict, f"no counterexample to (20) found; {base}", n, certificates=certs,
                   checks=[c.as_dict() for c in checks])


def judge_lemma2(ctx: ClaimContext) -> Outcome:
    """Lemma 2 (21): (sum a_i^2)^p < (sum a_i^p)^2 for positive a_i, 0 < p < 2.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds under`` (the strict form needs two nonzero a_i and p < 2) with the interval
        certificates, or ``refuted``.
    """
    check = ctx.prop("(sum a^2)^p <= (sum a^p)^2, equality iff <= 1 nonzero a_i or p = 2",
                     strategies.lemma2_cases(), properties.check_lemma2)
    mb = ctx.profile.max_boxes
    ics = [interval.certify_lemma2(n, max_boxes=mb) for n in ctx.profile.lemma2_sizes]
    strict_sizes = (2,) if ctx.profile.name == "ci" else (2, 3)
    ics += [interval.certify_lemma2(n, x_range=(0.05, 1.0), p_range=(0.05, 1.95), strict=True,
                                    max_boxes=max(mb, 30000)) for n in strict_sizes]
    contrast = interval.certify_lemma2(2, p_range=(2.0, 2.5), max_boxes=mb)
    identities = interval.lemma2_reduction_holds(3)
    certs = [interval_record(ic) for ic in ics + [contrast]]
    note = ctx.proof_note("lemma2", certs)
    ok = check.holds and all(ic.certified for ic in ics) and identities
    n_boxes = sum(ic.boxes for ic in ics)
    n_plain = len(ctx.profile.lemma2_sizes)
    cert_txt = "; ".join(f"n = {len(ic.variables)}: {ic.summary()}" for ic in ics[:n_plain])
    cert_txt += "; strict '>' away from the equality set (x in [0.05, 1], p in [0.05, 1.95]) " \
        + "; ".join(f"n = {len(ic.variables)}: {ic.summary()}" for ic in ics[n_plain:])
    evidence = (f"non-strict form: interval branch and bound on a = (1, x_2..x_n), x in [0,1], "
                f"p in [0,2] (reduction F(t a) = t^(2p) F(a), F(p=2) = 0 checked by sympy: "
                f"{identities}) -- {cert_txt}; p in [2, 2.5] gives a {contrast.summary()}; "
                f"sampled: {check.summary}{note}")
    if not ok:
        return Outcome("refuted", evidence, check.n_cases + n_boxes,
                       counterexample=check.counterexample, certificates=certs,
                       checks=[check.as_dict()])
    return Outcome("holds under", evidence, check.n_cases + n_boxes,
                   condition="at least two nonzero a_i and p < 2 for the strict '<' "
                             "(with one nonzero a_i, e.g. n = 1, or p = 2 both sides are equal); "
                             "'<=' holds for all a_i >= 0, 0 < p <= 2",
                   counterexample={"a": [1.0], "p": 1.0, "lhs": 1.0, "rhs": 1.0,
                                   "note": "equality, so the strict form fails"},
                   certificates=certs, checks=[check.as_dict()])


def judge_remark1(ctx: ClaimContext) -> Outcome:
    """Remark 1, (26)-(27): the Jacobian of (14) is (27) and grows as eps -> 0.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``proved`` (condition eps != 0) when the proof passes and the samples agree.
    """
    check = ctx.prop("(27) equals d v_i'/d v_i of (14) by finite differences; |J| grows as "
                     "|eps| halves", strategies.adaptive_cases(), properties.check_jacobian)
    certs: list = []
    note = ctx.proof_note("remark1_jacobian", certs)
    cert = ctx.proof("remark1_jacobian")
    evidence = (f"derived Jacobian of (14) equals (27) and d|J|/d|eps| < 0, so |J| -> oo as "
                f"eps -> 0 ((14) is not Lipschitz at eps = 0: no Jacobian there){note}; "
                f"sampled: {check.summary}")
    if not check.holds:
        return Outcome("refuted", evidence, check.n_cases, counterexample=check.counterexample,
                       certificates=certs, checks=[check.as_dict()])
    verdict = "proved" if cert is not None and cert.passed else "holds"
    return Outcome(verdict, evidence, check.n_cases, condition="eps != 0",
                   certificates=certs, checks=[check.as_dict()])


def judge_remark2(ctx: ClaimContext) -> Outcome:
    """Remark 2: u of (15) is continuous and has no singularity.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``proved`` when the samples agree and ``proofs/nonsingularity.py`` passes; with the
        two contrasts (classic terminal law, mu2 > 2) found and shrunk.
    """
    nons = ctx.prop("u of (15) finite on finite states (zeros included)",
                    strategies.law_cases(), properties.check_nonsingular)
    hold = ctx.prop("|u(z+h) - u(z)| <= C |h|^r, r = min(1, mu1-1, 2-mu2, omega2)",
                    strategies.holder_cases(), properties.check_holder)
    tsm = properties.find_terminal_singularity(ctx.profile.search_examples)
    mu2 = properties.find_mu2_singularity(ctx.profile.search_examples)
    certs: list = []
    note = ctx.proof_note("nonsingularity", certs)
    cert = ctx.proof("nonsingularity")
    symbolic_ok = cert is not None and cert.passed
    ok = nons.holds and hold.holds
    evidence = (f"non-singular: {nons.summary}; Hoelder: {hold.summary}{note}; contrasts "
                f"(found and shrunk): classic terminal law {tsm.summary}; {mu2.summary}")
    checks = [c.as_dict() for c in (nons, hold, tsm, mu2)]
    verdict = ("proved" if symbolic_ok else "holds") if ok else "refuted"
    return Outcome(verdict, evidence, nons.n_cases + hold.n_cases,
                   counterexample=None if ok else (nons.counterexample or hold.counterexample),
                   certificates=certs, checks=checks)


def judge_remark3(ctx: ClaimContext) -> Outcome:
    """Remark 3: larger k1, k2 give a smaller layer delta and a larger control input.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` when delta is monotone on samples and on Example 2 with the gains scaled by
        0.5/1/2, and max |u| grows with them.
    """
    return remark3_outcome(ctx, "Example 2", lambda scale: traces.example_run(
        "example2", "nominal", ctx.profile.seeds[0], scale), tail_start=5.0)


def remark3_outcome(ctx: ClaimContext, label: str, run_scaled, *, tail_start: float) -> Outcome:
    """Remark 3's verdict: the property check of (33)-(34) and a gain scan of one subject.

    Parameters
    ----------
    ctx : ClaimContext
    label : str
        The subject, as the evidence names it.
    run_scaled : callable
        ``gain_scale -> (SimResult, controllers)``: the subject's run with k1, k2 scaled.
    tail_start : float
        Start of the window of sup |Delta| of the layer delta (s).

    Returns
    -------
    Outcome
        ``holds`` when delta is monotone on samples and over the scan 0.5/1/2, and max |u|
        grows with the gains.
    """
    check = ctx.prop("delta of (33)-(34) does not grow with k1 or k2, falls when both grow; "
                     "delta_sharp <= delta", strategies.layer_cases(),
                     boundary_layers.check_layer_monotone)
    rows = []
    for scale in (0.5, 1.0, 2.0):
        run, ctrls = run_scaled(scale)
        deltas = [traces.reaching_analysis(run, ctrls, i, tail_start=tail_start)["delta"]
                  for i in range(len(ctrls))]
        rows.append({"gain_scale": scale, "max_abs_u": list(run.metrics.max_abs_u),
                     "delta": deltas})
    n = len(rows[0]["delta"])
    mono_u = all(rows[j]["max_abs_u"][i] < rows[j + 1]["max_abs_u"][i]
                 for j in range(len(rows) - 1) for i in range(n))
    mono_d = all(rows[j]["delta"][i] > rows[j + 1]["delta"][i]
                 for j in range(len(rows) - 1) for i in range(n))
    evidence = (f"{check.summary}; {label} with k1, k2 scaled by 0.5/1/2: max |u| = "
                + "; ".join(", ".join(fmt_num(u, 4) for u in r["max_abs_u"]) for r in rows)
                + " and delta (observed D) = "
                + "; ".join(", ".join(fmt_num(d, 3) for d in r["delta"]) for r in rows))
    ok = check.holds and mono_u and mono_d
    return Outcome("holds" if ok else "refuted", evidence, check.n_cases + len(rows),
                   ours={"gain_scan": rows}, counterexample=check.counterexample,
                   checks=[check.as_dict()])


def judge_layers_outside(ctx: ClaimContext) -> Outcome:
    """(33)-(35): s s' < 0 outside |s| <= delta = min(delta1, delta2) for |Delta| <= D.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds under`` e' != 0, with the interval certificates over the normalised gains and
        the paper's four loops, and the e' = 0 counterexample face.
    """
    runs = [(name, *traces.example_run(name, "nominal", ctx.profile.seeds[0]), 5.0)
            for name in ("example1", "example2")]
    return layers_outside_outcome(ctx, "the paper's", runs)


#: Least half-width of the state box of the (33)-(35) certificate, in |e'| and |s|.
STATE_BOX = 10.0


def state_box(run, loop: int) -> tuple[float, float]:
    """Half-widths (E, S) in |e'| and |s| of the (33)-(35) certificate's box for one loop.

    The box holds the run's own states with a tenth to spare (a plant in mm reaches |e'| of
    50), and never less than :data:`STATE_BOX`.

    Parameters
    ----------
    run : SimResult
    loop : int
        Loop index, from 0.

    Returns
    -------
    tuple of float
    """
    return (max(STATE_BOX, 1.1 * float(np.max(np.abs(run.edot[:, loop])))),
            max(STATE_BOX, 1.1 * float(np.max(np.abs(run.s[:, loop])))))


def layers_outside_outcome(ctx: ClaimContext, whose: str, runs) -> Outcome:
    """(33)-(35) with the normalised-gain certificate and the state-space faces of ``runs``.

    Parameters
    ----------
    ctx : ClaimContext
    whose : str
        Whose loops the faces are, for the evidence ("the paper's", a plant's name).
    runs : list of (str, SimResult, list of LoopController, float)
        The runs whose loops' gains and observed D = sup |Delta| (from the time given, the
        start of the run's second half) are certified.

    Returns
    -------
    Outcome
        As :func:`judge_layers_outside`, on those loops.
    """
    check = ctx.prop("s s' < 0 by (22) for |s| > delta_sharp, every |Delta| <= D, e' != 0",
                     strategies.layer_cases(), boundary_layers.check_layer_outside)
    reduction = interval.boundary_layer_reduction_holds()
    ic = interval.certify_boundary_layer(max_boxes=ctx.profile.max_boxes)
    certs = [interval_record(ic)]
    faces = []
    for name, run, ctrls, tail_start in runs:
        for i, c in enumerate(ctrls):
            D = traces.reaching_analysis(run, ctrls, i, tail_start=tail_start)["D"]
            edot_max, s_max = state_box(run, i)
            res = interval.certify_layer_state_space(traces.loop_gains(c), D,
                                                     edot_max=edot_max, s_max=s_max,
                                                     max_boxes=ctx.profile.max_boxes)
            for q in res["quadrants"]:
                certs.append(interval_record(q))
            certs.append(interval_record(res["edot_zero"]))
            faces.append({"example": name, "loop": i + 1, "D": D, "delta": res["delta"],
                          "edot_max": edot_max, "s_max": s_max,
                          "quadrants_certified": all(q.certified for q in res["quadrants"]),
                          "quadrant_boxes": sum(q.boxes for q in res["quadrants"]),
                          "edot_zero_counterexample": res["edot_zero"].counterexample})
    note = ctx.proof_note("boundary_layers", certs)
    n_boxes = ic.boxes + sum(f["quadrant_boxes"] for f in faces)
    ok = check.holds and reduction and ic.certified and all(f["quadrants_certified"]
                                                            for f in faces)
    face = faces[0]["edot_zero_counterexample"]

    def named(f: dict) -> str:
        return f"{f['example']} " if len(runs) > 1 else ""

    box = ("E = S = 10" if all(f["edot_max"] == f["s_max"] == STATE_BOX for f in faces) else
           "E, S = 1.1 max |e'|, |s| of the run, at least 10: " + ", ".join(
               f"{named(f)}loop {f['loop']} {fmt_num(f['edot_max'], 3)}, "
               f"{fmt_num(f['s_max'], 3)}" for f in faces))
    evidence = (f"normalised margin g = k1 r^w1/D + k2 r^w2/D - 1 > 0 for r >= delta "
                f"(reduction checked by sympy: {reduction}): {ic.summary()} over omega1 in "
                f"[1,3], omega2 in [0,1], |ln(delta2/delta1)| <= 50; {whose} {len(faces)} "
                f"loop{'s' if len(faces) != 1 else ''} (D observed): s s' < 0 certified for "
                f"1e-3 <= |e'| <= E, delta (1 + 1e-3) <= |s| <= S ({box}) in "
                f"{sum(f['quadrant_boxes'] for f in faces)} boxes; on e' = 0 the enclosure of "
                f"s s' is [0, 0] (counterexample box); sampled: {check.summary}{note}")
    if not ok:
        return Outcome("refuted", evidence, check.n_cases + n_boxes,
                       counterexample=check.counterexample, certificates=certs,
                       checks=[check.as_dict()], ours={"loops": faces})
    return Outcome("holds under", evidence, check.n_cases + n_boxes,
                   condition="e' != 0: by (22) s' = 0 wherever e' = 0, whatever s, so s s' < 0 "
                             "fails there (the reaching argument has no decrease on e' = 0)",
                   counterexample={"edot": 0.0, "box": face, "s_sdot": 0.0},
                   certificates=certs, checks=[check.as_dict()], ours={"loops": faces})


def judge_layers_inside(ctx: ClaimContext) -> Outcome:
    """(35)-(37): inside |s| <= delta, |e| and |e'| converge into (36) and (37).

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` on the sampled reduced dynamics, or ``refuted``.
    """
    check = ctx.prop("inside |s| <= delta: e e' < 0 beyond e_sharp, |e| reaches e_sharp <= (36) "
                     "by T_b, |e| <= (36) gives |e'| <= (37)", strategies.reduced_cases(),
                     boundary_layers.check_reduced_dynamics)
    return Outcome("holds" if check.holds else "refuted",
                   f"reduced dynamics e' from (2) with s(t) = theta delta cos(nu t + phase), "
                   f"|theta| <= 1, simulated: {check.summary}", check.n_cases,
                   counterexample=check.counterexample, checks=[check.as_dict()])

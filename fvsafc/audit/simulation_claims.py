"""Judges of the claims made on closed-loop runs: Theorem 1 (boundedness, reaching, weights),
the reaching-time bound (32), the layers after reaching, and the simulation results of
Section 3 (Figs. 2-5, (38), Table 1), ours beside the paper's numbers.

Each ``judge_*`` function takes the :class:`~fvsafc.audit.evidence.ClaimContext` of a ledger
build and returns the :class:`~fvsafc.audit.evidence.Outcome`; the runs are those of
:func:`fvsafc.audit.traces.example_run` and the analyses those of :mod:`fvsafc.audit.traces`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fvsafc.audit import chattering, settling_time, traces
from fvsafc.audit.evidence import ClaimContext, Outcome
from fvsafc.audit.self_consistent import layer_checks, reaching_check, self_consistent_loops
from fvsafc.audit.strategies import fmt_num
from fvsafc.common.formatting import fmt
from fvsafc.simulation.metrics import max_abs
from fvsafc.simulation.reaching import fixed_point_note
from fvsafc.theory import bounds

__all__ = ["judge_theorem1_bounded", "judge_theorem1_reaching", "judge_theorem1_weights",
           "judge_reaching_bound32", "judge_layers_closed_loop", "judge_sim_chattering",
           "judge_sim_overlap", "judge_sim_rms", "judge_sim_table1", "judge_sim_example2_surface"]


def _fmt(x, digits: int = 4, **kw) -> str:
    """Evidence numbers: a missing value reads n/a."""
    return fmt(x, digits, none="n/a", **kw)


def _runs(ctx: ClaimContext):
    """The closed-loop runs of the boundedness claim: (label, run, controllers)."""
    out = []
    for seed in ctx.profile.seeds:
        for variant in ("nominal", "varying", "step"):
            run, ctrls = traces.example_run("example1", variant, seed)
            out.append((f"example1-{variant} seed {seed}", run, ctrls))
        run, ctrls = traces.example_run("example2", "nominal", seed)
        out.append((f"example2 seed {seed}", run, ctrls))
    return out


def judge_theorem1_bounded(ctx: ClaimContext) -> Outcome:
    """Theorem 1: all closed-loop signals stay bounded.

    Parameters
    ----------
    ctx : ClaimContext
        With ``profile.batch`` > 0, also a batch of perturbed initial states and weights.

    Returns
    -------
    Outcome
        ``holds`` (simulation evidence only) or ``refuted``.
    """
    rows = []
    for label, run, _ in _runs(ctx):
        rows.append({"run": label, "max_abs_x": float(np.max(max_abs(run.x))),
                     "max_abs_u": float(max(run.metrics.max_abs_u)),
                     "max_v_norm": float(run.v_norm.max()),
                     "finite": bool(np.isfinite(run.x).all() and np.isfinite(run.u).all())})
    n = len(rows)
    batch_note = ""
    if ctx.profile.batch:
        from fvsafc.examples.paper import get_example
        from fvsafc.simulation.simulator import simulate_batch

        rng = np.random.default_rng(0)
        diverged = total = 0
        for name in ("example1", "example2"):
            plant, ctrls = get_example(name)
            B = ctx.profile.batch
            x0 = np.array(plant.x0) + rng.uniform(-0.2, 0.2, (B, plant.n_states))
            w = rng.uniform(0, 1, (B, plant.n_loops, 2, ctrls[0].basis_f.n_rules))
            # Diverged cases are counted from the result's flags: no exception is relied on.
            res = simulate_batch(plant, ctrls, x0, w, 10.0)
            diverged += int((~res.success).sum())  # any failed run is not bounded
            total += B
        n += total
        batch_note = f"; perturbed x0 (+-0.2) and weights: {total - diverged}/{total} bounded"
        rows.append({"batch": total, "diverged": diverged})
    ok = all(r.get("finite", True) for r in rows) and all(r.get("diverged", 0) == 0 for r in rows)
    worst_x = max(r["max_abs_x"] for r in rows if "max_abs_x" in r)
    worst_u = max(r["max_abs_u"] for r in rows if "max_abs_u" in r)
    worst_v = max(r["max_v_norm"] for r in rows if "max_v_norm" in r)
    evidence = (f"{n} runs of 10 s (Examples 1 nominal/varying/step, 2; seeds "
                f"{list(ctx.profile.seeds)}) stay bounded: max |x| = {fmt_num(worst_x, 3)}, "
                f"max |u| = {fmt_num(worst_u, 3)}, max |v| = {fmt_num(worst_v, 3)}{batch_note}. "
                "Simulation evidence only: the proof's V1' < 0 holds only while |eps| > |eps*|")
    return Outcome("holds" if ok else "refuted", evidence, n, ours={"runs": rows})


def judge_theorem1_reaching(ctx: ClaimContext) -> Outcome:
    """Theorem 1; (30)-(34): |s| <= delta is reached in finite time.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` when every loop of Examples 1 and 2 reaches its tail-based layer (the
        paper's reading), else ``refuted``; ``ours["self_consistent"]`` and
        ``ours["self_consistent_verdict"]`` give the same check for the self-consistent layer
        (:mod:`fvsafc.audit.self_consistent`), named in the evidence beside it.
    """
    rows, runs = [], []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", ctx.profile.seeds[0])
        runs.append((name, run))
        for i in range(len(ctrls)):
            ra = traces.reaching_analysis(run, ctrls, i)
            rows.append({"example": name, **ra})
    reached = all(r["reached"] for r in rows)
    times = ", ".join(f"{r['example'][-1]}.{r['loop']}: {_fmt(r['t_reach'])} s "
                      f"(delta {_fmt(r['delta'], 3)})" for r in rows)
    sc = self_consistent_loops(runs)
    sc_verdict, sc_note = reaching_check(sc, label=lambda r: f"{r['run'][-1]}.{r['loop']}")
    evidence = (f"|s| <= delta of (33)-(34) (D = sup |Delta| over t >= 5 s) is reached on "
                f"{sum(r['reached'] for r in rows)}/{len(rows)} loops (example.loop: {times}); "
                f"{sc_note}; the time bound (32) itself: see claim reaching.32")
    return Outcome("holds" if reached else "refuted", evidence, len(rows),
                   ours={"loops": rows, "self_consistent": sc,
                         "self_consistent_verdict": sc_verdict})


def judge_reaching_bound32(ctx: ClaimContext) -> Outcome:
    """(31)-(32): the reaching time is bounded by (32) with k1bar_min, k2bar_min.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``refuted`` if the pure law from a loop's s0 beats (32), or (N-time check,
        :func:`_judge_theta_time`) if a loop's theta(t_r) exceeds the corrected Lemma 1 time
        to its self-consistent layer or t_r > T / N_min; ``holds under`` N_min > 0 when e' = 0
        while reaching; else ``holds``.
    """
    rows, pure = [], []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", ctx.profile.seeds[0])
        for i, c in enumerate(ctrls):
            ra = traces.reaching_analysis(run, ctrls, i)
            rows.append({"example": name, **ra})
            # The pure reaching law from the same s0 (k1bar = k1, k2bar = k2: N = 1, Delta = 0).
            k1, k2, w1, w2 = c.reaching_params
            s0 = ra["s0"]
            b = bounds.reaching_betas(k1, k2, w1, w2)
            V0 = 0.5 * s0 ** 2
            t_sim = settling_time.simulate_reaching(s0, k1, k2, w1, w2)
            P = float(bounds.settling_time_paper(V0, *b))
            pure.append({"example": name, "loop": i + 1, "s0": s0, "V0": V0, "simulated": t_sim,
                         "paper_32": P, "crossover_V0": float(bounds.crossover_V0(*b)),
                         "bound_holds": bool(t_sim <= P)})
    vacuous = [r for r in rows if r["vacuous"]]
    crossing = [r for r in rows if r["edot_sign_changes"]]
    negative = [r for r in rows if not r["edot_sign_changes"] and r["k1bar_min"] <= 0]
    broken = [p for p in pure if not p["bound_holds"]]
    parts = [f"closed loop: (32) is infinite on {len(vacuous)}/{len(rows)} loops -- e' changes "
             f"sign before reaching on {len(crossing)} (so k1bar_min = k2bar_min = 0 there)"]
    if negative:
        parts.append(f"k1bar < 0 on {len(negative)} (min "
                     f"{fmt_num(min(r['k1bar_min'] for r in negative), 3)}: the condition of "
                     "(30) fails)")
    parts.append("with the sampled minima instead, (32) as printed gives "
                 + ", ".join(f"{_fmt(r['bound32_paper_sampled'], inf='inf')} s vs t_r "
                             f"{_fmt(r['t_reach'])} s"
                             for r in rows))
    if broken:
        p = broken[0]
        ce = {**p, "note": "pure reaching law s' = -k1 sig(s)^w1 - k2 sig(s)^w2 of the loop"}
        parts.append(f"pure law from the loops' s0: (32) < simulated reaching time on "
                     f"{len(broken)}/{len(pure)} loops")
        return Outcome("refuted", "; ".join(parts), len(rows) + len(pure), counterexample=ce,
                       ours={"closed_loop": rows, "pure_law": pure})
    parts.append(f"pure law from the loops' s0: (32) >= simulated time on all {len(pure)} "
                 f"(V0 below V0*); it fails above V0* (claim lemma1)")
    return _judge_theta_time(ctx, parts, {"closed_loop": rows, "pure_law": pure},
                             len(rows) + len(pure))


#: User plants (experiment files of the repository) that claim (32) is also judged on.
USER_PLANTS = ("analysis/experiments/pendulum_falsify.toml",)


def _user_plant_runs() -> list[tuple[str, object]]:
    """(name, run) of each file of :data:`USER_PLANTS` present (its first case, traced)."""
    from pathlib import Path

    from fvsafc.experiments.build import simulate_config
    from fvsafc.experiments.schema import load_experiment

    root = Path(__file__).resolve().parents[2]
    out = []
    for rel in USER_PLANTS:
        if (root / rel).exists():    # an installed package has no analysis folder
            exp = load_experiment(root / rel)
            case = next(exp.cases(limit=1))
            out.append((exp.name, simulate_config(exp.resolve(case.params, case.seed))))
    return out


def _judge_theta_time(ctx: ClaimContext, parts: list[str], ours: dict, n: int) -> Outcome:
    """The verdict of (32) from the N-time check (:mod:`fvsafc.simulation.reaching`).

    (22) is ``ds/dtheta = -R(s) + Delta`` in ``theta = integral N dt``, so the corrected
    Lemma 1 time T of the pure law from |s0| to the self-consistent layer is the finite bound
    the argument of (30)-(32) gives; in physical time ``t_r <= T / N_min`` where N_min > 0.
    Refuted if theta at the last sample before the entry already exceeds T, or t_r > T / N_min.
    Judged on Examples 1 and 2 and on the user plants of :data:`USER_PLANTS`.
    """

    def _label(r: dict) -> str:   # "1.2" for Example 1 loop 2, "name.1" for a user plant
        name = r["example"]
        return f"{name[-1] if name.startswith('example') else name}.{r['loop']}"

    loops = []
    for name, run in [(name, traces.example_run(name, "nominal", ctx.profile.seeds[0])[0])
                      for name in ("example1", "example2")] + _user_plant_runs():
        for r in run.reaching(floor=run.metrics.band):
            loops.append({"example": name, **r})
    ours = {**ours, "theta_time": loops}
    two_power = [r for r in loops if r["applicable"]]
    unreached = [r for r in two_power if not r["reached"]]
    slow = [r for r in two_power if r["reached"] and r["ratio_low"] is not None
            and r["ratio_low"] > 1.0]
    phys = [r for r in two_power if r["reached"] and r["bound_holds"] is False]
    no_bound = [r for r in two_power if r["reached"] and r["t_bound"] is None]
    parts.append("in N-time theta = int N dt (22): theta(t_r) / T(|s0| -> delta) = " + ", ".join(
        f"{_label(r)}: {_fmt(r['theta_r'], 4)}/{_fmt(r['T_to_delta'], 4)} = "
        f"{_fmt(r['ratio'], 4)} (t_r {_fmt(r['t_r'])} s, delta {_fmt(r['layer']['delta'], 3)}"
        + (f"; {fixed_point_note(r['layer'])})" if fixed_point_note(r["layer"]) else ")")
        for r in two_power if r["reached"]))
    parts.append("physical bound T / N_min: " + ", ".join(
        f"{_label(r)}: "
        + (f"{_fmt(r['t_bound'])} s >= t_r" if r["bound_holds"] else
           f"{_fmt(r['t_bound'])} s < t_r" if r["t_bound"] is not None else r["no_bound"])
        for r in two_power if r["reached"]))
    bad = unreached + slow + phys
    if bad:
        worst = max(slow, key=lambda r: r["ratio_low"]) if slow else bad[0]
        what = (f"theta(t_r) exceeds the corrected Lemma 1 time on {len(slow)} loop(s) "
                f"(worst {worst['example']} loop {worst['loop']}: ratio "
                f"{_fmt(worst['ratio'], 4)}, already {_fmt(worst['ratio_low'], 4)} one sample "
                "before the entry): the estimation error Delta slows reaching beyond the pure "
                "law's time, and (32)'s own k1bar = k1 - Delta sgn(s)/|s|^w1 is <= 0 at "
                "|s| = delta(D) <= delta1 when |Delta| = D") if slow else (
            f"{len(unreached)} loop(s) never enter their layer; t_r > T / N_min on "
            f"{len(phys)}")
        parts.append(what)
        return Outcome("refuted", "; ".join(parts), n + len(two_power),
                       counterexample={k: worst[k] for k in (
                           "example", "loop", "s0", "t_r", "theta_r", "T_to_delta", "ratio",
                           "ratio_low", "N_min", "t_bound")}, ours=ours)
    if no_bound:
        return Outcome("holds under", "; ".join(parts), n + len(two_power), ours=ours,
                       condition=f"in N-time on every loop; in physical time only where "
                                 f"N_min > 0: e' = 0 while reaching on {len(no_bound)}/"
                                 f"{len(two_power)} loops, where (32) is vacuous as stated")
    return Outcome("holds", "; ".join(parts), n + len(two_power), ours=ours)


def judge_theorem1_weights(ctx: ClaimContext) -> Outcome:
    """Theorem 1; (25): the weights v1, v2 converge to v1*, v2* with a fast rate.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``not reproduced`` unless the estimates of two runs from different initial weights
        close their gap tenfold.
    """
    seed = ctx.profile.seeds[0]
    run_a, _ = traces.example_run("example1", "nominal", seed)
    run_b, _ = traces.example_run("example1", "nominal", seed + 1)
    rows = []
    for i in range(2):
        sp_ = traces.estimate_spread(run_a, run_b, i)
        eps = np.abs(run_a.eps[:, i])
        sp_["mean_abs_eps_first_s"] = float(eps[run_a.t < 1.0].mean())
        sp_["mean_abs_eps_last_s"] = float(eps[run_a.t >= run_a.t[-1] - 1.0].mean())
        rows.append(sp_)
    converged = all(r["gap_end"] < 0.1 * r["gap_start"] for r in rows)
    gaps = ", ".join(f"{fmt_num(r['gap_start'], 3)} to {fmt_num(r['gap_end'], 3)}"
                     for r in rows)
    changes = ", ".join(f"{fmt_num(100 * r['v_norm_rel_change'], 2)} %" for r in rows)
    means = ", ".join(f"{fmt_num(r['mean_abs_eps_first_s'], 3)}/"
                      f"{fmt_num(r['mean_abs_eps_last_s'], 3)}" for r in rows)
    evidence = (f"Example 1, seeds {seed} and {seed + 1} (different initial weights): the gap "
                f"between their estimates fhat + ghat goes from {gaps}; |v| changes by "
                f"{changes} over 10 s; mean |eps| first/last second: {means}")
    if converged:
        return Outcome("holds", evidence, 2, ours={"loops": rows})
    return Outcome("not reproduced", evidence + ". The proof needs v* constant and only "
                   "bounds |eps| by |eps*|; no convergence of v to a common v* is seen", 2,
                   paper={"claim": "v1 -> v1*, v2 -> v2* with a fast convergence rate"},
                   ours={"loops": rows})


def judge_layers_closed_loop(ctx: ClaimContext) -> Outcome:
    """Theorem 1; (33)-(37): after reaching, the loop stays in |s| <= delta and (36)-(37).

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` with both forms of D, ``holds under`` a constant D when the trailing-window
        form leaves the layer, ``refuted`` otherwise (the tail-based D, the paper's reading);
        ``ours["self_consistent"]`` and ``ours["self_consistent_verdict"]`` give the checks
        after t_r of the self-consistent layer (:mod:`fvsafc.audit.self_consistent`), named in the
        evidence beside them.
    """
    rows, runs = [], []
    seed = ctx.profile.seeds[0]
    for name, variant in (("example1", "nominal"), ("example1", "varying"),
                          ("example1", "step"), ("example2", "nominal")):
        run, ctrls = traces.example_run(name, variant, seed)
        runs.append((f"{name}-{variant}", run))
        for i in range(2):
            rows.append({"run": f"{name}-{variant}", **traces.layer_invariance(run, ctrls, i)})
    sc = self_consistent_loops(runs)
    sc_verdict, sc_note = layer_checks(sc)
    const_ok = all(r["holds_constant_D"] for r in rows)
    w_ratio = max(r.get("window_s_ratio", 0.0) for r in rows)
    w_e = max(max(r.get("window_e_ratio", 0.0), r.get("window_edot_ratio", 0.0)) for r in rows)
    w_frac = min(r.get("window_s_fraction", 1.0) for r in rows)
    evidence = (f"{len(rows)} loop runs; with D = sup |Delta| over t >= 5 s, from entry on: max "
                f"|s|/delta = {fmt_num(max(r['s_ratio'] for r in rows), 3)}, max |e|/(36) = "
                f"{fmt_num(max(r['e_ratio'] for r in rows), 3)}, max |e'|/(37) = "
                f"{fmt_num(max(r['edot_ratio'] for r in rows), 3)}; with a 1 s trailing window "
                f"from t_r + 1 s: max |s|/delta(t) = {fmt_num(w_ratio, 4)} (inside on >= "
                f"{100 * w_frac:.2f} % of samples), max |e|/(36), |e'|/(37) = {fmt_num(w_e, 3)}"
                f"; {sc_note}")
    ours = {"loops": rows, "self_consistent": sc, "self_consistent_verdict": sc_verdict}
    if not const_ok:
        bad = next(r for r in rows if not r["holds_constant_D"])
        return Outcome("refuted", evidence, len(rows), counterexample=bad, ours=ours)
    if w_ratio <= 1.0 and w_e <= 1.0:
        return Outcome("holds", evidence, len(rows), ours=ours)
    return Outcome("holds under", evidence, len(rows), ours=ours,
                   condition=f"delta from sup |Delta| over the whole time after entry; from "
                             f"a 1 s trailing window |s| leaves delta(t) by up to a factor "
                             f"{fmt_num(w_ratio, 4)}")


def judge_sim_chattering(ctx: ClaimContext) -> Outcome:
    """Section 3, Example 1 (Fig. 2): the control signals are chattering-free.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        :func:`fvsafc.audit.chattering.chattering_verdict` on both loops of Example 1 (t >= 5 s):
        ``holds`` when FVSAFC's high-frequency RMS of u is below 5 % of the sgn law's and u
        does not switch at the sampling rate beyond its equivalent control; ``holds under``
        (outside them) when it switches in bursts.
    """
    seed = ctx.profile.seeds[0]
    rows = []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", seed)
        base, _ = traces.example_run(name, "nominal", seed, 1.0, "sgn")
        rows += [{"example": name, **chattering.chattering_row(run, base, ctrls, i, t_from=5.0)}
                 for i in range(2)]
    ex1 = [r for r in rows if r["example"] == "example1"]
    verdict, condition, counterexample = chattering.chattering_verdict(ex1)
    evidence = ("t >= 5 s, high-frequency RMS of u (u minus its 20 ms moving average), FVSAFC "
                f"vs {chattering.sgn_yardstick()} on the same plant: " + "; ".join(
                    f"{r['example'][-1]}.{r['loop']}: {chattering.chattering_measures(r)}"
                    for r in rows)
                + "; judged on Example 1 (Fig. 2); " + chattering.chattering_criterion())
    return Outcome(verdict, evidence, len(rows), condition=condition, ours={"loops": rows},
                   counterexample=counterexample,
                   paper={"claim": "control signals are chattering-free (Fig. 2)"})


def judge_sim_overlap(ctx: ClaimContext) -> Outcome:
    """Section 3, Example 1 (Fig. 2): trajectories almost overlap after about 0.4 s.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` if |e| stays within 2 % of the reference's range by 0.6 s on both loops,
        else ``not reproduced``.
    """
    run, _ = traces.example_run("example1", "nominal", ctx.profile.seeds[0])
    ours = [traces.overlap_time(run, i) for i in range(2)]
    ok = all(t <= 0.6 for t, _ in ours)
    evidence = ("time after which |e| stays within 2 % of the reference's range (loop 1, 2): "
                + ", ".join(f"{_fmt(t)} s (tol {fmt_num(tol, 3)} rad)" for t, tol in ours)
                + " vs the paper's 'about 0.4 s'; reproduced if <= 0.6 s on both loops")
    return Outcome("holds" if ok else "not reproduced", evidence, 2,
                   paper={"overlap_s": 0.4}, ours={"overlap_s": [t for t, _ in ours],
                                                  "tolerance_rad": [tol for _, tol in ours]})


def judge_sim_rms(variant: str) -> Callable[[ClaimContext], Outcome]:
    """The judge of Example 1's RMS claim (38) for one variant (Figs. 2-4).

    Parameters
    ----------
    variant : str
        ``"nominal"``, ``"varying"`` or ``"step"``.

    Returns
    -------
    callable
        ``judge(ctx) -> Outcome``: ``holds`` if the mean RMS over the profile's seeds is within
        5 % of the paper's on both loops, else ``not reproduced``.
    """
    def build(ctx: ClaimContext) -> Outcome:
        from fvsafc.examples.paper import PAPER_RMS

        paper = PAPER_RMS[variant]
        rms = np.array([traces.example_run("example1", variant, seed)[0].metrics.rms
                        for seed in ctx.profile.seeds])
        mean = rms.mean(axis=0)
        close = bool(np.all(np.abs(mean - np.array(paper)) <= 0.05 * np.array(paper)))
        evidence = (f"RMS e1, e2 = {mean[0]:.4f}, {mean[1]:.4f} rad (seeds "
                    f"{list(ctx.profile.seeds)}, eps oracle) vs the paper's {paper[0]:.4f}, "
                    f"{paper[1]:.4f}; reproduced if within 5 %")
        if variant == "step":
            from fvsafc.examples.paper import STEP_DISTURBANCE

            evidence += (f"; step +{fmt_num(STEP_DISTURBANCE[1][0], 6)} at t = "
                         f"{fmt_num(STEP_DISTURBANCE[0], 6)} s (size and time not given in the "
                         "paper)")
        return Outcome("holds" if close else "not reproduced", evidence, len(ctx.profile.seeds),
                       paper={"rms": list(paper)}, ours={"rms": mean.tolist(),
                                                         "per_seed": rms.tolist()})
    return build


def judge_sim_table1(ctx: ClaimContext) -> Outcome:
    """Section 3, Example 2, Table 1: e1, e1', e2, e2' settle within 5e-3 by 0.23 .. 0.38 s.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` if each settle time is within max(0.05 s, 20 %) of the paper's, else
        ``not reproduced``.
    """
    from fvsafc.examples.paper import DEFAULT_SPRING_K, PAPER_TABLE1

    run, _ = traces.example_run("example2", "nominal", ctx.profile.seeds[0])
    st = run.metrics.settle_time
    ours = {"e1": st["e"][0], "e1dot": st["edot"][0], "e2": st["e"][1], "e2dot": st["edot"][1]}
    ok = all(abs(ours[k] - PAPER_TABLE1[k]) <= max(0.05, 0.2 * PAPER_TABLE1[k])
             for k in PAPER_TABLE1)
    evidence = ("time to stay within 5e-3 (e1, e1', e2, e2'): ours "
                + " / ".join(_fmt(ours[k]) for k in PAPER_TABLE1) + " s vs the paper's "
                + " / ".join(fmt_num(PAPER_TABLE1[k], 6) for k in PAPER_TABLE1)
                + f" s (spring k = {fmt_num(DEFAULT_SPRING_K, 6)} N/m, not given in the paper; "
                  "reproduced if each within max(0.05 s, 20 %))")
    return Outcome("holds" if ok else "not reproduced", evidence, 4, paper=dict(PAPER_TABLE1),
                   ours=ours)


def judge_sim_example2_surface(ctx: ClaimContext) -> Outcome:
    """Section 3, Example 2 (Fig. 5c): |s| <= 5e-3 is reached by t = 0.30 s.

    Parameters
    ----------
    ctx : ClaimContext

    Returns
    -------
    Outcome
        ``holds`` if |s| settles by 0.36 s on both carts, else ``not reproduced``.
    """
    run, _ = traces.example_run("example2", "nominal", ctx.profile.seeds[0])
    ours = list(run.metrics.settle_time["s"])
    ok = all(t <= 0.36 for t in ours)
    evidence = (f"|s| stays within 5e-3 after {', '.join(_fmt(t) for t in ours)} s (carts 1, 2) "
                "vs the paper's 0.30 s; reproduced if <= 0.36 s on both")
    return Outcome("holds" if ok else "not reproduced", evidence, 2, paper={"s_settle_s": 0.30},
                   ours={"s_settle_s": ours})

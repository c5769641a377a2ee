"""Analyses of simulated closed-loop runs of Examples 1 and 2 (Section 3) against the claims of
Theorem 1, (30)-(37) and Figs. 2-5.

- :func:`example_run` -- the paper's 10 s runs, cached per process;
- :func:`reaching_analysis` -- reaching time of |s| <= delta against bound (32);
- :func:`layer_invariance` -- after reaching, |s| <= delta and |e|, |e'| within (36)-(37);
- :func:`subject_run` -- the same for any study subject over its own horizon;
- :func:`overlap_time` -- when desired and actual trajectories "almost overlap" (Fig. 2);
- :func:`estimate_spread` -- whether the weights of (14) converge to a common v* (Theorem 1).

Fig. 2's chattering claim is judged in :mod:`fvsafc.audit.chattering`. Times, RMS values and
total variations are those of :mod:`fvsafc.simulation.metrics`; what is
computed here measures something those do not (see each docstring).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from fvsafc.audit.chattering import sgn_controllers
from fvsafc.audit.properties import input_gain
from fvsafc.simulation.metrics import (
    band_settle_time,
    empirical_reaching_time,
    first_entry_time,
)
from fvsafc.theory import bounds

__all__ = ["example_run", "subject_run", "loop_gains", "reaching_analysis",
           "layer_invariance", "overlap_time", "estimate_spread"]


@lru_cache(maxsize=64)
def example_run(name: str, variant: str = "nominal", seed: int = 0, gain_scale: float = 1.0,
                baseline: str = ""):
    """One 10 s run of Example 1 or 2 (cached per process).

    Parameters
    ----------
    name : str
        ``"example1"`` or ``"example2"``.
    variant : str
        Example 1's ``"nominal"``, ``"varying"`` or ``"step"``.
    seed : int
        Run k of the subject's runs over seeds: scenario seed ``subject.seed + k`` and weights
        seed ``subject.weights_seed + k`` (:meth:`Example.study_seeds`; ``k`` and ``k`` for
        the built-in examples), so run 0 of a file is ``fvsafc simulate FILE``'s.
    gain_scale : float
        Multiplies k1 and k2 of every loop (Remark 3).
    baseline : str
        ``"sgn"`` runs the linear SMC ``u = xd'' - c e' - K sgn(s)`` of
        :func:`fvsafc.audit.chattering.sgn_controllers` instead (the chattering contrast, K
        from FVSAFC's run with the same arguments); ``""`` runs FVSAFC (15).

    Returns
    -------
    run : SimResult
    controllers : tuple of LoopController
    """
    from dataclasses import replace

    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate  # imports numba: only when a run is wanted

    plant, ctrls = get_example(name, variant=variant)
    if gain_scale != 1.0:
        ctrls = [replace(c, reaching_params=(c.reaching_params[0] * gain_scale,
                                             c.reaching_params[1] * gain_scale,
                                             *c.reaching_params[2:])) for c in ctrls]
    if baseline == "sgn":
        ctrls = sgn_controllers(example_run(name, variant, seed, gain_scale)[0], ctrls)
    elif baseline:
        raise ValueError(f"baseline must be '' or 'sgn', got {baseline!r}")
    return simulate(plant, ctrls, 10.0, seed=seed, throw=True), tuple(ctrls)


@lru_cache(maxsize=32)
def subject_run(subject, seed: int = 0, baseline: str = "", gain_scale: float = 1.0):
    """One run of a study subject over its own horizon (cached per process).

    Parameters
    ----------
    subject : Example
        A built-in example or a user plant (:func:`fvsafc.experiments.subject.study_subject`);
        its ``run`` options (horizon, period, substeps, band) apply.
    seed : int
        Run k of the subject's runs over seeds: scenario seed ``subject.seed + k`` and weights
        seed ``subject.weights_seed + k`` (:meth:`Example.study_seeds`; ``k`` and ``k`` for
        the built-in examples), so run 0 of a file is ``fvsafc simulate FILE``'s.
    gain_scale : float
        Multiplies k1 and k2 of every loop (Remark 3).
    baseline : str
        ``"sgn"``: the linear SMC ``u = xd'' - c e' - K sgn(s)`` of
        :func:`fvsafc.audit.chattering.sgn_controllers` instead of FVSAFC (15) with the
        subject's gains (the chattering contrast, K from FVSAFC's run of the same seed).

    Returns
    -------
    run : SimResult
    controllers : tuple of LoopController
    """
    from dataclasses import replace

    from fvsafc.simulation.simulator import simulate

    ctrls = subject.controllers(subject.eps_source)
    if gain_scale != 1.0:
        ctrls = [replace(c, reaching_params=(c.reaching_params[0] * gain_scale,
                                             c.reaching_params[1] * gain_scale,
                                             *c.reaching_params[2:])) for c in ctrls]
    if baseline == "sgn":
        ctrls = sgn_controllers(subject_run(subject, seed, "", gain_scale)[0], ctrls)
    elif baseline:
        raise ValueError(f"baseline must be '' or 'sgn', got {baseline!r}")
    opts = dict(subject.run)
    t_final = opts.pop("t_final", 10.0)
    scenario, weights = subject.study_seeds(seed + 1)[seed]
    return simulate(subject.plant(subject.variants[0]), ctrls, t_final, seed=scenario,
                    weights_seed=weights, throw=True, **opts), tuple(ctrls)


def loop_gains(ctrl) -> tuple[float, ...]:
    """The eight gains of (15) of a loop controller, in ``law_arguments`` order.

    Parameters
    ----------
    ctrl : LoopController

    Returns
    -------
    tuple of float
        ``(sigma1, sigma2, mu1, mu2, k1, k2, omega1, omega2)``.
    """
    return tuple(ctrl.surface_params) + tuple(ctrl.reaching_params)


def reaching_analysis(run, ctrls, loop: int, *, tail_start: float = 5.0) -> dict:
    """Reaching phase of one loop: empirical time to |s| <= delta against bound (32).

    delta is (33)-(34) with D = sup |Delta| over ``[tail_start, T]`` (Delta = -eps, the
    estimation error); unlike the run's own ``delta`` it is not floored at the settling band.
    Along [0, t_r] the gains of (30) are ``k1bar = N (k1 - Delta sgn(s)/|s|^w1)`` and
    ``k2bar = N k2`` with ``N = mu2 sigma2 |e'|^(mu2-1)``; if e' changes sign in [0, t_r],
    e' = 0 at some instant and there ``N = 0``, so the infimum of k1bar and k2bar is 0 and
    (32) is infinite.

    Parameters
    ----------
    run : SimResult
    ctrls : sequence of LoopController
    loop : int
        Loop index, from 0.
    tail_start : float
        Start of the window of sup |Delta|.

    Returns
    -------
    dict
        ``D``, ``delta``, ``reached``, ``t_reach`` and, if reached, ``s0``, ``V0``, the sign
        changes and minimum of |e'|, the sampled and true infima of k1bar, k2bar, and (32) as
        printed (``bound32_paper``) and corrected (``bound32_exact``) from both.
    """
    sigma1, sigma2, mu1, mu2, k1, k2, w1, w2 = loop_gains(ctrls[loop])
    t = run.t
    s, ed, Delta = run.s[:, loop], run.edot[:, loop], -run.eps[:, loop]
    D = float(np.abs(Delta[t >= tail_start]).max())
    delta = float(bounds.boundary_layer(D, k1, k2, w1, w2).delta)
    t_reach = float(empirical_reaching_time(t, s, delta))
    if not math.isfinite(t_reach):
        return {"loop": loop + 1, "D": D, "delta": delta, "reached": False, "t_reach": math.inf}
    kr = int(np.searchsorted(t, t_reach))
    seg = slice(0, kr + 1)
    N = input_gain(ed[seg], sigma2, mu2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kb1 = N * (k1 - Delta[seg] * np.sign(s[seg]) / np.abs(s[seg]) ** w1)
    kb2 = N * k2
    sign_changes = int(np.count_nonzero(np.sign(ed[seg][1:]) * np.sign(ed[seg][:-1]) <= 0))
    kb1_min_sampled, kb2_min_sampled = float(kb1.min()), float(kb2.min())
    # e' continuous: a sign change between samples means e' = 0, N = 0 at some instant.
    kb1_inf = 0.0 if sign_changes else kb1_min_sampled
    kb2_inf = 0.0 if sign_changes else kb2_min_sampled
    V0 = 0.5 * float(s[0]) ** 2
    out = {"loop": loop + 1, "D": D, "delta": delta, "reached": True, "t_reach": t_reach,
           "s0": float(s[0]), "V0": V0, "edot_sign_changes": sign_changes,
           "min_abs_edot": float(np.abs(ed[seg]).min()),
           "k1bar_min_sampled": kb1_min_sampled, "k2bar_min_sampled": kb2_min_sampled,
           "k1bar_min": kb1_inf, "k2bar_min": kb2_inf}

    def bound(kb1m, kb2m):
        if kb1m <= 0 or kb2m <= 0:
            return math.inf, math.inf
        b1, b2, a, b = bounds.reaching_betas(kb1m, kb2m, w1, w2)
        return (float(bounds.settling_time_paper(V0, b1, b2, a, b)),
                float(bounds.settling_time(V0, b1, b2, a, b)))

    out["bound32_paper"], out["bound32_exact"] = bound(kb1_inf, kb2_inf)
    out["bound32_paper_sampled"], out["bound32_exact_sampled"] = bound(kb1_min_sampled,
                                                                       kb2_min_sampled)
    out["vacuous"] = not math.isfinite(out["bound32_paper"])
    return out


def _trailing_max(x: np.ndarray, window: int) -> np.ndarray:
    """``max(x[k - window + 1 .. k])`` (shorter at the start)."""
    from numpy.lib.stride_tricks import sliding_window_view

    head = np.maximum.accumulate(x[:window - 1]) if window > 1 else x[:0]
    return np.concatenate([head, sliding_window_view(x, window).max(axis=1)])


def layer_invariance(run, ctrls, loop: int, *, t_after: float = 5.0,
                     window: float = 1.0) -> dict:
    """After reaching: |s| <= delta, |e| <= (36), |e'| <= (37) with delta from observed |Delta|.

    Two forms: (a) one D = sup |Delta| over ``[t_after, T]``, checked from the first entry into
    |s| <= delta after ``t_after``; (b) a trailing window: D(t) = sup |Delta| over
    ``[t - window, t]``, checked from (reaching time + window), where the reaching time is that
    of :func:`reaching_analysis`.

    Parameters
    ----------
    run : SimResult
    ctrls : sequence of LoopController
    loop : int
        Loop index, from 0.
    t_after : float
        Start of the window of form (a).
    window : float
        Length of the trailing window of form (b), seconds.

    Returns
    -------
    dict
        Layer and bounds (``D``, ``delta``, ``delta_sharp``, ``e36``, ``e37``), the entry time,
        the largest ratios to the bounds in both forms and ``holds_constant_D``.
    """
    sigma1, sigma2, mu1, mu2, k1, k2, w1, w2 = loop_gains(ctrls[loop])
    t = run.t
    s, e, ed = run.s[:, loop], run.e[:, loop], run.edot[:, loop]
    A = np.abs(run.eps[:, loop])
    ka = int(np.searchsorted(t, t_after))
    D = float(A[ka:].max())
    lay = bounds.boundary_layer(D, k1, k2, w1, w2)
    eb = bounds.error_bounds(lay.delta, sigma1, sigma2, mu1, mu2)
    entry = float(first_entry_time(t[ka:], s[ka:], lay.delta))
    out = {"loop": loop + 1, "D": D, "delta": float(lay.delta),
           "delta_sharp": float(lay.delta_sharp), "e36": float(eb.e), "e37": float(eb.edot)}
    if math.isfinite(entry):
        k0 = int(np.searchsorted(t, entry))
        out.update(entry=entry,
                   s_ratio=float(np.abs(s[k0:]).max() / lay.delta),
                   e_ratio=float(np.abs(e[k0:]).max() / eb.e),
                   edot_ratio=float(np.abs(ed[k0:]).max() / eb.edot))
    else:
        out.update(entry=math.inf, s_ratio=math.inf, e_ratio=math.inf, edot_ratio=math.inf)
    out["holds_constant_D"] = bool(math.isfinite(entry) and max(
        out["s_ratio"], out["e_ratio"], out["edot_ratio"]) <= 1.0)
    W = max(1, int(round(window / run.dt)))
    DW = _trailing_max(A, W)
    layW = bounds.boundary_layer(np.maximum(DW, 1e-300), k1, k2, w1, w2)
    ebW = bounds.error_bounds(layW.delta, sigma1, sigma2, mu1, mu2)
    t_r = reaching_analysis(run, ctrls, loop, tail_start=t_after)["t_reach"]
    m = t >= t_r + window
    if m.any():
        rs = np.abs(s[m]) / layW.delta[m]
        out.update(window=window, window_from=float(t_r + window),
                   window_s_fraction=float(np.mean(rs <= 1.0)),
                   window_s_ratio=float(rs.max()),
                   window_e_ratio=float((np.abs(e[m]) / ebW.e[m]).max()),
                   window_edot_ratio=float((np.abs(ed[m]) / ebW.edot[m]).max()))
    return out


def overlap_time(run, loop: int, *, fraction: float = 0.02) -> tuple[float, float]:
    """Time after which |e| stays within ``fraction`` of the reference's peak-to-peak range.

    The band settle time (:func:`~fvsafc.simulation.metrics.band_settle_time`) with a band
    relative to the reference, the reading of Fig. 2's "almost overlap".

    Parameters
    ----------
    run : SimResult
    loop : int
        Loop index, from 0.
    fraction : float
        Band as a fraction of ``ptp(xd)``.

    Returns
    -------
    time : float
        inf if |e| is outside the band at the end.
    tolerance : float
        The band half-width.
    """
    tol = fraction * float(np.ptp(run.xd[:, loop]))
    return float(band_settle_time(run.t, run.e[:, loop], tol)), tol


def estimate_spread(run_a, run_b, loop: int, *, head: float = 0.1, tail: float = 1.0) -> dict:
    """How far two runs from different initial weights keep their estimates fhat + ghat apart.

    If the weights of (14) converged to a common v* (Theorem 1), the gap would vanish.

    Parameters
    ----------
    run_a, run_b : SimResult
        Runs that differ only in the initial weights.
    loop : int
        Loop index, from 0.
    head, tail : float
        Lengths of the first and last windows, seconds.

    Returns
    -------
    dict
        Mean gap over the first ``head`` and the last ``tail`` seconds, their ratio, and |v| of
        run a at the start and end with its relative change.
    """
    gap = np.abs((run_a.fhat[:, loop] + run_a.ghat[:, loop])
                 - (run_b.fhat[:, loop] + run_b.ghat[:, loop]))
    t = run_a.t
    first = float(gap[t < head].mean())
    last = float(gap[t >= t[-1] - tail].mean())
    vn = run_a.v_norm[:, loop]
    return {"loop": loop + 1, "gap_start": first, "gap_end": last,
            "gap_ratio": last / first if first > 0 else math.inf,
            "v_norm_start": float(vn[0]), "v_norm_end": float(vn[-1]),
            "v_norm_rel_change": float(abs(vn[-1] - vn[0]) / vn[0])}

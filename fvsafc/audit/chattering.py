"""Fig. 2's claim that the control is chattering-free: the high-frequency content of u
against the equivalent control and against a discontinuous sliding-mode law on the same plant.

- :func:`equivalent_control`, :func:`chattering` -- u_eq along a run and the high-frequency
  content of a control signal;
- :func:`sgn_controllers` -- the yardstick: the linear SMC with ``K sgn(s)`` whose gain holds
  the sliding condition on the plant at hand (:func:`sgn_gain`);
- :func:`switching_spans`, :func:`chattering_row`, :func:`chattering_verdict` -- where u
  switches at the sampling rate, one loop's measures, and the verdict.

Total variations are those of :mod:`fvsafc.simulation.metrics`.
"""

from __future__ import annotations

import math

import numpy as np

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.formatting import fmt
from fvsafc.simulation.metrics import chattering_index, rms

__all__ = ["lumped_term", "equivalent_control", "chattering", "sgn_gain", "sgn_controllers",
           "sgn_yardstick", "switching_spans", "chattering_row", "chattering_verdict",
           "chattering_criterion", "chattering_measures", "SGN_SLOPE", "SGN_MARGIN",
           "SWITCHING_REVERSALS", "SWITCHING_OVER_PLANT", "CHATTER_RATIO", "SWITCHING_BURSTS"]

#: Slope c of the sgn law's surface ``s = e' + c e``, 1/s: a rate, the same for any plant's
#: units.
SGN_SLOPE = 10.0
#: The sgn law's K over the largest |f + g + d| along FVSAFC's run. With u = xd'' - c e' -
#: K sgn(s), s' = f + g + d - K sgn(s): the sliding condition s s' <= -eta |s| then holds with
#: eta a third of that largest |f + g + d| (where the sgn law's run stays near FVSAFC's).
SGN_MARGIN = 1.5


def lumped_term(run, loop: int) -> np.ndarray:
    """``f + g + d`` of one loop along a run, as the adaptive law (14) saw it.

    ``fhat + ghat - eps`` with eps of (9): the true ``f + g + d`` for the oracle eps, its
    reconstruction from the measured acceleration for the measured one.

    Parameters
    ----------
    run : SimResult
    loop : int
        Loop index, from 0.

    Returns
    -------
    ndarray (n_steps,)
    """
    return run.fhat[:, loop] + run.ghat[:, loop] - run.eps[:, loop]


def sgn_gain(run, loop: int) -> float:
    """K of the yardstick sgn law for one loop: :data:`SGN_MARGIN` times max |f + g + d|.

    The gain scales with the plant (its units, its uncertainty), so the high-frequency
    content of the discontinuous law, which grows with K, is that of a law which actually
    holds the sliding mode on this plant. A loop whose f + g + d vanishes along the run takes
    K = 1.

    Parameters
    ----------
    run : SimResult
        FVSAFC's run on the plant.
    loop : int
        Loop index, from 0.

    Returns
    -------
    float
    """
    top = float(np.max(np.abs(lumped_term(run, loop))))
    return SGN_MARGIN * top if math.isfinite(top) and top > 0.0 else 1.0


def sgn_controllers(run, ctrls) -> list:
    """The linear SMC ``u = xd'' - c e' - K sgn(s)`` of every loop, the chattering contrast.

    ``c`` = :data:`SGN_SLOPE`, ``K`` = :func:`sgn_gain` of FVSAFC's ``run``; each loop tracks
    its FVSAFC controller's reference.

    Parameters
    ----------
    run : SimResult
        FVSAFC's run.
    ctrls : sequence of LoopController
        FVSAFC's controllers of that run.

    Returns
    -------
    list of LoopController
    """
    from fvsafc.control.controller import linear_smc

    return [linear_smc(SGN_SLOPE, sgn_gain(run, i), c.reference, sign=True)
            for i, c in enumerate(ctrls)]


def equivalent_control(run, ctrls, loop: int) -> np.ndarray:
    """The equivalent control ``u_eq = xd'' - (f + g + d)`` along the run.

    With ``f + g + d`` of :func:`lumped_term`.

    Parameters
    ----------
    run : SimResult
    ctrls : sequence of LoopController
    loop : int
        Loop index, from 0.

    Returns
    -------
    ndarray (n_steps,)
    """
    from fvsafc.model.plant import t as t_sym

    xdd = exact_lambdify(t_sym, ctrls[loop].reference_derivatives()[2], "numpy")(run.t)
    xdd = np.broadcast_to(np.asarray(xdd, float), run.t.shape)
    return xdd - lumped_term(run, loop)


def chattering(u: np.ndarray, t: np.ndarray, *, t_from: float = 5.0,
               smooth: float = 0.02) -> dict:
    """High-frequency content of a control signal over ``[t_from, T]`` (Fig. 2's claim).

    ``hf_rms``: RMS of u minus its centred moving average over ``smooth`` seconds (what a
    20 ms low-pass would remove; unlike :func:`~fvsafc.simulation.metrics.chattering_index` it
    ignores slow variation of u); ``reversals_per_s``: sign changes of the increment
    u[k+1] - u[k] per second (at 1 ms sampling, a bang-bang switch reverses up to 1000 times a
    second); ``rms`` and ``tv_per_s``: :func:`~fvsafc.simulation.metrics.rms` of u and
    :func:`~fvsafc.simulation.metrics.chattering_index` (total variation per second) over the
    same interval.

    Parameters
    ----------
    u : ndarray (n_steps,)
        Control of one loop.
    t : ndarray (n_steps,)
        Sample times, uniform.
    t_from : float
        Start of the analysed interval.
    smooth : float
        Length of the moving average, seconds.

    Returns
    -------
    dict
        ``hf_rms``, ``rms``, ``reversals_per_s``, ``tv_per_s``.
    """
    m = t >= t_from
    x = u[m]
    dt = float(t[1] - t[0])
    w = max(3, int(round(smooth / dt)) | 1)
    avg = np.convolve(x, np.ones(w) / w, mode="valid")
    hf = x[w // 2: w // 2 + avg.size] - avg
    du = np.diff(x)
    span = float(t[m][-1] - t[m][0])
    return {"hf_rms": float(np.sqrt(np.mean(hf ** 2))), "rms": float(rms(t[m], x)),
            "reversals_per_s": float(np.count_nonzero(np.sign(du[1:]) * np.sign(du[:-1]) < 0)
                                     / span),
            "tv_per_s": float(chattering_index(t[m], x))}


#: Share of the samples in a window at which u's increment reverses, above which u switches
#: at the sampling rate there (a bang-bang law reverses at nearly every sample, a period-2
#: cycle at all of them; a smooth u at none).
SWITCHING_REVERSALS = 0.5
#: ... when u's high-frequency RMS in the window is also above this many times the equivalent
#: control's over the whole interval, the plant's own: noise passed through eps (Example 2)
#: leaves u at 0.2-3 times u_eq's, a switching cycle of the sampled law at 10^2-10^4 times.
SWITCHING_OVER_PLANT = 10.0
#: FVSAFC's high-frequency RMS of u against the sgn law's on the same plant, at most (Fig. 2).
CHATTER_RATIO = 0.05
#: Share of the interval over which u may switch for the claim to hold outside those bursts.
SWITCHING_BURSTS = 0.5


def switching_spans(u: np.ndarray, t: np.ndarray, *, t_from: float, plant_hf: float,
                    window: float = 0.02) -> tuple[float, list[tuple[float, float]]]:
    """Where a control switches at the sampling rate, beyond what the plant itself carries.

    A sample of ``[t_from, T]`` switches when, over the ``window`` around it, u's increment
    reverses at more than :data:`SWITCHING_REVERSALS` of the samples and u's high-frequency RMS
    (u minus its moving average over ``window``, as in :func:`chattering`) exceeds
    :data:`SWITCHING_OVER_PLANT` times ``plant_hf``.

    Parameters
    ----------
    u, t : ndarray (n_steps,)
        Control of one loop and its uniform sample times.
    t_from : float
        Start of the analysed interval.
    plant_hf : float
        High-frequency RMS of the equivalent control :func:`equivalent_control` over the same
        interval (:func:`chattering`).
    window : float
        Length of the windows, s.

    Returns
    -------
    fraction : float
        Share of the interval's samples that switch.
    spans : list of (float, float)
        The switching bursts (first and last sample), gaps shorter than ``window`` bridged.
    """
    m = t >= t_from
    x, tt = u[m], t[m]
    dt = float(t[1] - t[0])
    w = max(3, int(round(window / dt)))
    box = np.ones(w) / w
    hf = x - np.convolve(x, box, mode="same")
    du = np.diff(x)
    rev = np.zeros(x.size)
    rev[1:-1] = np.sign(du[1:]) * np.sign(du[:-1]) < 0
    share = np.convolve(rev, box, mode="same")
    local_hf = np.sqrt(np.convolve(hf ** 2, box, mode="same"))
    on = np.flatnonzero((share > SWITCHING_REVERSALS) & (local_hf > SWITCHING_OVER_PLANT
                                                         * plant_hf))
    spans: list[tuple[float, float]] = []
    if on.size:
        cut = np.flatnonzero(np.diff(on) > w) + 1
        for part in np.split(on, cut):
            spans.append((float(tt[part[0]]), float(tt[part[-1]])))
    return float(on.size / max(x.size, 1)), spans


def chattering_row(run, base, ctrls, loop: int, *, t_from: float) -> dict:
    """Fig. 2's measures of one loop: FVSAFC's u, the sgn law's and the equivalent control's.

    Parameters
    ----------
    run, base : SimResult
        FVSAFC's run and the sgn law's on the same plant and seed.
    ctrls : sequence of LoopController
        FVSAFC's controllers (for the equivalent control).
    loop : int
        Loop index, from 0.
    t_from : float
        Start of the analysed interval.

    Returns
    -------
    dict
        ``fvsafc``, ``sgn_smc``, ``equivalent_control`` (:func:`chattering` of each),
        ``sgn_gain`` (the sgn law's K, :func:`sgn_gain`), ``hf_ratio_to_sgn``, and
        ``switching_fraction`` and ``switching_spans`` of :func:`switching_spans`.
    """
    ours = chattering(run.u[:, loop], run.t, t_from=t_from)
    ref = chattering(base.u[:, loop], base.t, t_from=t_from)
    ueq = chattering(equivalent_control(run, ctrls, loop), run.t, t_from=t_from)
    fraction, spans = switching_spans(run.u[:, loop], run.t, t_from=t_from,
                                      plant_hf=ueq["hf_rms"])
    return {"loop": loop + 1, "fvsafc": ours, "sgn_smc": ref, "equivalent_control": ueq,
            "sgn_gain": sgn_gain(run, loop),
            "hf_ratio_to_sgn": ours["hf_rms"] / ref["hf_rms"] if ref["hf_rms"] > 0 else math.inf,
            "switching_fraction": fraction, "switching_spans": [list(x) for x in spans]}


def sgn_yardstick() -> str:
    """The sgn law of :func:`sgn_controllers` in words, for the evidence.

    Returns
    -------
    str
    """
    return (f"the linear SMC u = xd'' - c e' - K sgn(s) with c = {SGN_SLOPE:g} and K = "
            f"{SGN_MARGIN:g} max abs(f + g + d) along FVSAFC's run")


def chattering_criterion() -> str:
    """The rule of :func:`chattering_verdict` in words, for the evidence.

    Returns
    -------
    str
    """
    return (f"criterion: high-frequency RMS of u below {CHATTER_RATIO:.0%} of the sgn law's, "
            f"and no switching at the sampling rate (in 20 ms windows u reversing at over "
            f"{SWITCHING_REVERSALS:.0%} of the samples with over {SWITCHING_OVER_PLANT:g} times "
            f"u_eq's high-frequency RMS): in bursts under {SWITCHING_BURSTS:.0%} of the "
            "interval it holds outside them, over more it is refuted")


def chattering_measures(r: dict) -> str:
    """One loop's row of :func:`chattering_row` in a few words, for the evidence.

    Parameters
    ----------
    r : dict
        A row of :func:`chattering_row`.

    Returns
    -------
    str
        FVSAFC's and the sgn law's high-frequency RMS of u, the sgn law's K, their reversals
        per second, u_eq's high-frequency RMS and the share of the interval that switches.
    """
    def num(x):
        return fmt(x, 3, inf="inf", none="nan")

    return (f"{num(r['fvsafc']['hf_rms'])} vs {num(r['sgn_smc']['hf_rms'])} "
            f"({r['fvsafc']['reversals_per_s']:.0f} vs {r['sgn_smc']['reversals_per_s']:.0f} "
            f"reversals of du per s; sgn law's K {num(r['sgn_gain'])}; "
            f"u_eq {num(r['equivalent_control']['hf_rms'])}; "
            f"switching over {r['switching_fraction']:.1%})")


def _bursts(r: dict) -> str:
    spans = r["switching_spans"]
    longest = max(spans, key=lambda x: x[1] - x[0])
    return (f"loop {r['loop']}: {len(spans)} burst{'s' if len(spans) != 1 else ''}, "
            f"{r['switching_fraction']:.1%} of the interval, the longest over "
            f"[{longest[0]:.3f}, {longest[1]:.3f}] s")


def chattering_verdict(rows: list[dict]) -> tuple[str, str, dict | None]:
    """Verdict on "the control signals are chattering-free" from :func:`chattering_row` rows.

    Parameters
    ----------
    rows : list of dict
        The loops the claim is judged on.

    Returns
    -------
    verdict : str
        ``refuted`` when a loop's high-frequency RMS of u exceeds :data:`CHATTER_RATIO` of the
        sgn law's, or when u switches at the sampling rate (:func:`switching_spans`) over at
        least :data:`SWITCHING_BURSTS` of the interval; ``holds under`` when it switches in
        shorter bursts (the claim holds outside them); else ``holds``.
    condition : str
        What ``holds under`` holds under, or why a switching loop refutes (empty otherwise).
    counterexample : dict or None
        For ``refuted``: the loop, and its ratio to the sgn law or its longest burst.
    """
    loud = [r for r in rows if not r["hf_ratio_to_sgn"] <= CHATTER_RATIO]
    if loud:
        r = max(loud, key=lambda x: x["hf_ratio_to_sgn"])
        return "refuted", "", {"loop": r["loop"], "hf_rms": r["fvsafc"]["hf_rms"],
                               "sgn_hf_rms": r["sgn_smc"]["hf_rms"],
                               "hf_ratio_to_sgn": r["hf_ratio_to_sgn"]}
    switching = [r for r in rows if r["switching_spans"]]
    if not switching:
        return "holds", "", None
    worst = max(rows, key=lambda x: x["switching_fraction"])
    if worst["switching_fraction"] >= SWITCHING_BURSTS:
        longest = max(worst["switching_spans"], key=lambda x: x[1] - x[0])
        return "refuted", (
            "u keeps switching at the sampling rate, at a high-frequency RMS below 5 % of the "
            "sgn law's (reduced, not removed): " + "; ".join(_bursts(r) for r in switching)), {
                "loop": worst["loop"], "switching_fraction": worst["switching_fraction"],
                "burst": longest, "hf_ratio_to_sgn": worst["hf_ratio_to_sgn"]}
    return "holds under", (
        "outside bursts where u switches at the sampling rate: "
        + "; ".join(_bursts(r) for r in switching)), None

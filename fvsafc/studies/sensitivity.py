"""Why the paper's numbers are not reproduced: the open choices of Section 3, one at a time.

The paper leaves open several choices that move Example 1's RMS (38) and Example 2's Table 1:
the exponent alpha1/alpha2 of adaptive law (14), the history x(t) for t <= 0 of the delayed
states, the source of eps (9), Example 2's spring constant, the window of the RMS and the
sampling period. :func:`sensitivity_study` varies each from the suite's reading (alpha 3/5,
constant history, eps oracle, k = 1 N/m, RMS over [0, 10] s, dt = 1 ms) with the others fixed,
and measures the distance to the published values:

- Example 1: ``max_i |RMS_i - paper_i| / paper_i`` over both loops (reproduced: <= 5 %, the
  criterion of claims ``sim.rms.*``);
- Example 2: ``max_k |t_k - paper_k| / max(0.05, 0.2 paper_k)`` over the four settle times of
  Table 1 (reproduced: <= 1, the criterion of claim ``sim.table1``), with the settle times
  measured over the whole run and, another open choice, before the disturbance noise starts
  (t < 3 s: the paper does not say whether Table 1 counts the noise).

Removing N from (22) would need a different control law (one that divides the reaching part
of (15) by N); no controller of the registry does that, so that reading is not in the study.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

__all__ = ["CHOICES", "sensitivity_study", "rms_distance", "table1_distance"]

T_FINAL = 10.0

#: (choice, label, what it changes). ``None`` in the value is the suite's reading.
CHOICES: tuple[tuple[str, str, dict], ...] = (
    ("reading", "the suite's reading", {}),
    ("alpha1/alpha2", "1/3", {"alpha": (1, 3)}),
    ("alpha1/alpha2", "5/7", {"alpha": (5, 7)}),
    ("alpha1/alpha2", "7/9", {"alpha": (7, 9)}),
    ("history t <= 0", "zero before t = 0", {"history": "zero"}),
    ("history t <= 0", "consistent ramp x0 + t x0'", {"history": "ramp"}),
    ("eps source", "measured", {"eps_source": "measured"}),
    ("sampling period", "0.5 ms", {"dt": 5e-4}),
    ("sampling period", "2 ms", {"dt": 2e-3}),
    ("spring constant", "k = 0", {"spring_k": 0.0}),
    ("spring constant", "k = 10 N/m", {"spring_k": 10.0}),
)

#: RMS windows [t0, 10] s of Example 1 (the paper does not say whether the transient counts).
RMS_WINDOWS = (0.0, 0.4, 1.0)


def rms_distance(rms, paper) -> float:
    """Largest relative distance of the RMS of the loops from the paper's (38).

    Parameters
    ----------
    rms, paper : sequence of float
        One per loop.

    Returns
    -------
    float
    """
    rms, paper = np.asarray(rms, float), np.asarray(paper, float)
    return float(np.max(np.abs(rms - paper) / paper))


def table1_distance(ours: dict, paper: dict) -> float:
    """Largest distance of the settle times from Table 1, in units of the claim's tolerance.

    Parameters
    ----------
    ours, paper : dict
        ``{"e1", "e1dot", "e2", "e2dot"}`` -> settle time (s); ``inf`` for never.

    Returns
    -------
    float
        ``max_k |t_k - paper_k| / max(0.05, 0.2 paper_k)`` (<= 1: within the criterion of
        claim ``sim.table1``).
    """
    return float(max(abs(ours[k] - paper[k]) / max(0.05, 0.2 * paper[k]) for k in paper))


def _history(kind: str, x0):
    x0 = np.asarray(x0, float)
    if kind == "zero":
        return lambda times: np.where(np.asarray(times)[:, None] < 0, 0.0, x0[None, :])
    if kind == "ramp":
        rate = np.zeros_like(x0)
        rate[0::2] = x0[1::2]
        return lambda times: x0[None, :] + np.asarray(times)[:, None] * rate[None, :]
    raise ValueError(f"history must be 'zero' or 'ramp', got {kind!r}")


_TABLE1_SIGNALS = (("e1", "e", 0), ("e1dot", "edot", 0), ("e2", "e", 1), ("e2dot", "edot", 1))


def _noise_start(change: dict) -> float:
    from fvsafc.examples.paper import get_example

    plant, _ = get_example("example2", spring_k=change.get("spring_k", 1.0))
    return float(plant.noise.start)


def _settle_before(run, signal: str, loop: int, t_end: float) -> float:
    """Settle time into the run's band over the samples before ``t_end`` only."""
    from fvsafc.simulation.signals import band_settle_time, loop_bands

    m = run.t < t_end
    x = (run.e if signal == "e" else run.edot)[m, loop]
    return float(band_settle_time(run.t[m], x, loop_bands(run.metrics.band, run.e.shape[1])[loop]))


def _run(name: str, change: dict, seed: int):
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    kw = {"eps_source": change.get("eps_source", "oracle")}
    if name == "example2" and "spring_k" in change:
        kw["spring_k"] = change["spring_k"]
    plant, ctrls = get_example(name, **kw)
    if "alpha" in change:
        a1, a2 = change["alpha"]
        ctrls = [replace(c, adaptation_params=(*c.adaptation_params[:2], a1, a2))
                 for c in ctrls]
    opts = {"dt": change.get("dt", 1e-3), "seed": seed}
    if "history" in change:
        opts["history"] = _history(change["history"], plant.x0)
    return simulate(plant, ctrls, T_FINAL, **opts)


def sensitivity_study(seeds=(0,)) -> list[dict]:
    """Example 1's RMS and Example 2's Table 1 under each open choice of :data:`CHOICES`.

    Parameters
    ----------
    seeds : sequence of int
        Seeds of the runs; values are means over them.

    Returns
    -------
    list of dict
        Per choice: ``choice``, ``label``, ``example1`` (``rms`` per RMS window start of
        :data:`RMS_WINDOWS`, ``distance`` per window; absent for Example 2-only choices) and
        ``example2`` (``table1``, ``distance`` and the same ``..._before_noise``; absent for
        Example 1-only choices), a
        ``status`` message for a failed run.
    """
    from fvsafc.examples.paper import PAPER_RMS, PAPER_TABLE1
    from fvsafc.simulation.signals import rms

    out = []
    for choice, label, change in CHOICES:
        row: dict = {"choice": choice, "label": label}
        if "spring_k" not in change:
            runs = [_run("example1", change, k) for k in seeds]
            if all(r.success for r in runs):
                by_window = {}
                for t0 in RMS_WINDOWS:
                    vals = np.mean([[float(rms(r.t[r.t >= t0], r.e[r.t >= t0, i]))
                                     for i in range(r.e.shape[1])] for r in runs], axis=0)
                    by_window[t0] = vals.tolist()
                row["example1"] = {
                    "rms": by_window,
                    "distance": {t0: rms_distance(v, PAPER_RMS["nominal"])
                                 for t0, v in by_window.items()}}
            else:
                row["example1"] = {"status": next(r.message for r in runs if not r.success)}
        runs = [_run("example2", change, k) for k in seeds]
        if all(r.success for r in runs):
            st = [r.metrics.settle_time for r in runs]
            table = {key: float(np.mean([s[m][i] for s in st]))
                     for key, m, i in _TABLE1_SIGNALS}
            quiet = {key: float(np.mean([_settle_before(r, m, i, _noise_start(change))
                                         for r in runs]))
                     for key, m, i in _TABLE1_SIGNALS}
            row["example2"] = {"table1": table, "distance": table1_distance(table, PAPER_TABLE1),
                               "table1_before_noise": quiet,
                               "distance_before_noise": table1_distance(quiet, PAPER_TABLE1)}
        else:
            row["example2"] = {"status": next(r.message for r in runs if not r.success)}
        out.append(row)
    return out

"""What :func:`fvsafc.studies.compare.compare` returns: one summary per controller and variant
over the seeds, and the whole comparison, with their JSON forms."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fvsafc.common.jsonsafe import json_safe
from fvsafc.studies.objective import objective_note, objective_text

__all__ = ["ControllerSummary", "ComparisonResult", "METRIC_KEYS", "over_fvsafc_u"]

#: Per-loop metrics aggregated over seeds (``settle_time`` is a dict of e, edot, s).
METRIC_KEYS = ("rms", "settle_time", "reach_time", "max_abs_u", "chattering", "energy")
_SETTLE = ("e", "edot", "s")


def _stats(values: Sequence[float]) -> tuple[float | None, float | None, int]:
    """(mean, sample std, number finite) of one metric over seeds; inf if any is inf."""
    if not values:
        return None, None, 0
    arr = np.asarray(values, dtype=float)
    finite = int(np.isfinite(arr).sum())
    if finite < arr.size:
        return math.inf, math.inf, finite
    if np.all(arr == arr[0]):
        # Equal values have spread 0 and mean the value: numpy's sums round (1e-16 relative).
        return float(arr[0]), 0.0, finite
    return float(arr.mean()), float(arr.std(ddof=1)), finite


@dataclass
class ControllerSummary:
    """One controller on one variant, over seeds.

    Attributes
    ----------
    mean, std, n_finite : dict
        Metric -> list per loop (``settle_time`` -> {"e", "edot", "s"} -> list per loop);
        ``None`` where every seed diverged. Also ``wall_time_s`` (a float).
    per_seed : list of dict
        ``Metrics.as_dict()`` with ``seed``, ``diverged``, ``wall_time_s`` per seed (or the
        divergence time and message).
    gains : list of dict
        Per-loop gains used, every one (defaults such as the paper's included).
    """

    controller: str
    variant: str
    seeds: tuple[int, ...]
    n_loops: int
    mean: dict
    std: dict
    n_finite: dict
    per_seed: list
    n_diverged: int
    gains: list

    @property
    def diverged(self) -> bool:
        """Whether any seed diverged.

        Returns
        -------
        bool
            ``n_diverged > 0``.
        """
        return self.n_diverged > 0

    def as_dict(self) -> dict:
        """One JSON object: the mean metrics under the keys of ``fvsafc simulate --json``.

        Returns
        -------
        dict
            JSON types only; ``inf`` ("never") as ``None``.
        """
        return json_safe({"controller": self.controller, "variant": self.variant,
                      "seeds": list(self.seeds), "n_seeds": len(self.seeds),
                      **{k: self.mean[k] for k in METRIC_KEYS},
                      "diverged": self.diverged, "n_diverged": self.n_diverged,
                      "wall_time_s": self.mean["wall_time_s"],
                      "std": self.std, "n_finite": self.n_finite, "gains": self.gains,
                      "per_seed": self.per_seed})


def _summarise(controller, variant, seeds, n_loops, runs, gains) -> ControllerSummary:
    ok = [r for r in runs if not r["diverged"]]
    mean, std, n_fin = {}, {}, {}

    def per_loop(getter):
        cols = [_stats([getter(r)[i] for r in ok]) for i in range(n_loops)]
        return [c[0] for c in cols], [c[1] for c in cols], [c[2] for c in cols]

    for key in METRIC_KEYS:
        if key == "settle_time":
            mean[key], std[key], n_fin[key] = {}, {}, {}
            for sig in _SETTLE:
                m, s, n = per_loop(lambda r, sig=sig: _inf(r["settle_time"][sig]))
                mean[key][sig], std[key][sig], n_fin[key][sig] = m, s, n
        else:
            mean[key], std[key], n_fin[key] = per_loop(lambda r, key=key: _inf(r[key]))
    w = _stats([r["wall_time_s"] for r in ok])
    mean["wall_time_s"], std["wall_time_s"] = w[0], w[1]
    return ControllerSummary(controller, variant, tuple(seeds), n_loops, mean, std, n_fin,
                             runs, len(runs) - len(ok), gains)


def _inf(values):
    return [math.inf if v is None else float(v) for v in values]


@dataclass
class ComparisonResult:
    """All summaries of one :func:`compare` call.

    Attributes
    ----------
    summaries : list of ControllerSummary
        In (variant, controller) order.
    tuning : dict name -> TuningResult
    traces : dict (controller, variant) -> SimResult
        The run of the first seed, for plots (not serialised); absent where it diverged.
    linear_checks : dict, optional
        :func:`fvsafc.design.margins.linear_robustness` of the linear SMC's gains (when it ran).
    weights_seeds : tuple of int
        The initial-weights seed of each run, one per entry of ``seeds``; empty: the scenario
        seeds themselves.
    units : tuple of str
        Unit of each loop's output (the plant's ``units``); empty: not stated.
    objective_weights : tuple of float
        ``w_i`` of the objective ``J = sum_i w_i RMS_i`` that tuned the gains and that ranks
        the controllers (:mod:`fvsafc.studies.objective`); empty: 1 on every loop.
    weighting : str
        Their rule (:data:`fvsafc.studies.objective.WEIGHTINGS`).
    scenarios : dict of str to str
        Per variant, what its plant adds to the nominal equations (disturbance noise,
        coefficient variation), for labels; "" or absent: nothing.
    """

    example: str
    variants: tuple[str, ...]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    t_final: float
    eps_source: str
    summaries: list
    tuning: dict
    traces: dict = field(default_factory=dict, repr=False)
    linear_checks: dict | None = None
    weights_seeds: tuple[int, ...] = ()
    units: tuple[str, ...] = ()
    objective_weights: tuple[float, ...] = ()
    weighting: str = "sum"
    scenarios: dict = field(default_factory=dict)

    def label(self, variant: str) -> str:
        """``variant`` with what its plant adds, e.g. ``nominal (noise U[0, 0.5] from 3 s)``.

        Parameters
        ----------
        variant : str
            A compared variant.

        Returns
        -------
        str
        """
        note = self.scenarios.get(variant, "")
        return f"{variant} ({note})" if note else variant

    @property
    def run_seeds(self) -> tuple[tuple[int, int], ...]:
        """(scenario seed, weights seed) of every run.

        Returns
        -------
        tuple of (int, int)
        """
        return tuple(zip(self.seeds, self.weights_seeds or self.seeds))

    def summary(self, controller: str, variant: str = "nominal") -> ControllerSummary:
        """The summary of one controller on one variant.

        Parameters
        ----------
        controller : str
            A compared controller.
        variant : str
            A compared variant.

        Returns
        -------
        ControllerSummary
            Its aggregate over the seeds.
        """
        for s in self.summaries:
            if s.controller == controller and s.variant == variant:
                return s
        raise KeyError(f"no summary for controller {controller!r}, variant {variant!r}")

    def as_dict(self) -> dict:
        """The comparison as one JSON object (traces left out).

        Returns
        -------
        dict
            Example, variants, controllers, seeds, the summaries under ``results`` (each with
            ``max_abs_u_over_fvsafc`` of :func:`over_fvsafc_u`), the tuning results and the
            linear checks.
        """
        return {"example": self.example, "variants": list(self.variants),
                "controllers": list(self.controllers), "seeds": list(self.seeds),
                "weights_seeds": [w for _, w in self.run_seeds], "units": list(self.units),
                "t_final": self.t_final, "eps_source": self.eps_source,
                "results": [{**s.as_dict(),
                             "max_abs_u_over_fvsafc": over_fvsafc_u(self.summaries, s)}
                            for s in self.summaries],
                "tuning": {k: v.as_dict() for k, v in self.tuning.items()},
                "scenarios": dict(self.scenarios),
                "objective": {"weights": list(self.objective_weights), "weighting": self.weighting,
                              "text": objective_text(self.objective_weights, self.units,
                                                     self.weighting),
                              "note": objective_note(self.objective_weights, self.units,
                                                     self.weighting)},
                "linear_checks": self.linear_checks}



def over_fvsafc_u(summaries, summary) -> list[bool] | None:
    """Per loop: does ``summary``'s mean max |u| exceed FVSAFC's on the same variant's runs?

    Parameters
    ----------
    summaries : sequence of ControllerSummary
        Every summary of the comparison.
    summary : ControllerSummary
        One of them.

    Returns
    -------
    list of bool or None
        None for FVSAFC itself, or when FVSAFC is not among the controllers or did not finish.
    """
    ref = next((s for s in summaries if s.controller == "fvsafc"
                and s.variant == summary.variant), None)
    if summary.controller == "fvsafc" or ref is None:
        return None
    mine, theirs = summary.mean["max_abs_u"], ref.mean["max_abs_u"]
    if any(v is None for v in theirs):
        return None
    return [m is not None and m > t * (1.0 + 1e-12) for m, t in zip(mine, theirs)]



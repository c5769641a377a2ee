"""Units of a sweep's summaries: what the store records, and each summarised metric's unit.

The heatmaps and worst-case tables of :func:`fvsafc.experiments.sweep.summarize` take the worst
loop of each case, so a metric carries a unit only where every loop shares it.
"""

from __future__ import annotations

from fvsafc.common.errors import ParameterError
from fvsafc.common.formatting import loop_units, shared_unit
from fvsafc.experiments.build import build
from fvsafc.experiments.config import Experiment
from fvsafc.simulation.metrics import metric_unit
from fvsafc.simulation.reaching import surface_per_s

__all__ = ["units_info", "metric_units"]


def units_info(exp: Experiment) -> dict:
    """What a store records of its units, for the summaries of :mod:`fvsafc.experiments.sweep`.

    Parameters
    ----------
    exp : Experiment
        The experiment the store runs.

    Returns
    -------
    dict
        ``output``: each loop's output unit ("" where not stated); ``surface_per_s``: the power
        of the second in each loop's surface unit (:func:`~fvsafc.simulation.reaching.
        surface_per_s`), None where a case may change the controller's kind or surface.
    """
    n_loops = exp.config["plant"]["loops"]
    varied = any(path.startswith(("controller.kind", "controller.surface"))
                 for path in (*exp.grid, *exp.random))
    case = next(exp.cases(limit=1))
    try:
        # The first grid point without its random draws: the units and the surfaces depend
        # on neither, and the file's check passed every grid point, whereas a draw can be
        # refused (a case the sweep stores as invalid), which left the whole summary bare.
        built = build(exp.resolve(case.params))
    except ParameterError:
        return {"output": [""] * n_loops, "surface_per_s": None}
    return {"output": loop_units(built.plant.units, n_loops),
            "surface_per_s": None if varied else [surface_per_s(c) for c in built.controllers]}


def metric_units(info: dict | None, n_loops: int) -> dict:
    """Unit of each summarised metric that every loop shares.

    Parameters
    ----------
    info : dict or None
        :func:`units_info` as the store recorded it (None: a store written before units were
        recorded).
    n_loops : int
        Number of loops.

    Returns
    -------
    dict
        Metric -> unit: ``rms`` and ``rms_worst_loop`` (the output's), ``settle_e`` (s),
        ``max_abs_u`` (the output's per s^2), ``delta`` (the surface's), ``reaching_ratio``
        (none); "" where no unit is stated or the loops' differ.
    """
    output = loop_units((info or {}).get("output"), n_loops)
    per_s = (info or {}).get("surface_per_s")

    def same(metric: str) -> str:
        # The surface's unit is unknown where a case may change it: no unit for delta then.
        if metric == "delta" and not per_s:
            return ""
        units = [metric_unit(metric, u, k) for u, k in zip(output, per_s or [0] * n_loops)]
        return shared_unit(units) if all(units) else ""

    return {"rms": same("rms"), "rms_worst_loop": same("rms"), "settle_e": same("settle_e"),
            "max_abs_u": same("max_abs_u"), "delta": same("delta"), "reaching_ratio": ""}


def metrics_in_other_units(info: dict | None, n_loops: int) -> set[str]:
    """The summarised metrics whose loops are in units stated and different.

    A worst loop over metres and radians compares numbers of different kinds: such a metric
    is summarised loop by loop, and the worst cases are ranked by each loop's RMS over its
    median (:func:`fvsafc.experiments.sweep.summarize`). Loops without stated units are taken
    as comparable.

    Parameters
    ----------
    info : dict or None
        :func:`units_info` as recorded.
    n_loops : int
        Number of loops.

    Returns
    -------
    set of str
        Among ``rms``, ``max_abs_u`` and ``delta``.
    """
    output = loop_units((info or {}).get("output"), n_loops)
    if not all(output):
        return set()
    units = loop_metric_units(info, n_loops)
    out = {metric for metric, per_loop in units.items() if len(set(per_loop)) > 1}
    if not (info or {}).get("surface_per_s") and len(set(output)) > 1:
        out.add("delta")   # the surface's unit unknown, but it is the output's times 1/s^k
    return out


def loop_metric_units(info: dict | None, n_loops: int) -> dict:
    """Per summarised metric, the unit of each loop ("" where not stated).

    Parameters
    ----------
    info : dict or None
        :func:`units_info` as recorded.
    n_loops : int
        Number of loops.

    Returns
    -------
    dict
        Metric -> list of one unit per loop.
    """
    output = loop_units((info or {}).get("output"), n_loops)
    per_s = (info or {}).get("surface_per_s")
    out = {}
    for metric in ("rms", "max_abs_u", "delta"):
        if metric == "delta" and not per_s:
            out[metric] = [""] * n_loops
            continue
        out[metric] = [metric_unit(metric, u, k) if u else ""
                       for u, k in zip(output, per_s or [0] * n_loops)]
    return out


"""The time a study will take, checked before it starts.

A comparison runs every controller on every variant and seed, and cannot be resumed; a study
expected to exceed the run ceiling is refused with its run count and estimate, before any
tuning or run (:func:`fvsafc.simulation.budget.check_study_time`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fvsafc.examples.registry import Example
from fvsafc.simulation.budget import check_study_time, typical_run_seconds

__all__ = ["check_compare_time"]


def check_compare_time(setup: Example, seeds, variants: Sequence[str],
                       controllers: Sequence[str], t_final: float, *,
                       what: str = "compare") -> None:
    """Refuse a comparison expected to run beyond the run ceiling, before it starts.

    A comparison cannot be resumed: its runs (seeds x variants x controllers) at the typical
    speed of one run are held against :func:`~fvsafc.simulation.budget.run_time_limit_s`.

    Parameters
    ----------
    setup : Example
        The subject.
    seeds : int or sequence of int
        A count or the seeds.
    variants, controllers : sequence of str
        What is compared.
    t_final : float
        Horizon of each run (s).
    what : str
        The study the message names (``compare``, ``report``).

    Raises
    ------
    ParameterError
        With the run count and the estimate (:func:`~fvsafc.simulation.budget.check_study_time`).
    """
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        n_seeds = max(int(seeds), 0)
    else:
        n_seeds = len(seeds) if hasattr(seeds, "__len__") else 0
    n_runs = n_seeds * len(variants) * len(controllers)
    dt = float(setup.run.get("dt", 1e-3))
    try:
        t_final = float(t_final)
    except (TypeError, ValueError):
        return  # the run's own checks name a bad horizon
    if not (math.isfinite(t_final) and t_final > 0 and n_runs > 0):
        return  # the run's own checks name a bad horizon or seed list
    n_inputs = len(setup.inputs[0]) if setup.inputs else 2 * setup.n_loops
    one = typical_run_seconds(n_loops=setup.n_loops, n_steps=max(1, round(t_final / dt)),
                              substeps=int(setup.run.get("substeps", 1)),
                              n_rules=len(setup.centres) ** n_inputs)
    check_study_time(f"{what} on {setup.name}", n_runs, one)

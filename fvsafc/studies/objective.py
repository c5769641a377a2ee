"""The tuning objective ``J = sum_i w_i RMS_i`` of (38): one definition for tuning and ranking.

The paper compares controllers by the RMS tracking error (38) of each loop and sums the loops;
both of its examples measure every loop in rad, so the plain sum has a unit. A plant whose loops
are in different units (a cart in m beside a pendulum in rad) has none: ``RMS_1 + RMS_2`` would
add metres to radians, and the tuning would trade one loop against another by the accident of
the units chosen. The loops are therefore weighted:

- **one unit on every loop** (the paper's examples): ``w_i = 1``, the paper's sum;
- **loops in different units, no weights given**: ``w_i = 1 / RMS_i^FVSAFC``, the RMS of loop
  ``i`` on the budget run (FVSAFC (15) with the subject's gains, the run that also sets the
  max |u| budget). ``J`` is then dimensionless: FVSAFC's own design scores ``n_loops``, and a
  baseline's ``J`` says how many FVSAFC-RMS it loses or gains, loop by loop;
- **weights given** (an experiment file's ``[tuning] weights``, in 1/unit of each loop): those.

:func:`objective_weights` chooses the weights and :func:`weighted_objective` evaluates ``J``;
the tuning procedures (:mod:`fvsafc.studies.tuning`, :mod:`fvsafc.studies.tuning_search`) and
the report's ranking (:mod:`fvsafc.report.plant_report`) call these and nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from fvsafc.common.errors import ParameterError
from fvsafc.common.formatting import grouped

__all__ = ["objective_weights", "weighted_objective", "objective_text", "weights_problem",
           "weighting", "objective_note", "WEIGHTINGS", "DOMINANCE"]

#: Ratio of the largest to the smallest weight of the normalised default beyond which
#: :func:`objective_note` warns: one loop then decides J.
DOMINANCE = 1e3

#: How the weights were chosen: the paper's sum, FVSAFC's RMS per loop, or given by the user.
WEIGHTINGS = ("sum", "fvsafc_rms", "given")


def weighting(units: Sequence[str], given: Sequence[float] = ()) -> str:
    """Which rule of :data:`WEIGHTINGS` :func:`objective_weights` follows (module notes).

    Parameters
    ----------
    units : sequence of str
        Unit of each loop's position.
    given : sequence of float, optional
        The subject's own weights; empty: none.

    Returns
    -------
    str
        ``"given"`` with weights, ``"sum"`` for one unit on every loop, else ``"fvsafc_rms"``.
    """
    if len(given):
        return "given"
    return "sum" if len(set(units)) <= 1 else "fvsafc_rms"


def weights_problem(weights: Sequence, n_loops: int) -> str | None:
    """Why ``weights`` cannot weigh the loops of ``J``, or None if they can.

    Parameters
    ----------
    weights : sequence
        Candidate ``w_i``.
    n_loops : int
        Loops of the plant.

    Returns
    -------
    str or None
        One line naming the violated constraint and the value.
    """
    if len(weights) != n_loops:
        return f"needs one weight per loop ({n_loops}), got {len(weights)}"
    for i, w in enumerate(weights):
        if isinstance(w, bool) or not isinstance(w, (int, float)):
            return f"entry {i + 1} must be a number, got {w!r}"
        if not (math.isfinite(w) and w > 0):
            return f"entry {i + 1} must be finite and > 0, got {w!r}"
    return None


def objective_weights(units: Sequence[str], budget_rms: Sequence[float],
                      given: Sequence[float] = ()) -> tuple[float, ...]:
    """The weights ``w_i`` of ``J = sum_i w_i RMS_i`` (module notes).

    Parameters
    ----------
    units : sequence of str
        Unit of each loop's position (``Plant.units``).
    budget_rms : sequence of float
        RMS (38) of each loop on the budget run.
    given : sequence of float, optional
        Weights of the study's subject (``Example.tuning_weights``); empty: the default.

    Returns
    -------
    tuple of float
        One weight per loop.

    Raises
    ------
    ParameterError
        Given weights of the wrong length or not finite and > 0; or loops in different units
        without weights, where the budget run's RMS of a loop is 0 or not finite (no scale).
    """
    n = len(units)
    rule = weighting(units, given)
    if rule == "given":
        problem = weights_problem(list(given), n)
        if problem is not None:
            raise ParameterError(f"tuning weights: {problem}")
        return tuple(float(w) for w in given)
    if rule == "sum":
        return (1.0,) * n
    for i, r in enumerate(budget_rms):
        if not (math.isfinite(r) and r > 0):
            raise ParameterError(
                f"the loops are in {', '.join(units)}, so J weighs loop i by 1/RMS_i of "
                f"FVSAFC's budget run, and loop {i + 1}'s RMS there is {r!r}: give [tuning] "
                f"weights (one per loop, in 1/unit)")
    return tuple(1.0 / float(r) for r in budget_rms)


def weighted_objective(rms: Sequence[float], weights: Sequence[float]) -> float:
    """``J = sum_i w_i RMS_i``, summed in loop order.

    With every ``w_i = 1`` this is the paper's ``RMS_1 + RMS_2`` to the last bit.

    Parameters
    ----------
    rms : sequence of float
        RMS (38) per loop of one run (or their means over runs).
    weights : sequence of float
        From :func:`objective_weights`.

    Returns
    -------
    float
    """
    if len(rms) != len(weights):
        raise ParameterError(f"J needs one weight per loop: {len(rms)} RMS values, "
                             f"{len(weights)} weights")
    total = 0.0
    for w, r in zip(weights, rms):
        total += float(w) * float(r)
    return total


def objective_text(weights: Sequence[float], units: Sequence[str], rule: str = "given") -> str:
    """``J`` as a formula, for tables and reports.

    Parameters
    ----------
    weights : sequence of float
        From :func:`objective_weights`.
    units : sequence of str
        Unit per loop.
    rule : str, optional
        Of :data:`WEIGHTINGS` (:func:`weighting`).

    Returns
    -------
    str
        ``"J = sum RMS"`` for the paper's sum, ``"J = sum RMS_i / RMS_i(FVSAFC)"`` for the
        normalised default, else the weighted sum with its numbers and units (also for given
        weights of 1: on loops of other units they still weigh a unit each).
    """
    if rule == "sum":
        return "J = sum RMS"
    if rule == "fvsafc_rms":
        return "J = sum RMS_i / RMS_i(FVSAFC)"
    terms = [f"{w:.4g}/{grouped(u)} RMS_{i + 1}" if u else f"{w:.4g} RMS_{i + 1}"
             for i, (w, u) in enumerate(zip(weights, units))]
    return "J = " + " + ".join(terms)


def objective_note(weights: Sequence[float], units: Sequence[str], rule: str) -> str:
    """A warning where the normalised default lets one loop decide ``J``, else "".

    A loop that FVSAFC tracks almost exactly (a regulation loop starting at its reference)
    has a tiny ``RMS_i`` and so a huge weight ``1/RMS_i``: a baseline's 1e-4 rad on a loop at
    rest then outweighs everything else.

    Parameters
    ----------
    weights : sequence of float
        From :func:`objective_weights`.
    units : sequence of str
        Unit per loop.
    rule : str
        Of :data:`WEIGHTINGS`.

    Returns
    -------
    str
        One sentence naming the loop and its weight, or "" (unit weights, given weights, or
        weights within :data:`DOMINANCE` of each other).
    """
    if rule != "fvsafc_rms" or not weights:
        return ""
    top = max(range(len(weights)), key=lambda i: weights[i])
    if weights[top] <= DOMINANCE * min(weights):
        return ""
    unit = f" {units[top]}" if units[top] else ""
    return (f"loop {top + 1} weighs {weights[top]:.3g}/{grouped(units[top]) or 'unit'} in J: "
            f"FVSAFC's RMS there is {1.0 / weights[top]:.3g}{unit}, more than {DOMINANCE:g} times "
            f"below another loop's scale, so that loop decides J; give [tuning] weights")

"""The seeded search of the tuning procedure for any plant (procedure ``search-shared``).

:mod:`fvsafc.studies.tuning` runs it for a plant that is not one of the paper's examples; this
module holds what is searched and how, and nothing about any particular plant:

- **Space** (:func:`search_space`): the box spanned by each axis of the controller's
  :class:`~fvsafc.control.tuning_grid.TuningGrid`, from its smallest to its largest value,
  searched on a log scale (every axis of the registry is positive; an axis with a value <= 0 is
  searched on a linear scale). The search works on the unit cube ``[0, 1]^d``; coordinate
  ``u`` of an axis ``[lo, hi]`` is the value ``lo (hi/lo)^u``.
- **Objective** (:func:`penalised_objective`): ``J = sum_i w_i RMS_i`` of the tuning run
  (:mod:`fvsafc.studies.objective`; ``w_i = 1`` on loops of one unit) if
  ``max |u_i| <= B_i`` on every loop; otherwise ``OVER_BUDGET (1 + max_i (max |u_i|/B_i - 1))``,
  and ``FAILED`` for a run that diverged or a point that has no design. Every feasible point
  ranks before every infeasible one, and among infeasible ones the smaller excess first,
  whatever the size of ``J``: a ``J`` above ``OVER_BUDGET / 10`` (weights or RMS of any size
  are allowed) and an excess near ``FAILED`` are compressed monotonically below the next tier
  (:func:`below`), so the order within a tier is kept and no tier overtakes the next.
- **Search** (:func:`search`): the given start points (the grid's identity point, see
  :func:`identity_point`), the ``2^m`` points of a scrambled Sobol sequence
  (:class:`scipy.stats.qmc.Sobol`, seed :attr:`SearchSettings.seed`), then
  :func:`scipy.optimize.minimize` (Nelder-Mead, bounded to the cube, at most
  :attr:`SearchSettings.polish_evaluations` evaluations) from the best of them, with the initial
  simplex of steps :data:`SIMPLEX_STEP` along each axis. The result is the best point evaluated
  (ties: the first evaluated); repeated points are not simulated again. So at most
  ``2^m + polish_evaluations`` simulations per controller (plus the start points),
  deterministic for a given scipy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.control.tuning_grid import TuningGrid
from fvsafc.studies.objective import weighted_objective

__all__ = ["SearchAxis", "SearchSettings", "SearchOutcome", "search_space", "identity_point",
           "penalised_objective", "below", "search", "OVER_BUDGET", "FAILED", "SIMPLEX_STEP",
           "EDGE_TOLERANCE"]

#: Objective scale of a point over budget (every feasible ``J`` is held below it: :func:`below`).
OVER_BUDGET = 1e6
#: Objective of a diverged run or of a point without a design (complex surface poles).
FAILED = 1e12
#: Initial simplex of Nelder-Mead: this step (unit-cube coordinates) along each axis.
SIMPLEX_STEP = 0.15
#: A unit coordinate this close to 0 or 1 lies at the edge of the box.
EDGE_TOLERANCE = 1e-3

#: (rms per loop, max|u| per loop) of one tuning run, or None if it diverged.
Run = tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class SearchAxis:
    """One searched coordinate: the interval of a grid axis.

    Attributes
    ----------
    name : str
        The grid axis.
    low, high : float
        Smallest and largest value of the grid axis.
    log : bool
        Searched on a log scale (both ends > 0).
    """

    name: str
    low: float
    high: float
    log: bool

    def value(self, u: float) -> float:
        """The axis value at unit coordinate ``u``.

        Parameters
        ----------
        u : float
            In [0, 1].

        Returns
        -------
        float
            ``low (high/low)^u`` on a log axis, ``low + u (high - low)`` otherwise.
        """
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + u * (self.high - self.low))

    def unit(self, value: float) -> float:
        """The unit coordinate of ``value``, the inverse of :meth:`value`.

        Parameters
        ----------
        value : float
            In ``[low, high]``.

        Returns
        -------
        float
            In [0, 1] (0 for an axis of one value).
        """
        if self.high == self.low:
            return 0.0
        if self.log:
            u = np.log(float(value) / self.low) / np.log(self.high / self.low)
        else:
            u = (float(value) - self.low) / (self.high - self.low)
        return float(min(max(u, 0.0), 1.0))


@dataclass(frozen=True)
class SearchSettings:
    """How much the search may simulate, and its seed.

    Attributes
    ----------
    sobol_log2 : int
        ``m``: the first stage evaluates ``2^m`` Sobol points.
    polish_evaluations : int
        Largest number of Nelder-Mead evaluations of the second stage.
    seed : int
        Seed of the Sobol scrambling.
    """

    sobol_log2: int = 4
    polish_evaluations: int = 24
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("sobol_log2", "polish_evaluations", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ParameterError(f"{name} must be a non-negative integer, got {value!r}")

    @property
    def max_evaluations(self) -> int:
        """Largest number of simulations of one search.

        Returns
        -------
        int
            ``2^sobol_log2 + polish_evaluations``.
        """
        return 2 ** self.sobol_log2 + self.polish_evaluations

    def as_dict(self) -> dict:
        """The settings as plain values (recorded with a result and in its fingerprint).

        Returns
        -------
        dict
            Every field.
        """
        return asdict(self)


@dataclass(frozen=True)
class SearchOutcome:
    """The best point of a search.

    Attributes
    ----------
    coords : dict
        ``{axis: value}`` of the best point.
    run : tuple of ndarray or None
        Its (rms, max|u|) per loop; None if every point failed.
    objective : float
        Its :func:`penalised_objective`.
    feasible : bool
        The run kept ``max |u_i| <= B_i`` on every loop.
    at_edge : list of str
        Axes whose best coordinate lies at an end of the box.
    n_evaluations : int
        Points simulated (repeats not counted).
    n_feasible : int
        Of those, the feasible ones.
    """

    coords: dict
    run: Run
    objective: float
    feasible: bool
    at_edge: list
    n_evaluations: int
    n_feasible: int


def search_space(grid: TuningGrid) -> tuple[SearchAxis, ...]:
    """The box searched for a controller: its grid's axes from their smallest to largest value.

    Parameters
    ----------
    grid : TuningGrid
        The controller's grid (:data:`fvsafc.control.registry.CONTROLLERS`).

    Returns
    -------
    tuple of SearchAxis
        In the grid's axis order; empty for a grid without axes (not tuned).
    """
    out = []
    for name, values in grid.axes.items():
        lo, hi = float(min(values)), float(max(values))
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ParameterError(f"grid axis {name!r} must hold finite values, got {values}")
        out.append(SearchAxis(name, lo, hi, lo > 0))
    return tuple(out)


def identity_point(grid: TuningGrid) -> dict | None:
    """The point where every coordinate is 1, if every axis of ``grid`` holds the value 1.

    Axes that all hold 1 are scales of given gains (``fvsafc-tuned`` scales the FVSAFC gains):
    their identity point is the given design itself. Evaluating it first makes the tuned
    design no worse than the given one on the tuning run.

    Parameters
    ----------
    grid : TuningGrid
        A controller's grid.

    Returns
    -------
    dict or None
        ``{axis: 1.0}``, or None if some axis lacks the value 1 (or there is no axis).
    """
    if not grid.axes or not all(1.0 in values for values in grid.axes.values()):
        return None
    return {name: 1.0 for name in grid.axes}


def below(value: float, limit: float) -> float:
    """``value`` itself up to ``limit / 10``, compressed monotonically below ``limit`` beyond.

    Nelder-Mead compares values only, so a monotone map leaves its path unchanged wherever it
    is the identity, and beyond the knee it keeps the order of the points.

    Parameters
    ----------
    value : float
        A non-negative objective (``inf`` allowed).
    limit : float
        The value of the next tier, which the result stays below.

    Returns
    -------
    float
        ``value`` if ``value <= limit / 10``, else ``knee + log1p(value - knee)``, at most
        ``0.9 limit``.
    """
    knee = limit / 10.0
    if value <= knee:
        return float(value)
    return min(knee + math.log1p(value - knee), 0.9 * limit)


def penalised_objective(run: Run, budget: Sequence[float],
                        weights: Sequence[float] | None = None) -> tuple[float, bool]:
    """The objective of one run and whether it kept the budget (see the module notes).

    Parameters
    ----------
    run : tuple of ndarray or None
        (rms per loop, max|u| per loop) of the tuning run; None if it diverged.
    budget : sequence of float
        ``B_i`` per loop.
    weights : sequence of float, optional
        ``w_i`` of ``J``; default 1 on every loop (the paper's sum).

    Returns
    -------
    objective : float
        ``J = sum_i w_i RMS_i`` (:func:`fvsafc.studies.objective.weighted_objective`) when
        feasible; ``OVER_BUDGET (1 + excess)`` over budget; ``FAILED`` for a failed run. A
        ``J`` above ``OVER_BUDGET / 10`` and an over-budget value above ``FAILED / 10`` are
        compressed by :func:`below`, so each tier stays below the next.
    feasible : bool
        ``max |u_i| <= B_i`` on every loop.
    """
    if run is None:
        return FAILED, False
    rms, umax = (np.asarray(v, dtype=float) for v in run)
    b = np.asarray(budget, dtype=float)
    if not (np.all(np.isfinite(rms)) and np.all(np.isfinite(umax))):
        return FAILED, False
    if np.all(umax <= b):
        j = weighted_objective(rms, [1.0] * len(rms) if weights is None else weights)
        return below(j, OVER_BUDGET), True
    return below(OVER_BUDGET * (1.0 + float(np.max(umax / b - 1.0))), FAILED), False


def search(evaluate: Callable[[Mapping[str, float]], Run], space: Sequence[SearchAxis],
           budget: Sequence[float], settings: SearchSettings = SearchSettings(),
           start_points: Sequence[Mapping[str, float]] = (),
           weights: Sequence[float] | None = None) -> SearchOutcome:
    """Minimise :func:`penalised_objective` over ``space``: Sobol points, then Nelder-Mead.

    Parameters
    ----------
    evaluate : callable
        ``coords -> (rms, max|u|) per loop or None``: one tuning run at the point
        (None: diverged, or no design at that point).
    space : sequence of SearchAxis
        The box, at least one axis.
    budget : sequence of float
        ``B_i`` per loop.
    settings : SearchSettings
        Evaluations and seed.
    start_points : sequence of mapping
        Points ``{axis: value}`` inside the box evaluated first, at exactly these values
        (such as :func:`identity_point`).
    weights : sequence of float, optional
        ``w_i`` of ``J`` (:func:`fvsafc.studies.objective.objective_weights`); default 1 on
        every loop.

    Returns
    -------
    SearchOutcome
        The best point evaluated.
    """
    from scipy.optimize import minimize
    from scipy.stats import qmc

    d = len(space)
    if d == 0:
        raise ParameterError("the search needs at least one axis")
    memo: dict[tuple, tuple[float, bool, Run, dict]] = {}
    order: list[tuple] = []

    def objective(u, exact: Mapping[str, float] | None = None) -> float:
        key = tuple(round(min(max(float(v), 0.0), 1.0), 12) for v in u)
        if key not in memo:
            coords = ({ax.name: float(exact[ax.name]) for ax in space} if exact is not None
                      else {ax.name: ax.value(v) for ax, v in zip(space, key)})
            run = evaluate(coords)
            value, ok = penalised_objective(run, budget, weights)
            memo[key] = (value, ok, run, coords)
            order.append(key)
        return memo[key][0]

    for point in start_points:
        outside = [ax.name for ax in space if not ax.low <= point[ax.name] <= ax.high]
        if outside:
            raise ParameterError(f"start point {dict(point)} lies outside the box on {outside}")
        objective([ax.unit(point[ax.name]) for ax in space], exact=point)
    sobol = qmc.Sobol(d, scramble=True, seed=settings.seed)
    for u in sobol.random_base2(settings.sobol_log2):
        objective(u)
    start = np.array(min(order, key=lambda k: (memo[k][0], order.index(k))))
    if settings.polish_evaluations > 0:
        simplex = [start]
        for j in range(d):
            step = SIMPLEX_STEP if start[j] + SIMPLEX_STEP <= 1.0 else -SIMPLEX_STEP
            vertex = start.copy()
            vertex[j] += step
            simplex.append(vertex)
        remaining = settings.polish_evaluations
        budgeted = _Budgeted(objective, memo, remaining)
        try:
            minimize(budgeted, start, method="Nelder-Mead", bounds=[(0.0, 1.0)] * d,
                     options={"initial_simplex": np.array(simplex), "maxfev": remaining,
                              "xatol": EDGE_TOLERANCE, "fatol": 0.0})
        except _BudgetSpent:
            pass
    best = min(order, key=lambda k: (memo[k][0], order.index(k)))
    value, ok, run, coords = memo[best]
    edge = [ax.name for ax, v in zip(space, best)
            if ax.high > ax.low and (v <= EDGE_TOLERANCE or v >= 1.0 - EDGE_TOLERANCE)]
    return SearchOutcome(coords=coords, run=run, objective=float(value), feasible=ok,
                         at_edge=edge, n_evaluations=len(order),
                         n_feasible=sum(1 for k in order if memo[k][1]))


class _BudgetSpent(Exception):
    """Nelder-Mead asked for a new simulation after its evaluations were spent."""


class _Budgeted:
    """The objective, counting only new simulations against the polish budget.

    scipy's ``maxfev`` counts repeated points too (and may overshoot by a simplex step);
    counting here keeps the bound of the module notes exact.
    """

    def __init__(self, objective, memo, remaining: int) -> None:
        self.objective, self.memo, self.remaining = objective, memo, remaining

    def __call__(self, u) -> float:
        key = tuple(round(min(max(float(v), 0.0), 1.0), 12) for v in u)
        if key not in self.memo:
            if self.remaining <= 0:
                raise _BudgetSpent
            self.remaining -= 1
        return self.objective(u)

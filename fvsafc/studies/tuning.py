"""Reproducible gain tuning for the comparison: the same procedures for every controller.

Two procedures, both under FVSAFC's max |u| budget, both seeded and cached:

- ``grid-per-loop`` (:data:`PROCEDURE`) for the paper's examples (a key of
  :data:`fvsafc.examples.registry.EXAMPLES`): the fixed grids below, as published with the
  suite's results;
- ``search-shared`` (:data:`SEARCH_PROCEDURE`) for any other plant (an
  :class:`~fvsafc.examples.registry.Example` that is not in the table, such as one built from an
  experiment file): pole placement on the plant's linearisation and a seeded search, below.

:func:`tune` picks the procedure from the example (:func:`tuning_procedure`); ``procedure=``
overrides it. Every function here takes the example as a name or as an ``Example``.

Procedure ``grid-per-loop`` (version :data:`PROCEDURE_VERSION`):

1. **Budget.** Run FVSAFC with the paper's gains on the example's nominal plant, seed
   :data:`TUNING_SEED` (a file's own seed and weights seed), ``t_final`` (10 s) and take
   ``B_i = max |u_i|`` per loop: no tuned controller may use more control amplitude than the
   paper's controller did on the same run.
2. **Grid.** Each controller has a small full-factorial grid (its
   :class:`~fvsafc.control.registry.TuningGrid` in :data:`fvsafc.control.registry.CONTROLLERS`,
   at most 60 points, listed below). A grid point is applied to both loops at once (gains that
   scale with the budget, such as ``K``, use each loop's own ``B_i``), and simulated once on the
   same nominal run and seed as the budget.
3. **Per-loop choice.** For each loop ``i`` the feasible points are those that did not diverge
   and kept ``max |u_i| <= B_i``; the loop takes the feasible point of least ``RMS_i`` (ties:
   the first in grid order). If no point is feasible, the one with the least ratio
   ``max |u_i| / B_i`` is taken and the loop is flagged infeasible.
4. **Verification.** The per-loop choices are combined and simulated once more (the loops are
   coupled through the plant). The combination is kept if it is feasible on every loop and its
   objective ``J = sum_i w_i RMS_i`` (:mod:`fvsafc.studies.objective`: ``RMS_1 + RMS_2`` on
   the paper's examples) is no worse than that of the best grid point feasible on every loop;
   otherwise that shared point is used.

So at most 61 simulations per controller and example (60 grid points, one verification), plus
the budget run shared by all controllers. Results are cached as JSON (atomic write) under
``<cache dir>/tuning/``, keyed by example, controller, eps source, procedure version, horizon and
seed, with a fingerprint of the grid and the budget: a change of either re-tunes.

Procedure ``search-shared`` (version :data:`SEARCH_VERSION`), for any plant:

1. **Budget.** As above, with the plant's own FVSAFC gains (``paper_gains`` of its
   ``Example``: the gains of its experiment file) on its nominal plant, over the tuning horizon
   (default :data:`USER_TUNING_T_FINAL`, shorter than the paper's 10 s so that it stays cheap).
2. **Surface by pole placement.** Loop ``i``'s error dynamics are linearised,
   ``e_i'' ~ a_i e_i + b_i e_i' + v_i`` (:func:`fvsafc.control.surface_design.
   linearised_error_dynamics`: the delay-free Jacobian of ``f_i + g_i`` along the reference,
   mean over :data:`LINEARISATION_SAMPLES` times of the horizon). A boundary-layer design with
   slow pole ``p`` places the poles ``-p``, ``-LAYER_POLE`` of that loop with
   :func:`control.place` (:func:`fvsafc.control.surface_design.surface_design`), which fixes
   ``c`` and the layer gain ``lam = K/Phi``.
3. **Seeded search.** The controller's grid axes span a box (slow pole, ``K`` as a fraction of
   ``B_i``, ``gamma``, scales of the paper's gains, ...); one point of the box is applied to every
   loop (``K = f B_i`` with each loop's budget, ``c`` from each loop's linearisation), simulated on
   the nominal run, seed :data:`TUNING_SEED`, and scored by ``J = sum_i w_i RMS_i`` subject to
   ``max |u_i| <= B_i`` on every loop (a penalty ranks every infeasible point last).
   :func:`fvsafc.studies.tuning_search.search` minimises it: the identity point of a grid of
   scales first (``fvsafc-tuned``: the plant's own FVSAFC gains, so the tuned design is no
   worse on the tuning run), 16 scrambled Sobol points (seed
   :attr:`~fvsafc.studies.tuning_search.SearchSettings.seed`), then Nelder-Mead from the best
   (at most 24 more runs). The best point evaluated is kept; if none is feasible, the least
   excess over budget is kept and flagged infeasible. At most 40 simulations per controller
   (41 with the identity point).

Its results are cached like the grid's, under a file name that carries the fingerprint, which
also hashes the plant's symbolic source (``f``, ``g``, ``tau``, ``d``, ``x0``, coefficients and
their scenarios), references, basis and FVSAFC gains, the box, the linearisation, the search
settings, the sources of this module and of everything it imports (controllers, surface design,
simulator) and the scipy version: any change re-tunes. ``docs/tuning.md`` describes both
procedures.

The grids are those of :mod:`fvsafc.control.tuning_grid` (its notes list them), re-exported
here.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import asdict
from functools import lru_cache

import numpy as np

from fvsafc.codegen import loader
from fvsafc.common.checks import real_number
from fvsafc.common.errors import ParameterError
from fvsafc.common.progress import bar as progress_bar
from fvsafc.control.registry import build_controllers, controller_spec
from fvsafc.control.surface_design import linearised_error_dynamics
from fvsafc.control.tuning_grid import (
    ABLATION_GAMMAS,
    GD_GAMMAS,
    K_FRACTIONS,
    K_SCALES,
    LAYER_POLE,
    LINEAR_REACH_GAINS,
    SGN_K_FRACTIONS,
    SIGMA1_SCALES,
    SIGMA2_SCALES,
    SLOW_POLES,
)
from fvsafc.examples.registry import EXAMPLES, Example
from fvsafc.examples.setup import example_setup
from fvsafc.simulation.simulator import SimulationDiverged, simulate
from fvsafc.studies.objective import objective_weights, weighted_objective, weighting
from fvsafc.studies.tuning_result import (
    TuningResult,
    cache_path,
    fingerprint_of,
    read_cached,
    setup_source,
    tuning_cache_dir,
    write_cached,
)
from fvsafc.studies.tuning_search import SearchSettings, identity_point, search, search_space

__all__ = ["TuningFailed", "PROCEDURE", "PROCEDURE_VERSION", "SEARCH_PROCEDURE", "SEARCH_VERSION",
           "TUNING_SEED", "PAPER_TUNING_T_FINAL", "USER_TUNING_T_FINAL", "LINEARISATION_SAMPLES",
           "SEARCH_SETTINGS", "QUICK_SEARCH_SETTINGS", "TuningResult", "budget", "tune",
           "tuned_gains", "grid_points", "tuning_cache_dir", "tuning_procedure", "tuning_horizon",
           "is_built_in", "weights",
           "LAYER_POLE", "SLOW_POLES", "K_FRACTIONS", "SGN_K_FRACTIONS", "GD_GAMMAS", "K_SCALES",
           "SIGMA1_SCALES", "SIGMA2_SCALES", "ABLATION_GAMMAS", "LINEAR_REACH_GAINS"]

PROCEDURE = "grid-per-loop"
#: Bump whenever the procedure or a grid changes meaning (old cache files are then ignored).
PROCEDURE_VERSION = 1
#: The procedure for any plant that is not one of the paper's examples.
SEARCH_PROCEDURE = "search-shared"
#: Bump whenever the search changes meaning.
SEARCH_VERSION = 1
#: Run of the budget and of every tuning run among the subject's runs: run 0, the paper's seed 0
#: on the examples and a file's own seed and weights seed (weights U[0, 1], scenario noise).
TUNING_SEED = 0
#: Horizon (s) of the tuning runs on the paper's examples (their published results).
PAPER_TUNING_T_FINAL = 10.0
#: Horizon (s) of the tuning runs on any other plant: the transient and most of a period of a
#: reference of ~1 rad/s, short enough that a report --quick tunes in seconds.
USER_TUNING_T_FINAL = 5.0
#: Times on the horizon at which the loop's Jacobian is averaged (step 2 of the search).
LINEARISATION_SAMPLES = 101
#: Evaluations and seed of the search (16 Sobol points, then at most 24 Nelder-Mead runs).
SEARCH_SETTINGS = SearchSettings(sobol_log2=4, polish_evaluations=24, seed=0)
#: A smaller search for quick studies (8 Sobol points, at most 8 Nelder-Mead runs): cached
#: under its own fingerprint, so it never stands in for the full search.
QUICK_SEARCH_SETTINGS = SearchSettings(sobol_log2=3, polish_evaluations=8, seed=0)

#: An example by name, or as an Example (a plant of one's own).
ExampleLike = str | Example


def is_built_in(example: ExampleLike) -> bool:
    """Whether ``example`` is one of the paper's examples (a name or the registry's object).

    Parameters
    ----------
    example : str or Example
        A key of :data:`fvsafc.examples.registry.EXAMPLES` or an example object.

    Returns
    -------
    bool
        True for a name, or for the very object of :data:`~fvsafc.examples.registry.EXAMPLES`
        (an ``Example`` built elsewhere under the same name is not built in).
    """
    if isinstance(example, str):
        return True
    return EXAMPLES.get(example.name) is example


def _key(example: ExampleLike) -> ExampleLike:
    """The name of a built-in example (one cache for both spellings), the object otherwise."""
    if isinstance(example, str):
        example_setup(example)  # an unknown name fails here, with the known ones
        return example
    return example.name if is_built_in(example) else example


def tuning_procedure(example: ExampleLike) -> str:
    """The procedure :func:`tune` runs on ``example`` by default.

    Parameters
    ----------
    example : str or Example
        The example.

    Returns
    -------
    str
        :data:`PROCEDURE` for the paper's examples, :data:`SEARCH_PROCEDURE` for any other.
    """
    return PROCEDURE if is_built_in(example) else SEARCH_PROCEDURE


def tuning_horizon(example: ExampleLike, t_final: float | None = None) -> float:
    """The horizon (s) of the budget and tuning runs.

    Parameters
    ----------
    example : str or Example
        The example.
    t_final : float, optional
        Explicit horizon, > 0.

    Returns
    -------
    float
        ``t_final``, else :data:`PAPER_TUNING_T_FINAL` for the paper's examples and
        :data:`USER_TUNING_T_FINAL` for any other plant.
    """
    if t_final is None:
        return PAPER_TUNING_T_FINAL if is_built_in(example) else USER_TUNING_T_FINAL
    t_final = real_number("tuning t_final", t_final)
    if not (np.isfinite(t_final) and t_final > 0):
        raise ParameterError(f"tuning t_final must be > 0, got {t_final}")
    return t_final


def grid_points(example: ExampleLike, controller: str, budget_values: Sequence[float]
                ) -> list[tuple[dict, list[dict]]]:
    """The tuning grid of ``controller`` on ``example`` (surfaces on the double integrator).

    Parameters
    ----------
    example : str or Example
        The example (its paper gains start the fvsafc family's grids).
    controller : str
        A name of :data:`fvsafc.control.registry.CONTROLLERS`.
    budget_values : sequence of float
        The max |u| budget per loop.

    Returns
    -------
    list of (dict, list of dict)
        Per grid point, its coordinates and the gains of every loop.
    """
    grid = controller_spec(controller).grid
    return list(grid.points(example_setup(example).paper_gains, tuple(budget_values)))


@lru_cache(maxsize=1)
def _tuning_sources_digest() -> str:
    """Digest of this module and of every package module it imports (controllers, grids,
    surface design, search, examples, simulator), and of the scipy version the search uses."""
    import scipy

    return loader.source_digest(__name__, extra=scipy.__version__)


def _cached_generator_digest() -> str:
    from fvsafc.simulation.simulator import _cached_generator_digest as digest

    return digest()


def _fingerprint(example: str, controller: str, eps_source: str, t_final: float, seed: int,
                 budget_values, points, extra: dict | None = None) -> str:
    payload = {"example": example, "controller": controller, "eps": eps_source,
               "t_final": t_final, "seed": seed, "budget": list(budget_values),
               "procedure": PROCEDURE,
               "version": PROCEDURE_VERSION,
               # A change to the simulator or its kernels invalidates cached tunings, and so
               # does one to the tuning's own code (its grids and constants).
               "simulator": _cached_generator_digest(),
               "sources": _tuning_sources_digest(),
               "points": [coords for coords, _ in points]}
    # The paper's examples keep the payload above (and so their published fingerprints).
    return fingerprint_of(payload if extra is None else {**payload, **extra})


# ----------------------------------------------------------------------------- runs
def _run(example: ExampleLike, controller: str, gains, eps_source: str, t_final: float,
         seed: int):
    """(rms per loop, max|u| per loop) or None if the run diverged.

    ``seed`` is the run's index k among the subject's runs (:meth:`Example.study_seeds`):
    scenario seed ``setup.seed + k``, weights seed ``setup.weights_seed + k``, so the budget run
    (k = 0) is the run ``fvsafc simulate FILE`` shows, and the paper's seed 0 on the examples.
    """
    setup = example_setup(example)
    scenario, weights = setup.study_seeds(seed + 1)[seed]
    try:
        ctrls = build_controllers(setup, controller, gains, eps_source)
        # A user plant's own period, substeps, band and bound (the examples: the defaults).
        res = simulate(setup.plant("nominal"), ctrls, t_final, seed=scenario,
                       weights_seed=weights, throw=True, **setup.run_options())
    except SimulationDiverged:
        return None
    return np.array(res.metrics.rms), np.array(res.metrics.max_abs_u)


class TuningFailed(ParameterError):
    """A tuning that cannot be made on this plant: FVSAFC's own run, which sets the budget,
    diverges, or every candidate of a baseline does. A property of the plant and gains given,
    reported in one line like any refused input."""


@lru_cache(maxsize=16)
def _budget_cached(example: ExampleLike, eps_source: str, t_final: float, seed: int) -> tuple:
    out = _run(example, "fvsafc", {}, eps_source, t_final, seed)
    name = example if isinstance(example, str) else example.name
    gains = "the paper's gains" if is_built_in(example) else "the file's gains"
    if out is None:
        raise TuningFailed(f"the budget run (fvsafc with {gains}, {name}, {t_final:g} s) "
                           "diverged: there is no max |u| budget to tune the baselines under")
    if not all(np.isfinite(v) and v > 0 for v in out[1]):
        raise TuningFailed(f"the budget run (fvsafc with {gains}, {name}) gave max |u| = "
                           f"{list(out[1])}: no budget to tune under")
    # The budget, and FVSAFC's RMS_i: the scale of loop i in J where loops differ in unit.
    return tuple(float(v) for v in out[1]), tuple(float(v) for v in out[0])


def budget(example: ExampleLike, *, eps_source: str = "oracle", t_final: float | None = None,
           seed: int = TUNING_SEED) -> tuple[float, ...]:
    """The max |u| budget of step 1: FVSAFC (15) with the paper's gains on the tuning run.

    Parameters
    ----------
    example : str or Example
        The example (nominal plant); for a plant of one's own, its ``paper_gains`` are the
        FVSAFC gains of its file.
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    t_final : float, optional
        Horizon (s); default :func:`tuning_horizon`.
    seed : int
        Seed of the run.

    Returns
    -------
    tuple of float
        ``max |u_i|`` per loop.
    """
    return _budget_cached(_key(example), eps_source, tuning_horizon(example, t_final),
                          int(seed))[0]


def weights(example: ExampleLike, *, eps_source: str = "oracle", t_final: float | None = None,
            seed: int = TUNING_SEED) -> tuple[tuple[float, ...], str]:
    """The weights of ``J = sum_i w_i RMS_i`` (:mod:`fvsafc.studies.objective`) and their rule.

    Parameters
    ----------
    example : str or Example
        The example; its plant's units and ``tuning_weights`` choose the rule.
    eps_source, t_final, seed
        As in :func:`budget`, whose run gives FVSAFC's RMS per loop.

    Returns
    -------
    weights : tuple of float
        One per loop: 1 on loops of one unit, ``1/RMS_i`` of the budget run on loops of
        different units, or the example's own.
    rule : str
        Of :data:`fvsafc.studies.objective.WEIGHTINGS`.
    """
    plant, given = example_setup(example).plant("nominal"), example_setup(example).tuning_weights
    units = plant.units or ("",) * plant.n_loops   # no units stated: one (unnamed) unit
    rule = weighting(units, given)
    rms = () if rule != "fvsafc_rms" else _budget_cached(
        _key(example), eps_source, tuning_horizon(example, t_final), int(seed))[1]
    return objective_weights(units, rms, given), rule


def tune(example: ExampleLike, controller: str, *, eps_source: str = "oracle",
         t_final: float | None = None, seed: int = TUNING_SEED,
         cache_dir: str | os.PathLike | None = None, use_cache: bool = True,
         procedure: str | None = None, settings: SearchSettings = SEARCH_SETTINGS
         ) -> TuningResult:
    """Tune ``controller`` on ``example`` by a procedure of this module (cached).

    Parameters
    ----------
    example : str or Example
        A key of :data:`fvsafc.examples.registry.EXAMPLES`, or a plant of one's own as an
        :class:`~fvsafc.examples.registry.Example` (its ``paper_gains`` are its FVSAFC gains).
    controller : str
        A name of :data:`fvsafc.control.registry.CONTROLLERS`; ``fvsafc`` returns the paper's
        gains with their objective (its grid has no axes: no search).
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    t_final : float, optional
        Horizon of the budget and tuning runs (s); default :func:`tuning_horizon` (10 s on the
        paper's examples, :data:`USER_TUNING_T_FINAL` on any other plant).
    seed : int
        Seed of the budget and tuning runs.
    cache_dir : path, optional
        Directory of the JSON results (default ``<fvsafc cache>/tuning``).
    use_cache : bool
        Read a matching cached result; the new result is written either way.
    procedure : {"grid-per-loop", "search-shared"}, optional
        Default :func:`tuning_procedure`: the grid on the paper's examples, the search on any
        other plant.
    settings : SearchSettings
        Evaluations and seed of ``search-shared`` (default :data:`SEARCH_SETTINGS`;
        :data:`QUICK_SEARCH_SETTINGS` for a quick study); unused by ``grid-per-loop``.

    Returns
    -------
    TuningResult
        The kept gains with their run on the tuning scenario.
    """
    setup = example_setup(example)
    key = _key(example)
    t_final = tuning_horizon(example, t_final)
    procedure = tuning_procedure(example) if procedure is None else procedure
    if procedure == SEARCH_PROCEDURE:
        return _tune_by_search(setup, key, controller, eps_source, t_final, int(seed),
                               cache_dir, use_cache, settings)
    if procedure != PROCEDURE:
        raise ParameterError(f"procedure must be {PROCEDURE!r} or {SEARCH_PROCEDURE!r}, "
                             f"got {procedure!r}")
    return _tune_by_grid(setup, key, controller, eps_source, t_final, int(seed), cache_dir,
                         use_cache)


def _tune_by_grid(setup: Example, key: ExampleLike, controller: str, eps_source: str,
                  t_final: float, seed: int, cache_dir, use_cache: bool) -> TuningResult:
    """Procedure ``grid-per-loop`` (module notes)."""
    example = key
    start = time.perf_counter()
    grid = controller_spec(controller).grid
    b = budget(example, eps_source=eps_source, t_final=t_final, seed=seed)
    w, rule = weights(example, eps_source=eps_source, t_final=t_final, seed=seed)
    points = grid_points(example, controller, b)
    built_in = is_built_in(example)
    # A plant of one's own on the grid (asked for explicitly) is told apart by its source.
    extra = None if built_in else {"setup": setup_source(setup), "weights": [rule, *w]}
    fp = _fingerprint(setup.name, controller, eps_source, t_final, int(seed), b, points, extra)
    path = cache_path(tuning_cache_dir(cache_dir), setup.name, controller, eps_source,
                      t_final, int(seed), fingerprint=None if built_in else fp)
    cached = read_cached(path, fp) if use_cache else None
    if cached is not None:
        return cached
    n_loops = len(b)
    budget_arr = np.array(b)
    with progress_bar(len(points), f"tuning {controller} on {setup.name}",
                      unit="point") as shown:
        runs = []
        for _, gains in points:
            runs.append(_run(key, controller, gains, eps_source, t_final, seed))
            shown.update(1)
    n_sims = len(points)

    chosen, feasible = [], []
    for i in range(n_loops):
        ok = [k for k, r in enumerate(runs) if r is not None and r[1][i] <= budget_arr[i]]
        if ok:
            chosen.append(min(ok, key=lambda k: (runs[k][0][i], k)))
            feasible.append(True)
        else:
            alive = [k for k, r in enumerate(runs) if r is not None]
            if not alive:
                raise TuningFailed(f"every grid point of {controller!r} diverged on {setup.name}")
            chosen.append(min(alive, key=lambda k: (runs[k][1][i] / budget_arr[i], k)))
            feasible.append(False)

    shared_ok = [k for k, r in enumerate(runs)
                 if r is not None and np.all(r[1] <= budget_arr)]
    best_shared = (min(shared_ok, key=lambda k: (weighted_objective(runs[k][0], w), k))
                   if shared_ok else None)
    gains = [points[chosen[i]][1][i] for i in range(n_loops)]
    coords = [points[chosen[i]][0] for i in range(n_loops)]
    fallback = False
    if len(set(chosen)) == 1:
        result_run = runs[chosen[0]]
    else:
        result_run = _run(key, controller, gains, eps_source, t_final, seed)
        n_sims += 1
        combo_ok = result_run is not None and bool(np.all(result_run[1] <= budget_arr))
        if best_shared is not None and (
                not combo_ok or weighted_objective(result_run[0], w)
                > weighted_objective(runs[best_shared][0], w)):
            fallback = True
            gains = list(points[best_shared][1])
            coords = [points[best_shared][0]] * n_loops
            result_run = runs[best_shared]
        elif result_run is None:
            raise TuningFailed(f"the tuned combination of {controller!r} diverged on {setup.name} "
                               f"and no grid point is feasible on every loop")
    rms, umax = result_run
    result = TuningResult(
        example=setup.name, controller=controller, eps_source=eps_source, procedure=PROCEDURE,
        version=PROCEDURE_VERSION, fingerprint=fp, t_final=t_final, seed=int(seed),
        grid=grid.description(),
        gains=[{k: float(v) for k, v in g.items()} for g in gains], coordinates=coords,
        objective=weighted_objective(rms, w), rms=[float(v) for v in rms],
        max_abs_u=[float(v) for v in umax], budget=[float(v) for v in b],
        feasible=[bool(v) and bool(umax[i] <= budget_arr[i]) for i, v in enumerate(feasible)],
        weights=list(w), weighting=rule,
        shared_fallback=fallback, at_grid_edge=[grid.at_edge(c) for c in coords],
        n_simulations=n_sims,
        wall_time_s=time.perf_counter() - start)
    write_cached(path, result)
    return result


def _tune_by_search(setup: Example, key: ExampleLike, controller: str, eps_source: str,
                    t_final: float, seed: int, cache_dir, use_cache: bool,
                    settings: SearchSettings) -> TuningResult:
    """Procedure ``search-shared`` (module notes)."""
    start = time.perf_counter()
    grid = controller_spec(controller).grid
    b = budget(key, eps_source=eps_source, t_final=t_final, seed=seed)
    w, rule = weights(key, eps_source=eps_source, t_final=t_final, seed=seed)
    space = search_space(grid)
    lin = None
    if space and grid.takes_linearisation:
        lin = [list(ab) for ab in linearised_error_dynamics(
            setup.plant("nominal"), setup.references,
            np.linspace(0.0, t_final, LINEARISATION_SAMPLES))]
    firsts = [p for p in (identity_point(grid),) if p is not None]
    record = {"space": [asdict(ax) for ax in space], "settings": settings.as_dict(),
              "start_points": firsts, "linearisation": lin,
              "max_simulations": settings.max_evaluations + len(firsts) if space else 1}
    fp = _fingerprint(setup.name, controller, eps_source, t_final, seed, b, [], {
        "procedure": SEARCH_PROCEDURE, "version": SEARCH_VERSION, "setup": setup_source(setup),
        "search": record, "sources": _tuning_sources_digest(), "weights": [rule, *w]})
    path = cache_path(tuning_cache_dir(cache_dir), setup.name, controller, eps_source, t_final,
                      seed, SEARCH_PROCEDURE, SEARCH_VERSION, fp)
    cached = read_cached(path, fp) if use_cache else None
    if cached is not None:
        return cached

    def gains_at(coords) -> list[dict]:
        return [grid.gains(coords, b[i], setup.paper_gains[i], None if lin is None else lin[i])
                for i in range(setup.n_loops)]

    def evaluate(coords):
        try:
            gains = gains_at(coords)
        except ParameterError:
            return None  # no real surface for these poles on this plant: ranked last
        return _run(key, controller, gains, eps_source, t_final, seed)

    if space:
        outcome = search(evaluate, space, b, settings, firsts, weights=w)
        coords, run, n_sims, n_ok = (outcome.coords, outcome.run, outcome.n_evaluations,
                                     outcome.n_feasible)
        edge = outcome.at_edge
    else:
        coords, edge, n_sims = {}, [], 1
        run = evaluate(coords)
        n_ok = int(run is not None and bool(np.all(run[1] <= np.array(b))))
    if run is None:
        raise TuningFailed(f"every point of {controller!r} diverged on {setup.name}")
    rms, umax = run
    n = setup.n_loops
    result = TuningResult(
        example=setup.name, controller=controller, eps_source=eps_source,
        procedure=SEARCH_PROCEDURE, version=SEARCH_VERSION, fingerprint=fp, t_final=t_final,
        seed=seed, grid=grid.description(),
        gains=[{k: float(v) for k, v in g.items()} for g in gains_at(coords)],
        coordinates=[dict(coords) for _ in range(n)], objective=weighted_objective(rms, w),
        rms=[float(v) for v in rms], max_abs_u=[float(v) for v in umax],
        budget=[float(v) for v in b], feasible=[bool(umax[i] <= b[i]) for i in range(n)],
        weights=list(w), weighting=rule,
        shared_fallback=False, at_grid_edge=[list(edge) for _ in range(n)],
        n_simulations=n_sims, wall_time_s=time.perf_counter() - start,
        search={**record, "n_feasible": n_ok})
    write_cached(path, result)
    return result


def tuned_gains(example: ExampleLike, controller: str, *, eps_source: str = "oracle",
                t_final: float | None = None, cache_dir: str | os.PathLike | None = None,
                settings: SearchSettings = SEARCH_SETTINGS) -> list[dict]:
    """Per-loop gains of ``controller`` from :func:`tune` (cached; tuned on first use).

    Parameters
    ----------
    example : str or Example
        The example, as :func:`tune` takes it.
    controller : str
        A name of :data:`fvsafc.control.registry.CONTROLLERS`.
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    t_final : float, optional
        Tuning horizon (s); default :func:`tuning_horizon`.
    cache_dir : path, optional
        Directory of the cached results.
    settings : SearchSettings
        Evaluations and seed of ``search-shared`` (:data:`SEARCH_SETTINGS`, or
        :data:`QUICK_SEARCH_SETTINGS` for a quick study).

    Returns
    -------
    list of dict
        One gain mapping per loop.
    """
    return tune(example, controller, eps_source=eps_source, t_final=t_final,
                cache_dir=cache_dir, settings=settings).gains

"""Reproducible gain tuning for the comparison: the same procedure for every controller.

Procedure ``grid-per-loop`` (version :data:`PROCEDURE_VERSION`):

1. **Budget.** Run FVSAFC with the paper's gains on the example's nominal plant, seed
   :data:`TUNING_SEED`, ``t_final`` (10 s) and take ``B_i = max |u_i|`` per loop: no tuned
   controller may use more control amplitude than the paper's controller did on the same run.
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
   objective ``J = RMS_1 + RMS_2`` is no worse than that of the best grid point feasible on
   every loop; otherwise that shared point is used.

So at most 61 simulations per controller and example (60 grid points, one verification), plus
the budget run shared by all controllers. Results are cached as JSON (atomic write) under
``<cache dir>/tuning/``, keyed by example, controller, eps source, procedure version, horizon and
seed, with a fingerprint of the grid and the budget: a change of either re-tunes.

Grids
-----
The grid constants are those of :mod:`fvsafc.control.registry` (re-exported here):

- Boundary-layer designs (``linear-smc``, ``gd-fuzzy``): slope ``c`` from
  :func:`fvsafc.control.surface_design.surface_design` (``place``, poles ``-c_p``,
  ``-LAYER_POLE``) over the slow poles :data:`SLOW_POLES`; robust gain ``K = f B_i`` for ``f``
  in :data:`K_FRACTIONS`; ``Phi = K / LAYER_POLE`` (the layer gain ``K/Phi`` is the fast pole
  of the design). ``gd-fuzzy`` adds ``gamma`` in :data:`GD_GAMMAS`.
- ``linear-smc-sgn``: the same slopes, ``K = f B_i`` for ``f`` in :data:`SGN_K_FRACTIONS`.
- ``fvsafc-tuned``: the paper's gains with ``k1, k2`` scaled by :data:`K_SCALES` and ``sigma1``,
  ``sigma2`` by :data:`SIGMA1_SCALES`, :data:`SIGMA2_SCALES` (the paper's point is in the grid).
- ``fvsafc-gd``: the paper's gains, ``gamma`` in :data:`ABLATION_GAMMAS`.
- ``fvsafc-linear-reach``: the paper's gains, ``k`` in :data:`LINEAR_REACH_GAINS`.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from fvsafc.codegen import loader
from fvsafc.common.files import write_json_atomic
from fvsafc.common.progress import bar as progress_bar
from fvsafc.control.registry import build_controllers, controller_spec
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
from fvsafc.examples.setup import example_setup
from fvsafc.simulation.simulator import SimulationDiverged, simulate

__all__ = ["PROCEDURE", "PROCEDURE_VERSION", "TUNING_SEED", "TuningResult", "budget", "tune",
           "tuned_gains", "grid_points", "tuning_cache_dir", "LAYER_POLE", "SLOW_POLES",
           "K_FRACTIONS", "SGN_K_FRACTIONS", "GD_GAMMAS", "K_SCALES", "SIGMA1_SCALES",
           "SIGMA2_SCALES", "ABLATION_GAMMAS", "LINEAR_REACH_GAINS"]

PROCEDURE = "grid-per-loop"
#: Bump whenever the procedure or a grid changes meaning (old cache files are then ignored).
PROCEDURE_VERSION = 1
#: Seed of the budget run and of every tuning run (weights U[0, 1], scenario noise).
TUNING_SEED = 0


def grid_points(example: str, controller: str, budget_values: Sequence[float]
                ) -> list[tuple[dict, list[dict]]]:
    """The tuning grid of ``controller`` on ``example``.

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example (its paper gains start the fvsafc family's grids).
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


# ----------------------------------------------------------------------------- results
@dataclass
class TuningResult:
    """Outcome of the procedure for one controller on one example.

    Attributes
    ----------
    example, controller, eps_source : str
        What was tuned.
    procedure : str
        :data:`PROCEDURE`.
    version : int
        :data:`PROCEDURE_VERSION`.
    fingerprint : str
        Hash of the grid, the budget and the simulator: a cached result is reused only if it
        matches.
    t_final : float
        Horizon of the tuning runs (s).
    seed : int
        Seed of the tuning runs.
    grid : dict
        The grid: axes and fixed design constants.
    gains : list of dict
        Per-loop gains, as :func:`fvsafc.control.registry.build_controllers` takes them.
    coordinates : list of dict
        Per-loop grid coordinates chosen (e.g. ``{"slow_pole": 10, "K_fraction": 0.35}``).
    objective : float
        ``J = sum_i RMS_i`` of the kept gains on the tuning run.
    rms, max_abs_u, budget : list of float
        Per loop, on the tuning run; ``max_abs_u <= budget`` where ``feasible``.
    feasible : list of bool
        Per loop, ``max_abs_u <= budget``.
    shared_fallback : bool
        The per-loop combination was replaced by the best shared grid point (step 4).
    at_grid_edge : list of list of str
        Per loop, the coordinates whose chosen value is the smallest or largest of its grid:
        the optimum may lie outside the grid in that direction.
    n_simulations : int
        Grid points plus the verification run (the shared budget run not counted).
    wall_time_s : float
        Time the procedure took (not part of equality).
    """

    example: str
    controller: str
    eps_source: str
    procedure: str
    version: int
    fingerprint: str
    t_final: float
    seed: int
    grid: dict
    gains: list
    coordinates: list
    objective: float
    rms: list
    max_abs_u: list
    budget: list
    feasible: list
    shared_fallback: bool
    at_grid_edge: list
    n_simulations: int
    wall_time_s: float = field(default=0.0, compare=False)

    def as_dict(self) -> dict:
        """The result as plain values.

        Returns
        -------
        dict
            Every field (the layout of the cache files).
        """
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TuningResult:
        """Inverse of :meth:`as_dict`.

        Parameters
        ----------
        data : dict
            As :meth:`as_dict` gives it.

        Returns
        -------
        TuningResult
            Equal to the one written.
        """
        return cls(**data)


def tuning_cache_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    """The directory of cached tuning results (created if missing).

    Parameters
    ----------
    cache_dir : path, optional
        Explicit directory.

    Returns
    -------
    Path
        ``cache_dir``, or ``tuning`` under the fvsafc cache.
    """
    root = Path(cache_dir) if cache_dir is not None else loader.cache_dir() / "tuning"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _cache_path(root: Path, example: str, controller: str, eps_source: str, t_final: float,
                seed: int) -> Path:
    return root / (f"{example}-{controller}-{eps_source}-{PROCEDURE}-v{PROCEDURE_VERSION}"
                   f"-T{t_final:g}-seed{seed}.json")


def _cached_generator_digest() -> str:
    from fvsafc.simulation.simulator import _cached_generator_digest as digest

    return digest()


def _fingerprint(example: str, controller: str, eps_source: str, t_final: float, seed: int,
                 budget_values, points) -> str:
    payload = json.dumps({"example": example, "controller": controller, "eps": eps_source,
                          "t_final": t_final, "seed": seed, "budget": list(budget_values),
                          "procedure": PROCEDURE,
                          "version": PROCEDURE_VERSION,
                          # A change to the simulator or its kernels invalidates cached tunings.
                          "simulator": _cached_generator_digest(),
                          "points": [coords for coords, _ in points]}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------- runs
def _run(example: str, controller: str, gains, eps_source: str, t_final: float, seed: int):
    """(rms per loop, max|u| per loop) or None if the run diverged."""
    setup = example_setup(example)
    try:
        ctrls = build_controllers(setup, controller, gains, eps_source)
        res = simulate(setup.plant("nominal"), ctrls, t_final, seed=seed, throw=True)
    except SimulationDiverged:
        return None
    return np.array(res.metrics.rms), np.array(res.metrics.max_abs_u)


@lru_cache(maxsize=16)
def _budget_cached(example: str, eps_source: str, t_final: float, seed: int) -> tuple:
    out = _run(example, "fvsafc", {}, eps_source, t_final, seed)
    if out is None:
        raise RuntimeError(f"the budget run (fvsafc, paper's gains, {example}) diverged")
    return tuple(float(v) for v in out[1])


def budget(example: str, *, eps_source: str = "oracle", t_final: float = 10.0,
           seed: int = TUNING_SEED) -> tuple[float, ...]:
    """The max |u| budget of step 1: FVSAFC (15) with the paper's gains on the tuning run.

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example (nominal plant).
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    t_final : float
        Horizon (s).
    seed : int
        Seed of the run.

    Returns
    -------
    tuple of float
        ``max |u_i|`` per loop.
    """
    return _budget_cached(example, eps_source, float(t_final), int(seed))


def tune(example: str, controller: str, *, eps_source: str = "oracle", t_final: float = 10.0,
         seed: int = TUNING_SEED, cache_dir: str | os.PathLike | None = None,
         use_cache: bool = True) -> TuningResult:
    """Tune ``controller`` on ``example`` by the procedure of this module (cached).

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example.
    controller : str
        A name of :data:`fvsafc.control.registry.CONTROLLERS`; ``fvsafc`` returns the paper's
        gains with their objective (its grid has no axes: no search).
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    t_final : float
        Horizon of the budget and tuning runs (s).
    seed : int
        Seed of the budget and tuning runs.
    cache_dir : path, optional
        Directory of the JSON results (default ``<fvsafc cache>/tuning``).
    use_cache : bool
        Read a matching cached result; the new result is written either way.

    Returns
    -------
    TuningResult
        The kept gains with their run on the tuning scenario.
    """
    start = time.perf_counter()
    grid = controller_spec(controller).grid
    b = budget(example, eps_source=eps_source, t_final=t_final, seed=seed)
    points = grid_points(example, controller, b)
    fp = _fingerprint(example, controller, eps_source, float(t_final), int(seed), b, points)
    path = _cache_path(tuning_cache_dir(cache_dir), example, controller, eps_source,
                       float(t_final), int(seed))
    if use_cache and path.exists():
        try:
            cached = TuningResult.from_dict(json.loads(path.read_text()))
        except (ValueError, TypeError, KeyError):
            cached = None  # unreadable or an older layout: re-tune
        if cached is not None and cached.fingerprint == fp:
            return cached
    n_loops = len(b)
    budget_arr = np.array(b)
    with progress_bar(len(points), f"tuning {controller} on {example}", unit="point") as shown:
        runs = []
        for _, gains in points:
            runs.append(_run(example, controller, gains, eps_source, t_final, seed))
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
                raise RuntimeError(f"every grid point of {controller!r} diverged on {example}")
            chosen.append(min(alive, key=lambda k: (runs[k][1][i] / budget_arr[i], k)))
            feasible.append(False)

    shared_ok = [k for k, r in enumerate(runs)
                 if r is not None and np.all(r[1] <= budget_arr)]
    best_shared = (min(shared_ok, key=lambda k: (float(np.sum(runs[k][0])), k)) if shared_ok
                   else None)
    gains = [points[chosen[i]][1][i] for i in range(n_loops)]
    coords = [points[chosen[i]][0] for i in range(n_loops)]
    fallback = False
    if len(set(chosen)) == 1:
        result_run = runs[chosen[0]]
    else:
        result_run = _run(example, controller, gains, eps_source, t_final, seed)
        n_sims += 1
        combo_ok = result_run is not None and bool(np.all(result_run[1] <= budget_arr))
        if best_shared is not None and (
                not combo_ok or np.sum(result_run[0]) > np.sum(runs[best_shared][0])):
            fallback = True
            gains = list(points[best_shared][1])
            coords = [points[best_shared][0]] * n_loops
            result_run = runs[best_shared]
        elif result_run is None:
            raise RuntimeError(f"the tuned combination of {controller!r} diverged on {example} "
                               f"and no grid point is feasible on every loop")
    rms, umax = result_run
    result = TuningResult(
        example=example, controller=controller, eps_source=eps_source, procedure=PROCEDURE,
        version=PROCEDURE_VERSION, fingerprint=fp, t_final=float(t_final), seed=int(seed),
        grid=grid.description(),
        gains=[{k: float(v) for k, v in g.items()} for g in gains], coordinates=coords,
        objective=float(np.sum(rms)), rms=[float(v) for v in rms],
        max_abs_u=[float(v) for v in umax], budget=[float(v) for v in b],
        feasible=[bool(v) and bool(umax[i] <= budget_arr[i]) for i, v in enumerate(feasible)],
        shared_fallback=fallback, at_grid_edge=[grid.at_edge(c) for c in coords],
        n_simulations=n_sims,
        wall_time_s=time.perf_counter() - start)
    write_json_atomic(path, result.as_dict(), sort_keys=False)  # gains keep their order
    return result


def tuned_gains(example: str, controller: str, *, eps_source: str = "oracle",
                cache_dir: str | os.PathLike | None = None) -> list[dict]:
    """Per-loop gains of ``controller`` from :func:`tune` (cached; tuned on first use).

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example.
    controller : str
        A name of :data:`fvsafc.control.registry.CONTROLLERS`.
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    cache_dir : path, optional
        Directory of the cached results.

    Returns
    -------
    list of dict
        One gain mapping per loop.
    """
    return tune(example, controller, eps_source=eps_source, cache_dir=cache_dir).gains

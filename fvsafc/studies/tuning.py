"""Reproducible gain tuning for the comparison: the same procedure for every controller.

Procedure ``grid-per-loop`` (version :data:`PROCEDURE_VERSION`):

1. **Budget.** Run FVSAFC with the paper's gains on the example's nominal plant, seed
   :data:`TUNING_SEED`, ``t_final`` (10 s) and take ``B_i = max |u_i|`` per loop: no tuned
   controller may use more control amplitude than the paper's controller did on the same run.
2. **Grid.** Each controller has a small full-factorial grid (:data:`GRIDS`, at most 60 points,
   listed below). A grid point is applied to both loops at once (gains that scale with the
   budget, such as ``K``, use each loop's own ``B_i``), and simulated once on the same nominal
   run and seed as the budget.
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
- Boundary-layer designs (``linear-smc``, ``gd-fuzzy``): slope ``c`` from
  :func:`fvsafc.control.surface_design.surface_design` (``place``, poles ``-c_p``, ``-LAYER_POLE``) over the
  slow poles :data:`SLOW_POLES`; robust gain ``K = f B_i`` for ``f`` in :data:`K_FRACTIONS`;
  ``Phi = K / LAYER_POLE`` (the layer gain ``K/Phi`` is the fast pole of the design).
  ``gd-fuzzy`` adds ``gamma`` in :data:`GD_GAMMAS`.
- ``linear-smc-sgn``: the same slopes, ``K = f B_i`` for ``f`` in :data:`SGN_K_FRACTIONS`.
- ``fvsafc-tuned``: the paper's gains with ``k1, k2`` scaled by :data:`K_SCALES` and ``sigma1``,
  ``sigma2`` by :data:`SIGMA1_SCALES`, :data:`SIGMA2_SCALES` (the paper's point is in the grid).
- ``fvsafc-gd``: the paper's gains, ``gamma`` in :data:`ABLATION_GAMMAS`.
- ``fvsafc-linear-reach``: the paper's gains, ``k`` in :data:`LINEAR_REACH_GAINS`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from fvsafc.codegen import loader
from fvsafc.control.registry import CONTROLLER_NAMES, build_controllers
from fvsafc.examples.setup import example_setup
from fvsafc.control.surface_design import surface_design
from fvsafc.common.errors import ParameterError
from fvsafc.simulation.simulator import SimulationDiverged, simulate

__all__ = ["PROCEDURE", "PROCEDURE_VERSION", "TUNING_SEED", "GRIDS", "TuningResult", "budget", "tune", "tune_all", "tuned_gains", "grid_points", "tuning_cache_dir"]

PROCEDURE = "grid-per-loop"
#: Bump whenever the procedure or a grid changes meaning (old cache files are then ignored).
PROCEDURE_VERSION = 1
#: Seed of the budget run and of every tuning run (weights U[0, 1], scenario noise).
TUNING_SEED = 0

#: Fast pole (1/s) of every boundary-layer design, K/Phi. At the 1 ms sampling the
#: zero-order hold acts like a dt/2 delay, which costs w_gc dt / 2 ~ 0.25 rad of the ~89 deg
#: phase margin of the layer loop (delay margin ~3 ms, see delay_margin_check).
LAYER_POLE = 500.0
#: Slow poles c (1/s) of the linear surface: sliding time constants from 0.4 s down to 25 ms.
SLOW_POLES = (2.5, 5.0, 10.0, 20.0, 40.0)
#: Robust gain K as a fraction of the loop's budget B_i (u also carries -c e' and xd'').
K_FRACTIONS = (0.1, 0.3, 0.6, 0.9)
#: The sgn variant has no layer parameter, so its K grid is finer.
SGN_K_FRACTIONS = (0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9)
#: Gradient-law gains of gd-fuzzy (the weights need gamma >~ 100 to move within seconds).
GD_GAMMAS = (10.0, 300.0, 1e4)
#: Scales of the paper's (k1, k2) and of sigma1, sigma2 for fvsafc-tuned.
K_SCALES = (0.5, 1.0, 2.0)
SIGMA1_SCALES = (0.5, 1.0, 2.0, 4.0)
SIGMA2_SCALES = (0.25, 1.0, 4.0, 16.0)
#: Gradient-law gains of the fvsafc-gd ablation (log grid).
ABLATION_GAMMAS = tuple(10.0 ** p for p in range(-1, 7))
#: Linear reaching-law gains of the fvsafc-linear-reach ablation (log grid, 1-2-5).
LINEAR_REACH_GAINS = (10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0)


# ----------------------------------------------------------------------------- grids
def _linear_point(c_p: float, frac: float, budget_i: float) -> dict:
    design = surface_design("place", poles=(-c_p, -LAYER_POLE))
    K = frac * budget_i
    return {"c": design.c, "K": K, "Phi": design.boundary_layer(K)}


def _grid_linear(setup, budget):
    for c_p, frac in itertools.product(SLOW_POLES, K_FRACTIONS):
        yield ({"slow_pole": c_p, "K_fraction": frac},
               [_linear_point(c_p, frac, b) for b in budget])


def _grid_sgn(setup, budget):
    for c_p, frac in itertools.product(SLOW_POLES, SGN_K_FRACTIONS):
        c = surface_design("place", poles=(-c_p, -LAYER_POLE)).c
        yield {"slow_pole": c_p, "K_fraction": frac}, [{"c": c, "K": frac * b} for b in budget]


def _grid_gd(setup, budget):
    for c_p, frac, gamma in itertools.product(SLOW_POLES, K_FRACTIONS, GD_GAMMAS):
        yield ({"slow_pole": c_p, "K_fraction": frac, "gamma": gamma},
               [{**_linear_point(c_p, frac, b), "gamma": gamma} for b in budget])


def _grid_fvsafc(setup, budget):
    for ks, s1, s2 in itertools.product(K_SCALES, SIGMA1_SCALES, SIGMA2_SCALES):
        loops = []
        for p in setup.paper_gains:
            flat = p.as_dict()
            loops.append({"k1": ks * flat["k1"], "k2": ks * flat["k2"],
                          "sigma1": s1 * flat["sigma1"], "sigma2": s2 * flat["sigma2"]})
        yield {"k_scale": ks, "sigma1_scale": s1, "sigma2_scale": s2}, loops


def _grid_fvsafc_gd(setup, budget):
    for gamma in ABLATION_GAMMAS:
        yield {"gamma": gamma}, [{"gamma": gamma} for _ in budget]


def _grid_linear_reach(setup, budget):
    for k in LINEAR_REACH_GAINS:
        yield {"k": k}, [{"k": k} for _ in budget]


def _grid_paper(setup, budget):
    yield {}, [{} for _ in budget]


#: controller -> (grid generator (setup, budget) -> (coordinates, per-loop gains), description).
GRIDS: dict[str, tuple[Callable, dict]] = {
    "fvsafc": (_grid_paper, {}),
    "fvsafc-tuned": (_grid_fvsafc, {"k_scale": K_SCALES, "sigma1_scale": SIGMA1_SCALES,
                                    "sigma2_scale": SIGMA2_SCALES}),
    "linear-smc": (_grid_linear, {"slow_pole": SLOW_POLES, "K_fraction": K_FRACTIONS,
                                  "layer_pole": (LAYER_POLE,)}),
    "linear-smc-sgn": (_grid_sgn, {"slow_pole": SLOW_POLES, "K_fraction": SGN_K_FRACTIONS}),
    "gd-fuzzy": (_grid_gd, {"slow_pole": SLOW_POLES, "K_fraction": K_FRACTIONS,
                            "gamma": GD_GAMMAS, "layer_pole": (LAYER_POLE,)}),
    "fvsafc-gd": (_grid_fvsafc_gd, {"gamma": ABLATION_GAMMAS}),
    "fvsafc-linear-reach": (_grid_linear_reach, {"k": LINEAR_REACH_GAINS}),
}


def grid_points(example: str, controller: str, budget_values: Sequence[float]):
    """The grid of ``controller`` on ``example``: list of (coordinates, per-loop gains)."""
    if controller not in GRIDS:
        raise ParameterError(f"controller must be one of {list(GRIDS)}, got {controller!r}")
    return list(GRIDS[controller][0](example_setup(example), tuple(budget_values)))


# ----------------------------------------------------------------------------- results
@dataclass
class TuningResult:
    """Outcome of the procedure for one controller on one example.

    Attributes
    ----------
    gains : list of dict
        Per-loop gains, as :func:`fvsafc.control.registry.controllers_for` takes them.
    coordinates : list of dict
        Per-loop grid coordinates chosen (e.g. ``{"slow_pole": 10, "K_fraction": 0.35}``).
    objective : float
        ``J = sum_i RMS_i`` of the kept gains on the tuning run.
    rms, max_abs_u, budget : list of float
        Per loop, on the tuning run; ``max_abs_u <= budget`` where ``feasible``.
    feasible : list of bool
    shared_fallback : bool
        The per-loop combination was replaced by the best shared grid point (step 4).
    at_grid_edge : list of list of str
        Per loop, the coordinates whose chosen value is the smallest or largest of its grid:
        the optimum may lie outside the grid in that direction.
    n_simulations : int
        Grid points plus the verification run (the shared budget run not counted).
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
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "TuningResult":
        return cls(**data)


def tuning_cache_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    """``cache_dir`` or ``<fvsafc cache>/tuning`` (created)."""
    root = Path(cache_dir) if cache_dir is not None else loader.cache_dir() / "tuning"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _cache_path(root: Path, example: str, controller: str, eps_source: str, t_final: float,
                seed: int) -> Path:
    return root / (f"{example}-{controller}-{eps_source}-{PROCEDURE}-v{PROCEDURE_VERSION}"
                   f"-T{t_final:g}-seed{seed}.json")


def _atomic_write_json(path: Path, data) -> None:
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(data, fh, indent=2, sort_keys=True)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
        res = simulate(setup.plant("nominal"), ctrls, t_final, seed=seed)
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
    """Per-loop ``max |u|`` of FVSAFC with the paper's gains on the nominal tuning run."""
    return _budget_cached(example, eps_source, float(t_final), int(seed))


def tune(example: str, controller: str, *, eps_source: str = "oracle", t_final: float = 10.0,
         seed: int = TUNING_SEED, cache_dir: str | os.PathLike | None = None,
         use_cache: bool = True) -> TuningResult:
    """Tune ``controller`` on ``example`` by the procedure of this module (cached).

    Parameters
    ----------
    example : {"example1", "example2"}
    controller : str
        A name of :data:`fvsafc.control.registry.CONTROLLERS`; ``fvsafc`` returns the paper's gains
        with their objective (no search).
    eps_source : {"oracle", "measured"}
    t_final : float
        Horizon of the budget and tuning runs (s).
    seed : int
    cache_dir : path, optional
        Directory of the JSON results (default ``<fvsafc cache>/tuning``).
    use_cache : bool
        Read a matching cached result; the new result is written either way.
    """
    start = time.perf_counter()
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
    runs = [_run(example, controller, gains, eps_source, t_final, seed) for _, gains in points]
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
    best_shared = min(shared_ok, key=lambda k: (float(np.sum(runs[k][0])), k)) if shared_ok else None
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
        grid={k: list(v) for k, v in GRIDS[controller][1].items()},
        gains=[{k: float(v) for k, v in g.items()} for g in gains], coordinates=coords,
        objective=float(np.sum(rms)), rms=[float(v) for v in rms],
        max_abs_u=[float(v) for v in umax], budget=[float(v) for v in b],
        feasible=[bool(v) and bool(umax[i] <= budget_arr[i]) for i, v in enumerate(feasible)],
        shared_fallback=fallback, at_grid_edge=[_edges(controller, c) for c in coords],
        n_simulations=n_sims,
        wall_time_s=time.perf_counter() - start)
    _atomic_write_json(path, result.as_dict())
    return result


def _edges(controller: str, coords: dict) -> list[str]:
    axes = GRIDS[controller][1]
    return [k for k, v in coords.items()
            if len(axes.get(k, ())) > 1 and v in (min(axes[k]), max(axes[k]))]


def tuned_gains(example: str, controller: str, *, eps_source: str = "oracle",
                cache_dir: str | os.PathLike | None = None) -> list[dict]:
    """Per-loop gains of ``controller`` from :func:`tune` (cached; tuned on first use)."""
    return tune(example, controller, eps_source=eps_source, cache_dir=cache_dir).gains


def tune_all(example: str, controllers: Sequence[str] = CONTROLLER_NAMES, **kw
             ) -> dict[str, TuningResult]:
    """:func:`tune` for every controller (the paper's ``fvsafc`` included, untuned)."""
    return {name: tune(example, name, **kw) for name in controllers}

"""The ``[sweep]`` and ``[falsify]`` tables of an experiment file: paths into the configuration
(a parameter, a state component, a gain, the scenario seed), grids, random draws, seeds and the
falsification's search box. Called by :func:`fvsafc.experiments.schema.parse_experiment`.
"""

from __future__ import annotations

import math
import re

import numpy as np

from fvsafc.control.registry import CONTROLLERS, sliding_gain_names
from fvsafc.experiments import config
from fvsafc.experiments.checker import Checker
from fvsafc.experiments.config import state_names
from fvsafc.experiments.file_checks import build_checked, check_horizon, with_values
from fvsafc.simulation.setup import MAX_SEED

__all__ = ["OBJECTIVES", "FALSIFY_MAX_SEED", "parse_grid", "parse_random", "parse_seeds",
           "parse_falsify"]

#: Objectives of ``[falsify]`` (see :mod:`fvsafc.experiments.falsify`).
OBJECTIVES = ("reaching_ratio", "layer_exit", "theta_ratio", "layer_invariance", "error_bounds")

#: Largest ``falsify.seed``: the optimiser's seed is a RandomState seed.
FALSIFY_MAX_SEED = 2 ** 32 - 1


def _check_path(ck: Checker, cfg: dict, path: str, key: str, *, vector_ok: bool,
                seed_ok: bool = True) -> None:
    """Raise unless ``path`` names a sweepable value of ``cfg``; the paths the refusal lists
    leave out ``simulation.seed`` without ``seed_ok`` (a search over real values)."""
    if not isinstance(path, str):
        raise ck.fail(key, f"path must be a string, got {path!r}")
    section, _, rest = path.partition(".")
    plant, ctrl = cfg["plant"], cfg["controller"]
    names = state_names(plant["loops"])
    if path == "plant.x0":
        if not vector_ok:
            raise ck.fail(key, "plant.x0 is a vector: name one component (plant.x1, ...)")
        return
    if section == "plant" and (rest in names or rest in plant["parameters"]):
        return
    if section == "controller":
        gains = (sliding_gain_names(ctrl["surface"], ctrl["reaching"])
                 if ctrl["kind"] == "sliding" else CONTROLLERS[ctrl["kind"]].gains.names)
        head, _, gain = rest.partition(".")
        if not gain and rest in gains:
            return
        m = re.fullmatch(r"loop(\d+)", head)
        if m and gain in gains and 1 <= int(m.group(1)) <= plant["loops"]:
            return
        raise ck.fail(key, f"{path!r} is not a gain of controller kind {ctrl['kind']!r}: use "
                           f"controller.GAIN or controller.loopI.GAIN (I in 1..{plant['loops']})"
                           f" with GAIN in {list(gains)}")
    if path == "simulation.seed":
        return
    raise ck.fail(key, f"{path!r} is not sweepable; use plant.PARAMETER "
                       f"({sorted(plant['parameters'])}), plant.STATE ({names}), "
                       + ("controller.GAIN, controller.loopI.GAIN or simulation.seed" if seed_ok
                          else "controller.GAIN or controller.loopI.GAIN"))


def _integer_path(cfg: dict, path: str) -> bool:
    """Whether ``path`` names an integer: the scenario seed or an integer gain."""
    if path == "simulation.seed":
        return True
    return path.startswith("controller.") and path.rpartition(".")[2] in config.integer_gains(cfg)


def parse_seeds(ck: Checker, value, default: int) -> range:
    """``[sweep] seeds``: a count (0..N-1) or a table {start, count}.

    Parameters
    ----------
    ck : Checker
        The file's checker.
    value : object or None
        The key as read; None when absent.
    default : int
        The one seed of a file without the key (its weights seed).

    Returns
    -------
    range
        The case seeds.
    """
    if value is None:
        return range(default, default + 1)
    if isinstance(value, dict):
        ck.keys(value, "sweep.seeds")
        start = ck.seed(value.get("start", 0), "sweep.seeds.start")
        if "count" not in value:
            raise ck.fail("sweep.seeds.count", "missing")
        count = ck.integer(value["count"], "sweep.seeds.count", low=1, high=MAX_SEED - start)
        return range(start, start + count)
    count = ck.integer(value, "sweep.seeds", low=1, high=MAX_SEED)
    return range(count)


def parse_grid(ck: Checker, sweep: dict, cfg: dict) -> dict:
    """``[sweep.grid]``: each path's list of distinct values (whole ones for integer paths).

    Parameters
    ----------
    ck : Checker
        The file's checker.
    sweep : dict
        The ``[sweep]`` table as read.
    cfg : dict
        The parsed configuration the paths point into.

    Returns
    -------
    dict
        Path -> list of values.
    """
    grid = ck.table(sweep.get("grid", {}), "sweep.grid")
    out = {}
    for path, values in grid.items():
        key = f"sweep.grid.{path!r}"
        _check_path(ck, cfg, path, key, vector_ok=False)
        if not isinstance(values, list) or not values:
            raise ck.fail(key, f"must be a non-empty array of values, got {values!r}")
        if path == "simulation.seed":
            out[path] = [ck.seed(v, f"{key}[{i}]") for i, v in enumerate(values)]
        elif _integer_path(cfg, path):
            out[path] = [ck.integer(v, f"{key}[{i}]", low=0) for i, v in enumerate(values)]
        else:
            out[path] = ck.numbers(values, key)
        if len(set(out[path])) != len(out[path]):
            raise ck.fail(key, "values must be distinct (each case is stored once)")
    return out


def parse_random(ck: Checker, sweep: dict, cfg: dict) -> dict:
    """``[sweep.random]``: each path's draw ({uniform = [lo, hi]}, {normal = [mean, sd]} or
    {spread = r}).

    Parameters
    ----------
    ck : Checker
        The file's checker.
    sweep : dict
        The ``[sweep]`` table as read.
    cfg : dict
        The parsed configuration the paths point into.

    Returns
    -------
    dict
        Path -> draw.
    """
    table = ck.table(sweep.get("random", {}), "sweep.random")
    n_x = 2 * cfg["plant"]["loops"]
    out = {}
    for path, spec in table.items():
        key = f"sweep.random.{path!r}"
        _check_path(ck, cfg, path, key, vector_ok=True)
        if _integer_path(cfg, path):
            raise ck.fail(key, "an integer value cannot be drawn at random; use sweep.grid")
        spec = ck.table(spec, key)
        if len(spec) != 1 or next(iter(spec)) not in ("uniform", "normal", "spread"):
            raise ck.fail(key, f"must be one of {{uniform = [lo, hi]}}, {{normal = [mean, sd]}}, "
                               f"{{spread = r}}; got {spec!r}")
        (kind, arg), = spec.items()
        vector = path == "plant.x0"

        def value(v, k, vector=vector):
            if vector and isinstance(v, list):
                return ck.numbers(v, k, n_x)
            return ck.number(v, k)

        if kind == "spread":
            if path.startswith("controller.") and path.count(".") == 1:
                # A spread draws around the nominal value: one shared by every loop.
                gain = path.partition(".")[2]
                nominal = [loop.get(gain) for loop in cfg["controller"]["loop"]]
                if len(set(nominal)) > 1:
                    raise ck.fail(key, f"spread needs one nominal value, and the loops' {gain} "
                                       f"differ ({nominal}); draw controller.loopI.{gain}")
            r = value(arg, f"{key}.spread")
            if np.any(np.asarray(r) < 0):
                raise ck.fail(f"{key}.spread", f"must be >= 0, got {r}")
            out[path] = {"spread": r}
            continue
        if not isinstance(arg, list) or len(arg) != 2:
            raise ck.fail(f"{key}.{kind}", f"must be a pair [a, b], got {arg!r}")
        a, b = value(arg[0], f"{key}.{kind}[0]"), value(arg[1], f"{key}.{kind}[1]")
        if kind == "uniform" and np.any(np.asarray(a) > np.asarray(b)):
            raise ck.fail(f"{key}.uniform", f"needs lo <= hi, got {arg!r}")
        if kind == "normal" and np.any(np.asarray(b) < 0):
            raise ck.fail(f"{key}.normal", f"needs sd >= 0, got {arg!r}")
        out[path] = {kind: [a, b]}
    overlap = sorted(set(out) & set(sweep.get("grid", {})))
    if overlap:
        raise ck.fail("sweep.random", f"{overlap} also in sweep.grid")
    # One value set twice: the whole initial state and one of its states. The later
    # assignment would silently win, and the store would record a draw the run never used.
    names = set(state_names(cfg["plant"]["loops"]))
    paths = [*out, *sweep.get("grid", {})]
    if "plant.x0" in paths:
        both = [p for p in paths if p.startswith("plant.") and p[6:] in names]
        if both:
            raise ck.fail("sweep", f"'plant.x0' and {both[0]!r} both set {both[0][6:]}: one "
                                   "would silently override the other; keep one")
    return out


def parse_falsify(ck: Checker, t: dict, cfg: dict) -> dict:
    """``[falsify]``: the objective, the optimiser's settings and the search box.

    Parameters
    ----------
    ck : Checker
        The file's checker.
    t : dict
        The ``[falsify]`` table as read.
    cfg : dict
        The parsed configuration the box's paths point into.

    Returns
    -------
    dict
        ``objective``, ``maxiter``, ``popsize``, ``seed``, ``t_final``, ``out``, ``bounds``.
    """
    ck.keys(t, "falsify")
    out = {
        "objective": ck.string(t.get("objective", "reaching_ratio"), "falsify.objective",
                               OBJECTIVES),
        "maxiter": ck.integer(t.get("maxiter", 20), "falsify.maxiter", low=1),
        "popsize": ck.integer(t.get("popsize", 8), "falsify.popsize", low=1),
        # scipy's differential_evolution seeds a RandomState: [0, 2^32), as the CLI's --seed.
        "seed": ck.integer(t.get("seed", 0), "falsify.seed", low=0, high=FALSIFY_MAX_SEED),
        "t_final": ck.number(t.get("t_final", cfg["simulation"]["t_final"]), "falsify.t_final",
                             low=0.0, strict_low=True),
        # None when not given (the replay file then defaults to FILE_worst.toml); a given
        # empty path is refused by the command line, by name.
        "out": ck.string(t["out"], "falsify.out") if "out" in t else None,
    }
    check_horizon(ck, "falsify.t_final", out["t_final"], cfg["simulation"]["dt"])
    bounds = ck.table(t.get("bounds", {}), "falsify.bounds")
    if not bounds:
        raise ck.fail("falsify.bounds", "missing: give the search box, \"path\" = [lo, hi]")
    out["bounds"] = {}
    for path, pair in bounds.items():
        key = f"falsify.bounds.{path!r}"
        _check_path(ck, cfg, path, key, vector_ok=False, seed_ok=False)
        if _integer_path(cfg, path):
            raise ck.fail(key, "an integer (the scenario seed or an integer gain): the "
                               "optimiser searches real values only; use sweep.grid")
        lo, hi = ck.numbers(pair, key, 2)
        if not lo < hi or not math.isfinite(hi - lo):
            raise ck.fail(key, f"needs lo < hi, hi - lo finite (below 1.8e308), got {pair!r}")
        build_checked(ck, with_values(cfg, {path: lo}), f"{key} = {lo:g}", plant=False)
        build_checked(ck, with_values(cfg, {path: hi}), f"{key} = {hi:g}", plant=False)
        out["bounds"][path] = [lo, hi]
    return out



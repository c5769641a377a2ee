"""Experiment files: one TOML file names the plant, the controller, the run and the sweep.

An experiment file has these tables (every key is checked; unknown keys, wrong types,
out-of-range values and unparsable expressions are rejected with the file, the key and the
reason, as :class:`ExperimentError`)::

    [experiment]            name, description
    [plant]                 example = "example1" | "example2" (with variant, spring_k), or a
                            user plant: loops, f, g, tau, d (lists of expressions, one per
                            loop), x0; f/g/tau/d also override an example's expressions
    [plant.parameters]      named constants usable in f, g, tau and d
    [plant.variation]       amplitude, cutoff_hz, order (time-varying coefficients, Fig. 3)
    [plant.noise]           low, high, start (uniform disturbance noise, Example 2)
    [controller]            kind, eps_source, filter_time, centres, width, reference, and gains
                            shared by every loop (k1 = 170)
    [[controller.loop]]     per-loop gains, one table per loop (override the shared ones)
    [simulation]            t_final, dt, substeps, band, seed, weights_seed, divergence_bound
    [sweep]                 seeds, batch_size
    [sweep.grid]            "path" = [values]: the cartesian product of the lists
    [sweep.random]          "path" = {uniform = [lo, hi]} | {normal = [mean, sd]} | {spread = r}
    [falsify]               objective, maxiter, popsize, seed, t_final, out
    [falsify.bounds]        "path" = [lo, hi]: the optimiser's search box

Expressions are parsed by the whitelist grammar of :mod:`fvsafc.experiments.expressions` (never ``eval``).
``f`` may use the state ``x1, x1dot, x2, x2dot, ...``, ``g`` the delayed state ``x1_tau,
x1dot_tau, ...``, both ``t`` and the parameters; ``tau``, ``d`` and the references use ``t`` and
the parameters. Parameters that appear in ``f`` or ``g`` become plant coefficients, runtime
values of the compiled loop (sweeping them never recompiles, and ``[plant.variation]`` perturbs
them); the others are substituted into ``tau`` and ``d``, which the simulator tabulates.

Paths of ``[sweep.grid]``, ``[sweep.random]`` and ``[falsify.bounds]``:

- ``plant.NAME`` a parameter (an example's coefficients ``a1``... included);
- ``plant.x1``, ``plant.x1dot``, ... one component of the initial state; ``plant.x0`` all of
  them (random draws only, with per-component lists or one scalar);
- ``controller.GAIN`` a gain of every loop, ``controller.loop2.GAIN`` of loop 2 only;
- ``simulation.seed`` the scenario seed (coefficient variation, disturbance noise).

A case is one point of the grid and one seed of ``sweep.seeds``. Its seed draws its initial
fuzzy weights (U[0, 1], exactly as :func:`fvsafc.simulation.simulator.simulate` with ``seed`` does) and its
random draws (from an independent stream), so a case is the same whatever batch it runs in.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import sympy as sp

from fvsafc.experiments.expressions import CONSTANTS, FUNCTIONS, ExpressionError, parse_expression
from fvsafc.control.params import FVSAFCParams
from fvsafc.common.errors import ParameterError

__all__ = ["ExperimentError", "Experiment", "Case", "Built", "load_experiment", "parse_experiment", "build", "dumps_toml", "config_document", "CONTROLLER_KINDS", "case_key", "simulate_config", "initial_weights"]

#: Bumped when the meaning of a stored case changes (store keys include it).
FORMAT_VERSION = 1

FVSAFC_GAINS = ("sigma1", "sigma2", "mu1", "mu2", "k1", "k2", "omega1", "omega2", "lambda1",
                "lambda2", "alpha1", "alpha2")
#: Controller kinds and their gains (see :mod:`fvsafc.control.controller`).
CONTROLLER_KINDS: dict[str, tuple[str, ...]] = {
    "fvsafc": FVSAFC_GAINS,
    "fvsafc-gd": FVSAFC_GAINS + ("gamma",),
    "fvsafc-linear-reach": FVSAFC_GAINS + ("k",),
    "linear-smc": ("c", "K", "Phi"),
    "linear-smc-sgn": ("c", "K"),
    "gd-fuzzy": ("c", "K", "Phi", "gamma"),
}
_INTEGER_GAINS = {"alpha1", "alpha2"}
_ALL_GAINS = sorted({g for gains in CONTROLLER_KINDS.values() for g in gains})
EXAMPLES = ("example1", "example2")
OBJECTIVES = ("reaching_ratio", "layer_exit")

_SECTIONS = {"experiment", "plant", "controller", "simulation", "sweep", "falsify"}
_KEYS = {
    "experiment": {"name", "description"},
    "plant": {"example", "variant", "spring_k", "loops", "f", "g", "tau", "d", "x0",
              "parameters", "variation", "noise"},
    "plant.variation": {"amplitude", "cutoff_hz", "order"},
    "plant.noise": {"low", "high", "start"},
    "controller": {"kind", "eps_source", "filter_time", "centres", "width", "reference", "loop",
                   *_ALL_GAINS},
    "controller.loop": set(_ALL_GAINS),
    "simulation": {"t_final", "dt", "substeps", "band", "seed", "weights_seed",
                   "divergence_bound"},
    "sweep": {"seeds", "batch_size", "grid", "random"},
    "sweep.seeds": {"start", "count"},
    "falsify": {"objective", "maxiter", "popsize", "seed", "t_final", "out", "bounds"},
}
_SIMULATION_DEFAULTS = {"t_final": 10.0, "dt": 1e-3, "substeps": 1, "band": 5e-3, "seed": 0,
                        "divergence_bound": 1e6}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z_0-9]*\Z")


class ExperimentError(ParameterError):
    """An experiment file that does not follow the schema; the message names file, key, reason."""


# ----------------------------------------------------------------------------- type checks
class _Checker:
    """Type and range checks that raise :class:`ExperimentError` naming ``file: key``."""

    def __init__(self, file: str):
        self.file = file

    def fail(self, key: str, reason: str) -> ExperimentError:
        return ExperimentError(f"{self.file}: {key}: {reason}")

    def keys(self, table: Mapping, section: str, key: str | None = None) -> None:
        allowed = _KEYS[section]
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.fail(key or section, f"unknown key(s) {unknown}; allowed: "
                                            f"{sorted(allowed)}")

    def table(self, value, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {type(value).__name__} {value!r}")
        return value

    def string(self, value, key: str, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {type(value).__name__} {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"must be one of {list(choices)}, got {value!r}")
        return value

    def number(self, value, key: str, *, low: float | None = None, high: float | None = None,
               strict_low: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {type(value).__name__} {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(key, f"must be finite, got {v}")
        if low is not None and (v <= low if strict_low else v < low):
            raise self.fail(key, f"must be {'>' if strict_low else '>='} {low:g}, got {v:g}")
        if high is not None and v > high:
            raise self.fail(key, f"must be <= {high:g}, got {v:g}")
        return v

    def integer(self, value, key: str, *, low: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {type(value).__name__} {value!r}")
        if low is not None and value < low:
            raise self.fail(key, f"must be >= {low}, got {value}")
        return value

    def numbers(self, value, key: str, length: int | None = None) -> list[float]:
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of numbers, got {type(value).__name__} "
                                 f"{value!r}")
        if length is not None and len(value) != length:
            raise self.fail(key, f"must have {length} entries, got {len(value)}")
        return [self.number(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def strings(self, value, key: str, length: int | None = None) -> list[str]:
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of strings, got {type(value).__name__} "
                                 f"{value!r}")
        if length is not None and len(value) != length:
            raise self.fail(key, f"must have one entry per loop ({length}), got {len(value)}")
        return [self.string(v, f"{key}[{i}]") for i, v in enumerate(value)]


# ----------------------------------------------------------------------------- the file
@dataclass(frozen=True)
class Case:
    """One run of a sweep: a grid point and a seed.

    Attributes
    ----------
    index : int
        Position in the sweep's enumeration (grid points outer, seeds inner).
    seed : int
        Draws the initial weights and the random draws of the case.
    params : dict
        The grid assignment ``{path: value}``.
    key : str
        Store key: hash of the experiment fingerprint, ``params`` and ``seed``.
    """

    index: int
    seed: int
    params: dict
    key: str


@dataclass(frozen=True)
class Experiment:
    """A validated experiment file.

    Attributes
    ----------
    file : str
        Where it came from (for messages and relative output paths).
    config : dict
        The normalised configuration (defaults filled in) without the sweep and falsify parts.
    grid : dict of str to list
        ``[sweep.grid]``: path -> values.
    random : dict of str to dict
        ``[sweep.random]``: path -> distribution.
    seeds : range
        ``[sweep.seeds]`` (default: the single seed ``simulation.weights_seed``).
    batch_size : int
        Cases per compiled batch.
    falsify : dict or None
        ``[falsify]`` with its defaults.
    fingerprint : str
        Hash of everything that decides a case's result except its grid values and seed.
    source : str
        The TOML text (shipped to distributed workers, which parse it again).
    """

    file: str
    config: dict
    grid: dict
    random: dict
    seeds: range
    batch_size: int
    falsify: dict | None
    fingerprint: str = field(default="", compare=False)
    source: str = field(default="", compare=False, repr=False)

    @property
    def name(self) -> str:
        return self.config["experiment"]["name"]

    @property
    def n_cases(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) * len(self.seeds)

    def grid_points(self) -> Iterator[dict]:
        paths = list(self.grid)
        for values in itertools.product(*(self.grid[p] for p in paths)):
            yield dict(zip(paths, values))

    def cases(self, limit: int | None = None) -> Iterator[Case]:
        """The cases in order (lazily: memory does not grow with the count)."""
        n = 0
        for point in self.grid_points():
            for seed in self.seeds:
                if limit is not None and n >= limit:
                    return
                yield Case(n, seed, point, case_key(self.fingerprint, point, seed))
                n += 1

    def resolve(self, params: Mapping, seed: int | None = None) -> dict:
        """The configuration of one case: ``params`` (grid assignment) and the random draws of
        ``seed`` applied to :attr:`config`. Returns a new dict."""
        cfg = copy.deepcopy(self.config)
        for path, value in params.items():
            _assign(cfg, path, value)
        if seed is not None:
            cfg["simulation"]["weights_seed"] = int(seed)
            for path, value in self.draw(seed).items():
                _assign(cfg, path, value)
        return cfg

    def draw(self, seed: int) -> dict:
        """The random draws ``{path: value}`` of ``seed`` (stream 3 of its SeedSequence; streams
        0-2 are the simulator's weights, variation and noise streams)."""
        if not self.random:
            return {}
        rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(4)[3])
        n_x = 2 * self.config["plant"]["loops"]
        out = {}
        for path in sorted(self.random):
            spec = self.random[path]
            size = n_x if path == "plant.x0" else None
            if "uniform" in spec:
                lo, hi = spec["uniform"]
                value = rng.uniform(lo, hi, size=size)
            elif "normal" in spec:
                mean, sd = spec["normal"]
                value = rng.normal(mean, sd, size=size)
            else:
                centre = np.asarray(_lookup(self.config, path), float)
                r = np.asarray(spec["spread"], float)
                value = rng.uniform(centre - r, centre + r, size=size)
            out[path] = value.tolist() if size else float(value)
        return out


def case_key(fingerprint: str, params: Mapping, seed: int) -> str:
    """Store key of a case: stable across runs, batches and machines."""
    text = json.dumps({"f": fingerprint, "p": _canonical(params), "s": int(seed)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _canonical(obj):
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, bool) or isinstance(obj, str) or obj is None:
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    return float(obj)


def _fingerprint(config: dict, random: dict) -> str:
    body = {k: v for k, v in config.items() if k != "experiment"}
    text = json.dumps({"v": FORMAT_VERSION, "config": _canonical(body),
                       "random": _canonical(random)}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


# ----------------------------------------------------------------------------- paths
def _state_names(n_loops: int) -> list[str]:
    out = []
    for i in range(1, n_loops + 1):
        out += [f"x{i}", f"x{i}dot"]
    return out


def _lookup(cfg: dict, path: str):
    section, _, rest = path.partition(".")
    if path == "plant.x0":
        return cfg["plant"]["x0"]
    if section == "plant":
        names = _state_names(cfg["plant"]["loops"])
        if rest in names:
            return cfg["plant"]["x0"][names.index(rest)]
        return cfg["plant"]["parameters"][rest]
    if section == "controller":
        head, _, gain = rest.partition(".")
        if gain:
            return cfg["controller"]["loop"][int(head[4:]) - 1][gain]
        return cfg["controller"]["loop"][0][rest]
    return cfg["simulation"][rest]


def _assign(cfg: dict, path: str, value) -> None:
    section, _, rest = path.partition(".")
    if path == "plant.x0":
        cfg["plant"]["x0"] = [float(v) for v in value]
    elif section == "plant":
        names = _state_names(cfg["plant"]["loops"])
        if rest in names:
            cfg["plant"]["x0"][names.index(rest)] = float(value)
        else:
            cfg["plant"]["parameters"][rest] = float(value)
    elif section == "controller":
        head, _, gain = rest.partition(".")
        loops = cfg["controller"]["loop"]
        targets = [loops[int(head[4:]) - 1]] if gain else loops
        gain = gain or rest
        for loop in targets:
            loop[gain] = int(value) if gain in _INTEGER_GAINS else float(value)
    else:
        cfg["simulation"][rest] = int(value)


def _check_path(ck: _Checker, cfg: dict, path: str, key: str, *, vector_ok: bool) -> None:
    """Raise unless ``path`` names a sweepable value of ``cfg``."""
    if not isinstance(path, str):
        raise ck.fail(key, f"path must be a string, got {path!r}")
    section, _, rest = path.partition(".")
    plant, ctrl = cfg["plant"], cfg["controller"]
    names = _state_names(plant["loops"])
    if path == "plant.x0":
        if not vector_ok:
            raise ck.fail(key, "plant.x0 is a vector: name one component (plant.x1, ...)")
        return
    if section == "plant" and (rest in names or rest in plant["parameters"]):
        return
    if section == "controller":
        gains = CONTROLLER_KINDS[ctrl["kind"]]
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
                       f"controller.GAIN, controller.loopI.GAIN or simulation.seed")


# ----------------------------------------------------------------------------- parsing
def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment file (see the module docstring for the schema)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ExperimentError(f"{path}: cannot read: {exc.strerror}") from None
    return parse_experiment(text, str(path))


def parse_experiment(text: str, file: str = "<experiment>") -> Experiment:
    """Validate the TOML ``text`` of an experiment file; ``file`` names it in errors."""
    ck = _Checker(file)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ExperimentError(f"{file}: not valid TOML: {exc}") from None
    unknown = sorted(set(raw) - _SECTIONS)
    if unknown:
        raise ck.fail("(top level)", f"unknown key(s) {unknown}; allowed: {sorted(_SECTIONS)}")
    if "plant" not in raw:
        raise ck.fail("plant", "missing: every experiment needs a [plant] table")
    meta = ck.table(raw.get("experiment", {}), "experiment")
    ck.keys(meta, "experiment")
    config = {"experiment": {
        "name": ck.string(meta.get("name", Path(file).stem), "experiment.name"),
        "description": ck.string(meta.get("description", ""), "experiment.description")}}
    config["plant"] = _parse_plant(ck, ck.table(raw["plant"], "plant"))
    try:
        _plant(config)      # expressions fail here, in file order, before the controller
    except ParameterError as exc:
        raise ExperimentError(f"{file}: {exc}") from None
    config["controller"] = _parse_controller(ck, ck.table(raw.get("controller", {}),
                                                          "controller"), config["plant"])
    config["simulation"] = _parse_simulation(ck, ck.table(raw.get("simulation", {}),
                                                          "simulation"))
    # Build once: out-of-range gains and bad expressions fail here, before any sweep runs.
    _build_checked(ck, config, "")
    sweep = ck.table(raw.get("sweep", {}), "sweep")
    ck.keys(sweep, "sweep")
    grid, random = _parse_grid(ck, sweep, config), _parse_random(ck, sweep, config)
    seeds = _parse_seeds(ck, sweep.get("seeds"), config["simulation"]["weights_seed"])
    batch_size = ck.integer(sweep.get("batch_size", 500), "sweep.batch_size", low=1)
    falsify = None
    if "falsify" in raw:
        falsify = _parse_falsify(ck, ck.table(raw["falsify"], "falsify"), config)
    exp = Experiment(file, config, grid, random, seeds, batch_size, falsify)
    object.__setattr__(exp, "fingerprint", _fingerprint(config, random))
    object.__setattr__(exp, "source", text)
    _check_sweep_values(ck, exp)
    return exp


def _parse_plant(ck: _Checker, t: dict) -> dict:
    ck.keys(t, "plant")
    out: dict = {}
    example = t.get("example")
    if example is not None:
        from fvsafc.examples import paper as examples

        example = ck.string(example, "plant.example", EXAMPLES)
        if example == "example1":
            variant = ck.string(t.get("variant", "nominal"), "plant.variant", examples.VARIANTS)
            if "spring_k" in t:
                raise ck.fail("plant.spring_k", "applies to example2 only")
            plant = examples.example1(variant)
            out["variant"] = variant
        else:
            if "variant" in t:
                raise ck.fail("plant.variant", "example2 has no variants")
            spring_k = ck.number(t.get("spring_k", examples.DEFAULT_SPRING_K), "plant.spring_k",
                                 low=0.0)
            plant = examples.example2(spring_k)
            out["spring_k"] = spring_k
        out["example"] = example
        loops = plant.n_loops
        if "loops" in t and ck.integer(t["loops"], "plant.loops") != loops:
            raise ck.fail("plant.loops", f"{example} has {loops} loops, got {t['loops']}")
        defaults = {"parameters": dict(plant.coefficients), "x0": list(plant.x0)}
    else:
        for key in ("variant", "spring_k"):
            if key in t:
                raise ck.fail(f"plant.{key}", "applies to the built-in examples only "
                                              "(give plant.example)")
        if "loops" not in t:
            raise ck.fail("plant.loops", "missing: a user plant needs loops (and f, g, tau, x0)")
        loops = ck.integer(t["loops"], "plant.loops", low=1)
        for key in ("f", "g", "tau", "x0"):
            if key not in t:
                raise ck.fail(f"plant.{key}", "missing: required for a user plant")
        defaults = {"parameters": {}, "x0": None}
    out["loops"] = loops
    params = ck.table(t.get("parameters", {}), "plant.parameters")
    names = set(_state_names(loops)) | {f"{n}_tau" for n in _state_names(loops)} | {"t"}
    merged = dict(defaults["parameters"])
    for name, value in params.items():
        key = f"plant.parameters.{name}"
        if not _IDENT.match(name):
            raise ck.fail(key, "a parameter name must be an identifier")
        if name in names or name in FUNCTIONS or name in CONSTANTS:
            raise ck.fail(key, f"the name {name!r} is taken by a state, t, a function or a "
                               f"constant")
        merged[name] = ck.number(value, key)
    out["parameters"] = merged
    for key in ("f", "g", "tau", "d"):
        if key in t:
            out[key] = ck.strings(t[key], f"plant.{key}", loops)
    out["x0"] = (ck.numbers(t["x0"], "plant.x0", 2 * loops) if "x0" in t
                 else list(defaults["x0"]))
    if "variation" in t:
        v = ck.table(t["variation"], "plant.variation")
        ck.keys(v, "plant.variation")
        out["variation"] = {
            "amplitude": ck.number(v.get("amplitude", 0.5), "plant.variation.amplitude",
                                   low=0.0),
            "cutoff_hz": ck.number(v.get("cutoff_hz", 1.0), "plant.variation.cutoff_hz",
                                   low=0.0, strict_low=True),
            "order": ck.integer(v.get("order", 2), "plant.variation.order", low=1)}
    if "noise" in t:
        v = ck.table(t["noise"], "plant.noise")
        ck.keys(v, "plant.noise")
        out["noise"] = {k: ck.number(v.get(k, d), f"plant.noise.{k}")
                        for k, d in (("low", 0.0), ("high", 0.5), ("start", 3.0))}
    return out


def _parse_controller(ck: _Checker, t: dict, plant: dict) -> dict:
    ck.keys(t, "controller")
    loops = plant["loops"]
    example = plant.get("example")
    kind = ck.string(t.get("kind", "fvsafc"), "controller.kind", list(CONTROLLER_KINDS))
    gains = CONTROLLER_KINDS[kind]
    out = {"kind": kind,
           "eps_source": ck.string(t.get("eps_source", "oracle"), "controller.eps_source",
                                   ("oracle", "measured")),
           "filter_time": ck.number(t.get("filter_time", 0.01), "controller.filter_time",
                                    low=0.0, strict_low=True)}
    default_centres = [-1.5, 0.0, 1.5] if example == "example1" else [-1.0, 0.0, 1.0]
    out["centres"] = ck.numbers(t.get("centres", default_centres), "controller.centres")
    if not out["centres"]:
        raise ck.fail("controller.centres", "needs at least one centre")
    out["width"] = ck.number(t.get("width", 1.0), "controller.width", low=0.0, strict_low=True)
    if "reference" in t:
        out["reference"] = ck.strings(t["reference"], "controller.reference", loops)
    elif example is None:
        raise ck.fail("controller.reference", "missing: a user plant needs one reference "
                                              "expression xd(t) per loop")
    shared = {}
    for name in _ALL_GAINS:
        if name in t:
            shared[name] = _gain(ck, name, t[name], f"controller.{name}", gains, kind)
    per_loop = t.get("loop", [])
    if not isinstance(per_loop, list) or not all(isinstance(x, dict) for x in per_loop):
        raise ck.fail("controller.loop", "must be an array of tables ([[controller.loop]])")
    if per_loop and len(per_loop) != loops:
        raise ck.fail("controller.loop", f"must have one table per loop ({loops}), "
                                         f"got {len(per_loop)}")
    defaults = _default_gains(example, kind, loops)
    out["loop"] = []
    for i in range(loops):
        merged = dict(defaults[i])
        merged.update(shared)
        if per_loop:
            ck.keys(per_loop[i], "controller.loop", f"controller.loop[{i + 1}]")
            for name, value in per_loop[i].items():
                merged[name] = _gain(ck, name, value, f"controller.loop[{i + 1}].{name}", gains,
                                     kind)
        missing = [g for g in gains if g not in merged]
        if missing:
            raise ck.fail(f"controller.loop[{i + 1}]",
                          f"missing gain(s) {missing} of controller kind {kind!r}")
        out["loop"].append({g: merged[g] for g in gains})
    return out


def _gain(ck: _Checker, name: str, value, key: str, gains: Sequence[str], kind: str):
    if name not in gains:
        raise ck.fail(key, f"not a gain of controller kind {kind!r} (gains: {list(gains)})")
    if name in _INTEGER_GAINS:
        return ck.integer(value, key)
    return ck.number(value, key)


def _default_gains(example: str | None, kind: str, loops: int) -> list[dict]:
    """The paper's FVSAFC gains for the fvsafc family on an example; nothing otherwise."""
    if example is None or not kind.startswith("fvsafc"):
        return [{} for _ in range(loops)]
    from fvsafc.examples import paper as examples

    table = examples.EXAMPLE1_GAINS if example == "example1" else examples.EXAMPLE2_GAINS
    return [dict(g.as_dict()) for g in table]


def _parse_simulation(ck: _Checker, t: dict) -> dict:
    ck.keys(t, "simulation")
    d = _SIMULATION_DEFAULTS
    out = {
        "t_final": ck.number(t.get("t_final", d["t_final"]), "simulation.t_final", low=0.0,
                             strict_low=True),
        "dt": ck.number(t.get("dt", d["dt"]), "simulation.dt", low=0.0, strict_low=True),
        "substeps": ck.integer(t.get("substeps", d["substeps"]), "simulation.substeps", low=1),
        "band": ck.number(t.get("band", d["band"]), "simulation.band", low=0.0,
                          strict_low=True),
        "seed": ck.integer(t.get("seed", d["seed"]), "simulation.seed", low=0),
        "divergence_bound": ck.number(t.get("divergence_bound", d["divergence_bound"]),
                                      "simulation.divergence_bound", low=0.0, strict_low=True),
    }
    out["weights_seed"] = ck.integer(t.get("weights_seed", out["seed"]),
                                     "simulation.weights_seed", low=0)
    n = round(out["t_final"] / out["dt"])
    if n < 1 or abs(n * out["dt"] - out["t_final"]) > 1e-9 * max(1.0, out["t_final"]):
        raise ck.fail("simulation.t_final", f"must be a whole number of control periods dt = "
                                            f"{out['dt']:g}, got {out['t_final']:g}")
    return out


def _parse_seeds(ck: _Checker, value, default: int) -> range:
    if value is None:
        return range(default, default + 1)
    if isinstance(value, dict):
        ck.keys(value, "sweep.seeds")
        start = ck.integer(value.get("start", 0), "sweep.seeds.start", low=0)
        if "count" not in value:
            raise ck.fail("sweep.seeds.count", "missing")
        count = ck.integer(value["count"], "sweep.seeds.count", low=1)
        return range(start, start + count)
    count = ck.integer(value, "sweep.seeds", low=1)
    return range(count)


def _parse_grid(ck: _Checker, sweep: dict, cfg: dict) -> dict:
    grid = ck.table(sweep.get("grid", {}), "sweep.grid")
    out = {}
    for path, values in grid.items():
        key = f"sweep.grid.{path!r}"
        _check_path(ck, cfg, path, key, vector_ok=False)
        if not isinstance(values, list) or not values:
            raise ck.fail(key, f"must be a non-empty array of values, got {values!r}")
        if path == "simulation.seed" or path.rpartition(".")[2] in _INTEGER_GAINS:
            out[path] = [ck.integer(v, f"{key}[{i}]", low=0) for i, v in enumerate(values)]
        else:
            out[path] = ck.numbers(values, key)
        if len(set(out[path])) != len(out[path]):
            raise ck.fail(key, "values must be distinct (each case is stored once)")
    return out


def _parse_random(ck: _Checker, sweep: dict, cfg: dict) -> dict:
    table = ck.table(sweep.get("random", {}), "sweep.random")
    n_x = 2 * cfg["plant"]["loops"]
    out = {}
    for path, spec in table.items():
        key = f"sweep.random.{path!r}"
        _check_path(ck, cfg, path, key, vector_ok=True)
        if path == "simulation.seed" or path.rpartition(".")[2] in _INTEGER_GAINS:
            raise ck.fail(key, "an integer value cannot be drawn at random; use sweep.grid")
        spec = ck.table(spec, key)
        if len(spec) != 1 or next(iter(spec)) not in ("uniform", "normal", "spread"):
            raise ck.fail(key, f"must be one of {{uniform = [lo, hi]}}, {{normal = [mean, sd]}}, "
                               f"{{spread = r}}; got {spec!r}")
        (kind, arg), = spec.items()
        vector = path == "plant.x0"

        def value(v, k):
            if vector and isinstance(v, list):
                return ck.numbers(v, k, n_x)
            return ck.number(v, k)

        if kind == "spread":
            if path.startswith("controller.") and path.count(".") == 1:
                raise ck.fail(key, "spread needs one loop's gain (controller.loopI.GAIN): the "
                                   "loops' nominal values differ")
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
    return out


def _parse_falsify(ck: _Checker, t: dict, cfg: dict) -> dict:
    ck.keys(t, "falsify")
    out = {
        "objective": ck.string(t.get("objective", "reaching_ratio"), "falsify.objective",
                               OBJECTIVES),
        "maxiter": ck.integer(t.get("maxiter", 20), "falsify.maxiter", low=1),
        "popsize": ck.integer(t.get("popsize", 8), "falsify.popsize", low=1),
        "seed": ck.integer(t.get("seed", 0), "falsify.seed", low=0),
        "t_final": ck.number(t.get("t_final", cfg["simulation"]["t_final"]), "falsify.t_final",
                             low=0.0, strict_low=True),
        "out": ck.string(t.get("out", ""), "falsify.out"),
    }
    bounds = ck.table(t.get("bounds", {}), "falsify.bounds")
    if not bounds:
        raise ck.fail("falsify.bounds", "missing: give the search box, \"path\" = [lo, hi]")
    out["bounds"] = {}
    for path, pair in bounds.items():
        key = f"falsify.bounds.{path!r}"
        _check_path(ck, cfg, path, key, vector_ok=False)
        if path == "simulation.seed" or path.rpartition(".")[2] in _INTEGER_GAINS:
            raise ck.fail(key, "the optimiser searches real values only")
        lo, hi = ck.numbers(pair, key, 2)
        if not lo < hi:
            raise ck.fail(key, f"needs lo < hi, got {pair!r}")
        _build_checked(ck, _with(cfg, {path: lo}), f"{key} = {lo:g}", plant=False)
        _build_checked(ck, _with(cfg, {path: hi}), f"{key} = {hi:g}", plant=False)
        out["bounds"][path] = [lo, hi]
    return out


def _with(cfg: dict, params: Mapping) -> dict:
    out = copy.deepcopy(cfg)
    for path, value in params.items():
        _assign(out, path, value)
    return out


def _check_sweep_values(ck: _Checker, exp: Experiment) -> None:
    """Every grid point (and the ends of every uniform draw) must give admissible gains."""
    if math.prod(len(v) for v in exp.grid.values()) <= 100_000:
        for point in exp.grid_points():
            if any(p.startswith("controller.") for p in point):
                _build_checked(ck, exp.resolve(point), f"sweep.grid point {point}", plant=False)
    for path, spec in exp.random.items():
        if path.startswith("controller.") and "uniform" in spec:
            for end in spec["uniform"]:
                _build_checked(ck, _with(exp.config, {path: end}),
                               f"sweep.random.{path!r} = {end:g}", plant=False)


# ----------------------------------------------------------------------------- building
@dataclass(frozen=True)
class Built:
    """What the simulator needs for one configuration."""

    plant: object          # fvsafc.model.plant.Plant
    controllers: tuple     # LoopController per loop
    simulation: dict       # t_final, dt, substeps, band, seed, weights_seed, divergence_bound


def _build_checked(ck: _Checker, cfg: dict, what: str, *, plant: bool = True) -> None:
    try:
        if plant:
            build(cfg)
        else:
            _controllers(cfg, None)
    except ExperimentError:
        raise
    except ParameterError as exc:
        if not what:
            raise ExperimentError(f"{ck.file}: {exc}") from None
        raise ck.fail(what, str(exc)) from None


def build(cfg: dict) -> Built:
    """Plant, controllers and run options of a resolved configuration (cached per config)."""
    return _build_cached(json.dumps(_canonical(cfg), sort_keys=True))


@lru_cache(maxsize=64)
def _build_cached(text: str) -> Built:
    cfg = json.loads(text)
    plant = _plant(cfg)
    return Built(plant, tuple(_controllers(cfg, plant)), dict(cfg["simulation"]))


def _plant(cfg: dict):
    from fvsafc.model.plant import CoefficientVariation, DisturbanceNoise, Plant, delayed, state, t

    p = cfg["plant"]
    n = p["loops"]
    params = p["parameters"]
    psym = {k: sp.Symbol(k, real=True) for k in params}
    where = "plant"
    base = None
    if "example" in p:
        from fvsafc.examples import paper as examples

        base = (examples.example1(p["variant"]) if p["example"] == "example1"
                else examples.example2(p["spring_k"]))

    def parse(key: str, allowed) -> tuple | None:
        if key not in p:
            return None
        table = {s.name: s for s in allowed} | psym
        return tuple(parse_expression(text, table, where=f"{where}.{key}[{i}]")
                     for i, text in enumerate(p[key]))

    f = parse("f", (*state(n), t)) or base.f
    g = parse("g", (*delayed(n), t)) or base.g
    tau = parse("tau", (t,)) or base.tau
    d = parse("d", (t,)) or (base.d if base is not None else (sp.Integer(0),) * n)
    # Parameters in f or g are runtime coefficients; the rest are numbers in tau and d.
    used = set().union(*(e.free_symbols for e in (*f, *g)))
    used_names = {s.name for s in used}
    coefficients = {k: v for k, v in params.items() if k in used_names}
    values = {psym[k]: sp.Float(v) if not float(v).is_integer() else sp.Integer(int(v))
              for k, v in params.items()}
    by_name = lambda e: e.xreplace({s: values[psym[s.name]] for s in e.free_symbols  # noqa: E731
                                    if s.name in params})
    tau, d = tuple(by_name(e) for e in tau), tuple(by_name(e) for e in d)
    variation = noise = None
    if "variation" in p:
        variation = CoefficientVariation(**p["variation"])
    elif base is not None:
        variation = base.variation
    if "noise" in p:
        noise = DisturbanceNoise(**p["noise"])
    elif base is not None:
        noise = base.noise
    name = base.name if base is not None else cfg["experiment"]["name"]
    description = base.description if base is not None else cfg["experiment"]["description"]
    try:
        return Plant(name=name, f=tuple(f), g=tuple(g), tau=tau, d=d, x0=tuple(p["x0"]),
                     coefficients=coefficients, variation=variation, noise=noise,
                     description=description)
    except ParameterError as exc:
        raise ParameterError(f"plant: {exc}") from None


def _controllers(cfg: dict, plant) -> list:
    from fvsafc.control.controller import fvsafc, fvsafc_gradient, fvsafc_linear_reach, gd_fuzzy, linear_smc
    from fvsafc.control.fuzzy_basis import FuzzyBasis
    from fvsafc.model.plant import t

    c, p = cfg["controller"], cfg["plant"]
    n = p["loops"]
    if "reference" in c:
        psym = {k: sp.Symbol(k, real=True) for k in p["parameters"]}
        refs = [parse_expression(text, {"t": t} | psym, where=f"controller.reference[{i}]")
                for i, text in enumerate(c["reference"])]
        values = {psym[k]: v for k, v in p["parameters"].items()}
        refs = [r.xreplace({s: sp.Float(values[s]) for s in r.free_symbols if s in values})
                for r in refs]
    else:
        from fvsafc.examples import paper as examples

        # The references of examples.example1_controllers / example2_controllers.
        refs = (list(examples.example1_references()) if p["example"] == "example1"
                else [sp.sin(t) / 10] * n)
    basis = FuzzyBasis.uniform(2 * n, centres=c["centres"], width=c["width"])
    kind = c["kind"]
    out = []
    for i, (gains, ref) in enumerate(zip(c["loop"], refs)):
        where = f"controller.loop[{i + 1}]"
        try:
            if kind.startswith("fvsafc"):
                params = FVSAFCParams.from_flat(**{g: gains[g] for g in FVSAFC_GAINS})
                kw = dict(basis=basis, n_states=2 * n, eps_source=c["eps_source"],
                          filter_time=c["filter_time"])
                if kind == "fvsafc":
                    ctrl = fvsafc(params, ref, **kw)
                elif kind == "fvsafc-gd":
                    _positive_gains(gains, ("gamma",))
                    ctrl = fvsafc_gradient(params, ref, gamma=gains["gamma"], **kw)
                else:
                    _positive_gains(gains, ("k",))
                    ctrl = fvsafc_linear_reach(params, ref, k=gains["k"], **kw)
            elif kind in ("linear-smc", "linear-smc-sgn"):
                _positive_gains(gains, CONTROLLER_KINDS[kind])
                ctrl = linear_smc(gains["c"], gains["K"], ref, Phi=gains.get("Phi", 0.05),
                                  sign=kind == "linear-smc-sgn")
            else:
                _positive_gains(gains, CONTROLLER_KINDS[kind])
                ctrl = gd_fuzzy(gains["c"], gains["K"], gains["gamma"], ref, Phi=gains["Phi"],
                                basis=basis, n_states=2 * n, eps_source=c["eps_source"])
        except ExpressionError:
            raise
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from None
        out.append(ctrl)
    return out


def _positive_gains(gains: Mapping, names: Sequence[str]) -> None:
    for name in names:
        if not gains[name] > 0:
            raise ParameterError(f"{name} must be > 0, got {gains[name]:g}")


# ----------------------------------------------------------------------------- one run
def initial_weights(seed: int, n_loops: int, n_rules: int) -> np.ndarray:
    """U[0, 1] initial weights of ``seed``: the draw :func:`fvsafc.simulation.simulator.simulate` makes."""
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[0])
    return rng.uniform(0.0, 1.0, size=(n_loops, 2, n_rules))


def n_rules(built: Built) -> int:
    fuzzy = [c for c in built.controllers if c.uses_fuzzy]
    return fuzzy[0].basis_f.n_rules if fuzzy else 1


def simulate_config(cfg: dict, *, t_final: float | None = None):
    """One traced run (:func:`fvsafc.simulation.simulator.simulate`) of a resolved configuration."""
    from fvsafc.simulation.simulator import simulate

    b = build(cfg)
    s = b.simulation
    weights = initial_weights(s["weights_seed"], b.plant.n_loops, n_rules(b))
    return simulate(b.plant, list(b.controllers), t_final or s["t_final"], dt=s["dt"],
                    substeps=s["substeps"], seed=s["seed"], weights=weights, band=s["band"],
                    divergence_bound=s["divergence_bound"])


# ----------------------------------------------------------------------------- writing
def dumps_toml(doc: Mapping) -> str:
    """TOML text of a nested mapping of tables, arrays of tables, strings, numbers and arrays
    (what experiment files hold); ``tomllib.loads`` reads it back to an equal mapping."""
    lines: list[str] = []

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            if math.isnan(v):
                return "nan"
            if math.isinf(v):
                return "inf" if v > 0 else "-inf"
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, Mapping):
            return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + "}"
        raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML")

    def key(k: str) -> str:
        return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)

    def is_table_array(v) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(x, Mapping) for x in v)

    def emit(table: Mapping, prefix: str) -> None:
        simple = [(k, v) for k, v in table.items()
                  if not isinstance(v, Mapping) and not is_table_array(v)]
        if prefix and (simple or not table):
            lines.append(f"\n[{prefix}]")
        for k, v in simple:
            lines.append(f"{key(k)} = {value(v)}")
        for k, v in table.items():
            name = f"{prefix}.{key(k)}" if prefix else key(k)
            if isinstance(v, Mapping):
                emit(v, name)
            elif is_table_array(v):
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    for k2, v2 in item.items():
                        lines.append(f"{key(k2)} = {value(v2)}")

    emit(doc, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def config_document(cfg: Mapping, *, name: str, description: str = "") -> dict:
    """An experiment document (no sweep) holding the resolved configuration ``cfg`` as plain
    values, so that ``fvsafc simulate`` reruns exactly that case (weights seed included)."""
    doc: dict = {"experiment": {"name": name, "description": description}}
    p = cfg["plant"]
    plant = {k: p[k] for k in ("example", "variant", "spring_k") if k in p}
    plant["loops"] = p["loops"]
    for k in ("f", "g", "tau", "d"):
        if k in p:
            plant[k] = list(p[k])
    plant["x0"] = [float(v) for v in p["x0"]]
    plant["parameters"] = dict(p["parameters"])
    for k in ("variation", "noise"):
        if k in p:
            plant[k] = dict(p[k])
    doc["plant"] = plant
    c = cfg["controller"]
    doc["controller"] = {k: v for k, v in c.items() if k != "loop"}
    doc["controller"]["loop"] = [dict(g) for g in c["loop"]]
    doc["simulation"] = dict(cfg["simulation"])
    return doc

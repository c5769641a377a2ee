"""Checking an experiment file against its schema, into a validated :class:`Experiment`.

:func:`parse_experiment` reads the TOML text of the format documented in
:mod:`fvsafc.experiments.experiment`, checks every key (unknown keys, wrong types, out-of-range
values, unparsable expressions, gains outside a controller's admissible set) and fills in the
defaults. Every failure is an :class:`~fvsafc.experiments.config.ExperimentError` naming the
file, the key and the reason. The allowed built-in examples, plant options, controller kinds
and their gains come from :mod:`fvsafc.examples.registry` and :mod:`fvsafc.control.registry`.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path

from fvsafc.common.errors import ParameterError
from fvsafc.control.estimator_inputs import BASIS_CHOICES, estimator_inputs
from fvsafc.control.registry import CONTROLLERS, ControllerSpec, sliding_gain_names
from fvsafc.derive.symbolic import REACHING_LAWS, SURFACES
from fvsafc.examples.registry import DEFAULT_CENTRES, DEFAULT_WIDTH, EXAMPLE_NAMES, EXAMPLES
from fvsafc.experiments.build import build, build_plant
from fvsafc.experiments.checker import Checker
from fvsafc.experiments.config import Experiment, ExperimentError, fingerprint, state_names
from fvsafc.experiments.expressions import CONSTANTS, FUNCTIONS
from fvsafc.experiments.file_checks import (
    build_checked,
    check_ceilings,
    check_delays_continuous,
    check_horizon,
    check_initial_state,
    check_parameters_used,
    check_sweep_values,
    check_time_functions,
    parse_tuning,
)
from fvsafc.experiments.schema_sweep import (
    OBJECTIVES,
    parse_falsify,
    parse_grid,
    parse_random,
    parse_seeds,
)
from fvsafc.model.plant import unit_problem

__all__ = ["load_experiment", "parse_experiment", "OBJECTIVES", "SECTIONS", "KEYS",
           "SIMULATION_DEFAULTS", "PLANT_OPTIONS"]

#: Plant options of the built-in examples besides the variant (``spring_k``).
PLANT_OPTIONS: tuple[str, ...] = tuple(sorted({k for ex in EXAMPLES.values() for k in ex.options}))

SECTIONS = {"experiment", "plant", "controller", "simulation", "sweep", "falsify", "tuning"}
#: Allowed keys per table; the controller tables also take every gain of the registry.
KEYS = {
    "experiment": {"name", "description"},
    "plant": {"example", "variant", *PLANT_OPTIONS, "loops", "f", "g", "tau", "d", "x0",
              "parameters", "variation", "noise", "units"},
    "plant.variation": {"amplitude", "cutoff_hz", "order"},
    "plant.noise": {"low", "high", "start"},
    "controller": {"kind", "eps_source", "filter_time", "centres", "width", "reference", "loop",
                   "surface", "reaching", "basis"},
    "controller.loop": set(),
    "simulation": {"t_final", "dt", "substeps", "band", "seed", "weights_seed",
                   "divergence_bound"},
    "sweep": {"seeds", "batch_size", "grid", "random", "reaching"},
    "sweep.seeds": {"start", "count"},
    "falsify": {"objective", "maxiter", "popsize", "seed", "t_final", "out", "bounds"},
    "tuning": {"weights"},
}
#: Largest Butterworth order of ``[plant.variation]``.
MAX_VARIATION_ORDER = 64

SIMULATION_DEFAULTS = {"t_final": 10.0, "dt": 1e-3, "substeps": 1, "band": 5e-3, "seed": 0,
                       "divergence_bound": 1e6}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z_0-9]*\Z")


def _all_gains() -> list[str]:
    """Every gain name of the controller registry, read when a file is checked."""
    return sorted({g for spec in CONTROLLERS.values() for g in spec.gains.names})


# ----------------------------------------------------------------------------- type checks
class _Checker(Checker):
    """The type and range checks, and the allowed keys of each table (:data:`KEYS`)."""

    def keys(self, table: Mapping, section: str, key: str | None = None) -> None:
        allowed = set(KEYS[section])
        if section.startswith("controller"):
            allowed |= set(_all_gains())
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.fail(key or section, f"unknown key(s) {unknown}; allowed: "
                                            f"{sorted(allowed)}")


def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment file.

    Parameters
    ----------
    path : str or Path
        The TOML file (format in :mod:`fvsafc.experiments.experiment`).

    Returns
    -------
    Experiment
        With :attr:`~Experiment.file` set to ``path``.

    Raises
    ------
    ExperimentError
        Naming the file, the key and the reason.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ExperimentError(f"{path}: cannot read: {exc.strerror}") from None
    return parse_experiment(text, str(path))


def parse_experiment(text: str, file: str = "<experiment>") -> Experiment:
    """Validate the TOML text of an experiment file.

    Parameters
    ----------
    text : str
        The file's content.
    file : str
        Names the file in error messages and anchors relative output paths.

    Returns
    -------
    Experiment
        Defaults filled in; every grid point and the ends of every uniform draw checked.

    Raises
    ------
    ExperimentError
        Naming the file, the key and the reason.
    """
    ck = _Checker(file)
    if text.startswith("\ufeff"):
        # tomllib reports "Invalid statement (at line 1, column 1)", of a character no editor shows.
        raise ExperimentError(f"{file}: not valid TOML: it starts with a byte-order mark "
                              "(U+FEFF, written by some Windows editors); save it as UTF-8 "
                              "without BOM")
    try:
        raw = tomllib.loads(text)
    except ValueError as exc:  # TOMLDecodeError, and an integer beyond Python's digit limit
        reason = str(exc).split("; use sys.")[0]
        raise ExperimentError(f"{file}: not valid TOML: {reason}") from None
    unknown = sorted(set(raw) - SECTIONS)
    if unknown:
        raise ck.fail("(top level)", f"unknown key(s) {unknown}; allowed: {sorted(SECTIONS)}")
    if "plant" not in raw:
        raise ck.fail("plant", "missing: every experiment needs a [plant] table")
    meta = ck.table(raw.get("experiment", {}), "experiment")
    ck.keys(meta, "experiment")
    config = {"experiment": {
        "name": _experiment_name(ck, meta.get("name", Path(file).stem)),
        "description": ck.string(meta.get("description", ""), "experiment.description")}}
    config["plant"] = _parse_plant(ck, ck.table(raw["plant"], "plant"))
    try:
        built = build_plant(config)  # expressions fail here, in file order, before the controller
    except ParameterError as exc:
        raise ExperimentError(f"{file}: {exc}") from None
    check_initial_state(ck, built)
    config["controller"] = _parse_controller(ck, ck.table(raw.get("controller", {}),
                                                          "controller"), config["plant"])
    config["simulation"] = _parse_simulation(ck, ck.table(raw.get("simulation", {}),
                                                          "simulation"), built.n_loops)
    _check_variation(ck, built, config["simulation"])
    # Build once: out-of-range gains and bad expressions fail here, before any sweep runs.
    build_checked(ck, config, "")
    check_parameters_used(ck, raw["plant"].get("parameters", {}), config)
    sweep = ck.table(raw.get("sweep", {}), "sweep")
    ck.keys(sweep, "sweep")
    grid, random = parse_grid(ck, sweep, config), parse_random(ck, sweep, config)
    seeds = parse_seeds(ck, sweep.get("seeds"), config["simulation"]["weights_seed"])
    batch_size = ck.integer(sweep.get("batch_size", 500), "sweep.batch_size", low=1)
    falsify = None
    if "falsify" in raw:
        falsify = parse_falsify(ck, ck.table(raw["falsify"], "falsify"), config)
    # The reaching columns are part of a case's stored result: a store with them is another one.
    reaching = ck.boolean(sweep.get("reaching", False), "sweep.reaching")
    tuning = parse_tuning(ck, raw.get("tuning"), config["plant"]["loops"])
    exp = Experiment(file, config, grid, random, seeds, batch_size, falsify, reaching, tuning)
    object.__setattr__(exp, "fingerprint", fingerprint(
        {**config, "sweep": {"reaching": True}} if reaching else config, random))
    object.__setattr__(exp, "source", text)
    check_sweep_values(ck, exp)
    built = build(exp.config)
    check_delays_continuous(ck, exp, built)
    check_ceilings(ck, exp, built)
    check_time_functions(ck, exp, built)
    return exp


# ----------------------------------------------------------------------------- tables
def _experiment_name(ck: _Checker, value) -> str:
    """``experiment.name``: it names output files and folders, so one plain path component."""
    name = ck.string(value, "experiment.name")
    bad = [c for c in name if c in "/\\:" or ord(c) < 32]
    if not name or name.startswith(".") or bad or len(name) > 100:
        raise ck.fail("experiment.name",
                      "must be a file name (1-100 characters, no leading '.', no '/', '\\', ':' "
                      f"or control characters): it names the output files, got {name!r}")
    return name


def _parse_plant(ck: _Checker, t: dict) -> dict:
    ck.keys(t, "plant")
    out: dict = {}
    example = t.get("example")
    if example is not None:
        example = ck.string(example, "plant.example", EXAMPLE_NAMES)
        spec = EXAMPLES[example]
        variant = spec.variants[0]
        if len(spec.variants) > 1:
            variant = ck.string(t.get("variant", variant), "plant.variant", spec.variants)
            out["variant"] = variant
        elif "variant" in t:
            raise ck.fail("plant.variant", f"{example} has no variants")
        options = {}
        for key in PLANT_OPTIONS:
            if key in spec.options:
                # The examples' options are physical constants (a spring), never negative.
                options[key] = ck.number(t.get(key, spec.options[key]), f"plant.{key}",
                                         low=0.0)
            elif key in t:
                owners = [n for n, ex in EXAMPLES.items() if key in ex.options]
                raise ck.fail(f"plant.{key}", f"applies to {' and '.join(owners)} only")
        plant = spec.plant(variant, **options)
        out.update(options)
        out["example"] = example
        loops = plant.n_loops
        if "loops" in t and ck.integer(t["loops"], "plant.loops") != loops:
            raise ck.fail("plant.loops", f"{example} has {loops} loops, got {t['loops']}")
        defaults = {"parameters": dict(plant.coefficients), "x0": list(plant.x0)}
    else:
        for key in ("variant", *PLANT_OPTIONS):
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
    names = set(state_names(loops)) | {f"{n}_tau" for n in state_names(loops)} | {"t"}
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
    if "units" in t:
        # One text for every loop, or one per loop; checked again by Plant.
        units = t["units"]
        if not isinstance(units, (str, list)):
            raise ck.fail("plant.units", f"must be a string or an array of strings (one per "
                                         f"loop), got {type(units).__name__} {units!r}")
        out["units"] = ([ck.string(units, "plant.units")] * loops if isinstance(units, str)
                        else ck.strings(units, "plant.units", loops))
        for i, u in enumerate(out["units"]):
            if unit_problem(u):
                raise ck.fail("plant.units", f"entry {i + 1} {unit_problem(u)}")
    if "variation" in t:
        v = ck.table(t["variation"], "plant.variation")
        ck.keys(v, "plant.variation")
        out["variation"] = {
            "amplitude": ck.number(v.get("amplitude", 0.5), "plant.variation.amplitude",
                                   low=0.0),
            "cutoff_hz": ck.number(v.get("cutoff_hz", 1.0), "plant.variation.cutoff_hz",
                                   low=0.0, strict_low=True),
            # Designing the filter grows faster than the order (100,000 took 44 s to be
            # refused); double precision gives out far below this bound anyway.
            "order": ck.integer(v.get("order", 2), "plant.variation.order", low=1,
                                high=MAX_VARIATION_ORDER)}
        if not out["variation"]["amplitude"] < 1:
            raise ck.fail("plant.variation.amplitude",
                          "must be < 1 (every coefficient times 1 + a r(t), |r| <= 1, keeps its "
                          f"sign), got {out['variation']['amplitude']:g}")
    if "noise" in t:
        v = ck.table(t["noise"], "plant.noise")
        ck.keys(v, "plant.noise")
        out["noise"] = {k: ck.number(v.get(k, d), f"plant.noise.{k}")
                        for k, d in (("low", 0.0), ("high", 0.5), ("start", 3.0))}
        if not out["noise"]["high"] >= out["noise"]["low"]:
            raise ck.fail("plant.noise.high", f"must be >= plant.noise.low = "
                                              f"{out['noise']['low']:g}, got "
                                              f"{out['noise']['high']:g}")
    return out


def _parse_controller(ck: _Checker, t: dict, plant: dict) -> dict:
    ck.keys(t, "controller")
    loops = plant["loops"]
    example = EXAMPLES.get(plant.get("example"))
    kind = ck.string(t.get("kind", "fvsafc"), "controller.kind", list(CONTROLLERS))
    spec = CONTROLLERS[kind]
    gains = spec.gains.names
    out = {"kind": kind,
           "eps_source": ck.string(t.get("eps_source", "oracle"), "controller.eps_source",
                                   ("oracle", "measured")),
           "filter_time": ck.number(t.get("filter_time", 0.01), "controller.filter_time",
                                    low=0.0, strict_low=True)}
    if kind == "sliding":
        # The pair names the derivation; its parameters are the loop's gains.
        out["surface"] = ck.string(t.get("surface", "fast_terminal"), "controller.surface",
                                   list(SURFACES))
        out["reaching"] = ck.string(t.get("reaching", "two_power"), "controller.reaching",
                                    list(REACHING_LAWS))
        gains = sliding_gain_names(out["surface"], out["reaching"])
    else:
        for key in ("surface", "reaching"):
            if key in t:
                raise ck.fail(f"controller.{key}", f"applies to controller kind 'sliding' only "
                                                   f"(kind {kind!r} has its own)")
    centres = example.centres if example is not None else DEFAULT_CENTRES
    out["centres"] = ck.numbers(t.get("centres", list(centres)), "controller.centres")
    if not out["centres"]:
        raise ck.fail("controller.centres", "needs at least one centre")
    # One width for all sets: a repeated centre is a repeated set, every rule through it twice.
    repeated = sorted({c for c in out["centres"] if out["centres"].count(c) > 1})
    if repeated:
        raise ck.fail("controller.centres", f"must be distinct (one width for every set: a "
                                            f"repeated centre repeats its set), got "
                                            f"{repeated[0]:g} twice in {out['centres']}")
    width = example.width if example is not None else DEFAULT_WIDTH
    out["width"] = ck.number(t.get("width", width), "controller.width", low=0.0,
                             strict_low=True)
    if not math.isfinite(1.0 / out["width"]):   # the Gaussian sets (5) divide by it
        raise ck.fail("controller.width", f"must have a finite reciprocal 1/width (the sets "
                                          f"(5) divide by it), got {out['width']:g}")
    if "basis" in t:
        out.update(_parse_basis(ck, t["basis"], loops))
    if "reference" in t:
        out["reference"] = ck.strings(t["reference"], "controller.reference", loops)
    elif example is None:
        raise ck.fail("controller.reference", "missing: a user plant needs one reference "
                                              "expression xd(t) per loop")
    shared = {}
    for name in _all_gains():
        if name in t:
            shared[name] = _gain(ck, name, t[name], f"controller.{name}", spec, gains)
    per_loop = t.get("loop", [])
    if not isinstance(per_loop, list) or not all(isinstance(x, dict) for x in per_loop):
        raise ck.fail("controller.loop", "must be an array of tables ([[controller.loop]])")
    if per_loop and len(per_loop) != loops:
        raise ck.fail("controller.loop", f"must have one table per loop ({loops}), "
                                         f"got {len(per_loop)}")
    out["loop"] = []
    for i in range(loops):
        # The fvsafc family starts from the example's paper gains of (2), (14), (15).
        paper = example.paper_gains[i] if example is not None else None
        merged = spec.gains.with_defaults({}, paper)
        merged.update(shared)
        if per_loop:
            ck.keys(per_loop[i], "controller.loop", f"controller.loop[{i + 1}]")
            for name, value in per_loop[i].items():
                merged[name] = _gain(ck, name, value, f"controller.loop[{i + 1}].{name}", spec,
                                     gains)
        missing = [g for g in gains if g not in merged]
        if missing:
            raise ck.fail(f"controller.loop[{i + 1}]",
                          f"missing gain(s) {missing} of controller kind {kind!r}")
        out["loop"].append({g: merged[g] for g in gains})
    try:   # shared gains are checked even where every loop overrides them
        spec.loop_gains({**out["loop"][0], **shared})
    except ParameterError as exc:
        # The admissible sets name the gains they refuse ("mu2 must lie in (1, 2)", "mu1 must
        # be > mu2 = ..."): those keys, not every shared one.
        named = _named_gains(exc, shared)
        if named or not _refused_loop(ck, spec, out["loop"], per_loop, kind):
            key = f"controller.{', '.join(named or shared)}"
            raise ck.fail(key, "the shared gains must be admissible as a loop without "
                          f"overrides runs them: {exc}") from None
    return out


def _refused_loop(ck: _Checker, spec: ControllerSpec, loops: list[dict], tables: list,
                  kind: str) -> bool:
    """Refuse the first loop whose own table's gains are inadmissible, by its table.

    Returns False (refusing nothing) when no loop's table gain is to blame: then the shared
    gains are, as the caller names them.
    """
    for i, (gains, table) in enumerate(zip(loops, tables)):
        try:
            spec.loop_gains(gains)
        except ParameterError as exc:
            if _named_gains(exc, table):
                reason = str(exc).removeprefix(f"controller {kind!r}: ")
                raise ck.fail(f"controller.loop[{i + 1}]", reason) from None
    return False


def _named_gains(exc: ParameterError, given: Mapping) -> list[str]:
    """The gains of ``given`` that a refusal of the admissible sets names, in its order."""
    return [w for w in dict.fromkeys(re.findall(r"[A-Za-z_]\w*", str(exc))) if w in given]


def _parse_basis(ck: _Checker, value, loops: int) -> dict:
    """``controller.basis``: "full", "loop" or one list of state indices per loop.

    The full basis is the default and is not stored, so files without the key (and with
    ``basis = "full"``) keep their fingerprint and stored sweeps.
    """
    if isinstance(value, str):
        value = ck.string(value, "controller.basis", BASIS_CHOICES)
        return {} if value == "full" else {"basis": value}
    if not isinstance(value, list) or not all(isinstance(x, list) for x in value):
        raise ck.fail("controller.basis", f"must be one of {list(BASIS_CHOICES)} or an array "
                                          f"of one array of state indices per loop, got "
                                          f"{value!r}")
    try:
        inputs = estimator_inputs(value, loops, key="controller.basis")
    except ParameterError as exc:
        raise ExperimentError(f"{ck.file}: {exc}") from None
    if inputs == estimator_inputs("full", loops):
        return {}
    return {"basis": [list(x) for x in inputs]}


def _gain(ck: _Checker, name: str, value, key: str, spec: ControllerSpec,
          names: tuple[str, ...] | None = None):
    if name not in (names or spec.gains.names):
        what = ("of this surface and reaching law"
                if names is not None and names != spec.gains.names
                else f"of controller kind {spec.name!r}")
        raise ck.fail(key, f"not a gain {what} (gains: {list(names or spec.gains.names)})")
    if name in spec.gains.integer:
        return ck.integer(value, key)
    return ck.number(value, key)


def _check_variation(ck: _Checker, plant, sim: dict) -> None:
    """The coefficient variation's filter at the run's control period, as a run designs it:
    cut-off below the Nyquist rate, a filter of this order that double precision can design and
    whose output over the run does not underflow (``CoefficientVariation.problem``)."""
    variation = getattr(plant, "variation", None)
    if variation is None:
        return
    n_steps = int(round(sim["t_final"] / sim["dt"]))
    problem = variation.problem(n_steps, sim["dt"])
    if problem:
        if problem.startswith("cutoff_hz "):
            raise ck.fail("plant.variation.cutoff_hz", problem[len("cutoff_hz "):])
        raise ck.fail("plant.variation.order", problem)


def _band(ck: _Checker, value, n_loops: int) -> float | list[float]:
    # One band for every loop, or one per loop (each in its loop's unit).
    if not isinstance(value, list):
        return ck.number(value, "simulation.band", low=0.0, strict_low=True)
    if len(value) != n_loops:
        raise ck.fail("simulation.band", f"must be a number or one per loop ({n_loops}), got "
                                         f"{len(value)} entries")
    return [ck.number(v, f"simulation.band[{i}]", low=0.0, strict_low=True)
            for i, v in enumerate(value)]


def _parse_simulation(ck: _Checker, t: dict, n_loops: int) -> dict:
    ck.keys(t, "simulation")
    d = SIMULATION_DEFAULTS
    out = {
        "t_final": ck.number(t.get("t_final", d["t_final"]), "simulation.t_final", low=0.0,
                             strict_low=True),
        "dt": ck.number(t.get("dt", d["dt"]), "simulation.dt", low=0.0, strict_low=True),
        "substeps": ck.integer(t.get("substeps", d["substeps"]), "simulation.substeps", low=1),
        "band": _band(ck, t.get("band", d["band"]), n_loops),
        "seed": ck.seed(t.get("seed", d["seed"]), "simulation.seed"),
        "divergence_bound": ck.number(t.get("divergence_bound", d["divergence_bound"]),
                                      "simulation.divergence_bound", low=0.0, strict_low=True),
    }
    out["weights_seed"] = ck.seed(t.get("weights_seed", out["seed"]),
                                  "simulation.weights_seed")
    check_horizon(ck, "simulation.t_final", out["t_final"], out["dt"])
    return out

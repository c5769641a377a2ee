"""Plant and controllers from a resolved experiment configuration, and one run of it.

:func:`build` turns a resolved configuration (:meth:`fvsafc.experiments.config.Experiment.resolve`)
into what the simulator takes: the plant (a built-in example of
:mod:`fvsafc.examples.registry`, possibly with expressions of the file replacing its own, or a
plant written in the file) and one controller per loop, built by the
:data:`fvsafc.control.registry.CONTROLLERS` entry of ``controller.kind``.
:func:`simulate_config` runs it once with traces.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.estimator_inputs import estimator_inputs
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.registry import CONTROLLERS, LoopContext
from fvsafc.examples.registry import example_spec
from fvsafc.experiments.config import canonical
from fvsafc.experiments.expressions import parse_expression
from fvsafc.model.plant import CoefficientVariation, DisturbanceNoise, Plant, delayed, state, t
from fvsafc.simulation.setup import check_smooth_reference

__all__ = ["Built", "build", "build_plant", "build_controllers", "basis_inputs",
           "initial_weights", "n_rules", "simulate_config"]


@dataclass(frozen=True)
class Built:
    """What the simulator needs for one configuration.

    Attributes
    ----------
    plant : Plant
        The plant, delays and disturbances tabulated from their expressions.
    controllers : tuple of LoopController
        One per loop.
    simulation : dict
        ``t_final, dt, substeps, band, seed, weights_seed, divergence_bound``.
    """

    plant: Plant
    controllers: tuple
    simulation: dict


def build(cfg: dict) -> Built:
    """Plant, controllers and run options of a resolved configuration (cached per config).

    Parameters
    ----------
    cfg : dict
        A resolved configuration.

    Returns
    -------
    Built
        Shared between equal configurations: treat it as read-only.
    """
    return _build_cached(json.dumps(canonical(cfg), sort_keys=True))


@lru_cache(maxsize=64)
def _build_cached(text: str) -> Built:
    cfg = json.loads(text)
    # The plant reads only these two tables: cases of a sweep that draw gains share it (and
    # what is memoised on it: its module key, its delays' analysis).
    plant = _plant_cached(json.dumps({k: cfg[k] for k in ("plant", "experiment")},
                                     sort_keys=True))
    return Built(plant, tuple(build_controllers(cfg)), dict(cfg["simulation"]))


@lru_cache(maxsize=64)
def _plant_cached(text: str) -> Plant:
    return build_plant(json.loads(text))


def build_plant(cfg: dict) -> Plant:
    """The plant of a configuration.

    Parameters
    ----------
    cfg : dict
        A configuration with ``plant`` and ``experiment`` tables.

    Returns
    -------
    Plant
        Parameters that appear in ``f`` or ``g`` become runtime coefficients; the others are
        substituted into ``tau`` and ``d``.

    Raises
    ------
    ParameterError
        Prefixed ``plant:`` when the plant is inadmissible; an
        :class:`~fvsafc.experiments.expressions.ExpressionError` for unparsable text.
    """
    p = cfg["plant"]
    n = p["loops"]
    params = p["parameters"]
    psym = {k: sp.Symbol(k, real=True) for k in params}
    base = None
    if "example" in p:
        spec = example_spec(p["example"])
        base = spec.plant(p.get("variant", "nominal"),
                          **{k: p[k] for k in spec.options if k in p})

    def parse(key: str, allowed) -> tuple | None:
        if key not in p:
            return None
        table = tuple(({s.name: s for s in allowed} | psym).items())
        return tuple(_parsed(text, table, f"plant.{key}[{i}] (loop {i + 1})")
                     for i, text in enumerate(p[key]))

    f = parse("f", (*state(n), t)) or base.f
    g = parse("g", (*delayed(n), t)) or base.g
    tau = parse("tau", (t,)) or base.tau
    d = parse("d", (t,)) or (base.d if base is not None else (sp.Integer(0),) * n)
    # Parameters in f or g are runtime coefficients (sweeping them never recompiles); the
    # rest are numbers in tau and d, which the simulator tabulates.
    used = set().union(*(e.free_symbols for e in (*f, *g)))
    used_names = {s.name for s in used}
    coefficients = {k: v for k, v in params.items() if k in used_names}
    # Whole numbers stay exact so that text gives the very source of the built-in plant.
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
                     description=description,
                     units=tuple(p["units"]) if "units" in p else
                     (base.units if base is not None else ()))
    except ParameterError as exc:
        raise ParameterError(f"plant: {exc}") from None


@lru_cache(maxsize=1024)
def _parsed(text: str, table: tuple[tuple[str, sp.Symbol], ...], where: str) -> sp.Expr:
    """:func:`parse_expression` of a plant's text, once for all the cases of a sweep (the
    parameter values are substituted after parsing)."""
    return parse_expression(text, dict(table), where=where)


def build_controllers(cfg: dict) -> list:
    """The controllers of a configuration, one per loop.

    Parameters
    ----------
    cfg : dict
        A configuration with ``plant`` and ``controller`` tables.

    Returns
    -------
    list of LoopController
        Built by the registry entry of ``controller.kind`` with each loop's gains, the fuzzy
        estimators on the states of ``controller.basis`` (:func:`basis_inputs`).

    Raises
    ------
    ParameterError
        Prefixed ``controller.loop[I]:`` for a gain outside its admissible set.
    """
    c, p = cfg["controller"], cfg["plant"]
    n = p["loops"]
    if "reference" in c:
        psym = {k: sp.Symbol(k, real=True) for k in p["parameters"]}
        refs = [parse_expression(text, {"t": t} | psym,
                                 where=f"controller.reference[{i}] (loop {i + 1})")
                for i, text in enumerate(c["reference"])]
        for i, (text, ref) in enumerate(zip(c["reference"], refs)):
            check_smooth_reference(ref, f"controller.reference[{i}] (loop {i + 1}): {text!r}")
        values = {psym[k]: v for k, v in p["parameters"].items()}
        refs = [r.xreplace({s: sp.Float(values[s]) for s in r.free_symbols if s in values})
                for r in refs]
    else:
        refs = list(example_spec(p["example"]).references)
    basis = FuzzyBasis.uniform(2 * n, centres=c["centres"], width=c["width"])
    inputs = basis_inputs(cfg)
    spec = CONTROLLERS[c["kind"]]
    out = []
    for i, (gains, ref) in enumerate(zip(c["loop"], refs)):
        ctx = LoopContext(ref, basis, 2 * n, c["eps_source"], c["filter_time"],
                          c.get("surface", "fast_terminal"), c.get("reaching", "two_power"),
                          inputs[i] if inputs else None)
        try:
            out.append(spec.build(ctx, gains))
        except ParameterError as exc:
            raise ParameterError(f"controller.loop[{i + 1}]: {exc}") from None
    return out


#: The loop prefix :func:`fvsafc.experiments.build.build_controllers` gives a gain's error.
_LOOP_GAIN = re.compile(r"controller\.loop\[(\d+)\]: (\w+) ")


def swept_key(message: str, swept: Mapping) -> str:
    """``message`` with its ``controller.loop[I]: GAIN`` named as the sweep spells the path
    that set it (``controller.loopI.GAIN`` or ``controller.GAIN``), when the sweep set it.

    Parameters
    ----------
    message : str
        A refusal of :func:`fvsafc.experiments.build.build_controllers`.
    swept : mapping
        The paths a grid point or draw set, and their values.

    Returns
    -------
    str
        The message; unchanged for a gain the file itself sets, which keeps the file's
        ``[[controller.loop]]`` name.
    """
    m = _LOOP_GAIN.match(message)
    if m is None:
        return message
    i, gain = m.groups()
    for path in (f"controller.loop{i}.{gain}", f"controller.{gain}"):
        if path in swept:
            where = f" (loop {i})" if path == f"controller.{gain}" else ""
            return f"{path} {message[m.end():]}{where}"
    return message


def basis_inputs(cfg: dict) -> tuple[tuple[int, ...], ...]:
    """Per loop, the states its fuzzy estimators read, from ``controller.basis``.

    Parameters
    ----------
    cfg : dict
        A configuration with ``plant`` and ``controller`` tables.

    Returns
    -------
    tuple of tuple of int
        :func:`~fvsafc.control.estimator_inputs.estimator_inputs` of ``controller.basis``;
        empty for the full-state basis (the default), which builds as before.

    Raises
    ------
    ParameterError
        Naming ``controller.basis`` and the value for an inadmissible choice.
    """
    n = cfg["plant"]["loops"]
    choice = cfg["controller"].get("basis", "full")
    inputs = estimator_inputs(choice, n, key="controller.basis")
    return () if inputs == estimator_inputs("full", n) else inputs


def initial_weights(seed: int, n_loops: int, n_rules: int) -> np.ndarray:
    """U[0, 1] initial fuzzy weights of ``seed``.

    Parameters
    ----------
    seed : int
        The case seed.
    n_loops, n_rules : int
        Shape of the draw.

    Returns
    -------
    ndarray (n_loops, 2, n_rules)
        The draw :func:`fvsafc.simulation.simulator.simulate` makes from ``seed`` (stream 0).
    """
    # Stream 0 of SeedSequence(seed).spawn(3), built directly: the same draw at half the cost.
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(0,)))
    return rng.uniform(0.0, 1.0, size=(n_loops, 2, n_rules))


def n_rules(built: Built) -> int:
    """Number of fuzzy rules per estimator of a built configuration.

    Parameters
    ----------
    built : Built
        From :func:`build`.

    Returns
    -------
    int
        The rules of the first fuzzy loop's basis, 1 without fuzzy loops.
    """
    fuzzy = [c for c in built.controllers if c.uses_fuzzy]
    return fuzzy[0].basis_f.n_rules if fuzzy else 1


def simulate_config(cfg: dict, *, t_final: float | None = None, throw: bool = True):
    """One traced run of a resolved configuration.

    Parameters
    ----------
    cfg : dict
        A resolved configuration.
    t_final : float, optional
        Horizon (s); default ``simulation.t_final``.
    throw : bool
        Raise a failed run (``SimulationDiverged``, ``DelayLookupFailed``) instead of
        returning it with its status (the callers here report the exception).

    Returns
    -------
    SimResult
        From :func:`fvsafc.simulation.simulator.simulate`, the weights drawn from
        ``simulation.weights_seed``.
    """
    from fvsafc.simulation.simulator import simulate

    b = build(cfg)
    s = b.simulation
    weights = initial_weights(s["weights_seed"], b.plant.n_loops, n_rules(b))
    return simulate(b.plant, list(b.controllers), t_final or s["t_final"], dt=s["dt"],
                    substeps=s["substeps"], seed=s["seed"], weights=weights, band=s["band"],
                    divergence_bound=s["divergence_bound"], throw=throw)

"""Inputs of the compiled loop: the time grid, tabulated delays, disturbances and references,
seeded scenario tables, and the per-loop controller arrays.

Everything here runs once per call of :func:`fvsafc.simulation.simulator.simulate` (or a batch)
before the loop; the plain-Python reference loop (:mod:`fvsafc.simulation.reference_sim`) uses
the same functions, so both see identical inputs for the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import sympy as sp

from fvsafc.common.checks import real_number
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import (
    ADAPTATIONS,
    EPS_SOURCES,
    OPEN_LOOP_PAIR,
    LoopController,
    check_admissible,
    check_filter_times,
)
from fvsafc.control.laws import LAW_IDS, OPEN_LOOP
from fvsafc.model.plant import Plant, check_expression
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.delay_tables import time_tables
from fvsafc.simulation.signals import checked_band
from fvsafc.simulation.time_functions import on_grid, time_function

__all__ = ["RunTables", "run_tables", "control_grid", "loop_arrays",
           "reference_table", "scenario_tables", "random_streams", "random_stream", "NON_SMOOTH",
           "check_smooth_reference", "check_run_options", "check_seed", "MAX_SEED"]

#: Seeds lie in [0, MAX_SEED): the int64 range the stores and batch columns hold.
MAX_SEED = 2 ** 63


class RunTables(NamedTuple):
    """What every run on one time grid shares (:mod:`fvsafc.simulation.setup` builds it).

    Attributes
    ----------
    n_steps, substeps : int
        Control periods and RK4 steps per period.
    dt : float
        Control period.
    n_hist : int
        History intervals before t = 0.
    ref : ndarray (n_steps, n_loops, 3)
        References and their derivatives at the control instants.
    tautab, dtab : ndarray
        Delays and deterministic disturbances at the half-step times.
    ptab, p_stride, dntab, dn_stride
        Coefficients and disturbance noise per step (stride 0: one shared row).
    tail_step : int
        First step of the tail ``t_k >= t_final / 2`` (the D of (33)-(35)).
    times : ndarray (n_steps,)
        The control instants.
    h : float
        RK4 step (node spacing of the history).
    """

    n_steps: int
    substeps: int
    dt: float
    n_hist: int
    ref: np.ndarray
    tautab: np.ndarray
    dtab: np.ndarray
    ptab: np.ndarray
    p_stride: int
    dntab: np.ndarray
    dn_stride: int
    tail_step: int
    times: np.ndarray
    h: float



def check_seed(seed, name: str = "seed") -> int:
    """Check a seed: an integer in [0, 2^63).

    Parameters
    ----------
    seed : int
        Seeds the weights, variation and noise streams (``numpy.random.SeedSequence``).
    name : str
        Names the seed in the message.

    Returns
    -------
    int
        ``seed`` as a Python int.

    Raises
    ------
    ParameterError
        For a boolean, a non-integer, a negative seed or one of 2^63 or more.
    """
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ParameterError(f"{name} must be a non-negative integer below 2^63, got "
                             f"{type(seed).__name__} {seed!r}")
    if not 0 <= int(seed) < MAX_SEED:
        raise ParameterError(f"{name} must be a non-negative integer below 2^63, got {int(seed)}")
    return int(seed)


def check_run_options(plant, band, divergence_bound, seed) -> None:
    """Check the plant and the scalar options of a run before any work.

    Parameters
    ----------
    plant : Plant
        The plant (1); anything else (e.g. an example's name) is refused.
    band : float or sequence of float
        Settle band of the metrics (Table 1 uses 5e-3), finite and > 0; one per loop or
        shared (:func:`fvsafc.simulation.signals.checked_band`).
    divergence_bound : float
        |x| above it stops the run; > 0 (may be inf).
    seed : int
        In [0, 2^63) (:func:`check_seed`).

    Raises
    ------
    ParameterError
        Naming the option and the value (``band must be a finite number > 0, got 'x'``).
    """
    if not isinstance(plant, Plant):
        raise ParameterError(f"plant must be a Plant (fvsafc.get_example gives the "
                             f"paper's), got {type(plant).__name__} {plant!r}")
    checked_band(band, plant.n_loops)
    bound = real_number("divergence_bound", divergence_bound)
    if not bound > 0:
        raise ParameterError(f"divergence_bound must be > 0, got {divergence_bound!r}")
    check_seed(seed)

#: Functions a reference may not use: the control law (15) needs xd' and xd'', and these
#: have kinks or jumps (their derivatives hold DiracDelta impulses the sampled loop cannot see).
NON_SMOOTH: dict[type, str] = {
    sp.Abs: "abs", sp.sign: "sign", sp.Piecewise: "step", sp.Heaviside: "Heaviside",
    sp.Max: "max", sp.Min: "min", sp.floor: "floor", sp.ceiling: "ceiling",
    sp.DiracDelta: "DiracDelta",
}


def checked_weights(weights, shape: tuple[int, ...]) -> np.ndarray:
    """Initial weights given by the caller, as a float array of ``shape``, all finite.

    Parameters
    ----------
    weights : array_like
        The weights [v1; v2] of (10) per loop.
    shape : tuple of int
        ``(n_loops, 2, n_rules)``.

    Returns
    -------
    ndarray

    Raises
    ------
    ParameterError
        Naming the expected shape and what was given: not numbers, another shape, or a
        value that is not finite (with its index).
    """
    try:
        dtype = np.asarray(weights).dtype
        v = np.array(weights, dtype=float) if dtype.kind not in "bc" else None
    except (TypeError, ValueError):
        # Formatted only here: printing the array cost every batch milliseconds.
        raise ParameterError(f"weights must be an array of numbers of shape {shape}, got "
                             f"{type(weights).__name__} {str(weights)[:60]}") from None
    if v is None:
        # booleans are no weights, and a complex weight would lose its imaginary part
        raise ParameterError(f"weights must be an array of real numbers of shape {shape}, got "
                             f"{type(weights).__name__} of {dtype}")
    if v.shape != tuple(shape):
        raise ParameterError(f"weights must have shape {tuple(shape)}, got {v.shape}")
    bad = np.argwhere(~np.isfinite(v))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise ParameterError(f"weights must be finite, got {v[idx]} at index {idx} (and "
                             f"{len(bad) - 1} more)" if len(bad) > 1 else
                             f"weights must be finite, got {v[idx]} at index {idx}")
    return v


def check_smooth_reference(reference: sp.Expr, where: str = "reference") -> None:
    """Refuse a reference xd(t) that is not smooth.

    The control law (15) uses xd' and xd'' (Assumption 1: xd twice differentiable), taken
    symbolically; a kink (``abs``, ``max``, ``min``) or a jump (``sign``, ``step``,
    ``floor``) has derivatives with impulses that the sampled loop would drop, so such a
    reference is refused rather than silently mistreated.

    Parameters
    ----------
    reference : sympy.Expr
        xd(t).
    where : str
        Names the reference in the message (``controller.reference[0]: 'abs(t - 0.5)'``).

    Raises
    ------
    ParameterError
        Naming the non-smooth functions found.
    """
    check_expression(where, sp.sympify(reference))
    found = sorted({name for kind, name in NON_SMOOTH.items() if reference.atoms(kind)})
    if found:
        raise ParameterError(
            f"{where}: the reference must be smooth, it uses {', '.join(found)}: the control "
            f"law (15) needs xd' and xd'' (Assumption 1), whose impulses at a kink or jump "
            f"would be lost; use a smooth function (e.g. tanh(k*(t - t0)) for a step)")


def loop_arrays(plant: Plant, controllers: Sequence[LoopController]) -> dict:
    """Controller data of every loop as the arrays the compiled loop reads.

    Laws (15) by code, surface, reaching and adaptation (14) parameters, fuzzy-basis centres
    and widths, estimator inputs, which earlier loop's basis a loop may reuse, and ``g_now``:
    1 for a loop whose delay is identically zero, whose g-estimator (7) reads the current
    state x(t_k) = x(t_k - 0) rather than a stored node.

    Parameters
    ----------
    plant : Plant
        The plant as given, not its :meth:`~Plant.sampled_data_form` (whose delay-free loops
        carry the step h as delay): loop count, state size, delays.
    controllers : sequence of LoopController
        One per loop.

    Returns
    -------
    dict
        Array name -> ndarray, and ``n_rules`` (rules per basis).
    """
    n = plant.n_loops
    if not isinstance(controllers, (list, tuple)) or not all(
            isinstance(c, LoopController) for c in controllers):
        raise ParameterError(f"controllers must be a list of one LoopController per loop ({n}), "
                             f"got {type(controllers).__name__} {str(controllers)[:60]}")
    if len(controllers) != n:
        raise ParameterError(f"need one controller per loop ({n}), got {len(controllers)}")
    for i, c in enumerate(controllers):
        # The gains against the admissible sets of their laws (2), (14), (15): a controller
        # built directly (or by a baseline's factory) is checked here, before any work.
        try:
            check_admissible(c)
        except ParameterError as exc:
            raise ParameterError(f"controller of loop {i + 1} ({c.name!r}): {exc}") from None
    fuzzy = [c for c in controllers if c.uses_fuzzy]
    if fuzzy:
        n_in, m = fuzzy[0].basis_f.centres.shape
        for c in fuzzy:
            for b in (c.basis_f, c.basis_g):
                if b.centres.shape != (n_in, m):
                    raise ParameterError(
                        f"all fuzzy bases must have the same shape {(n_in, m)} (inputs, sets); "
                        f"controller {c.name!r} has {b.centres.shape}")
    else:
        n_in, m = 1, 1
    arr = {
        "law_id": np.array([OPEN_LOOP if (c.surface, c.reaching) == OPEN_LOOP_PAIR
                            else LAW_IDS[(c.surface, c.reaching)] for c in controllers], np.int64),
        "surf_p": np.zeros((n, 4)), "reach_p": np.zeros((n, 4)),
        "adapt_kind": np.array([ADAPTATIONS[c.adaptation] for c in controllers], np.int64),
        "adapt_p": np.zeros((n, 4)),
        "eps_kind": np.array([EPS_SOURCES[c.eps_source] for c in controllers], np.int64),
        "tf": np.array([c.filter_time for c in controllers], float),
        "f_idx": np.zeros((n, n_in), np.int64), "g_idx": np.zeros((n, n_in), np.int64),
        "cf": np.zeros((n, n_in, m)), "wf": np.ones((n, n_in, m)),
        "cg": np.zeros((n, n_in, m)), "wg": np.ones((n, n_in, m)),
    }
    for i, c in enumerate(controllers):
        arr["surf_p"][i, :len(c.surface_params)] = c.surface_params
        arr["reach_p"][i, :len(c.reaching_params)] = c.reaching_params
        arr["adapt_p"][i, :len(c.adaptation_params)] = c.adaptation_params
        if c.uses_fuzzy:
            n_x = plant.n_states
            for idx in (*c.f_inputs, *c.g_inputs):
                if not 0 <= idx < n_x:
                    raise ParameterError(f"controller {c.name!r}: estimator input index {idx} "
                                         f"outside the state (0..{n_x - 1})")
            arr["f_idx"][i], arr["g_idx"][i] = c.f_inputs, c.g_inputs
            arr["cf"][i], arr["wf"][i] = c.basis_f.centres, c.basis_f.widths
            arr["cg"][i], arr["wg"][i] = c.basis_g.centres, c.basis_g.widths
    arr["f_src"] = np.arange(n, dtype=np.int64)
    arr["g_src"] = np.arange(n, dtype=np.int64)
    # A basis object shared by loops (as in the examples) needs no comparison of its arrays.
    same = lambda a, b: a is not None and b is not None and (a is b or a == b)  # noqa: E731
    for i, c in enumerate(controllers):
        for j in range(i):
            o = controllers[j]
            if not (c.uses_fuzzy and o.uses_fuzzy):
                continue
            if arr["f_src"][i] == i and same(c.basis_f, o.basis_f) and c.f_inputs == o.f_inputs:
                arr["f_src"][i] = arr["f_src"][j]
            if (arr["g_src"][i] == i and same(c.basis_g, o.basis_g) and c.g_inputs == o.g_inputs
                    and sp.simplify(plant.delay(i) - plant.delay(j)) == 0):
                arr["g_src"][i] = arr["g_src"][j]
    arr["g_now"] = np.array(plant.delay_free, np.int64)
    arr["n_rules"] = m ** n_in
    return arr


def control_grid(t_final: float, dt: float, substeps: int) -> tuple[int, float]:
    """Number of control periods and integration step of a run.

    Parameters
    ----------
    t_final : float
        Length of the run (s), a whole number of control periods.
    dt : float
        Control period (s).
    substeps : int
        RK4 steps per control period.

    Returns
    -------
    n_steps : int
    h : float
        ``dt / substeps``.
    """
    if not (math.isfinite(real_number("t_final", t_final)) and t_final > 0):
        raise ParameterError(f"t_final must be > 0, got {t_final}")
    if not (math.isfinite(real_number("dt", dt)) and dt > 0):
        raise ParameterError(f"dt must be > 0, got {dt}")
    if (isinstance(substeps, (bool, np.bool_)) or not isinstance(substeps, (int, np.integer))
            or substeps < 1):
        raise ParameterError(f"substeps must be a positive integer, got {substeps!r}")
    if not math.isfinite(t_final / dt):
        raise ParameterError(f"t_final / dt must be finite, got {t_final} / {dt}")
    n_steps = int(round(t_final / dt))
    if n_steps < 1 or abs(n_steps * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise ParameterError(f"t_final must be a whole number of control periods dt = {dt}, "
                             f"got {t_final}")
    return n_steps, float(dt) / int(substeps)


def reference_table(controllers: Sequence[LoopController], n_steps: int, dt: float
                    ) -> np.ndarray:
    """(xd, xd', xd'') of each loop at the control instants.

    Parameters
    ----------
    controllers : sequence of LoopController
        Their references xd(t).
    n_steps : int
        Number of control instants.
    dt : float
        Control period.

    Returns
    -------
    ndarray, shape (n_steps, n_loops, 3)
    """
    return _reference_table_cached(tuple(c.reference for c in controllers), n_steps, dt)


@lru_cache(maxsize=16)
def _reference_table_cached(references, n_steps: int, dt: float) -> np.ndarray:
    for i, reference in enumerate(references):
        check_smooth_reference(reference, f"reference of loop {i + 1} ({reference})")
    times = np.arange(n_steps) * dt
    ref = np.zeros((n_steps, len(references), 3))
    for i, reference in enumerate(references):
        for j, fn in enumerate(_reference_functions(reference)):
            ref[:, i, j] = on_grid(fn, times)
    if not np.all(np.isfinite(ref)):
        k, i, j = (int(v) for v in np.argwhere(~np.isfinite(ref))[0])
        what = ("xd", "xd'", "xd''")[j]
        raise ParameterError(f"the reference of loop {i + 1} ({references[i]}): {what} is not "
                             f"finite at t = {times[k]:g} s")
    return ref


def scenario_tables(plant: Plant, n_steps: int, dt: float, rng_var, rng_noise):
    """Coefficient values and disturbance noise per control step, seeded.

    Parameters
    ----------
    plant : Plant
        Its coefficients, variation and noise models.
    n_steps : int
        Number of control steps.
    dt : float
        Control period.
    rng_var, rng_noise : numpy.random.Generator or None
        Streams of the coefficient variation and of the noise (None for a plant without it).

    Returns
    -------
    ptab : ndarray
        Coefficients, one row per step (or one row shared, stride 0).
    p_stride : int
    dntab : ndarray
        Noise per loop, one row per step (or one zero row, stride 0).
    dn_stride : int
    """
    nominal = np.array(list(plant.coefficients.values()), float)
    if plant.variation is not None and nominal.size:
        ptab, p_stride = plant.variation.table(nominal, n_steps, dt, rng_var), 1
    else:
        ptab, p_stride = nominal.reshape(1, -1) if nominal.size else np.zeros((1, 1)), 0
    if plant.noise is not None:
        dntab, dn_stride = plant.noise.table(plant.n_loops, n_steps, dt, rng_noise), 1
    else:
        dntab, dn_stride = np.zeros((1, plant.n_loops)), 0
    return np.ascontiguousarray(ptab), p_stride, dntab, dn_stride


def random_streams(seed: int):
    """Independent generators for the initial weights, the coefficient variation and the noise.

    Parameters
    ----------
    seed : int
        In [0, 2^63).

    Returns
    -------
    tuple of numpy.random.Generator
        ``(weights, variation, noise)``.
    """
    return tuple(random_stream(seed, name) for name in _STREAMS)


#: The streams of :func:`random_streams`, in the order of its seed's children.
_STREAMS = ("weights", "variation", "noise")


def random_stream(seed: int, name: str) -> np.random.Generator:
    """The generator ``name`` ("weights", "variation" or "noise") of :func:`random_streams`.

    Child i of ``SeedSequence(seed).spawn(3)`` is the SeedSequence of spawn key (i,): one
    stream is made without the others (a run without variation or noise needs neither).

    Parameters
    ----------
    seed : int
        In [0, 2^63).
    name : str

    Returns
    -------
    numpy.random.Generator
    """
    child = np.random.SeedSequence(check_seed(seed), spawn_key=(_STREAMS.index(name),))
    return np.random.default_rng(child)


@lru_cache(maxsize=256)
def _reference_functions(reference: sp.Expr):
    """(xd, xd', xd'') as numpy functions of t, by symbolic differentiation (Assumption 1)."""
    return tuple(time_function(sp.diff(reference, t_sym, j)) for j in range(3))


def run_tables(plant: Plant, controllers: Sequence[LoopController], t_final: float, dt: float,
               substeps: int, seed: int) -> tuple[RunTables, np.random.Generator]:
    """The tables every run on this time grid shares, and the stream of the initial weights.

    Call it after :func:`fvsafc.simulation.budget.check_run_size`: tabulating the delays and
    disturbances is the first work that grows with the run.

    Parameters
    ----------
    plant : Plant
        The plant in its sampled-data form (:meth:`Plant.sampled_data_form`).
    controllers : sequence of LoopController
        One per loop (their references are tabulated).
    t_final, dt : float
        Horizon and control period.
    substeps : int
        RK4 steps per control period.
    seed : int
        Scenario seed (:func:`random_streams`).

    Returns
    -------
    tables : RunTables
    rng_weights : numpy.random.Generator
        The stream of the U[0, 1] initial weights of the same seed.
    """
    n_steps, h = control_grid(t_final, dt, substeps)
    check_filter_times(controllers, dt)
    tautab, dtab, n_hist = time_tables(plant, t_final, h, 2 * n_steps * substeps + 1)
    rng_w = random_stream(seed, "weights")
    # The other streams only for the tables that draw from them.
    rng_var = None if plant.variation is None else random_stream(seed, "variation")
    rng_noise = None if plant.noise is None else random_stream(seed, "noise")
    times = np.arange(n_steps) * dt
    # The tail of the run's delta (33)-(35): t_k >= t_final / 2, the samples the loop streams.
    tail_step = int(np.searchsorted(times, 0.5 * t_final, side="left"))
    ref = reference_table(controllers, n_steps, dt)
    ptab, p_stride, dntab, dn_stride = scenario_tables(plant, n_steps, dt, rng_var, rng_noise)
    return RunTables(n_steps, int(substeps), dt, n_hist, ref, tautab, dtab, ptab, p_stride,
                     dntab, dn_stride, tail_step, times, h), rng_w

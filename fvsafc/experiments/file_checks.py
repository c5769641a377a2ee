"""Checks of a parsed experiment against what its runs would refuse, made when it is read.

:func:`fvsafc.experiments.schema.parse_experiment` calls these after the tables are parsed, so a
file is refused with its key before any run: the plant not finite at its initial state, a
parameter no expression uses, a grid point or draw end with gains outside their admissible set,
a run, a sweep batch or a whole sweep over its ceilings, and delays, disturbances or references a
run would refuse on its own time grid.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping
from functools import lru_cache

import numpy as np
import sympy as sp
from numba import get_num_threads

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import check_filter_times
from fvsafc.examples.registry import EXAMPLES
from fvsafc.experiments import config
from fvsafc.experiments.build import (
    Built,
    build,
    build_controllers,
    build_plant,
    n_rules,
    swept_key,
)
from fvsafc.experiments.checker import Checker
from fvsafc.experiments.config import Experiment, ExperimentError, state_names
from fvsafc.experiments.continuity import continuity_problem, first_break
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.budget import (
    SWEEP_TIME_ENV,
    check_run_size,
    duration,
    sweep_seconds,
    sweep_time_limit_s,
    typical_run_seconds,
)
from fvsafc.simulation.delay_tables import time_tables
from fvsafc.simulation.setup import control_grid, reference_table
from fvsafc.simulation.time_functions import on_grid, time_function

__all__ = ["parse_tuning", "initial_state_problem", "initial_state_problems", "first_break",
           "check_continuity", "check_delays_continuous", "check_horizon", "check_initial_state",
           "check_parameters_used", "with_values", "check_sweep_values", "check_time_functions",
           "check_ceilings", "build_checked"]

#: The names in an expression's text (a superset of its symbols: functions too).
_IDENT_IN_TEXT = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")


def check_horizon(ck: Checker, key: str, t_final: float, dt: float) -> None:
    """A horizon must be a whole number of control periods, as every run of it requires.

    ``falsify.t_final`` was not checked: every evaluation of the search was refused.

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    key : str
        The horizon's key (``simulation.t_final``, ``falsify.t_final``).
    t_final : float
        The horizon (s), > 0.
    dt : float
        The control period (s), > 0.

    Raises
    ------
    ExperimentError
        Naming the key, the period and the horizon.
    """
    try:
        control_grid(t_final, dt, 1)   # the simulator's own rule
    except ParameterError as exc:
        text = str(exc)
        raise ck.fail(key, text[len("t_final "):] if text.startswith("t_final must") else text
                      ) from None


def initial_state_problem(plant: Plant, x0=None) -> tuple[str, str] | None:
    """The first f_i or g_i of (1) not finite and real at an initial state, the history being
    x(0) and t = 0 (exact: sympy's evalf).

    Parameters
    ----------
    plant : Plant
        The plant.
    x0 : sequence of float, optional
        The initial state; the plant's own by default.

    Returns
    -------
    tuple of str or None
        The key (``plant.f[i] (loop i+1)`` or ``plant.g[i] ...``) and the reason, naming the
        expression, what it is and the state; None if every term is finite and real.
    """
    n = plant.n_loops
    x0 = list(plant.x0 if x0 is None else x0)
    values = [sp.Float(v) for v in x0]
    at = dict(zip(state(n), values)) | dict(zip(delayed(n), values)) | {t_sym: sp.Integer(0)}
    at |= {sp.Symbol(k, real=True): sp.Float(v) for k, v in plant.coefficients.items()}
    names = ", ".join(f"{s} = {v:g}" for s, v in zip(state_names(n), x0))
    for key, exprs in (("f", plant.f), ("g", plant.g)):
        for i, e in enumerate(exprs):
            try:
                value = complex(sp.sympify(e).xreplace(at).evalf())
            except (TypeError, ValueError, OverflowError, ZeroDivisionError):
                value = complex(math.nan)
            if not (math.isfinite(value.real) and math.isfinite(value.imag)):
                got = "is not finite"
            elif value.imag != 0:
                got = f"is complex, {value.real:g}{value.imag:+g}i"
            else:
                continue
            return (f"plant.{key}[{i}] (loop {i + 1})",
                    f"{e} {got} at the initial state ({names}, history the same, t = 0)")
    return None


@lru_cache(maxsize=32)
def _terms_at_rest(terms: tuple, n_loops: int, coef: tuple):
    # numpy functions (x0 components..., coefficients...) of f_i and g_i at rest (history x(0),
    # t = 0); the coefficients are arguments, so a sweep over them compiles these once.
    xs, xts = state(n_loops), delayed(n_loops)
    at = {t_sym: sp.Integer(0)} | dict(zip(xts, xs))
    return [exact_lambdify([*xs, *coef], e.xreplace(at), "numpy") for e in terms]


def initial_state_problems(plant: Plant, x0s) -> list[tuple[str, str] | None]:
    """:func:`initial_state_problem` at many initial states (a sweep group's cases).

    f and g are evaluated in floats at every state at once; only the states where a term is
    not finite there are judged again, exactly, by :func:`initial_state_problem`.

    Parameters
    ----------
    plant : Plant
        The plant.
    x0s : array_like, shape (B, 2 n_loops)
        The initial states.

    Returns
    -------
    list
        Per state, None or the key and the reason.
    """
    n = plant.n_loops
    coef = tuple(plant.coefficient_symbols)
    parts = [plant.lumped(i) for i in range(n)]
    fns = _terms_at_rest(tuple(p[0] for p in parts) + tuple(p[1] for p in parts), n, coef)
    values = [float(plant.coefficients[c.name]) for c in coef]
    x0s = np.asarray(x0s, dtype=float).reshape(-1, 2 * n)
    suspect = np.zeros(x0s.shape[0], dtype=bool)
    with np.errstate(all="ignore"):
        for fn in fns:
            try:
                v = np.broadcast_to(np.asarray(fn(*x0s.T, *values), dtype=float),
                                    (x0s.shape[0],))
            except (TypeError, ValueError, ZeroDivisionError, OverflowError):
                v = np.full(x0s.shape[0], np.nan)
            suspect |= ~np.isfinite(v)
    return [initial_state_problem(plant, x0s[j]) if suspect[j] else None
            for j in range(x0s.shape[0])]


def check_initial_state(ck: Checker, plant: Plant, where: str = "") -> None:
    """f_i and g_i of (1) must be finite and real at x(0), the history being x(0).

    ``sqrt(x1 - 1)`` at x1 = 0.5 would make the first step NaN, reported as a divergence.
    :func:`initial_state_problem` judges; a sweep's later cases are judged by
    :func:`initial_state_problems` when they run.

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    plant : Plant
        The file's plant, or the plant of one of its cases.
    where : str
        Appended to the key in errors (which case the plant is); empty for the file's own.

    Raises
    ------
    ExperimentError
        At ``plant.f[i]`` or ``plant.g[i]``.
    """
    problem = initial_state_problem(plant)
    if problem is not None:
        raise ck.fail(problem[0] + where, problem[1])


def check_parameters_used(ck: Checker, given: Mapping, cfg: dict) -> None:
    """Refuse a parameter of the file that no expression uses: most likely a misspelt name.

    A built-in example's own coefficients count as used (its f and g hold them).

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    given : mapping
        The file's ``[plant.parameters]`` as written.
    cfg : dict
        The parsed configuration.

    Raises
    ------
    ExperimentError
        At ``plant.parameters.NAME``.
    """
    plant = cfg["plant"]
    texts = [e for key in ("f", "g", "tau", "d") for e in plant.get(key, ())]
    texts += cfg["controller"].get("reference", [])
    words = {w for text in texts for w in _IDENT_IN_TEXT.findall(text)}
    if "example" in plant:
        words |= set(EXAMPLES[plant["example"]].plant(
            plant.get("variant", "nominal")).coefficients)
    for name in given:
        if name not in words:
            raise ck.fail(f"plant.parameters.{name}",
                          "is used by no expression (f, g, tau, d or the reference): a "
                          "misspelt name? remove it or use it")


def with_values(cfg: dict, params: Mapping) -> dict:
    """A copy of ``cfg`` with ``{path: value}`` assigned (a grid point, a draw's end).

    Parameters
    ----------
    cfg : dict
        A parsed configuration (left unchanged).
    params : mapping
        Dotted paths and their values.

    Returns
    -------
    dict
    """
    out = copy.deepcopy(cfg)
    for path, value in params.items():
        config.assign(out, path, value)
    return out


def check_sweep_values(ck: Checker, exp: Experiment) -> None:
    """Every grid point (and the ends of every uniform draw) must give admissible gains, and
    the first case (what ``fvsafc simulate FILE`` runs) a finite f and g at its initial state.

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    exp : Experiment
        The parsed experiment.

    Raises
    ------
    ExperimentError
        Naming the grid point or the draw's end.
    """
    if math.prod(len(v) for v in exp.grid.values()) <= 100_000:
        for point in exp.grid_points():
            if any(p.startswith("controller.") for p in point):
                build_checked(ck, exp.resolve(point), f"sweep.grid point {point}", plant=False,
                              swept=point)
    for path, spec in exp.random.items():
        _check_draw_range(ck, exp, path, spec)
        if path.startswith("controller.") and "uniform" in spec:
            for end in spec["uniform"]:
                build_checked(ck, with_values(exp.config, {path: end}),
                               f"sweep.random.{path!r} = {end:g}", plant=False,
                               swept={path: end})
    if any(p.startswith("plant.") for p in (*exp.grid, *exp.random)):
        # The first case is the run fvsafc simulate, bound, report and export make: its
        # initial state (a grid value or a draw of plant.x3, or a parameter of f) is checked
        # as the file's own is.
        case = next(exp.cases(limit=1))
        try:
            plant = build_plant(exp.resolve(case.params, case.seed))
        except ParameterError:   # the sweep stores such a case as invalid, with the reason
            return
        values = [f"{p} = {v:g}" for p, v in case.params.items() if p.startswith("plant.")]
        values += ["with its random draws"] if exp.random else []
        check_initial_state(ck, plant, f" at the first case (case seed {case.seed}"
                                       + "".join(f", {v}" for v in values) + ")")


def _check_draw_range(ck: Checker, exp: Experiment, path: str, spec: dict) -> None:
    """A uniform draw's range (``hi - lo``, or ``2 r`` around the nominal value) must be finite.

    Parameters
    ----------
    ck : Checker
        The file's checker.
    exp : Experiment
        The parsed experiment.
    path : str
        The drawn path.
    spec : dict
        Its ``{uniform = [lo, hi]}``, ``{normal = [mean, sd]}`` or ``{spread = r}``.

    Raises
    ------
    ExperimentError
        Naming the draw, for a range beyond the float range (numpy cannot draw from it).
    """
    if "uniform" in spec:
        lo, hi = (np.asarray(v, float) for v in spec["uniform"])
        key, given = f"sweep.random.{path!r}.uniform", spec["uniform"]
    elif "spread" in spec:
        r = np.asarray(spec["spread"], float)
        centre = np.asarray(config.lookup(exp.config, path), float)
        lo, hi = centre - r, centre + r
        key, given = f"sweep.random.{path!r}.spread", spec["spread"]
    else:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        finite = np.all(np.isfinite(hi - lo)) and np.all(np.isfinite(lo)) and np.all(
            np.isfinite(hi))
    if not finite:
        raise ck.fail(key, f"the range to draw from must be finite (hi - lo below 1.8e308), got "
                           f"{given!r}")


def check_time_functions(ck: Checker, exp: Experiment, built: Built) -> None:
    """Delays, disturbances and references on the run's own time grid, as a run checks them.

    A delay that is negative, grows as fast as time, or is shorter than the integration step
    somewhere on [0, t_final], a disturbance or a reference (xd, xd', xd'') that is not finite
    there, a delay, disturbance or reference with a pole between the grid's instants
    (:func:`check_continuity`), a measured-eps filter time of dt/2 or less (an unstable dirty
    derivative), and a divergence bound that the initial state already exceeds (the run would
    stop at t = 0) are refused here (after the memory check, which bounds the grid) instead of
    at the first run, so that every command (``bound`` and ``report`` compute s(0) from the
    reference before any run) names the key.

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    exp : Experiment
        The parsed experiment.
    built : Built
        The base configuration, built (:func:`~fvsafc.experiments.build.build`).

    Raises
    ------
    ExperimentError
        At ``plant.tau``, ``plant.d``, ``controller.reference``, ``controller.filter_time`` or
        ``simulation.divergence_bound``.
    """
    sim = exp.config["simulation"]
    x0 = built.plant.x0
    j = max(range(len(x0)), key=lambda i: abs(x0[i]))
    if not abs(x0[j]) <= sim["divergence_bound"]:
        name = state_names(built.plant.n_loops)[j]
        raise ck.fail("simulation.divergence_bound",
                      f"must bound the initial state (a run stops once a state leaves it, here "
                      f"at t = 0): |x0| of {name} is {abs(x0[j]):g}, got "
                      f"{sim['divergence_bound']:g}")
    n_steps, h = control_grid(sim["t_final"], sim["dt"], sim["substeps"])
    plant = built.plant.sampled_data_form(h)
    try:
        time_tables(plant, sim["t_final"], h, 2 * n_steps * sim["substeps"] + 1)
    except ParameterError as exc:
        raise ck.fail("plant.tau" if str(exc).startswith("delay") else "plant.d",
                      str(exc)) from None
    try:
        reference_table(built.controllers, n_steps, sim["dt"])
    except ParameterError as exc:
        raise ck.fail("controller.reference", str(exc)) from None
    try:
        check_filter_times(built.controllers, sim["dt"])
    except ParameterError as exc:
        raise ck.fail("controller.filter_time", str(exc)) from None
    check_continuity(ck, built, sim["t_final"], 2 * n_steps * sim["substeps"] + 1)


def check_ceilings(ck: Checker, exp: Experiment, built: Built) -> None:
    """A traced run, a sweep batch and the whole sweep within their ceilings.

    The run and the batch (memory and time) by
    :func:`~fvsafc.simulation.budget.check_run_size`; the sweep at the typical speed on this
    machine's threads against :func:`~fvsafc.simulation.budget.sweep_time_limit_s` (a sweep
    resumes, so only one that could never finish is refused).

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    exp : Experiment
        The parsed experiment.
    built : Built
        The base configuration, built (:func:`~fvsafc.experiments.build.build`).

    Raises
    ------
    ExperimentError
        At ``simulation``, ``falsify.t_final`` or ``sweep``.
    """
    sim = exp.config["simulation"]
    t_final = max(sim["t_final"], exp.falsify["t_final"] if exp.falsify else 0.0)
    if not math.isfinite(t_final / sim["dt"]):
        raise ck.fail("falsify.t_final", f"t_final / dt must be finite, got {t_final:g} / "
                                         f"{sim['dt']:g}")
    n_steps = max(1, round(t_final / sim["dt"]))
    rules = n_rules(built)
    # The traced run is the search's where its horizon is the longer: name that key.
    longer = "simulation" if t_final == sim["t_final"] else "falsify.t_final"
    try:
        check_run_size(built.plant, n_steps, sim["dt"], sim["substeps"], rules, traced=True)
    except ParameterError as exc:
        raise ck.fail(longer, str(exc)) from None
    try:
        cases = min(exp.batch_size, exp.n_cases)
        check_run_size(built.plant, round(sim["t_final"] / sim["dt"]), sim["dt"],
                       sim["substeps"], rules, traced=False, batch=cases,
                       threads=get_num_threads(), what=f"a sweep batch of {cases} cases")
    except ParameterError as exc:
        raise ck.fail("simulation", str(exc)) from None
    threads = get_num_threads()
    total = sweep_seconds(exp.n_cases, typical_run_seconds(
        n_loops=built.plant.n_loops, n_steps=round(sim["t_final"] / sim["dt"]),
        substeps=sim["substeps"], n_rules=rules), threads, reaching=exp.reaching)
    try:
        limit = sweep_time_limit_s()
    except ParameterError as exc:
        raise ck.fail("sweep", str(exc)) from None
    if total > limit:
        raise ck.fail("sweep", f"{exp.n_cases} cases would take ~{duration(total)} on "
                               f"{threads} thread(s), over the ceiling of {duration(limit)} "
                               f"({SWEEP_TIME_ENV}): fewer seeds or grid points, or raise it")


def build_checked(ck: Checker, cfg: dict, what: str, *, plant: bool = True,
                  swept: Mapping | None = None) -> None:
    """Build ``cfg`` (the plant too, or only the controllers) and refuse what fails to build.

    Parameters
    ----------
    ck : Checker
        The file's checker (names the file and the key in errors).
    cfg : dict
        A configuration.
    what : str
        The key the error names; empty: the message as the build gives it, after the file.
    plant : bool
        Build the plant too.
    swept : mapping, optional
        The paths a sweep set in ``cfg``: a gain's error names the path that set it.

    Raises
    ------
    ExperimentError
    """
    try:
        if plant:
            build(cfg)
        else:
            build_controllers(cfg)
    except ExperimentError:
        raise
    except ParameterError as exc:
        message = swept_key(str(exc), swept) if swept else str(exc)
        if not what:
            raise ExperimentError(f"{ck.file}: {message}") from None
        raise ck.fail(what, message) from None


def parse_tuning(ck: Checker, table, loops: int) -> dict | None:
    """``[tuning]``: the weights ``w_i`` of the comparison's objective ``J = sum_i w_i RMS_i``.

    Parameters
    ----------
    ck : Checker
        The file's checker.
    table : object or None
        The ``[tuning]`` table as read; None if the file has none.
    loops : int
        Loops of the plant: one weight each.

    Returns
    -------
    dict or None
        ``{"weights": [...]}`` (in :data:`WEIGHT_RANGE`, in 1/unit of each loop), or None.
    """
    if table is None:
        return None
    table = ck.table(table, "tuning")
    ck.keys(table, "tuning")
    if "weights" not in table:
        raise ck.fail("tuning.weights", "missing: [tuning] holds the weights of the tuning "
                                        "objective, one per loop")
    weights = ck.numbers(table["weights"], "tuning.weights", loops)
    for i, w in enumerate(weights):
        ck.number(w, f"tuning.weights[{i}]", low=0.0, strict_low=True)
        if not WEIGHT_RANGE[0] <= w <= WEIGHT_RANGE[1]:
            # 1e-320 RMS-weighted is subnormal: J lost its digits and the tuned gains moved,
            # where any common factor in this range leaves them as they are.
            raise ck.fail(f"tuning.weights[{i}]",
                          f"must lie in [{WEIGHT_RANGE[0]:g}, {WEIGHT_RANGE[1]:g}] (only the "
                          f"weights' ratios matter; beyond, w_i RMS_i loses its digits or "
                          f"overflows), got {w!r}")
    return {"weights": weights}


#: The range of a ``[tuning]`` weight: w_i RMS_i stays a normal double for RMS in any unit.
WEIGHT_RANGE = (1e-100, 1e100)


#: Instants of the delays' pole check made before the memory ceiling (which bounds the grid).
_EARLY_TIMES = 200_001


def check_delays_continuous(ck: Checker, exp: Experiment, built: Built) -> None:
    """A delay with a pole in the run, refused before the memory ceiling is judged.

    Near a pole the delay, and with it the history the run would keep, is huge: the file was
    refused as "run needs ~192 GB", pointing at the memory ceiling instead of the pole. The
    grid is the run's, capped at :data:`_EARLY_TIMES` instants (the full check follows in
    :func:`check_time_functions`).

    Parameters
    ----------
    ck : Checker
        The file's checker.
    exp : Experiment
        The parsed experiment.
    built : Built
        The base configuration, built.

    Raises
    ------
    ExperimentError
        At ``plant.tau[i]``.
    """
    sim = exp.config["simulation"]
    n_steps, _ = control_grid(sim["t_final"], sim["dt"], sim["substeps"])
    n_times = min(2 * n_steps * sim["substeps"] + 1, _EARLY_TIMES)
    times = np.linspace(0.0, sim["t_final"], n_times)
    for i in range(built.plant.n_loops):
        with np.errstate(all="ignore"):
            tau = on_grid(time_function(built.plant.delay(i)), times)
        if not np.all(np.isfinite(tau)):
            return   # not finite on the grid: the grid check says where, in its words
    problem = continuity_problem(built, sim["t_final"], n_times, keys=("plant.tau",))
    if problem is not None:
        raise ck.fail(*problem)


def check_continuity(ck: Checker, built: Built, t_final: float, n_times: int) -> None:
    """Delays, disturbances and references continuous on [0, t_final] (see
    :func:`first_break`), in file order; a step is allowed.

    Parameters
    ----------
    ck : Checker
        The file's checker.
    built : Built
        The base configuration, built.
    t_final : float
        End of the run (s).
    n_times : int
        Instants of the run's grid.

    Raises
    ------
    ExperimentError
        At ``plant.tau``, ``plant.d`` or ``controller.reference``, naming the entry, the
        expression and the time.
    """
    problem = continuity_problem(built, t_final, n_times)
    if problem is not None:
        raise ck.fail(*problem)

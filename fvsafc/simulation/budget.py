"""Run-size budget: the memory a run needs, estimated before anything is allocated.

:func:`check_run_size` refuses a run (or one sweep batch) whose estimate exceeds the ceiling
:func:`memory_limit_gb` (environment variable ``FVSAFC_MAX_MEMORY_GB``, default 4 GB of 10^9
bytes), naming the estimate, its largest part and the limit, so that a huge ``t_final``, a
tiny ``dt``, a long delay or a large rule base fails at once instead of in numpy's allocator.
"""

from __future__ import annotations

import math
import os
from functools import lru_cache

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant
from fvsafc.simulation.time_functions import on_grid, time_function

#: Environment variable holding the memory ceiling of one run or batch, in GB (10^9 bytes).
MEMORY_ENV = "FVSAFC_MAX_MEMORY_GB"
#: The ceiling without :data:`MEMORY_ENV`.
DEFAULT_MAX_MEMORY_GB = 4.0
#: Points of the coarse grid on which the largest delay is estimated before the run.
_DELAY_PROBE_POINTS = 10_001


def _ceiling(variable: str, default: float, unit: str) -> float:
    """A positive ceiling from the environment variable ``variable``, else ``default``."""
    text = os.environ.get(variable, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{variable} must be a number of {unit} > 0, got {text!r}")
    return value


def memory_limit_gb() -> float:
    """The memory ceiling of one run (or one batch), in GB.

    Read from the environment variable ``FVSAFC_MAX_MEMORY_GB`` (:data:`MEMORY_ENV`), e.g.
    ``FVSAFC_MAX_MEMORY_GB=16``; :data:`DEFAULT_MAX_MEMORY_GB` (4 GB) without it. Runs whose
    estimated memory (:func:`run_memory`) exceeds it are refused before anything is allocated.

    Returns
    -------
    float
        The ceiling in GB (10^9 bytes), > 0.

    Raises
    ------
    ParameterError
        If the variable is set to something that is not a number > 0.
    """
    return _ceiling(MEMORY_ENV, DEFAULT_MAX_MEMORY_GB, "GB")


#: Seconds ceiling of one run (or one batch) without FVSAFC_MAX_RUN_SECONDS.
TIME_ENV = "FVSAFC_MAX_RUN_SECONDS"
DEFAULT_MAX_RUN_SECONDS = 3600.0
#: Upper-side cost model of the compiled loop (:func:`run_seconds`, a slow machine with the
#: weights out of cache): per control step and loop, ~100 ns per fuzzy rule (basis, estimates
#: and weight update of both estimators; measured 80-160 ns on 2.56M-rule bases, the paper's
#: 81-rule bases take far less), and ~2 us per RK4 substep and loop (plant and delay lookups).
_RULE_S = 100e-9
_SUBSTEP_S = 2e-6


def run_time_limit_s() -> float:
    """The time ceiling of one run (or one batch), in seconds.

    Read from ``FVSAFC_MAX_RUN_SECONDS`` (:data:`TIME_ENV`); :data:`DEFAULT_MAX_RUN_SECONDS`
    (one hour) without it.

    Returns
    -------
    float
        The ceiling in seconds, > 0.

    Raises
    ------
    ParameterError
        If the variable is set to something that is not a number > 0.
    """
    return _ceiling(TIME_ENV, DEFAULT_MAX_RUN_SECONDS, "seconds")


#: Seconds ceiling of a whole sweep without FVSAFC_MAX_SWEEP_SECONDS (30 days).
SWEEP_TIME_ENV = "FVSAFC_MAX_SWEEP_SECONDS"
DEFAULT_MAX_SWEEP_SECONDS = 30 * 86400.0


def sweep_time_limit_s() -> float:
    """The expected-time ceiling of a whole sweep, in seconds.

    A sweep can be interrupted and resumed, so its ceiling is far above one run's: it only
    refuses a sweep that could never finish (10^11 cases). Read from
    ``FVSAFC_MAX_SWEEP_SECONDS`` (:data:`SWEEP_TIME_ENV`); 30 days without it.

    Returns
    -------
    float
        The ceiling in seconds, > 0.

    Raises
    ------
    ParameterError
        If the variable is set to something that is not a number > 0.
    """
    return _ceiling(SWEEP_TIME_ENV, DEFAULT_MAX_SWEEP_SECONDS, "seconds")


def check_study_time(what: str, n_runs: int, seconds_per_run: float) -> None:
    """Refuse a study of many runs that cannot be resumed (a comparison, a falsification
    search) whose expected time exceeds :func:`run_time_limit_s`.

    Parameters
    ----------
    what : str
        Names the study in the message.
    n_runs : int
        Closed-loop runs it makes.
    seconds_per_run : float
        Expected seconds of one (:func:`typical_run_seconds`).

    Raises
    ------
    ParameterError
        With the estimate and the ceiling's variable.
    """
    total = float(n_runs) * float(seconds_per_run)
    limit = run_time_limit_s()
    if total > limit:
        raise ParameterError(f"{what}: {n_runs} closed-loop runs would take ~{duration(total)}, "
                             f"over the limit of {duration(limit)} ({TIME_ENV}): fewer runs, "
                             f"or raise it")


def duration(seconds: float) -> str:
    """``seconds`` in the largest unit that keeps it >= 1 (s, min, h, days, years), 2 digits.

    Parameters
    ----------
    seconds : float
        A duration.

    Returns
    -------
    str
    """
    for unit, size in (("years", 365.25 * 86400), ("days", 86400.0), ("h", 3600.0),
                       ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.2g} {unit}"
    return f"{seconds:.2g} s"


def run_seconds(*, n_loops: int, n_steps: int, substeps: int, n_rules: int, batch: int = 0,
                threads: int = 1) -> float:
    """Upper-side wall time of a run (or a batch) by the compiled loop's cost model.

    Printed as the most to expect; runs are refused by :func:`typical_run_seconds`.

    Parameters
    ----------
    n_loops, n_steps, substeps, n_rules : int
        Loops, control periods, RK4 steps per period, fuzzy rules per estimator.
    batch, threads : int
        Cases and cases at once of a batch (0: a single run).

    Returns
    -------
    float
        Estimated seconds (an upper-side estimate, see the module's cost constants).
    """
    per_case = float(n_steps) * n_loops * (n_rules * _RULE_S + substeps * _SUBSTEP_S)
    return per_case * max(1.0, batch / max(threads, 1))


#: The typical cost of the compiled loop, for the figure printed beside a run (not for refusing
#: one). Measured on a busy 2-core machine (AMD EPYC, 512 KB L2 per core, 32 MB L3): per loop
#: and control step ~0.6 us besides the rules (Example 1 and a 4-loop plant of 9-rule bases),
#: and per rule ~1 ns while the weights stay in L2 (4 loops x 6,561 rules: 0.14-0.23 s per 5-s
#: run), ~4 ns in L3 (4 loops x 65,536 rules: 1.9 s per 2-s run); beyond L3 the ceiling's
#: :data:`_RULE_S`.
_LOOP_STEP_TYPICAL_S = 0.6e-6
_RULE_TIERS = ((512e3, 1e-9), (32e6, 4e-9))


def typical_run_seconds(*, n_loops: int, n_steps: int, substeps: int, n_rules: int,
                        batch: int = 0, threads: int = 1) -> float:
    """The expected wall time of one run by the compiled loop's measured typical cost.

    Unlike :func:`run_seconds` (an upper-side ceiling, up to ~100x the typical time on a base
    that fits the cache) this is the figure to expect on an ordinary machine; it is what
    ``fvsafc validate`` and ``fvsafc simulate`` print beside the rule count.

    Parameters
    ----------
    n_loops, n_steps, substeps, n_rules : int
        Loops, control periods, RK4 steps per period, fuzzy rules per estimator (0 or 1
        without fuzzy estimators).
    batch, threads : int
        Cases and cases at once of a batch (0: a single run).

    Returns
    -------
    float
        Seconds: per control step and loop ~0.6 us per RK4 substep plus the rules at the
        cost of the cache level their two estimators' weights (16 bytes a rule) fit in.
    """
    weights_bytes = 16.0 * n_rules * n_loops
    per_rule = next((cost for size, cost in _RULE_TIERS if weights_bytes <= size), _RULE_S)
    per_case = float(n_steps) * n_loops * (substeps * _LOOP_STEP_TYPICAL_S + n_rules * per_rule)
    return per_case * max(1.0, batch / max(threads, 1))


#: Python work besides the compiled loop, measured on the machine of the README's Performance
#: section: a sweep case ~2 ms (draws, tables, its share of the chunk's commit; 200-case sweeps
#: of 0.5-s Example 1 runs: 0.7 s where the loop alone is 0.07 s), a traced call of simulate
#: with its evaluation ~10 ms (a falsify evaluation, 10.2 ms measured on 0.5-s runs; a case's
#: reaching run, 1.1-1.7 s more for those 200 cases).
CASE_OVERHEAD_S = 2e-3
TRACED_CALL_S = 10e-3


def sweep_seconds(n_cases: int, run_s: float, threads: int, *, reaching: bool = False) -> float:
    """The expected wall time of a sweep: its cases' runs and the Python work around them.

    Parameters
    ----------
    n_cases : int
        Cases of the sweep.
    run_s : float
        :func:`typical_run_seconds` of one case.
    threads : int
        Cases at once.
    reaching : bool
        Whether each case adds a traced run for the reaching columns.

    Returns
    -------
    float
        Seconds.
    """
    per_case = run_s + CASE_OVERHEAD_S + ((run_s + TRACED_CALL_S) if reaching else 0.0)
    return n_cases * per_case / max(threads, 1)


def run_memory(*, n_loops: int, n_steps: int, substeps: int, n_rules: int, n_hist: int = 2,
               n_coefficients: int = 0, variation: bool = False, noise: bool = False,
               traced: bool = True, batch: int = 0, threads: int = 1) -> dict[str, float]:
    """Estimated memory of a run, by part, before anything is allocated.

    Parameters
    ----------
    n_loops : int
        Loops of the plant (1); the state has ``2 n_loops`` entries.
    n_steps, substeps : int
        Control periods and RK4 steps per period.
    n_rules : int
        Fuzzy rules per estimator (the weights of (14) and the basis of (6)).
    n_hist : int
        History intervals covering the largest delay.
    n_coefficients : int
        Plant coefficients (tabulated per step with ``variation``).
    variation, noise : bool
        Whether the coefficient variation and disturbance noise tables are drawn.
    traced : bool
        A run of :func:`~fvsafc.simulation.simulator.simulate` (traces per control step).
    batch : int
        Cases of :func:`~fvsafc.simulation.simulator.simulate_batch` (0: a single run).
    threads : int
        Cases run at once in a batch (each holds its own history and weights).

    Returns
    -------
    dict of str to float
        Bytes per part: ``time tables``, ``reference``, ``scenario``, ``traces``, ``history``,
        ``weights``.
    """
    f8 = 8.0
    n_x, steps = 2 * n_loops, float(n_steps)
    n_half = 2.0 * steps * substeps + 1
    nodes = n_hist + steps * substeps + 1.0
    # Delay and disturbance tables, the grid and the evaluation temporaries.
    out = {"time tables": f8 * n_half * (2 * n_loops + 3),
           "reference": f8 * steps * (3 * n_loops + 2),
           "scenario": f8 * steps * ((3 * n_coefficients if variation else 0)
                                     + (2 * n_loops if noise else 0)),
           "traces": f8 * steps * (8 * n_loops + n_x) * (2 if traced else 0)}
    per_case_weights = f8 * n_loops * 2 * float(n_rules)
    if batch:
        parallel = max(1, min(int(batch), int(threads)))
        out["history"] = f8 * 3 * nodes * n_x * parallel
        # The batch's weights, a replay copy, and per running case a copy and the basis.
        out["weights"] = per_case_weights * (2 * float(batch) + 2 * parallel)
    else:
        out["history"] = f8 * 3 * nodes * n_x
        out["weights"] = per_case_weights * 2
    return out


def _gb(nbytes: float) -> str:
    if not math.isfinite(nbytes) or nbytes > 1e300:
        return "more than 1e300 GB"
    return f"~{nbytes / 1e9:.3g} GB"


def _largest_delay(plant: Plant, t_final: float) -> float:
    """The largest delay on a coarse grid of [0, t_final] (0 if not finite: checked later)."""
    return _largest_delay_of(tuple(plant.delay(i) for i in range(plant.n_loops)),
                             float(t_final))


@lru_cache(maxsize=64)
def _largest_delay_of(delays: tuple, t_final: float) -> float:
    # Cached: every simulate() call checks its size, and the probe took 0.45 ms of it.
    probe = np.linspace(0.0, t_final, _DELAY_PROBE_POINTS)
    top = 0.0
    for tau_i in delays:
        with np.errstate(all="ignore"):
            tau = on_grid(time_function(tau_i), probe)
        if np.all(np.isfinite(tau)):
            top = max(top, float(tau.max()))
    return top


def check_run_size(plant: Plant, n_steps: int, dt: float, substeps: int, n_rules: int, *,
                   traced: bool = True, batch: int = 0, threads: int = 1,
                   what: str = "run") -> None:
    """Refuse a run whose estimated memory or time is over its ceiling.

    Memory by :func:`run_memory` against :func:`memory_limit_gb`; time by
    :func:`typical_run_seconds` (the expected time) against :func:`run_time_limit_s`
    (``FVSAFC_MAX_RUN_SECONDS``, one hour by default).

    The largest delay, which sets the history, is estimated on a coarse grid; the ceiling is
    :func:`memory_limit_gb` (environment variable ``FVSAFC_MAX_MEMORY_GB``, 4 GB by default).

    Parameters
    ----------
    plant : Plant
        The plant (1): loops, delays, coefficients, variation and noise.
    n_steps : int
        Control periods of the run.
    dt : float
        Control period (s).
    substeps : int
        RK4 steps per control period.
    n_rules : int
        Fuzzy rules per estimator.
    traced : bool
        A traced run (:func:`~fvsafc.simulation.simulator.simulate`).
    batch, threads : int
        Cases and cases at once of a batch (0: a single run).
    what : str
        Names the run in the message (``"run"``, ``"batch of 500 cases"``).

    Raises
    ------
    ParameterError
        One line: the estimate, the figures that make it and the limit, e.g. ``run needs ~48 GB
        (n_steps = 1e+12, ...), over the limit of 4 GB (FVSAFC_MAX_MEMORY_GB)``.
    """
    h = dt / substeps
    ratio = _largest_delay(plant, n_steps * dt) / h
    n_hist = math.ceil(ratio) + 2 if ratio < 1e300 else math.inf
    parts = run_memory(n_loops=plant.n_loops, n_steps=n_steps, substeps=substeps,
                       n_rules=n_rules, n_hist=n_hist, n_coefficients=len(plant.coefficients),
                       variation=plant.variation is not None, noise=plant.noise is not None,
                       traced=traced, batch=batch, threads=threads)
    total = sum(parts.values())
    limit = memory_limit_gb()
    if not total <= limit * 1e9:
        largest = max(parts, key=parts.get)
        raise ParameterError(
            f"{what} needs {_gb(total)} (n_steps = {float(n_steps):.3g}, substeps = "
            f"{substeps}, history nodes = {float(n_hist):.3g}, rules = {float(n_rules):.3g}, "
            f"loops = {plant.n_loops}; largest part: {largest} {_gb(parts[largest])}), over "
            f"the limit of {limit:g} GB ({MEMORY_ENV})")
    # The expected time, not the upper-side one: a 45-s run (4 loops of 6,561 rules, 1,500 s
    # at 1 ms) has an upper-side estimate over an hour.
    seconds = typical_run_seconds(n_loops=plant.n_loops, n_steps=n_steps, substeps=substeps,
                                  n_rules=n_rules, batch=batch, threads=threads)
    limit_s = run_time_limit_s()
    if not seconds <= limit_s:
        raise ParameterError(
            f"{what} is expected to take ~{seconds:.2g} s (n_steps = {float(n_steps):.3g}, "
            f"substeps = {substeps}, rules = {float(n_rules):.3g}, loops = {plant.n_loops}), "
            f"over the limit of {limit_s:g} s ({TIME_ENV})")

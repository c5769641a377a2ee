"""Delays and deterministic disturbances of (1) tabulated at the half-step times of a run.

The compiled loop, the reference simulator and the deploy stepper read tau_i(t) and d_i(t)
from these tables (exact values, no interpolation). :func:`time_tables` also refuses a delay
that no run can use: negative, growing as fast as time (d tau/dt >= 1), shorter than the step,
or with a history over the memory ceiling.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant
from fvsafc.simulation.budget import MEMORY_ENV, _gb, memory_limit_gb
from fvsafc.simulation.result import DelayTooShort
from fvsafc.simulation.time_functions import on_grid, time_function

__all__ = ["time_tables", "MANY_SUBSTEPS"]


#: Substeps per period beyond which a delay below the step is advised to be 0 instead.
MANY_SUBSTEPS = 1000


def time_tables(plant: Plant, t_final: float, h: float, n_half: int):
    """Delays and deterministic disturbances at the half-step times ``j h / 2``.

    Cached per (delays, disturbances, grid): the kernel only reads the tables.

    Parameters
    ----------
    plant : Plant
        Its delays tau_i(t) and disturbances d_i(t) of (1).
    t_final : float
        Length of the run (for messages).
    h : float
        Integration step.
    n_half : int
        Number of half-step times.

    Returns
    -------
    tautab, dtab : ndarray (n_half, n_loops)
    n_hist : int
        History intervals covering the largest delay.

    Raises
    ------
    ParameterError
        If the delay history would need more memory than :func:`memory_limit_gb`, or a delay
        is negative somewhere, or grows at a rate d tau/dt >= 1 (the delayed time
        ``t - tau(t)`` would stand still or run backwards), naming the first such time.
    DelayTooShort
        If a delay is >= 0 but below the step ``h`` somewhere.
    """
    n = plant.n_loops
    tautab, dtab, n_hist = _time_tables_cached(tuple(plant.delay(i) for i in range(n)),
                                               tuple(plant.lumped(i)[2] for i in range(n)),
                                               t_final, h, n_half)
    # The history estimate of check_run_size probes the delay on a coarse grid; this is the
    # exact figure, checked before the history buffers are allocated.
    history = 8.0 * 3 * (n_hist + (n_half - 1) / 2 + 1) * plant.n_states
    limit = memory_limit_gb()
    if history > limit * 1e9:
        raise ParameterError(f"run needs {_gb(history)} for the delay history ({n_hist} history "
                             f"intervals of h = {h:g} s for the largest delay "
                             f"{float(tautab.max()):g} s), over the limit of {limit:g} GB "
                             f"({MEMORY_ENV})")
    return tautab, dtab, n_hist


@lru_cache(maxsize=16)
def _time_tables_cached(delays, disturbances, t_final: float, h: float, n_half: int):
    n_loops = len(delays)
    grid = np.arange(n_half) * (0.5 * h)
    tautab = np.zeros((n_half, n_loops))
    dtab = np.zeros((n_half, n_loops))
    for i in range(n_loops):
        fn = time_function(delays[i])
        tau = on_grid(fn, grid)
        if not np.all(np.isfinite(tau)):
            raise ParameterError(f"delay tau_{i + 1}(t) is not finite on [0, {t_final}]: "
                                 f"{_first_nonfinite(tau, grid)}")
        _check_delay_shape(i, tau, grid, fn)
        low = float(tau.min())
        if low < h:
            at = float(grid[int(np.argmin(tau))])
            # More substeps shorten h only down to a delay that stays away from 0.
            hint = ("a delay that reaches 0 cannot be looked up; keep tau > 0, or tau = 0 "
                    "everywhere for no delay" if low <= 0 else
                    f"use more substeps: h <= {low:g} s" if h / low <= MANY_SUBSTEPS else
                    f"that takes {math.ceil(h / low):.3g} substeps (h <= {low:g} s); a delay "
                    f"this far below the step is none at this resolution: tau = 0 runs the "
                    "loop without delay")
            raise DelayTooShort(f"delay tau_{i + 1}(t) must be >= the integration step h = {h:g} "
                                f"on [0, {t_final}], got min {low:g} at t = {at:g} ({hint})")
        tautab[:, i] = tau
        dtab[:, i] = on_grid(time_function(disturbances[i]), grid)
        if not np.all(np.isfinite(dtab[:, i])):
            raise ParameterError(f"disturbance d_{i + 1}(t) is not finite on [0, {t_final}]: "
                                 f"{_first_nonfinite(dtab[:, i], grid)}")
    n_hist = int(math.ceil(float(tautab.max()) / h)) + 2
    return tautab, dtab, n_hist


def _first_nonfinite(values: np.ndarray, grid: np.ndarray) -> str:
    """Where a tabulated function of time is first not finite: ``nan at t = 0 s``."""
    j = int(np.flatnonzero(~np.isfinite(values))[0])
    return f"{values[j]} at t = {grid[j]:g} s"


def _check_delay_shape(i: int, tau: np.ndarray, grid: np.ndarray, fn=None) -> None:
    """Refuse tau_i < 0, or d tau_i/dt >= 1, on the tabulated delay (naming the first time;
    for a negative delay also its minimum, which the first sample below 0 understates; with
    the delay's function ``fn``, a jump up as a jump)."""
    negative = np.flatnonzero(tau < 0)
    if negative.size:
        j, k = int(negative[0]), int(np.argmin(tau))
        raise ParameterError(f"delay tau_{i + 1}(t) must be >= 0, got tau_{i + 1} = {tau[j]:g} "
                             f"at t = {grid[j]:g} s (min {tau[k]:g} at t = {grid[k]:g} s)")
    # t - tau(t) must increase: a delay growing as fast as time (d tau/dt >= 1) makes the
    # delayed time stand still or run backwards.
    back = np.flatnonzero(np.diff(grid - tau) <= 0)
    if back.size:
        j = int(back[0])
        rise = tau[j + 1] - tau[j]
        rate = rise / (grid[j + 1] - grid[j])
        # A jump up (step(t - 1)) has a "rate" of its rise over the sample spacing, a number
        # of the grid: on a grid 100 times finer over the same interval most of the rise
        # still falls in one sample, where a continuous delay's spreads over them.
        jump = False
        if fn is not None and rise > 0:
            fine = on_grid(fn, np.linspace(grid[j], grid[j + 1], 101))
            jump = bool(np.nanmax(np.diff(fine), initial=0.0) > 0.5 * rise)
        got = (f"a jump up of {rise:.4g} s between t = {grid[j]:g} and {grid[j + 1]:g} s "
               "(d tau/dt unbounded)" if jump else
               f"d tau/dt = {rate:.4g} at t = {grid[j]:g} s")
        raise ParameterError(f"delay tau_{i + 1}(t) must grow slower than time (d tau/dt < 1, "
                             f"so that t - tau(t) advances), got {got}")

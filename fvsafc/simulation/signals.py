"""Metrics of sampled signals: the trace evaluations of the metric table.

These are the functions :data:`fvsafc.simulation.metrics.METRICS` evaluates on the traces of a
run (and re-exports).

Every function takes sampled arrays: times ``t`` of shape (n_steps,), strictly increasing, and a
signal of shape (n_steps,) (one loop) or (n_steps, n_loops) (side-by-side loops, as in Examples 1
and 2). A 1-D signal gives a float, a 2-D signal an array of shape (n_loops,). Times are those of
the samples (no interpolation between them), so a time is exact to one sampling period. Inputs
are validated: mismatched lengths, non-increasing or non-finite ``t``, and NaN or inf in a
signal raise :class:`ValueError`. ``inf`` means "never" (settled, entered, reached).

The control is held over each control period (zero-order hold), so :func:`control_energy` is
the exact integral of the held signal, ``sum_k u_k^2 (t_{k+1} - t_k)`` (the rectangle rule on
the samples).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fvsafc.common.checks import positive_number
from fvsafc.common.errors import ParameterError

__all__ = ["rms", "band_settle_time", "first_entry_time", "empirical_reaching_time", "max_abs",
           "max_abs_tail", "chattering_index", "control_energy", "as_times", "as_signal",
           "as_band", "checked_band", "loop_bands", "hold_end", "DEFAULT_BAND"]

#: Band of Table 1: the time to stay within |.| <= 5e-3.
DEFAULT_BAND = 5e-3


# ---------------------------------------------------------------------------- validation
def as_times(t, *, min_len: int = 1) -> np.ndarray:
    """Validated sample times.

    Parameters
    ----------
    t : array_like, shape (n_steps,)
        Finite, strictly increasing.
    min_len : int
        Fewest samples accepted.

    Returns
    -------
    ndarray, shape (n_steps,)
    """
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"t must be one-dimensional, got shape {t.shape}")
    if t.shape[0] < min_len:
        raise ValueError(f"t must have at least {min_len} sample(s), got {t.shape[0]}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite, got NaN or inf")
    steps = np.diff(t)
    if steps.size and not np.all(steps > 0):
        k = int(np.argmin(steps > 0))
        raise ValueError(
            f"t must be strictly increasing, got t[{k}] = {t[k]:g} >= t[{k + 1}] = {t[k + 1]:g}")
    return t


def as_signal(name: str, sig, n_steps: int | None) -> np.ndarray:
    """Validated finite signal as a 2-D array.

    Parameters
    ----------
    name : str
        For messages.
    sig : array_like, shape (n_steps,) or (n_steps, n_loops)
        The signal.
    n_steps : int or None
        Required number of samples.

    Returns
    -------
    ndarray, shape (n_steps, n_loops)
    """
    sig = np.asarray(sig, dtype=np.float64)
    if sig.ndim not in (1, 2):
        raise ValueError(
            f"{name} must have shape (n_steps,) or (n_steps, n_loops), got shape {sig.shape}")
    if n_steps is not None and sig.shape[0] != n_steps:
        raise ValueError(
            f"{name} has {sig.shape[0]} samples but t has {n_steps}")
    if sig.size == 0:
        raise ValueError(f"{name} is empty, got shape {sig.shape}")
    # One pass for the finite signal of every run; the second only to name a non-finite one.
    if not np.isfinite(sig).all():
        raise ValueError(f"{name} contains NaN" if np.isnan(sig).any() else f"{name} contains inf")
    return sig.reshape(sig.shape[0], -1)


def as_band(name: str, band, n_loops: int) -> np.ndarray:
    """Validated band half-widths, one per loop.

    Parameters
    ----------
    name : str
        For messages.
    band : float or array_like, shape (n_loops,)
        Finite and > 0; a scalar is shared.
    n_loops : int
        Number of loops.

    Returns
    -------
    ndarray, shape (n_loops,)
    """
    arr = np.asarray(band, dtype=np.float64)
    try:
        if arr.shape != (n_loops,):   # a run's layers are one per loop already
            arr = np.broadcast_to(arr, (n_loops,))
    except ValueError:
        raise ValueError(
            f"{name} must be a scalar or have one value per loop ({n_loops}), "
            f"got shape {arr.shape}") from None
    if not (np.isfinite(arr) & (arr > 0)).all():
        raise ValueError(f"{name} must be finite and > 0, got {band!r}")
    return arr


def checked_band(band, n_loops: int) -> float | tuple[float, ...]:
    """The settle band of a run as given: one number for every loop, or one per loop.

    Parameters
    ----------
    band : float or sequence of float
        Finite and > 0; a sequence has one value per loop (a band in each loop's own unit:
        5e-3 m for a cart and 5e-3 rad for its arm need not be the same tolerance).
    n_loops : int
        Loops of the plant.

    Returns
    -------
    float or tuple of float
        A number as a float; a sequence as a tuple of floats.

    Raises
    ------
    ParameterError
        ``band must be a finite number > 0, got ...`` (for the first bad loop, ``band[1]``), or
        a sequence of another length.
    """
    if isinstance(band, (str, bytes, dict)) or not isinstance(band, Sequence | np.ndarray):
        return positive_number("band", band)
    if len(band) != n_loops or any(np.ndim(b) != 0 for b in band):
        raise ParameterError(f"band must be a number or one per loop ({n_loops}), got "
                             f"{band!r}")
    return tuple(positive_number(f"band[{i}]", b) for i, b in enumerate(band))


def loop_bands(band: float | tuple[float, ...], n_loops: int) -> np.ndarray:
    """The band of each loop, ``(n_loops,)``: a shared one repeated.

    Parameters
    ----------
    band : float or tuple of float
        As :func:`checked_band` returns it.
    n_loops : int
        Loops of the plant.

    Returns
    -------
    ndarray, shape (n_loops,)
    """
    return np.array(np.broadcast_to(np.asarray(band, dtype=float), (n_loops,)))


def _shape_like(sig, values: np.ndarray):
    """A float for a 1-D input signal, else the per-loop array."""
    return float(values[0]) if np.ndim(sig) == 1 else values


def hold_end(t: np.ndarray, t_end) -> float:
    """End of the last hold period of the zero-order-hold samples ``t``.

    Parameters
    ----------
    t : ndarray, shape (n_steps,), n_steps >= 2
        Validated sample times.
    t_end : float or None
        The end (> t[-1]); None: one more sample period, as on a uniform grid.

    Returns
    -------
    float
    """
    if t_end is None:
        return float(t[-1] + (t[-1] - t[-2]))
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > t[-1]):
        raise ValueError(f"t_end must be finite and > t[-1] = {t[-1]:g}, got {t_end!r}")
    return t_end


# ---------------------------------------------------------------------------- trace metrics
def rms(t, err):
    """Root-mean-square tracking error (38).

    The paper writes ``RMS = sqrt(1/T sum_{i=1}^{T} (x(i) - xd(i))^2)`` and calls T "the total
    running time". Read literally (T = 10 s over 10 000 samples at 1 ms) that would inflate the
    RMS by sqrt(1000); the values reported (about 0.1 rad) are those of the sample RMS, so T is
    the number of samples here: ``sqrt(mean(err**2))``. On a uniform grid this is the time RMS
    by the rectangle rule.

    Parameters
    ----------
    t : array_like, shape (n_steps,)
        Sample times (only validated: the sample RMS does not weight by time).
    err : array_like, shape (n_steps,) or (n_steps, n_loops)
        Tracking error x1 - xd.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = as_times(t)
    e = as_signal("err", err, t.shape[0])
    with np.errstate(over="ignore"):  # a diverged run has an honest infinite RMS
        values = np.sqrt(np.mean(e * e, axis=0))
    return _shape_like(err, values)


def band_settle_time(t, sig, band=DEFAULT_BAND):
    """Time after which ``|sig| <= band`` holds for good (Table 1, "time to stay within").

    Returns the last sample time at which ``|sig| > band``; from the next sample on the signal
    stays inside. ``t[0]`` (0.0 for a run starting at 0) if it was inside at every sample, and
    ``inf`` if it is outside at the last sample (never settled within the run).

    Parameters
    ----------
    t : array_like, shape (n_steps,)
        Sample times.
    sig : array_like, shape (n_steps,) or (n_steps, n_loops)
        The signal.
    band : float or array_like, shape (n_loops,)
        Half-width of the band, > 0; one per loop or shared.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = as_times(t)
    x = as_signal("sig", sig, t.shape[0])
    b = as_band("band", band, x.shape[1])
    outside = np.abs(x) > b
    values = np.empty(x.shape[1])
    for k in range(x.shape[1]):
        idx = np.flatnonzero(outside[:, k])
        if idx.size == 0:
            values[k] = t[0]
        elif idx[-1] == t.shape[0] - 1:
            values[k] = math.inf
        else:
            values[k] = t[idx[-1]]
    return _shape_like(sig, values)


def first_entry_time(t, sig, band):
    """First sample time at which ``|sig| <= band``; ``inf`` if it never enters the band.

    Parameters
    ----------
    t : array_like, shape (n_steps,)
        Sample times.
    sig : array_like, shape (n_steps,) or (n_steps, n_loops)
        The signal.
    band : float or array_like, shape (n_loops,)
        Half-width of the band, > 0.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = as_times(t)
    x = as_signal("sig", sig, t.shape[0])
    b = as_band("band", band, x.shape[1])
    return _shape_like(sig, _first_entry(t, x, b))


def _first_entry(t: np.ndarray, x: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`first_entry_time` of validated 2-D inputs: one time per column, inf if none."""
    # Loop by loop along a contiguous row: on the (n_steps, n_loops) layout numpy compares
    # and reduces a two-element inner axis, 20 times slower for the 10^4 samples of a run.
    inside = np.abs(x.T, order="C") <= b[:, None]
    first = np.argmax(inside, axis=1)
    # argmax gives the first True of a row, or 0 where there is none.
    hit = inside[np.arange(inside.shape[0]), first]
    return np.where(hit, t[first], math.inf)


def empirical_reaching_time(t, s, delta):
    """Reaching time of the surface on a run: first sample time at which ``|s| <= delta``.

    ``delta`` is typically the boundary layer of (33)-(35), one per loop (see
    :func:`fvsafc.simulation.metrics.reaching_layer`). ``inf`` if the layer is never reached.
    The analytic counterpart, the reaching time of the two-power law from s(0) that (32)
    bounds, is :func:`fvsafc.theory.bounds.reaching_time`.

    Parameters
    ----------
    t : array_like, shape (n_steps,)
        Sample times.
    s : array_like, shape (n_steps,) or (n_steps, n_loops)
        Sliding variable (2).
    delta : float or array_like, shape (n_loops,)
        Layer half-width, > 0.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    return _reaching_time(as_times(t), s, delta)


def _reaching_time(t: np.ndarray, s, delta):
    """:func:`empirical_reaching_time` on times already checked (a run's time grid)."""
    x = as_signal("s", s, t.shape[0])
    # The band check of first_entry_time, which this was before (its message names "band").
    return _shape_like(s, _first_entry(t, x, as_band("band", delta, x.shape[1])))


def max_abs(u):
    """Peak magnitude ``max |u|`` over the run.

    Parameters
    ----------
    u : array_like, shape (n_steps,) or (n_steps, n_loops)
        The signal (the control, usually).

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    x = as_signal("u", u, None)
    return _shape_like(u, np.max(np.abs(x), axis=0))


def max_abs_tail(t, sig, t_start):
    """``max |sig|`` over the samples with ``t >= t_start``; 0 if there are none.

    Over the second half of a run (``t_start = t_final / 2``) this is the bound D of the
    estimation error that sizes the boundary layer (33)-(35) once the weights have adapted.

    Parameters
    ----------
    t : array_like, shape (n_steps,)
        Sample times.
    sig : array_like, shape (n_steps,) or (n_steps, n_loops)
        The signal (the approximation error eps (9), usually).
    t_start : float
        Start of the tail.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = as_times(t)
    x = as_signal("sig", sig, t.shape[0])
    tail = x[np.searchsorted(t, float(t_start), side="left"):]
    return _shape_like(sig, np.max(np.abs(tail), axis=0, initial=0.0))


def chattering_index(t, u):
    """Total variation of ``u`` per unit time, ``sum |u[i+1] - u[i]| / (t[-1] - t[0])``.

    A smooth control scores about the mean of ``|u'|``; switching between +-K at rate f scores
    about 2 K f, independently of the sampling period.

    Parameters
    ----------
    t : array_like, shape (n_steps,), n_steps >= 2
        Sample times.
    u : array_like, shape (n_steps,) or (n_steps, n_loops)
        The control.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = as_times(t, min_len=2)
    x = as_signal("u", u, t.shape[0])
    with np.errstate(over="ignore"):
        values = np.sum(np.abs(np.diff(x, axis=0)), axis=0) / (t[-1] - t[0])
    return _shape_like(u, values)


def control_energy(t, u, t_end=None):
    """Control energy ``integral u^2 dt`` of the zero-order-hold control.

    ``u[k]`` is held on ``[t[k], t[k+1])`` and the last sample until ``t_end``, so the integral
    is exactly ``sum_k u[k]^2 (t[k+1] - t[k])`` (the rectangle rule on the samples); the
    trapezoid rule would integrate a piecewise-linear control the plant never receives.

    Parameters
    ----------
    t : array_like, shape (n_steps,), n_steps >= 2
        Sample times (the control instants).
    u : array_like, shape (n_steps,) or (n_steps, n_loops)
        The control.
    t_end : float, optional
        End of the last hold period (the final time of the run); default one more sample
        period, ``t[-1] + (t[-1] - t[-2])``, as on the simulator's uniform grid.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = as_times(t, min_len=2)
    x = as_signal("u", u, t.shape[0])
    hold = np.diff(np.append(t, hold_end(t, t_end)))
    with np.errstate(over="ignore"):
        values = np.sum(x * x * hold[:, None], axis=0)
    return _shape_like(u, values)

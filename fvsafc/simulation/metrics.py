"""Performance metrics of a closed-loop run: RMS error (38), band settling times (Table 1),
reaching time of the surface, control effort and chattering.

Every function takes sampled arrays: times ``t`` of shape (n_steps,), strictly increasing, and a
signal of shape (n_steps,) (one loop) or (n_steps, n_loops) (side-by-side loops, as in Examples 1
and 2). A 1-D signal gives a float, a 2-D signal an array of shape (n_loops,). Times are those of
the samples (no interpolation between them), so a time is exact to one sampling period.
Inputs are validated: mismatched lengths, non-increasing or non-finite ``t``, and NaN or inf in a
signal raise :class:`ValueError`.

Conventions
-----------
``inf`` means "never": a signal still outside its band at the last sample never settled, one that
never entered it has no entry time. In :meth:`Metrics.as_dict` (JSON) ``inf`` is written as
``None``, and :meth:`Metrics.from_dict` reads ``None`` back as ``inf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["rms", "band_settle_time", "first_entry_time", "reaching_time", "max_abs", "chattering_index", "control_energy", "Metrics", "compute_metrics"]

#: Band of Table 1: the time to stay within |.| <= 5e-3.
DEFAULT_BAND = 5e-3


# ---------------------------------------------------------------------------- validation
def _check_t(t, *, min_len: int = 1) -> np.ndarray:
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


def _check_signal(name: str, sig, n_steps: int | None) -> np.ndarray:
    """Signal as a 2-D (n_steps, n_loops) float array."""
    sig = np.asarray(sig, dtype=np.float64)
    if sig.ndim not in (1, 2):
        raise ValueError(
            f"{name} must have shape (n_steps,) or (n_steps, n_loops), got shape {sig.shape}")
    if n_steps is not None and sig.shape[0] != n_steps:
        raise ValueError(
            f"{name} has {sig.shape[0]} samples but t has {n_steps}")
    if sig.size == 0:
        raise ValueError(f"{name} is empty, got shape {sig.shape}")
    if np.isnan(sig).any():
        raise ValueError(f"{name} contains NaN")
    if not np.all(np.isfinite(sig)):
        raise ValueError(f"{name} contains inf")
    return sig.reshape(sig.shape[0], -1)


def _check_band(name: str, band, n_loops: int) -> np.ndarray:
    arr = np.asarray(band, dtype=np.float64)
    try:
        arr = np.broadcast_to(arr, (n_loops,))
    except ValueError:
        raise ValueError(
            f"{name} must be a scalar or have one value per loop ({n_loops}), "
            f"got shape {arr.shape}") from None
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ValueError(f"{name} must be finite and > 0, got {band!r}")
    return arr


def _shape_like(sig, values: np.ndarray):
    """A float for a 1-D input signal, else the per-loop array."""
    return float(values[0]) if np.ndim(sig) == 1 else values


# ---------------------------------------------------------------------------- metrics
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
    t = _check_t(t)
    e = _check_signal("err", err, t.shape[0])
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
    sig : array_like, shape (n_steps,) or (n_steps, n_loops)
    band : float or array_like, shape (n_loops,)
        Half-width of the band, > 0; one per loop or shared.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = _check_t(t)
    x = _check_signal("sig", sig, t.shape[0])
    b = _check_band("band", band, x.shape[1])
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
    sig : array_like, shape (n_steps,) or (n_steps, n_loops)
    band : float or array_like, shape (n_loops,)
        Half-width of the band, > 0.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = _check_t(t)
    x = _check_signal("sig", sig, t.shape[0])
    b = _check_band("band", band, x.shape[1])
    inside = np.abs(x) <= b
    hit = inside.any(axis=0)
    values = np.where(hit, t[np.argmax(inside, axis=0)], math.inf)
    return _shape_like(sig, values)


def reaching_time(t, s, delta):
    """Reaching time of the surface: first sample time at which ``|s| <= delta``.

    ``delta`` is typically the boundary layer of (33)-(35), one per loop. ``inf`` if the layer
    is never reached.

    Parameters
    ----------
    t : array_like, shape (n_steps,)
    s : array_like, shape (n_steps,) or (n_steps, n_loops)
        Sliding variable (2).
    delta : float or array_like, shape (n_loops,)
        Layer half-width, > 0.

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = _check_t(t)
    _check_signal("s", s, t.shape[0])
    return first_entry_time(t, s, delta)


def max_abs(u):
    """Peak control magnitude ``max |u|`` over the run.

    Parameters
    ----------
    u : array_like, shape (n_steps,) or (n_steps, n_loops)

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    x = _check_signal("u", u, None)
    return _shape_like(u, np.max(np.abs(x), axis=0))


def chattering_index(t, u):
    """Total variation of ``u`` per unit time, ``sum |u[i+1] - u[i]| / (t[-1] - t[0])``.

    A smooth control scores about the mean of ``|u'|``; switching between +-K at rate f scores
    about 2 K f, independently of the sampling period.

    Parameters
    ----------
    t : array_like, shape (n_steps,), n_steps >= 2
    u : array_like, shape (n_steps,) or (n_steps, n_loops)

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = _check_t(t, min_len=2)
    x = _check_signal("u", u, t.shape[0])
    with np.errstate(over="ignore"):
        values = np.sum(np.abs(np.diff(x, axis=0)), axis=0) / (t[-1] - t[0])
    return _shape_like(u, values)


def control_energy(t, u):
    """Control energy ``integral u^2 dt`` by the trapezoid rule.

    Parameters
    ----------
    t : array_like, shape (n_steps,), n_steps >= 2
    u : array_like, shape (n_steps,) or (n_steps, n_loops)

    Returns
    -------
    float or ndarray, shape (n_loops,)
    """
    t = _check_t(t, min_len=2)
    x = _check_signal("u", u, t.shape[0])
    with np.errstate(over="ignore"):
        sq = x * x
        values = np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(t)[:, None], axis=0)
    return _shape_like(u, values)


# ---------------------------------------------------------------------------- summary
_SIGNALS = ("e", "edot", "s")


def _floats(values) -> tuple[float, ...]:
    return tuple(float(v) for v in np.atleast_1d(values))


def _to_json(values) -> list[float | None]:
    return [None if math.isinf(v) else v for v in values]


def _from_json(values) -> tuple[float, ...]:
    return tuple(math.inf if v is None else float(v) for v in values)


@dataclass(frozen=True)
class Metrics:
    """Metrics of one run, one entry per loop in every tuple.

    Attributes
    ----------
    rms : tuple of float
        RMS tracking error (38) of e.
    settle_time : dict {'e', 'edot', 's'} -> tuple of float
        :func:`band_settle_time` of e, e' and s with half-width ``band``; inf = never settled.
    first_entry : dict {'e', 'edot', 's'} -> tuple of float
        :func:`first_entry_time` of the same signals and band; inf = never entered.
    reach_time : tuple of float
        :func:`reaching_time` of s into ``|s| <= delta``; inf = never reached.
    max_abs_u, chattering, energy : tuple of float
        :func:`max_abs`, :func:`chattering_index` and :func:`control_energy` of u.
    band : float
        Band half-width used for the settle and entry times.
    delta : tuple of float
        Layer half-width used for the reaching time, per loop.
    """

    rms: tuple[float, ...]
    settle_time: dict[str, tuple[float, ...]]
    first_entry: dict[str, tuple[float, ...]]
    reach_time: tuple[float, ...]
    max_abs_u: tuple[float, ...]
    chattering: tuple[float, ...]
    energy: tuple[float, ...]
    band: float
    delta: tuple[float, ...]

    @property
    def n_loops(self) -> int:
        """Number of loops."""
        return len(self.rms)

    def as_dict(self) -> dict:
        """JSON-serialisable dict of lists of floats; ``inf`` ("never") becomes ``None``."""
        return {
            "rms": _to_json(self.rms),
            "settle_time": {k: _to_json(v) for k, v in self.settle_time.items()},
            "first_entry": {k: _to_json(v) for k, v in self.first_entry.items()},
            "reach_time": _to_json(self.reach_time),
            "max_abs_u": _to_json(self.max_abs_u),
            "chattering": _to_json(self.chattering),
            "energy": _to_json(self.energy),
            "band": self.band,
            "delta": _to_json(self.delta),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "Metrics":
        """Inverse of :meth:`as_dict` (``None`` read back as ``inf``)."""
        return cls(
            rms=_from_json(data["rms"]),
            settle_time={k: _from_json(v) for k, v in data["settle_time"].items()},
            first_entry={k: _from_json(v) for k, v in data["first_entry"].items()},
            reach_time=_from_json(data["reach_time"]),
            max_abs_u=_from_json(data["max_abs_u"]),
            chattering=_from_json(data["chattering"]),
            energy=_from_json(data["energy"]),
            band=float(data["band"]),
            delta=_from_json(data["delta"]),
        )


def compute_metrics(t, e, edot, s, u, *, band=DEFAULT_BAND, delta=None) -> Metrics:
    """All metrics of a run.

    Parameters
    ----------
    t : array_like, shape (n_steps,), n_steps >= 2
    e, edot, s, u : array_like, shape (n_steps,) or (n_steps, n_loops)
        Tracking error, its derivative, sliding variable (2) and control; all the same shape.
    band : float
        Half-width of the settling band (Table 1 uses 5e-3).
    delta : float or array_like, shape (n_loops,), optional
        Layer for the reaching time of s; defaults to ``band`` (the paper's "|s| <= 5e-3").

    Returns
    -------
    Metrics
    """
    t = _check_t(t, min_len=2)
    signals = {name: _check_signal(name, sig, t.shape[0])
               for name, sig in (("e", e), ("edot", edot), ("s", s), ("u", u))}
    shapes = {name: sig.shape for name, sig in signals.items()}
    if len(set(shapes.values())) != 1:
        raise ValueError(f"e, edot, s and u must have the same shape, got {shapes}")
    n_loops = signals["e"].shape[1]
    if np.ndim(band) != 0:
        raise ValueError(f"band must be a scalar, got shape {np.shape(band)}")
    b = float(_check_band("band", band, 1)[0])
    layer = _check_band("delta", band if delta is None else delta, n_loops)
    return Metrics(
        rms=_floats(rms(t, signals["e"])),
        settle_time={k: _floats(band_settle_time(t, signals[k], b)) for k in _SIGNALS},
        first_entry={k: _floats(first_entry_time(t, signals[k], b)) for k in _SIGNALS},
        reach_time=_floats(reaching_time(t, signals["s"], layer)),
        max_abs_u=_floats(max_abs(signals["u"])),
        chattering=_floats(chattering_index(t, signals["u"])),
        energy=_floats(control_energy(t, signals["u"])),
        band=b,
        delta=_floats(layer),
    )

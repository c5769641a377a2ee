"""Performance metrics of a closed-loop run: one table of definitions, two ways to evaluate it.

:data:`METRICS` is the only list of per-loop metrics in the suite. Each entry names the metric,
its unit and meaning, and gives the two evaluations of the same definition:

- from sampled traces (:func:`compute_metrics`, with the functions of
  :mod:`fvsafc.simulation.signals`), used by :func:`fvsafc.simulation.simulator.simulate`;
- from the accumulators the compiled loop streams while it runs (:data:`STREAMS`,
  :func:`metrics_from_streams`), used by :func:`fvsafc.simulation.simulator.simulate_batch`,
  which keeps no traces.

:class:`Metrics` (one run), :class:`fvsafc.simulation.result.BatchResult` (many runs) and the
columns of the sweep store (:mod:`fvsafc.experiments.store`) are all derived from the table, so
a metric added here reaches every one of them, and a test runs one case both ways and compares
every entry.

Conventions
-----------
``inf`` means "never": a signal still outside its band at the last sample never settled, one that
never entered it has no entry time. In :meth:`Metrics.as_dict` (JSON) ``inf`` is written as
``None``, and :meth:`Metrics.from_dict` reads ``None`` back as ``inf``.

The control is held over each control period (zero-order hold), so the control energy is the
exact integral of the held signal, ``sum_k u_k^2 (t_{k+1} - t_k)`` (the rectangle rule on the
sample grid), in both evaluations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fvsafc.simulation.signals import (
    DEFAULT_BAND,
    _reaching_time,
    as_band,
    as_signal,
    as_times,
    band_settle_time,
    chattering_index,
    control_energy,
    empirical_reaching_time,
    first_entry_time,
    hold_end,
    max_abs,
    max_abs_tail,
    rms,
)

__all__ = ["rms", "band_settle_time", "first_entry_time", "empirical_reaching_time", "max_abs",
           "max_abs_tail", "chattering_index", "control_energy", "reaching_layer", "MetricSpec",
           "METRICS", "METRIC_NAMES", "STREAMS", "N_STREAMS", "stream_column", "new_streams",
           "add_metric_attributes", "Metrics", "compute_metrics", "metrics_from_streams",
           "traced_run_metrics", "DEFAULT_BAND", "metric_unit"]


def reaching_layer(controllers: Sequence, d_tail, band) -> np.ndarray:
    """Boundary layer of each loop's reaching time (``delta`` of :func:`empirical_reaching_time`).

    For a two-power reaching law the layer (33)-(34) with ``D = d_tail`` (the late sup of
    ``|eps|``, :func:`max_abs_tail`), never narrower than ``band``; for a saturation law its
    width Phi; for any other law (and for ``D = 0``) the band.

    Parameters
    ----------
    controllers : sequence of LoopController
        One per loop (their ``reaching`` and ``reaching_params``).
    d_tail : array_like, shape (..., n_loops)
        Late sup of ``|eps|`` per loop (any leading case axes).
    band : float or array_like, shape (n_loops,)
        The settle band, shared or one per loop.

    Returns
    -------
    ndarray, shape of ``d_tail``
    """
    from fvsafc.theory.bounds import boundary_layer_delta

    d = np.asarray(d_tail, dtype=float)
    bands = np.broadcast_to(np.asarray(band, dtype=float), (len(controllers),))
    out = np.array(np.broadcast_to(bands, d.shape))
    for i, c in enumerate(controllers):
        band = float(bands[i])
        if c.reaching == "two_power":
            k1, k2, w1, w2 = c.reaching_params
            if d.ndim == 1:
                # One run: the loop's D as the one case of the branch below, without the
                # boolean indexing of 0-d arrays, which took half the time of the call.
                if d[i] > 0:
                    layer = boundary_layer_delta(d[i:i + 1], k1, k2, w1, w2)[0]
                    out[i] = layer if layer > band else float(band)
                continue
            # Every case at once: elementwise the same numbers as one call per case.
            col, pos = out[..., i], d[..., i] > 0
            if pos.any():
                # (33)-(34) alone: the sharp root (a Newton iteration) is not this layer.
                layer = boundary_layer_delta(d[..., i][pos], k1, k2, w1, w2)
                col[pos] = np.where(layer > band, layer, float(band))
        elif c.reaching == "saturation":
            out[..., i] = c.reaching_params[1]
    return out


# ---------------------------------------------------------------------------- streams
#: Accumulators of the compiled loop, per loop, in column order (``met[loop, column]``).
#: Sample indices are stored as floats; -1 means "no such sample". The generated module defines
#: ``MET_<NAME>`` for each column and ``N_STREAMS``
#: (:mod:`fvsafc.simulation.loop_template`).
STREAMS = (
    ("sum_e2", 0.0, "sum_k e_k^2"),
    ("sum_edot2", 0.0, "sum_k e'_k^2"),
    ("last_out_e", -1.0, "last k with |e_k| > band"),
    ("last_out_edot", -1.0, "last k with |e'_k| > band"),
    ("last_out_s", -1.0, "last k with |s_k| > band"),
    ("first_in_e", -1.0, "first k with |e_k| <= band"),
    ("first_in_edot", -1.0, "first k with |e'_k| <= band"),
    ("first_in_s", -1.0, "first k with |s_k| <= band"),
    ("first_in_layer", -1.0, "first k with |s_k| <= layer (the run's layer input)"),
    ("max_abs_u", 0.0, "max_k |u_k|"),
    ("tv_u", 0.0, "sum_{k >= 1} |u_k - u_{k-1}|"),
    ("sum_u2", 0.0, "sum_k u_k^2"),
    ("max_abs_eps_tail", 0.0, "max |eps_k| over k >= tail_step"),
)
N_STREAMS = len(STREAMS)
_COL = {name: j for j, (name, _, _) in enumerate(STREAMS)}
#: The streams of sample indices (those that start at -1, "no such sample"), and their columns.
_INDEX_STREAMS = tuple(name for name, init, _ in STREAMS if init == -1.0)
_INDEX_COLS = [_COL[name] for name in _INDEX_STREAMS]


def stream_column(name: str) -> int:
    """Column of the accumulator ``name`` of :data:`STREAMS` in ``met``.

    Parameters
    ----------
    name : str
        A stream name, e.g. ``"first_in_s"``.

    Returns
    -------
    int
    """
    return _COL[name]


def new_streams(shape: tuple[int, ...]) -> np.ndarray:
    """Accumulators at their initial values, shape ``shape + (N_STREAMS,)``.

    Parameters
    ----------
    shape : tuple of int
        Leading axes, ``(n_loops,)`` for one run or ``(B, n_loops)`` for a batch.

    Returns
    -------
    ndarray
    """
    return np.broadcast_to(np.array([init for _, init, _ in STREAMS]),
                           (*shape, N_STREAMS)).copy()


# ---------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class _Traces:
    """Inputs of the trace evaluations (2-D signals, validated)."""

    t: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    s: np.ndarray
    u: np.ndarray
    eps: np.ndarray
    band: np.ndarray
    delta: np.ndarray
    tail_start: float
    t_end: float


@dataclass(frozen=True)
class _Streams:
    """Inputs of the stream evaluations: accumulators (B, n_loops, N_STREAMS) of n samples."""

    met: np.ndarray
    times: np.ndarray
    hold: float
    delta: np.ndarray

    def col(self, name: str) -> np.ndarray:
        return self.met[..., _COL[name]]

    @cached_property
    def _index_times(self) -> tuple[np.ndarray, np.ndarray]:
        # Every sample-index stream at once, (..., len(_INDEX_STREAMS)): the sample's time, inf
        # where there is none (an entry time), and as a settle time (t_0 where never outside,
        # inf where outside at the last sample). For one run the lookups, column by column,
        # took most of the time of the evaluation.
        idx = self.met[..., _INDEX_COLS]
        k = np.clip(idx, 0, self.times.size - 1).astype(np.int64)
        at, none = self.times[k], idx < 0
        settle = np.where(idx >= self.times.size - 1, math.inf,
                          np.where(none, self.times[0], at))
        return np.where(none, math.inf, at), settle

    def entry(self, name: str) -> np.ndarray:
        """Time of the sample of index stream ``name``; inf where there is none."""
        return self._index_times[0][..., _INDEX_STREAMS.index(name)]

    def settle(self, name: str) -> np.ndarray:
        """Settle time of the last sample outside of ``name`` (``last_out_*``)."""
        return self._index_times[1][..., _INDEX_STREAMS.index(name)]


@dataclass(frozen=True)
class MetricSpec:
    """Definition of one per-loop metric.

    Attributes
    ----------
    name : str
        Attribute of :class:`Metrics` and of ``BatchResult``, prefix of the store columns.
    unit : str
        ``[x]`` is the unit of the loop's output (rad in Example 1, m in Example 2), ``[u]``
        that of its control, ``[surface]`` that of its surface s: ``[x]`` for (2), ``[x]/s``
        for the linear and terminal surfaces (:func:`fvsafc.simulation.reaching.surface_per_s`).
    description : str
        What the metric measures.
    computation : str
        How it is computed from traces and from the compiled loop's accumulators.
    key : tuple of str
        Where :meth:`Metrics.as_dict` puts it (``("settle_time", "e")`` is nested).
    from_traces, from_streams : callable
        The two evaluations (private inputs; use :func:`compute_metrics` and
        :func:`metrics_from_streams`).
    table : str or None
        Its row in the run table of ``fvsafc simulate`` (the unit is appended); None leaves
        it out of that table (it is in the JSON and the store all the same).
    """

    name: str
    unit: str
    description: str
    computation: str
    key: tuple[str, ...]
    from_traces: Callable[[_Traces], np.ndarray]
    from_streams: Callable[[_Streams], np.ndarray]
    table: str | None = None


def _settle_spec(sig: str, what: str) -> MetricSpec:
    return MetricSpec(
        f"settle_{sig}", "s", f"time to stay within |{what}| <= band (Table 1): the last sample "
        "time outside the band; 0 if never outside, inf if outside at the last sample",
        f"band_settle_time of {what}; stream last_out_{sig}", ("settle_time", sig),
        lambda c: band_settle_time(c.t, getattr(c, sig), c.band),
        lambda c: c.settle(f"last_out_{sig}"), f"settle |{what}| <= band")


def _entry_spec(sig: str, what: str) -> MetricSpec:
    return MetricSpec(
        f"first_entry_{sig}", "s", f"first sample time with |{what}| <= band; inf if never",
        f"first_entry_time of {what}; stream first_in_{sig}", ("first_entry", sig),
        lambda c: first_entry_time(c.t, getattr(c, sig), c.band),
        lambda c: c.entry(f"first_in_{sig}"))


def _div(a: np.ndarray, b: float) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return a / b


#: The per-loop metrics, in the order of the JSON objects and of the store columns.
METRICS: tuple[MetricSpec, ...] = (
    MetricSpec("rms", "[x]", "RMS tracking error (38) of e = x - xd over the control instants",
               "sqrt(1/n sum_k e_k^2) (rms); stream sqrt(sum_e2 / n)", ("rms",),
               lambda c: rms(c.t, c.e), lambda c: np.sqrt(c.col("sum_e2") / c.times.size),
               "RMS e (38)"),
    MetricSpec("rms_edot", "[x]/s", "RMS of the error rate e'",
               "sqrt(1/n sum_k e'_k^2) (rms); stream sqrt(sum_edot2 / n)", ("rms_edot",),
               lambda c: rms(c.t, c.edot), lambda c: np.sqrt(c.col("sum_edot2") / c.times.size)),
    _settle_spec("e", "e"), _settle_spec("edot", "e'"), _settle_spec("s", "s"),
    _entry_spec("e", "e"), _entry_spec("edot", "e'"), _entry_spec("s", "s"),
    MetricSpec("reach_time", "s", "empirical reaching time: first sample time with "
               "|s| <= delta (the layer below); inf if never",
               "empirical_reaching_time; stream first_in_layer of a run whose layer input is "
               "delta (when delta was not known beforehand, simulate_batch takes it from the "
               "record lows of |s| the run kept, or replays the case)", ("reach_time",),
               lambda c: empirical_reaching_time(c.t, c.s, c.delta),
               lambda c: c.entry("first_in_layer"), "reach |s| <= layer"),
    MetricSpec("max_abs_u", "[u]", "peak control magnitude max_k |u_k|",
               "max_abs of u; stream max_abs_u", ("max_abs_u",),
               lambda c: max_abs(c.u), lambda c: c.col("max_abs_u"), "max |u|"),
    MetricSpec("chattering", "[u]/s", "total variation of u per second (chattering index)",
               "sum_k |u_{k+1} - u_k| / (t_last - t_0) (chattering_index); stream tv_u",
               ("chattering",),
               lambda c: chattering_index(c.t, c.u),
               lambda c: _div(c.col("tv_u"), c.times[-1] - c.times[0]),
               "chattering TV(u)/s"),
    MetricSpec("energy", "[u]^2 s", "control energy, the integral of u^2 over the run of the "
               "zero-order-hold control",
               "sum_k u_k^2 (t_{k+1} - t_k), t_n = t_final (control_energy, exact for the "
               "held control); stream dt * sum_u2", ("energy",),
               lambda c: control_energy(c.t, c.u, c.t_end),
               lambda c: c.col("sum_u2") * c.hold, "energy int u^2 dt"),
    MetricSpec("max_abs_eps_tail", "[x]/s^2", "sup |eps| of the approximation error (9) over "
               "the second half of the run: the D of the boundary layer (33)-(35)",
               "max |eps_k| over t_k >= t_final/2 (max_abs_tail); stream max_abs_eps_tail",
               ("max_abs_eps_tail",),
               lambda c: max_abs_tail(c.t, c.eps, c.tail_start),
               lambda c: c.col("max_abs_eps_tail")),
    MetricSpec("delta", "[surface]", "boundary layer of the reaching time: (33)-(34) with "
               "D = max_abs_eps_tail for a two-power law (at least the band), Phi for a "
               "saturation law, the band otherwise",
               "reaching_layer of max_abs_eps_tail (the same call for traces and streams)",
               ("delta",), lambda c: c.delta, lambda c: c.delta,
               "layer (delta >= band, or Phi)"),
)

#: Names of :data:`METRICS`, in order.
METRIC_NAMES: tuple[str, ...] = tuple(m.name for m in METRICS)

#: (power of the second, power of the output's unit) of each unit of :data:`METRICS` in the
#: loop's output unit [x]; [u] = [x]/s^2 is the control's of (1).
_UNIT_POWERS = {"[x]": (0, 1), "[x]/s": (1, 1), "[x]/s^2": (2, 1), "[u]": (2, 1),
                "[u]/s": (3, 1), "[u]^2 s": (3, 2)}


def metric_unit(name: str, output: str, surface_per_s: int = 0) -> str:
    """The unit of metric ``name`` of :data:`METRICS` for one loop, as text.

    Parameters
    ----------
    name : str
        One of :data:`METRIC_NAMES`.
    output : str
        The loop's output unit; "" when not stated.
    surface_per_s : int
        Power of the second in the unit of the loop's surface over the output's
        (:func:`fvsafc.simulation.reaching.surface_per_s`): 0 for (2).

    Returns
    -------
    str
        ``s`` for times, "" for a unit in [x] when ``output`` is "", else e.g. ``rad/s^2``.
    """
    from fvsafc.common.formatting import unit_of

    unit = METRICS[METRIC_NAMES.index(name)].unit
    if unit == "s":
        return "s"
    per_s, power = (surface_per_s, 1) if unit == "[surface]" else _UNIT_POWERS[unit]
    return unit_of(output, per_s, power)


# ---------------------------------------------------------------------------- summary
def _floats(values) -> tuple[float, ...]:
    return tuple(float(v) for v in np.atleast_1d(values))


def _to_json(values) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in values]


def _from_json(values) -> tuple[float, ...]:
    return tuple(math.inf if v is None else float(v) for v in values)


def add_metric_attributes(source: str):
    """Class decorator: one read-only attribute per entry of :data:`METRICS`.

    Attribute ``name`` returns ``getattr(self, source)[name]``; nested keys of the table also
    get a grouping attribute (``settle_time`` -> ``{"e": ..., "edot": ..., "s": ...}``).

    Parameters
    ----------
    source : str
        Name of the instance's mapping from metric name to values.

    Returns
    -------
    callable
        The decorator.
    """
    def decorate(cls):
        groups: dict[str, list[MetricSpec]] = {}
        for spec in METRICS:
            setattr(cls, spec.name, property(
                lambda self, n=spec.name: getattr(self, source)[n],
                doc=f"{spec.description} [{spec.unit}]."))
            if len(spec.key) == 2:
                groups.setdefault(spec.key[0], []).append(spec)
        for group, specs in groups.items():
            setattr(cls, group, property(
                lambda self, specs=tuple(specs): {
                    s.key[1]: getattr(self, source)[s.name] for s in specs},
                doc=f"{group} per signal: " + ", ".join(s.key[1] for s in specs) + "."))
        return cls
    return decorate


@add_metric_attributes("values")
@dataclass(frozen=True)
class Metrics:
    """Metrics of one run: every entry of :data:`METRICS`, one value per loop.

    Each metric is also an attribute (``m.rms``, ``m.reach_time``, ...), and the nested ones
    are grouped as in the JSON object (``m.settle_time["e"]``, ``m.first_entry["s"]``).

    Attributes
    ----------
    values : mapping
        Metric name -> tuple of float, one per loop; inf = never (settled, entered, reached).
    band : float or tuple of float
        Band half-width used for the settle and entry times: shared, or one per loop.
    """

    values: Mapping[str, tuple[float, ...]]
    band: float | tuple[float, ...]

    def __post_init__(self):
        if tuple(self.values) != METRIC_NAMES:
            missing = sorted(set(METRIC_NAMES) - set(self.values))
            extra = sorted(set(self.values) - set(METRIC_NAMES))
            raise ValueError(f"Metrics needs the metrics of METRICS in order; missing {missing}, "
                             f"unknown {extra}")

    @property
    def n_loops(self) -> int:
        """Number of loops."""
        return len(self.values["rms"])

    def as_dict(self) -> dict:
        """JSON-serialisable dict of lists of floats laid out by the table's keys.

        Returns
        -------
        dict
            ``inf`` ("never") becomes ``None``; ``band`` is a float, or a list of one per
            loop.
        """
        out: dict = {}
        for spec in METRICS:
            *path, last = spec.key
            node = out
            for k in path:
                node = node.setdefault(k, {})
            node[last] = _to_json(self.values[spec.name])
        out["band"] = self.band if isinstance(self.band, float) else list(self.band)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Metrics:
        """Inverse of :meth:`as_dict` (``None`` read back as ``inf``).

        Parameters
        ----------
        data : dict
            An object written by :meth:`as_dict`.

        Returns
        -------
        Metrics
        """
        values = {}
        for spec in METRICS:
            node = data
            for k in spec.key:
                node = node[k]
            values[spec.name] = _from_json(node)
        band = data["band"]
        return cls(values=values, band=float(band) if np.ndim(band) == 0
                   else tuple(float(b) for b in band))


def compute_metrics(t, e, edot, s, u, *, eps, band=DEFAULT_BAND, delta=None, tail_start=None,
                    t_end=None) -> Metrics:
    """Every metric of :data:`METRICS` from the traces of a run.

    Parameters
    ----------
    t : array_like, shape (n_steps,), n_steps >= 2
        The control instants.
    e, edot, s, u : array_like, shape (n_steps,) or (n_steps, n_loops)
        Tracking error, its derivative, sliding variable (2) and control (15); all the same
        shape.
    eps : array_like, same shape
        Approximation error (9) seen by the adaptive law (14).
    band : float or array_like, shape (n_loops,)
        Half-width of the settling band (Table 1 uses 5e-3), shared or one per loop.
    delta : float or array_like, shape (n_loops,), optional
        Layer for the reaching time of s (:func:`reaching_layer`); defaults to ``band`` (the
        paper's "|s| <= 5e-3").
    tail_start : float, optional
        Start of the tail of :func:`max_abs_tail`; default half the run, ``t_end / 2``.
    t_end : float, optional
        Final time of the run (end of the last hold period); default one sample period after
        ``t[-1]``.

    Returns
    -------
    Metrics
    """
    t = as_times(t, min_len=2)
    signals = {name: as_signal(name, sig, t.shape[0])
               for name, sig in (("e", e), ("edot", edot), ("s", s), ("u", u), ("eps", eps))}
    shapes = {name: sig.shape for name, sig in signals.items()}
    if len(set(shapes.values())) != 1:
        raise ValueError(f"e, edot, s, u and eps must have the same shape, got {shapes}")
    n_loops = signals["e"].shape[1]
    b = as_band("band", band, n_loops)
    layer = as_band("delta", b if delta is None else delta, n_loops)
    end = hold_end(t, t_end)
    ctx = _Traces(t=t, band=b, delta=layer, t_end=end,
                  tail_start=0.5 * end if tail_start is None else float(tail_start), **signals)
    given = float(b[0]) if np.ndim(band) == 0 else tuple(b.tolist())
    return Metrics(values={m.name: _floats(m.from_traces(ctx)) for m in METRICS}, band=given)


def metrics_from_streams(met: np.ndarray, times: np.ndarray, dt: float, delta: np.ndarray,
                         failed: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Every metric of :data:`METRICS` from the compiled loop's accumulators.

    Parameters
    ----------
    met : ndarray, shape (B, n_loops, N_STREAMS)
        Accumulators of :data:`STREAMS` after the runs.
    times : ndarray, shape (n_steps,)
        The control instants of a full run.
    dt : float
        Control period (the hold of each sample, for the energy).
    delta : ndarray, shape (B, n_loops)
        Layer of each case's reaching time (:func:`reaching_layer`); the ``first_in_layer``
        stream must have been accumulated with it.
    failed : ndarray of bool, shape (B,), optional
        Cases that stopped early: their metrics are NaN (a run stopped mid-way has none).

    Returns
    -------
    dict
        Metric name -> ndarray (B, n_loops).
    """
    ctx = _Streams(met=met, times=np.asarray(times, float), hold=float(dt),
                   delta=np.asarray(delta, float))
    # A failed case may hold non-finite sums; its values are replaced by NaN below.
    with np.errstate(all="ignore"):
        out = {m.name: np.array(m.from_streams(ctx), dtype=float) for m in METRICS}
    if failed is not None and np.any(failed):
        for v in out.values():
            v[np.asarray(failed, bool)] = np.nan
    return out


def traced_run_metrics(met: np.ndarray, t: np.ndarray, s: np.ndarray, dt: float,
                       delta: np.ndarray, band, *, t_checked: bool = False) -> Metrics:
    """The metrics of one traced run of the compiled loop, as a batch gives them for its case.

    Every metric but the reaching time comes from the run's accumulators, evaluated by
    :func:`metrics_from_streams`: a single run and the same case of
    :func:`~fvsafc.simulation.simulator.simulate_batch` (or of a sweep) then agree bit for bit
    (sums over the traces, :func:`compute_metrics`, differ from the loop's running sums in
    their last bits). The reaching time is the first sample of the trace of ``s`` inside
    ``delta``, which is known only after the run (the traced run's ``first_in_layer`` stream
    used the band): the same sample the batch finds from its record lows.

    Parameters
    ----------
    met : ndarray, shape (n_loops, N_STREAMS)
        The run's accumulators.
    t : ndarray, shape (n_steps,)
        Its control instants.
    s : ndarray, shape (n_steps, n_loops)
        Its sliding variables (2).
    dt : float
        Control period.
    delta : ndarray, shape (n_loops,)
        Layer of the reaching time (:func:`reaching_layer`).
    band : float or tuple of float
        The band the streams were accumulated with (as
        :func:`~fvsafc.simulation.setup.checked_band` gives it).
    t_checked : bool
        ``t`` is the float grid of :func:`fvsafc.simulation.setup.run_tables` (finite and
        increasing by construction), not checked again.

    Returns
    -------
    Metrics
    """
    delta = np.asarray(delta, float)
    values = metrics_from_streams(np.asarray(met)[None], t, dt, delta[None])
    reach = (_reaching_time if t_checked else empirical_reaching_time)(t, s, delta)
    values["reach_time"] = np.atleast_1d(reach)[None]
    # Float arrays both: tolist gives the floats of _floats without a call per value.
    return Metrics(values={m.name: tuple(values[m.name][0].tolist()) for m in METRICS},
                   band=float(band) if np.ndim(band) == 0 else tuple(map(float, band)))

"""What a simulation returns: statuses, failure exceptions, :class:`SimResult`, BatchResult.

A run ends with a status, as :class:`scipy.integrate.OdeResult` does: ``"ok"`` (it reached
``t_final``) or the failure the compiled loop reported (:data:`STATUSES`). The simulator
returns the status by default and raises the matching :class:`SimulationFailed` subclass on
request (``throw=True``):

============================  ======================  ======================================
status                        exception               the loop stopped because
============================  ======================  ======================================
``"ok"``                      --                      (it reached t_final)
``"diverged"``                :class:`SimulationDiverged`  a state left the divergence bound
                                                      or a control became non-finite
``"delay_lookup_failed"``     :class:`DelayLookupFailed`   a delayed state x(t - tau(t)) fell
                                                      outside the stored history
============================  ======================  ======================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.simulation.metrics import Metrics, add_metric_attributes

__all__ = ["STATUS_OK", "STATUS_DIVERGED", "STATUS_DELAY_LOOKUP_FAILED", "STATUSES",
           "SimulationFailed", "SimulationDiverged", "DelayLookupFailed", "DelayTooShort",
           "loop_failure", "ok_message", "SimResult", "BatchResult"]

STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"
STATUS_DELAY_LOOKUP_FAILED = "delay_lookup_failed"
#: Return code of the compiled loop (``run`` in :mod:`fvsafc.simulation.loop_template`) ->
#: status string.
STATUSES = {0: STATUS_OK, 1: STATUS_DIVERGED, 2: STATUS_DELAY_LOOKUP_FAILED}


class DelayTooShort(ParameterError):
    """A delay shorter than the integration step: the lookup would need the future."""


class SimulationFailed(RuntimeError):
    """A run stopped before ``t_final``; ``status`` names why (see :data:`STATUSES`).

    Attributes
    ----------
    time : float
        When the loop stopped (s).
    loop : int
        The loop (0-based) whose state, control or delayed state failed.
    state : int
        Index of the failing state component in ``x``, or -1 (the control, a delayed state).
    """

    status = "failed"

    def __init__(self, message: str, *, time: float, loop: int, state: int = -1):
        self.time, self.loop, self.state = time, loop, state
        super().__init__(message)


class SimulationDiverged(SimulationFailed):
    """The state left the divergence bound or became non-finite.

    Attributes
    ----------
    function : str
        ``"f"`` or ``"g"`` when a non-finite state was traced back to the plant's f_i or g_i
        (``state`` is then -1), ``"f+g"`` for a loop without delay (its g is evaluated with
        its f), else ``""``.
    at : float
        Time (s) of the stage where that function was not finite; NaN if ``function`` is "".
    """

    status = STATUS_DIVERGED

    def __init__(self, time: float, loop: int, state: int, value: float, bound: float,
                 name: str = "", *, function: str = "", at: float = math.nan):
        self.value, self.bound, self.function, self.at = value, bound, function, at
        if function:
            # f+g: a loop without delay, whose g the run evaluates with its f.
            named = " + ".join(f"{part}_{loop + 1}" for part in function.split("+"))
            what = f"the plant's {named} at t = {at:.6g} s"
        else:
            what = f"state {name} (x[{state}])" if state >= 0 else "control u"
        # A NaN or inf did not cross the bound: the plant or the law produced it.
        how = f"(bound {bound:g})" if math.isfinite(value) else "(not finite)"
        super().__init__(
            f"simulation diverged at t = {time:.4f} s: loop {loop + 1}, {what} = "
            f"{value:.4g} {how}", time=time, loop=loop, state=state)


class DelayLookupFailed(SimulationFailed, DelayTooShort):
    """A delayed state fell outside the stored history during the run.

    Also a :class:`DelayTooShort` (the run-time form of a delay too short for the grid), so
    code that caught that error around :func:`~fvsafc.simulation.simulator.simulate` still does.
    """

    status = STATUS_DELAY_LOOKUP_FAILED

    def __init__(self, time: float, loop: int, query: float, step: int):
        self.query, self.step = query, step
        super().__init__(
            f"delay lookup failed at t = {time:.4f} s: loop {loop + 1}, delayed state "
            f"x(t - tau_{loop + 1}(t)) queried at {query:.6g} s is outside the stored history "
            f"(control step {step})", time=time, loop=loop)


#: ``fail[3]`` codes of the compiled loop's ``CULPRIT_F`` and ``CULPRIT_G``.
PLANT_CULPRITS = {-2: "f", -3: "g"}


def loop_failure(code: int, fail: np.ndarray, fail_value: np.ndarray, *, dt: float,
                 bound: float, state_names: tuple[str, ...],
                 delay_free=()) -> SimulationFailed | None:
    """The exception matching the compiled loop's return code and failure record.

    Parameters
    ----------
    code : int
        Return code of ``run`` (0 ok, 1 diverged, 2 delay lookup failed).
    fail : ndarray of int, shape (4,)
        ``[code, step, loop, state or half-step index]`` written by the loop; the state index
        is -1 for the control, -2 or -3 for the plant's f_i or g_i when the loop traced a
        non-finite state back to it.
    fail_value : ndarray of float, shape (2,)
        Divergence: the offending value (and the stage time of an f_i or g_i). Delay lookup:
        the query time and the stage time.
    dt : float
        Control period.
    bound : float
        The divergence bound.
    state_names : tuple of str
        Names of the state components.
    delay_free : sequence of bool, optional
        The loops without delay: the run evaluates their g with their f (the sampled-data
        form), so a non-finite f of such a loop is named ``f+g``.

    Returns
    -------
    SimulationFailed or None
        None for code 0.
    """
    code = int(code)
    if code == 0:
        return None
    step, loop, m = int(fail[1]), int(fail[2]), int(fail[3])
    if code == 1:
        if m in PLANT_CULPRITS:
            function = PLANT_CULPRITS[m]
            if function == "f" and loop < len(delay_free) and delay_free[loop]:
                function = "f+g"
            return SimulationDiverged(step * dt, loop, -1, float(fail_value[0]), bound,
                                      function=function, at=float(fail_value[1]))
        if m < 0:
            return SimulationDiverged(step * dt, loop, -1, float(fail_value[0]), bound)
        return SimulationDiverged(step * dt, loop, m, float(fail_value[0]), bound,
                                  state_names[m])
    if code == 2:
        return DelayLookupFailed(float(fail_value[1]), loop, float(fail_value[0]), step)
    raise RuntimeError(f"the compiled loop returned the unknown code {code}")


def ok_message(t_final: float) -> str:
    """Message of a run that reached its end.

    Parameters
    ----------
    t_final : float
        Length of the run (s).

    Returns
    -------
    str
    """
    return f"the run reached t_final = {t_final:g} s"


@dataclass
class SimResult:
    """One closed-loop run. Arrays are sampled at the control instants ``t`` (n,).

    A run that reached ``t_final`` has ``n = n_steps`` samples and its :class:`Metrics`. A
    failed run (``success`` False) holds the samples computed before the failure, never filler
    values: ``n`` is the number of control instants whose state and control were computed
    (after a divergence of the state at ``t_k``, the samples up to ``t_{k-1}``; after a
    non-finite control at ``t_k``, those before ``t_k``; after a failed delay lookup during the
    step from ``t_k``, those up to ``t_k``). Its ``x_final`` is the last state the loop
    computed (for a divergence, the state beyond the bound), ``metrics`` and ``delta`` are
    None, and ``error`` is the exception that ``throw=True`` raises.

    Attributes
    ----------
    t : ndarray (n,)
    x : ndarray (n, n_x)
        State ``[q1, q1', q2, q2', ...]``.
    xd : ndarray (n, n_loops)
        References.
    e, edot, s, u, eps, fhat, ghat, v_norm : ndarray (n, n_loops)
        Tracking error and rate, surface (2), control (15), approximation error (9), estimates
        and the norm of each loop's weights (adaptive law (14)).
    x_final : ndarray (n_x,)
    metrics : Metrics or None
    delta : ndarray (n_loops,) or None
        Boundary layer used for the reaching time
        (:func:`fvsafc.simulation.metrics.reaching_layer`).
    status : str
        ``"ok"`` or a failure of :data:`STATUSES`.
    message : str
        What happened; for a failure it names time, loop and state.
    error : SimulationFailed or None
        The failure as an exception.
    info : dict
        Extra entries of :meth:`as_dict`.
    laws : tuple of LoopLaw
        Each loop's surface and reaching law with their gains
        (:func:`fvsafc.simulation.reaching.loop_law`), for :meth:`as_dict`'s ``reaching``.
    gains : tuple of dict
        Per loop, the numbers that define its controller
        (:func:`fvsafc.simulation.export.controller_gains`); saved with the traces.
    t_final : float or None
        The horizon the run was asked for (None: a result assembled elsewhere, whose end is
        taken from its samples).
    units : tuple of str
        Unit of each loop's output (the plant's ``units``); empty: not stated.
    weights : ndarray (n_loops, 2, N) or None
        The initial weights ``[v1; v2]`` the run started from (given, or drawn from the
        seed): ``v0`` of the C library's ``fvsafc_init``; saved with the traces.
    weights_seed : int or None
        The seed ``weights`` were drawn from (the run's ``weights_seed``, else ``seed``); None
        when they were given.
    """

    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    s: np.ndarray
    u: np.ndarray
    eps: np.ndarray
    fhat: np.ndarray
    ghat: np.ndarray
    v_norm: np.ndarray
    x_final: np.ndarray
    metrics: Metrics | None
    delta: np.ndarray | None
    plant: str
    controllers: tuple[str, ...]
    eps_source: tuple[str, ...]
    seed: int
    dt: float
    substeps: int
    wall_time_s: float
    status: str = STATUS_OK
    message: str = ""
    error: SimulationFailed | None = None
    info: dict = field(default_factory=dict)
    laws: tuple = ()
    gains: tuple[dict, ...] = ()
    t_final: float | None = None
    units: tuple[str, ...] = ()
    weights: np.ndarray | None = None
    weights_seed: int | None = None

    @property
    def tail_start(self) -> float | None:
        """Start of the run's tail, ``t_final / 2``: D of the tail layer is sup |eps| over the
        samples ``t >= t_final / 2``, the ones whose |eps| sized :attr:`delta`.

        Returns
        -------
        float or None
            None without :attr:`t_final`.
        """
        return None if self.t_final is None else 0.5 * self.t_final

    def reaching(self, **kw) -> list[dict]:
        """:func:`fvsafc.simulation.reaching.reaching_report` of this run, its tail at
        :attr:`tail_start` (the samples the simulator sized :attr:`delta` from).

        Parameters
        ----------
        **kw
            Passed on (``floor``, ``curve``).

        Returns
        -------
        list of dict
            One per loop.

        Raises
        ------
        ParameterError
            For a run without samples (one that failed at its first control instant).
        """
        from fvsafc.simulation.reaching import reaching_report

        if len(self.t) == 0:
            raise ParameterError(f"the run holds no samples, so it has no reaching phase "
                                 f"({self.status}: {self.message})")
        kw.setdefault("tail_start", self.tail_start)
        return reaching_report(self.laws, self.t, self.s, self.e, self.edot, self.eps, **kw)

    @property
    def success(self) -> bool:
        """True if the run reached ``t_final``."""
        return self.status == STATUS_OK

    def raise_for_status(self) -> None:
        """Raise :attr:`error` if the run failed (what ``simulate(..., throw=True)`` does).

        Returns
        -------
        None

        Raises
        ------
        SimulationFailed
            The failure (:class:`SimulationDiverged`, :class:`DelayLookupFailed`).
        """
        if self.error is not None:
            raise self.error

    def as_dict(self) -> dict:
        """JSON-ready summary (status, metrics, configuration), without the traces.

        Returns
        -------
        dict
            The metrics under the keys of :meth:`Metrics.as_dict`, absent for a failed run,
            which has ``failure`` (time, 1-based loop, state index) instead. With the loops'
            laws known, ``reaching``: one object per loop of
            :func:`fvsafc.simulation.reaching.reaching_report` (entry time, N-time against the
            corrected Lemma 1 bound, the self-consistent and the tail-based layers), with
            ``None`` for a time never reached or a bound that does not exist.
        """
        out = {"plant": self.plant, "controllers": list(self.controllers),
               "eps_source": list(self.eps_source), "seed": self.seed,
               "weights_seed": self.weights_seed, "units": list(self.units), "dt": self.dt,
               "substeps": self.substeps, "diverged": self.status == STATUS_DIVERGED,
               "success": self.success, "status": self.status, "message": self.message,
               "wall_time_s": self.wall_time_s}
        if self.metrics is not None:
            out["delta"] = self.delta.tolist()
            out.update(self.metrics.as_dict())
            if self.laws:
                from fvsafc.common.jsonsafe import json_safe

                out["reaching"] = json_safe(self.reaching(floor=self.metrics.band))
        if self.error is not None:
            out["failure"] = {"time": self.error.time, "loop": self.error.loop + 1,
                              "state": self.error.state}
            if getattr(self.error, "function", ""):
                # The plant's f or g that produced the non-finite state, and when.
                out["failure"].update(function=self.error.function, at=self.error.at)
        out.update(self.info)
        return out

    def to_timeresponse(self, *, unit: str | None = None):
        """The run as python-control's :class:`control.TimeResponseData`, (n, n_times) layout.

        Parameters
        ----------
        unit : str, optional
            Unit of the outputs ``q_i``.

        Returns
        -------
        control.TimeResponseData
            States ``x1, x1dot, ...``, inputs ``u1, ...`` (15), outputs the positions and every
            other trace, all labelled (:func:`fvsafc.simulation.export.to_timeresponse`);
            ``.to_pandas()`` and ``control.time_response_plot`` work on it.
        """
        from fvsafc.simulation.export import to_timeresponse

        return to_timeresponse(self, unit=unit)

    def to_pandas(self, *, unit: str | None = None):
        """Every trace as a :class:`pandas.DataFrame` indexed by time.

        Parameters
        ----------
        unit : str, optional
            Unit of the outputs ``q_i``.

        Returns
        -------
        pandas.DataFrame
            Columns of :func:`fvsafc.simulation.export.signal_table`; units and the run's
            metadata in ``df.attrs``.
        """
        from fvsafc.simulation.export import to_pandas

        return to_pandas(self, unit=unit)

    def save(self, path, *, unit: str | None = None, harness: dict | None = None):
        """Write every trace with units and metadata; the format follows the suffix.

        Parameters
        ----------
        path : str or path-like
            ``.csv``, ``.npz``, ``.mat`` or ``.parquet`` (with pyarrow); written atomically.
        unit : str, optional
            Unit of the outputs ``q_i``.
        harness : dict of str to ndarray, optional
            The C library's inputs at every step
            (:func:`fvsafc.deploy.closed_loop.harness_inputs`), saved beside the traces.

        Returns
        -------
        Path
            The destination (:func:`fvsafc.simulation.export.save_result`).
        """
        from fvsafc.simulation.export import save_result

        return save_result(self, path, unit=unit, harness=harness)

    def plot(self, panel: str = "tracking", *, band: float | Sequence[float] | None = None,
             loop_names=None, unit: str | None = None):
        """One figure of the run, without writing a file (Jupyter shows it inline).

        Parameters
        ----------
        panel : {"tracking", "error", "surface", "control"}
            The figure of :func:`fvsafc.simulation.plots.plot_run`.
        band : float or sequence of float, optional
            Band drawn on the error and surface panels (shared, or one per loop); by default
            the run's own settle band
            (:func:`fvsafc.simulation.plots.run_band`).
        loop_names : sequence of str, optional
            Panel labels (default ``loop 1``, ...).
        unit : str, optional
            Unit of the outputs.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from fvsafc.simulation.plots import run_figure

        return run_figure(self, panel, band=band, loop_names=loop_names, unit=unit)


@add_metric_attributes("values")
@dataclass
class BatchResult:
    """Metrics of many runs (no traces). Arrays have a leading case axis of length B.

    Each metric of :data:`fvsafc.simulation.metrics.METRICS` is an attribute of shape
    (B, n_loops) (``res.rms``, ``res.settle_e``, ``res.reach_time``, ...), NaN for a case that
    failed (a run stopped mid-way has no metrics).

    Attributes
    ----------
    values : dict
        Metric name -> ndarray (B, n_loops).
    status : ndarray of str, shape (B,)
        ``"ok"`` or the failure of each case (:data:`STATUSES`).
    message : ndarray of str, shape (B,)
        As :attr:`SimResult.message`, per case.
    fail_step : ndarray of int, shape (B,)
        Control step at which the loop stopped, -1 if it did not.
    band : float or tuple of float
        Band of the settle and entry times, shared or one per loop.
    wall_time_s : float
        Time in the compiled loops.
    """

    values: dict[str, np.ndarray]
    status: np.ndarray
    message: np.ndarray
    fail_step: np.ndarray
    band: float | tuple[float, ...]
    wall_time_s: float

    @property
    def success(self) -> np.ndarray:
        """(B,) bool: the case reached ``t_final``."""
        return self.status == STATUS_OK

    @property
    def diverged(self) -> np.ndarray:
        """(B,) bool: the case diverged (other failures are not divergence)."""
        return self.status == STATUS_DIVERGED

    @property
    def n_cases(self) -> int:
        """Number of cases B."""
        return int(self.status.shape[0])

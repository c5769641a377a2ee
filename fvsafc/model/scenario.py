"""What a scenario adds to a plant (1): a time variation of its coefficients and noise on d.

:class:`CoefficientVariation` is the ``varying`` scenario of Fig. 3 (every coefficient times
``1 + a r(t)``, ``r`` filtered white noise); :class:`DisturbanceNoise` the uniform noise of
Example 2 on d. Both are drawn per scenario seed into per-step tables, which the simulator
holds over each control period. :class:`fvsafc.model.plant.Plant` carries them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvsafc.common.checks import real_number
from fvsafc.common.errors import ParameterError

__all__ = ["CoefficientVariation", "DisturbanceNoise"]


#: Longest run whose coefficient noise a file check draws (:meth:`CoefficientVariation.problem`):
#: 8 MB of samples per probe.
PROBE_STEPS = 1_000_000


@dataclass(frozen=True)
class CoefficientVariation:
    """Time variation of every plant coefficient (the ``varying`` scenario of Fig. 3).

    ``theta_j(t) = theta_j (1 + amplitude r_j(t))`` where ``r_j`` is uniform white noise on
    [-1, 1] at the control period, passed through a low-pass Butterworth filter (``order``,
    ``cutoff_hz``) and rescaled to peak magnitude 1, so the variation spans exactly
    +-``amplitude`` (the paper's +-50 %). Seeded per run.
    """

    amplitude: float = 0.5
    cutoff_hz: float = 1.0
    order: int = 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", real_number("amplitude", self.amplitude))
        object.__setattr__(self, "cutoff_hz", real_number("cutoff_hz", self.cutoff_hz))
        if not 0 <= self.amplitude < 1:
            raise ParameterError(f"amplitude must lie in [0, 1), got {self.amplitude}")
        if not self.cutoff_hz > 0:
            raise ParameterError(f"cutoff_hz must be > 0, got {self.cutoff_hz}")
        if not (isinstance(self.order, int) and not isinstance(self.order, bool)
                and self.order >= 1):
            raise ParameterError(f"order must be a positive integer, got {self.order}")

    def describe(self) -> str:
        """The variation in words, as the reports and ``fvsafc validate`` state it.

        Returns
        -------
        str
        """
        return (f"every coefficient times 1 + {self.amplitude:g} r(t), r(t) uniform noise "
                f"low-pass filtered (order {self.order}, cut-off {self.cutoff_hz:g} Hz) to "
                "peak 1, drawn per scenario seed")

    def table(self, nominal: np.ndarray, n_steps: int, dt: float,
              rng: np.random.Generator) -> np.ndarray:
        """Coefficient values at each control step, shape (n_steps, len(nominal)).

        Parameters
        ----------
        nominal : array_like, shape (n_coefficients,)
            Nominal values ``theta_j`` of the plant's coefficients.
        n_steps : int
            Number of control steps.
        dt : float
            Control period (s); the filter's cutoff must lie below the Nyquist rate
            ``0.5/dt``.
        rng : numpy.random.Generator
            Source of the uniform white noise ``r_j`` (not drawn from if ``nominal`` is empty
            or ``amplitude`` is 0).

        Returns
        -------
        ndarray, shape (n_steps, n_coefficients)
            Row ``k`` holds ``theta_j (1 + amplitude r_j(k dt))``; every row equals
            ``nominal`` if ``amplitude`` is 0.

        Raises
        ------
        ParameterError
            If ``cutoff_hz`` is not below the Nyquist rate, the filter cannot be designed at
            this order, or its output over the run is 0 or not finite (it underflows).
        """
        from scipy import signal

        nominal = np.asarray(nominal, dtype=float)
        if nominal.size == 0 or self.amplitude == 0:
            return np.tile(nominal, (n_steps, 1))
        sos = self._filter(dt)
        white = rng.uniform(-1.0, 1.0, size=(n_steps, nominal.size))
        low = signal.sosfilt(sos, white, axis=0)
        peak = np.max(np.abs(low), axis=0, keepdims=True)
        if not (np.all(np.isfinite(peak)) and np.all(peak > 0)):
            raise ParameterError(self._degenerate(n_steps, dt))
        low /= peak
        return nominal * (1.0 + self.amplitude * low)

    def _filter(self, dt: float) -> np.ndarray:
        """The Butterworth filter's second-order sections at the control period ``dt``.

        Raises
        ------
        ParameterError
            If ``cutoff_hz`` is not below the Nyquist rate, or the filter of this order
            cannot be designed in double precision (non-finite sections).
        """
        from scipy import signal

        nyquist = 0.5 / dt
        if self.cutoff_hz >= nyquist:
            raise ParameterError(f"cutoff_hz must be below the Nyquist rate 0.5/dt = "
                                 f"{nyquist:g} Hz of the control period dt = {dt:g} s, "
                                 f"got {self.cutoff_hz:g}")
        with np.errstate(all="ignore"):
            try:
                sos = signal.butter(self.order, self.cutoff_hz / nyquist, output="sos")
            except (OverflowError, ValueError, FloatingPointError, ZeroDivisionError):
                sos = None
        if sos is None or not np.all(np.isfinite(sos)):
            order_1 = self.order > 1 and _first_order(self)._designs(dt)
            raise ParameterError(self._refusal("the Butterworth filter of the coefficient "
                                               "variation cannot be designed in double "
                                               "precision", order_1))
        return sos

    def _designs(self, dt: float) -> bool:
        try:
            self._filter(dt)
        except ParameterError:
            return False
        return True

    def _degenerate(self, n_steps: int, dt: float) -> str:
        order_1 = (self.order > 1
                   and _first_order(self).problem(n_steps, dt) is None)
        return self._refusal(f"the filtered noise of the coefficient variation is 0 or not "
                             f"finite over the run's {n_steps} control periods of {dt:g} s "
                             "(the filter's output underflows)", order_1)

    def _refusal(self, reason: str, lower_order_works: bool) -> str:
        # The key to change: the order if a first-order filter at this cut-off works, else
        # the cut-off (no order would do; "lower the order" of order 1 was no advice).
        if lower_order_works:
            return f"order {self.order} at cut-off {self.cutoff_hz:g} Hz: {reason}; lower the order"
        return f"cutoff_hz {self.cutoff_hz:g} Hz, at any order: {reason}; raise the cut-off"

    def problem(self, n_steps: int, dt: float) -> str | None:
        """Why :meth:`table` would refuse this variation on a run of ``n_steps`` periods of
        ``dt``, or None: the check a file makes when it is read, with a probe of the noise.

        The noise is probed only on a run of at most :data:`PROBE_STEPS` periods: a file is
        read before the run's memory is checked, and a probe of a run of ``t_final = 1e9``
        allocated terabytes there. A longer run has its filter's design checked here; whether
        its filtered noise underflows :meth:`table` tells when the run is set up, after its
        memory check.

        Parameters
        ----------
        n_steps : int
            Control steps of the run.
        dt : float
            Control period (s).

        Returns
        -------
        str or None
        """
        if self.amplitude == 0:
            return None
        n_steps = max(int(n_steps), 1)
        try:
            if n_steps > PROBE_STEPS:
                self._filter(dt)
            else:
                self.table(np.ones(1), n_steps, dt, np.random.default_rng(0))
        except ParameterError as exc:
            return str(exc)
        return None


def _first_order(variation: CoefficientVariation) -> CoefficientVariation:
    return CoefficientVariation(variation.amplitude, variation.cutoff_hz, 1)


@dataclass(frozen=True)
class DisturbanceNoise:
    """Uniform noise added to d after ``start`` (Example 2: U[0, 0.5] on (3, 10])."""

    low: float = 0.0
    high: float = 0.5
    start: float = 3.0

    def __post_init__(self) -> None:
        for name in ("low", "high", "start"):
            value = real_number(name, getattr(self, name))
            if not np.isfinite(value):
                # inf bounds overflow the uniform draw; a NaN start would add noise from t = 0
                raise ParameterError(f"{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if not self.high >= self.low:
            raise ParameterError(f"high must be >= low = {self.low}, got {self.high}")

    def describe(self) -> str:
        """The noise in words, as the reports and ``fvsafc validate`` state it.

        Returns
        -------
        str
        """
        return (f"uniform on [{self.low:g}, {self.high:g}] added to each d_i after "
                f"t = {self.start:g} s, drawn per scenario seed")

    def table(self, n_loops: int, n_steps: int, dt: float,
              rng: np.random.Generator) -> np.ndarray:
        """Noise at each control step (held over the step), shape (n_steps, n_loops).

        Parameters
        ----------
        n_loops : int
            Number of loops, one noise column each.
        n_steps : int
            Number of control steps.
        dt : float
            Control period (s); step ``k`` starts at ``k dt``.
        rng : numpy.random.Generator
            Source of the uniform draws on [``low``, ``high``].

        Returns
        -------
        ndarray, shape (n_steps, n_loops)
            Uniform noise, zero on the steps that start at or before ``start``.
        """
        times = np.arange(n_steps) * dt
        noise = rng.uniform(self.low, self.high, size=(n_steps, n_loops))
        noise[times <= self.start] = 0.0
        return noise

"""Gain, phase and delay margins of the linear-SMC baseline in its boundary layer.

Inside ``|s| <= Phi`` the linear SMC is a linear state feedback on the error double integrator
(:mod:`fvsafc.control.surface_design`), so python-control's margins apply.
:func:`delay_margin_check` computes them with and without a delay, both with a Pade
approximant (:func:`control.pade`) and exactly from the frequency response with
``exp(-j w tau)``, for a delay in the feedback path or in the plant as in (1) (see its docstring
for the loops). :func:`linear_robustness` runs every check on an example's loops with the
linear SMC's gains, for the comparison's report.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.errors import ParameterError
from fvsafc.design.linear_checks import _linear_smc_gains, delayed_coupling, linearise_closed_loop
from fvsafc.examples.setup import example_setup
from fvsafc.model.plant import Plant
from fvsafc.model.plant import t as t_sym

__all__ = ["Margins", "DelayMarginCheck", "delay_margin_check", "linear_robustness"]


# ----------------------------------------------------------------------------- margins
@dataclass(frozen=True)
class Margins:
    """Gain margin (absolute ratio), phase margin (deg) and their crossover frequencies (rad/s).

    ``inf`` for a margin whose crossing does not exist (its frequency is then ``None``).

    Attributes
    ----------
    gain_margin : float
        Absolute ratio.
    phase_margin : float
        Degrees.
    phase_crossover, gain_crossover : float or None
        Frequencies (rad/s) of the crossings.
    """

    gain_margin: float
    phase_margin: float
    phase_crossover: float | None
    gain_crossover: float | None

    @classmethod
    def of(cls, loop) -> Margins:
        """Margins of an LTI loop by :func:`control.stability_margins`.

        Parameters
        ----------
        loop : control.LTI
            The open loop ``L``.

        Returns
        -------
        Margins
            ``inf`` where a crossing does not exist.
        """
        gm, pm, _, wpc, wgc, _ = control.stability_margins(loop)
        has_pc = bool(np.isfinite(wpc) and np.isfinite(gm))
        has_gc = bool(np.isfinite(wgc) and np.isfinite(pm))
        return cls(float(gm) if has_pc else math.inf, float(pm) if has_gc else math.inf,
                   float(wpc) if has_pc else None, float(wgc) if has_gc else None)

    def as_dict(self) -> dict:
        """The margins as plain values.

        Returns
        -------
        dict
            ``inf`` written as ``None``.
        """
        none = lambda v: None if v is None or math.isinf(v) else v  # noqa: E731
        return {"gain_margin": none(self.gain_margin), "phase_margin_deg": none(self.phase_margin),
                "phase_crossover": self.phase_crossover, "gain_crossover": self.gain_crossover}


#: Largest phase step (rad) between frequency samples of the exact-delay margins.
_PHASE_STEP = 0.02
#: Cap on the linear part of that grid (points).
_MAX_LINEAR_POINTS = 2_000_000


def _exact_margins(freq: Callable[[np.ndarray], np.ndarray], w_low: float, w_high: float,
                   w_linear: float, tau: float) -> Margins:
    """Margins of a loop given by its frequency response ``freq(w)``, delay included exactly.

    The grid is logarithmic on ``[w_low, w_high]`` and, up to ``w_linear`` (beyond which the
    loops here only lose gain), linear with at most :data:`_PHASE_STEP` of delay phase per
    step; crossings are located by sign changes and refined by linear interpolation. The
    static point ``w = 0`` counts as a phase crossover when ``L(0)`` is real and negative.
    """
    grid = np.geomspace(w_low, w_high, 4000)
    if tau > 0:
        step = max(_PHASE_STEP / tau, w_linear / _MAX_LINEAR_POINTS)
        grid = np.union1d(grid, np.arange(step, w_linear, step))
    L = freq(grid)
    mag = np.abs(L)
    phase = np.unwrap(np.angle(L))
    pm, wgc = math.inf, None
    for k in np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0):
        r = (1.0 - mag[k]) / (mag[k + 1] - mag[k])
        w = grid[k] + r * (grid[k + 1] - grid[k])
        ph = phase[k] + r * (phase[k + 1] - phase[k])
        margin = math.degrees((ph + math.pi + math.pi) % (2 * math.pi) - math.pi)
        if margin < pm:
            pm, wgc = margin, float(w)
    gm, wpc = math.inf, None
    L0 = complex(freq(np.array([0.0]))[0])
    if L0.real < 0 and abs(L0.imag) <= 1e-12 * abs(L0):
        gm, wpc = 1.0 / abs(L0), 0.0
    turns = np.floor((phase + math.pi) / (2 * math.pi))
    for k in np.flatnonzero(np.diff(turns) != 0):
        target = -math.pi + 2 * math.pi * max(turns[k], turns[k + 1])
        r = (target - phase[k]) / (phase[k + 1] - phase[k])
        w = grid[k] + r * (grid[k + 1] - grid[k])
        m = mag[k] + r * (mag[k + 1] - mag[k])
        if m > 0 and 1.0 / m < gm:
            gm, wpc = float(1.0 / m), float(w)
    return Margins(float(gm), float(pm), wpc, wgc)


@dataclass(frozen=True)
class DelayMarginCheck:
    """Result of :func:`delay_margin_check` (see there for the loops).

    Attributes
    ----------
    path : {"feedback", "plant"}
        Where the delay is.
    tau : float
        Delay (s).
    gain : tuple of float
        State-feedback row ``[k1, k2] = [c K/Phi, c + K/Phi]`` of the linear SMC in its layer.
    coupling : tuple of float
        ``(a, b)`` of the plant path (unused for ``feedback``).
    without_delay : Margins
        :func:`control.stability_margins` of the delay-free loop.
    with_delay_pade : Margins
        The same with ``exp(-tau p)`` replaced by :func:`control.pade` of ``pade_order``.
    with_delay : Margins
        From the frequency response with the exact ``exp(-j w tau)`` (no approximation).
    pade_phase_error : float
        ``|phase of the Pade approximant + w tau|`` (deg) at the delay-free gain crossover (or
        phase crossover if none): the Pade margins are trustworthy only while this is small
        (a Pade approximant of order n follows the delay's phase up to ``w tau`` of about n).
    delay_margin : float
        ``PM / w_gc`` of the delay-free loop (s): with a single gain crossover (both loops
        here) the largest delay that keeps the closed loop stable. ``inf`` without a gain
        crossover (``|L| < 1`` everywhere: no delay can destabilise it).
    stable_with_delay : bool
        ``tau < delay_margin`` for the feedback loop; for the plant loop (open-loop stable)
        ``|L| < 1`` everywhere or (GM > 1 and PM > 0) with the exact delay.
    stable_with_delay_pade : bool
        Every closed-loop pole of the Pade-approximated loop in the open left half plane.
    pade_order : int
        Order of the Pade approximant.
    """

    path: str
    tau: float
    gain: tuple[float, float]
    coupling: tuple[float, float]
    without_delay: Margins
    with_delay_pade: Margins
    with_delay: Margins
    pade_phase_error: float
    delay_margin: float
    stable_with_delay: bool
    stable_with_delay_pade: bool
    pade_order: int

    def as_dict(self) -> dict:
        """The check as plain values.

        Returns
        -------
        dict
            The margins as dicts, an infinite delay margin as ``None``.
        """
        return {"path": self.path, "tau": self.tau, "gain": list(self.gain),
                "coupling": list(self.coupling), "without_delay": self.without_delay.as_dict(),
                "with_delay_pade": self.with_delay_pade.as_dict(),
                "with_delay": self.with_delay.as_dict(),
                "pade_phase_error_deg": self.pade_phase_error,
                "delay_margin": None if math.isinf(self.delay_margin) else self.delay_margin,
                "stable_with_delay": self.stable_with_delay,
                "stable_with_delay_pade": self.stable_with_delay_pade,
                "pade_order": self.pade_order}


def delay_margin_check(c: float, K: float, Phi: float, tau: float, *, path: str = "feedback",
                       coupling: tuple[float, float] = (1.0, 0.0), pade_order: int = 6
                       ) -> DelayMarginCheck:
    """Gain and phase margins of the linear SMC in its boundary layer, with and without delay.

    Inside ``|s| <= Phi`` the linear SMC is linear: with ``v = u - xd''``,
    ``v = -c e' - (K/Phi)(e' + c e) = -k1 e - k2 e'``, ``k1 = c K/Phi``, ``k2 = c + K/Phi``,
    acting on the error double integrator ``e'' = v + Delta``. Two loops can be checked
    (``p`` is the Laplace variable):

    ``path="feedback"`` -- the state feedback reaches the plant ``tau`` late,
    ``v(t) = -k1 e(t - tau) - k2 e'(t - tau)``; loop broken at the plant input:
    ``L(p) = (k2 p + k1) exp(-tau p) / p^2``. Without delay the phase is
    ``-180 + atan(k2 w / k1) > -180`` deg (infinite gain margin); ``|L|`` decreases
    monotonically, so the delay leaves the gain crossover ``w_gc`` where it is, the phase
    margin becomes ``PM - w_gc tau`` and the closed loop is stable iff ``tau < PM / w_gc``.
    This is the conservative case of a controller that only sees a delayed state (sampling:
    the zero-order hold acts like ``tau = dt / 2``).

    ``path="plant"`` -- the delay sits in the plant, as in (1): the unknown ``g`` contains a
    delayed own-state term, linearised ``Delta = a e(t - tau) + b e'(t - tau)`` with unknown
    sign; the characteristic equation ``p^2 + k2 p + k1 -+ (a + b p) exp(-tau p) = 0`` is
    ``1 + L = 0`` with ``L(p) = -+(a + b p) exp(-tau p) / (p^2 + k2 p + k1)``. The margins are
    the worse of the two signs; the gain margin is the factor by which the delayed coupling may
    grow before the loop loses stability (a frozen-coefficient reading of a time-varying g,
    not a proof for it).

    Parameters
    ----------
    c, K, Phi : float
        Slope, robust gain and layer width of the linear SMC, all > 0.
    tau : float
        Delay (s), >= 0.
    path : {"feedback", "plant"}
        The loop checked (see above).
    coupling : (a, b)
        Delayed-state gains of the plant path (see :func:`delayed_coupling`).
    pade_order : int
        Order of the Pade approximant :func:`control.pade` of ``exp(-tau p)``.

    Returns
    -------
    DelayMarginCheck
        The margins of the worse sign.
    """
    for name, value in (("c", c), ("K", K), ("Phi", Phi)):
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"{name} must be finite and > 0, got {value}")
    if not (np.isfinite(tau) and tau >= 0):
        raise ParameterError(f"tau must be finite and >= 0, got {tau}")
    if path not in ("feedback", "plant"):
        raise ParameterError(f"path must be 'feedback' or 'plant', got {path!r}")
    if not (isinstance(pade_order, (int, np.integer)) and pade_order >= 1):
        raise ParameterError(f"pade_order must be a positive integer, got {pade_order}")
    lam = K / Phi
    k1, k2 = c * lam, c + lam
    a, b = (float(v) for v in coupling)
    if path == "feedback":
        loops = [control.tf([k2, k1], [1.0, 0.0, 0.0])]
    else:
        if not (np.isfinite(a) and np.isfinite(b)) or (a == 0 and b == 0):
            raise ParameterError("coupling (a, b) must be finite and not both 0, got "
                                 f"({a:g}, {b:g})")
        base = control.tf([b, a], [1.0, k2, k1])
        loops = [base, -base]
    pade = control.tf(*control.pade(tau, int(pade_order))) if tau > 0 else control.tf(1, 1)
    w_ref = max(k2, math.sqrt(k1), abs(b), 1.0)

    def exact(loop):
        num, den = (np.asarray(v[0][0], float) for v in (loop.num, loop.den))

        def freq(w):
            jw = 1j * np.asarray(w, float)
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.polyval(num, jw) / np.polyval(den, jw) * np.exp(-jw * tau)

        return _exact_margins(freq, 1e-4 * w_ref, 1e3 * w_ref, 20.0 * w_ref, tau)

    rows = [(Margins.of(loop), Margins.of(loop * pade), exact(loop)) for loop in loops]
    key = lambda m: (m.gain_margin, m.phase_margin)  # noqa: E731
    without = min((r[0] for r in rows), key=key)
    with_pade = min((r[1] for r in rows), key=key)
    with_exact = min((r[2] for r in rows), key=key)
    w_check = without.gain_crossover or without.phase_crossover or w_ref
    pade_phase = float(np.angle(pade(1j * w_check))) if tau > 0 else 0.0
    # Unwrapped distance between the Pade phase and the exact -w tau.
    err = (pade_phase + w_check * tau + math.pi) % (2 * math.pi) - math.pi
    pade_error = math.degrees(abs(err)) if w_check * tau < math.pi * pade_order else math.inf
    if without.gain_crossover is None:
        dm = math.inf
    else:
        dm = math.radians(without.phase_margin) / without.gain_crossover
    if path == "feedback":
        stable = tau < dm
    else:
        stable = dm == math.inf or (with_exact.gain_margin > 1 and with_exact.phase_margin > 0)
    stable_pade = all(np.all(np.real(control.feedback(loop * pade, 1).poles()) < 0)
                      for loop in loops)
    return DelayMarginCheck(path, float(tau), (k1, k2), (a, b), without, with_pade, with_exact,
                            pade_error, dm, bool(stable), bool(stable_pade), int(pade_order))


def linear_robustness(example: str, gains, *, dt: float = 1e-3, t_final: float = 10.0,
                      plant: Plant | None = None) -> dict:
    """The linear checks of the linear SMC with ``gains`` on ``example``, per loop.

    - ``zoh``: :func:`delay_margin_check` of the feedback path with ``tau = dt/2`` (the
      zero-order hold's equivalent delay at control period ``dt``);
    - ``feedback``: the same with the plant's largest delay ``tau_max`` on ``[0, t_final]``, as
      if the controller only saw the state that late (conservative);
    - ``plant``: the plant path with ``tau_max`` and the delayed coupling of
      :func:`delayed_coupling` (where the delay really is in (1)); ``None`` for a loop whose
      g_i holds no delayed state of its own (a = b = 0: the path has no delay to check) or
      whose coupling is not finite;
    - ``linearisation``: :func:`linearise_closed_loop` at 0, 1, ..., t_final s.

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example.
    gains : mapping or sequence of mappings
        ``c, K, Phi`` for every loop or per loop.
    dt : float
        Control period (s).
    t_final : float
        Horizon (s) over which the largest delay is taken.
    plant : Plant, optional
        Default the example's nominal plant.

    Returns
    -------
    dict
        ``dt``, ``loops`` (one dict per loop) and ``linearisation``.
    """
    setup = example_setup(example)
    plant = plant or setup.plant()
    n = plant.n_loops
    loop_gains = _linear_smc_gains(gains, n)
    grid = np.linspace(0.0, t_final, 2001)
    coupling = delayed_coupling(example, plant=plant)
    loops = []
    for i, (c, K, Phi) in enumerate(loop_gains):
        own = coupling[i]
        tau = np.broadcast_to(exact_lambdify(t_sym, plant.delay(i), "numpy")(grid), grid.shape)
        tau_max = float(np.max(tau))
        loops.append({
            "c": c, "K": K, "Phi": Phi, "lam": K / Phi, "tau_max": tau_max,
            "coupling": coupling[i].tolist(),
            "zoh": delay_margin_check(c, K, Phi, dt / 2).as_dict(),
            "feedback": delay_margin_check(c, K, Phi, tau_max).as_dict(),
            # No delayed state of loop i in g_i (only other loops'): its own path has no delay;
            # a coupling not finite along the reference has no linear check either.
            "plant": (delay_margin_check(c, K, Phi, tau_max, path="plant",
                                         coupling=tuple(own)).as_dict()
                      if np.any(own) and np.all(np.isfinite(own)) else None)})
    lin = linearise_closed_loop(example, [dict(c=c, K=K, Phi=Phi) for c, K, Phi in loop_gains],
                                times=tuple(np.arange(0.0, t_final + 1e-9, 1.0)), plant=plant)
    return {"dt": dt, "loops": loops,
            "linearisation": {"max_real_part": lin.max_real_part,
                              "design_poles": lin.design_poles.tolist()}}

"""Settling times of Lemma 1 (16)-(20) and of the reaching law (30)-(32), simulated and checked
against the exact bound of :mod:`fvsafc.theory.bounds`.

:func:`simulate_power_decay` integrates ``x' = -c1 x^p1 - c2 x^p2`` to its finite-time arrival
at 0; Lemma 1's scalar system (:func:`simulate_settling`) and the pure reaching law
(:func:`simulate_reaching`) are two readings of it. The checks assert the corrected Lemma 1
(the settling time is ``T(V0) = int_0^V0 dV/(beta1 V^a + beta2 V^b)``, attained by the scalar
system and never exceeded by a dominated one) and the corrected (31)-(32);
:func:`refute_lemma1_paper` searches and shrinks a case that settles later than the paper's
(20), which is the integral from V0 to infinity instead (docs/errata.md).
"""

from __future__ import annotations

import time

import numpy as np

from fvsafc.audit.strategies import CheckResult, Violation, fmt_num, lemma1_cases, search
from fvsafc.theory import bounds

__all__ = ["simulate_power_decay", "simulate_settling", "simulate_reaching",
           "check_lemma1_exact", "check_lemma1_dominated", "refute_lemma1_paper",
           "check_pure_reaching"]


def simulate_power_decay(x0: float, c1: float, c2: float, p1: float, p2: float, *,
                         gamma: float = 0.0) -> float:
    """Time for ``x' = -c1 x^p1 - c2 x^p2 - gamma x`` (p1 > p2, 0 < p2 < 1) to reach x = 0.

    Simulated (DOP853, rtol 1e-13) in ``y = x^(1-p2)``, where the system reads
    ``y' = -(1-p2)(c1 y^((p1-p2)/(1-p2)) + c2 + gamma y)``: smooth, and the finite-time
    arrival at x = 0 is the event y = 0. Scaled to w = y/y0 and tau = t/t_c with
    ``t_c = y0/((1-p2) c2)`` (the arrival time under c2 alone), so w' = -(1 + ...) <= -1 and
    the arrival lies in tau <= 1 whatever the size of x0.

    Parameters
    ----------
    x0 : float
        Initial value, >= 0.
    c1, c2 : float
        Coefficients, > 0.
    p1, p2 : float
        Exponents, p1 > p2, 0 < p2 < 1.
    gamma : float
        Extra linear dissipation, >= 0.

    Returns
    -------
    float
        The arrival time (0 for x0 = 0).

    Raises
    ------
    RuntimeError
        If the integration ends before the arrival.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    if x0 == 0:
        return 0.0
    b = p2
    kappa = (p1 - b) / (1.0 - b)
    y0 = x0 ** (1.0 - b)
    t_c = y0 / ((1.0 - b) * c2)
    fast = c1 / c2 * y0 ** kappa          # size of the c1 term relative to c2 at t = 0
    slow = gamma / c2 * y0

    def rhs(_, w):
        ww = max(w[0], 0.0)
        return [-(1.0 + fast * ww ** kappa + slow * ww)]

    def hit(_, w):
        return w[0]

    hit.terminal, hit.direction = True, -1
    first = 1e-6 / (1.0 + fast + slow)    # a millionth of the initial time scale
    with np.errstate(under="ignore"):  # scipy's step control probes nextafter(0)
        sol = solve_ivp(rhs, (0.0, 1.01), [1.0], method="DOP853", rtol=1e-13, atol=1e-16,
                        events=hit, first_step=first, dense_output=True)
    if not sol.t_events[0].size:
        raise RuntimeError(f"no arrival at 0 (x0 = {fmt_num(x0, 6)}): {sol.message}")
    # scipy locates events to an absolute 1e-15 in tau; refine to a relative 1e-14 on the
    # dense output of the last step (w > 0 at its start, < 0 past the event within it).
    t_ev = float(sol.t_events[0][0])
    t_lo = float(sol.t[-2]) if sol.t.size > 1 else 0.0
    t_hi = t_ev + (t_ev - t_lo)
    if float(sol.sol(t_hi)[0]) < 0 < float(sol.sol(t_lo)[0]):
        t_ev = brentq(lambda tt: float(sol.sol(tt)[0]), t_lo, t_hi, xtol=1e-300, rtol=1e-14,
                      maxiter=400)
    return t_ev * t_c


def simulate_settling(V0: float, beta1: float, beta2: float, a: float, b: float, *,
                      gamma: float = 0.0) -> float:
    """Simulated settling time of Lemma 1's scalar system ``V' = -beta1 V^a - beta2 V^b`` (16).

    Parameters
    ----------
    V0 : float
        V(0) >= 0.
    beta1, beta2 : float
        > 0.
    a, b : float
        a > 1 > b > 0.
    gamma : float
        Extra dissipation ``-gamma V`` (a dominated system), >= 0.

    Returns
    -------
    float
        Time to V = 0.
    """
    return simulate_power_decay(V0, beta1, beta2, a, b, gamma=gamma)


def simulate_reaching(s0: float, k1: float, k2: float, omega1: float, omega2: float) -> float:
    """Simulated time for the pure reaching law ``s' = -k1 sig(s)^w1 - k2 sig(s)^w2`` to s = 0.

    Parameters
    ----------
    s0 : float
        s(0).
    k1, k2 : float
        Reaching gains of (15), > 0.
    omega1, omega2 : float
        1 < omega1, 0 < omega2 < 1.

    Returns
    -------
    float
        The reaching time (30)-(32) of the pure law.
    """
    return simulate_power_decay(abs(s0), k1, k2, omega1, omega2)


def check_lemma1_exact(case) -> dict:
    """Corrected Lemma 1: the simulated settling time equals T(V0) to 1e-6 and never exceeds it.

    Parameters
    ----------
    case : tuple
        ``(V0, beta1, beta2, a, b)`` of :func:`~fvsafc.audit.strategies.lemma1_cases`.

    Returns
    -------
    dict
        ``{"rel. error": ...}``.

    Raises
    ------
    Violation
        If the relative error exceeds 1e-6 or the simulation settles later than T.
    """
    V0, b1, b2, a, b = case
    T_sim = simulate_settling(V0, b1, b2, a, b)
    T = bounds.settling_time(V0, b1, b2, a, b)
    err = abs(T_sim - T) / T if T > 0 else abs(T_sim)
    if not err <= 1e-6:
        raise Violation(f"simulated {fmt_num(T_sim, 12)} vs T = {fmt_num(T, 12)} "
                        f"(rel. {err:.2e})", T_sim=T_sim, T=T)
    if not T_sim <= T * (1 + 1e-9):
        raise Violation(f"simulated {fmt_num(T_sim, 12)} exceeds T = {fmt_num(T, 12)}",
                        T_sim=T_sim, T=T)
    return {"rel. error": err}


def check_lemma1_dominated(case) -> dict:
    """Lemma 1 as an inequality: V' <= -beta1 V^a - beta2 V^b (extra -gamma V) settles by T.

    Parameters
    ----------
    case : tuple
        ``((V0, beta1, beta2, a, b), gamma)`` of
        :func:`~fvsafc.audit.strategies.dominated_cases`.

    Returns
    -------
    dict
        ``{"T_sim/T": ...}``.

    Raises
    ------
    Violation
        If the dominated system settles later than T(V0).
    """
    (V0, b1, b2, a, b), gamma = case
    T_sim = simulate_settling(V0, b1, b2, a, b, gamma=gamma)
    T = bounds.settling_time(V0, b1, b2, a, b)
    if not T_sim <= T * (1 + 1e-9):
        raise Violation(f"settles at {fmt_num(T_sim, 12)} > T = {fmt_num(T, 12)} with gamma = "
                        f"{fmt_num(gamma, 6)}")
    return {"T_sim/T": T_sim / T if T > 0 else 0.0}


def refute_lemma1_paper(n: int = 500) -> CheckResult:
    """Search (and shrink) a case where the scalar system settles later than the paper's (20).

    Parameters
    ----------
    n : int
        Search budget.

    Returns
    -------
    CheckResult
        ``holds`` False with the shrunk counterexample (simulated time, exact T, the paper's P,
        the crossover V0* and T_inf), or True if none was found.
    """
    start = time.perf_counter()

    def beats_paper(case):
        V0, b1, b2, a, b = case
        return simulate_settling(V0, b1, b2, a, b) > bounds.settling_time_paper(
            V0, b1, b2, a, b) * (1 + 1e-6)

    found, calls = search(lemma1_cases(), beats_paper, n=n)
    name = "the paper's (17)/(20) bounds the settling time of V' = -beta1 V^a - beta2 V^b"
    if found is None:
        return CheckResult(name, True, calls, f"no counterexample in {calls} examples", {},
                           None, time.perf_counter() - start)
    V0, b1, b2, a, b = found
    T_sim = simulate_settling(*found)
    T = bounds.settling_time(*found)
    P = bounds.settling_time_paper(*found)
    Vstar = bounds.crossover_V0(b1, b2, a, b)
    Tinf = bounds.fixed_time_bound(b1, b2, a, b)
    ce = {"V0": V0, "beta1": b1, "beta2": b2, "a": a, "b": b, "simulated": T_sim,
          "exact_T": T, "paper_P": P, "crossover_V0": Vstar, "fixed_time_T_inf": Tinf}
    return CheckResult(
        name, False, calls,
        f"refuted: V0 = {fmt_num(V0, 6)}, beta1 = {fmt_num(b1, 6)}, beta2 = {fmt_num(b2, 6)}, "
        f"a = {fmt_num(a, 6)}, b = {fmt_num(b, 6)} settles at {fmt_num(T_sim, 6)} s > paper's "
        f"{fmt_num(P, 6)} s (shrunk after {calls} examples; V0 > V0* = {fmt_num(Vstar, 4)})",
        ce, ce, time.perf_counter() - start)


def check_pure_reaching(case) -> dict:
    """(31)-(32) corrected: the simulated reaching time equals the exact bound to 1e-6.

    Also asserts that Lemma 1's T with the betas of (31) (read with the exponent
    2^((1+omega)/2)) is the same reaching time.

    Parameters
    ----------
    case : tuple
        ``(s0, k1, k2, omega1, omega2)`` of :func:`~fvsafc.audit.strategies.reaching_cases`.

    Returns
    -------
    dict
        ``{"rel. error": ...}``.

    Raises
    ------
    Violation
        If the simulation misses the bound or Lemma 1's form disagrees with it.
    """
    s0, k1, k2, w1, w2 = case
    t_sim = simulate_reaching(s0, k1, k2, w1, w2)
    t_r = bounds.reaching_time(s0, k1, k2, w1, w2)
    err = abs(t_sim - t_r) / t_r if t_r > 0 else abs(t_sim)
    if not err <= 1e-6:
        raise Violation(f"simulated {fmt_num(t_sim, 12)} vs bound {fmt_num(t_r, 12)} "
                        f"(rel. {err:.2e})")
    V0 = 0.5 * s0 * s0
    if V0 < 1e-290:  # s0^2 / 2 leaves the normal float64 range: Lemma 1's form cannot be used
        return {"rel. error": err}
    T = bounds.settling_time(V0, *bounds.reaching_betas(k1, k2, w1, w2))
    if t_r > 0 and not abs(T - t_r) <= 1e-9 * t_r:
        raise Violation(f"Lemma 1 with (31) gives {fmt_num(T, 12)}, reaching_time "
                        f"{fmt_num(t_r, 12)}")
    return {"rel. error": err}

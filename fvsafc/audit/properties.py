"""The values behind the analytic claims on control law (15), closed loop (22), Remark 1 and
Lemma 2, and the checks that assert them on sampled examples.

Value helpers compute both sides of a claimed inequality (for tests to assert); the ``check_*``
functions take one example of a strategy of :mod:`fvsafc.audit.strategies`, raise
:class:`~fvsafc.audit.strategies.Violation` when the claim fails on it and return the numbers
whose worst case :func:`~fvsafc.audit.strategies.run_property` keeps.

- (15), (22): :func:`law_value`, :func:`closed_loop_sdot`, :func:`input_gain`, all compiled or
  lambdified from the symbolic derivation, never retyped;
- Remark 2: :func:`check_nonsingular`, the Hoelder modulus (:func:`holder_exponent`,
  :func:`holder_constant`, :func:`holder_sides`, :func:`check_holder`) and two contrasts found
  by search (:func:`find_terminal_singularity`, :func:`find_mu2_singularity`);
- Lemma 2 (21): :func:`lemma2_sides`, :func:`check_lemma2`;
- Remark 1 (27): :func:`adaptive_jacobian_27`, :func:`adaptive_jacobian_fd`,
  :func:`check_jacobian`.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence

import sympy as sp
from hypothesis import strategies as st

from fvsafc.audit.strategies import CheckResult, Violation, finite_floats, fmt_num, search
from fvsafc.derive import symbolic

__all__ = ["law_value", "terminal_law_value", "closed_loop_sdot", "input_gain",
           "check_nonsingular", "holder_exponent", "holder_constant", "holder_sides",
           "check_holder", "find_terminal_singularity", "find_mu2_singularity", "lemma2_sides",
           "check_lemma2", "adaptive_jacobian_27", "adaptive_jacobian_fd", "check_jacobian"]


# ============================================================================= (15), (22)
def law_value(g: Sequence[float], e: float, edot: float, s: float, fhat: float = 0.0,
              ghat: float = 0.0, xdd: float = 0.0) -> float:
    """Control law (15), compiled from the symbolic derivation (:mod:`fvsafc.control.laws`).

    Parameters
    ----------
    g : sequence of 8 floats
        ``(sigma1, sigma2, mu1, mu2, k1, k2, omega1, omega2)``.
    e, edot, s : float
        Tracking error, its rate and surface (2).
    fhat, ghat, xdd : float
        Fuzzy estimates (10) and the reference acceleration.

    Returns
    -------
    float
        u of (15).
    """
    from fvsafc.control.laws import law_function

    return float(law_function("fast_terminal", "two_power")(
        float(e), float(edot), float(s), float(fhat), float(ghat), float(xdd), *map(float, g)))


@functools.cache
def _terminal_law():
    der = symbolic.derive_control_law("terminal", "two_power")
    args = (symbolic.e, symbolic.edot, symbolic.s, symbolic.beta, symbolic.gamma_tsm)
    expr = der.u.subs({symbolic.fhat: 0, symbolic.ghat: 0, symbolic.xdd: 0,
                       symbolic.k1: 1, symbolic.k2: 1, symbolic.omega1: 2,
                       symbolic.omega2: sp.Rational(1, 2)})
    return sp.lambdify(args, expr, modules="mpmath")


def terminal_law_value(e: float, edot: float, *, beta: float = 1.0, gamma: float = 0.5) -> float:
    """The classic terminal sliding-mode law for s = e' + beta sig(e)^gamma (Remark 2 contrast).

    Derived by :func:`fvsafc.derive.symbolic.derive_control_law` (surface ``terminal``) with
    fhat = ghat = xdd = 0, k1 = k2 = 1, omega = (2, 1/2); evaluated in mpmath (no overflow).
    It contains ``-beta gamma |e|^(gamma-1) e'``: a negative power of |e|, infinite on e = 0
    with e' != 0 (and undefined, NaN, at e = e' = 0).

    Parameters
    ----------
    e, edot : float
        Tracking error and its rate.
    beta, gamma : float
        Surface gain and exponent, 0 < gamma < 1.

    Returns
    -------
    float
        u; inf on e = 0 with e' != 0, NaN at e = e' = 0.
    """
    import mpmath

    if e == 0:
        return math.inf if edot != 0 else math.nan
    s = edot + beta * math.copysign(abs(e) ** gamma, e)
    with mpmath.workdps(30):
        return float(_terminal_law()(mpmath.mpf(e), mpmath.mpf(edot), mpmath.mpf(s), beta, gamma))


@functools.cache
def _closed_loop_fn():
    der = symbolic.derive_control_law("fast_terminal", "two_power")
    delta = sp.Symbol("Delta", real=True)
    expr = der.closed_loop.subs(symbolic.f, delta + symbolic.fhat + symbolic.ghat).subs(
        {symbolic.g: 0, symbolic.d: 0})
    args = (symbolic.e, symbolic.edot, symbolic.s, delta) + der.params
    return sp.lambdify(args, sp.expand(expr), modules="math")


def closed_loop_sdot(g: Sequence[float], e: float, edot: float, s: float, Delta: float) -> float:
    """s' of closed loop (22) as derived symbolically.

    Parameters
    ----------
    g : sequence of 8 floats
        Gains of (15), as in :func:`law_value`.
    e, edot, s : float
        State of the loop.
    Delta : float
        Estimation error f + g + d - fhat - ghat (= -eps of (9)).

    Returns
    -------
    float
        ``s' = -N (k1 sig(s)^omega1 + k2 sig(s)^omega2 - Delta)``.
    """
    return float(_closed_loop_fn()(e, edot, s, Delta, *g))


@functools.lru_cache(maxsize=1)
def _input_gain_fn():
    gain = symbolic.derive_control_law("fast_terminal", "two_power").input_gain
    return sp.lambdify((symbolic.edot, symbolic.sigma2, symbolic.mu2), gain, "numpy")


def input_gain(edot, sigma2: float, mu2: float):
    """The input gain N = ds'/de'' of surface (2) that multiplies the reaching law in (22).

    Derived in :mod:`fvsafc.derive.symbolic` (``mu2 sigma2 |e'|^(mu2-1)``), evaluated by numpy.

    Parameters
    ----------
    edot : float or ndarray
        e' (any shape).
    sigma2, mu2 : float
        Gains of surface (2).

    Returns
    -------
    float or ndarray
        N, of the shape of ``edot``; 0 where e' = 0.
    """
    return _input_gain_fn()(edot, sigma2, mu2)


def check_nonsingular(case) -> dict:
    """Remark 2: u of (15) is finite at every finite state (e, e', s = 0 included).

    Parameters
    ----------
    case : tuple
        ``(gains, (e, edot, s, fhat, ghat, xdd))`` of :func:`~fvsafc.audit.strategies.law_cases`.

    Returns
    -------
    dict
        ``{"|u|": ...}``.

    Raises
    ------
    Violation
        If u is not finite.
    """
    g, z = case
    u = law_value(g, *z)
    if not math.isfinite(u):
        raise Violation(f"u = {u} at (e, e', s, fhat, ghat, xdd) = {z}", u=u)
    return {"|u|": abs(u)}


# ============================================================================= Remark 2
def holder_exponent(g: Sequence[float]) -> float:
    """Hoelder exponent of (15) on bounded sets: r = min(1, mu1 - 1, 2 - mu2, omega2) (Remark 2).

    The smallest power in (15): |e|^(mu1-1), sig(e')^(2-mu2) and sig(s)^omega2 (sig(s)^omega1
    with omega1 > 1 is locally Lipschitz).

    Parameters
    ----------
    g : sequence of 8 floats
        Gains of (15).

    Returns
    -------
    float
        r in (0, 1].
    """
    _, _, mu1, mu2, _, _, _, omega2 = g
    return min(1.0, mu1 - 1.0, 2.0 - mu2, omega2)


def holder_constant(g: Sequence[float], Z: float) -> float:
    """A constant C with ``|u(z + h) - u(z)| <= C max|h_i|^r`` for max|z_i| <= Z, max|h_i| <= 1.

    A bound on the modulus of continuity of (15) (Remark 2), not a copy of the law: from
    ``|sig(x)^a - sig(y)^a| <= 2^(1-a) |x-y|^a`` (0 < a <= 1), the same bound for |x|^a,
    ``|sig(x)^a - sig(y)^a| <= a M^(a-1) |x-y|`` (a >= 1, |x|, |y| <= M = Z + 1), the product
    rule ``|AB - A'B'| <= |A'||B - B'| + |B||A - A'|`` and ``|h|^c <= |h|^r`` for c >= r,
    |h| <= 1. fhat, ghat and xdd are held fixed (they enter u additively).

    Parameters
    ----------
    g : sequence of 8 floats
        Gains of (15).
    Z : float
        Bound on the state, max |z_i|.

    Returns
    -------
    float
    """
    sigma1, sigma2, mu1, mu2, k1, k2, omega1, omega2 = g
    M = Z + 1.0
    amax = (1.0 + mu1 * sigma1 * M ** (mu1 - 1.0)) / (mu2 * sigma2)
    c_a = 1.0 if mu1 - 1.0 <= 1.0 else (mu1 - 1.0) * M ** (mu1 - 2.0)
    return (amax * 2.0 ** (mu2 - 1.0)
            + M ** (2.0 - mu2) * mu1 * sigma1 / (mu2 * sigma2) * c_a
            + k1 * omega1 * M ** (omega1 - 1.0)
            + k2 * 2.0 ** (1.0 - omega2))


def holder_sides(case) -> tuple[float, float]:
    """Both sides of Remark 2's continuity bound at one point and step.

    Parameters
    ----------
    case : tuple
        ``(gains, z, h)`` of :func:`~fvsafc.audit.strategies.holder_cases`.

    Returns
    -------
    lhs : float
        ``|u(z + h) - u(z)|``.
    rhs : float
        ``C |h|^r`` plus the rounding slack of the two evaluations.
    """
    g, z, h = case
    Z = max(abs(v) for v in z)
    u0 = law_value(g, *z)
    u1 = law_value(g, *(zi + hi for zi, hi in zip(z, h)))
    hn = max(abs(v) for v in h)
    r = holder_exponent(g)
    rhs = holder_constant(g, Z) * hn ** r
    # Rounding of the two evaluations: a few ulp of the terms' magnitude.
    slack = 1e-12 * (abs(u0) + abs(u1))
    return abs(u1 - u0), rhs + slack


def check_holder(case) -> dict:
    """Remark 2: ``|u(z + h) - u(z)| <= C |h|^r`` with r of :func:`holder_exponent`.

    Parameters
    ----------
    case : tuple
        ``(gains, z, h)`` of :func:`~fvsafc.audit.strategies.holder_cases`.

    Returns
    -------
    dict
        ``{"ratio": lhs / rhs}``.

    Raises
    ------
    Violation
        If the bound fails.
    """
    lhs, rhs = holder_sides(case)
    if not lhs <= rhs:
        raise Violation(f"|u(z+h) - u(z)| = {fmt_num(lhs, 6)} > C |h|^r = {fmt_num(rhs, 6)}",
                        lhs=lhs, rhs=rhs)
    return {"ratio": lhs / rhs if rhs > 0 else 0.0}


def find_terminal_singularity(n: int = 500) -> CheckResult:
    """Contrast to Remark 2: search |e|, |e'| <= 1 where the classic terminal law has |u| > 1e6.

    Parameters
    ----------
    n : int
        Search budget.

    Returns
    -------
    CheckResult
        ``holds`` when the blow-up was found (the contrast stands), with the shrunk point.
    """
    start = time.perf_counter()
    # e != 0: the law is evaluated there, not declared infinite.
    strat = st.tuples(finite_floats(-1, 1).filter(lambda x: x != 0), finite_floats(-1, 1))
    found, calls = search(strat, lambda z: abs(terminal_law_value(*z)) > 1e6, n=n)
    if found is None:
        return CheckResult("terminal law blows up on |e|, |e'| <= 1", False, calls,
                           f"no |u| > 1e6 found in {calls} tries", {}, None,
                           time.perf_counter() - start)
    e0, ed0 = found
    u = terminal_law_value(e0, ed0)
    return CheckResult(
        "terminal law s = e' + sig(e)^(1/2) blows up on |e|, |e'| <= 1", True, calls,
        f"|u| = {fmt_num(abs(u), 3)} > 1e6 at e = {fmt_num(e0, 3)}, e' = {fmt_num(ed0, 3)} "
        "(shrunk; u ~ |e|^(-1/2) e')",
        {"u": u}, {"e": e0, "edot": ed0, "u": u}, time.perf_counter() - start)


def find_mu2_singularity(n: int = 500) -> CheckResult:
    """Contrast to Remark 2: surface (2) with mu2 = 2.5 (outside 1 < mu2 < 2) blows up near
    e' = 0.

    Parameters
    ----------
    n : int
        Search budget.

    Returns
    -------
    CheckResult
        ``holds`` when |u| > 1e6 (or a non-finite u) was found, with the shrunk e'.
    """
    start = time.perf_counter()
    g = (0.5, 0.01, 3.0, 2.5, 170.0, 60.0, 1.1, 0.3)
    strat = finite_floats(-1, 1).filter(lambda x: x != 0)   # at e' = 0 itself u is 0 * inf

    def bad(ed):
        u = law_value(g, 0.0, ed, 0.0)
        return not (math.isfinite(u) and abs(u) <= 1e6)

    found, calls = search(strat, bad, n=n)
    if found is None:
        return CheckResult("(15) with mu2 = 2.5 blows up near e' = 0", False, calls,
                           f"no |u| > 1e6 found in {calls} tries", {}, None,
                           time.perf_counter() - start)
    u = law_value(g, 0.0, found, 0.0)
    return CheckResult(
        "(15) with mu2 = 2.5 blows up near e' = 0", True, calls,
        f"u = {fmt_num(u, 3)} at e' = {fmt_num(found, 3)} (shrunk; the term |e'|^(2-mu2) has a "
        "negative power)",
        {"u": u if math.isfinite(u) else None}, {"edot": found, "u": u, "gains": g},
        time.perf_counter() - start)


# ============================================================================= Lemma 2
def lemma2_sides(a: Sequence[float], p: float, *, dps: int = 60):
    """Both sides of Lemma 2 (21) at ``dps`` digits.

    Parameters
    ----------
    a : sequence of float
        a_i >= 0.
    p : float
        Exponent, 0 < p <= 2.
    dps : int
        Working precision (decimal digits).

    Returns
    -------
    lhs : mpmath.mpf
        ``(sum a_i^2)^p``.
    rhs : mpmath.mpf
        ``(sum a_i^p)^2``.
    gap : float
        ``(rhs - lhs)/rhs`` at the working precision (0 for a = 0).
    """
    import mpmath

    with mpmath.workdps(dps):
        terms = [mpmath.mpf(x) for x in a]
        pp = mpmath.mpf(p)
        lhs = mpmath.fsum(x ** 2 for x in terms) ** pp
        rhs = mpmath.fsum(x ** pp if x > 0 else mpmath.mpf(0) for x in terms) ** 2
        gap = (rhs - lhs) / rhs if rhs > 0 else mpmath.mpf(0)
        return lhs, rhs, float(gap)


#: Relative rounding of the 60-digit evaluation of Lemma 2's sides.
_LEMMA2_TOL = 1e-50


def check_lemma2(case) -> dict:
    """Lemma 2 (21) corrected: '<=' for a_i >= 0, 0 < p <= 2; strict iff at least two nonzero
    terms and p < 2.

    Parameters
    ----------
    case : tuple
        ``(a, p)`` of :func:`~fvsafc.audit.strategies.lemma2_cases`.

    Returns
    -------
    dict
        Empty (no worst-case number).

    Raises
    ------
    Violation
        If '<=' fails, an equality case is not equal, or a resolvable strict case is equal.
    """
    a, p = case
    lhs, rhs, gap = lemma2_sides(a, p)
    nonzero = sum(1 for x in a if x > 0)
    if not gap >= -_LEMMA2_TOL:
        raise Violation(f"(sum a^2)^p = {fmt_num(float(lhs), 17)} > (sum a^p)^2 = "
                        f"{fmt_num(float(rhs), 17)}")
    equal = abs(gap) <= _LEMMA2_TOL
    if nonzero <= 1 or p == 2.0:
        if not equal:
            raise Violation(f"equality case (nonzero terms {nonzero}, p = {p}) not equal: "
                            f"relative gap {fmt_num(gap, 3)}")
    elif equal and _strict_gap_resolvable(a, p):
        raise Violation(f"strict case (nonzero terms {nonzero}, p = {p}) gives equality")
    return {}


def _strict_gap_resolvable(a, p) -> bool:
    """Whether the strict gap exceeds the 60-digit rounding (it is ~ (a_min/a_max)^p (2-p))."""
    pos = [x for x in a if x > 0]
    return len(pos) >= 2 and (min(pos) / max(pos)) ** p * (2 - p) > 1e-40


# ============================================================================= Remark 1
def adaptive_jacobian_27(eps: float, phi: float, l1: float, l2: float, a1: int, a2: int) -> float:
    """The Jacobian (27) as printed: ``-l1 phi^2 - l2 a1 phi^2 / (a2 |eps|^((a2-a1)/a2))``.

    Parameters
    ----------
    eps : float
        Approximation error (9), nonzero.
    phi : float
        Basis value phi_i of (10).
    l1, l2 : float
        lambda1, lambda2 of (14).
    a1, a2 : int
        alpha1 < alpha2, odd.

    Returns
    -------
    float
        d v_i'/d v_i.
    """
    return -l1 * phi ** 2 - l2 * a1 * phi ** 2 / (a2 * abs(eps) ** ((a2 - a1) / a2))


def adaptive_jacobian_fd(eps: float, phi: float, l1: float, l2: float, a1: int, a2: int) -> float:
    """d v_i'/d v_i of adaptive law (14) by central differences, with d eps/d v_i = phi_i (9).

    Parameters
    ----------
    eps, phi, l1, l2, a1, a2
        As in :func:`adaptive_jacobian_27`.

    Returns
    -------
    float
        The central difference with step ``1e-5 |eps| / phi``.
    """
    def rate(v_i):  # v_i' for eps = eps0 + phi (v_i - v_i0), v_i0 = 0
        ep = eps + phi * v_i
        return -(l1 * ep + l2 * math.copysign(abs(ep) ** (a1 / a2), ep)) * phi

    h = 1e-5 * abs(eps) / phi
    return (rate(h) - rate(-h)) / (2 * h)


def check_jacobian(case) -> dict:
    """Remark 1, (27): the Jacobian of (14) at eps != 0, and |J| grows as |eps| shrinks.

    Parameters
    ----------
    case : tuple
        ``(eps, phi, l1, l2, (a1, a2))`` of :func:`~fvsafc.audit.strategies.adaptive_cases`.

    Returns
    -------
    dict
        ``{"rel. error": ...}`` of (27) against finite differences.

    Raises
    ------
    Violation
        If (27) misses the finite difference by more than 1e-6 or |J| does not grow.
    """
    eps, phi, l1, l2, (a1, a2) = case
    J = adaptive_jacobian_27(eps, phi, l1, l2, a1, a2)
    Jfd = adaptive_jacobian_fd(eps, phi, l1, l2, a1, a2)
    err = abs(J - Jfd) / abs(J)
    if not err <= 1e-6:
        raise Violation(f"(27) gives {fmt_num(J, 10)}, finite differences {fmt_num(Jfd, 10)} "
                        f"(rel. {err:.2e})")
    closer = adaptive_jacobian_27(eps / 2, phi, l1, l2, a1, a2)
    if not abs(closer) > abs(J):
        raise Violation(f"|J| does not grow towards eps = 0: {fmt_num(abs(J), 6)} -> "
                        f"{fmt_num(abs(closer), 6)}")
    return {"rel. error": err}

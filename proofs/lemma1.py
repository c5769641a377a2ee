"""Lemma 1 (16)-(20): the paper's settling-time bound is the integral from V0 to infinity.

For V' <= -beta1 V^a - beta2 V^b (beta1, beta2 > 0, a > 1 > b > 0; the paper's omega1, omega2),
the proof of Lemma 1 integrates (18) from 0 to t_s, so the settling time is at most
``T(V0) = int_0^V0 dV/(beta1 V^a + beta2 V^b)``. Certified here:

1. F_r(z) = 2F1(1, r; 1+r; z) satisfies ``z F' + r F = r/(1-z)`` (coefficientwise) and
   ``0 < F_r(z) <= 1`` for z <= 0 (Euler's integral, termwise);
2. hence ``G = V^(1-m)/(gamma (m-1)) F_r(-(delta/gamma) V^(n-m))``, r = (m-1)/(m-n), has
   ``G' = -1/(gamma V^m + delta V^n)`` (sympy, for symbolic m, n, gamma, delta);
3. the paper's (20) is G with (m, n) = (a, b): ``P' = -1/(beta1 V0^a + beta2 V0^b) < 0`` and
   P -> 0 as V0 -> inf, so P = int_V0^inf, the time to fall from infinity to V0;
4. the corrected T (G with the roles of the two terms swapped, sign flipped) has T' > 0 and
   T(0) = 0, so T = int_0^V0;
5. T + P is constant, equal to the Beta integral T_inf = pi/((a-b) beta2 sin(pi q))
   (beta2/beta1)^q, q = (1-b)/(a-b) (sympy), all checked at 30 digits by mpmath quadrature;
6. so P < T exactly for V0 > V0*, where T = P = T_inf/2: with the reaching law of the paper's
   Example 1 (controller 1, betas from (31)), the scalar ODE V' = -beta1 V^a - beta2 V^b from
   V0 = 10 V0* still has V > 0 at t = P(V0): the paper's bound is violated;
7. errata: (17) prints (omega1-1)/(omega1-lambda2) for (omega1-1)/(omega1-omega2); the lemma's
   omega1 >= 1 admits omega1 = 1, where (17)/(20) divide by zero (the integral diverges) while
   the true settling time is finite; (32) is (20) with the gains of (31) and inherits the error.

``prove(paper=..., corrected=...)`` accepts replacement formulas, so a test can feed a wrong one
and watch the certificate fail.
"""

from __future__ import annotations

from collections.abc import Callable

import mpmath as mp
import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from fvsafc.theory import bounds
from fvsafc.theory.certificate import Certificate, main

V0 = sp.Symbol("V0", positive=True)
beta1, beta2, a, b = sp.symbols("beta1 beta2 a b", positive=True)
k1, k2, omega1, omega2, lambda2 = sp.symbols("k1 k2 omega1 omega2 lambda2", positive=True)

DIGITS = 30
NUM_TOL = mp.mpf("1e-20")  # agreement demanded at 30 working digits

Formula = Callable[[sp.Expr, sp.Expr, sp.Expr, sp.Expr, sp.Expr], sp.Expr]


def paper_formula(V, g1, g2, m, n) -> sp.Expr:
    """(20) verbatim: V^(1-m)/(g1 (m-1)) 2F1(1, p; p+1; -(g2/g1) V^(n-m)), p = (m-1)/(m-n).

    Parameters
    ----------
    V : sympy.Expr
        The initial value V0.
    g1, g2 : sympy.Expr
        beta1, beta2 > 0.
    m, n : sympy.Expr
        The exponents a > 1 > b > 0.

    Returns
    -------
    sympy.Expr
        P(V0), which is the integral from V0 to infinity (docs/errata.md).
    """
    p = (m - 1) / (m - n)
    return V ** (1 - m) / (g1 * (m - 1)) * sp.hyper([1, p], [p + 1], -(g2 / g1) * V ** (n - m))


def corrected_formula(V, g1, g2, m, n) -> sp.Expr:
    """Corrected Lemma 1: T = V^(1-n)/(g2 (1-n)) 2F1(1, q; 1+q; -(g1/g2) V^(m-n)), q = (1-n)/(m-n).

    Parameters
    ----------
    V : sympy.Expr
        The initial value V0.
    g1, g2 : sympy.Expr
        beta1, beta2 > 0.
    m, n : sympy.Expr
        The exponents a > 1 > b > 0.

    Returns
    -------
    sympy.Expr
        T(V0) = int_0^V0 dV/(g1 V^m + g2 V^n).
    """
    q = (1 - n) / (m - n)
    return V ** (1 - n) / (g2 * (1 - n)) * sp.hyper([1, q], [q + 1], -(g1 / g2) * V ** (m - n))


def fixed_time_formula(g1, g2, m, n) -> sp.Expr:
    """Fixed-time bound T_inf = pi/((m-n) g2 sin(pi q)) (g2/g1)^q, q = (1-n)/(m-n).

    Parameters
    ----------
    g1, g2 : sympy.Expr
        beta1, beta2 > 0.
    m, n : sympy.Expr
        The exponents a > 1 > b > 0.

    Returns
    -------
    sympy.Expr
        T_inf = T(V0) + P(V0) for every V0.
    """
    q = (1 - n) / (m - n)
    return sp.pi / ((m - n) * g2 * sp.sin(sp.pi * q)) * (g2 / g1) ** q


def paper_17(V, g1, g2, m, n, lam) -> sp.Expr:
    """(17) as printed: second parameter (omega1-1)/(omega1-lambda2).

    Parameters
    ----------
    V : sympy.Expr
        The initial value V0.
    g1, g2 : sympy.Expr
        beta1, beta2 > 0.
    m, n : sympy.Expr
        The exponents a > 1 > b > 0.
    lam : sympy.Expr
        The lambda2 printed where omega2 is meant.

    Returns
    -------
    sympy.Expr
    """
    return V ** (1 - m) / (g1 * (m - 1)) * sp.hyper(
        [1, (m - 1) / (m - lam)], [(m - 1) / (m - n) + 1], -(g2 / g1) * V ** (n - m))


# ----------------------------------------------------------------------------- symbolic tools
def _reduce_contiguous(expr: sp.Expr) -> sp.Expr:
    """Replace 2F1(2, r+1; r+2; z) by ((r+1)/z)(1/(1-z) - 2F1(1, r; r+1; z)).

    This is the ODE z F' + r F = r/(1-z) of F = 2F1(1, r; 1+r; z) combined with sympy's rule
    d/dz 2F1(1, r; 1+r; z) = r/(r+1) 2F1(2, r+1; r+2; z); both are certified termwise in
    :func:`prove`. Other hypergeometric functions are left alone.
    """
    def rep(h):
        ap, bq, z = list(h.ap), list(h.bq), h.argument
        if len(ap) == 2 and len(bq) == 1 and sp.Integer(2) in ap:
            r = [x for x in ap if x != 2][0] - 1 if ap.count(2) == 1 else sp.Integer(1)
            if sp.simplify(bq[0] - (r + 2)) == 0:
                return (r + 1) / z * (1 / (1 - z) - sp.hyper([1, r], [1 + r], z))
        return h
    return expr.replace(lambda x: isinstance(x, sp.hyper), rep)


def is_antiderivative(expr: sp.Expr, var: sp.Symbol, rate: sp.Expr) -> bool:
    """Whether sympy proves d expr / d var == rate (hypergeometric terms via the ODE).

    Parameters
    ----------
    expr : sympy.Expr
        The candidate antiderivative.
    var : sympy.Symbol
    rate : sympy.Expr
        The claimed derivative.

    Returns
    -------
    bool
        True only when every coefficient of the difference simplifies to 0.
    """
    d = _reduce_contiguous(sp.diff(expr, var))
    diff = sp.expand(d - rate)
    hypers = sorted(diff.atoms(sp.hyper), key=sp.default_sort_key)
    parts = sp.collect(diff, hypers, evaluate=False) if hypers else {sp.S.One: diff}
    return all(sp.simplify(sp.powsimp(c, force=True)) == 0 for c in parts.values())


def _equal(x: sp.Expr, y: sp.Expr) -> bool:
    d = sp.expand_power_base(sp.powsimp(sp.expand(x - y), force=True), force=True)
    return sp.simplify(sp.powsimp(d, force=True)) == 0 or sp.simplify(
        sp.expand_log(sp.log(x) - sp.log(y), force=True)) == 0


def _same_prefactor_times_2f1(e1: sp.Expr, e2: sp.Expr) -> bool:
    """Both are (prefactor) * 2F1(...) with equal prefactors, parameters and arguments."""
    h1, h2 = e1.atoms(sp.hyper), e2.atoms(sp.hyper)
    if len(h1) != 1 or len(h2) != 1:
        return False
    h1, h2 = h1.pop(), h2.pop()
    return (len(h1.ap) == len(h2.ap) and len(h1.bq) == len(h2.bq)
            and all(sp.simplify(u - v) == 0 for u, v in zip(h1.ap, h2.ap))
            and all(sp.simplify(u - v) == 0 for u, v in zip(h1.bq, h2.bq))
            and _equal(h1.argument, h2.argument) and _equal(e1 / h1, e2 / h2))


# ----------------------------------------------------------------------------- numerics
def _mp_rate(g1, g2, m, n):
    return lambda V: 1 / (g1 * V ** m + g2 * V ** n)


def _quad_from_zero(V, g1, g2, m, n):
    """int_0^V by quadrature in w = log V (exponential decay at -inf; no endpoint singularity)."""
    f = _mp_rate(g1, g2, m, n)
    L = mp.log(V)
    Lc = mp.log(g2 / g1) / (m - n)  # balance point beta1 V^a = beta2 V^b
    pts = sorted({-mp.inf, L - 60, L - 8, L} | ({Lc} if Lc < L else set()))
    return mp.quad(lambda w: mp.e ** w * f(mp.e ** w), pts)


def _quad_to_inf(V, g1, g2, m, n):
    f = _mp_rate(g1, g2, m, n)
    L = mp.log(V)
    Lc = mp.log(g2 / g1) / (m - n)
    pts = sorted({L, L + 8, L + 60, mp.inf} | ({Lc} if Lc > L else set()))
    return mp.quad(lambda w: mp.e ** w * f(mp.e ** w), pts)


def _lambdify(expr, args):
    return sp.lambdify(args, expr, modules="mpmath")


def _relerr(x, ref):
    return abs(x - ref) / abs(ref)


# One-argument closures: mpmath.findroot and mp.diff probe the arity of what they are given.
def _at(fn, pt):
    """``V -> fn(V, *pt)``."""
    return lambda V: fn(V, *pt)


def _log_difference(first, second):
    """``L -> first(e^L) - second(e^L)``."""
    return lambda L: first(mp.e ** L) - second(mp.e ** L)


def _log_level(fn, level):
    """``L -> fn(e^L) - level``."""
    return lambda L: fn(mp.e ** L) - level


def _lemma1_rhs(bf):
    """Right side of V' = -beta1 V^a - beta2 V^b in float64 for solve_ivp, bf = (b1, b2, a, b)."""
    return lambda tt, v: -bf[0] * np.maximum(v, 0) ** bf[2] - bf[1] * np.maximum(v, 0) ** bf[3]


# ----------------------------------------------------------------------------- proof
def prove(*, paper: Formula = paper_formula, corrected: Formula = corrected_formula
          ) -> Certificate:
    """Certify Lemma 1's finding: (20) is the integral from V0 to infinity; T(V0) corrects it.

    Parameters
    ----------
    paper : callable
        ``paper(V, beta1, beta2, a, b)``: the formula taken as the paper's (20).
    corrected : callable
        ``corrected(V, beta1, beta2, a, b)``: the formula taken as the corrected T.

    Returns
    -------
    Certificate
        Verdict ``refuted`` (of the paper's bound) when every step holds; a wrong formula fed
        in makes a step fail.
    """
    cert = Certificate(
        "Lemma 1: V' <= -beta1 V^a - beta2 V^b settles within (20) "
        "V0^(1-a)/(beta1(a-1)) 2F1(1,p;1+p;-(beta2/beta1)V0^(b-a))",
        "Lemma 1, (16)-(20); used in (31)-(32)")
    P = paper(V0, beta1, beta2, a, b)
    T = corrected(V0, beta1, beta2, a, b)
    rate = 1 / (beta1 * V0 ** a + beta2 * V0 ** b)

    # 1. the hypergeometric function 2F1(1, r; 1+r; z)
    r = sp.Symbol("r", positive=True)
    kk = sp.Symbol("k", integer=True, nonnegative=True)
    z, t = sp.symbols("z t")
    coef = sp.rf(1, kk) * sp.rf(r, kk) / (sp.rf(1 + r, kk) * sp.factorial(kk))
    cert.check("2F1(1, r; 1+r; z) = sum_k r/(r+k) z^k (coefficient of z^k simplified)",
               sp.simplify(sp.combsimp(coef) - r / (r + kk)) == 0, f"c_k = {sp.combsimp(coef)}")
    F = sp.hyper([1, r], [1 + r], z)
    dF = sp.diff(F, z)
    cert.check("sympy's rule: d/dz 2F1(1, r; 1+r; z) = r/(r+1) 2F1(2, r+1; r+2; z)",
               sp.simplify(dF - r / (r + 1) * sp.hyper([2, r + 1], [r + 2], z)) == 0, str(dF))
    coef2 = sp.rf(2, kk - 1) * sp.rf(r + 1, kk - 1) / (sp.rf(r + 2, kk - 1) * sp.factorial(kk - 1))
    ode_ok = (sp.simplify(sp.combsimp(r / (r + 1) * coef2 + r * coef - r)) == 0
              and sp.simplify(r * coef.subs(kk, 0) - r) == 0)
    cert.check("ODE z F' + r F = r/(1-z): coefficient of z^k is r for every k >= 0 (so it holds "
               "for |z| < 1, and on C \\ [1, inf) by analytic continuation)", ode_ok,
               "k >= 1: k r/(r+k) + r^2/(r+k) = r;  k = 0: r c_0 = r")
    euler = sp.simplify(r * sp.integrate(t ** (r - 1 + kk), (t, 0, 1)) - r / (r + kk))
    cert.check("Euler integral 2F1(1, r; 1+r; z) = r int_0^1 t^(r-1)/(1 - z t) dt (termwise), so "
               "0 < F(z) <= r int_0^1 t^(r-1) dt = 1 for z <= 0", euler == 0)

    # 2. the general antiderivative
    m, n = sp.symbols("m n", positive=True)
    g1, g2 = sp.symbols("gamma delta", positive=True)
    G = paper_formula(V0, g1, g2, m, n)
    cert.check("G(V) = V^(1-m)/(gamma (m-1)) 2F1(1, r; 1+r; -(delta/gamma) V^(n-m)), "
               "r = (m-1)/(m-n): dG/dV = -1/(gamma V^m + delta V^n) (symbolic m, n, gamma, delta)",
               is_antiderivative(G, V0, -1 / (g1 * V0 ** m + g2 * V0 ** n)))

    # 3. the paper's formula is the integral from V0 to infinity
    p_ok = is_antiderivative(P, V0, -rate)
    cert.check("(20): dP/dV0 = -1/(beta1 V0^a + beta2 V0^b) < 0 (P decreases in V0)", p_ok,
               f"P = {P}")
    eps, eta = sp.symbols("epsilon eta", positive=True)  # a = 1 + eps, b = 1 - eta
    prefactor = sp.limit((V0 ** (1 - a)).subs(a, 1 + eps), V0, sp.oo)
    z_lim = sp.limit((-(beta2 / beta1) * V0 ** (b - a)).subs({a: 1 + eps, b: 1 - eta}), V0, sp.oo)
    cert.check("P -> 0 as V0 -> inf: V0^(1-a) -> 0 for a > 1, and 0 < F <= 1 on z <= 0 "
               "(z -> 0-)", prefactor == 0 and z_lim == 0,
               f"lim V0^(1-a) = {prefactor}, lim z = {z_lim}")
    cert.check("hence P(V0) = int_V0^inf dV/(beta1 V^a + beta2 V^b): the time to come down from "
               "V = inf to V0, not from V0 to 0", p_ok and prefactor == 0)

    # 4. the corrected settling time
    t_ok = is_antiderivative(T, V0, rate)
    cert.check("corrected T: dT/dV0 = +1/(beta1 V0^a + beta2 V0^b) > 0", t_ok, f"T = {T}")
    t0_lim = sp.limit((V0 ** (1 - b)).subs(b, 1 - eta), V0, 0)
    cert.check("T(0) = 0: V0^(1-b) -> 0 for b < 1 and 0 < F <= 1 on z <= 0; so "
               "T(V0) = int_0^V0 dV/(beta1 V^a + beta2 V^b)", t_ok and t0_lim == 0)
    cert.check("d/dV0 (T + P) = 0: T + P is a constant", t_ok and p_ok)

    # 5. the constant is the Beta integral
    x, q = sp.symbols("x q", positive=True)
    c = beta1 / beta2
    qv = (1 - b) / (a - b)
    xV = c * V0 ** (a - b)
    split_ok = sp.simplify(sp.powsimp(sp.expand(beta1 * V0 ** a + beta2 * V0 ** b
                                                - beta2 * V0 ** b * (1 + xV)), force=True)) == 0
    dx_ok = sp.simplify(sp.diff(xV, V0) - (a - b) * xV / V0) == 0
    pow_ok = sp.simplify(sp.powsimp((xV / c) ** qv, force=True) - V0 ** (1 - b)) == 0
    cert.check("x = (beta1/beta2) V^(a-b): beta1 V^a + beta2 V^b = beta2 V^b (1+x), dx/dV = "
               "(a-b) x/V and V^(1-b) = (x/c)^q, so dV/(beta1 V^a + beta2 V^b) = "
               "(beta2/beta1)^q/(beta2 (a-b)) x^(q-1)/(1+x) dx", split_ok and dx_ok and pow_ok)
    beta_int = sp.integrate(x ** (q - 1) / (1 + x), (x, 0, sp.oo), conds="piecewise")
    beta_val = beta_int.args[0][0] if isinstance(beta_int, sp.Piecewise) else beta_int
    cert.check("int_0^inf x^(q-1)/(1+x) dx = pi/sin(pi q) for 0 < q < 1 (sympy)",
               sp.simplify(beta_val - sp.pi / sp.sin(sp.pi * q)) == 0, f"sympy: {beta_int}")
    Tinf = fixed_time_formula(beta1, beta2, a, b)
    cert.check("T + P = T_inf = pi/((a-b) beta2 sin(pi q)) (beta2/beta1)^q, q = (1-b)/(a-b)",
               sp.simplify(c ** (-qv) / (beta2 * (a - b)) * sp.pi / sp.sin(sp.pi * qv) - Tinf) == 0)

    # 30-digit numerics at several parameter points
    args = (V0, beta1, beta2, a, b)
    fP, fT = _lambdify(P, args), _lambdify(T, args)
    fTinf = _lambdify(Tinf, args[1:])
    with mp.workdps(DIGITS):
        points = [bounds.reaching_betas(170, 60, 1.1, 0.3),
                  bounds.reaching_betas(250, 40, 1.1, 0.4),
                  (1.0, 1.0, 1.5, 0.5), (2.0, 0.3, 2.5, 0.1)]
        for pt in points:
            pt = tuple(mp.mpf(v) for v in pt)
            worst = mp.mpf(0)
            for v in (mp.mpf("1e-2"), mp.mpf(100), mp.mpf("1e6")):
                rateV = _mp_rate(*pt)(v)
                worst = max(worst,
                            _relerr(fP(v, *pt), _quad_to_inf(v, *pt)),
                            _relerr(fT(v, *pt), _quad_from_zero(v, *pt)),
                            _relerr(fT(v, *pt) + fP(v, *pt), fTinf(*pt)),
                            _relerr(mp.diff(_at(fP, pt), v), -rateV),
                            _relerr(mp.diff(_at(fT, pt), v), rateV))
            where = ", ".join(mp.nstr(v, 6) for v in pt)
            cert.check(f"30 digits at (beta1, beta2, a, b) = ({where}): "
                       "P = quad_V0^inf, T = quad_0^V0, T + P = T_inf, P' = -rate, T' = rate",
                       bool(worst < NUM_TOL), f"max relative deviation {mp.nstr(worst, 3)}"
                       f" over V0 in 1e-2, 1e2, 1e6")

    # 6. the crossover and the counterexample
    cert.check("T rises strictly from 0 to T_inf and P falls strictly from T_inf to 0, so there is "
               "one V0* with T = P = T_inf/2, and P < T for every V0 > V0*", t_ok and p_ok)
    summary_cross = []
    with mp.workdps(DIGITS):
        for label, gains in (("Example 1 controller 1", (170, 60, 1.1, 0.3)),
                             ("Example 1 controller 2", (250, 40, 1.1, 0.4))):
            pt = tuple(mp.mpf(v) for v in bounds.reaching_betas(*gains))
            Tinf_v = fTinf(*pt)
            Vs = mp.e ** mp.findroot(_log_difference(_at(fT, pt), _at(fP, pt)),
                                     mp.log(bounds.crossover_V0(*map(float, pt))))
            V_big = 10 * Vs
            t_settle = _quad_from_zero(V_big, *pt)   # exact settling time of the scalar ODE
            P_big = fP(V_big, *pt)
            # V(t) at t = P: solve T(V0) - T(V) = P for V
            remaining = t_settle - P_big
            V_at_P = mp.e ** mp.findroot(_log_level(_at(fT, pt), remaining),
                                         (mp.log(V_big) - 80, mp.log(V_big)), solver="anderson")
            float_ok = (abs(bounds.crossover_V0(*map(float, pt)) / Vs - 1) < 1e-10
                        and abs(bounds.settling_time(float(V_big), *map(float, pt)) / t_settle - 1)
                        < 1e-10)
            cert.check(f"{label}: betas (31) = ({', '.join(mp.nstr(v, 8) for v in pt)}); "
                       f"V0* = {mp.nstr(Vs, 10)} (|s0*| = {mp.nstr(mp.sqrt(2 * Vs), 6)}), "
                       f"T(V0*) = P(V0*) = T_inf/2",
                       bool(_relerr(fT(Vs, *pt), Tinf_v / 2) < NUM_TOL
                            and _relerr(fP(Vs, *pt), Tinf_v / 2) < NUM_TOL and float_ok),
                       f"T_inf = {mp.nstr(Tinf_v, 12)} s; fvsafc.theory.bounds agrees to 1e-10")
            # an independent ODE integration in double precision, up to t = P
            bf = tuple(map(float, pt))
            with np.errstate(under="ignore"):
                sol = solve_ivp(_lemma1_rhs(bf), (0, float(P_big)),
                                [float(V_big)], method="DOP853", rtol=1e-12, atol=1e-12)
            cert.check(f"{label}: counterexample at V0 = 10 V0* = {mp.nstr(V_big, 8)}: the ODE "
                       f"V' = -beta1 V^a - beta2 V^b settles at t = {mp.nstr(t_settle, 10)} s > "
                       f"P(V0) = {mp.nstr(P_big, 10)} s; at t = P it still has V = "
                       f"{mp.nstr(V_at_P, 6)} > 0",
                       bool(t_settle > P_big and V_at_P > 0 and sol.y[0, -1] > 0
                            and _relerr(sol.y[0, -1], V_at_P) < 1e-8),
                       f"solve_ivp (DOP853, rtol 1e-12): V(P) = {sol.y[0, -1]:.10g}")
            summary_cross.append(f"controller {label.split()[-1]}: V0* = {mp.nstr(Vs, 5)}, "
                                 f"|s0*| = {mp.nstr(mp.sqrt(2 * Vs), 4)}")

    # 7. errata
    P17 = paper_17(V0, beta1, beta2, a, b, lambda2)
    P20 = paper_formula(V0, beta1, beta2, a, b)
    sol_l = sp.solve(sp.Eq(P17.atoms(sp.hyper).pop().ap[1], P20.atoms(sp.hyper).pop().ap[1]),
                     lambda2)
    with mp.workdps(DIGITS):
        pt = tuple(mp.mpf(v) for v in bounds.reaching_betas(170, 60, 1.1, 0.3))
        f17 = _lambdify(P17, (V0, beta1, beta2, a, b, lambda2))
        dev = _relerr(f17(mp.mpf(1), *pt, mp.mpf("0.05")), fP(mp.mpf(1), *pt))
        d17 = _relerr(mp.diff(lambda u: f17(u, *pt, mp.mpf("0.05")), mp.mpf(1)),
                      -_mp_rate(*pt)(mp.mpf(1)))
    cert.check("(17) misprint: its second 2F1 parameter (omega1-1)/(omega1-lambda2) equals that of "
               "(20), (omega1-1)/(omega1-omega2), only if lambda2 = omega2",
               sol_l == [b], f"solve for lambda2: {sol_l} (omega2 = b here); with lambda2 = 0.05 "
               f"(17) differs from (20) by {mp.nstr(dev, 3)} and its derivative misses -rate by "
               f"{mp.nstr(d17, 3)} (relative)")
    a1_div = sp.integrate(1 / ((beta1 + beta2) * V0), (V0, 1, sp.oo))
    T_a1 = sp.log(1 + beta1 / beta2 * V0 ** (1 - b)) / (beta1 * (1 - b))
    cert.check("omega1 = 1, admitted by Lemma 1 (omega1 >= 1): (17)/(20) divide by omega1 - 1 = 0; "
               "int_V0^inf dV/(beta1 V + beta2 V^b) >= int_1^inf dV/((beta1+beta2) V) = inf, while "
               "the true T = log(1 + (beta1/beta2) V0^(1-b))/(beta1 (1-b)) is finite",
               a1_div == sp.oo and is_antiderivative(T_a1, V0, 1 / (beta1 * V0 + beta2 * V0 ** b))
               and sp.limit(T_a1.subs(b, 1 - eta), V0, 0) == 0)
    S = sp.Symbol("S", positive=True)
    Vs_ = S ** 2 / 2
    bb1, aa = 2 ** ((1 + omega1) / 2) * k1, (1 + omega1) / 2
    bb2, bbb = 2 ** ((1 + omega2) / 2) * k2, (1 + omega2) / 2
    lyap = sp.simplify(sp.powsimp(S * (k1 * S ** omega1 + k2 * S ** omega2)
                                  - (bb1 * Vs_ ** aa + bb2 * Vs_ ** bbb), force=True))
    cert.check("(31): with V = s^2/2, s s' = -k1|s|^(1+omega1) - k2|s|^(1+omega2) = -beta1 V^a - "
               "beta2 V^b with beta = 2^((1+omega)/2) k, exponent (1+omega)/2 (the printed "
               "2^(1+omega/2) must be read 2^((1+omega)/2))", lyap == 0)
    V2 = sp.Symbol("V2", positive=True)
    printed_32 = (2 ** ((1 - omega1) / 2) * V2 ** ((1 - omega1) / 2) / (k1 * (omega1 - 1))
                  * sp.hyper([1, (omega1 - 1) / (omega1 - omega2)],
                             [(omega1 - 1) / (omega1 - omega2) + 1],
                             -2 ** ((omega2 - omega1) / 2) * k2 / k1
                             * V2 ** ((omega2 - omega1) / 2)))
    from_20 = paper_formula(V2, bb1, bb2, aa, bbb)
    cert.check("(32) is (20) with the gains and exponents of (31) (k1bar_min, k2bar_min for k1, "
               "k2): the reaching-time bound inherits the wrong integral",
               _same_prefactor_times_2f1(printed_32, from_20),
               "corrected reaching time: settling_time(s0^2/2, *reaching_betas(k1, k2, w1, w2))")

    cert.conclude(
        "refuted",
        "(20) (and (17), (32)) is int_V0^inf dV/(beta1 V^a+beta2 V^b), not int_0^V0: a valid "
        "bound only for V0 <= V0* where T = P = T_inf/2 (" + ", ".join(summary_cross) +
        "); corrected T(V0) = V0^(1-b)/(beta2(1-b)) 2F1(1,q;1+q;-(beta1/beta2)V0^(a-b)), "
        "q = (1-b)/(a-b), fixed-time bound T_inf = pi/((a-b) beta2 sin(pi q)) (beta2/beta1)^q")
    return cert


if __name__ == "__main__":
    raise SystemExit(main(prove))

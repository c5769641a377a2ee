"""Boundary layers (33)-(34) and tracking-error bounds (36)-(37) from closed loop (22).

The closed loop is read from the derivation (:func:`fvsafc.derive.symbolic.derive_control_law`), not
retyped. With Delta = f + g + d - fhat - ghat, |Delta| <= D, N = ds'/de'' = mu2 sigma2
|e'|^(mu2-1) and R(s) = k1 sig(s)^omega1 + k2 sig(s)^omega2, certified here:

1. (22) is ``s' = -N (R(s) - Delta)``, so ``s s' = -N |s| (k1|s|^omega1 + k2|s|^omega2 -
   sgn(s) Delta) <= -N |s| (k1|s|^omega1 + k2|s|^omega2 - D)``;
2. (33)-(34): ``|s| > delta_i`` makes one term exceed D, so s s' < 0 outside |s| <= delta =
   min(delta1, delta2) -- wherever N > 0; the sharper layer is the root r* < delta of
   ``k1 r^omega1 + k2 r^omega2 = D``;
3. N = 0 on e' = 0 (mu2 > 1): there s' = 0 whatever s is, so the decrease is not strict and
   k1bar_min = k2bar_min = 0 in (31), which makes (32) infinite. e' = 0 is crossed transversally
   (e'' = Delta - R(s), of sign -sgn(s) outside the layer), so |s| still does not increase;
4. inside |s| <= delta, surface (2) gives e e' < 0 while ``|e| + sigma1 |e|^mu1 > delta``: e enters
   ``|e| <= e*`` (root of r + sigma1 r^mu1 = delta) and so (36) ``|e| <= (delta/sigma1)^(1/mu1)``
   (e* < that bound, so in finite time); then ``sigma2 |e'|^mu2 <= |s| + |e| + sigma1 |e|^mu1``
   gives (37), and 2 delta on |e| <= e*, i.e. ``|e'| <= (2 delta/sigma2)^(1/mu2)``;
5. numerical checks of the sign of s s' at random states, and of :mod:`fvsafc.theory.bounds`
   at 30 digits.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
import sympy as sp

from fvsafc.derive import symbolic
from fvsafc.derive.symbolic import (
    E,
    S,
    d,
    e,
    edot,
    f,
    fhat,
    g,
    ghat,
    k1,
    k2,
    mu1,
    mu2,
    omega1,
    omega2,
    s,
    se,
    sigma1,
    sigma2,
    ss,
    xdd,
)
from fvsafc.theory import bounds
from fvsafc.theory.certificate import Certificate, main

DIGITS = 30


def _two_power_margin(c1, p1, c2, p2, level):
    """``r -> c1 r^p1 + c2 r^p2 - level``, one argument (mpmath.findroot probes the arity)."""
    return lambda r: c1 * r ** p1 + c2 * r ** p2 - level


def _surface_margin(sigma, power, level):
    """``r -> r + sigma r^power - level``, one argument (as :func:`_two_power_margin`)."""
    return lambda r: r + sigma * r ** power - level


def prove() -> Certificate:
    """Certify the boundary layers (33)-(35) and the error bounds (36)-(37) from (22).

    Returns
    -------
    Certificate
        Verdict ``holds under`` (e' != 0) when every step holds.
    """
    cert = Certificate(
        "Boundary layers: |s| <= delta = min((D/k1)^(1/omega1), (D/k2)^(1/omega2)) is reached; "
        "then |e| <= (delta/sigma1)^(1/mu1) and |e'| <= ((2 delta + (delta/sigma1)^(1/mu1))"
        "/sigma2)^(1/mu2)",
        "Proof of Theorem 1, (22), (28)-(37); Remark 3")
    der = symbolic.derive_control_law("fast_terminal", "two_power")
    Delta = sp.Symbol("Delta", real=True)
    D = sp.Symbol("D", positive=True)
    to_delta = {f: Delta - g - d + fhat + ghat}
    closed = der.closed_loop.subs(to_delta)
    N = der.input_gain
    R = symbolic.REACHING_LAWS["two_power"][0]

    # 1. structure of (22) and the sign of s s'
    cert.check("closed loop (22) from the derivation: s' = -N (R(s) - Delta), N = ds'/de'' = "
               f"{N}, R = {R}",
               symbolic.equal_in_all_cases(closed, -N * (R - Delta)), f"s' = {closed}")
    ssdot = symbolic.to_case_form(s * closed)
    Nc = symbolic.to_case_form(N)
    identity = sp.expand(ssdot - (-Nc * S * (k1 * S ** omega1 + k2 * S ** omega2 - ss * Delta)))
    cert.check("s s' = -N |s| (k1 |s|^omega1 + k2 |s|^omega2 - sgn(s) Delta) (case form, |s| = S)",
               sp.simplify(identity) == 0, f"s s' = {ssdot}")
    slack = sp.expand((-Nc * S * (k1 * S ** omega1 + k2 * S ** omega2 - ss * Delta))
                      - (-Nc * S * (k1 * S ** omega1 + k2 * S ** omega2 - D)))
    cert.check("with |Delta| <= D: s s' - [-N |s| (k1|s|^omega1 + k2|s|^omega2 - D)] = "
               "N |s| (sgn(s) Delta - D) <= 0 (N >= 0, |s| >= 0, sgn(s) Delta <= D)",
               sp.simplify(slack - Nc * S * (ss * Delta - D)) == 0 and bool(Nc.is_nonnegative))

    # 2. the layers
    d1 = (D / k1) ** (1 / omega1)
    d2 = (D / k2) ** (1 / omega2)
    cert.check("(33): k1 delta1^omega1 = D and (34): k2 delta2^omega2 = D, so |s| > delta1 (or "
               "> delta2) gives k1|s|^omega1 + k2|s|^omega2 - D > 0, i.e. s s' < 0 where N > 0; "
               "|s| > delta = min(delta1, delta2) means |s| > delta1 or |s| > delta2",
               sp.simplify(k1 * d1 ** omega1 - D) == 0 and sp.simplify(k2 * d2 ** omega2 - D) == 0)
    rr = sp.Symbol("r", positive=True)
    phi = k1 * rr ** omega1 + k2 * rr ** omega2 - D
    cert.check("sharper layer: phi(r) = k1 r^omega1 + k2 r^omega2 - D is strictly increasing, "
               "phi(0+) = -D < 0, phi(delta1) = k2 delta1^omega2 > 0, phi(delta2) = k1 "
               "delta2^omega1 "
               "> 0: its root r* < min(delta1, delta2) = delta, and s s' < 0 for |s| > r* where N "
               "> 0",
               bool(sp.diff(phi, rr).is_positive) and sp.limit(phi, rr, 0) == -D
               and sp.simplify(phi.subs(rr, d1) - k2 * d1 ** omega2) == 0
               and sp.simplify(phi.subs(rr, d2) - k1 * d2 ** omega1) == 0)
    worst_root = mp.mpf(0)
    ratios = []
    with mp.workdps(DIGITS):
        for gains in ((170.0, 60.0, 1.1, 0.3), (250.0, 40.0, 1.1, 0.4), (230.0, 185.0, 1.1, 0.4),
                      (25.0, 86.5, 1.1, 0.63)):
            for Dv in (1e-3, 0.1, 1.0, 10.0, 100.0):
                lay = bounds.boundary_layer(Dv, *gains)
                K1, K2, W1, W2 = (mp.mpf(v) for v in gains)
                root = mp.findroot(_two_power_margin(K1, W1, K2, W2, Dv),
                                   (mp.mpf(0), mp.mpf(lay.delta)), solver="anderson")
                worst_root = max(worst_root, abs(lay.delta_sharp / root - 1))
                ratios.append(lay.delta_sharp / lay.delta)
    cert.check("fvsafc.theory.bounds.boundary_layer: r* matches a 30-digit root (gains of "
               "Examples 1, 2; D = 1e-3..100) and r* <= delta",
               bool(worst_root < 1e-12) and max(ratios) <= 1,
               f"max rel. error {mp.nstr(worst_root, 3)}; r*/delta in "
               f"[{min(ratios):.3f}, {max(ratios):.3f}]")
    dk1 = sp.diff(d1, k1)
    dk2 = sp.diff(d2, k2)
    cert.check("Remark 3: delta1, delta2 decrease as k1, k2 grow (d delta1/d k1 < 0, "
               "d delta2/d k2 < 0), and so do delta and r*", bool(dk1.is_negative) and
               bool(dk2.is_negative))

    # 3. N = 0 on e' = 0
    m = sp.Symbol("m", positive=True)  # mu2 = 1 + m > 1
    at_zero = sp.simplify(closed.subs(mu2, 1 + m).subs(edot, 0))
    cert.check("on e' = 0, N = mu2 sigma2 |e'|^(mu2-1) = 0 (mu2 > 1) and s' = 0 for every s: "
               "s s' < 0 fails there (reaching is not strict on e' = 0)",
               at_zero == 0 and sp.simplify(N.subs(mu2, 1 + m).subs(edot, 0)) == 0)
    kb1, kb2, V2 = sp.symbols("kbar1 kbar2 V2", positive=True)
    prefactor_32 = 2 ** ((1 - omega1) / 2) * V2 ** ((1 - omega1) / 2) / (kb1 * (omega1 - 1))
    cert.check("so k1bar_min = mu2 sigma2 min|e'|^(mu2-1) (...) = 0 on a trajectory through e' = "
               "0, "
               "and the reaching-time bound (32) ~ 1/k1bar_min is infinite: (31)-(32) do not give "
               "a "
               "finite reaching time (the paper also cites Lemma 2 for it, which plays no role)",
               sp.limit(prefactor_32.subs(omega1, sp.Rational(11, 10)), kb1, 0, "+") == sp.oo)
    u_law = der.u
    eddot_true = (f + g + d + u_law - xdd).subs(to_delta)
    edd0 = sp.simplify(eddot_true.subs(mu2, 1 + m).subs(edot, 0))
    cert.check("at e' = 0 the derived law gives e'' = Delta - R(s): nonzero with sign -sgn(s) "
               "wherever k1|s|^omega1 + k2|s|^omega2 > D, so e' = 0 is crossed transversally "
               "(isolated instants) and |s| keeps decreasing between them",
               symbolic.equal_in_all_cases(edd0, Delta - R), f"e''(e' = 0) = {edd0}")

    # numeric sign check of s s' at random states, from the derived closed loop
    lam_args = (e, edot, s, Delta, sigma1, sigma2, mu1, mu2, k1, k2, omega1, omega2)
    closed_num = sp.expand(closed)  # f, g, d, fhat, ghat cancel against Delta
    assert closed_num.free_symbols <= set(lam_args), closed_num.free_symbols
    fn = sp.lambdify(lam_args, closed_num, modules="numpy")
    rng = np.random.default_rng(33)
    gains = (0.5, 0.01, 1.2, 1.1, 170.0, 60.0, 1.1, 0.3)
    Dv = 5.0
    rstar = bounds.boundary_layer(Dv, *gains[4:]).delta_sharp
    sv = rng.choice([-1, 1], 2000) * rstar * (1 + rng.exponential(1.0, 2000))
    ev = rng.normal(0, 1, 2000)
    edv = rng.normal(0, 1, 2000)
    Dl = rng.uniform(-Dv, Dv, 2000)
    prod = sv * fn(ev, edv, sv, Dl, *gains)
    zero = fn(ev, 0.0 * edv, sv, Dl, *gains)
    cert.check(f"2000 random states with |s| > r* = {rstar:.6g} (D = {Dv:g}, Example 1 controller "
               f"1 "
               "gains), |Delta| <= D, e' != 0: s s' < 0 every time; with e' = 0: s' = 0",
               bool(np.all(prod < 0)) and bool(np.all(zero == 0)),
               f"max s s' = {prod.max():.3g}")

    # 4. inside the layer: (35)-(37)
    psi, Ep = sp.symbols("psi E_p", real=True)
    surface = symbolic.SURFACES["fast_terminal"][0]
    # sigma2 sig(e')^mu2 = psi - e - sigma1 sig(e)^mu1 on s = psi, so sgn(e') = sgn(psi - e - ...)
    driver = psi - (surface - sigma2 * symbolic.sig(edot, mu2))
    drive_case = symbolic.to_case_form(e * driver)
    cert.check("on s = psi (|psi| <= delta), (2) gives sigma2 sig(e')^mu2 = psi - e - sigma1 "
               "sig(e)^mu1, and e (psi - e - sigma1 sig(e)^mu1) = |e| (sgn(e) psi - |e| - sigma1 "
               "|e|^mu1) < 0 whenever |e| + sigma1|e|^mu1 > delta: then e e' < 0",
               sp.simplify(sp.expand(drive_case - E * (se * psi - E - sigma1 * E ** mu1))) == 0,
               f"e (psi - e - sigma1 sig(e)^mu1) = {drive_case}")
    delta, rr2 = sp.symbols("delta r", positive=True)
    e36 = (delta / sigma1) ** (1 / mu1)
    chi = rr2 + sigma1 * rr2 ** mu1
    cert.check("(35)-(36): the paper's condition sigma1 - psi/sig(e)^mu1 > 0 holds once sigma1 "
               "|e|^mu1 > delta, i.e. |e| > (delta/sigma1)^(1/mu1); sharper, chi(r) = r + sigma1 "
               "r^mu1 is increasing with chi((delta/sigma1)^(1/mu1)) = (delta/sigma1)^(1/mu1) + "
               "delta "
               "> delta and chi(delta) > delta, so e* = chi^-1(delta) < min(delta, (36))",
               sp.simplify(sigma1 * e36 ** mu1 - delta) == 0
               and sp.simplify(chi.subs(rr2, e36) - (e36 + delta)) == 0
               and bool(sp.diff(chi, rr2).is_positive)
               and bool((chi.subs(rr2, delta) - delta).is_positive))
    cert.check("so |e| decreases until |e| + sigma1|e|^mu1 <= delta (e e' < 0 and |e'| bounded "
               "below "
               "while |e| >= e* + margin): |e| <= e* < (36) is reached, (36) in finite time",
               all(st.ok for st in cert.steps[-2:]),
               "the margin (36) - e* > 0 keeps |e'| away from zero on the way")
    e37 = ((2 * delta + e36) / sigma2) ** (1 / mu2)
    cert.check("(37): sigma2 |e'|^mu2 = |psi - e - sigma1 sig(e)^mu1| <= delta + |e| + "
               "sigma1|e|^mu1 "
               "<= 2 delta + (delta/sigma1)^(1/mu1) on |e| <= (36), which is (37) as printed",
               sp.simplify(sigma2 * e37 ** mu2 - (2 * delta + e36)) == 0)
    tight = (2 * delta / sigma2) ** (1 / mu2)
    cert.check("sharper (37): on |e| <= e*, |e| + sigma1|e|^mu1 <= delta, so sigma2 |e'|^mu2 <= "
               "2 delta: |e'| <= (2 delta/sigma2)^(1/mu2) (< (37))",
               sp.simplify(sigma2 * tight ** mu2 - 2 * delta) == 0
               and bool(((2 * delta + e36) - 2 * delta).is_positive))
    worst = mp.mpf(0)
    examples = []
    with mp.workdps(DIGITS):
        for s1, s2, m1, m2 in ((0.5, 0.01, 1.2, 1.1), (1.0, 0.15, 1.2, 1.1),
                               (0.06, 0.01, 1.4, 1.3), (0.09, 0.04, 1.4, 1.3)):
            for dv in (1e-4, 1e-2, 0.3):
                eb = bounds.error_bounds(dv, s1, s2, m1, m2)
                root = mp.findroot(_surface_margin(s1, m1, dv),
                                   (mp.mpf(0), mp.mpf(dv)), solver="anderson")
                worst = max(worst, abs(eb.e_sharp / root - 1),
                            abs(eb.e / ((mp.mpf(dv) / s1) ** (1 / mp.mpf(m1))) - 1),
                            abs(eb.edot_tight / ((2 * mp.mpf(dv) / s2) ** (1 / mp.mpf(m2))) - 1))
                ok_order = eb.e_sharp <= min(dv, eb.e) and eb.edot_tight <= eb.edot_sharp <= eb.edot
                worst = worst if ok_order else mp.inf
            examples.append(f"sigma = ({s1:g}, {s2:g}), mu = ({m1:g}, {m2:g}), delta = 0.01: "
                            f"(36) {bounds.error_bounds(0.01, s1, s2, m1, m2).e:.4g}, e* "
                            f"{bounds.error_bounds(0.01, s1, s2, m1, m2).e_sharp:.4g}; (37) "
                            f"{bounds.error_bounds(0.01, s1, s2, m1, m2).edot:.4g}, sharper "
                            f"{bounds.error_bounds(0.01, s1, s2, m1, m2).edot_tight:.4g}")
    cert.check("fvsafc.theory.bounds.error_bounds at the surface gains of Examples 1 and 2 matches "
               "30-digit "
               "values, e* <= min(delta, (36)), sharper (37) <= (37)", bool(worst < 1e-12),
               "\n".join(examples))

    cert.conclude(
        "holds under",
        "N > 0, i.e. e' != 0: s s' < 0 for |s| > delta of (33)-(34) (sharper: |s| > r*, root of "
        "k1 r^w1 + k2 r^w2 = D, r* < delta) only where e' != 0; on e' = 0 s' = 0, k1bar_min = 0 "
        "and "
        "(32) gives no finite reaching time (e' = 0 is crossed transversally, so |s| still "
        "decreases); (36)-(37) hold inside |s| <= delta, sharper |e| <= root of r + sigma1 r^mu1 = "
        "delta and |e'| <= (2 delta/sigma2)^(1/mu2)")
    return cert


if __name__ == "__main__":
    raise SystemExit(main(prove))

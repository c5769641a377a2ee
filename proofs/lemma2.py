"""Lemma 2 (21): (a1^2 + ... + an^2)^p < (a1^p + ... + an^p)^2 for positive a_i, 0 < p < 2.

With z_i = a_i^2 >= 0 and r = p/2, (21) is the square of ``(sum z_i)^r <= sum z_i^r``: the
subadditivity of z -> z^r for 0 < r <= 1 (the 2-norm is below the p-norm for p <= 2).
Certified here:

1. the reduction to z_i, r (a_i^p = (a_i^2)^(p/2) for a_i >= 0; both sides of (21) >= 0);
2. subadditivity: psi(u) = u^r + v^r - (u+v)^r has psi(0) = 0 and psi'(u) = r u^(r-1) (1 -
   (1 + v/u)^(r-1)) >= 0 because (1+t)^-(1-r) is non-increasing (sympy signs the derivative);
   strictly > 0 when u, v > 0 and r < 1;
3. n = 2 by homogeneity (both sides are of degree 2p): a = (1, x), h(x) = (1 + x^p)^2 -
   (1 + x^2)^p >= 0, from step 2 with u = 1, v = x^2; general n by induction;
4. 30-digit numerical checks at random points (n = 2..6, some a_i = 0, 0 < p <= 2), h on a grid,
   and the sharpness of p <= 2 (p = 3 fails at a = (1, 1));
5. the equality cases: one nonzero a_i (any p), and p = 2 (any a): the paper's strict "<" is
   false there. It is strict exactly when at least two a_i are nonzero and p < 2.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
import sympy as sp

from fvsafc.theory.certificate import Certificate, main

DIGITS = 30


def prove(*, p_upper: float = 2.0) -> Certificate:
    """Certify Lemma 2 (21) with <= on 0 < p <= ``p_upper``, and its equality cases.

    Parameters
    ----------
    p_upper : float
        Upper end of p (a test passes 3 to see the certificate fail).

    Returns
    -------
    Certificate
        Verdict ``corrected`` (the strict '<' is false at the equality cases) when every step
        holds.
    """
    cert = Certificate("Lemma 2: (a1^2+...+an^2)^p < (a1^p+...+an^p)^2 for positive a_i, 0 < p < 2",
                       "Lemma 2, (21) (quoted from ref. [35])")
    p = sp.Symbol("p", positive=True)
    r = sp.Symbol("r", positive=True)
    u, v, t, x, lam = sp.symbols("u v t x lambda", positive=True)
    k = sp.Symbol("k", nonnegative=True)   # k = 1 - r >= 0
    kp = sp.Symbol("k", positive=True)     # k = 1 - r > 0 (r < 1)

    # 1. reduction
    a1, a2 = sp.symbols("a1 a2", positive=True)
    cert.check("a^p = (a^2)^(p/2) for a > 0 (and 0^p = 0 for p > 0, so zero a_i drop out of "
               "both sides): with z_i = a_i^2, r = p/2, (21) reads ((sum z_i)^r)^2 <= "
               "(sum z_i^r)^2, i.e. (both sides >= 0) (sum z_i)^r <= sum z_i^r",
               sp.powsimp((a1 ** 2) ** (p / 2), force=True) == a1 ** p
               and sp.simplify(((a1 ** 2 + a2 ** 2) ** (p / 2)) ** 2
                               - (a1 ** 2 + a2 ** 2) ** p) == 0)

    # 2. subadditivity of z^r, 0 < r <= 1
    psi = u ** r + v ** r - (u + v) ** r
    dpsi = sp.diff(psi, u)
    factored = r * u ** (r - 1) * (1 - (1 + v / u) ** (r - 1))
    cert.check("psi(u) = u^r + v^r - (u+v)^r: psi(0+) = 0 and "
               "psi'(u) = r u^(r-1) (1 - (1 + v/u)^(r-1))",
               sp.limit(psi, u, 0) == 0 and sp.simplify(dpsi - factored) == 0, f"psi' = {dpsi}")
    dh = sp.diff((1 + t) ** (-k), t)
    dh_strict = sp.diff((1 + t) ** (-kp), t)
    mono = cert.check(
        "(1+t)^-k, k = 1 - r >= 0, is non-increasing on t >= 0 (derivative <= 0; < 0 when "
        "k > 0), and equals 1 at t = 0: so (1 + v/u)^(r-1) <= 1 and psi' >= 0",
        bool(dh.is_nonpositive) and bool(dh_strict.is_negative)
        and ((1 + t) ** (-k)).subs(t, 0) == 1, f"d/dt (1+t)^-k = {dh}")
    subadd = cert.check(
        "hence (u+v)^r <= u^r + v^r for u, v >= 0, 0 < r <= 1 (z^r is subadditive); "
        "strictly < when u, v > 0 and r < 1", mono and sp.simplify(dpsi - factored) == 0,
        "psi(u) = int_0^u psi' >= 0, with psi' > 0 on (0, u] in the strict case")

    # 3. n = 2 by homogeneity, then induction
    L2 = (a1 ** 2 + a2 ** 2) ** p
    R2 = (a1 ** p + a2 ** p) ** 2
    scale = {a1: lam * a1, a2: lam * a2}

    def ratio(e):
        return sp.simplify(sp.powsimp(sp.expand_power_base(e.subs(scale, simultaneous=True) / e,
                                                           force=True), force=True))
    cert.check("n = 2, homogeneity: both sides of (21) scale by lambda^(2p) under a -> lambda a, "
               "so it suffices to take a = (1, x), x >= 0",
               ratio(L2) == lam ** (2 * p) and ratio(R2) == lam ** (2 * p))
    h = R2.subs({a1: 1, a2: x}) - L2.subs({a1: 1, a2: x})
    from_sub = sp.simplify(((1 + x ** 2) ** (p / 2)) ** 2 - (1 + x ** 2) ** p) == 0
    cert.check("h(x) = (1 + x^p)^2 - (1 + x^2)^p >= 0: subadditivity with u = 1, v = x^2, r = p/2 "
               "gives (1 + x^2)^(p/2) <= 1 + x^p; square both (non-negative) sides",
               from_sub and sp.powsimp((x ** 2) ** (p / 2), force=True) == x ** p, f"h = {h}")
    cert.check("p = 1: h = 2x >= 0; p = 2: h = 0 identically (equality for every a at p = 2)",
               sp.expand(h.subs(p, 1)) == 2 * x and sp.expand(h.subs(p, 2)) == 0)
    cert.check("induction on n: (z_1 + ... + z_n + z)^r <= (z_1 + ... + z_n)^r + z^r "
               "<= z_1^r + ... + z_n^r + z^r (subadditivity, then the hypothesis)", subadd)

    # 4. numerics at 30 digits
    rng = np.random.default_rng(21)
    worst = worst_strict = mp.inf
    with mp.workdps(DIGITS):
        for _ in range(400):
            n = int(rng.integers(2, 7))
            avals = [mp.mpf(float(v_)) for v_ in rng.exponential(1.0, n)]
            if rng.uniform() < 0.3:
                avals[int(rng.integers(n))] = mp.mpf(0)
            pv = mp.mpf(float(rng.uniform(0, p_upper))) or mp.mpf("0.5")
            lhs = mp.fsum(ai ** 2 for ai in avals) ** pv
            rhs = mp.fsum(ai ** pv for ai in avals) ** 2
            worst = min(worst, (rhs - lhs) / rhs)
            if sum(ai > 0 for ai in avals) >= 2 and pv < 2:
                worst_strict = min(worst_strict, (rhs - lhs) / rhs)
        grid_min = mp.inf
        for pv in (mp.mpf("0.05"), mp.mpf("0.5"), mp.mpf(1), mp.mpf("1.5"), mp.mpf("1.99")):
            for xv in [mp.mpf(10) ** e for e in range(-8, 9)]:
                hv = (1 + xv ** pv) ** 2 - (1 + xv ** 2) ** pv
                grid_min = min(grid_min, hv)
        p3 = (mp.mpf(1) + 1) ** 3 - (mp.mpf(1) + 1) ** 2  # a = (1, 1), p = 3: lhs - rhs
    cert.check(f"30 digits, 400 random points (n = 2..6, some a_i = 0, 0 < p < {p_upper:g}): "
               "rhs - lhs >= 0", bool(worst >= -mp.mpf("1e-25")),
               f"min (rhs - lhs)/rhs = {mp.nstr(worst, 3)}")
    cert.check("h(x) >= 0 on x = 1e-8..1e8 for p = 0.05, 0.5, 1, 1.5, 1.99", bool(grid_min >= 0),
               f"min h = {mp.nstr(grid_min, 3)}")
    cert.check("p <= 2 is sharp: p = 3, a = (1, 1) gives lhs - rhs = 2^3 - 2^2 = 4 > 0", p3 == 4)

    # 5. equality cases
    single = sp.simplify((a1 ** 2) ** p - (a1 ** p) ** 2)
    cert.check("one nonzero a_i (a = (a1, 0, ..., 0), or n = 1): (a1^2)^p = (a1^p)^2 exactly, "
               "so the "
               "strict '<' of (21) is false", single == 0, f"lhs - rhs = {single}")
    cert.check("p = 2: (sum a_i^2)^2 = (sum a_i^2)^2 for every a: equality (the paper excludes "
               "p = 2; "
               "the usable range is 0 < p <= 2)",
               sp.simplify(L2.subs(p, 2) - R2.subs(p, 2)) == 0)
    cert.check("strict '<' holds exactly when at least two a_i are nonzero and p < 2 "
               "(strict subadditivity, r = p/2 < 1)", subadd and bool(worst_strict > 0),
               f"min (rhs - lhs)/rhs over those random points = {mp.nstr(worst_strict, 3)}")

    cert.conclude(
        "corrected",
        "holds with <= for a_i >= 0 and 0 < p <= 2 (fails for p > 2); equality at one nonzero a_i "
        "(and for all a at p = 2), so the strict < is false there; strict only with >= 2 nonzero "
        "a_i and p < 2")
    return cert


if __name__ == "__main__":
    raise SystemExit(main(prove))

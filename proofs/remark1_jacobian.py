"""Remark 1, (26)-(27): the Jacobian of the adaptive law (14) and its growth near eps = 0.

Certifies, for eps != 0 (signs symbolic, |eps| > 0):

1. with eps = v^T Phi - (f + g) (9), d eps/d v_i = phi_i, and the derived d v_i'/d v_i of (14)
   equals (27) as printed: ``-lambda1 phi_i^2 - lambda2 alpha1 phi_i^2 /
   (alpha2 |eps|^((alpha2 - alpha1)/alpha2))``;
2. both terms are <= 0 (strictly < 0 for phi_i != 0): the linearisation is stable;
3. |J| strictly decreases in |eps| (alpha2 > alpha1), and |J| -> oo as eps -> 0: "the closer
   to the minimum, the faster" -- with the caveat that at eps = 0 itself (14) is not
   Lipschitz and has no Jacobian (the scalar error dynamics converge in finite time);
4. the compiled adaptive rate r(eps) of the simulator matches (14) at random points, and a
   central difference of v_i' matches (27).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from fvsafc.control import laws as control_law
from fvsafc.derive import symbolic
from fvsafc.derive.symbolic import alpha1, alpha2, eps, phi_i
from fvsafc.theory.certificate import Certificate, main


def _vdot(dv, e, ph, l1, l2, a1, a2):
    """v_i' of (14) when v_i moves by dv from where eps = e, with d eps/d v_i = phi_i = ph."""
    return -(l1 * (e + ph * dv) + l2 * math.copysign(
        abs(e + ph * dv) ** (a1 / a2), e + ph * dv)) * ph


def prove() -> Certificate:
    """Certify Remark 1: the Jacobian of (14) is (27) and |J| grows without bound as eps -> 0.

    Returns
    -------
    Certificate
        Verdict ``proved`` (for eps != 0) when every step holds.
    """
    cert = Certificate("Remark 1: the Jacobian of (14) is (27), growing without bound as eps -> 0",
                       "Remark 1, (26)-(27)")
    derived = symbolic.adaptive_law_jacobian()
    printed = symbolic.paper_adaptive_jacobian()
    cert.check("d v_i'/d v_i of (14), with d eps/d v_i = phi_i, derived by sympy", True,
               f"J = {derived}")
    cert.check("derived Jacobian equals (27) as printed (eps != 0)",
               sp.simplify(derived - printed) == 0)

    A = sp.Symbol("A", positive=True)          # |eps|
    c = sp.Symbol("c", positive=True)          # alpha2 - alpha1 > 0
    J = printed.subs(sp.Abs(eps), A).subs(alpha2, alpha1 + c)
    terms = sp.Add.make_args(sp.expand(J))
    cert.check("each term of (27) is <= 0 (a stable linearisation)",
               all(sp.simplify(t).is_nonpositive for t in terms),
               ", ".join(map(str, terms)))
    slope = sp.simplify(sp.diff(-J, A))
    cert.check("d|J|/d|eps| < 0: |J| grows as |eps| shrinks", bool(
        sp.simplify(slope / phi_i ** 2).is_negative), f"d|J|/d|eps| = {slope}")
    lim = sp.limit(-J.subs(phi_i, 1), A, 0, "+")
    cert.check("|J| -> oo as eps -> 0 (no Jacobian at eps = 0: (14) is not Lipschitz there)",
               lim == sp.oo, f"limit = {lim}")

    rng = np.random.default_rng(27)
    rate = control_law.law_module().adaptive_rate
    worst_rate = worst_fd = 0.0
    for _ in range(200):
        e = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-3, 2))
        ph = float(rng.uniform(0.01, 1))
        l1, l2 = (float(x) for x in rng.uniform(0.01, 10, 2))
        a1, a2 = [(1, 3), (3, 5), (1, 5), (5, 7)][int(rng.integers(4))]
        ref = l1 * e + l2 * math.copysign(abs(e) ** (a1 / a2), e)
        worst_rate = max(worst_rate, abs(rate(e, l1, l2, a1, a2) - ref) / abs(ref))
        h = 1e-5 * abs(e) / ph
        fd = (_vdot(h, e, ph, l1, l2, a1, a2) - _vdot(-h, e, ph, l1, l2, a1, a2)) / (2 * h)
        j27 = -l1 * ph ** 2 - l2 * a1 * ph ** 2 / (a2 * abs(e) ** ((a2 - a1) / a2))
        worst_fd = max(worst_fd, abs(fd - j27) / abs(j27))
    cert.check("compiled adaptive rate equals (14) at 200 random points (rel. err <= 1e-12)",
               bool(worst_rate <= 1e-12), f"max rel. error {worst_rate:.2e}")
    cert.check("central differences of v_i' equal (27) at 200 random points (rel. err <= 1e-6)",
               bool(worst_fd <= 1e-6), f"max rel. error {worst_fd:.2e}")
    cert.conclude("proved", "(27) is the Jacobian of (14) for eps != 0; |J| grows without bound "
                  "as eps -> 0, where (14) has no Jacobian")
    return cert


if __name__ == "__main__":
    raise SystemExit(main(prove))

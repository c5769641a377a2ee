"""Control law (15) <=> closed loop (22), derived from surface (2).

Certifies, in sign-case form (e, e', s nonzero, signs symbolic):

1. the time derivative of (2), computed by sympy, is the s' printed below (4);
2. its input gain N = ds'/de'' is mu2 sigma2 |e'|^(mu2-1);
3. the law *solved* from the design target s' = -N (k1 sig(s)^omega1 + k2 sig(s)^omega2) with
   the nominal model e'' = fhat + ghat + u - xdd equals (15) as printed;
4. substituting it with the true plant e'' = f + g + d + u - xdd gives (22) as printed;
5. conversely s'(u) - (22) = N (u - u_(15)) for every u, so (22) holds iff u = (15) wherever
   N != 0, i.e. e' != 0; on e' = 0 both sides of (22) vanish for any u;
6. the compiled numba law and the casadi function equal the sympy expression at random points.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from fvsafc.control import laws as control_law
from fvsafc.derive import symbolic
from fvsafc.derive.symbolic import d, eddot, edot, f, g, mu2, u, xdd
from fvsafc.theory.certificate import Certificate, main


def _case_zero(expr: sp.Expr) -> bool:
    return symbolic.equal_in_all_cases(expr, sp.Integer(0))


def prove() -> Certificate:
    """Certify (15) <=> (22): the derived law equals (15) and gives (22), and only it does.

    Returns
    -------
    Certificate
        Verdict ``proved`` when every step holds.
    """
    cert = Certificate("Control law (15) turns surface (2) into closed loop (22), and only "
                       "(15) does", "Section 2: (2)-(4), (15), (22)")
    der = symbolic.derive_control_law("fast_terminal", "two_power")
    for step in der.steps:
        label, _, expr = step.partition(": ")
        cert.check("derivation: " + label, True, expr)

    cert.check("s' of (2) by differentiation equals the printed s'",
               symbolic.equal_in_all_cases(der.sdot, symbolic.paper_sdot()),
               f"derived: {der.sdot}")
    gain = mu2 * symbolic.sigma2 * sp.Abs(edot) ** (mu2 - 1)
    cert.check("input gain N = ds'/de'' = mu2 sigma2 |e'|^(mu2-1)",
               sp.expand(der.input_gain - gain) == 0, f"N = {der.input_gain}")

    paper_u = symbolic.paper_control_law()
    cert.check("solved law equals (15) term by term", sp.expand(der.u - paper_u) == 0,
               f"u = {der.u}")
    cert.check("solved law equals (15) in every sign case of e, e', s",
               symbolic.equal_in_all_cases(der.u, paper_u))

    paper_cl = symbolic.paper_closed_loop()
    cert.check("closed loop under (15) equals (22), Delta = f + g + d - fhat - ghat",
               symbolic.equal_in_all_cases(der.closed_loop, paper_cl),
               f"s' = {sp.factor(der.closed_loop)}")

    sdot_u = der.sdot.subs(eddot, f + g + d + u - xdd)
    cert.check("converse: s'(u) - (22) = N (u - u_(15)) for every u (so (22) <=> (15) where "
               "e' != 0)",
               _case_zero(sdot_u - paper_cl - der.input_gain * (u - paper_u)))

    # On e' = 0, |e'|^(mu2-1) = 0 (mu2 > 1): write mu2 = 1 + m, m > 0, so sympy can decide it.
    m = sp.Symbol("m", positive=True)
    at_zero = paper_cl.subs(mu2, 1 + m).subs(edot, 0)
    cert.check("on e' = 0 the right side of (22) vanishes: s' = 0 there whatever s is",
               sp.simplify(at_zero) == 0,
               "so the reaching argument has no decrease of s^2 where e' = 0 (k1bar = k2bar = 0)")

    # Numerical agreement of the generated code with the sympy expression.
    rng = np.random.default_rng(20221)
    args = control_law.law_arguments("fast_terminal", "two_power")
    fn_u = sp.lambdify(args, der.u, modules="mpmath")
    numba_u = control_law.law_function("fast_terminal", "two_power")
    casadi_u = control_law.casadi_law("fast_terminal", "two_power")
    worst_numba = worst_casadi = 0.0
    for _ in range(200):
        state = rng.uniform(-2, 2, 6)
        params = [rng.uniform(0.05, 2), rng.uniform(0.005, 0.5)]
        mu2v = rng.uniform(1.01, 1.99)
        params += [mu2v + rng.uniform(0.01, 1.0), mu2v, rng.uniform(1, 300), rng.uniform(1, 300),
                   rng.uniform(1.01, 2.99), rng.uniform(0.01, 0.99)]
        vals = [float(x) for x in np.concatenate([state, params])]
        ref = float(fn_u(*vals))
        scale = max(1.0, abs(ref))
        worst_numba = max(worst_numba, abs(numba_u(*vals) - ref) / scale)
        worst_casadi = max(worst_casadi, abs(float(casadi_u(*vals, 0.0)[1]) - ref) / scale)
    cert.check("compiled numba law equals the sympy law at 200 random points (rel. err <= 1e-12)",
               bool(worst_numba <= 1e-12), f"max rel. error {worst_numba:.2e}")
    cert.check("casadi law equals the sympy law at 200 random points (rel. err <= 1e-12)",
               bool(worst_casadi <= 1e-12), f"max rel. error {worst_casadi:.2e}")

    cert.conclude("proved", "(15) is the unique law giving (22) where e' != 0; on e' = 0, s' = 0")
    return cert


if __name__ == "__main__":
    raise SystemExit(main(prove))

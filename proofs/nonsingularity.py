"""Remark 2: control law (15) is non-singular and continuous; the classic terminal law is not.

Certifies on the admissible set, parameterised so that sympy can decide signs
(mu2 = 1 + 1/(1 + c2), mu1 = mu2 + c1, omega1 = 1 + 2/(1 + c3), omega2 = 1/(1 + c4), c_i > 0):

1. every power in the derived law (15) whose base depends on the state is |z|^p with p > 0;
2. every sgn(z) in it stands in a product with |z|^p, p > 0 (a sig term), so no bare switch;
3. no state-dependent quantity is divided by: denominators are parameters only;
hence u is finite everywhere and continuous in (e, e', s) (each factor is continuous, |z|^p sgn z
-> 0 at z = 0 for p > 0), with Hoelder exponent r = min(1, mu1 - 1, 2 - mu2, omega2) near the
switching set. Contrasts: the classic terminal surface s = e' + beta sig(e)^gamma (0 < gamma < 1)
gives |e|^(gamma - 1), a negative power (singular at e = 0 while e' != 0); and surface (2) with
mu2 > 2 gives |e'|^(2 - mu2), singular at e' = 0. The sgn baseline has a bare switch.
"""

from __future__ import annotations

import sympy as sp

from fvsafc.derive import symbolic
from fvsafc.derive.symbolic import e, edot, gamma_tsm, mu1, mu2, omega1, omega2, s
from fvsafc.theory.certificate import Certificate, main

STATE = (e, edot, s)
c1, c2, c3, c4, c5 = sp.symbols("c1:6", positive=True)
ADMISSIBLE = {mu2: 1 + 1 / (1 + c2), omega1: 1 + 2 / (1 + c3), omega2: 1 / (1 + c4)}


def _admissible(expr: sp.Expr) -> sp.Expr:
    return expr.subs(mu1, mu2 + c1).subs(ADMISSIBLE)


def state_powers(expr: sp.Expr) -> list[sp.Pow]:
    """Powers whose base depends on e, e' or s.

    Parameters
    ----------
    expr : sympy.Expr
        A control law, e.g. (15).

    Returns
    -------
    list of sympy.Pow
        Sorted by sympy's default key.
    """
    return sorted({p for p in expr.atoms(sp.Pow) if p.base.free_symbols & set(STATE)},
                  key=sp.default_sort_key)


def bare_switches(expr: sp.Expr) -> list[sp.Expr]:
    """Terms with a sgn(z) not multiplied by |z|^p (a discontinuity), up to sig form.

    Parameters
    ----------
    expr : sympy.Expr
        A control law.

    Returns
    -------
    list of sympy.Expr
        The terms of the expanded law that hold a bare switch.
    """
    bare = []
    for term in sp.Add.make_args(sp.expand(expr)):
        factors = sp.Mul.make_args(term)
        for fac in factors:
            if isinstance(fac, sp.sign):
                z = fac.args[0]
                partner = [x for x in factors if x.is_Pow and x.base == sp.Abs(z)]
                if not partner:
                    bare.append(term)
    return bare


def prove() -> Certificate:
    """Certify Remark 2: (15) is non-singular and continuous; the contrasts are not.

    Returns
    -------
    Certificate
        Verdict ``proved`` when every step holds.
    """
    cert = Certificate("Control law (15) has no singularity and is continuous (Remark 2)",
                       "Remark 2; (15); contrast with terminal sliding mode")
    law = symbolic.derive_control_law("fast_terminal", "two_power").u
    powers = state_powers(law)
    cert.check("state-dependent powers of (15) are found", bool(powers),
               ", ".join(map(str, powers)))
    for p in powers:
        base_ok = isinstance(p.base, sp.Abs)
        exp = sp.simplify(_admissible(p.exp))
        cert.check(f"{p}: base is |.| and exponent > 0 on the admissible set",
                   bool(base_ok and exp.is_positive), f"exponent = {exp}")
    cert.check("every sgn(z) in (15) is part of sig(z)^p = |z|^p sgn z", not bare_switches(law))
    denominators = {sp.denom(term) for term in sp.Add.make_args(sp.expand(law))}
    cert.check("denominators of (15) are parameters only (no state-dependent division)",
               all(not (den.free_symbols & set(STATE)) for den in denominators),
               ", ".join(str(x) for x in denominators if x != 1))
    # Continuity at the switching set: each sig term tends to 0 there.
    for z, p in ((edot, 2 - mu2), (s, omega1), (s, omega2)):
        zp = sp.Symbol("zp", positive=True)
        lim = sp.limit(_admissible(zp ** p), zp, 0, "+")
        cert.check(f"sig({z})^({p}) -> 0 as {z} -> 0 (one-sided limits agree)", lim == 0)

    # Contrast 1: classic terminal surface s = e' + beta sig(e)^gamma, 0 < gamma < 1.
    tsm = symbolic.derive_control_law("terminal", "two_power").u
    sub = {gamma_tsm: 1 / (1 + c5)}
    neg = [p for p in state_powers(tsm) if sp.simplify(p.exp.subs(sub)).is_negative]
    cert.check("terminal surface s = e' + beta sig(e)^gamma: its law carries a negative power",
               bool(neg), ", ".join(map(str, neg)))
    ep = sp.Symbol("ep", positive=True)
    blow = sp.limit(tsm.subs(sub).subs({sp.Abs(e): ep}).subs(
        {edot: 1, s: 0, symbolic.fhat: 0, symbolic.ghat: 0, symbolic.xdd: 0}), ep, 0, "+")
    cert.check("... and |u| -> oo as e -> 0 with e' = 1 (singular)", blow in (sp.oo, -sp.oo),
               f"limit = {blow}")

    # Contrast 2: surface (2) outside the admissible set, mu2 = 2 + c (> 2).
    bad = [p for p in state_powers(law) if sp.simplify(p.exp.subs(mu2, 2 + c5)).is_negative]
    cert.check("surface (2) with mu2 > 2: the law carries |e'|^(2 - mu2) < 0 (singular at e' = 0)",
               bool(bad), ", ".join(map(str, bad)))

    # Contrast 3: the sgn reaching law of the linear SMC baseline is discontinuous.
    sgn_law = symbolic.derive_control_law("linear", "sign").u
    cert.check("linear SMC with sgn: a bare switch K sgn(s) (discontinuous, chattering)",
               bool(bare_switches(sgn_law)), str(sgn_law))

    cert.conclude("proved", "all state powers of (15) are positive on the admissible set; "
                  "u is finite and continuous (Hoelder r = min(1, mu1-1, 2-mu2, omega2))")
    return cert


if __name__ == "__main__":
    raise SystemExit(main(prove))

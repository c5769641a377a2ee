"""Symbolic core: the single source of every sliding-mode expression that runs.

The derivation follows the paper's Section 2 step by step, in sympy:

1. the surface (2) (or a baseline surface) in the tracking error ``e`` and its rate ``edot``;
2. its time derivative s' by differentiation, done in *sign-case form*: ``e = se*E`` with
   ``E = |e| > 0`` and a sign symbol ``se`` with ``se**2 = 1`` (likewise for ``edot``), so that
   ``sig(z)^p = |z|^p sgn z`` becomes the smooth monomial ``sz*Z**p``;
3. the control law, by **solving** the design target ``s' = -N(edot) R(s)`` for ``u`` with the
   nominal model ``e'' = fhat + ghat + u - xdd``, where ``N = ds'/de''`` is the input gain of the
   surface (``mu2 sigma2 |e'|^(mu2-1)`` for (2)) and ``R`` the reaching law;
4. the closed loop (22), by substituting the law into s' with the true
   ``e'' = f + g + d + u - xdd``.

Back in generic form, ``sgn(z)*|z|**p`` is written ``sig(z, p)``; the resulting expressions are
those the simulator compiles (:mod:`fvsafc.codegen.printer`) and the proofs in ``proofs/``
check against the paper's printed formulas (15) and (22).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from functools import cache

import sympy as sp

__all__ = ["sig", "sat", "SYMBOLS", "SURFACES", "REACHING_LAWS", "ControlLawDerivation",
           "derive_control_law", "paper_control_law", "paper_closed_loop", "paper_sdot",
           "to_case_form", "from_case_form", "equal_in_all_cases", "adaptive_law_rate",
           "adaptive_law_jacobian", "paper_adaptive_jacobian"]

# ----------------------------------------------------------------------------- symbols
t = sp.Symbol("t", real=True)
e, edot, eddot, s = sp.symbols("e edot eddot s", real=True)
f, g, d, fhat, ghat, xdd, u = sp.symbols("f g d fhat ghat xdd u", real=True)
sigma1, sigma2, mu1, mu2 = sp.symbols("sigma1 sigma2 mu1 mu2", positive=True)
k1, k2, omega1, omega2 = sp.symbols("k1 k2 omega1 omega2", positive=True)
c_lin, k_lin, K, Phi = sp.symbols("c k K Phi", positive=True)
beta, gamma_tsm = sp.symbols("beta gamma", positive=True)
eps, phi_i = sp.symbols("epsilon phi_i", real=True)
lambda1, lambda2, alpha1, alpha2 = sp.symbols("lambda1 lambda2 alpha1 alpha2", positive=True)

# Case-form variables: magnitudes (positive) and signs (squares to one).
E, Ed, S = sp.symbols("E E_d S", positive=True)
se, sed, ss = sp.symbols("s_e s_ed s_s", real=True, nonzero=True)
_A_eps = sp.Symbol("A", positive=True)
_s_eps = sp.Symbol("s_eps", real=True, nonzero=True)
_E_t = sp.Function("E", positive=True)(t)
_Ed_t = sp.Function("E_d", positive=True)(t)

SYMBOLS: dict[str, sp.Symbol] = {
    sym.name: sym
    for sym in (t, e, edot, eddot, s, f, g, d, fhat, ghat, xdd, u, sigma1, sigma2, mu1, mu2,
                k1, k2, omega1, omega2, c_lin, k_lin, K, Phi, beta, gamma_tsm, eps, phi_i,
                lambda1, lambda2, alpha1, alpha2)
}


def sig(z: sp.Expr, p: sp.Expr) -> sp.Expr:
    """``sig(z)^p = |z|^p sgn(z)``, (3)-(4).

    Parameters
    ----------
    z : sympy.Expr
        Argument, e.g. the tracking error ``e``, its rate ``edot`` or the surface ``s``.
    p : sympy.Expr
        Exponent, e.g. ``mu1``, ``mu2``, ``omega1`` or ``alpha1/alpha2``.

    Returns
    -------
    sympy.Expr
        ``Abs(z)**p * sign(z)``.
    """
    return sp.Abs(z) ** p * sp.sign(z)


def sat(z: sp.Expr) -> sp.Expr:
    """Unit saturation ``sat(z) = min(1, max(-1, z))`` of the boundary-layer baselines.

    Parameters
    ----------
    z : sympy.Expr
        Argument, e.g. ``s/Phi`` of the saturation reaching law.

    Returns
    -------
    sympy.Expr
        ``Min(1, Max(-1, z))``.
    """
    return sp.Min(1, sp.Max(-1, z))


# ----------------------------------------------------------------------------- families
#: Surfaces in (e, edot): name -> (expression, parameter symbols).
SURFACES: dict[str, tuple[sp.Expr, tuple[sp.Symbol, ...]]] = {
    # (2): nonsingular fast terminal sliding surface of the paper.
    "fast_terminal": (e + sigma1 * sig(e, mu1) + sigma2 * sig(edot, mu2),
                      (sigma1, sigma2, mu1, mu2)),
    # Linear surface of the SMC and GD-fuzzy baselines, s = e' + c e.
    "linear": (edot + c_lin * e, (c_lin,)),
    # Classic terminal sliding surface s = e' + beta sig(e)^gamma, 0 < gamma < 1: the contrast
    # for Remark 2 (its law carries |e|^(gamma-1), a negative power).
    "terminal": (edot + beta * sig(e, gamma_tsm), (beta, gamma_tsm)),
}

#: Reaching laws R(s): name -> (expression, parameter symbols). Design target s' = -N R(s).
REACHING_LAWS: dict[str, tuple[sp.Expr, tuple[sp.Symbol, ...]]] = {
    "two_power": (k1 * sig(s, omega1) + k2 * sig(s, omega2), (k1, k2, omega1, omega2)),
    "linear": (k_lin * s, (k_lin,)),
    "saturation": (K * sat(s / Phi), (K, Phi)),
    "sign": (K * sp.sign(s), (K,)),
}


# ----------------------------------------------------------------------------- case form
def to_case_form(expr: sp.Expr) -> sp.Expr:
    """Rewrite ``expr`` in sign-case variables: ``e = se*E``, ``edot = sed*E_d``, ``s = ss*S``.

    Valid wherever e, e' and s are nonzero; the signs are kept symbolic, so one expression
    covers all eight sign cases at once.

    Parameters
    ----------
    expr : sympy.Expr
        Expression in ``e``, ``edot`` and ``s``, which may hold ``Abs`` and ``sign`` of them
        (as :func:`sig` writes them).

    Returns
    -------
    sympy.Expr
        The same expression in the magnitudes ``E``, ``E_d``, ``S`` (positive) and the sign
        symbols ``s_e``, ``s_ed``, ``s_s``, expanded, with ``sz**2 = 1`` applied.
    """
    out = expr.subs({sp.Abs(e): E, sp.sign(e): se, sp.Abs(edot): Ed, sp.sign(edot): sed,
                     sp.Abs(s): S, sp.sign(s): ss})
    out = out.subs({e: se * E, edot: sed * Ed, s: ss * S})
    return _reduce_signs(out)


def from_case_form(expr: sp.Expr) -> sp.Expr:
    """Inverse of :func:`to_case_form`: back to ``e, edot, s`` with ``sig(z, p)`` collected.

    Each monomial is rebuilt from its powers: a magnitude ``Z`` with total exponent ``p`` and
    its sign symbol with odd total power become ``sig(z, p)`` (``z`` itself when p = 1), with
    even power ``|z|**p``. Exponents are summed symbolically, so ``E**mu1 / E`` becomes
    ``|e|**(mu1 - 1)``.

    Parameters
    ----------
    expr : sympy.Expr
        Expression in the case-form variables ``E``, ``E_d``, ``S`` and the sign symbols
        ``s_e``, ``s_ed``, ``s_s``; every sign symbol must appear with integer powers.

    Returns
    -------
    sympy.Expr
        A sum of monomials in ``e``, ``edot`` and ``s``, with ``sig(z, p)`` and ``|z|**p``.

    Raises
    ------
    ValueError
        If a sign symbol carries a non-integer power.
    """
    return _fold(expr, ((E, se, e), (Ed, sed, edot), (S, ss, s)))


def _fold(expr: sp.Expr, pairs) -> sp.Expr:
    terms = sp.Add.make_args(sp.expand(_reduce_signs(expr), power_exp=False))
    return sp.Add(*[_fold_term(term, pairs) for term in terms])


def _fold_term(term: sp.Expr, pairs) -> sp.Expr:
    powers = dict(term.as_powers_dict())
    out = []
    for mag, sgn, var in pairs:
        p = sp.simplify(powers.pop(mag, sp.Integer(0)))
        parity = powers.pop(sgn, sp.Integer(0))
        if not parity.is_Integer:
            raise ValueError(f"sign symbol {sgn} with non-integer power {parity} in {term}")
        odd = int(parity) % 2 == 1
        if odd:
            out.append(var if p == 1 else sig(var, p))
        elif p != 0:
            out.append(sp.Abs(var) ** p)
    # Function arguments (Min, Max, sign, ...) hold case variables of their own.
    rest = sp.Mul(*[(b.func(*[_fold(a, pairs) for a in b.args]) if b.args and not b.is_Atom
                     else b) ** x for b, x in powers.items()])
    return rest * sp.Mul(*out)


def _reduce_signs(expr: sp.Expr) -> sp.Expr:
    """Apply ``sz**2 = 1`` to every sign symbol (odd powers keep one factor)."""
    signs = (se, sed, ss, _s_eps)
    expr = sp.expand(expr, power_exp=False)
    return expr.replace(
        lambda x: x.is_Pow and x.base in signs and x.exp.is_Integer,
        lambda x: x.base ** (int(x.exp) % 2),
    )


def equal_in_all_cases(a: sp.Expr, b: sp.Expr) -> bool:
    """True if ``a == b`` identically in case form (every sign of e, e', s; magnitudes > 0).

    Parameters
    ----------
    a, b : sympy.Expr
        Expressions in ``e``, ``edot`` and ``s`` (e.g. the derived law and the printed (15)).

    Returns
    -------
    bool
        True if ``to_case_form(a) - to_case_form(b)`` simplifies to zero in each of the eight
        sign cases of ``(e, e', s)``.
    """
    diff = to_case_form(a) - to_case_form(b)
    for case in itertools.product((1, -1), repeat=3):
        sub = sp.expand(diff.subs(dict(zip((se, sed, ss), case))))
        if sp.simplify(sp.powsimp(sub, force=True)) != 0:
            return False
    return True


# ----------------------------------------------------------------------------- derivation
@dataclass(frozen=True)
class ControlLawDerivation:
    """Result of :func:`derive_control_law`; every field is a sympy expression.

    Attributes
    ----------
    surface, reaching : str
        Names of the surface and reaching law (keys of :data:`SURFACES`, :data:`REACHING_LAWS`).
    s : sympy.Expr
        The surface, e.g. (2).
    sdot : sympy.Expr
        Its derived time derivative in ``e, edot, eddot``.
    input_gain : sympy.Expr
        ``N = ds'/de''``; ``mu2 sigma2 |e'|^(mu2-1)`` for (2).
    target : sympy.Expr
        The design target ``-N R(s)``.
    u : sympy.Expr
        The control law solved from ``s' = target`` (equals (15) for the paper's pair).
    closed_loop : sympy.Expr
        s' under the law with the true plant, in terms of ``Delta = f + g + d - fhat - ghat``
        (equals (22) for the paper's pair).
    params : tuple of sympy.Symbol
        Surface parameters followed by reaching-law parameters.
    steps : tuple of str
        Human-readable record of the derivation, for certificates.
    """

    surface: str
    reaching: str
    s: sp.Expr
    sdot: sp.Expr
    input_gain: sp.Expr
    target: sp.Expr
    u: sp.Expr
    closed_loop: sp.Expr
    params: tuple[sp.Symbol, ...]
    steps: tuple[str, ...] = field(default=(), compare=False)

    @property
    def step_inputs(self) -> tuple[sp.Symbol, ...]:
        """Inputs of one control step: ``(e, edot, fhat, ghat, xdd)`` and :attr:`params`."""
        return (e, edot, fhat, ghat, xdd) + self.params

    def step_outputs(self) -> tuple[sp.Expr, sp.Expr]:
        """``(s, u)`` of one control step in :attr:`step_inputs`, the surface put for s in u.

        Evaluated together, the surface and the law share their powers (``|e|^mu1`` of (2)
        and ``|e|^(mu1 - 1)`` of (15); see :func:`fvsafc.codegen.printer.share_powers`).

        Returns
        -------
        tuple of sympy.Expr
            The surface, e.g. (2), and the control law, e.g. (15), with ``s`` replaced by it.
        """
        return self.s, self.u.xreplace({s: self.s})


def _derive_sdot(s_expr: sp.Expr) -> sp.Expr:
    """Differentiate a surface in (e, edot) along time, in case form; return generic form.

    With ``E(t) = |e|`` and ``E_d(t) = |e'|``: ``dE/dt = se*e' = se*sed*E_d`` and
    ``dE_d/dt = sed*e''``.
    """
    case = to_case_form(s_expr).subs({E: _E_t, Ed: _Ed_t})
    dcase = sp.diff(case, t).subs({sp.Derivative(_E_t, t): se * sed * _Ed_t,
                                  sp.Derivative(_Ed_t, t): sed * eddot})
    dcase = dcase.subs({_E_t: E, _Ed_t: Ed})
    return from_case_form(dcase)


@cache
def derive_control_law(surface: str = "fast_terminal",
                       reaching: str = "two_power") -> ControlLawDerivation:
    """Derive s', the control law and the closed loop for a surface and a reaching law.

    Parameters
    ----------
    surface : {"fast_terminal", "linear", "terminal"}
        ``fast_terminal`` is the paper's surface (2).
    reaching : {"two_power", "linear", "saturation", "sign"}
        ``two_power`` is the reaching part of control law (15).

    Returns
    -------
    ControlLawDerivation
    """
    try:
        s_expr, s_params = SURFACES[surface]
    except KeyError:
        raise ValueError(f"surface must be one of {sorted(SURFACES)}, got {surface!r}") from None
    try:
        r_expr, r_params = REACHING_LAWS[reaching]
    except KeyError:
        raise ValueError(
            f"reaching must be one of {sorted(REACHING_LAWS)}, got {reaching!r}") from None
    steps = [f"surface ({surface}): s = {s_expr}"]

    sdot_expr = _derive_sdot(s_expr)
    steps.append(f"differentiate along t (case form, signs symbolic): s' = {sdot_expr}")

    gain = sp.diff(sdot_expr, eddot)
    steps.append(f"input gain N = ds'/de'' = {gain}")

    target = -gain * r_expr
    nominal = sdot_expr.subs(eddot, fhat + ghat + u - xdd)
    # Solve in case form, where |e'| > 0 makes N invertible; then fold back into sig().
    sol = sp.solve(sp.Eq(to_case_form(nominal), to_case_form(target)), u, dict=True)
    if len(sol) != 1:
        raise RuntimeError(f"expected one solution for u, got {sol}")
    u_expr = from_case_form(sol[0][u])
    steps.append(f"solve s'(e'' = fhat + ghat + u - xdd) = -N R(s) for u: u = {u_expr}")

    true_sdot = sdot_expr.subs(eddot, f + g + d + u - xdd).subs(u, u_expr)
    closed = from_case_form(sp.expand(to_case_form(true_sdot)))
    steps.append(f"closed loop with e'' = f + g + d + u - xdd: s' = {closed}")

    return ControlLawDerivation(surface, reaching, s_expr, sdot_expr, gain, target, u_expr,
                                closed, s_params + r_params, tuple(steps))


# ----------------------------------------------------------------------------- paper forms
def paper_sdot() -> sp.Expr:
    """s' as the paper prints it below (4) (for comparison only).

    Returns
    -------
    sympy.Expr
        ``(1 + sigma1 mu1 |e|^(mu1-1)) e' + sigma2 mu2 |e'|^(mu2-1) e''`` in ``e``, ``edot``
        and ``eddot``.
    """
    return (1 + sigma1 * mu1 * sp.Abs(e) ** (mu1 - 1)) * edot \
        + sigma2 * mu2 * sp.Abs(edot) ** (mu2 - 1) * eddot


def paper_control_law() -> sp.Expr:
    """Control law (15) exactly as printed (for comparison only; the derived law runs).

    Returns
    -------
    sympy.Expr
        ``u = -fhat - ghat + xdd - (1/(mu2 sigma2)) (1 + mu1 sigma1 |e|^(mu1-1)) sig(e')^(2-mu2)
        - k1 sig(s)^omega1 - k2 sig(s)^omega2``.
    """
    return (-fhat - ghat + xdd
            - (1 / (mu2 * sigma2)) * (1 + mu1 * sigma1 * sp.Abs(e) ** (mu1 - 1))
            * sig(edot, 2 - mu2)
            - k1 * sig(s, omega1) - k2 * sig(s, omega2))


def paper_closed_loop() -> sp.Expr:
    """Closed loop (22) as printed, with Delta = f + g + d - fhat - ghat.

    Returns
    -------
    sympy.Expr
        ``s' = -mu2 sigma2 |e'|^(mu2-1) (k1 sig(s)^omega1 + k2 sig(s)^omega2 - Delta)``.
    """
    delta = f + g + d - fhat - ghat
    return -mu2 * sigma2 * sp.Abs(edot) ** (mu2 - 1) * (
        k1 * sig(s, omega1) + k2 * sig(s, omega2) - delta)


# ----------------------------------------------------------------------------- adaptive law
def adaptive_law_rate() -> sp.Expr:
    """Scalar factor r(eps) of adaptive law (14): ``v' = -r(eps) Phi``.

    ``r = lambda1 eps + lambda2 sig(eps)^(alpha1/alpha2)``.

    Returns
    -------
    sympy.Expr
        ``r`` in the symbols ``epsilon`` (eps of (9)), ``lambda1``, ``lambda2``, ``alpha1``,
        ``alpha2``.
    """
    return lambda1 * eps + lambda2 * sig(eps, alpha1 / alpha2)


def adaptive_law_jacobian() -> sp.Expr:
    """Derived Jacobian ``d v_i'/d v_i`` of (14), with ``d eps/d v_i = phi_i`` (Remark 1).

    Computed for eps != 0 in case form (``eps = s_eps * |eps|``), then folded back.

    Returns
    -------
    sympy.Expr
        ``d v_i'/d v_i`` in ``epsilon`` and ``phi_i``; compare :func:`paper_adaptive_jacobian`.
    """
    rate = adaptive_law_rate().subs({sp.Abs(eps): _A_eps, sp.sign(eps): _s_eps})
    rate = rate.subs(eps, _s_eps * _A_eps)
    # v_i' = -rate * phi_i, d eps/d v_i = phi_i and d|eps|/d eps = s_eps.
    jac = -sp.diff(rate, _A_eps) * _s_eps * phi_i * phi_i
    return _fold(jac, ((_A_eps, _s_eps, eps),))


def paper_adaptive_jacobian() -> sp.Expr:
    """Jacobian (27) as printed.

    Returns
    -------
    sympy.Expr
        ``-lambda1 phi_i^2 - lambda2 alpha1 phi_i^2 / (alpha2 |eps|^((alpha2-alpha1)/alpha2))``.
    """
    return (-lambda1 * phi_i ** 2
            - lambda2 * alpha1 * phi_i ** 2
            / (alpha2 * sp.Abs(eps) ** ((alpha2 - alpha1) / alpha2)))

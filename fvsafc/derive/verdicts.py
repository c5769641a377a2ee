"""Verdicts on a derived control law at given gains: singular, continuous, Lemma 1 applicable.

For any (surface, reaching law) pair the symbolic core derives (:func:`derive_control_law`),
:func:`law_verdicts` reads the law u at the given gains term by term:

- a factor ``|x|^p`` with ``p < 0`` (x one of e, e', s) makes u unbounded as x -> 0: the law is
  *singular* there (the classic terminal surface's ``|e|^(gamma - 1)``, the contrast of
  Remark 2);
- a factor ``sign(x)`` without a positive power of ``|x|`` in the same term makes u jump at
  x = 0: *discontinuous* (the sgn reaching law, chattering);
- otherwise u is continuous, Hoelder with exponent r = min(1, every positive p) on bounded
  sets (the saturation's min/max are Lipschitz); for (2) with (15) this is Remark 2's
  r = min(1, mu1 - 1, 2 - mu2, omega2).

Lemma 1 (16)-(20) concerns the two-power reaching law; its (20) is defined for omega1 > 1
(a = (1 + omega1)/2 > 1) with 0 < omega2 < 1.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from fvsafc.derive.symbolic import derive_control_law, e, edot, s

__all__ = ["law_verdicts"]

_VARIABLES = {e: "e", edot: "e'", s: "s"}


def _factors(term: sp.Expr) -> list[sp.Expr]:
    return list(term.args) if isinstance(term, sp.Mul) else [term]


def law_verdicts(surface: str, reaching: str, surface_params: Sequence[float],
                 reaching_params: Sequence[float]) -> dict:
    """Singularity, continuity and Lemma 1 applicability of the derived law at these gains.

    Parameters
    ----------
    surface, reaching : str
        Keys of :data:`fvsafc.derive.symbolic.SURFACES` and
        :data:`~fvsafc.derive.symbolic.REACHING_LAWS`.
    surface_params, reaching_params : sequence of float
        The gains, in the order of the derivation's ``params``.

    Returns
    -------
    dict
        ``nonsingular`` (bool) with ``singular_at`` (the variables where u is unbounded and
        the exponent), ``continuous`` (bool) with ``jumps_at``, ``holder_exponent`` (r, None
        when not continuous), ``lemma1_applicable`` (bool) and ``lemma1_reason``.
    """
    d = derive_control_law(surface, reaching)
    values = dict(zip(d.params, (*surface_params, *reaching_params)))
    if len(values) != len(d.params):
        raise ValueError(f"{surface} + {reaching} takes {len(d.params)} gains "
                         f"{[p.name for p in d.params]}, got "
                         f"{len(surface_params) + len(reaching_params)}")
    u = sp.expand(d.u.xreplace({k: sp.Float(v) for k, v in values.items()}))
    singular, jumps, powers = {}, set(), [1.0]
    for term in sp.Add.make_args(u):
        pos, signs = set(), set()
        for fac in _factors(term):
            base, p = (fac.base, fac.exp) if isinstance(fac, sp.Pow) else (fac, sp.Integer(1))
            if isinstance(base, sp.Abs) and base.args[0] in _VARIABLES and p.is_number:
                x, p = base.args[0], float(p)
                if p < 0:
                    singular[_VARIABLES[x]] = min(p, singular.get(_VARIABLES[x], 0.0))
                elif p > 0:
                    pos.add(x)
                    powers.append(p)
            elif isinstance(fac, sp.sign) and fac.args[0] in _VARIABLES:
                signs.add(fac.args[0])
        jumps |= {_VARIABLES[x] for x in signs - pos}
    continuous = not singular and not jumps
    out = {"surface": surface, "reaching": reaching, "nonsingular": not singular,
           "singular_at": singular, "continuous": continuous, "jumps_at": sorted(jumps),
           "holder_exponent": min(1.0, *powers) if continuous else None}
    if reaching != "two_power":
        out.update(lemma1_applicable=False,
                   lemma1_reason=f"Lemma 1 concerns the two-power law, not {reaching!r}")
    else:
        k1, k2, w1, w2 = reaching_params
        ok = w1 > 1 and 0 < w2 < 1 and k1 > 0 and k2 > 0
        out.update(lemma1_applicable=bool(ok),
                   lemma1_reason="(20) defined: omega1 > 1, 0 < omega2 < 1" if ok else
                   f"(20) undefined: needs omega1 > 1 and 0 < omega2 < 1, got omega1 = "
                   f"{w1:g}, omega2 = {w2:g}")
    return out

"""Interval certificates: branch and bound with outward-rounded interval arithmetic
(``mpmath.iv``) over parameter boxes, ending in a certificate (every box decided) or a
counterexample box.

- :func:`branch_and_bound` and its result :class:`IntervalCertificate`;
- Lemma 2 (21): :func:`lemma2_reduced` (the reduction by homogeneity and symmetry),
  :func:`lemma2_reduction_holds` (its sympy check) and :func:`certify_lemma2`;
- the boundary layers (33)-(35): :func:`boundary_layer_reduced`,
  :func:`boundary_layer_reduction_holds` and :func:`certify_boundary_layer` over the normalised
  gains, and :func:`certify_layer_state_space` for given gains over the state space of (22),
  including the face e' = 0 where the strict decrease fails.
"""

from __future__ import annotations

import functools
import math
import time
from collections import Counter, deque
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass

import sympy as sp

from fvsafc.audit.strategies import fmt_num
from fvsafc.common.jsonsafe import json_safe
from fvsafc.derive import symbolic
from fvsafc.theory import bounds

__all__ = ["Box", "IntervalCertificate", "branch_and_bound", "lemma2_reduced",
           "lemma2_reduction_holds", "certify_lemma2", "boundary_layer_reduced",
           "boundary_layer_reduction_holds", "certify_boundary_layer",
           "certify_layer_state_space"]

#: A box: one ``(lo, hi)`` per variable.
Box = tuple[tuple[float, float], ...]


@dataclass
class IntervalCertificate:
    """Result of :func:`branch_and_bound`.

    Attributes
    ----------
    statement : str
    variables : tuple of str
    domain : Box
    certified : bool
        Every box of the domain was decided in favour of the statement.
    boxes : int
        Boxes examined (including those split).
    leaves : dict
        Decided boxes per rule (``direct``: the enclosure alone; ``monotone``: the enclosure of
        a derivative towards a face where the statement holds with equality).
    max_depth : int
    counterexample : Box or None
        A box on which the enclosure proves the statement false everywhere.
    undecided : int
        Boxes left when the budget ran out.
    seconds : float
    """

    statement: str
    variables: tuple[str, ...]
    domain: Box
    certified: bool
    boxes: int
    leaves: dict
    max_depth: int
    counterexample: Box | None
    undecided: int
    seconds: float

    def as_dict(self) -> dict:
        """The certificate in JSON types.

        Returns
        -------
        dict
            The fields; boxes as nested lists.
        """
        return json_safe(asdict(self))

    def summary(self) -> str:
        """The outcome in one line.

        Returns
        -------
        str
            Boxes and rules of a certificate, the counterexample box, or what is undecided.
        """
        if self.certified:
            rules = ", ".join(f"{v} {k}" for k, v in sorted(self.leaves.items()))
            return (f"certified on {self.boxes} boxes ({rules}; depth {self.max_depth})")
        if self.counterexample is not None:
            box = ", ".join(f"{n} in [{fmt_num(lo, 6)}, {fmt_num(hi, 6)}]"
                            for n, (lo, hi) in zip(self.variables, self.counterexample))
            return f"counterexample box after {self.boxes} boxes: {box}"
        return f"undecided: {self.undecided} boxes left after {self.boxes}"


def branch_and_bound(decide: Callable[[Box], str | None], domain: Box, variables: Sequence[str],
                     statement: str, *, max_boxes: int = 4000) -> IntervalCertificate:
    """Decide ``statement`` on ``domain`` by bisection.

    Parameters
    ----------
    decide : callable
        ``decide(box)`` returns a rule name (the statement holds on the box), ``"violated"``
        (it fails on the whole box) or None (undecided: the box is bisected along its widest
        side, widths measured relative to the domain).
    domain : Box
        The parameter box.
    variables : sequence of str
        Names of the box's coordinates.
    statement : str
        What is decided, in one line.
    max_boxes : int
        Budget of boxes examined.

    Returns
    -------
    IntervalCertificate
    """
    start = time.perf_counter()
    scale = [max(hi - lo, 1e-300) for lo, hi in domain]
    # Breadth first: a violating box is found at the coarsest level that shows it.
    stack = deque([(tuple(domain), 0)])
    leaves: Counter = Counter()
    boxes = depth_max = 0
    while stack:
        if boxes >= max_boxes:
            break
        box, depth = stack.popleft()
        boxes += 1
        depth_max = max(depth_max, depth)
        rule = decide(box)
        if rule == "violated":
            return IntervalCertificate(statement, tuple(variables), tuple(domain), False, boxes,
                                       dict(leaves), depth_max, box, len(stack),
                                       time.perf_counter() - start)
        if rule is not None:
            leaves[rule] += 1
            continue
        j = max(range(len(box)), key=lambda i: (box[i][1] - box[i][0]) / scale[i])
        lo, hi = box[j]
        mid = 0.5 * (lo + hi)
        for half in ((lo, mid), (mid, hi)):
            stack.append((box[:j] + (half,) + box[j + 1:], depth + 1))
    return IntervalCertificate(statement, tuple(variables), tuple(domain), not stack, boxes,
                               dict(leaves), depth_max, None, len(stack),
                               time.perf_counter() - start)


# ============================================================================= interval kernels
def _iv_function(args, expr):
    """Interval version of a sympy expression (mpmath.iv, outward rounding)."""
    from mpmath import iv

    return sp.lambdify(args, expr, modules=[{"log": iv.log, "exp": iv.exp, "sqrt": iv.sqrt,
                                              "Min": _iv_min, "Max": _iv_max}])


def _iv_min(a, b):
    from mpmath import iv

    a, b = iv.mpf(a), iv.mpf(b)
    return iv.mpf([min(a.a, b.a), min(a.b, b.b)])


def _iv_max(a, b):
    from mpmath import iv

    a, b = iv.mpf(a), iv.mpf(b)
    return iv.mpf([max(a.a, b.a), max(a.b, b.b)])


@contextmanager
def _iv_precision(prec: int):
    """Working precision (bits) of ``mpmath.iv`` inside the block."""
    from mpmath import iv

    old = iv.prec
    iv.prec = prec
    try:
        yield
    finally:
        iv.prec = old


def _iv_box(box):
    from mpmath import iv

    return [iv.mpf([lo, hi]) for lo, hi in box]


def _iv_abs(x):
    from mpmath import iv

    x = iv.mpf(x)
    if x.a >= 0:
        return x
    if x.b <= 0:
        return -x
    return iv.mpf([0, max(-x.a, x.b)])


def _iv_sign(x):
    from mpmath import iv

    x = iv.mpf(x)
    if x.a > 0:
        return iv.mpf(1)
    if x.b < 0:
        return iv.mpf(-1)
    if x.a == 0 and x.b == 0:
        return iv.mpf(0)
    return iv.mpf([-1, 1])


# ============================================================================= Lemma 2
def lemma2_reduced(n: int):
    """Lemma 2 (21) reduced by homogeneity and symmetry: a = (1, x_2, ..., x_n), x_j in [0, 1].

    The reduction is exact: ``F(t a) = t^(2p) F(a)`` for t > 0 and F is symmetric, so scaling
    the largest a_i to 1 loses nothing (a = 0 is the trivial 0 <= 0).

    Parameters
    ----------
    n : int
        Number of terms, >= 2.

    Returns
    -------
    xs : tuple of sympy.Symbol
        x_2 .. x_n.
    p : sympy.Symbol
    F : sympy.Expr
        ``(1 + sum x^p)^2 - (1 + sum x^2)^p``.
    dF : sympy.Expr
        dF/dp.
    """
    xs = sp.symbols(f"x2:{n + 1}", nonnegative=True)
    p = sp.Symbol("p", positive=True)
    F = (1 + sum(x ** p for x in xs)) ** 2 - (1 + sum(x ** 2 for x in xs)) ** p
    return xs, p, F, sp.diff(F, p)


def lemma2_reduction_holds(n: int) -> bool:
    """Sympy check of the facts :func:`certify_lemma2` rests on, for n terms.

    Homogeneity ``G(t a) = t^(2p) G(a)`` of ``G = (sum a^p)^2 - (sum a^2)^p`` and the face
    ``G(p = 2) = 0``.

    Parameters
    ----------
    n : int
        Number of terms.

    Returns
    -------
    bool
    """
    a = sp.symbols(f"a1:{n + 1}", positive=True)
    t, p = sp.symbols("t p", positive=True)
    G = (sum(x ** p for x in a)) ** 2 - (sum(x ** 2 for x in a)) ** p
    scaled = G.subs({x: t * x for x in a}, simultaneous=True)
    homog = sp.simplify(sp.powsimp(sp.expand_power_base(scaled - t ** (2 * p) * G, force=True),
                                   force=True)) == 0
    face = sp.simplify(G.subs(p, 2)) == 0
    return bool(homog and face)


def certify_lemma2(n: int, *, p_range: tuple[float, float] = (0.0, 2.0),
                   x_range: tuple[float, float] = (0.0, 1.0), strict: bool = False,
                   max_boxes: int = 4000, prec: int = 80) -> IntervalCertificate:
    """Certify Lemma 2 (21) for n terms by interval branch and bound.

    Non-strict (default): ``F >= 0`` on x in ``x_range``^(n-1), p in ``p_range``; a box is
    decided by ``direct`` (lower enclosure of F >= 0) or, if it touches p = 2, by ``monotone``
    (upper enclosure of dF/dp <= 0, so F >= F(p = 2) = 0). ``violated`` when the upper
    enclosure of F is < 0. Strict: ``F > 0`` by the direct rule only (use a domain away from
    the equality set x = 0, p = 2).

    Parameters
    ----------
    n : int
        Number of terms, >= 2.
    p_range, x_range : (float, float)
        The box of p and of each x_j.
    strict : bool
        Certify '>' instead of '>='.
    max_boxes : int
        Branch-and-bound budget.
    prec : int
        Interval precision (bits).

    Returns
    -------
    IntervalCertificate
    """
    xs, p, F, dF = lemma2_reduced(n)
    f_iv = _iv_function(xs + (p,), F)
    d_iv = _iv_function(xs + (p,), dF)
    p_face = p_range[1] == 2.0 and not strict

    def decide(box):
        with _iv_precision(prec):
            args = _iv_box(box)
            val = f_iv(*args)
            if (val.a > 0) if strict else (val.a >= 0):
                return "direct"
            if val.b < 0:
                return "violated"
            if p_face and box[-1][1] == 2.0 and d_iv(*args).b <= 0:
                return "monotone"
        return None

    rel = ">" if strict else ">="
    statement = (f"(1 + sum_j x_j^p)^2 - (1 + sum_j x_j^2)^p {rel} 0 for n = {n}, "
                 f"x_j in [{fmt_num(x_range[0], 6)}, {fmt_num(x_range[1], 6)}], "
                 f"p in [{fmt_num(p_range[0], 6)}, {fmt_num(p_range[1], 6)}]")
    domain = tuple([x_range] * (n - 1) + [p_range])
    return branch_and_bound(decide, domain, [str(x) for x in xs] + ["p"], statement,
                            max_boxes=max_boxes)


# ============================================================================= (33)-(35)
def boundary_layer_reduced():
    """Normalised reaching margin of (33)-(35) and its symbolic reduction.

    For |s| = r and |Delta| <= D the worst case of (22) is ``s s' = -N r (k1 r^w1 + k2 r^w2 -
    D)``. With ``k1 = D delta1^-w1``, ``k2 = D delta2^-w2`` ((33), (34)), ``t = ln(delta2 /
    delta1)``, ``delta = min(delta1, delta2)`` and ``r = delta e^lam`` (lam >= 0: outside the
    layer) the margin divided by D is

        g = exp(w1 (min(t, 0) + lam)) + exp(w2 (lam - max(t, 0))) - 1.

    Returns
    -------
    symbols : tuple of sympy.Symbol
        ``(w1, w2, t, lam)``.
    g : sympy.Expr
        The normalised margin.
    """
    w1, w2, lam = sp.symbols("omega1 omega2 lam", nonnegative=True)
    t = sp.Symbol("t", real=True)
    g = sp.exp(w1 * (sp.Min(t, 0) + lam)) + sp.exp(w2 * (lam - sp.Max(t, 0))) - 1
    return (w1, w2, t, lam), g


def boundary_layer_reduction_holds() -> bool:
    """Sympy check that g of :func:`boundary_layer_reduced` equals (k1 r^w1 + k2 r^w2 - D)/D
    in both cases delta1 <= delta2 and delta2 <= delta1 (used by :func:`certify_boundary_layer`).

    Returns
    -------
    bool
    """
    (w1, w2, t, lam), g = boundary_layer_reduced()
    D, d1 = sp.symbols("D delta1", positive=True)
    ok = True
    for case_t in (sp.Symbol("tp", positive=True), -sp.Symbol("tn", positive=True)):
        d2 = d1 * sp.exp(case_t)
        delta = d1 if case_t.is_positive else d2
        r = delta * sp.exp(lam)
        k1v, k2v = D * d1 ** (-w1), D * d2 ** (-w2)
        raw = (k1v * r ** w1 + k2v * r ** w2 - D) / D
        red = g.subs(t, case_t)
        diff = sp.simplify(sp.powsimp(sp.expand_power_base(raw - red, force=True), force=True))
        ok = ok and diff == 0
    return bool(ok)


def certify_boundary_layer(*, t_max: float = 50.0, lam_max: float = 50.0,
                           max_boxes: int = 4000) -> IntervalCertificate:
    """Certify (33)-(35): k1 r^w1 + k2 r^w2 > D for r >= delta = min(delta1, delta2).

    Branch and bound on the normalised margin g of :func:`boundary_layer_reduced` over
    omega1 in [1, 3], omega2 in [0, 1], t = ln(delta2/delta1) in [-t_max, t_max] and
    lam = ln(r/delta) in [0, lam_max]; a box is decided when the lower enclosure of g is > 0.
    With (22), s s' <= -N r D g < 0 wherever N = mu2 sigma2 |e'|^(mu2-1) > 0, i.e. e' != 0.

    Parameters
    ----------
    t_max, lam_max : float
        Half-width of the t range and upper end of the lam range.
    max_boxes : int
        Branch-and-bound budget.

    Returns
    -------
    IntervalCertificate
    """
    sym, g = boundary_layer_reduced()
    g_iv = _iv_function(sym, g)
    # The margin is as small as exp(-3 t_max) next to terms of size 1: enough bits to see it.
    prec = 64 + int(math.ceil(3 * t_max / math.log(2)))

    def decide(box):
        with _iv_precision(prec):
            val = g_iv(*_iv_box(box))
            if val.a > 0:
                return "direct"
            if val.b < 0:
                return "violated"
        return None

    domain = ((1.0, 3.0), (0.0, 1.0), (-t_max, t_max), (0.0, lam_max))
    return branch_and_bound(
        decide, domain, ("omega1", "omega2", "t", "lam"),
        "exp(w1 (min(t,0) + lam)) + exp(w2 (lam - max(t,0))) - 1 > 0, i.e. "
        "k1 r^w1 + k2 r^w2 > D for |s| = r >= delta", max_boxes=max_boxes)


@functools.cache
def _closed_loop_product_iv():
    """Interval ``s * s'`` of (22) in its factored printed form (equal to the derived closed
    loop in every sign case: ``proofs/control_law.py``), in (edot, s, Delta) and the gains."""
    from mpmath import iv

    der = symbolic.derive_control_law("fast_terminal", "two_power")
    delta = sp.Symbol("Delta", real=True)
    expr = symbolic.s * symbolic.paper_closed_loop().subs(
        symbolic.f, delta + symbolic.fhat + symbolic.ghat).subs({symbolic.g: 0, symbolic.d: 0})
    # sign() would be printed as copysign (floats only): route it to the interval version.
    expr = expr.replace(sp.sign, sp.Function("iv_sign"))
    args = (symbolic.edot, symbolic.s, delta) + der.params
    return sp.lambdify(args, expr, modules=[{"Abs": _iv_abs, "iv_sign": _iv_sign, "exp": iv.exp,
                                              "log": iv.log}])


def certify_layer_state_space(g: Sequence[float], D: float, *, edot_min: float = 1e-3,
                              edot_max: float = 10.0, s_max: float = 10.0, rel: float = 1e-3,
                              max_boxes: int = 4000, prec: int = 80) -> dict:
    """(33)-(35) for given gains: s s' < 0 of (22) over the state space outside the layer.

    Certified for delta (1 + rel) <= |s| <= s_max, every |Delta| <= D and
    edot_min <= |e'| <= edot_max (four sign quadrants, branch and bound); and the face
    e' = 0, on which the enclosure is exactly 0: the strict inequality fails there.

    Parameters
    ----------
    g : sequence of 8 floats
        Gains of (15).
    D : float
        Bound on |Delta|.
    edot_min, edot_max : float
        Range of |e'| in the quadrants.
    s_max : float
        Upper end of |s|.
    rel : float
        Relative margin above delta of (33)-(34).
    max_boxes : int
        Branch-and-bound budget per domain.
    prec : int
        Interval precision (bits).

    Returns
    -------
    dict
        ``{"delta": float, "quadrants": [IntervalCertificate] * 4,
        "edot_zero": IntervalCertificate}``.
    """
    fn = _closed_loop_product_iv()
    _, _, _, _, k1, k2, w1, w2 = g
    delta = float(bounds.boundary_layer(D, k1, k2, w1, w2).delta)
    r0 = delta * (1.0 + rel)

    def decide(box):
        with _iv_precision(prec):
            val = fn(*_iv_box(box), *g)
            if val.b < 0:
                return "direct"
            if val.a >= 0:
                return "violated"
        return None

    names = ("edot", "s", "Delta")
    statement = (f"s s' < 0 by (22) for |s| >= {fmt_num(r0, 6)} (delta = {fmt_num(delta, 6)}, "
                 f"D = {fmt_num(D, 6)}), |Delta| <= D")
    quads = []
    for se in (1.0, -1.0):
        for ss in (1.0, -1.0):
            ed_rng = tuple(sorted((se * edot_min, se * edot_max)))
            s_rng = tuple(sorted((ss * r0, ss * s_max)))
            quads.append(branch_and_bound(decide, (ed_rng, s_rng, (-D, D)), names,
                                          statement + f", {fmt_num(edot_min, 6)} <= |e'|",
                                          max_boxes=max_boxes))
    face = branch_and_bound(decide, ((0.0, 0.0), (r0, s_max), (-D, D)), names,
                            statement + " on e' = 0", max_boxes=max_boxes)
    return {"delta": delta, "quadrants": quads, "edot_zero": face}

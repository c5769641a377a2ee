"""Executable checks of the paper's analytic and simulation claims, with structured results.

Every claim of Section 2 is turned into a function that either computes the two sides of the
claimed inequality (for tests to assert) or runs a whole check and returns a
:class:`CheckResult` (for the claims ledger, :mod:`fvsafc.audit.ledger`). Three kinds of evidence:

- **sampled properties** -- hypothesis strategies over the admissible parameter ranges
  (:func:`gains`, :func:`lemma1_cases`, ...) and checks that raise :class:`Violation` when the
  claimed inequality fails; :func:`run_property` runs a check on many examples and shrinks a
  failure to a minimal counterexample, :func:`search` finds and shrinks a counterexample with
  ``hypothesis.find`` (Lemma 1's printed bound, the terminal law's singularity);
- **interval certificates** -- branch and bound with outward-rounded interval arithmetic
  (``mpmath.iv``) over parameter boxes (:func:`branch_and_bound`; Lemma 2 in
  :func:`certify_lemma2`, the boundary layer in :func:`certify_boundary_layer`), ending in a
  certificate (every box decided) or a counterexample box;
- **closed-loop analyses** of simulated runs of Examples 1 and 2 (:func:`reaching_analysis`,
  :func:`layer_invariance`, :func:`chattering`, :func:`overlap_time`, :func:`estimate_spread`).

Ranges. The paper's admissible set is open and unbounded (sigma > 0, k > 0, ...); the
strategies sample a bounded part of it, listed in :data:`RANGES`. Lemma 1's exponents are kept
inside ``1 < a <= 3``, ``0.02 <= b <= 0.98`` so that the scalar ODE stays representable in
float64 while it is simulated.
"""

from __future__ import annotations

import functools

import math
import time
import warnings
from collections import Counter, deque
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
from hypothesis import HealthCheck, Phase, find, given, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample, Unsatisfiable

from fvsafc.theory import bounds
from fvsafc.derive import symbolic

__all__ = ["Profile", "PROFILES", "get_profile", "RANGES", "Violation", "CheckResult", "run_property", "search", "gains", "surface_gains", "reaching_gains", "law_cases", "holder_cases", "layer_cases", "reduced_cases", "lemma1_cases", "dominated_cases", "lemma2_cases", "adaptive_cases", "reaching_cases", "law_value", "terminal_law_value", "holder_exponent", "holder_constant", "holder_sides", "closed_loop_sdot", "simulate_power_decay", "simulate_settling", "simulate_reaching", "reduced_edot", "reduced_arrival", "lemma2_sides", "adaptive_jacobian_fd", "adaptive_jacobian_27", "check_nonsingular", "check_holder", "check_layer_monotone", "check_layer_outside", "check_reduced_dynamics", "check_surface_attractor", "check_lemma1_exact", "check_lemma1_dominated", "check_lemma2", "check_jacobian", "check_pure_reaching", "refute_lemma1_paper", "find_terminal_singularity", "find_mu2_singularity", "Box", "IntervalCertificate", "branch_and_bound", "lemma2_reduced", "lemma2_reduction_holds", "certify_lemma2", "boundary_layer_reduced", "certify_boundary_layer", "boundary_layer_reduction_holds", "certify_layer_state_space", "example_run", "loop_gains", "reaching_analysis", "layer_invariance", "chattering", "overlap_time", "estimate_spread", "equivalent_control"]


# ============================================================================= profiles
@dataclass(frozen=True)
class Profile:
    """How much evidence to gather.

    Attributes
    ----------
    name : str
    max_examples : int
        Hypothesis examples per sampled property.
    search_examples : int
        Budget of a counterexample search (:func:`search`).
    seeds : tuple of int
        Seeds of the closed-loop runs (initial weights, noise).
    lemma2_sizes : tuple of int
        Numbers n of terms for which Lemma 2 is certified by intervals.
    max_boxes : int
        Branch-and-bound budget per certificate.
    batch : int
        Perturbed initial states per example for the boundedness claim (0: none).
    """

    name: str
    max_examples: int
    search_examples: int
    seeds: tuple[int, ...]
    lemma2_sizes: tuple[int, ...]
    max_boxes: int
    batch: int


PROFILES: dict[str, Profile] = {
    "ci": Profile("ci", max_examples=60, search_examples=500, seeds=(0,), lemma2_sizes=(2, 3),
                  max_boxes=4000, batch=0),
    "thorough": Profile("thorough", max_examples=1000, search_examples=5000, seeds=(0, 1, 2),
                        lemma2_sizes=(2, 3, 4), max_boxes=60000, batch=16),
}


def get_profile(profile: str | Profile) -> Profile:
    """A :class:`Profile` by name (``ci`` or ``thorough``) or itself."""
    if isinstance(profile, Profile):
        return profile
    try:
        return PROFILES[profile]
    except KeyError:
        raise ValueError(f"profile must be one of {sorted(PROFILES)}, got {profile!r}") from None


#: Sampled parts of the admissible parameter set (closed ends are included, open ends are not).
RANGES: dict[str, str] = {
    "sigma1": "[0.01, 10]", "sigma2": "[0.001, 1]", "mu2": "(1, 2)", "mu1 - mu2": "(0, 3]",
    "k1, k2": "[0.01, 1000]", "omega1": "[1 + 1e-9, 3)", "omega2": "(0, 1)",
    "state e, e', s, fhat, ghat, xdd": "[-100, 100], zero included",
    "Delta / D": "[-1, 1]", "layers: D / min(k1, k2)": "[1e-3, 10^0.5]",
    "layers: omega2": "[0.05, 1)", "layers: |e'|": "[1e-6, 10]",
    "Lemma 1: V0": "[0, 1000]", "beta1, beta2": "[0.01, 100]", "a": "(1, 3]", "b": "[0.02, 0.98]",
    "Lemma 2: a_i": "[0, 1000], n in 1..8", "p": "(0, 2]",
    "Remark 1: eps": "[-100, -1e-3] and [1e-3, 100]", "phi_i": "[0.01, 1]",
    "alpha1/alpha2": "odd, alpha1 < alpha2 <= 9",
}


# ============================================================================= results
class Violation(AssertionError):
    """A claimed inequality failed on an example; ``data`` holds the numbers."""

    def __init__(self, message: str, **data):
        super().__init__(message)
        self.data = data


@dataclass
class CheckResult:
    """Outcome of one check.

    Attributes
    ----------
    name : str
        What was checked, in one line.
    holds : bool
        The checked statement held on every case (False: ``counterexample`` is set).
    n_cases : int
        Examples, runs or boxes examined.
    summary : str
        The evidence in one line, with numbers.
    numbers : dict
        Machine-readable evidence (JSON-ready).
    counterexample : dict or None
        The (shrunk) failing case.
    seconds : float
    """

    name: str
    holds: bool
    n_cases: int
    summary: str
    numbers: dict = field(default_factory=dict)
    counterexample: dict | None = None
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return _jsonable(asdict(self))


def _jsonable(obj):
    """Plain JSON types: numpy scalars to Python, inf/nan to None, tuples to lists."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def _settings(n: int) -> settings:
    return settings(max_examples=n, derandomize=True, database=None, deadline=None,
                    report_multiple_bugs=False, print_blob=False,
                    suppress_health_check=list(HealthCheck))


def run_property(name: str, strategy: st.SearchStrategy, check: Callable, *, n: int,
                 describe: Callable | None = None) -> CheckResult:
    """Run ``check(example)`` on ``n`` hypothesis examples (derandomized); shrink a failure.

    ``check`` raises :class:`Violation` when the claimed inequality fails and may return a
    dict of numbers, of which the worst (largest) value per key is kept. Any other exception
    propagates: a check that errors is not a finding.
    """
    start = time.perf_counter()
    seen = 0
    worst: dict[str, float] = {}
    failures: list[tuple[object, Violation]] = []

    @_settings(n)
    @given(strategy)
    def prop(example):
        nonlocal seen
        seen += 1
        try:
            out = check(example)
        except Violation as exc:
            failures.append((example, exc))
            raise
        for key, value in (out or {}).items():
            worst[key] = max(worst.get(key, -math.inf), float(value))

    try:
        prop()
    except Violation:
        example, exc = failures[-1]  # hypothesis replays the shrunk example last
        ce = {"example": describe(example) if describe else _jsonable(example),
              "message": str(exc), **_jsonable(exc.data)}
        return CheckResult(name, False, seen, f"fails: {exc} (shrunk, after {seen} examples)",
                           {"worst": worst}, ce, time.perf_counter() - start)
    summary = f"holds on {seen} examples"
    if worst:
        summary += " (" + ", ".join(f"max {k} = {v:.3g}" for k, v in worst.items()) + ")"
    return CheckResult(name, True, seen, summary, {"worst": worst}, None,
                       time.perf_counter() - start)


def search(strategy: st.SearchStrategy, condition: Callable, *, n: int):
    """``(example, calls)``: the shrunk example satisfying ``condition`` (``hypothesis.find``,
    derandomized; None if there is none within ``n`` examples) and the number of evaluations."""
    calls = 0

    def counted(x):
        nonlocal calls
        calls += 1
        return condition(x)

    try:
        found = find(strategy, counted, settings=settings(
            max_examples=n, derandomize=True, database=None, deadline=None,
            suppress_health_check=list(HealthCheck),
            phases=[Phase.generate, Phase.shrink]))
    except (NoSuchExample, Unsatisfiable):
        return None, calls
    return found, calls


# ============================================================================= strategies
def _f(lo: float, hi: float, **kw) -> st.SearchStrategy:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, **kw)


def _open(lo: float, hi: float) -> st.SearchStrategy:
    return _f(lo, hi, exclude_min=True, exclude_max=True)


def surface_gains() -> st.SearchStrategy:
    """``(sigma1, sigma2, mu1, mu2)`` of surface (2): sigma > 0, 1 < mu2 < 2, mu1 > mu2."""
    return st.tuples(_f(0.01, 10), _f(0.001, 1), _open(1, 2), _f(0, 3, exclude_min=True)).map(
        lambda g: (g[0], g[1], g[2] + g[3], g[2]))


#: Lower end of omega1: (1 + omega1)/2 of (31) must stay > 1 after rounding.
_OMEGA1_MIN = 1.0 + 1e-9


def reaching_gains() -> st.SearchStrategy:
    """``(k1, k2, omega1, omega2)`` of (15): k > 0, 1 < omega1 < 3, 0 < omega2 < 1."""
    return st.tuples(_f(0.01, 1000), _f(0.01, 1000), _f(_OMEGA1_MIN, 3, exclude_max=True),
                     _open(0, 1))


def gains() -> st.SearchStrategy:
    """All eight gains of (15), in the order of ``ControlLawDerivation.params``."""
    return st.tuples(surface_gains(), reaching_gains()).map(lambda g: g[0] + g[1])


def _state(scale: float = 100.0) -> st.SearchStrategy:
    return st.one_of(st.just(0.0), _f(-scale, scale), _f(-1e-6, 1e-6))


def law_cases() -> st.SearchStrategy:
    """``(gains, (e, edot, s, fhat, ghat, xdd))``, zeros drawn often."""
    return st.tuples(gains(), st.tuples(*[_state() for _ in range(6)]))


def holder_cases() -> st.SearchStrategy:
    """``(gains, z, h)``: z = (e, e', s) at or near the switching set, |h_i| <= 1."""
    near = st.one_of(st.just(0.0), _f(-1e-3, 1e-3), _f(-1.0, 1.0))
    step = st.one_of(_f(-1.0, 1.0), _f(-1e-6, 1e-6), st.just(0.0))
    return st.tuples(gains(), st.tuples(near, near, near), st.tuples(step, step, step))


def layer_cases() -> st.SearchStrategy:
    """``(gains, D, Delta/D, edot, rho, sign)``: |s| = delta_sharp (1 + rho) outside the layer.

    D = min(k1, k2) 10^u with u in [-3, 1/2] and omega2 >= 0.05, so that delta1, delta2 of
    (33)-(34) stay inside float64 (delta2 = (D/k2)^(1/omega2)).
    """
    layer_gains = st.tuples(surface_gains(), st.tuples(
        _f(0.01, 1000), _f(0.01, 1000), _f(_OMEGA1_MIN, 3, exclude_max=True),
        _f(0.05, 1, exclude_max=True))).map(lambda g: g[0] + g[1])
    # |e'| >= 1e-6: N |s| of (22) stays representable (e' = 0 is the separate finding).
    edot = st.one_of(_f(1e-6, 10), _f(-10, -1e-6))
    return st.tuples(layer_gains, _f(-3, 0.5), _f(-1, 1), edot,
                     st.one_of(_f(1e-6, 1e-3), _f(1e-3, 1e3)),
                     st.sampled_from((1.0, -1.0))).map(
        lambda c: (c[0], min(c[0][4], c[0][5]) * 10.0 ** c[1]) + c[2:])


def reduced_cases() -> st.SearchStrategy:
    """``(surface gains, delta, theta, nu, phase, e0)``: s(t) = theta delta cos(nu t + phase)."""
    return st.tuples(st.tuples(_f(0.05, 5), _f(0.005, 0.5), _open(1, 2), _f(0.05, 2)).map(
        lambda g: (g[0], g[1], g[2] + g[3], g[2])),
        _f(1e-4, 1.0), _f(-1, 1), _f(0, 20), _f(0, 2 * math.pi), _f(-2, 2))


def lemma1_cases() -> st.SearchStrategy:
    """``(V0, beta1, beta2, a, b)`` of Lemma 1 (16): beta > 0, a > 1 > b > 0."""
    return st.tuples(_f(0, 1000), _f(0.01, 100), _f(0.01, 100), _f(1, 3, exclude_min=True),
                     _f(0.02, 0.98))


def dominated_cases() -> st.SearchStrategy:
    """Lemma 1 cases with an extra dissipation ``gamma V`` (gamma >= 0): V' <= -beta1 V^a - ..."""
    return st.tuples(lemma1_cases(), _f(0, 100))


def lemma2_cases() -> st.SearchStrategy:
    """``(a, p)``: a_i >= 0 (zeros drawn often), n = 1..8, 0 < p <= 2."""
    a_i = st.one_of(st.just(0.0), _f(0, 1000), _f(1e-3, 10))
    return st.tuples(st.lists(a_i, min_size=1, max_size=8),
                     st.one_of(st.just(2.0), _f(0, 2, exclude_min=True)))


def adaptive_cases() -> st.SearchStrategy:
    """``(eps, phi_i, lambda1, lambda2, (alpha1, alpha2))`` of (14), (27); eps != 0."""
    odd = st.sampled_from([(1, 3), (1, 5), (3, 5), (1, 7), (3, 7), (5, 7), (5, 9), (7, 9)])
    eps = st.one_of(_f(1e-3, 100), _f(-100, -1e-3))
    return st.tuples(eps, _f(0.01, 1), _f(0.01, 10), _f(0.01, 10), odd)


def reaching_cases() -> st.SearchStrategy:
    """``(s0, k1, k2, omega1, omega2)`` of the pure reaching law."""
    return st.tuples(st.one_of(_f(-100, 100), _f(-1e-3, 1e-3)), _f(0.01, 1000), _f(0.01, 1000),
                     _f(_OMEGA1_MIN, 3, exclude_max=True), _f(0.02, 0.98))


# ============================================================================= (15), (22)
def law_value(g: Sequence[float], e: float, edot: float, s: float, fhat: float = 0.0,
              ghat: float = 0.0, xdd: float = 0.0) -> float:
    """Control law (15), compiled from the symbolic derivation (:mod:`fvsafc.control.laws`)."""
    from fvsafc.control.laws import law_function

    return float(law_function("fast_terminal", "two_power")(
        float(e), float(edot), float(s), float(fhat), float(ghat), float(xdd), *map(float, g)))


@lru_cache(maxsize=None)
def _terminal_law():
    der = symbolic.derive_control_law("terminal", "two_power")
    args = (symbolic.e, symbolic.edot, symbolic.s, symbolic.beta, symbolic.gamma_tsm)
    expr = der.u.subs({symbolic.fhat: 0, symbolic.ghat: 0, symbolic.xdd: 0,
                       symbolic.k1: 1, symbolic.k2: 1, symbolic.omega1: 2,
                       symbolic.omega2: sp.Rational(1, 2)})
    return sp.lambdify(args, expr, modules="mpmath")


def terminal_law_value(e: float, edot: float, *, beta: float = 1.0, gamma: float = 0.5) -> float:
    """The classic terminal sliding-mode law for s = e' + beta sig(e)^gamma (contrast).

    Derived by :func:`fvsafc.derive.symbolic.derive_control_law` (surface ``terminal``) with
    fhat = ghat = xdd = 0, k1 = k2 = 1, omega = (2, 1/2); evaluated in mpmath (no overflow).
    It contains ``-beta gamma |e|^(gamma-1) e'``: a negative power of |e|, infinite on e = 0
    with e' != 0 (and undefined, NaN, at e = e' = 0).
    """
    import mpmath

    if e == 0:
        return math.inf if edot != 0 else math.nan
    s = edot + beta * math.copysign(abs(e) ** gamma, e)
    with mpmath.workdps(30):
        return float(_terminal_law()(mpmath.mpf(e), mpmath.mpf(edot), mpmath.mpf(s), beta, gamma))


@lru_cache(maxsize=None)
def _closed_loop_fn():
    der = symbolic.derive_control_law("fast_terminal", "two_power")
    delta = sp.Symbol("Delta", real=True)
    expr = der.closed_loop.subs(symbolic.f, delta + symbolic.fhat + symbolic.ghat).subs(
        {symbolic.g: 0, symbolic.d: 0})
    args = (symbolic.e, symbolic.edot, symbolic.s, delta) + der.params
    return sp.lambdify(args, sp.expand(expr), modules="math")


def closed_loop_sdot(g: Sequence[float], e: float, edot: float, s: float, Delta: float) -> float:
    """s' of closed loop (22) as derived symbolically, with Delta = f + g + d - fhat - ghat."""
    return float(_closed_loop_fn()(e, edot, s, Delta, *g))


def check_nonsingular(case) -> dict:
    """Remark 2: u of (15) is finite at every finite state (e, e', s = 0 included)."""
    g, z = case
    u = law_value(g, *z)
    if not math.isfinite(u):
        raise Violation(f"u = {u} at (e, e', s, fhat, ghat, xdd) = {z}", u=u)
    return {"|u|": abs(u)}


# ============================================================================= Remark 2
def holder_exponent(g: Sequence[float]) -> float:
    """Hoelder exponent of (15) on bounded sets: r = min(1, mu1 - 1, 2 - mu2, omega2).

    The smallest power in (15): |e|^(mu1-1), sig(e')^(2-mu2) and sig(s)^omega2 (sig(s)^omega1
    with omega1 > 1 is locally Lipschitz).
    """
    _, _, mu1, mu2, _, _, _, omega2 = g
    return min(1.0, mu1 - 1.0, 2.0 - mu2, omega2)


@functools.lru_cache(maxsize=1)
def _input_gain():
    """N(e') = ds'/de'' of surface (2), as derived in :mod:`fvsafc.derive.symbolic` (numpy)."""
    import sympy as sp

    from fvsafc.derive import symbolic

    gain = symbolic.derive_control_law("fast_terminal", "two_power").input_gain
    return sp.lambdify((symbolic.edot, symbolic.sigma2, symbolic.mu2), gain, "numpy")


def holder_constant(g: Sequence[float], Z: float) -> float:
    """C with ``|u(z + h) - u(z)| <= C max|h_i|^r`` for max|z_i| <= Z, max|h_i| <= 1.

    From ``|sig(x)^a - sig(y)^a| <= 2^(1-a) |x-y|^a`` (0 < a <= 1), the same bound for |x|^a,
    ``|sig(x)^a - sig(y)^a| <= a M^(a-1) |x-y|`` (a >= 1, |x|, |y| <= M = Z + 1), the product
    rule ``|AB - A'B'| <= |A'||B - B'| + |B||A - A'|`` and ``|h|^c <= |h|^r`` for c >= r,
    |h| <= 1. fhat, ghat and xdd are held fixed (they enter u additively).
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
    """``(|u(z + h) - u(z)|, C |h|^r)`` of Remark 2's continuity, with rounding slack."""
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
    lhs, rhs = holder_sides(case)
    if not lhs <= rhs:
        raise Violation(f"|u(z+h) - u(z)| = {lhs:.6g} > C |h|^r = {rhs:.6g}", lhs=lhs, rhs=rhs)
    return {"ratio": lhs / rhs if rhs > 0 else 0.0}


def find_terminal_singularity(n: int = 500) -> CheckResult:
    """Contrast: search |e|, |e'| <= 1 where the classic terminal law has |u| > 1e6."""
    start = time.perf_counter()
    # e != 0: the law is evaluated there, not declared infinite.
    strat = st.tuples(_f(-1, 1).filter(lambda x: x != 0), _f(-1, 1))
    found, calls = search(strat, lambda z: abs(terminal_law_value(*z)) > 1e6, n=n)
    if found is None:
        return CheckResult("terminal law blows up on |e|, |e'| <= 1", False, calls,
                           f"no |u| > 1e6 found in {calls} tries", {}, None,
                           time.perf_counter() - start)
    e0, ed0 = found
    u = terminal_law_value(e0, ed0)
    return CheckResult(
        "terminal law s = e' + sig(e)^(1/2) blows up on |e|, |e'| <= 1", True, calls,
        f"|u| = {abs(u):.3g} > 1e6 at e = {e0:.3g}, e' = {ed0:.3g} (shrunk; u ~ |e|^(-1/2) e')",
        {"u": u}, {"e": e0, "edot": ed0, "u": u}, time.perf_counter() - start)


def find_mu2_singularity(n: int = 500) -> CheckResult:
    """Contrast: surface (2) with mu2 = 2.5 (outside 1 < mu2 < 2): u blows up near e' = 0."""
    start = time.perf_counter()
    g = (0.5, 0.01, 3.0, 2.5, 170.0, 60.0, 1.1, 0.3)
    strat = _f(-1, 1).filter(lambda x: x != 0)   # at e' = 0 itself u is 0 * inf (NaN)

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
        f"u = {u:.3g} at e' = {found:.3g} (shrunk; the term |e'|^(2-mu2) has a negative power)",
        {"u": u if math.isfinite(u) else None}, {"edot": found, "u": u, "gains": g},
        time.perf_counter() - start)


# ============================================================================= layers
def check_layer_monotone(case) -> dict:
    """Remark 3 and (33)-(35): delta falls as k1, k2 grow; delta_sharp <= delta."""
    g, D, _, _, rho, _ = case
    _, _, _, _, k1, k2, w1, w2 = g
    c = 1.0 + rho
    base = bounds.boundary_layer(D, k1, k2, w1, w2)
    up1 = bounds.boundary_layer(D, c * k1, k2, w1, w2)
    up2 = bounds.boundary_layer(D, k1, c * k2, w1, w2)
    both = bounds.boundary_layer(D, c * k1, c * k2, w1, w2)
    if not base.delta_sharp <= base.delta * (1 + 1e-12):
        raise Violation(f"delta_sharp = {base.delta_sharp:.6g} > delta = {base.delta:.6g}")
    if not (up1.delta <= base.delta and up2.delta <= base.delta):
        raise Violation(f"delta grows with a gain: {base.delta:.6g} -> {up1.delta:.6g}, "
                        f"{up2.delta:.6g} (factor {c:g})")
    if base.delta > 0 and not both.delta < base.delta:
        raise Violation(f"delta not decreasing when both gains grow by {c:g}: "
                        f"{base.delta:.6g} -> {both.delta:.6g}")
    return {"delta_sharp/delta": base.delta_sharp / base.delta if base.delta > 0 else 0.0}


def check_layer_outside(case) -> dict:
    """(33)-(35) with (22): s s' < 0 for |s| > delta_sharp, e' != 0 and every |Delta| <= D."""
    g, D, frac, edot, rho, sign = case
    _, _, _, _, k1, k2, w1, w2 = g
    layer = bounds.boundary_layer(D, k1, k2, w1, w2)
    s = sign * layer.delta_sharp * (1.0 + rho)
    Delta = frac * D
    # e does not enter (22): any e matches this (s, e') on surface (2).
    sdot = closed_loop_sdot(g, 0.0, edot, s, Delta)
    if not s * sdot < 0:
        raise Violation(f"s s' = {s * sdot:.6g} >= 0 at |s| = {abs(s):.6g} > delta_sharp = "
                        f"{layer.delta_sharp:.6g}, Delta = {Delta:.6g}, e' = {edot:.6g}",
                        s=s, sdot=sdot)
    return {}


def reduced_edot(sg: Sequence[float], e: float, s: float) -> float:
    """e' from surface (2) for given e and s: ``sigma2 sig(e')^mu2 = s - e - sigma1 sig(e)^mu1``."""
    sigma1, sigma2, mu1, mu2 = sg
    rhs = (s - e - sigma1 * math.copysign(abs(e) ** mu1, e)) / sigma2
    return math.copysign(abs(rhs) ** (1.0 / mu2), rhs)


def reduced_arrival(sg: Sequence[float], delta: float, theta: float, nu: float, phase: float,
                    e0: float, *, steps: int = 400) -> dict:
    """Reduced dynamics inside the layer, ``e' = reduced_edot(e, s(t))`` with
    ``s(t) = theta delta cos(nu t + phase)``, |theta| <= 1: time for |e| to fall from |e0| to
    the sharp bound e_sharp of (36), against its bound T_b.

    Outside e_sharp, e e' < 0, so |e| = r is monotone and time is a function of r:
    ``dt/dr = -1/|e'(sgn(e0) r, t)|``, integrated by RK4 on a geometric mesh in r - e_sharp
    from r0 - e_sharp down to 1e-9 of it (``r_end``; the integrand grows like
    (r - e_sharp)^(-1/mu2) at worst). T_b is the same integral for the slowest case
    |s| = delta, by quad in ln(r - e_sharp), to ``r_end`` (``t_bound``), plus the analytic
    rest down to e_sharp itself (``t_bound_full``). Returns ``t_arrive`` (inf if e' changed
    sign on the way), the bounds and ``e36``, ``e37``, ``e_sharp``. A start within 1e-280 of
    e_sharp counts as arrived.
    """
    from scipy.integrate import IntegrationWarning, quad

    sigma1, sigma2, mu1, mu2 = sg
    eb = bounds.error_bounds(delta, sigma1, sigma2, mu1, mu2)
    es = float(eb.e_sharp)
    out = {"e36": float(eb.e), "e37": float(eb.edot), "e_sharp": es, "t_arrive": 0.0,
           "t_bound": 0.0, "t_bound_full": 0.0, "r_end": min(abs(e0), es)}
    r0 = abs(e0)
    if r0 - es <= 1e-280 * max(1.0, es):   # inside, or closer to e_sharp than floats resolve
        out["r_end"] = r0
        return out
    sgn = math.copysign(1.0, e0)
    slope = 1.0 + sigma1 * mu1 * es ** (mu1 - 1.0)   # d(r + sigma1 r^mu1)/dr at e_sharp

    def smooth(r):  # (r - e_sharp)^(1/mu2) / |e'|_min(r): bounded, -> (sigma2/slope)^(1/mu2)
        gap = r - es
        rise = r + sigma1 * r ** mu1 - delta
        ratio = gap / rise if gap > 1e-12 * max(es, 1e-300) and rise > 0 else 1.0 / slope
        return (sigma2 * ratio) ** (1.0 / mu2)

    u = (r0 - es) * np.geomspace(1.0, 1e-9, steps + 1)
    # In x = ln(r - e_sharp) the worst-case integrand (r - e_sharp)/|e'|_min is smooth.
    q = 1.0 - 1.0 / mu2

    def integrand(x):
        return smooth(es + math.exp(x)) * math.exp(q * x)

    lo, hi = math.log(float(u[-1])), math.log(float(u[0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", IntegrationWarning)
        try:
            out["t_bound"] = quad(integrand, lo, hi, limit=200)[0]
        except IntegrationWarning:   # QUADPACK unsure: tanh-sinh quadrature instead
            import mpmath

            out["t_bound"] = float(mpmath.quad(lambda x: integrand(float(x)), [lo, hi]))
    # Below u[-1] the weighted integrand is its limit at e_sharp (relative error ~ u[-1]).
    out["t_bound_full"] = out["t_bound"] + (sigma2 / slope) ** (1.0 / mu2) * float(u[-1]) ** q / q
    out["r_end"] = es + float(u[-1])

    def dt_dr(r, tt):
        ed = reduced_edot(sg, sgn * r, theta * delta * math.cos(nu * tt + phase))
        return math.inf if sgn * ed >= 0 else -1.0 / abs(ed)

    tt = 0.0
    for k in range(steps):
        r, h = es + float(u[k]), float(u[k + 1] - u[k])   # h < 0: r decreases
        a1 = dt_dr(r, tt)
        a2 = dt_dr(r + h / 2, tt + h / 2 * a1)
        a3 = dt_dr(r + h / 2, tt + h / 2 * a2)
        a4 = dt_dr(r + h, tt + h * a3)
        tt += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        if not math.isfinite(tt):
            break
    out["t_arrive"] = tt
    return out


def check_reduced_dynamics(case) -> dict:
    """(35)-(37) inside |s| <= delta: e e' < 0 while |e| > e_sharp (so |e| falls); |e| reaches
    e_sharp <= (36) no later than the bound T_b; and |e| <= (36) gives |e'| <= (37)."""
    sg, delta, theta, nu, phase, e0 = case
    run = reduced_arrival(sg, delta, theta, nu, phase, e0)
    s0 = theta * delta * math.cos(phase)
    ed0 = reduced_edot(sg, e0, s0)
    if abs(e0) > run["e_sharp"] and not e0 * ed0 < 0:
        raise Violation(f"e e' = {e0 * ed0:.6g} >= 0 at |e| = {abs(e0):.6g} > e_sharp = "
                        f"{run['e_sharp']:.6g}, s = {s0:.6g}")
    if not run["e_sharp"] <= run["e36"] * (1 + 1e-12):
        raise Violation(f"e_sharp = {run['e_sharp']:.6g} > (36) = {run['e36']:.6g}")
    # 1e-4: the RK4 error on 400 steps when s = +-delta makes the bound exact.
    if not run["t_arrive"] <= run["t_bound"] * (1 + 1e-4):
        raise Violation(f"|e| reaches {run['r_end']:.6g} at t = {run['t_arrive']:.6g} > "
                        f"T_b = {run['t_bound']:.6g}")
    if run["r_end"] > run["e36"]:
        raise Violation(f"end point {run['r_end']:.6g} outside (36) = {run['e36']:.6g}")
    e_in = e0 if abs(e0) <= run["e36"] else math.copysign(run["e36"], e0)
    ed_in = abs(reduced_edot(sg, e_in, s0))
    if not ed_in <= run["e37"] * (1 + 1e-12):
        raise Violation(f"|e'| = {ed_in:.6g} > (37) = {run['e37']:.6g} at |e| = {abs(e_in):.6g}")
    return {"t_arrive/T_b": run["t_arrive"] / run["t_bound"] if run["t_bound"] > 0 else 0.0,
            "|e'|/(37)": ed_in / run["e37"]}


def check_surface_attractor(case) -> dict:
    """Below (4): on s = 0, e' = -sig((e + sigma1 sig(e)^mu1)/sigma2)^(1/mu2) takes e to 0 in
    finite time, no later than T_b = int_0^|e0| dr / ((r + sigma1 r^mu1)/sigma2)^(1/mu2)."""
    sg, _, _, _, _, e0 = case
    run = reduced_arrival(sg, 0.0, 0.0, 0.0, 0.0, e0)
    if not math.isfinite(run["t_bound_full"]):
        raise Violation(f"T_b = {run['t_bound_full']} is not finite")
    if not run["t_arrive"] <= run["t_bound"] * (1 + 1e-4):
        raise Violation(f"e reaches {run['r_end']:.3g} at {run['t_arrive']:.6g} > "
                        f"T_b = {run['t_bound']:.6g}")
    return {"T_b": run["t_bound_full"]}


# ============================================================================= Lemma 1
def simulate_power_decay(x0: float, c1: float, c2: float, p1: float, p2: float, *,
                         gamma: float = 0.0) -> float:
    """Time for ``x' = -c1 x^p1 - c2 x^p2 - gamma x`` (p1 > p2, 0 < p2 < 1) to reach x = 0.

    Simulated (DOP853, rtol 1e-13) in ``y = x^(1-p2)``, where the system reads
    ``y' = -(1-p2)(c1 y^((p1-p2)/(1-p2)) + c2 + gamma y)``: smooth, and the finite-time
    arrival at x = 0 is the event y = 0. Scaled to w = y/y0 and tau = t/t_c with
    ``t_c = y0/((1-p2) c2)`` (the arrival time under c2 alone), so w' = -(1 + ...) <= -1 and
    the arrival lies in tau <= 1 whatever the size of x0.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    if x0 == 0:
        return 0.0
    b = p2
    kappa = (p1 - b) / (1.0 - b)
    y0 = x0 ** (1.0 - b)
    t_c = y0 / ((1.0 - b) * c2)
    fast = c1 / c2 * y0 ** kappa          # size of the c1 term relative to c2 at t = 0
    slow = gamma / c2 * y0

    def rhs(_, w):
        ww = max(w[0], 0.0)
        return [-(1.0 + fast * ww ** kappa + slow * ww)]

    def hit(_, w):
        return w[0]

    hit.terminal, hit.direction = True, -1
    first = 1e-6 / (1.0 + fast + slow)    # a millionth of the initial time scale
    with np.errstate(under="ignore"):  # scipy's step control probes nextafter(0)
        sol = solve_ivp(rhs, (0.0, 1.01), [1.0], method="DOP853", rtol=1e-13, atol=1e-16,
                        events=hit, first_step=first, dense_output=True)
    if not sol.t_events[0].size:
        raise RuntimeError(f"no arrival at 0 (x0 = {x0:g}): {sol.message}")
    # scipy locates events to an absolute 1e-15 in tau; refine to a relative 1e-14 on the
    # dense output of the last step (w > 0 at its start, < 0 past the event within it).
    t_ev = float(sol.t_events[0][0])
    t_lo = float(sol.t[-2]) if sol.t.size > 1 else 0.0
    t_hi = t_ev + (t_ev - t_lo)
    if float(sol.sol(t_hi)[0]) < 0 < float(sol.sol(t_lo)[0]):
        t_ev = brentq(lambda tt: float(sol.sol(tt)[0]), t_lo, t_hi, xtol=1e-300, rtol=1e-14,
                      maxiter=400)
    return t_ev * t_c


def simulate_settling(V0: float, beta1: float, beta2: float, a: float, b: float, *,
                      gamma: float = 0.0) -> float:
    """Simulated settling time of Lemma 1's scalar system ``V' = -beta1 V^a - beta2 V^b``."""
    return simulate_power_decay(V0, beta1, beta2, a, b, gamma=gamma)


def simulate_reaching(s0: float, k1: float, k2: float, omega1: float, omega2: float) -> float:
    """Simulated time for the pure reaching law ``s' = -k1 sig(s)^w1 - k2 sig(s)^w2`` to s = 0."""
    return simulate_power_decay(abs(s0), k1, k2, omega1, omega2)


def check_lemma1_exact(case) -> dict:
    """Corrected Lemma 1: the simulated settling time equals T(V0) to 1e-6 and never exceeds it."""
    V0, b1, b2, a, b = case
    T_sim = simulate_settling(V0, b1, b2, a, b)
    T = bounds.settling_time(V0, b1, b2, a, b)
    err = abs(T_sim - T) / T if T > 0 else abs(T_sim)
    if not err <= 1e-6:
        raise Violation(f"simulated {T_sim:.12g} vs T = {T:.12g} (rel. {err:.2e})",
                        T_sim=T_sim, T=T)
    if not T_sim <= T * (1 + 1e-9):
        raise Violation(f"simulated {T_sim:.12g} exceeds T = {T:.12g}", T_sim=T_sim, T=T)
    return {"rel. error": err}


def check_lemma1_dominated(case) -> dict:
    """Lemma 1 as an inequality: V' <= -beta1 V^a - beta2 V^b (extra -gamma V) settles by T."""
    (V0, b1, b2, a, b), gamma = case
    T_sim = simulate_settling(V0, b1, b2, a, b, gamma=gamma)
    T = bounds.settling_time(V0, b1, b2, a, b)
    if not T_sim <= T * (1 + 1e-9):
        raise Violation(f"settles at {T_sim:.12g} > T = {T:.12g} with gamma = {gamma:g}")
    return {"T_sim/T": T_sim / T if T > 0 else 0.0}


def refute_lemma1_paper(n: int = 500) -> CheckResult:
    """Search (and shrink) a case where the scalar system settles later than the paper's (20)."""
    start = time.perf_counter()

    def beats_paper(case):
        V0, b1, b2, a, b = case
        return simulate_settling(V0, b1, b2, a, b) > bounds.settling_time_paper(
            V0, b1, b2, a, b) * (1 + 1e-6)

    found, calls = search(lemma1_cases(), beats_paper, n=n)
    name = "the paper's (17)/(20) bounds the settling time of V' = -beta1 V^a - beta2 V^b"
    if found is None:
        return CheckResult(name, True, calls, f"no counterexample in {calls} examples", {},
                           None, time.perf_counter() - start)
    V0, b1, b2, a, b = found
    T_sim = simulate_settling(*found)
    T = bounds.settling_time(*found)
    P = bounds.settling_time_paper(*found)
    Vstar = bounds.crossover_V0(b1, b2, a, b)
    Tinf = bounds.fixed_time_bound(b1, b2, a, b)
    ce = {"V0": V0, "beta1": b1, "beta2": b2, "a": a, "b": b, "simulated": T_sim,
          "exact_T": T, "paper_P": P, "crossover_V0": Vstar, "fixed_time_T_inf": Tinf}
    return CheckResult(
        name, False, calls,
        f"refuted: V0 = {V0:g}, beta1 = {b1:g}, beta2 = {b2:g}, a = {a:g}, b = {b:g} settles "
        f"at {T_sim:.6g} s > paper's {P:.6g} s (shrunk after {calls} examples; V0 > V0* = "
        f"{Vstar:.4g})", ce, ce, time.perf_counter() - start)


# ============================================================================= Lemma 2
def lemma2_sides(a: Sequence[float], p: float, *, dps: int = 60):
    """``((sum a_i^2)^p, (sum a_i^p)^2, relative gap)`` of Lemma 2 (21) at ``dps`` digits.

    The gap ``(rhs - lhs)/rhs`` is computed at the working precision (0 for a = 0).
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
    """(21) non-strict for a_i >= 0, 0 < p <= 2; strict iff >= 2 nonzero terms and p < 2."""
    a, p = case
    lhs, rhs, gap = lemma2_sides(a, p)
    nonzero = sum(1 for x in a if x > 0)
    if not gap >= -_LEMMA2_TOL:
        raise Violation(f"(sum a^2)^p = {float(lhs):.17g} > (sum a^p)^2 = {float(rhs):.17g}")
    equal = abs(gap) <= _LEMMA2_TOL
    if nonzero <= 1 or p == 2.0:
        if not equal:
            raise Violation(f"equality case (nonzero terms {nonzero}, p = {p}) not equal: "
                            f"relative gap {gap:.3g}")
    elif equal and _strict_gap_resolvable(a, p):
        raise Violation(f"strict case (nonzero terms {nonzero}, p = {p}) gives equality")
    return {}


def _strict_gap_resolvable(a, p) -> bool:
    """Whether the strict gap exceeds the 60-digit rounding (it is ~ (a_min/a_max)^p (2-p))."""
    pos = [x for x in a if x > 0]
    return len(pos) >= 2 and (min(pos) / max(pos)) ** p * (2 - p) > 1e-40


# ============================================================================= Remark 1
def adaptive_jacobian_27(eps: float, phi: float, l1: float, l2: float, a1: int, a2: int) -> float:
    """The Jacobian (27) as printed: ``-l1 phi^2 - l2 a1 phi^2 / (a2 |eps|^((a2-a1)/a2))``."""
    return -l1 * phi ** 2 - l2 * a1 * phi ** 2 / (a2 * abs(eps) ** ((a2 - a1) / a2))


def adaptive_jacobian_fd(eps: float, phi: float, l1: float, l2: float, a1: int, a2: int) -> float:
    """d v_i'/d v_i of (14) by central differences, with d eps/d v_i = phi_i (eps from (9))."""
    def rate(v_i):  # v_i' for eps = eps0 + phi (v_i - v_i0), v_i0 = 0
        ep = eps + phi * v_i
        return -(l1 * ep + l2 * math.copysign(abs(ep) ** (a1 / a2), ep)) * phi

    h = 1e-5 * abs(eps) / phi
    return (rate(h) - rate(-h)) / (2 * h)


def check_jacobian(case) -> dict:
    """Remark 1, (27): the Jacobian of (14) at eps != 0, and |J| grows as |eps| shrinks."""
    eps, phi, l1, l2, (a1, a2) = case
    J = adaptive_jacobian_27(eps, phi, l1, l2, a1, a2)
    Jfd = adaptive_jacobian_fd(eps, phi, l1, l2, a1, a2)
    err = abs(J - Jfd) / abs(J)
    if not err <= 1e-6:
        raise Violation(f"(27) gives {J:.10g}, finite differences {Jfd:.10g} (rel. {err:.2e})")
    closer = adaptive_jacobian_27(eps / 2, phi, l1, l2, a1, a2)
    if not abs(closer) > abs(J):
        raise Violation(f"|J| does not grow towards eps = 0: {abs(J):.6g} -> {abs(closer):.6g}")
    return {"rel. error": err}


# ============================================================================= reaching law
def check_pure_reaching(case) -> dict:
    """(31)-(32) corrected: the simulated reaching time equals the exact bound to 1e-6."""
    s0, k1, k2, w1, w2 = case
    t_sim = simulate_reaching(s0, k1, k2, w1, w2)
    t_r = bounds.reaching_time(s0, k1, k2, w1, w2)
    err = abs(t_sim - t_r) / t_r if t_r > 0 else abs(t_sim)
    if not err <= 1e-6:
        raise Violation(f"simulated {t_sim:.12g} vs bound {t_r:.12g} (rel. {err:.2e})")
    V0 = 0.5 * s0 * s0
    if V0 < 1e-290:  # s0^2 / 2 leaves the normal float64 range: Lemma 1's form cannot be used
        return {"rel. error": err}
    T = bounds.settling_time(V0, *bounds.reaching_betas(k1, k2, w1, w2))
    if t_r > 0 and not abs(T - t_r) <= 1e-9 * t_r:
        raise Violation(f"Lemma 1 with (31) gives {T:.12g}, reaching_time {t_r:.12g}")
    return {"rel. error": err}


# ============================================================================= intervals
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
        return _jsonable(asdict(self))

    def summary(self) -> str:
        if self.certified:
            rules = ", ".join(f"{v} {k}" for k, v in sorted(self.leaves.items()))
            return (f"certified on {self.boxes} boxes ({rules}; depth {self.max_depth})")
        if self.counterexample is not None:
            box = ", ".join(f"{n} in [{lo:.6g}, {hi:.6g}]"
                            for n, (lo, hi) in zip(self.variables, self.counterexample))
            return f"counterexample box after {self.boxes} boxes: {box}"
        return f"undecided: {self.undecided} boxes left after {self.boxes}"


def branch_and_bound(decide: Callable[[Box], str | None], domain: Box, variables: Sequence[str],
                     statement: str, *, max_boxes: int = 4000) -> IntervalCertificate:
    """Decide ``statement`` on ``domain`` by bisection.

    ``decide(box)`` returns a rule name (the statement holds on the box), ``"violated"`` (it
    fails on the whole box) or None (undecided: the box is bisected along its widest side,
    widths measured relative to the domain).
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


def lemma2_reduced(n: int):
    """Lemma 2 reduced by homogeneity and symmetry: a = (1, x_2, ..., x_n), x_j in [0, 1].

    Returns ``(xs, p, F, dF/dp)`` with ``F = (1 + sum x^p)^2 - (1 + sum x^2)^p``. The
    reduction is exact: ``F(t a) = t^(2p) F(a)`` for t > 0 and F is symmetric, so scaling the
    largest a_i to 1 loses nothing (a = 0 is the trivial 0 <= 0).
    """
    xs = sp.symbols(f"x2:{n + 1}", nonnegative=True)
    p = sp.Symbol("p", positive=True)
    F = (1 + sum(x ** p for x in xs)) ** 2 - (1 + sum(x ** 2 for x in xs)) ** p
    return xs, p, F, sp.diff(F, p)


def lemma2_reduction_holds(n: int) -> bool:
    """Sympy check of the facts :func:`certify_lemma2` rests on, for n terms: homogeneity
    ``G(t a) = t^(2p) G(a)`` of ``G = (sum a^p)^2 - (sum a^2)^p`` and the face ``G(p = 2) = 0``."""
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

    Non-strict (default): ``F >= 0`` on x in [0, 1]^(n-1), p in ``p_range``; a box is decided
    by ``direct`` (lower enclosure of F >= 0) or, if it touches p = 2, by ``monotone`` (upper
    enclosure of dF/dp <= 0, so F >= F(p = 2) = 0). ``violated`` when the upper enclosure of
    F is < 0. Strict: ``F > 0`` by the direct rule only (use a domain away from the equality
    set x = 0, p = 2).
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
                 f"x_j in [{x_range[0]:g}, {x_range[1]:g}], p in [{p_range[0]:g}, {p_range[1]:g}]")
    domain = tuple([x_range] * (n - 1) + [p_range])
    return branch_and_bound(decide, domain, [str(x) for x in xs] + ["p"], statement,
                            max_boxes=max_boxes)


def boundary_layer_reduced():
    """Normalised reaching margin of (33)-(35) and its symbolic reduction.

    For |s| = r and |Delta| <= D the worst case of (22) is ``s s' = -N r (k1 r^w1 + k2 r^w2 -
    D)``. With ``k1 = D delta1^-w1``, ``k2 = D delta2^-w2`` ((33), (34)), ``t = ln(delta2 /
    delta1)``, ``delta = min(delta1, delta2)`` and ``r = delta e^lam`` (lam >= 0: outside the
    layer) the margin divided by D is

        g = exp(w1 (min(t, 0) + lam)) + exp(w2 (lam - max(t, 0))) - 1.

    Returns ``(symbols, g)`` with symbols ``(w1, w2, t, lam)``.
    """
    w1, w2, lam = sp.symbols("omega1 omega2 lam", nonnegative=True)
    t = sp.Symbol("t", real=True)
    g = sp.exp(w1 * (sp.Min(t, 0) + lam)) + sp.exp(w2 * (lam - sp.Max(t, 0))) - 1
    return (w1, w2, t, lam), g


def boundary_layer_reduction_holds() -> bool:
    """Sympy check that g equals (k1 r^w1 + k2 r^w2 - D)/D in both cases delta1 <= delta2 and
    delta2 <= delta1 (the reduction used by :func:`certify_boundary_layer`)."""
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


@lru_cache(maxsize=None)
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
    """(33)-(35) for given gains: s s' < 0 of (22) for delta (1 + rel) <= |s| <= s_max, every
    |Delta| <= D and edot_min <= |e'| <= edot_max (four sign quadrants, branch and bound), and
    the face e' = 0, on which the enclosure is exactly 0: the strict inequality fails there.

    Returns ``{"quadrants": [IntervalCertificate] * 4, "edot_zero": IntervalCertificate}``.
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
    statement = (f"s s' < 0 by (22) for |s| >= {r0:.6g} (delta = {delta:.6g}, D = {D:.6g}), "
                 f"|Delta| <= D")
    quads = []
    for se in (1.0, -1.0):
        for ss in (1.0, -1.0):
            ed_rng = tuple(sorted((se * edot_min, se * edot_max)))
            s_rng = tuple(sorted((ss * r0, ss * s_max)))
            quads.append(branch_and_bound(decide, (ed_rng, s_rng, (-D, D)), names,
                                          statement + f", {edot_min:g} <= |e'|",
                                          max_boxes=max_boxes))
    face = branch_and_bound(decide, ((0.0, 0.0), (r0, s_max), (-D, D)), names,
                            statement + " on e' = 0", max_boxes=max_boxes)
    return {"delta": delta, "quadrants": quads, "edot_zero": face}


# ============================================================================= closed loop
@lru_cache(maxsize=64)
def example_run(name: str, variant: str = "nominal", seed: int = 0, gain_scale: float = 1.0,
                baseline: str = ""):
    """One 10 s run of Example 1 or 2 (cached per process): ``(SimResult, controllers)``.

    ``gain_scale`` multiplies k1 and k2 of every loop (Remark 3); ``baseline = "sgn"`` runs the
    linear SMC ``u = xd'' - c e' - K sgn(s)`` with c = 10, K = 20 instead (chattering contrast).
    """
    from dataclasses import replace

    from fvsafc.control.controller import linear_smc
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    plant, ctrls = get_example(name, variant=variant)
    if gain_scale != 1.0:
        ctrls = [replace(c, reaching_params=(c.reaching_params[0] * gain_scale,
                                             c.reaching_params[1] * gain_scale,
                                             *c.reaching_params[2:])) for c in ctrls]
    if baseline == "sgn":
        ctrls = [linear_smc(10.0, 20.0, c.reference, sign=True) for c in ctrls]
    elif baseline:
        raise ValueError(f"baseline must be '' or 'sgn', got {baseline!r}")
    return simulate(plant, ctrls, 10.0, seed=seed), tuple(ctrls)


def loop_gains(ctrl) -> tuple[float, ...]:
    """The eight gains of (15) of a loop controller, in ``law_arguments`` order."""
    return tuple(ctrl.surface_params) + tuple(ctrl.reaching_params)


def reaching_analysis(run, ctrls, loop: int, *, tail_start: float = 5.0) -> dict:
    """Reaching phase of one loop: empirical time to |s| <= delta against bound (32).

    delta is (33)-(34) with D = sup |Delta| over ``[tail_start, T]`` (Delta = -eps, the
    estimation error). Along [0, t_r] the gains of (30) are
    ``k1bar = N (k1 - Delta sgn(s)/|s|^w1)`` and ``k2bar = N k2`` with
    ``N = mu2 sigma2 |e'|^(mu2-1)``; if e' changes sign in [0, t_r], e' = 0 at some instant
    and there ``N = 0``, so the infimum of k1bar and k2bar is 0 and (32) is infinite.
    """
    sigma1, sigma2, mu1, mu2, k1, k2, w1, w2 = loop_gains(ctrls[loop])
    t = run.t
    s, ed, Delta = run.s[:, loop], run.edot[:, loop], -run.eps[:, loop]
    D = float(np.abs(Delta[t >= tail_start]).max())
    delta = float(bounds.boundary_layer(D, k1, k2, w1, w2).delta)
    inside = np.flatnonzero(np.abs(s) <= delta)
    if not inside.size:
        return {"loop": loop + 1, "D": D, "delta": delta, "reached": False, "t_reach": math.inf}
    kr = int(inside[0])
    seg = slice(0, kr + 1)
    N = _input_gain()(ed[seg], sigma2, mu2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kb1 = N * (k1 - Delta[seg] * np.sign(s[seg]) / np.abs(s[seg]) ** w1)
    kb2 = N * k2
    sign_changes = int(np.count_nonzero(np.sign(ed[seg][1:]) * np.sign(ed[seg][:-1]) <= 0))
    kb1_min_sampled, kb2_min_sampled = float(kb1.min()), float(kb2.min())
    # e' continuous: a sign change between samples means e' = 0, N = 0 at some instant.
    kb1_inf = 0.0 if sign_changes else kb1_min_sampled
    kb2_inf = 0.0 if sign_changes else kb2_min_sampled
    V0 = 0.5 * float(s[0]) ** 2
    out = {"loop": loop + 1, "D": D, "delta": delta, "reached": True, "t_reach": float(t[kr]),
           "s0": float(s[0]), "V0": V0, "edot_sign_changes": sign_changes,
           "min_abs_edot": float(np.abs(ed[seg]).min()),
           "k1bar_min_sampled": kb1_min_sampled, "k2bar_min_sampled": kb2_min_sampled,
           "k1bar_min": kb1_inf, "k2bar_min": kb2_inf}

    def bound(kb1m, kb2m):
        if kb1m <= 0 or kb2m <= 0:
            return math.inf, math.inf
        b1, b2, a, b = bounds.reaching_betas(kb1m, kb2m, w1, w2)
        return (float(bounds.settling_time_paper(V0, b1, b2, a, b)),
                float(bounds.settling_time(V0, b1, b2, a, b)))

    out["bound32_paper"], out["bound32_exact"] = bound(kb1_inf, kb2_inf)
    out["bound32_paper_sampled"], out["bound32_exact_sampled"] = bound(kb1_min_sampled,
                                                                       kb2_min_sampled)
    out["vacuous"] = not math.isfinite(out["bound32_paper"])
    return out


def _trailing_max(x: np.ndarray, window: int) -> np.ndarray:
    """``max(x[k - window + 1 .. k])`` (shorter at the start)."""
    from numpy.lib.stride_tricks import sliding_window_view

    head = np.maximum.accumulate(x[:window - 1]) if window > 1 else x[:0]
    return np.concatenate([head, sliding_window_view(x, window).max(axis=1)])


def layer_invariance(run, ctrls, loop: int, *, t_after: float = 5.0,
                     window: float = 1.0) -> dict:
    """After reaching: |s| <= delta, |e| <= (36), |e'| <= (37) with delta from observed |Delta|.

    Two forms: (a) one D = sup |Delta| over ``[t_after, T]``, checked from the first entry into
    |s| <= delta after ``t_after``; (b) a trailing window: D(t) = sup |Delta| over
    ``[t - window, t]``, checked from (reaching time + window), where the reaching time is that
    of :func:`reaching_analysis`.
    """
    sigma1, sigma2, mu1, mu2, k1, k2, w1, w2 = loop_gains(ctrls[loop])
    t = run.t
    s, e, ed = run.s[:, loop], run.e[:, loop], run.edot[:, loop]
    A = np.abs(run.eps[:, loop])
    ka = int(np.searchsorted(t, t_after))
    D = float(A[ka:].max())
    lay = bounds.boundary_layer(D, k1, k2, w1, w2)
    eb = bounds.error_bounds(lay.delta, sigma1, sigma2, mu1, mu2)
    inside = np.flatnonzero(np.abs(s[ka:]) <= lay.delta)
    out = {"loop": loop + 1, "D": D, "delta": float(lay.delta),
           "delta_sharp": float(lay.delta_sharp), "e36": float(eb.e), "e37": float(eb.edot)}
    if inside.size:
        k0 = ka + int(inside[0])
        out.update(entry=float(t[k0]),
                   s_ratio=float(np.abs(s[k0:]).max() / lay.delta),
                   e_ratio=float(np.abs(e[k0:]).max() / eb.e),
                   edot_ratio=float(np.abs(ed[k0:]).max() / eb.edot))
    else:
        out.update(entry=math.inf, s_ratio=math.inf, e_ratio=math.inf, edot_ratio=math.inf)
    out["holds_constant_D"] = bool(inside.size and max(out["s_ratio"], out["e_ratio"],
                                                       out["edot_ratio"]) <= 1.0)
    W = max(1, int(round(window / run.dt)))
    DW = _trailing_max(A, W)
    layW = bounds.boundary_layer(np.maximum(DW, 1e-300), k1, k2, w1, w2)
    ebW = bounds.error_bounds(layW.delta, sigma1, sigma2, mu1, mu2)
    t_r = reaching_analysis(run, ctrls, loop, tail_start=t_after)["t_reach"]
    m = t >= t_r + window
    if m.any():
        rs = np.abs(s[m]) / layW.delta[m]
        out.update(window=window, window_from=float(t_r + window),
                   window_s_fraction=float(np.mean(rs <= 1.0)),
                   window_s_ratio=float(rs.max()),
                   window_e_ratio=float((np.abs(e[m]) / ebW.e[m]).max()),
                   window_edot_ratio=float((np.abs(ed[m]) / ebW.edot[m]).max()))
    return out


def equivalent_control(run, ctrls, loop: int) -> np.ndarray:
    """``u_eq = xd'' - (f + g + d)`` along the run (from fhat + ghat - eps; eps is the oracle)."""
    from fvsafc.model.plant import t as t_sym

    xdd = sp.lambdify(t_sym, ctrls[loop].reference_derivatives()[2], "numpy")(run.t)
    xdd = np.broadcast_to(np.asarray(xdd, float), run.t.shape)
    return xdd - (run.fhat[:, loop] + run.ghat[:, loop]) + run.eps[:, loop]


def chattering(u: np.ndarray, t: np.ndarray, *, t_from: float = 5.0,
               smooth: float = 0.02) -> dict:
    """High-frequency content of a control signal over ``[t_from, T]``.

    ``hf_rms``: RMS of u minus its centred moving average over ``smooth`` seconds (what a
    20 ms low-pass would remove); ``reversals_per_s``: sign changes of the increment u[k+1] -
    u[k] per second (at 1 ms sampling, a bang-bang switch reverses up to 1000 times a second);
    ``tv_per_s``: total variation per second.
    """
    m = t >= t_from
    x = u[m]
    dt = float(t[1] - t[0])
    w = max(3, int(round(smooth / dt)) | 1)
    avg = np.convolve(x, np.ones(w) / w, mode="valid")
    hf = x[w // 2: w // 2 + avg.size] - avg
    du = np.diff(x)
    span = float(t[m][-1] - t[m][0])
    return {"hf_rms": float(np.sqrt(np.mean(hf ** 2))), "rms": float(np.sqrt(np.mean(x ** 2))),
            "reversals_per_s": float(np.count_nonzero(np.sign(du[1:]) * np.sign(du[:-1]) < 0)
                                     / span),
            "tv_per_s": float(np.abs(du).sum() / span)}


def overlap_time(run, loop: int, *, fraction: float = 0.02) -> tuple[float, float]:
    """Time after which |e| stays within ``fraction`` of the reference's peak-to-peak range.

    Returns ``(time, tolerance)``; time is inf if |e| is outside at the end.
    """
    from fvsafc.simulation.metrics import band_settle_time

    tol = fraction * float(np.ptp(run.xd[:, loop]))
    return float(band_settle_time(run.t, run.e[:, loop], tol)), tol


def estimate_spread(run_a, run_b, loop: int, *, head: float = 0.1, tail: float = 1.0) -> dict:
    """How far two runs from different initial weights keep their estimates fhat + ghat apart.

    If the weights converged to a common v*, the gap would vanish; returns the mean gap over the
    first ``head`` and the last ``tail`` seconds and the relative change of |v| in run a.
    """
    gap = np.abs((run_a.fhat[:, loop] + run_a.ghat[:, loop])
                 - (run_b.fhat[:, loop] + run_b.ghat[:, loop]))
    t = run_a.t
    first = float(gap[t < head].mean())
    last = float(gap[t >= t[-1] - tail].mean())
    vn = run_a.v_norm[:, loop]
    return {"loop": loop + 1, "gap_start": first, "gap_end": last,
            "gap_ratio": last / first if first > 0 else math.inf,
            "v_norm_start": float(vn[0]), "v_norm_end": float(vn[-1]),
            "v_norm_rel_change": float(abs(vn[-1] - vn[0]) / vn[0])}

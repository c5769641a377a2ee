"""Sampling the paper's admissible parameter set: evidence profiles, hypothesis strategies and
the two drivers that run a claimed inequality on them.

- :class:`Profile` -- how much evidence a ledger build gathers (``ci`` or ``thorough``);
- the strategies (:func:`gains`, :func:`lemma1_cases`, ...) -- bounded parts of the open,
  unbounded admissible sets of (2), (14), (15), Lemma 1 (16), Lemma 2 (21) and (33)-(35),
  listed in :data:`RANGES`;
- :func:`run_property` -- a check on many examples, a failure shrunk to a minimal
  counterexample; :func:`search` -- a counterexample found and shrunk by ``hypothesis.find``;
- :class:`Violation`, raised by a check whose inequality fails, and :class:`CheckResult`, the
  outcome of one check as the claims ledger records it.

Lemma 1's exponents are kept inside ``1 < a <= 3``, ``0.02 <= b <= 0.98`` so that the scalar
ODE stays representable in float64 while it is simulated.
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from hypothesis import HealthCheck, Phase, find, given, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample, Unsatisfiable

from fvsafc.common.formatting import fmt
from fvsafc.common.jsonsafe import json_safe

__all__ = ["Profile", "PROFILES", "get_profile", "RANGES", "Violation", "CheckResult",
           "run_property", "search", "finite_floats", "gains", "surface_gains", "reaching_gains",
           "law_cases", "holder_cases", "layer_cases", "reduced_cases", "lemma1_cases",
           "dominated_cases", "lemma2_cases", "adaptive_cases", "reaching_cases", "OMEGA1_MIN",
           "fmt_num"]

#: Numbers in evidence lines and messages: :func:`fmt` with inf and NaN printed as such (an
#: infinite bound or ratio is a value here, not a time "never" reached).
fmt_num = functools.partial(fmt, inf="inf", none="nan")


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
        Numbers n of terms for which Lemma 2 (21) is certified by intervals.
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
    """A :class:`Profile` by name, or the profile itself.

    Parameters
    ----------
    profile : str or Profile
        ``"ci"``, ``"thorough"`` or a :class:`Profile`.

    Returns
    -------
    Profile

    Raises
    ------
    ValueError
        For an unknown name.
    """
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
    """A claimed inequality failed on an example.

    Parameters
    ----------
    message : str
        The failed inequality with its numbers.
    **data
        The numbers, kept in :attr:`data` for the counterexample record.
    """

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
        """The record in JSON types.

        Returns
        -------
        dict
            The fields; non-finite numbers become ``None``.
        """
        return json_safe(asdict(self))


@contextlib.contextmanager
def _examples_from_the_seed_alone():
    """Draw examples that depend on the derandomized seed and nothing else.

    Hypothesis mixes into its draws, with a small probability each, literal constants it
    collects from every local module imported so far (``fvsafc`` itself, the generated plant
    modules in the cache). Which modules a process has imported depends on what it did before,
    so the same derandomized property drew other examples in ``fvsafc verify --only X`` than
    in the full ledger, and the ledger's worst-case numbers could not be reproduced claim by
    claim. Inside this context the pool of local constants is empty and the cache of allowed
    constants starts and ends clear, so the examples follow from the seed (and the strategy)
    alone. The pool is internal to hypothesis: if it moves, the examples merely depend on
    the imports again.
    """
    try:
        from hypothesis.internal.conjecture import providers
        empty = providers.Constants()
        original = providers._get_local_constants
        cache = providers.CONSTANTS_CACHE
    except (ImportError, AttributeError):  # pragma: no cover - another hypothesis layout
        yield
        return
    cache.cache.clear()
    providers._get_local_constants = lambda: empty
    try:
        yield
    finally:
        providers._get_local_constants = original
        cache.cache.clear()


def _settings(n: int) -> settings:
    return settings(max_examples=n, derandomize=True, database=None, deadline=None,
                    report_multiple_bugs=False, print_blob=False,
                    suppress_health_check=list(HealthCheck))


def run_property(name: str, strategy: st.SearchStrategy, check: Callable, *, n: int,
                 describe: Callable | None = None) -> CheckResult:
    """Run ``check(example)`` on ``n`` hypothesis examples (derandomized); shrink a failure.

    Parameters
    ----------
    name : str
        The checked statement, in one line.
    strategy : hypothesis strategy
        Draws the examples.
    check : callable
        ``check(example)`` raises :class:`Violation` when the claimed inequality fails and may
        return a dict of numbers, of which the worst (largest) value per key is kept. Any other
        exception propagates: a check that errors is not a finding.
    n : int
        Number of examples.
    describe : callable, optional
        Turns the failing example into its JSON record (default: the example itself).

    Returns
    -------
    CheckResult
        ``holds`` with the worst numbers, or the shrunk counterexample.
    """
    start = time.perf_counter()
    seen = 0
    worst: dict[str, float] = {}
    failures: list[tuple[object, Violation]] = []

    # The derandomized seed is a digest of this function's source: editing it (comments
    # aside) changes the examples drawn, and with them the ledger's numbers.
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
        with _examples_from_the_seed_alone():
            prop()
    except Violation:
        example, exc = failures[-1]  # hypothesis replays the shrunk example last
        ce = {"example": describe(example) if describe else json_safe(example),
              "message": str(exc), **json_safe(exc.data)}
        return CheckResult(name, False, seen, f"fails: {exc} (shrunk, after {seen} examples)",
                           {"worst": worst}, ce, time.perf_counter() - start)
    summary = f"holds on {seen} examples"
    if worst:
        summary += " (" + ", ".join(f"max {k} = {fmt_num(v, 3)}"
                                    for k, v in worst.items()) + ")"
    return CheckResult(name, True, seen, summary, {"worst": worst}, None,
                       time.perf_counter() - start)


def search(strategy: st.SearchStrategy, condition: Callable, *, n: int):
    """Find the simplest example satisfying ``condition`` (``hypothesis.find``, derandomized).

    Parameters
    ----------
    strategy : hypothesis strategy
        Draws the candidates.
    condition : callable
        ``condition(example) -> bool``: True marks a counterexample.
    n : int
        Budget of examples.

    Returns
    -------
    example : object or None
        The shrunk example, or None if there is none within ``n`` examples.
    calls : int
        Evaluations of ``condition``.
    """
    calls = 0

    def counted(x):
        nonlocal calls
        calls += 1
        return condition(x)

    try:
        with _examples_from_the_seed_alone():
            found = find(strategy, counted, settings=settings(
                max_examples=n, derandomize=True, database=None, deadline=None,
                suppress_health_check=list(HealthCheck),
                phases=[Phase.generate, Phase.shrink]))
    except (NoSuchExample, Unsatisfiable):
        return None, calls
    return found, calls


# ============================================================================= strategies
def finite_floats(lo: float, hi: float, **kw) -> st.SearchStrategy:
    """Finite floats in ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : float
        Ends of the range.
    **kw
        Passed to :func:`hypothesis.strategies.floats` (``exclude_min``, ``exclude_max``).

    Returns
    -------
    hypothesis strategy
    """
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, **kw)


def _open(lo: float, hi: float) -> st.SearchStrategy:
    return finite_floats(lo, hi, exclude_min=True, exclude_max=True)


def surface_gains() -> st.SearchStrategy:
    """Gains of surface (2): sigma1, sigma2 > 0, 1 < mu2 < 2, mu1 > mu2.

    Returns
    -------
    hypothesis strategy
        Tuples ``(sigma1, sigma2, mu1, mu2)``.
    """
    return st.tuples(finite_floats(0.01, 10), finite_floats(0.001, 1), _open(1, 2),
                     finite_floats(0, 3, exclude_min=True)).map(
        lambda g: (g[0], g[1], g[2] + g[3], g[2]))


#: Lower end of omega1: (1 + omega1)/2 of (31) must stay > 1 after rounding.
OMEGA1_MIN = 1.0 + 1e-9


def reaching_gains() -> st.SearchStrategy:
    """Gains of the reaching law of (15): k1, k2 > 0, 1 < omega1 < 3, 0 < omega2 < 1.

    Returns
    -------
    hypothesis strategy
        Tuples ``(k1, k2, omega1, omega2)``.
    """
    return st.tuples(finite_floats(0.01, 1000), finite_floats(0.01, 1000),
                     finite_floats(OMEGA1_MIN, 3, exclude_max=True), _open(0, 1))


def gains() -> st.SearchStrategy:
    """All eight gains of (15), in the order of ``ControlLawDerivation.params``.

    Returns
    -------
    hypothesis strategy
        Tuples ``(sigma1, sigma2, mu1, mu2, k1, k2, omega1, omega2)``.
    """
    return st.tuples(surface_gains(), reaching_gains()).map(lambda g: g[0] + g[1])


def _state(scale: float = 100.0) -> st.SearchStrategy:
    return st.one_of(st.just(0.0), finite_floats(-scale, scale), finite_floats(-1e-6, 1e-6))


def law_cases() -> st.SearchStrategy:
    """States of control law (15), zeros drawn often (Remark 2).

    Returns
    -------
    hypothesis strategy
        Tuples ``(gains, (e, edot, s, fhat, ghat, xdd))``.
    """
    return st.tuples(gains(), st.tuples(*[_state() for _ in range(6)]))


def holder_cases() -> st.SearchStrategy:
    """Points at or near the switching set and small steps from them (Remark 2, continuity).

    Returns
    -------
    hypothesis strategy
        Tuples ``(gains, z, h)`` with z = (e, e', s) and |h_i| <= 1.
    """
    near = st.one_of(st.just(0.0), finite_floats(-1e-3, 1e-3), finite_floats(-1.0, 1.0))
    step = st.one_of(finite_floats(-1.0, 1.0), finite_floats(-1e-6, 1e-6), st.just(0.0))
    return st.tuples(gains(), st.tuples(near, near, near), st.tuples(step, step, step))


def layer_cases() -> st.SearchStrategy:
    """States outside the sharp boundary layer of (33)-(35): |s| = delta_sharp (1 + rho).

    D = min(k1, k2) 10^u with u in [-3, 1/2] and omega2 >= 0.05, so that delta1, delta2 of
    (33)-(34) stay inside float64 (delta2 = (D/k2)^(1/omega2)).

    Returns
    -------
    hypothesis strategy
        Tuples ``(gains, D, Delta/D, edot, rho, sign)``.
    """
    layer_gains = st.tuples(surface_gains(), st.tuples(
        finite_floats(0.01, 1000), finite_floats(0.01, 1000),
        finite_floats(OMEGA1_MIN, 3, exclude_max=True),
        finite_floats(0.05, 1, exclude_max=True))).map(lambda g: g[0] + g[1])
    # |e'| >= 1e-6: N |s| of (22) stays representable (e' = 0 is the separate finding).
    edot = st.one_of(finite_floats(1e-6, 10), finite_floats(-10, -1e-6))
    return st.tuples(layer_gains, finite_floats(-3, 0.5), finite_floats(-1, 1), edot,
                     st.one_of(finite_floats(1e-6, 1e-3), finite_floats(1e-3, 1e3)),
                     st.sampled_from((1.0, -1.0))).map(
        lambda c: (c[0], min(c[0][4], c[0][5]) * 10.0 ** c[1]) + c[2:])


def reduced_cases() -> st.SearchStrategy:
    """Reduced dynamics inside the layer, (35)-(37): s(t) = theta delta cos(nu t + phase).

    Returns
    -------
    hypothesis strategy
        Tuples ``(surface gains, delta, theta, nu, phase, e0)``.
    """
    return st.tuples(st.tuples(finite_floats(0.05, 5), finite_floats(0.005, 0.5), _open(1, 2),
                               finite_floats(0.05, 2)).map(
        lambda g: (g[0], g[1], g[2] + g[3], g[2])),
        finite_floats(1e-4, 1.0), finite_floats(-1, 1), finite_floats(0, 20),
        finite_floats(0, 2 * math.pi), finite_floats(-2, 2))


def lemma1_cases() -> st.SearchStrategy:
    """Lemma 1 (16): V' = -beta1 V^a - beta2 V^b with beta > 0, a > 1 > b > 0.

    Returns
    -------
    hypothesis strategy
        Tuples ``(V0, beta1, beta2, a, b)``.
    """
    return st.tuples(finite_floats(0, 1000), finite_floats(0.01, 100), finite_floats(0.01, 100),
                     finite_floats(1, 3, exclude_min=True), finite_floats(0.02, 0.98))


def dominated_cases() -> st.SearchStrategy:
    """Lemma 1 (16) as an inequality: an extra dissipation ``gamma V``, gamma >= 0.

    Returns
    -------
    hypothesis strategy
        Tuples ``((V0, beta1, beta2, a, b), gamma)``.
    """
    return st.tuples(lemma1_cases(), finite_floats(0, 100))


def lemma2_cases() -> st.SearchStrategy:
    """Lemma 2 (21): a_i >= 0 (zeros drawn often), n = 1..8, 0 < p <= 2.

    Returns
    -------
    hypothesis strategy
        Tuples ``(a, p)`` with ``a`` a list.
    """
    a_i = st.one_of(st.just(0.0), finite_floats(0, 1000), finite_floats(1e-3, 10))
    return st.tuples(st.lists(a_i, min_size=1, max_size=8),
                     st.one_of(st.just(2.0), finite_floats(0, 2, exclude_min=True)))


def adaptive_cases() -> st.SearchStrategy:
    """Adaptive law (14) and its Jacobian (27) at eps != 0 (Remark 1).

    Returns
    -------
    hypothesis strategy
        Tuples ``(eps, phi_i, lambda1, lambda2, (alpha1, alpha2))``, alpha1 < alpha2 odd.
    """
    odd = st.sampled_from([(1, 3), (1, 5), (3, 5), (1, 7), (3, 7), (5, 7), (5, 9), (7, 9)])
    eps = st.one_of(finite_floats(1e-3, 100), finite_floats(-100, -1e-3))
    return st.tuples(eps, finite_floats(0.01, 1), finite_floats(0.01, 10),
                     finite_floats(0.01, 10), odd)


def reaching_cases() -> st.SearchStrategy:
    """The pure reaching law of (30)-(32), s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2.

    Returns
    -------
    hypothesis strategy
        Tuples ``(s0, k1, k2, omega1, omega2)``.
    """
    return st.tuples(st.one_of(finite_floats(-100, 100), finite_floats(-1e-3, 1e-3)),
                     finite_floats(0.01, 1000), finite_floats(0.01, 1000),
                     finite_floats(OMEGA1_MIN, 3, exclude_max=True), finite_floats(0.02, 0.98))

"""Breaks of a delay, disturbance, reference (or a part of f or g of time alone) between the
instants of a run's grid.

A pole between two instants (``tan(t)`` at pi/2, ``1/(cos 3t + 1/2)``) is finite at every
instant, so the grid check of :func:`fvsafc.experiments.file_checks.check_time_functions`
passes it, and the run then "diverges" there without naming the expression.
:func:`first_break` finds such a break two ways:

- **a sign change between instants** of what must not vanish: the base of a negative power
  (the argument of an absolute value there: ``1/abs(t - c)``), the cosine of a tangent's
  argument, the argument of a logarithm. Vectorised and bounded in time; it finds every
  simple root, on an instant or by bisection between two;
- **sympy's** ``continuous_domain``, which also finds roots without a sign change
  (``1/(t^2 - 2 c t + c^2)``) where it can solve for them. Some equations make it run for minutes
  (``1/(sin(t)^7 + cos(3t)^5 - 0.3)``), so it gets :data:`SYMPY_SECONDS` per expression in
  the main thread; past that, off the main thread and for a sweep's cases (one analysis per
  grid point would add up), the sign changes alone decide.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.optimize import brentq
from sympy.calculus.util import continuous_domain

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.expressions import expression_text
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.setup import control_grid
from fvsafc.simulation.time_functions import on_grid, time_function

__all__ = ["first_break", "time_parts", "continuity_problem", "check_continuous", "SYMPY_SECONDS"]

#: Time sympy's ``continuous_domain`` may take on one expression (s), in the main thread.
SYMPY_SECONDS = 1.0

#: Functions of the grammar continuous on the whole real line (with sums, products and
#: whole powers of them): an expression of these alone needs no analysis.
_CONTINUOUS = (sp.sin, sp.cos, sp.exp, sp.atan, sp.sinh, sp.cosh, sp.tanh, sp.Abs, sp.Min,
               sp.Max)


class _OutOfTime(BaseException):
    """sympy's analysis took longer than :data:`SYMPY_SECONDS`.

    A BaseException, as KeyboardInterrupt is: sympy catches ``Exception`` in places, and a
    swallowed limit let ``continuous_domain`` run on for minutes.
    """


def _can_limit() -> bool:
    """Whether :func:`_time_limit` can arm its timer: the main thread on Unix, no timer of the
    caller's own running. Elsewhere (a sweep's worker threads, dask workers) sympy is not
    called at all: an analysis without a time limit could take minutes."""
    return (threading.current_thread() is threading.main_thread()
            and hasattr(signal, "setitimer") and signal.getitimer(signal.ITIMER_REAL)[0] == 0)


@contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`_OutOfTime` in the body after ``seconds`` (only where :func:`_can_limit`)."""
    armed = [True]

    def on_alarm(signum, frame):
        if armed[0]:
            raise _OutOfTime

    previous = signal.signal(signal.SIGALRM, on_alarm)
    # Repeating: should sympy still swallow one alarm (a bare ``except``), the next one ends it.
    signal.setitimer(signal.ITIMER_REAL, seconds, 0.05)
    try:
        yield
    finally:
        while True:   # an alarm may still land here, before the timer is off: retry
            try:
                armed[0] = False
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, previous)
                break
            except _OutOfTime:
                continue


def _may_break(expr: sp.Expr) -> bool:
    """Whether ``expr`` holds something that can be discontinuous on the real line: a
    division, a fractional power, or a function outside :data:`_CONTINUOUS`."""
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.Pow):
            if node.base.free_symbols and not (node.exp.is_Integer and node.exp >= 0):
                return True
        elif isinstance(node, sp.Function) and not isinstance(node, _CONTINUOUS):
            return True
    return False


def _must_not_vanish(expr: sp.Expr) -> list[sp.Expr]:
    """Functions of ``t`` whose root is a break of ``expr``: bases of negative powers, the
    cosines of tangents' arguments, the arguments of logarithms."""
    out = []
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.Pow) and node.base.has(t_sym) and node.exp.is_negative:
            # |h| vanishes where h does, without a sign change: h's own sign marks the root.
            out.append(node.base.args[0] if isinstance(node.base, sp.Abs) else node.base)
        elif isinstance(node, sp.tan) and node.args[0].has(t_sym):
            out.append(sp.cos(node.args[0]))
        elif isinstance(node, sp.log) and node.args[0].has(t_sym):
            out.append(node.args[0])
    return out


def _must_stay_nonnegative(expr: sp.Expr) -> list[sp.Expr]:
    """Functions of ``t`` that must not go negative: the bases of fractional powers
    (``sqrt(c - t)`` is not a real number past c, and the run's is NaN there)."""
    return [node.base for node in sp.preorder_traversal(expr)
            if isinstance(node, sp.Pow) and node.base.has(t_sym)
            and not node.exp.is_integer and node.exp.is_positive]


def _first_negative(h: sp.Expr, times: np.ndarray) -> float | None:
    """The instant before the first negative or non-finite value of ``h`` (a zero is allowed:
    ``sqrt(t)`` at t = 0)."""
    if times.size == 0:
        return None
    v = on_grid(time_function(h), times)   # NaN where not a real float
    with np.errstate(invalid="ignore"):
        k = np.nonzero(~(v >= 0))[0]
    return float(times[max(int(k[0]) - 1, 0)]) if k.size else None


def _first_sign_change(h: sp.Expr, times: np.ndarray) -> float | None:
    """The first instant where ``h`` is zero or not finite, or the root of its first sign
    change between two instants."""
    if times.size < 2:
        return None
    v = on_grid(time_function(h), times)   # NaN where not a real float
    with np.errstate(invalid="ignore"):
        k = np.nonzero(~(np.sign(v[:-1]) * np.sign(v[1:]) > 0))[0]
    if not k.size:
        return None
    k = int(k[0])
    if not (v[k] != 0.0 and np.isfinite(v[k])):
        return float(times[k])
    if not (v[k + 1] != 0.0 and np.isfinite(v[k + 1])):
        # A root on an instant is that instant (it was reported one instant early).
        return float(times[k + 1])
    # Between two instants: the root to rounding, as sympy would solve for it; the instant
    # before where h has no root there (a jump of h itself).
    fn = time_function(h)
    try:
        root = brentq(lambda x: float(on_grid(fn, np.array([x]))[0]), times[k], times[k + 1],
                      xtol=1e-15, rtol=4.0 * np.finfo(float).eps)
    except (ValueError, RuntimeError):
        return float(times[k])
    return float(root)


def _sympy_break(expr: sp.Expr, run: sp.Interval, times: np.ndarray) -> float | None:
    """The first break sympy's ``continuous_domain`` finds on ``run`` in its time, or None
    (also where no time limit can be armed: the sign changes alone decide there)."""
    if not _can_limit():
        return None
    try:
        with _time_limit(SYMPY_SECONDS):
            domain = continuous_domain(expr, t_sym, run)
    except (NotImplementedError, ValueError, TypeError, RecursionError, _OutOfTime):
        return None
    found = []
    unsolved = domain.atoms(sp.ConditionSet)
    for cs in unsolved:
        if isinstance(cs.condition, sp.Eq):
            at = _first_sign_change(cs.condition.lhs - cs.condition.rhs, times)
            if at is not None:
                found.append(at)
    gap = run - domain.xreplace({cs: sp.S.EmptySet for cs in unsolved})
    if gap is not sp.S.EmptySet:
        try:
            found.append(float(gap.inf))
        except TypeError:
            pass
    return min(found) if found else None


def _pieces(expr: sp.Expr, run: sp.Interval) -> list[tuple[sp.Expr, sp.Interval]]:
    """``expr`` without steps: each piece of it with an interval of ``run`` where it holds.

    ``step`` (a ``Piecewise``) and ``sign`` are folded out; a piece is then analysed only where
    it is the expression (``step(t - 2)/(t - 1.5)`` has no pole: 0 before t = 2). A condition
    sympy cannot turn into a set ends the list (what follows it is not analysed).
    """
    if not expr.has(sp.Piecewise, sp.sign, sp.Heaviside):
        return [(expr, run)]
    sign = lambda a: sp.Piecewise((1, a > 0), (-1, a < 0), (0, True))  # noqa: E731
    heaviside = lambda a, *_: sp.Piecewise((1, a > 0), (0, a < 0), (sp.S.Half, True))  # noqa: E731
    folded = sp.piecewise_fold(expr.replace(sp.sign, sign).replace(sp.Heaviside, heaviside))
    if not isinstance(folded, sp.Piecewise):
        return [] if folded.has(sp.Piecewise) else [(folded, run)]
    out, remaining = [], run
    for piece, cond in folded.args:
        if piece.has(sp.Piecewise):
            break
        try:
            where = sp.S.Reals if cond is sp.true else cond.as_set()
        except (NotImplementedError, TypeError, ValueError, AttributeError):
            break
        active, remaining = remaining.intersect(where), remaining - where
        for part in (active.args if isinstance(active, sp.Union) else (active,)):
            if isinstance(part, sp.Interval) and part.measure > 0:
                out.append((piece, part))
    return out


def _break_on(expr: sp.Expr, span: sp.Interval, times: np.ndarray,
              solve: bool = True) -> float | None:
    """The first break of ``expr`` on ``span`` (an interval of the run), or None; sympy is
    asked only with ``solve``."""
    lo, hi = float(span.start), float(span.end)
    inside = times[(times >= lo) & (times <= hi)]
    found = [at for h in _must_not_vanish(expr)
             if (at := _first_sign_change(h, inside)) is not None]
    found += [at for h in _must_stay_nonnegative(expr)
              if (at := _first_negative(h, inside)) is not None]
    # sympy up to the instant after the first sign change: nothing later can come first, and
    # a break it solves for there is that one, located exactly.
    end = min(found, default=hi)
    upto = float(times[min(np.searchsorted(times, end) + 1, times.size - 1)])
    part = span.intersect(sp.Interval(lo, min(upto, hi)))
    solved = (_sympy_break(expr, part, inside[inside <= upto])
              if solve and isinstance(part, sp.Interval) else None)
    if solved is not None:
        return solved
    return min(found) if found else None


@lru_cache(maxsize=256)
def first_break(expr: sp.Expr, t_final: float, n_times: int,
                solve: bool = True) -> float | None:
    """The first time in [0, t_final] where a function of time is not continuous.

    A pole between two instants of the run's grid is finite at every instant, so the grid
    check passes it (module notes). A sign change between consecutive instants of what must
    not vanish (a denominator, a tangent's cosine, a logarithm's argument) marks a break,
    located by bisection between the two instants; sympy's ``continuous_domain`` adds those
    it solves for in :data:`SYMPY_SECONDS`, and where it leaves an equation ``h(t) = 0``
    unsolved, a sign change of ``h`` marks it. Steps (``step``, ``sign``) are discontinuous
    by design: their jumps are allowed, and each piece between them is analysed where it
    holds.

    Parameters
    ----------
    expr : sympy.Expr
        A function of ``t`` alone.
    t_final : float
        End of the run (s).
    n_times : int
        Instants of the grid on [0, t_final] for the sign changes.
    solve : bool, optional
        Also ask sympy (the file check); False: the sign changes alone (a sweep's cases,
        where each grid point would cost an analysis of up to :data:`SYMPY_SECONDS`).

    Returns
    -------
    float or None
        The first break, or None if there is none or neither way can tell.
    """
    if expr.free_symbols != {t_sym}:
        return None
    times = np.linspace(0.0, t_final, n_times)
    found = [at for piece, span in _pieces(expr, sp.Interval(0, t_final))
             if _may_break(piece) and (at := _break_on(piece, span, times, solve)) is not None]
    return min(found) if found else None


def _shown(expr: sp.Expr) -> str:
    """``expr`` as a file would write it: decimals, ``step(...)`` (sympy's form otherwise)."""
    # An exponent stays as it is: 1/2 prints as sqrt(...), where 0.5 printed as (...)**0.5.
    exponents = {node.exp for node in sp.preorder_traversal(expr) if isinstance(node, sp.Pow)}
    decimals = {r: sp.Float(r, 6) for r in expr.atoms(sp.Rational)
                if not r.is_Integer and r not in exponents}
    try:
        return expression_text(expr.xreplace(decimals), order="lex")
    except (ParameterError, TypeError, ValueError):
        return str(expr)


def time_parts(expr: sp.Expr) -> list[sp.Expr]:
    """The largest parts of ``expr`` that depend on time alone, in a stable order.

    ``-x1 + tan(t)`` gives ``[tan(t)]`` and ``x1/(t - 1.5)`` gives ``[1/(t - 1.5)]``: a break
    of such a part in the run is a break of the plant's f or g whatever the state. A pole that
    moves with the state (``1/(x1 - t)``) is no part of time alone and is left to the run.

    Parameters
    ----------
    expr : sympy.Expr
        An expression of the state, the delayed state and ``t``.

    Returns
    -------
    list of sympy.Expr
    """
    if t_sym not in expr.free_symbols:
        return []
    if expr.free_symbols == {t_sym}:
        return [expr]
    found: list[sp.Expr] = []
    args = expr.args
    if isinstance(expr, sp.Mul):
        # The factors of time alone of a product are one part: x1 step(t - 2)/(t - 1.5) is 0
        # before t = 2, so its 1/(t - 1.5) is no break, as d = step(t - 2)/(t - 1.5) is none.
        timed = [a for a in args if a.free_symbols == {t_sym}]
        if len(timed) > 1:
            found.append(sp.Mul(*timed))
            args = tuple(a for a in args if a.free_symbols != {t_sym})
    for arg in args:
        found.extend(part for part in time_parts(arg) if part not in found)
    return found


def continuity_problem(built, t_final: float, n_times: int, solve: bool = True,
                       keys: tuple[str, ...] = ("plant.f", "plant.g", "plant.tau", "plant.d",
                                                "controller.reference")
                       ) -> tuple[str, str] | None:
    """The first f, g, delay, disturbance or reference (in file order) with a break in the run.

    For f and g, the parts of time alone (:func:`time_parts`): ``f = -x1 + tan(t)`` breaks at
    pi/2 for any state.

    Parameters
    ----------
    built : fvsafc.experiments.build.Built
        A configuration, built.
    t_final : float
        End of the run (s).
    n_times : int
        Instants of the run's grid.
    solve : bool, optional
        As in :func:`first_break`.
    keys : tuple of str, optional
        The entries checked (default all five).

    Returns
    -------
    tuple of str or None
        The key (``plant.f[i]``, ``plant.g[i]``, ``plant.tau[i]``, ``plant.d[i]`` or
        ``controller.reference[i]``) and one line naming the expression and the time; None if
        every one is continuous.
    """
    plant = built.plant
    values = {sp.Symbol(k, real=True): v for k, v in plant.coefficients.items()}
    groups = (("plant.f", plant.f), ("plant.g", plant.g), ("plant.tau", plant.tau),
              ("plant.d", plant.d),
              ("controller.reference", [c.reference for c in built.controllers]))
    for key, exprs in groups:
        if key not in keys:
            continue
        for i, expr in enumerate(exprs):
            expr = sp.sympify(expr).xreplace(values)
            parts = time_parts(expr) if key in ("plant.f", "plant.g") else [expr]
            for part in parts:
                at = first_break(part, float(t_final), int(n_times), solve)
                if at is None:
                    continue
                what = _shown(part) if part == expr else f"its part {_shown(part)}"
                return (f"{key}[{i}]", f"{what} is not continuous at t = "
                                       f"{at:.6g} s, inside the run [0, {t_final:g}] s (a pole "
                                       f"or a gap between the control instants, which the "
                                       f"run's grid steps over)")
    return None


def check_continuous(built) -> None:
    """Refuse a configuration whose delays, disturbances or references break inside its run.

    A sweep's grid point or draw of a parameter moves a pole of ``d`` into the run
    (``d = 1/(t - c)``, ``c`` swept): the file check saw only the base configuration, and the
    run stepped over the pole as if it were "ok".

    Parameters
    ----------
    built : fvsafc.experiments.build.Built
        A configuration, built; its ``simulation`` gives the run's grid.

    Raises
    ------
    ParameterError
        Naming the entry, the expression and the time (:func:`continuity_problem`).
    """
    sim = built.simulation
    n_steps, _ = control_grid(sim["t_final"], sim["dt"], sim["substeps"])
    problem = continuity_problem(built, sim["t_final"], 2 * n_steps * sim["substeps"] + 1,
                                 solve=False)
    if problem is not None:
        raise ParameterError(f"{problem[0]}: {problem[1]}")

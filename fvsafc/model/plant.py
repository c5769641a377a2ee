"""Plants of class (1): several second-order loops with time-varying state delay.

Loop ``i`` obeys ``q_i'' = f_i(x, t) + g_i(x(t - tau_i(t)), t) + d_i(t) + u_i`` with the state
``x = [q_1, q_1', q_2, q_2', ...]``. The functions are sympy expressions in

- the current state :func:`state` (``x1, x1dot, x2, x2dot, ...``) and ``t`` for ``f``;
- the delayed state :func:`delayed` (``x1_tau, x1dot_tau, ...``: the whole state at
  ``t - tau_i(t)``, with the delay of the loop) and ``t`` for ``g``;
- ``t`` alone for the disturbance ``d`` and the delay ``tau``;
- named coefficient symbols (``coefficients``), which the ``varying`` scenarios perturb in time.

The controller never sees ``f``, ``g`` or ``d``; the simulator compiles them from these
expressions (:mod:`fvsafc.simulation.simulator`), exactly like the built-in examples, so a
user plant written in Python runs at the same speed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from fvsafc.common.checks import real_number, sequence
from fvsafc.common.errors import ParameterError
from fvsafc.model.scenario import CoefficientVariation, DisturbanceNoise

__all__ = ["t", "state", "delayed", "Plant", "CoefficientVariation", "DisturbanceNoise",
           "check_expression"]

#: Time symbol shared by every plant expression.
t = sp.Symbol("t", real=True)


def state(n_loops: int) -> tuple[sp.Symbol, ...]:
    """Current-state symbols ``(x1, x1dot, x2, x2dot, ...)`` of ``n_loops`` loops.

    Parameters
    ----------
    n_loops : int
        Number of second-order loops of the plant (1).

    Returns
    -------
    tuple of sympy.Symbol, length 2 * n_loops
        Real symbols ``x{i}`` (position ``q_i``) and ``x{i}dot`` (rate ``q_i'``), loop by loop.
    """
    out = []
    for i in range(1, n_loops + 1):
        out += [sp.Symbol(f"x{i}", real=True), sp.Symbol(f"x{i}dot", real=True)]
    return tuple(out)


def delayed(n_loops: int) -> tuple[sp.Symbol, ...]:
    """Delayed-state symbols ``(x1_tau, x1dot_tau, ...)``: the state at ``t - tau_i(t)``.

    Parameters
    ----------
    n_loops : int
        Number of second-order loops of the plant (1).

    Returns
    -------
    tuple of sympy.Symbol, length 2 * n_loops
        The names of :func:`state` with the suffix ``_tau``, in the same order.
    """
    return tuple(sp.Symbol(f"{sym.name}_tau", real=True) for sym in state(n_loops))


@lru_cache(maxsize=4096)
def _canonical_symbols(expr: sp.Expr, n_loops: int, coefficients: tuple[str, ...]) -> sp.Expr:
    """``expr`` with every symbol replaced by the canonical one of the same name.

    Symbols may have been created with other assumptions; they are matched by name. Cached:
    every run of a plant asks for its terms and delays again.
    """
    table = {s.name: s for s in (*state(n_loops), *delayed(n_loops), t,
                                 *(sp.Symbol(k, real=True) for k in coefficients))}
    return expr.xreplace({s: table[s.name] for s in expr.free_symbols if s.name in table})


#: Times at which a delay is evaluated before sympy's simplify is asked: a nonzero value at
#: any of them proves the delay is not identically zero.
_PROBE_TIMES = (0.0, 0.37, 1.9, 7.3, 41.0)


@lru_cache(maxsize=256)
def _identically_zero(expr: sp.Expr) -> bool:
    """``expr == 0`` for every t; cached, since every run of a plant asks (see delay_free)."""
    # A sample clearly away from 0 decides at once (evalf's rounding is far below 1e-9), in
    # about 20 us: sympy's assumptions (is_zero) took 1.4 ms on 0.15 + a sin(t)/(2 + cos(t)),
    # paid by every case of a sweep that draws a (new expression per value). They, then
    # simplify (0.4 s in a fresh process, most of it the first import of sympy.physics), are
    # left for delays that are tiny or zero at every probe.
    for time in _PROBE_TIMES:
        value = expr.xreplace({t: sp.Float(time)}).evalf()
        if value.is_Number and abs(value) > 1e-9:
            return False
    zero = expr.is_zero   # decisive for constants
    if zero is not None:
        return bool(zero)
    return sp.simplify(expr) == 0


def _expression(where: str, value) -> sp.Expr:
    """``value`` as a sympy expression; what sympy cannot read is refused by its place.

    Parameters
    ----------
    where : str
        Its place, e.g. ``"f[0]"``.
    value : object
        An expression, a number, or text in sympy's syntax.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ParameterError
        If sympy cannot make an expression of it, or makes a truth value or a relation
        (``None``, ``True``, ``x1 > 0``) of it.
    """
    def bad() -> ParameterError:
        # Formatted only when refused: the repr of an expression is sympy printing, which
        # cost a sweep that draws plant parameters milliseconds per case.
        return ParameterError(f"{where} must be a sympy expression, got "
                              f"{type(value).__name__} {value!r}")

    if value is None or isinstance(value, (bool, np.bool_)):
        raise bad()
    try:
        expr = sp.sympify(value)
    except (sp.SympifyError, TypeError, SyntaxError):
        raise bad() from None
    if not isinstance(expr, sp.Expr):
        # True, x1 > 0, And(...): a truth value or a relation is no function of (1).
        raise bad()
    return expr


def check_expression(where: str, expr: sp.Expr) -> None:
    """Refuse an expression the simulator cannot evaluate as a real function.

    Parameters
    ----------
    where : str
        Names it in the message (``f[0]``, ``reference of loop 1``).
    expr : sympy.Expr
        The expression.

    Raises
    ------
    ParameterError
        For a complex, infinite or undefined value (``I``, ``zoo``, ``nan``, ``oo``), a
        function without a definition (``h(x1)``), or an unevaluated derivative or integral.
    """
    if expr.has(sp.I, sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise ParameterError(f"{where} must be real-valued and finite, got {expr}")
    undefined = sorted({str(type(f)) for f in expr.atoms(AppliedUndef)})
    if undefined:
        raise ParameterError(f"{where} uses function(s) {undefined} without a definition, got "
                             f"{expr}")
    if expr.has(sp.Derivative, sp.Integral):
        raise ParameterError(f"{where} holds an unevaluated derivative or integral (give its "
                             f"closed form), got {expr}")


#: Longest unit text: a label, not a sentence.
MAX_UNIT_LENGTH = 16
#: Characters a unit may not hold: markup of the figures (matplotlib's $...$), the Markdown
#: tables (|) and the pages.
UNIT_MARKUP = "$|\\`<>{}[]"


def unit_problem(unit) -> str:
    """Why ``unit`` cannot label an output, or ``""`` when it can.

    Parameters
    ----------
    unit : object
        A candidate unit text (``"m"``, ``"rad"``, ``"°"``).

    Returns
    -------
    str
        Empty, or the violated rule with the value.
    """
    if not (isinstance(unit, str) and unit.strip() == unit and 0 < len(unit) <= MAX_UNIT_LENGTH
            and unit.isprintable()):
        return (f"must be a printable text of 1 to {MAX_UNIT_LENGTH} characters without "
                f"surrounding spaces, got {unit!r}")
    bad = sorted({c for c in unit if c in UNIT_MARKUP})
    if bad:
        return (f"must not hold {' '.join(bad)} (markup in figures, tables and pages), got "
                f"{unit!r}")
    return ""


def _units(units, n: int) -> tuple[str, ...]:
    """Validated ``units`` of a plant of ``n`` loops: empty, or one short printable text each."""
    if isinstance(units, str):
        raise ParameterError(f"units must be a sequence of one unit per loop ({n}), got the "
                             f"string {units!r}")
    items = tuple(sequence("units", units))
    if items and len(items) != n:
        raise ParameterError(f"units must hold one unit per loop ({n}), got {len(items)}: "
                             f"{list(items)}")
    for i, u in enumerate(items):
        problem = unit_problem(u)
        if problem:
            raise ParameterError(f"units[{i}] {problem}")
    return items


@dataclass(frozen=True)
class Plant:
    """A plant of class (1) with one second-order loop per controller.

    Parameters
    ----------
    name : str
    f, g, d, tau : sequence of sympy expressions, one per loop
        See the module docstring for the symbols each may use.
    x0 : sequence of float, length 2 * n_loops
        Initial state; the default history for t <= 0 is this constant.
    coefficients : mapping of str to float
        Nominal values of the named coefficient symbols used in ``f`` and ``g``.
    variation : CoefficientVariation, optional
        Time variation of the coefficients.
    noise : DisturbanceNoise, optional
        Random part of ``d``.
    description : str
        One line for reports.
    units : sequence of str
        Unit of each loop's output ``q_i`` (``"rad"``, ``"m"``), one per loop, for labels and
        saved traces (``q_i'`` is in unit/s, ``u_i`` in unit/s^2); empty: not stated, and
        nothing is labelled with a unit.
    """

    name: str
    f: tuple[sp.Expr, ...]
    g: tuple[sp.Expr, ...]
    tau: tuple[sp.Expr, ...]
    x0: tuple[float, ...]
    d: tuple[sp.Expr, ...] = ()
    coefficients: Mapping[str, float] = field(default_factory=dict)
    variation: CoefficientVariation | None = None
    noise: DisturbanceNoise | None = None
    description: str = ""
    units: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"name must be a non-empty string, got {self.name!r}")
        for name, kind in (("variation", CoefficientVariation), ("noise", DisturbanceNoise)):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise ParameterError(f"{name} must be a {kind.__name__} or None, got "
                                     f"{type(value).__name__} {value!r}")
        n = len(sequence("f", self.f))
        if n == 0:
            raise ParameterError("a plant needs at least one loop (f is empty)")
        for name in ("f", "g", "tau", "d"):
            items = sequence(name, getattr(self, name))
            if name == "d" and not items:
                items = (sp.Integer(0),) * n
            object.__setattr__(self, name, tuple(_expression(f"{name}[{i}]", v)
                                                 for i, v in enumerate(items)))
        for name in ("g", "tau", "d"):
            if len(getattr(self, name)) != n:
                got = len(getattr(self, name))
                raise ParameterError(f"{name} must have one expression per loop ({n}), got {got}")
        x0 = tuple(real_number(f"x0[{j}]", v) for j, v in enumerate(sequence("x0", self.x0)))
        if len(x0) != 2 * n or not all(np.isfinite(x0)):
            raise ParameterError(
                f"x0 must hold 2 * n_loops = {2 * n} finite numbers, got {self.x0}")
        object.__setattr__(self, "x0", x0)
        if not isinstance(self.coefficients, Mapping):
            raise ParameterError("coefficients must map names to numbers, got "
                                 f"{type(self.coefficients).__name__} {self.coefficients!r}")
        object.__setattr__(self, "coefficients", {str(k): real_number(f"coefficient {k}", v)
                                                  for k, v in self.coefficients.items()})
        bad = {k: v for k, v in self.coefficients.items() if not np.isfinite(v)}
        if bad:
            k, v = next(iter(bad.items()))
            raise ParameterError(f"coefficient {k} must be finite, got {v}")
        # Symbols are matched by name: a coefficient named x1 would replace the state x1
        # in f (and its variation would perturb it).
        taken = {s.name for s in (*state(n), *delayed(n), t)}
        clash = sorted(set(self.coefficients) & taken)
        if clash:
            raise ParameterError(f"coefficient names must differ from the state, delayed-state "
                                 f"and time symbols ({', '.join(sorted(taken))}), got "
                                 f"{', '.join(clash)}")
        for name in ("f", "g", "tau", "d"):
            for i, expr in enumerate(getattr(self, name)):
                check_expression(f"{name}[{i}]", expr)
        object.__setattr__(self, "units", _units(self.units, n))
        coef = set(self.coefficient_symbols)
        allowed_f = set(state(n)) | {t} | coef
        allowed_g = set(delayed(n)) | {t} | coef
        self._check_symbols("f", self.f, allowed_f)
        self._check_symbols("g", self.g, allowed_g)
        self._check_symbols("tau", self.tau, {t})
        self._check_symbols("d", self.d, {t})

    @staticmethod
    def _check_symbols(name: str, exprs: Sequence[sp.Expr], allowed: set) -> None:
        names = {s.name for s in allowed}
        for i, expr in enumerate(exprs):
            bad = {s.name for s in expr.free_symbols} - names
            if bad:
                raise ParameterError(
                    f"{name}[{i}] uses symbols {sorted(bad)}; allowed: {sorted(names)}")

    @property
    def n_loops(self) -> int:
        return len(self.f)

    @property
    def n_states(self) -> int:
        return 2 * self.n_loops

    @property
    def coefficient_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(sp.Symbol(k, real=True) for k in self.coefficients)

    def _rename(self, expr: sp.Expr) -> sp.Expr:
        return _canonical_symbols(expr, self.n_loops, tuple(self.coefficients))

    @property
    def delay_free(self) -> tuple[bool, ...]:
        """Loops whose delay is identically zero.

        Returns
        -------
        tuple of bool
            ``tau_i(t) = 0`` for every t (the expression simplifies to 0).
        """
        return tuple(_identically_zero(self.delay(i)) for i in range(self.n_loops))

    def sampled_data_form(self, h: float) -> Plant:
        """The same plant with its delay-free loops written as ordinary ODE terms.

        A loop with ``tau_i = 0`` has ``g_i(x(t - 0)) = g_i(x(t))``: the form moves it into
        ``f_i`` (the delayed symbols replaced by the current state) and leaves ``g_i = 0``,
        so the plant integrates as an ordinary sampled-data loop. The delay of such a loop
        becomes the step ``h``, which keeps its history lookups inside the stored nodes; they
        serve no estimate: the g-estimator of the fuzzy controllers (5)-(7) reads
        x(t - 0) = x(t), the current state (``g_now`` of
        :func:`fvsafc.simulation.setup.loop_arrays`, which takes the plant as given).

        Parameters
        ----------
        h : float
            Integration step of the run (s).

        Returns
        -------
        Plant
            ``self`` when no loop is delay-free.
        """
        free = self.delay_free
        if not any(free):
            return self
        n = self.n_loops
        now = dict(zip(delayed(n), state(n)))
        f, g, tau = list(self.f), list(self.g), list(self.tau)
        for i in range(n):
            if free[i]:
                f[i] = self._rename(self.f[i]) + self._rename(self.g[i]).xreplace(now)
                g[i] = sp.Integer(0)
                tau[i] = sp.Float(h)
        return Plant(name=self.name, f=tuple(f), g=tuple(g), tau=tuple(tau), x0=self.x0,
                     d=self.d, coefficients=self.coefficients, variation=self.variation,
                     noise=self.noise, description=self.description, units=self.units)

    def lumped(self, i: int) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """``(f_i, g_i, d_i)`` with canonical symbols.

        Parameters
        ----------
        i : int
            Loop index, from 0.

        Returns
        -------
        f_i, g_i, d_i : sympy.Expr
            The loop's terms of (1), with every symbol replaced by the one of :func:`state`,
            :func:`delayed`, ``t`` or the coefficient symbols of the same name.
        """
        return self._rename(self.f[i]), self._rename(self.g[i]), self._rename(self.d[i])

    def delay(self, i: int) -> sp.Expr:
        """Delay ``tau_i(t)`` (s) of loop ``i`` with the canonical time symbol.

        Parameters
        ----------
        i : int
            Loop index, from 0.

        Returns
        -------
        sympy.Expr
            ``tau_i`` as an expression in :data:`t` alone.
        """
        return self._rename(self.tau[i])

    def with_changes(self, **changes) -> Plant:
        """A copy with some fields replaced (e.g. another ``x0`` or coefficient value).

        Parameters
        ----------
        **changes
            New values of fields of :class:`Plant`, by name (``x0=...``,
            ``coefficients=...``, ...).

        Returns
        -------
        Plant
            The copy, validated again like a new plant.
        """
        from dataclasses import replace

        return replace(self, **changes)

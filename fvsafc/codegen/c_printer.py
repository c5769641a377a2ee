"""C99 source printed from sympy expressions, operation for operation as the numba printer.

The embedded controller (:mod:`fvsafc.codegen.c_export`) runs the expressions of the symbolic
derivation (:mod:`fvsafc.derive.symbolic`) in C. They are printed here rather than through
casadi's C code generator: casadi evaluates its own expression graph (it re-associates, e.g.
``1/(mu2 sigma2)`` becomes ``(1/mu2)/sigma2``, and passes every value through pointer arrays
and work vectors that ``-Wextra`` flags as unused), so its C would differ from the simulator's
compiled law in the last bits. :class:`CPrinter` is the C twin of
:class:`fvsafc.codegen.printer.NumbaPrinter`: the same term order, the same common
subexpressions and shared powers (the same
:func:`fvsafc.codegen.printer.reduce_expressions` call), the same parenthesisation, and for each
operation the C one that rounds as numba's does: ``fabs`` for ``abs``, ``pow`` for a real
power (through the library's ``fvsafc_fabs``/``fvsafc_pow`` macros, the float functions under
``-DFVSAFC_FLOAT``), multiplication by squaring for a literal integer power (numba unrolls
it so), Python's ``min``/``max`` as selects. Double-precision C therefore computes the
compiled law (15), the surface (2) and the rate of (14) to the bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from fvsafc.codegen.printer import (
    POWER_FROM_SHARED,
    SHARED_POWER_FORMS,
    NumbaPrinter,
    reduce_expressions,
    shared_power_of,
)

__all__ = ["CPrinter", "c_function_source", "c_comment", "C_HELPERS"]


def _shared_power_helper(name: str) -> str:
    # C of the printer's helper `name` (SHARED_POWER_FORMS): the same operations and guards.
    _, _, first, second = SHARED_POWER_FORMS[name]
    normal = "{v} >= FVSAFC_REAL_MIN && {v} < (fvsafc_real)INFINITY"
    inner = ["if (" + normal.format(v="r") + ") {", "    return r;", "}"]
    if second:
        body = [f"const fvsafc_real q = {first};", "if (" + normal.format(v="q") + ") {",
                f"    const fvsafc_real r = {second};", *("    " + x for x in inner), "}"]
    else:
        body = [f"const fvsafc_real r = {first};", *inner]
    return "\n".join([
        f"/* b**c from ba = {shared_power_of(name)}, a power shared with another term (the",
        f"   simulator's {name}); pow where an operand or a result is not a normal number. */",
        f"static fvsafc_real fvsafc{name}(fvsafc_real b, fvsafc_real ba, fvsafc_real c)",
        "{",
        "    if (" + normal.format(v="b") + " && " + normal.format(v="ba") + ") {",
        *("        " + x for x in body),
        "    }",
        "    return fvsafc_pow(b, c);",
        "}",
    ]) + "\n"


#: Static helpers the printed C calls, by name; a file defines those it uses, before its
#: functions (fvsafc_real is the library's floating type, double or, with -DFVSAFC_FLOAT,
#: float).
C_HELPERS: dict[str, str] = {
    "fvsafc_sgn": """\
/* sgn(0) = 0, so sig(0)^p = 0 for every p > 0 (as the simulator's _sgn). */
static fvsafc_real fvsafc_sgn(fvsafc_real z)
{
    if (z > 0) {
        return 1;
    }
    if (z < 0) {
        return -1;
    }
    return 0;
}
""",
    # Python's min(a, b) and max(a, b) as numba compiles them: a select on one comparison.
    "fvsafc_min": """\
static fvsafc_real fvsafc_min(fvsafc_real a, fvsafc_real b)
{
    return b < a ? b : a;
}
""",
    "fvsafc_max": """\
static fvsafc_real fvsafc_max(fvsafc_real a, fvsafc_real b)
{
    return b > a ? b : a;
}
""",
    # b**c from a shared power (fvsafc.codegen.printer.share_powers).
    **{f"fvsafc{name}": _shared_power_helper(name) for name in SHARED_POWER_FORMS},
}

#: Functions of ``math`` with the same name and rounding in C99's <math.h>.
_C99_MATH = frozenset({"sin", "cos", "tan", "exp", "log", "tanh", "atan", "sinh", "cosh",
                       "asin", "acos", "sqrt", "atan2"})


def _power_by_squaring(base: str, n: int) -> str:
    # numba unrolls x**n for a literal integer n by squaring (res *= x on odd bits, x *= x):
    # the same products in the same order.
    res = None
    x = f"({base})"
    while n:
        if n & 1:
            res = x if res is None else f"({res}*{x})"
        n >>= 1
        if n:
            x = f"({x}*{x})"
    return res


#: 1 in the working precision (double, or float with -DFVSAFC_FLOAT).
_ONE = "(fvsafc_real)1.0"


class CPrinter(NumbaPrinter):
    """Print sympy expressions as C99 that rounds as the numba-printed Python does.

    Only what the control laws, surfaces and adaptive rates use is accepted: numbers, symbols,
    sums, products, powers, ``Abs``, ``sign``, ``Min``, ``Max`` and the elementary functions of
    C99's <math.h>. Anything else is refused by name, never approximated.
    """

    def _print_Abs(self, expr):
        return f"fvsafc_fabs({self._print(expr.args[0])})"

    def _print_sign(self, expr):
        return f"fvsafc_sgn({self._print(expr.args[0])})"

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.args
        b = self._print(base)
        if exp.is_Integer and abs(int(exp)) <= 4:
            # As NumbaPrinter: x**n with a literal n, which numba unrolls (1/x**n if n < 0).
            n = int(exp)
            if n == 0:
                return _ONE
            prod = _power_by_squaring(b, abs(n))
            return prod if n > 0 else f"{_ONE}/({prod})"
        if exp == sp.Rational(1, 2):
            return f"fvsafc_sqrt({b})"
        if exp == -sp.Rational(1, 2):
            return f"{_ONE}/fvsafc_sqrt({b})"
        if exp == -1:
            return f"{_ONE}/({b})"
        # Any other power, a larger integer one too: NumbaPrinter prints it with a float
        # exponent (x**7.0), which numba computes by pow.
        return f"fvsafc_pow({b}, {self._print(exp)})"

    # Numbers in the working precision: a bare 2.0 would make the float build compute in
    # double (and pull soft-double into an FPU-less target). The double build is unchanged.
    def _print_Float(self, expr):
        text = super()._print_Float(abs(expr))
        return f"-(fvsafc_real){text}" if expr < 0 else f"(fvsafc_real){text}"

    def _print_Integer(self, expr):
        text = super()._print_Integer(abs(expr))
        return f"-(fvsafc_real){text}" if expr < 0 else f"(fvsafc_real){text}"

    def _print_Rational(self, expr):
        return f"((fvsafc_real){int(expr.p)}.0/(fvsafc_real){int(expr.q)}.0)"

    def _print_Min(self, expr):
        acc = self._print(expr.args[0])
        for a in expr.args[1:]:
            acc = f"fvsafc_min({acc}, {self._print(a)})"
        return acc

    def _print_Max(self, expr):
        acc = self._print(expr.args[0])
        for a in expr.args[1:]:
            acc = f"fvsafc_max({acc}, {self._print(a)})"
        return acc

    def _print_known_func(self, expr):
        name = self.known_functions[expr.__class__.__name__].split(".")[-1]
        if name not in _C99_MATH:
            raise NotImplementedError(f"no C99 counterpart for {expr.func.__name__}: {expr}")
        return f"{name}({', '.join(self._print(a) for a in expr.args)})"

    def _print_Function(self, expr):
        if expr.func.__name__ in POWER_FROM_SHARED:
            return f"fvsafc{expr.func.__name__}({', '.join(self._print(a) for a in expr.args)})"
        raise NotImplementedError(f"no C99 counterpart for {expr.func.__name__}: {expr}")

    def _print_Symbol(self, expr):
        name = "".join(ch if ch.isalnum() else "_" for ch in expr.name)
        return name if not name[0].isdigit() and not name.startswith("_") else f"v{name}"

    def _print_NaN(self, expr):
        raise NotImplementedError(f"NaN in a printed C expression: {expr}")

    def _print_Infinity(self, expr):
        raise NotImplementedError(f"infinity in a printed C expression: {expr}")

    _print_NegativeInfinity = _print_Infinity
    _print_ComplexInfinity = _print_Infinity


def c_comment(text: str) -> str:
    """``text`` made safe inside a C block comment (no ``*/``, one line).

    Parameters
    ----------
    text : str
        Any text, e.g. an experiment's name from a file.

    Returns
    -------
    str
        The text with ``*/`` broken up and line breaks replaced by spaces.
    """
    return " ".join(text.replace("*/", "* /").replace("/*", "/ *").split())


def c_function_source(name: str, inputs: Sequence[sp.Symbol], outputs: Sequence[sp.Expr], *,
                      out_names: Sequence[str] | None = None, doc: str = "",
                      static: bool = True) -> str:
    """C99 function computing ``outputs`` from scalar ``inputs``, as the numba printer would.

    One output is returned; several are written through pointer arguments named
    ``out_names``. Shared powers and common subexpressions are eliminated by the reduction of
    :func:`fvsafc.codegen.printer.function_source`
    (:func:`fvsafc.codegen.printer.reduce_expressions`), so the temporaries are the
    simulator's.

    Parameters
    ----------
    name : str
        C function name.
    inputs : sequence of sympy.Symbol
        Scalar arguments, in order (type ``fvsafc_real``).
    outputs : sequence of sympy.Expr
        Expressions in ``inputs``.
    out_names : sequence of str, optional
        Names of the output pointers; required for several outputs.
    doc : str
        Comment above the function.
    static : bool
        Give the function internal linkage.

    Returns
    -------
    str
        C source of the function.

    Raises
    ------
    ValueError
        If an expression uses a symbol that is no input, or several outputs have no names.
    NotImplementedError
        For a sympy node with no C99 counterpart.
    """
    printer = CPrinter()
    exprs = [sp.sympify(x) for x in outputs]
    if len(exprs) != 1 and (out_names is None or len(out_names) != len(exprs)):
        raise ValueError(f"{name}: several outputs need one output name each")
    missing = {x.name for ex in exprs for x in ex.free_symbols} - {x.name for x in inputs}
    if missing:
        raise ValueError(f"{name}: expression uses symbols that are no inputs: {sorted(missing)}")
    repl, reduced = reduce_expressions(exprs)
    args = [f"fvsafc_real {printer.doprint(x)}" for x in inputs]
    if len(exprs) == 1:
        head = f"fvsafc_real {name}({', '.join(args) or 'void'})"
    else:
        head = f"void {name}({', '.join(args + [f'fvsafc_real *{o}' for o in out_names])})"
    lines = [f"/* {c_comment(doc)} */"] if doc else []
    lines += [("static " if static else "") + head, "{"]
    used = {x.name for ex in exprs for x in ex.free_symbols}
    # An input the expression does not use (the linear laws ignore e) is still an argument.
    lines += [f"    (void){printer.doprint(x)};" for x in inputs if x.name not in used]
    lines += [f"    const fvsafc_real {printer.doprint(sym)} = {printer.doprint(val)};"
              for sym, val in repl]
    if len(exprs) == 1:
        lines.append(f"    return {printer.doprint(reduced[0])};")
    else:
        lines += [f"    *{o} = {printer.doprint(x)};" for o, x in zip(out_names, reduced)]
    lines.append("}")
    return "\n".join(lines) + "\n"

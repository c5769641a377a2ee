"""casadi SX functions translated from the same sympy expressions the simulator compiles.

:func:`to_casadi` maps a sympy expression node by node onto casadi's symbolic operations (an
unsupported function is refused by name, never approximated); :func:`casadi_function` wraps a
set of outputs as a ``casadi.Function`` for optimisation or code export.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

__all__ = ["to_casadi", "casadi_function"]


# ----------------------------------------------------------------------------- casadi
def to_casadi(expr: sp.Expr, symbols: Mapping[sp.Symbol, object]):
    """Translate a sympy expression into a casadi SX/MX expression.

    Parameters
    ----------
    expr : sympy.Expr
        Expression built from numbers, ``pi``, ``E``, sums, products, powers, ``Min``,
        ``Max`` and the elementary functions ``sin, cos, tan, exp, log, Abs, sign, tanh,
        atan, sinh, cosh, asin, acos``.
    symbols : mapping from sympy symbols to casadi expressions
        The casadi counterpart of every free symbol of ``expr``.

    Returns
    -------
    casadi.SX or casadi.MX or float
        The translated expression, of the type of the values of ``symbols``; a float if
        ``expr`` is a number.

    Raises
    ------
    KeyError
        For a free symbol of ``expr`` missing from ``symbols``.
    NotImplementedError
        For a sympy node with no casadi counterpart (the translation never guesses).
    ValueError
        For a number that is not finite (``nan``, ``oo``).
    """
    import casadi as ca

    unary = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
             sp.Abs: ca.fabs, sp.sign: ca.sign, sp.tanh: ca.tanh, sp.atan: ca.atan,
             sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.asin: ca.asin, sp.acos: ca.acos}

    def walk(x: sp.Expr):
        if x.is_Symbol:
            try:
                return symbols[x]
            except KeyError:
                raise KeyError(f"no casadi symbol given for {x}") from None
        if x.is_Number or x in (sp.pi, sp.E):
            if not x.is_finite:
                # nan, oo: a function that returns them everywhere is no translation
                raise ValueError(f"no finite value for the number {x} in {expr}")
            return float(x)
        if x.is_Add:
            acc = walk(x.args[0])
            for a in x.args[1:]:
                acc = acc + walk(a)
            return acc
        if x.is_Mul:
            acc = walk(x.args[0])
            for a in x.args[1:]:
                acc = acc * walk(a)
            return acc
        if x.is_Pow:
            base, exp = x.args
            if exp.is_Integer:
                return ca.power(walk(base), int(exp))
            return ca.power(walk(base), walk(exp))
        if isinstance(x, (sp.Min, sp.Max)):
            op = ca.fmin if isinstance(x, sp.Min) else ca.fmax
            acc = walk(x.args[0])
            for a in x.args[1:]:
                acc = op(acc, walk(a))
            return acc
        if x.func in unary:
            return unary[x.func](walk(x.args[0]))
        raise NotImplementedError(f"no casadi translation for {x.func.__name__}: {x}")

    return walk(sp.sympify(expr))


def casadi_function(name: str, inputs: Sequence[sp.Symbol], outputs: Mapping[str, sp.Expr]):
    """A ``casadi.Function`` of scalar SX inputs named like the sympy symbols.

    Parameters
    ----------
    name : str
        Name of the casadi function.
    inputs : sequence of sympy.Symbol
        Scalar inputs in order; each becomes ``casadi.SX.sym(symbol.name)``.
    outputs : mapping of str to sympy.Expr
        Output name to expression in ``inputs``, translated by :func:`to_casadi`.

    Returns
    -------
    casadi.Function
        One scalar input per symbol and one output per entry of ``outputs``, in order, with
        those names.

    Raises
    ------
    TypeError
        For an input that is not a sympy symbol.
    ValueError
        For two inputs of the same name, or an output :func:`to_casadi` refuses.
    """
    import casadi as ca

    inputs = tuple(inputs)
    for sym in inputs:
        if not isinstance(sym, sp.Symbol):
            raise TypeError(f"inputs must be sympy symbols, got {type(sym).__name__} {sym}")
    names = [sym.name for sym in inputs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"inputs must have distinct names, got {dup} more than once")
    sx = {sym: ca.SX.sym(sym.name) for sym in inputs}
    outs = [to_casadi(expr, sx) for expr in outputs.values()]
    return ca.Function(name, [sx[sym] for sym in inputs], outs,
                       [sym.name for sym in inputs], list(outputs))

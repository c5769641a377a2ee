"""Whitelist grammar for the math expressions of experiment files.

A plant written in an experiment file gives ``f``, ``g``, the delay and the disturbance as text
such as ``"a1*sin(x1)*x2dot"`` or ``"0.7*cos(t) + 2"``. The text is never handed to ``eval`` or
``sympify``: a tokenizer and a recursive-descent parser accept exactly this grammar and build
the sympy expression node by node, so nothing in the file can name a Python object::

    expr   := term (("+" | "-") term)*
    term   := unary (("*" | "/") unary)*
    unary  := ("+" | "-") unary | power
    power  := atom (("^" | "**") unary)?          right-associative: 2^3^2 = 2^9
    atom   := NUMBER | NAME | NAME "(" expr ("," expr)* ")" | "(" expr ")"

``-x^2`` is ``-(x^2)`` and ``x^-2`` is allowed, as in ordinary notation. Numbers are decimal
(``2``, ``0.7``, ``1e-3``) and become exact rationals, so ``0.7*cos(t)`` prints the same source
as the built-in ``Rational(7, 10)*cos(t)``. ``NAME`` must be in the caller's symbol table (state
symbols, ``t``, coefficients) or be the constant ``pi``; function names come from
:data:`FUNCTIONS`. Every failure raises :class:`ExpressionError` naming where the text came
from, the reason, the column and the offending token.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from fvsafc.common.errors import ParameterError

__all__ = ["ExpressionError", "FUNCTIONS", "CONSTANTS", "parse_expression", "tokenize"]

#: Longest accepted expression: a guard against pathological input, not a modelling limit.
MAX_LENGTH = 10_000
#: Deepest accepted nesting of parentheses/unary operators (keeps recursion far from Python's).
MAX_DEPTH = 100
#: Largest |exponent| of a power of two numbers, which sympy evaluates exactly.
MAX_NUMERIC_EXPONENT = 1000


def _step(x: sp.Expr) -> sp.Expr:
    return sp.Piecewise((sp.Integer(1), x >= 0), (sp.Integer(0), True))


#: Named functions: name -> (number of arguments, sympy constructor).
FUNCTIONS: dict[str, tuple[int, Callable[..., sp.Expr]]] = {
    "sin": (1, sp.sin), "cos": (1, sp.cos), "tan": (1, sp.tan),
    "asin": (1, sp.asin), "acos": (1, sp.acos), "atan": (1, sp.atan), "atan2": (2, sp.atan2),
    "sinh": (1, sp.sinh), "cosh": (1, sp.cosh), "tanh": (1, sp.tanh),
    "exp": (1, sp.exp), "log": (1, sp.log), "sqrt": (1, sp.sqrt),
    "abs": (1, sp.Abs), "sign": (1, sp.sign), "min": (2, sp.Min), "max": (2, sp.Max),
    # Unit step, 1 for x >= 0: a sudden disturbance d = 2*step(t - 5).
    "step": (1, _step),
}
#: Named constants.
CONSTANTS: dict[str, sp.Expr] = {"pi": sp.pi}


class ExpressionError(ParameterError):
    """Text that is not an expression of the whitelist grammar (or uses unknown names)."""


@dataclass(frozen=True)
class Token:
    """One token of an expression.

    Attributes
    ----------
    kind : {"num", "name", "op", "end"}
        Number, name, operator or the end of the text.
    text : str
        The token as written.
    col : int
        1-based column in the source text.
    """

    kind: str
    text: str
    col: int


_TOKEN = re.compile(r"""
    (?P<ws>\s+)
  | (?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*)
  | (?P<op>\*\*|[-+*/^(),])
""", re.VERBOSE)


def tokenize(text: str, where: str = "expression") -> list[Token]:
    """Split ``text`` into the tokens of the grammar.

    Parameters
    ----------
    text : str
        The expression.
    where : str
        Where the text comes from, for error messages.

    Returns
    -------
    list of Token
        Numbers, names and operators, then one ``end`` token.

    Raises
    ------
    ExpressionError
        On a character outside the grammar, naming its column.
    """
    tokens: list[Token] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise ExpressionError(f"{where}: cannot parse {text!r}: unexpected character "
                                  f"{text[pos]!r} at column {pos + 1}")
        if m.lastgroup != "ws":
            tokens.append(Token(m.lastgroup, m.group(), pos + 1))
        pos = m.end()
    tokens.append(Token("end", "", len(text) + 1))
    return tokens


class _Parser:
    def __init__(self, text: str, symbols: Mapping[str, sp.Symbol], where: str):
        self.text, self.symbols, self.where = text, symbols, where
        self.tokens = tokenize(text, where)
        self.i = 0
        self.depth = 0

    # ------------------------------------------------------------------ helpers
    def error(self, reason: str, tok: Token | None = None) -> ExpressionError:
        tok = tok or self.peek
        what = "end of text" if tok.kind == "end" else f"token {tok.text!r}"
        return ExpressionError(f"{self.where}: cannot parse {self.text!r}: {reason} at column "
                               f"{tok.col} ({what})")

    @property
    def peek(self) -> Token:
        return self.tokens[self.i]

    def take(self) -> Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def accept(self, *ops: str) -> Token | None:
        if self.peek.kind == "op" and self.peek.text in ops:
            return self.take()
        return None

    def expect(self, op: str) -> Token:
        tok = self.accept(op)
        if tok is None:
            raise self.error(f"expected {op!r}")
        return tok

    def nest(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(f"nesting deeper than {MAX_DEPTH}")

    # ------------------------------------------------------------------ grammar
    def parse(self) -> sp.Expr:
        if self.peek.kind == "end":
            raise self.error("empty expression")
        expr = self.expr()
        if self.peek.kind != "end":
            raise self.error("expected an operator or the end of the expression")
        return expr

    def expr(self) -> sp.Expr:
        out = self.term()
        while (op := self.accept("+", "-")) is not None:
            rhs = self.term()
            out = out + rhs if op.text == "+" else out - rhs
        return out

    def term(self) -> sp.Expr:
        out = self.unary()
        while (op := self.accept("*", "/")) is not None:
            rhs = self.unary()
            out = out * rhs if op.text == "*" else out / rhs
        return out

    def unary(self) -> sp.Expr:
        op = self.accept("+", "-")
        if op is None:
            return self.power()
        self.nest()
        operand = self.unary()
        self.depth -= 1
        return -operand if op.text == "-" else operand

    def power(self) -> sp.Expr:
        base = self.atom()
        op = self.accept("^", "**")
        if op is None:
            return base
        self.nest()
        exponent = self.unary()
        self.depth -= 1
        if base.is_Number and exponent.is_Number and abs(exponent) > MAX_NUMERIC_EXPONENT:
            # sympy would evaluate the exact power: 10^10^10 has ten billion digits.
            raise self.error(f"numeric exponent {exponent} beyond +-{MAX_NUMERIC_EXPONENT}", op)
        return sp.Pow(base, exponent)

    def atom(self) -> sp.Expr:
        tok = self.take()
        if tok.kind == "num":
            return sp.Rational(Fraction(tok.text))
        if tok.kind == "name":
            if self.peek.kind == "op" and self.peek.text == "(":
                return self.call(tok)
            if tok.text in self.symbols:
                return self.symbols[tok.text]
            if tok.text in CONSTANTS:
                return CONSTANTS[tok.text]
            if tok.text in FUNCTIONS:
                raise self.error(f"function {tok.text!r} needs arguments in parentheses", tok)
            allowed = sorted({*self.symbols, *CONSTANTS})
            raise self.error(f"unknown name {tok.text!r} (allowed: {', '.join(allowed)})", tok)
        if tok.kind == "op" and tok.text == "(":
            self.nest()
            inner = self.expr()
            self.depth -= 1
            self.expect(")")
            return inner
        raise self.error("expected a number, a name or '('", tok)

    def call(self, name: Token) -> sp.Expr:
        if name.text not in FUNCTIONS:
            raise self.error(f"unknown function {name.text!r} (allowed: "
                             f"{', '.join(sorted(FUNCTIONS))})", name)
        n_args, build = FUNCTIONS[name.text]
        self.expect("(")
        self.nest()
        args = [self.expr()]
        while self.accept(",") is not None:
            args.append(self.expr())
        self.depth -= 1
        self.expect(")")
        if len(args) != n_args:
            raise self.error(f"{name.text} takes {n_args} argument(s), got {len(args)}", name)
        return build(*args)


def parse_expression(text: str, symbols: Mapping[str, sp.Symbol], *,
                     where: str = "expression") -> sp.Expr:
    """Parse ``text`` by the whitelist grammar into a sympy expression.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"0.5*sin(x1)*x2dot"``.
    symbols : mapping of str to sympy.Symbol
        The names the text may use (besides :data:`CONSTANTS` and :data:`FUNCTIONS`).
    where : str
        Where the text comes from (``"plant.toml: plant.f[1]"``), for error messages.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExpressionError
        On text outside the grammar, unknown names or functions, a wrong number of arguments,
        or a result that is not finite (``1/0``).
    """
    if not isinstance(text, str):
        raise ExpressionError(f"{where}: an expression must be a string, got "
                              f"{type(text).__name__} {text!r}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"{where}: expression longer than {MAX_LENGTH} characters")
    for name in symbols:
        if name in FUNCTIONS or name in CONSTANTS:
            raise ExpressionError(f"{where}: symbol name {name!r} shadows a function or constant")
    expr = _Parser(text, symbols, where).parse()
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ExpressionError(f"{where}: {text!r} is not finite (it evaluates to {expr})")
    return expr

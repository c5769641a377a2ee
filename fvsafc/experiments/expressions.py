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
with ASCII digits (``2``, ``0.7``, ``1e-3``) and become exact rationals, so ``0.7*cos(t)``
prints the same source as the built-in ``Rational(7, 10)*cos(t)``.

Sizes are bounded before sympy computes anything: a literal has at most
:data:`MAX_LITERAL_DIGITS` digits and a decimal exponent within +-:data:`MAX_LITERAL_EXPONENT`;
every constant subexpression (one without symbols) is approximated in floating point while it
is parsed and must stay within the float range (:data:`MAX_CONSTANT_MAGNITUDE`), its exact
fraction within :data:`MAX_EXACT_BITS` bits, and it must be real-valued (``sqrt(-1)``,
``log(-1)``, ``(-8)^(1/3)``, ``asin(2)`` are refused, naming the subexpression).

``NAME`` must be in the caller's symbol table (state symbols, ``t``, coefficients) or be the
constant ``pi`` (sympy's own names, ``I``, ``E``, ``oo``, are unknown); function names come
from :data:`FUNCTIONS`. Every failure raises :class:`ExpressionError` naming where the text came
from, the reason, the column and the offending token.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp
from sympy.printing.str import StrPrinter

from fvsafc.common.errors import ParameterError

__all__ = ["ExpressionError", "FUNCTIONS", "CONSTANTS", "parse_expression", "tokenize",
           "expression_text"]

#: Longest accepted expression: a guard against pathological input, not a modelling limit.
MAX_LENGTH = 10_000
#: Deepest accepted nesting of parentheses/unary operators (keeps recursion far from Python's).
MAX_DEPTH = 100
#: Largest |exponent| of a power of two numbers, which sympy evaluates exactly.
MAX_NUMERIC_EXPONENT = 1000
#: Most digits (before and after the point) of a numeric literal.
MAX_LITERAL_DIGITS = 300
#: Largest |decimal exponent| of a numeric literal (``1e308``); beyond is outside float64.
MAX_LITERAL_EXPONENT = 308
#: Largest |value| of a constant subexpression: the float64 range the simulator computes in.
MAX_CONSTANT_MAGNITUDE = 1.7976931348623157e308
#: Largest numerator/denominator (bits) of a constant subexpression held as an exact fraction.
MAX_EXACT_BITS = 4096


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
  | (?P<num>(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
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


#: A parsed subexpression and, if it is a constant, its float approximation (else None).
_Node = tuple[sp.Expr, "float | None"]


class _NotReal(Exception):
    """A constant outside the domain where the function is real (``sqrt(-1)``)."""


class _TooLarge(Exception):
    """A constant beyond the float range (``exp(1000)``)."""


def _real_function(name: str, args: list[float]) -> float | None:
    """Float value of a whitelisted function at constant arguments; None where sympy gives
    ``zoo``/``nan`` (its own finiteness check then refuses it)."""
    x = args[0]
    if name in ("asin", "acos") and abs(x) > 1:
        raise _NotReal
    if name in ("sqrt", "log") and x < 0:
        raise _NotReal
    if name == "log" and x == 0:
        return None
    if name == "atan2":
        return None if args == [0.0, 0.0] else math.atan2(*args)
    if name == "tan" and math.cos(x) == 0:
        return None
    simple = {"abs": abs, "sign": lambda v: float((v > 0) - (v < 0)),
              "min": min, "max": max, "step": lambda v: 1.0 if v >= 0 else 0.0}
    fn = simple.get(name) or getattr(math, name)
    try:
        return float(fn(*args))
    except OverflowError:
        raise _TooLarge from None


def _short(text: str, limit: int = 60) -> str:
    """``text``, its middle elided beyond ``limit`` characters (one-line messages)."""
    if len(text) <= limit:
        return text
    half = (limit - 5) // 2
    return f"{text[:half]} ... {text[-half:]}"


def _bits(value: sp.Expr) -> int:
    """Bits of the larger of numerator and denominator of an exact rational (0 otherwise)."""
    if not value.is_Rational:
        return 0
    return max(int(value.p).bit_length(), int(value.q).bit_length())


class _Parser:
    def __init__(self, text: str, symbols: Mapping[str, sp.Symbol], where: str):
        self.text, self.symbols, self.where = text, symbols, where
        self.tokens = tokenize(text, where)
        self.i = 0
        self.depth = 0

    # ------------------------------------------------------------------ helpers
    def error(self, reason: str, tok: Token | None = None) -> ExpressionError:
        tok = tok or self.peek
        what = "end of text" if tok.kind == "end" else f"token {_short(tok.text)!r}"
        return ExpressionError(f"{self.where}: cannot parse {_short(self.text, 200)!r}: "
                               f"{reason} at column {tok.col} ({what})")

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

    # ------------------------------------------------------------------ constants
    def span(self, start: int) -> str:
        """The source text from column index ``start`` to the last token taken."""
        last = self.tokens[self.i - 1]
        return self.text[start:last.col - 1 + len(last.text)].strip()

    def refuse(self, start: int, reason: str) -> ExpressionError:
        return ExpressionError(f"{self.where}: {_short(self.text, 200)!r}: constant "
                               f"subexpression {_short(self.span(start))!r} {reason}")

    def too_large(self, start: int) -> ExpressionError:
        return self.refuse(start, f"is too large: beyond the float range "
                                  f"+-{MAX_CONSTANT_MAGNITUDE:.4g}")

    def not_real(self, start: int) -> ExpressionError:
        return self.refuse(start, "is not real-valued")

    def node(self, expr: sp.Expr, value: float | None, start: int) -> _Node:
        """Check a freshly built subexpression: exact size, magnitude and realness."""
        if expr.free_symbols:
            return expr, None
        if _bits(expr) > MAX_EXACT_BITS:
            raise self.refuse(start, f"needs more than {MAX_EXACT_BITS} bits as an exact "
                                     f"fraction")
        if expr.has(sp.I):
            raise self.not_real(start)
        if value is None and expr.is_Rational:
            try:
                value = float(expr)
            except OverflowError:
                raise self.too_large(start) from None
        elif value is None and expr == sp.pi:
            value = math.pi
        if value is not None and not abs(value) <= MAX_CONSTANT_MAGNITUDE:
            raise self.too_large(start)
        return expr, value

    def combine(self, op: str, a: _Node, b: _Node, start: int) -> _Node:
        (x, u), (y, v) = a, b
        if u is not None and v is not None:
            if op == "/" and v == 0:
                value = None
            else:
                value = {"+": u + v, "-": u - v, "*": u * v}[op] if op != "/" else u / v
                if not math.isfinite(value):
                    raise self.too_large(start)
        else:
            value = None
        if x.is_Rational and y.is_Rational and _bits(x) + _bits(y) > 2 * MAX_EXACT_BITS:
            raise self.refuse(start, f"needs more than {MAX_EXACT_BITS} bits as an exact "
                                     f"fraction")
        expr = {"+": lambda: x + y, "-": lambda: x - y, "*": lambda: x * y,
                "/": lambda: x / y}[op]()
        return self.node(expr, value, start)

    # ------------------------------------------------------------------ grammar
    def parse(self) -> sp.Expr:
        if self.peek.kind == "end":
            raise self.error("empty expression")
        expr, _ = self.expr()
        if self.peek.kind != "end":
            raise self.error("expected an operator or the end of the expression")
        return expr

    def expr(self) -> _Node:
        start = self.peek.col - 1
        out = self.term()
        while (op := self.accept("+", "-")) is not None:
            rhs = self.term()
            out = self.combine(op.text, out, rhs, start)
        return out

    def term(self) -> _Node:
        start = self.peek.col - 1
        out = self.unary()
        while (op := self.accept("*", "/")) is not None:
            rhs = self.unary()
            out = self.combine(op.text, out, rhs, start)
        return out

    def unary(self) -> _Node:
        start = self.peek.col - 1
        op = self.accept("+", "-")
        if op is None:
            return self.power()
        self.nest()
        expr, value = self.unary()
        self.depth -= 1
        if op.text == "+":
            return expr, value
        return self.node(-expr, None if value is None else -value, start)

    def power(self) -> _Node:
        start = self.peek.col - 1
        base, b = self.atom()
        op = self.accept("^", "**")
        if op is None:
            return base, b
        self.nest()
        exponent, e = self.unary()
        self.depth -= 1
        if base.is_Number and exponent.is_Number and abs(exponent) > MAX_NUMERIC_EXPONENT:
            # sympy would evaluate the exact power: 10^10^10 has ten billion digits.
            raise self.error(f"numeric exponent {exponent} beyond +-{MAX_NUMERIC_EXPONENT}", op)
        value = None
        if b is not None and e is not None:
            integer = bool(exponent.is_integer) if exponent.is_Number else float(e).is_integer()
            if b < 0 and not integer:
                raise self.not_real(start)
            if b == 0:
                value = None if e < 0 else float(e == 0)
            else:
                if e * math.log10(abs(b)) > math.log10(MAX_CONSTANT_MAGNITUDE):
                    raise self.too_large(start)
                value = math.copysign(abs(b) ** e, b if integer and e % 2 else 1.0)
        if base.is_Rational and exponent.is_Number and _bits(base) * abs(float(exponent)) \
                > MAX_EXACT_BITS:
            raise self.refuse(start, f"needs more than {MAX_EXACT_BITS} bits as an exact "
                                     f"fraction")
        return self.node(sp.Pow(base, exponent), value, start)

    def number(self, tok: Token) -> sp.Expr:
        mantissa, _, exp = tok.text.lower().partition("e")
        digits = sum(c.isdigit() for c in mantissa)
        if digits > MAX_LITERAL_DIGITS:
            raise self.error(f"numeric literal with {digits} digits, more than "
                             f"{MAX_LITERAL_DIGITS}", tok)
        int_digits = len(mantissa.partition(".")[0].lstrip("0"))
        # Decimal exponent of the value, counted without converting the exponent text.
        exp_digits = exp.lstrip("+-").lstrip("0")
        if len(exp_digits) > 4 or abs(int(exp or 0) + int_digits) > MAX_LITERAL_EXPONENT + 1:
            raise self.error(f"numeric literal beyond 1e+-{MAX_LITERAL_EXPONENT}", tok)
        return sp.Rational(Fraction(tok.text))

    def atom(self) -> _Node:
        start = self.peek.col - 1
        tok = self.take()
        if tok.kind == "num":
            return self.node(self.number(tok), None, start)
        if tok.kind == "name":
            if self.peek.kind == "op" and self.peek.text == "(":
                return self.call(tok, start)
            if tok.text in self.symbols:
                return self.symbols[tok.text], None
            if tok.text in CONSTANTS:
                return self.node(CONSTANTS[tok.text], None, start)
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

    def call(self, name: Token, start: int) -> _Node:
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
        values = [v for _, v in args]
        value = None
        if all(v is not None for v in values):
            try:
                value = _real_function(name.text, values)
            except _NotReal:
                raise self.not_real(start) from None
            except _TooLarge:
                raise self.too_large(start) from None
        return self.node(build(*(e for e, _ in args)), value, start)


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
        a literal or constant subexpression beyond the size limits (``1e999999999``,
        ``(9^999)^999``), a constant subexpression that is not real-valued (``sqrt(-1)``), or
        a result that is not finite (``1/0``).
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
    if expr.has(sp.I):
        raise ExpressionError(f"{where}: {text!r} is not real-valued (it evaluates to {expr})")
    for number in expr.atoms(sp.Number):
        # sympy's numbers have no exponent limit: 1e200*1e200 is a finite sympy Float.
        try:
            finite = math.isfinite(float(number))
        except OverflowError:
            finite = False
        if not finite:
            raise ExpressionError(f"{where}: {text!r} holds a constant beyond the float range "
                                  f"({sp.Float(number, 3)})")
    return expr


class _FilePrinter(StrPrinter):
    """sympy's string printer, with the step of a Piecewise written as the grammar's ``step``."""

    def _print_Piecewise(self, expr):  # noqa: N802 -- sympy's printer protocol
        (value, cond), rest = expr.args[0], expr.args[1:]
        if (len(rest) == 1 and rest[0].cond == sp.true and rest[0].expr == 0
                and isinstance(cond, sp.GreaterThan)):
            step = f"step({self._print(cond.lhs - cond.rhs)})"
            # The grammar's step is 1 past its edge: its own text then. Another height is a
            # product, bracketed since sympy ranks a Piecewise as a function call (a power of
            # it would otherwise take the step alone as its base).
            return step if value == 1 else f"({self._print(value)}*{step})"
        raise ParameterError(f"cannot write {expr} in the experiment-file grammar")

    # sympy's own names (Abs, Min, Max, E) are not the grammar's; its Min and Max take any
    # number of arguments (min(a, min(b, c)) is flattened), the grammar's two.
    def _print_Abs(self, expr):  # noqa: N802
        return f"abs({self._print(expr.args[0])})"

    def _pairwise(self, name: str, args) -> str:
        first, *rest = args
        inner = self._pairwise(name, rest) if len(rest) > 1 else self._print(rest[0])
        return f"{name}({self._print(first)}, {inner})"

    def _print_Min(self, expr):  # noqa: N802
        return self._pairwise("min", expr.args)

    def _print_Max(self, expr):  # noqa: N802
        return self._pairwise("max", expr.args)

    def _print_Exp1(self, expr):  # noqa: N802
        return "exp(1)"


def expression_text(expr: sp.Expr, *, order: str = "none") -> str:
    """Text of ``expr`` in the grammar of this module (its printer: :func:`parse_expression`
    reads it back).

    Parameters
    ----------
    expr : sympy.Expr
        A plant expression, a delay, a disturbance or a reference.
    order : str, optional
        sympy's term order: ``"none"`` (as built, the default) or ``"lex"`` (``t - 1.5``
        rather than ``-1.5 + t``, for messages).

    Returns
    -------
    str
        Text that :func:`parse_expression` reads back to an
        equal expression (sympy's ``**`` and function names; a step as ``step(...)``).
    """
    return _FilePrinter({"order": order}).doprint(expr)

"""Fuzzing the loader: mutated experiment files and expressions end in a named error or are
accepted, within two seconds, and never in another exception.

The mutations are drawn by hypothesis (derandomized in CI, 60 examples per test; the
``thorough`` profile runs 3000): a value of a real experiment file replaced by a hostile
snippet (huge or non-real numbers, unknown names, Unicode digits, deep nesting, wrong types),
a line deleted or duplicated, bytes swapped; and expressions built from the grammar's tokens.
"Accepted" means the file also resolves its first case and builds its plant and controllers
(what ``fvsafc simulate`` does before it compiles anything).
"""

from __future__ import annotations

import signal
from contextlib import contextmanager
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.experiment import build, parse_experiment
from fvsafc.experiments.expressions import parse_expression

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted((ROOT / "analysis").rglob("*.toml"))
#: Wall-clock budget of one load (the issue's "within a second or two").
LIMIT_S = 2.0

HOSTILE = [
    "1e999999999*x1", "((9^999)^999)^999", "9" * 5000, "sqrt(-1)", "log(-1)", "(-8)^(1/3)",
    "asin(2)", "abs(t - 0.5)", "step(t - 1)", "\u0663", "x\u0663", "I", "E", "oo", "zoo", "nan",
    "Symbol('x')", "__import__('os')", "lambda: 0", "x1" + "+x1" * 3000,
    "(" * 200 + "1" + ")" * 200,
    "1/0", "0^-1", "x1^x1^x1^x1^x1^x1^x1^x1", "exp(exp(exp(exp(100))))", "", " ", "\"", "'",
    "1e308*1e308", "-1", "0", "1e-320", "inf", "-inf", "true", "[]", "{}", "[1, 2, 3]",
    "9223372036854775808", "-9223372036854775809", "1e9", "1e-300", "nan()", "sin()",
    "sin(1, 2)", "t t", "x1 +", "+", "**", "x1**-0.5", "tau_a*cos(t) - 100",
]
STRINGS = st.sampled_from(HOSTILE)


@contextmanager
def _time_limit(seconds: float):
    def fail(signum, frame):
        raise TimeoutError(f"the loader ran longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, fail)
    # Repeating: a broad ``except`` in the code under test cannot swallow the limit for good.
    signal.setitimer(signal.ITIMER_REAL, seconds, 0.05)
    try:
        yield
    finally:
        while True:   # an alarm may still land here, before the timer is off: retry
            try:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, old)
                break
            except TimeoutError:
                continue


def _load_or_refuse(text: str) -> str:
    """'accepted' or 'refused'; anything else (another exception, a hang) fails the test."""
    try:
        with _time_limit(LIMIT_S):
            exp = parse_experiment(text, "fuzz.toml")
            case = next(exp.cases(limit=1))
            build(exp.resolve(case.params, case.seed))
    except ParameterError as exc:
        message = str(exc)
        assert message and "\n" not in message.strip(), f"not one line: {message!r}"
        return "refused"
    return "accepted"


@st.composite
def mutated_files(draw):
    lines = draw(st.sampled_from(FILES)).read_text().splitlines()
    kind = draw(st.sampled_from(["value", "delete", "duplicate", "swap"]))
    i = draw(st.integers(0, len(lines) - 1))
    if kind == "value":
        candidates = [k for k, line in enumerate(lines) if "=" in line
                      and not line.lstrip().startswith("#")]
        i = draw(st.sampled_from(candidates))
        key = lines[i].split("=", 1)[0]
        value = draw(STRINGS)
        quoted = draw(st.booleans())
        lines[i] = f"{key}= {value!r}".replace("'", '"') if quoted else f"{key}= {value}"
    elif kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(i, lines[i])
    else:
        text = "\n".join(lines)
        j = draw(st.integers(0, max(0, len(text) - 2)))
        text = text[:j] + text[j + 1:j + 2] + text[j:j + 1] + text[j + 2:]
        return text
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module", autouse=True)
def _warm():
    # The first build derives the control laws (cached afterwards): not the loader's time.
    _load_or_refuse(FILES[0].read_text())


def test_the_real_files_are_accepted():
    assert [_load_or_refuse(p.read_text()) for p in FILES] == ["accepted"] * len(FILES)


@given(mutated_files())
def test_a_mutated_experiment_file_is_refused_by_name_or_accepted(text):
    assert _load_or_refuse(text) in ("accepted", "refused")


TOKENS = ["x1", "x1dot", "t", "1", "0.5", "2", "1e3", "+", "-", "*", "/", "^", "(", ")",
          "sin(", "exp(", "log(", "sqrt(", "abs(", "tanh(", ",", " ", "pi", "e", "I", "9" * 40]


@given(st.lists(st.sampled_from(TOKENS + HOSTILE), min_size=1, max_size=30))
def test_an_expression_from_the_grammar_tokens_is_refused_by_name_or_parsed(tokens):
    symbols = {"x1": sp.Symbol("x1", real=True), "x1dot": sp.Symbol("x1dot", real=True),
               "t": sp.Symbol("t", real=True)}
    text = "".join(tokens)
    try:
        with _time_limit(LIMIT_S):
            expr = parse_expression(text, symbols, where="fuzz")
    except ParameterError as exc:
        assert str(exc) and "\n" not in str(exc).strip()
        return
    assert isinstance(expr, sp.Expr)
    assert expr.free_symbols <= set(symbols.values())

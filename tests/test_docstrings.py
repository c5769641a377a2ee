"""Every public function and method documents its parameters and what it returns (numpydoc).

Like python-control's docstrings test: for each name a module exports (``__all__``), the
docstring has a ``Parameters`` section naming every argument (``a, b : type`` lines may group
several) and, if the function returns a value, a ``Returns`` (or ``Yields``) section. Public
methods of exported classes are held to the same rule. Generated modules and the CLI's
``register``/``run`` hooks (documented by their ``--help``) are exempt.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
import textwrap

import pytest

import fvsafc

_SECTION = re.compile(r"^(\w[\w ]*)\n-{3,}\s*$", re.M)


def _sections(doc: str) -> dict[str, str]:
    doc = textwrap.dedent(doc)
    heads = list(_SECTION.finditer(doc))
    return {m.group(1).strip(): doc[m.end():heads[i + 1].start() if i + 1 < len(heads) else None]
            for i, m in enumerate(heads)}


def _documented_names(section: str) -> set[str]:
    names = set()
    for line in section.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0].split(":")[0]
            names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


def _returns_value(func) -> bool:
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return False
    fn = tree.body[0]
    stack = list(ast.iter_child_nodes(fn))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue   # nested definitions return for themselves
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def _problems(qualname: str, func) -> list[str]:
    func = getattr(func, "py_func", func)        # numba dispatchers
    doc = inspect.getdoc(func)
    if not doc:
        return [f"{qualname}: no docstring"]
    sections = _sections(doc)
    out = []
    try:
        params = [p for p in inspect.signature(func).parameters.values()
                  if p.name not in ("self", "cls")]
    except (TypeError, ValueError):
        params = []
    if params:
        documented = _documented_names(sections.get("Parameters", ""))
        missing = [p.name for p in params if p.name not in documented]
        if missing:
            out.append(f"{qualname}: Parameters does not document {missing}")
    if _returns_value(func) and not ({"Returns", "Yields"} & set(sections)):
        out.append(f"{qualname}: no Returns section")
    return out


def _public_callables():
    for info in pkgutil.walk_packages(fvsafc.__path__, "fvsafc."):
        if info.name.startswith("fvsafc.cli") or info.name.endswith("loop_template"):
            continue
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name, None)
            if inspect.isclass(obj) and obj.__module__ == module.__name__:
                fields = getattr(obj, "__dataclass_fields__", {})
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or attr in fields:   # a field's default is data
                        continue
                    if isinstance(member, (staticmethod, classmethod)):
                        member = member.__func__
                    if inspect.isfunction(member):
                        yield f"{info.name}.{name}.{attr}", member
            elif callable(obj) and not inspect.isclass(obj) and \
                    getattr(getattr(obj, "py_func", obj), "__module__", None) == module.__name__:
                yield f"{info.name}.{name}", obj


def test_the_checker_catches_an_undocumented_parameter_and_a_missing_returns():
    def documented(a, b=1):
        """One line.

        Parameters
        ----------
        a, b : float
            Numbers.

        Returns
        -------
        float
        """
        return a + b

    def sloppy(a, b=1):
        """One line.

        Parameters
        ----------
        a : float
        """
        return a + b

    assert _problems("documented", documented) == []
    assert _problems("sloppy", sloppy) == ["sloppy: Parameters does not document ['b']",
                                           "sloppy: no Returns section"]


def test_every_public_function_has_numpydoc_parameters_and_returns():
    problems = [p for name, func in _public_callables() for p in _problems(name, func)]
    if problems:
        pytest.fail(f"{len(problems)} docstring problems:\n" + "\n".join(problems))

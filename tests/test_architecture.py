"""The package's shape: layers import downward, no cycle anywhere, modules of one role.

The layer contract itself is import-linter's (pyproject.toml, ``lint-imports`` in ``make
test``); these tests add what it does not check: cycles between any two modules, counting
imports inside functions, the size of a module, what the project cites, and a public API
that imports lazily.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import fvsafc

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "fvsafc"
#: Modules of one role stay short; a longer one is a sign it mixes roles.
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    mods = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(rel.parts)
        mods[name.removesuffix(".__init__")] = path
    for path in sorted((ROOT / "proofs").glob("*.py")):
        name = "fvsafc.proofs" + ("" if path.stem == "__init__" else f".{path.stem}")
        mods[name] = path
    return mods


def _import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> package modules it imports anywhere (top level or inside functions)."""
    graph = {}
    for name, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level:
                pytest.fail(f"{path}: relative import (the package uses absolute imports)")
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for target in targets:
                while target and target not in mods:
                    target = target.rpartition(".")[0]
                if target and target != name and target != "fvsafc":
                    deps.add(target)
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_cycle_through_a_function_level_import():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_any_two_modules():
    mods = _modules()
    assert len(mods) > 40
    assert _cycles(_import_graph(mods)) == []


def test_nothing_below_the_cli_imports_it():
    graph = _import_graph(_modules())
    # fvsafc.__main__ (``python -m fvsafc``) is the one entry point above the CLI.
    offenders = sorted(m for m, deps in graph.items()
                       if not m.startswith("fvsafc.cli") and m != "fvsafc.__main__"
                       and any(d.startswith("fvsafc.cli") for d in deps))
    assert offenders == []
    assert graph["fvsafc.__main__"] == {"fvsafc.cli"}


def test_every_module_stays_under_the_size_of_one_role():
    long = {str(p.relative_to(ROOT)): n for p in PACKAGE.rglob("*.py")
            if (n := p.read_text(encoding="utf-8").count("\n")) > MAX_LINES}
    assert long == {}


def test_the_project_cites_only_itself_and_the_paper():
    hits = [str(p.relative_to(ROOT)) for d in ("fvsafc", "proofs", "tests", "docs", "analysis")
            for p in (ROOT / d).rglob("*") if p.is_file() and p.suffix in (".py", ".md", ".toml")
            and "SPEC" + ".md" in p.read_text(encoding="utf-8")]
    hits += [f for f in ("README.md", "CONTRIBUTING.md")
             if (ROOT / f).exists() and "SPEC" + ".md" in (ROOT / f).read_text(encoding="utf-8")]
    assert hits == []


def test_public_api_resolves_every_name():
    for name in fvsafc.__all__:
        assert getattr(fvsafc, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        fvsafc.nonexistent  # noqa: B018


def test_import_fvsafc_is_lazy():
    code = ("import sys, fvsafc; heavy = [m for m in ('numba', 'sympy', 'matplotlib', 'scipy') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""

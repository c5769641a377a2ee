"""The generated-module and numba cache: ``cache_info``, ``clear_cache`` and ``fvsafc cache``."""

from __future__ import annotations

import json

import pytest

from fvsafc.cli import main
from fvsafc.codegen import loader

FILES = {
    "generated/fvsafc_gen_sim_0123456789abcdef.py": ("generated", 100),
    "generated/fvsafc_gen_control_law_fedcba9876543210.py": ("generated", 50),
    "generated/index_0123.txt": ("index", 7),
    "generated/__pycache__/fvsafc_gen_sim_0123456789abcdef.run-161.py311.nbi": ("numba", 30),
    "generated/__pycache__/fvsafc_gen_sim_0123456789abcdef.run-161.py311.1.nbc": ("numba", 900),
    "generated/__pycache__/fvsafc_gen_sim_0123456789abcdef.cpython-311.pyc": ("bytecode", 40),
    "generated/tuning/example1_fvsafc.json": ("tuning", 11),
    "generated/notes.txt": ("other", 3),
}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(root))
    for rel, (_, size) in FILES.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x" * size)
    return root


def _expected(kinds=None):
    out: dict[str, dict[str, int]] = {}
    for kind, size in FILES.values():
        if kinds is None or kind in kinds:
            entry = out.setdefault(kind, {"files": 0, "bytes": 0})
            entry["files"] += 1
            entry["bytes"] += size
    return out


def test_info_counts_files_and_bytes_per_kind(cache):
    info = loader.cache_info()
    assert info["location"] == str(cache) and info["exists"]
    got = {k: {"files": v["files"], "bytes": v["bytes"]} for k, v in info["kinds"].items()}
    assert got == _expected()
    assert (info["files"], info["bytes"]) == (len(FILES), sum(s for _, s in FILES.values()))
    assert "tuning/" in info["kinds"]["tuning"]["description"]


def test_clear_removes_what_compilation_regenerates_and_keeps_results(cache):
    out = loader.clear_cache()
    assert out["removed"] == _expected(loader.COMPILE_KINDS)
    assert out["files"] == 6 and out["bytes"] == 100 + 50 + 7 + 30 + 900 + 40
    left = sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file())
    assert left == ["generated/notes.txt", "generated/tuning/example1_fvsafc.json"]
    assert not (cache / "generated" / "__pycache__").exists()
    assert loader.clear_cache()["files"] == 0


def test_clear_all_removes_the_whole_cache(cache):
    out = loader.clear_cache(["all"])
    assert out["removed"] == _expected() and not cache.exists()
    info = loader.cache_info()
    assert (info["exists"], info["files"], info["bytes"]) == (False, 0, 0)


def test_clear_all_leaves_files_fvsafc_did_not_write(cache):
    # FVSAFC_CACHE_DIR may name any folder: --all removed every file under it, a user's too.
    (cache / "docs").mkdir()
    (cache / "docs" / "thesis.txt").write_text("important")
    (cache / "notes.md").write_text("x")
    assert loader.cache_info()["kinds"]["foreign"]["files"] == 2
    out = loader.clear_cache(["all"])
    assert out["removed"] == _expected() and "foreign" not in out["removed"]
    assert sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file()) == [
        "docs/thesis.txt", "notes.md"]
    assert not (cache / "generated").exists()


def test_a_generated_module_is_counted_and_regenerated_after_clear(tmp_path, monkeypatch):
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path / "c"))
    module = loader.load_module("cachetest", "VALUE = 41 + 1\n")
    assert module.VALUE == 42
    assert loader.cache_info()["kinds"]["generated"]["files"] == 1
    assert loader.clear_cache()["removed"]["generated"]["files"] == 1
    assert loader.load_module_file(module.__file__) is None


def test_cache_command_info_and_clear(cache, capsys):
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["files"] == len(FILES)
    assert main(["cache", "info"]) == 0
    text = capsys.readouterr().out
    assert str(cache) in text and "numba" in text and "930 B" in text
    assert main(["cache", "clear"]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"removed 6 files (1.1 kB) from {cache}:")
    assert "generated" in text and "bytecode" in text
    assert main(["cache", "clear"]) == 0
    assert "nothing to remove" in capsys.readouterr().out
    assert main(["cache", "clear", "--all", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["files"] == 2 and not cache.exists()


def test_the_generator_digest_follows_the_loop_template_and_its_imports(tmp_path):
    from fvsafc.simulation.compiled import DIGEST_ROOT, TEMPLATE_PATH

    root = TEMPLATE_PATH.parents[1]
    names = {str(p.relative_to(root)) for p in
             loader.package_sources(DIGEST_ROOT, also=[TEMPLATE_PATH])}
    assert {"simulation/loop_template.py", "simulation/simulator.py", "simulation/compiled.py",
            "simulation/metrics.py", "simulation/delay_history.py", "control/adaptive_law.py",
            "control/fuzzy_basis.py"} <= names
    # A template's imports are followed, and an edit of its text changes the digest.
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from fvsafc.control.fuzzy_basis import basis_into\n")
    b.write_text("from fvsafc.control.fuzzy_basis import basis_into\nX = 1\n")
    found = {p.name for p in loader.package_sources("fvsafc.common.errors", also=[a])}
    assert {"errors.py", "fuzzy_basis.py", "a.py"} <= found
    assert (loader.source_digest("fvsafc.common.errors", also=[a])
            != loader.source_digest("fvsafc.common.errors", also=[b]))


def test_an_empty_cache_variable_is_the_default_not_the_working_directory(monkeypatch):
    # FVSAFC_CACHE_DIR= made the cache ".": runs wrote ./generated, cache clear --all emptied it.
    from pathlib import Path

    from fvsafc.codegen.loader import cache_root

    for value in ("", "  "):
        monkeypatch.setenv("FVSAFC_CACHE_DIR", value)
        assert cache_root() == Path.home() / ".cache" / "fvsafc"
    monkeypatch.setenv("FVSAFC_CACHE_DIR", "/tmp/somewhere")
    assert cache_root() == Path("/tmp/somewhere")


def test_a_digest_needs_no_usable_cache(tmp_path, monkeypatch):
    # A sweep's code digest under a cache the process cannot use (another user's) raised
    # PermissionError before reading a finished store; the memo is only a shortcut.
    from fvsafc.codegen.loader import source_digest

    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path / "good"))
    want = source_digest("fvsafc.common.errors", extra="x")
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path / "file" / "cache"))
    assert source_digest("fvsafc.common.errors", extra="x") == want

"""Generated modules on disk: write once per content hash, import, digest their sources.

Generated source is written to a file in the cache directory (``$FVSAFC_CACHE_DIR``, default
``~/.cache/fvsafc``) and imported from there, so tracebacks, ``inspect.getsource`` and numba's
on-disk compilation cache all work on generated code. The file name carries a hash of the
source, so a changed derivation never meets a stale cache; :func:`source_digest` hashes the
package sources a generator depends on, found by following its imports.

:func:`cache_info` and :func:`clear_cache` (``fvsafc cache info|clear``) inspect and empty that
directory.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import shutil
import sys
import threading
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from types import ModuleType

from fvsafc.common.files import write_text_atomic

__all__ = ["load_module", "cache_dir", "cache_root", "load_module_file", "load_indexed",
           "source_digest", "package_sources", "cache_info", "clear_cache", "CACHE_KINDS",
           "COMPILE_KINDS"]


def cache_root() -> Path:
    """The cache directory, ``$FVSAFC_CACHE_DIR`` or ``~/.cache/fvsafc`` (not created).

    An empty ``FVSAFC_CACHE_DIR`` counts as unset: as a path it would be the working directory,
    which ``fvsafc cache clear --all`` would then empty.

    Returns
    -------
    Path
    """
    return Path(os.environ.get("FVSAFC_CACHE_DIR", "").strip()
                or Path.home() / ".cache" / "fvsafc")


def cache_dir() -> Path:
    """Directory for generated modules and numba's compilation cache (created).

    Returns
    -------
    Path
        ``<cache root>/generated``.
    """
    path = cache_root() / "generated"
    path.mkdir(parents=True, exist_ok=True)
    return path


#: Held while a generated module is imported. It is in ``sys.modules`` before its body has
#: run, and a thread that took it from there meanwhile found it half-initialised ("no
#: attribute surface_fast_terminal"). Reentrant: a generated module may load another.
_IMPORTING = threading.RLock()
#: Generated modules whose import has finished.
_LOADED: set[str] = set()


def _import_file(modname: str, path: Path) -> ModuleType:
    """Import ``path`` as module ``modname`` (registered in ``sys.modules``, once); another
    thread asking for it meanwhile waits for the whole module."""
    if modname in _LOADED:
        return sys.modules[modname]
    with _IMPORTING:
        # Here sys.modules holds it only whole, or half-made by this very thread (a module
        # loading itself through another): the lock keeps other importers out.
        if modname in sys.modules:
            return sys.modules[modname]
        spec = importlib.util.spec_from_file_location(modname, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import generated module {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[modname] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[modname]
            raise
        _LOADED.add(modname)
        return module


def load_module_file(path: str | os.PathLike) -> ModuleType | None:
    """Import a generated module file written earlier by :func:`load_module`.

    Parameters
    ----------
    path : str or path-like
        The generated ``.py`` file.

    Returns
    -------
    module or None
        None if the file does not exist (a cleared cache).
    """
    path = Path(path)
    return _import_file(path.stem, path) if path.exists() else None


def load_module(name: str, source: str) -> ModuleType:
    """Write ``source`` to the cache (atomically, once per content hash) and import it.

    Parameters
    ----------
    name : str
        Short name, part of the module name ``fvsafc_gen_<name>_<hash>``.
    source : str
        The module's full source.

    Returns
    -------
    module
    """
    import numba

    digest = hashlib.sha256(
        (source + numba.__version__ + sys.version).encode()).hexdigest()[:16]
    modname = f"fvsafc_gen_{name}_{digest}"
    path = cache_dir() / f"{modname}.py"
    if modname in sys.modules:
        # Imported from another cache directory earlier: generated modules that import it
        # find it beside them, so the file is written here too.
        if not path.exists():
            write_text_atomic(path, source)
        return _import_file(modname, path)
    if not path.exists() or path.read_text() != source:
        write_text_atomic(path, source)
    return _import_file(modname, path)


def load_indexed(name: str, key: str, source: Callable[[], str]) -> ModuleType:
    """The generated module filed under ``key``, generating it only when the cache lacks it.

    A small index file ``index_<name>_<key>.txt`` names the module file, so a fresh process
    imports the module without calling ``source`` (a symbolic derivation, seconds of sympy).

    Parameters
    ----------
    name : str
        Short name, as in :func:`load_module`.
    key : str
        Identity of the source that ``source`` would return (a digest of what it is made
        from); a new key generates a new module.
    source : callable () -> str
        Produces the module's source when the index is missing or names a removed file.

    Returns
    -------
    module
    """
    index = cache_dir() / f"index_{name}_{key}.txt"
    if index.exists():
        # The file's name only: the cache directory may have moved since.
        module = load_module_file(cache_dir() / Path(index.read_text().strip()).name)
        if module is not None:
            return module
    module = load_module(name, source())
    write_text_atomic(index, Path(module.__file__).name)
    return module


def package_sources(module: str, *, also: Iterable[str | os.PathLike] = ()) -> list[Path]:
    """Source files of ``module`` and of every package module it imports, transitively.

    Imports are read from the source (anywhere in a module, also inside functions), so the
    result follows the code without a hand-kept list.

    Parameters
    ----------
    module : str
        A dotted module name inside the package, e.g. ``"fvsafc.simulation.simulator"``.
    also : iterable of path
        Further source files (read as text, not imported, such as a code template) to include
        with the modules they import.

    Returns
    -------
    list of Path
        Sorted source paths.
    """
    import ast

    root = Path(__file__).resolve().parents[1]   # the fvsafc package
    package = root.name

    def path_of(name: str) -> Path | None:
        rel = Path(*name.split(".")[1:])
        for cand in (root / rel.with_suffix(".py"), root / rel / "__init__.py"):
            if cand.is_file():
                return cand
        return None

    seen: dict[str, Path] = {}
    todo: list[str | Path] = [module, *(Path(f).resolve() for f in also)]
    while todo:
        item = todo.pop()
        if isinstance(item, Path):
            name, path = str(item), item
        else:
            name, path = item, path_of(item)
        if name in seen or path is None:
            continue
        seen[name] = path
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                if node.module.split(".")[0] == package:
                    todo.append(node.module)
                    todo.extend(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                todo.extend(a.name for a in node.names if a.name.split(".")[0] == package)
    return sorted(set(seen.values()))


def source_digest(module: str, *, extra: str = "", also: Iterable[str | os.PathLike] = ()
                  ) -> str:
    """SHA-256 of the sources :func:`package_sources` finds for ``module``, plus ``extra``.

    Parameters
    ----------
    module : str
        Dotted module name inside the package.
    extra : str
        More text to hash (a compiler version).
    also : iterable of path
        Further source files, as in :func:`package_sources`.

    Returns
    -------
    str
        Hex digest.
    """
    root = Path(__file__).resolve().parents[1]
    also = [Path(f).resolve() for f in also]
    # Parsing the imports of every module costs more than a process start; the digest is
    # kept per state of the package's files (name, size, modification time) instead.
    state = hashlib.sha256(repr((module, extra, [str(f) for f in also])).encode())
    for path in sorted([*root.rglob("*.py"), *also]):
        st = path.stat()
        state.update(f"{path}:{st.st_size}:{st.st_mtime_ns};".encode())
    try:
        memo = cache_dir() / f"index_digest_{state.hexdigest()[:24]}.txt"
        if memo.exists() and len(known := memo.read_text().strip()) == 64:
            return known
    except OSError:   # a cache this process cannot use: the digest, without the memo
        return _source_digest(root, module, extra, also)
    digest = _source_digest(root, module, extra, also)
    try:
        write_text_atomic(memo, digest)
    except OSError:
        pass
    return digest


def _source_digest(root: Path, module: str, extra: str, also: Sequence[Path]) -> str:
    h = hashlib.sha256(extra.encode())
    for path in package_sources(module, also=also):
        # Package-relative names, so the digest does not depend on where it is installed.
        h.update(str(path.relative_to(root) if path.is_relative_to(root) else path.name).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


# ----------------------------------------------------------------------------- the cache
#: Kinds of file in the cache directory. The first four are what compilation leaves behind
#: (:data:`COMPILE_KINDS`); results other tools keep under the cache (the tuning results of
#: :mod:`fvsafc.studies.tuning`) are named by their folder.
CACHE_KINDS = {
    "generated": "generated modules (fvsafc_gen_*.py)",
    "index": "plant-module index files (index_*.txt)",
    "numba": "numba machine code (__pycache__/*.nbi, *.nbc)",
    "bytecode": "Python bytecode of the generated modules (__pycache__/*.pyc)",
    "other": "anything else at the top of the generated folder",
    "foreign": "files outside generated/, not written by fvsafc (never removed)",
}
#: What :func:`clear_cache` removes by default: everything compilation regenerates.
COMPILE_KINDS = ("generated", "index", "numba", "bytecode")


def _kind(rel: Path) -> str:
    """Kind of a file, from its path relative to the cache root."""
    parts = rel.parts
    if len(parts) >= 2 and parts[0] == "generated":
        if len(parts) == 2:
            name = parts[1]
            if name.startswith("fvsafc_gen_") and name.endswith(".py"):
                return "generated"
            if name.startswith("index_") and name.endswith(".txt"):
                return "index"
            return "other"
        if parts[1] == "__pycache__" and len(parts) == 3:
            if rel.suffix in (".nbi", ".nbc"):
                return "numba"
            if rel.suffix == ".pyc":
                return "bytecode"
            return "other"
        return parts[1]
    return "foreign"


def _files(root: Path) -> Iterable[tuple[Path, str, int]]:
    for folder, dirs, names in os.walk(root):
        dirs.sort()
        for name in sorted(names):
            path = Path(folder) / name
            try:
                if path.is_symlink() or not path.is_file():
                    continue
                size = path.stat().st_size
            except OSError:  # removed meanwhile by another process
                continue
            yield path, _kind(path.relative_to(root)), size


def cache_info(root: str | os.PathLike | None = None) -> dict:
    """What the cache directory holds, per kind of file.

    Parameters
    ----------
    root : path, optional
        The cache root (default :func:`cache_root`).

    Returns
    -------
    dict
        ``location`` (str), ``exists`` (bool), ``files`` and ``bytes`` (totals) and ``kinds``:
        kind -> ``{"files", "bytes", "description"}`` for every kind present and every kind of
        :data:`COMPILE_KINDS`.
    """
    root = Path(root) if root is not None else cache_root()
    kinds = {k: {"files": 0, "bytes": 0, "description": CACHE_KINDS[k]} for k in COMPILE_KINDS}
    if root.is_dir():
        for _, kind, size in _files(root):
            entry = kinds.setdefault(kind, {"files": 0, "bytes": 0, "description": CACHE_KINDS.get(
                kind, f"results kept under {kind}/")})
            entry["files"] += 1
            entry["bytes"] += size
    return {"location": str(root), "exists": root.is_dir(),
            "files": sum(k["files"] for k in kinds.values()),
            "bytes": sum(k["bytes"] for k in kinds.values()), "kinds": kinds}


def clear_cache(kinds: Sequence[str] | None = None, root: str | os.PathLike | None = None
                ) -> dict:
    """Remove files from the cache directory; report what was removed.

    A module already imported by a running process keeps working (its code is in memory); the
    next process regenerates and recompiles what it needs.

    Parameters
    ----------
    kinds : sequence of str, optional
        Kinds to remove (see :func:`cache_info`); default :data:`COMPILE_KINDS`. ``["all"]``
        removes everything fvsafc wrote: the folder ``generated/`` (tuning results too), and
        the root if nothing else is left in it. Files outside ``generated/`` are never
        removed: the root may be any folder ``$FVSAFC_CACHE_DIR`` names.
    root : path, optional
        The cache root (default :func:`cache_root`).

    Returns
    -------
    dict
        ``location``, ``removed``: kind -> ``{"files", "bytes"}``, and the totals ``files``
        and ``bytes``.
    """
    root = Path(root) if root is not None else cache_root()
    everything = kinds is not None and "all" in kinds
    wanted = set(COMPILE_KINDS if kinds is None else kinds)
    removed: dict[str, dict[str, int]] = {}
    if root.is_dir():
        for path, kind, size in list(_files(root)):
            if kind == "foreign" or not (everything or kind in wanted):
                continue
            try:
                path.unlink()
            except FileNotFoundError:
                continue
            entry = removed.setdefault(kind, {"files": 0, "bytes": 0})
            entry["files"] += 1
            entry["bytes"] += size
        if everything:
            # Only the suite's own folder; the root goes only if that leaves it empty.
            shutil.rmtree(root / "generated", ignore_errors=True)
            with contextlib.suppress(OSError):
                root.rmdir()
        else:
            pycache = root / "generated" / "__pycache__"
            if pycache.is_dir() and not any(pycache.iterdir()):
                pycache.rmdir()
    return {"location": str(root), "removed": removed,
            "files": sum(k["files"] for k in removed.values()),
            "bytes": sum(k["bytes"] for k in removed.values())}

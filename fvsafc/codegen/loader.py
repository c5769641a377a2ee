"""Generated modules on disk: write once per content hash, import, digest their sources.

Generated source is written to a file in the cache directory (``$FVSAFC_CACHE_DIR``, default
``~/.cache/fvsafc``) and imported from there, so tracebacks, ``inspect.getsource`` and numba's
on-disk compilation cache all work on generated code. The file name carries a hash of the
source, so a changed derivation never meets a stale cache; :func:`source_digest` hashes the
package sources a generator depends on, found by following its imports.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType
from fvsafc.common.files import write_text_atomic


__all__ = ["load_module", "cache_dir", "load_module_file", "source_digest", "package_sources"]


def cache_dir() -> Path:
    """Directory for generated modules and numba's compilation cache."""
    root = Path(os.environ.get("FVSAFC_CACHE_DIR", Path.home() / ".cache" / "fvsafc"))
    path = root / "generated"
    path.mkdir(parents=True, exist_ok=True)
    return path



def _import_file(modname: str, path: Path) -> ModuleType:
    """Import ``path`` as module ``modname`` (registered in ``sys.modules``, once)."""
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
    return module


def load_module_file(path: str | os.PathLike) -> ModuleType | None:
    """Import a generated module file written earlier by :func:`load_module`; None if absent."""
    path = Path(path)
    return _import_file(path.stem, path) if path.exists() else None


def load_module(name: str, source: str) -> ModuleType:
    """Write ``source`` to the cache (atomically, once per content hash) and import it."""
    import numba

    digest = hashlib.sha256(
        (source + numba.__version__ + sys.version).encode()).hexdigest()[:16]
    modname = f"fvsafc_gen_{name}_{digest}"
    if modname in sys.modules:
        return sys.modules[modname]
    path = cache_dir() / f"{modname}.py"
    if not path.exists() or path.read_text() != source:
        write_text_atomic(path, source)
    return _import_file(modname, path)



def package_sources(module: str) -> list[Path]:
    """Source files of ``module`` and of every package module it imports, transitively.

    Imports are read from the source (anywhere in a module, also inside functions), so the
    result follows the code without a hand-kept list.

    Parameters
    ----------
    module : str
        A dotted module name inside the package, e.g. ``"fvsafc.simulation.simulator"``.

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
    todo = [module]
    while todo:
        name = todo.pop()
        path = path_of(name)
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
    return sorted(seen.values())


def source_digest(module: str, *, extra: str = "") -> str:
    """SHA-256 of the sources :func:`package_sources` finds for ``module``, plus ``extra``.

    Parameters
    ----------
    module : str
        Dotted module name inside the package.
    extra : str
        More text to hash (a compiler version).

    Returns
    -------
    str
        Hex digest.
    """
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(extra.encode())
    for path in package_sources(module):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()

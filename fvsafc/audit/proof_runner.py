"""The proof scripts of ``proofs/`` (installed as ``fvsafc.proofs``): found and run, one
certificate per claim, for ``fvsafc prove``, the claims ledger and the report."""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
import time
from pathlib import Path
from types import ModuleType


def proofs_package() -> ModuleType:
    """The ``fvsafc.proofs`` package: installed (package-dir mapping) or the checkout's proofs/.

    Returns
    -------
    module

    Raises
    ------
    ImportError
        If neither is found.
    """
    try:
        from fvsafc import proofs
        return proofs
    except ImportError:
        root = Path(__file__).resolve().parents[2] / "proofs"
        spec = importlib.util.spec_from_file_location(
            "fvsafc.proofs", root / "__init__.py", submodule_search_locations=[str(root)])
        if spec is None or spec.loader is None:
            raise ImportError(f"no proofs package found (looked in {root})") from None
        module = importlib.util.module_from_spec(spec)
        sys.modules["fvsafc.proofs"] = module
        spec.loader.exec_module(module)
        return module


def proof_names() -> list[str]:
    """Names of the proof modules (``proofs/*.py``), sorted.

    Returns
    -------
    list of str
    """
    proofs = proofs_package()
    return sorted(m.name for m in pkgutil.iter_modules(proofs.__path__)
                  if not m.name.startswith("_"))


def run_proofs(names: list[str] | None = None):
    """Run proofs by name, timing each.

    Parameters
    ----------
    names : list of str, optional
        Default: every proof, in :func:`proof_names` order.

    Returns
    -------
    list of (str, Certificate)
    """
    out = []
    proofs_package()
    for name in names or proof_names():
        mod = importlib.import_module(f"fvsafc.proofs.{name}")
        start = time.perf_counter()
        cert = mod.prove()
        cert.seconds = time.perf_counter() - start
        out.append((name, cert))
    return out

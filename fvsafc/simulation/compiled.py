"""The compiled simulator module of a plant: generated source, its digest, the cached module.

The module is the concatenation of

- the header of :mod:`fvsafc.codegen.printer`, with the generator digest;
- ``law_dispatch`` (surfaces and control laws, e.g. (2) and (15)) and ``adaptive_rate`` (14),
  taken from the shared law module :func:`fvsafc.control.laws.law_module`, printed from
  :mod:`fvsafc.derive.symbolic` and compiled once for every plant (numba links their
  compiled code into the loop, which inlines them as before);
- the plant's ``f`` and ``g`` and the loop constants, printed from its sympy expressions, and
  the column numbers of the metric streams (:data:`fvsafc.simulation.metrics.STREAMS`);
- the text of :mod:`fvsafc.simulation.loop_template` (the loop itself, shared by every plant).

It is written to the cache directory once per content (:func:`fvsafc.codegen.loader.load_module`)
so numba's disk cache serves later processes.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

import sympy as sp

from fvsafc.codegen import loader, printer
from fvsafc.codegen.loader import source_digest
from fvsafc.common.files import write_text_atomic
from fvsafc.common.progress import activity
from fvsafc.control.laws import law_module
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.metrics import STREAMS

__all__ = ["TEMPLATE_PATH", "loop_template_source", "module_source", "generator_digest",
           "plant_module", "loop_cached", "plant_compiled"]

#: The loop's source file, read as text (never imported).
TEMPLATE_PATH = Path(__file__).with_name("loop_template.py")

#: Module whose imports the generator digest follows: the driver, hence this generator, the
#: metric and result definitions and every kernel the template compiles in.
DIGEST_ROOT = "fvsafc.simulation.simulator"


def loop_template_source() -> str:
    """Text of :mod:`fvsafc.simulation.loop_template`.

    Returns
    -------
    str
    """
    return TEMPLATE_PATH.read_text(encoding="utf-8")


def _plant_source(plant: Plant) -> str:
    n = plant.n_loops
    xs, xts = state(n), delayed(n)
    per_loop = [[sp.Symbol(f"xt_{i}_{j}", real=True) for j in range(2 * n)] for i in range(n)]
    current, lagged = [], []
    for i in range(n):
        f_i, g_i, _ = plant.lumped(i)
        current.append(f_i)
        lagged.append(g_i.xreplace(dict(zip(xts, per_loop[i]))))
    coef = plant.coefficient_symbols
    parts = [
        f"N_LOOPS = {n}\nN_X = {2 * n}\n",
        printer.function_source(
            "accel_current", [("t", t_sym), ("x", xs), ("p", coef)], current, out="out",
            doc="f_i(x, t) per loop"),
        printer.function_source(
            "accel_delayed", [("t", t_sym), ("xt", per_loop), ("p", coef)],
            lagged, out="out", doc="g_i(x(t - tau_i(t)), t) per loop (xt row i)"),
    ]
    return "\n\n".join(parts)


def _stream_constants() -> str:
    lines = [f"MET_{name.upper()} = {j}  # {what}" for j, (name, _, what) in enumerate(STREAMS)]
    return "\n".join([*lines, f"N_STREAMS = {len(STREAMS)}"]) + "\n"


def module_source(plant: Plant, *, template: str | None = None) -> str:
    """Full source of the compiled simulator module of a plant.

    Parameters
    ----------
    plant : Plant
        The plant whose ``f`` and ``g`` are printed.
    template : str, optional
        Text of another loop with the same interface (a frozen earlier version, to compare
        results bit for bit); :func:`loop_template_source` by default.

    Returns
    -------
    str
    """
    header = printer.MODULE_HEADER + (
        f"# generator digest {generator_digest()}: the loop below compiles this suite's "
        "kernels in\n")
    loop = loop_template_source() if template is None else template
    return "\n\n".join([header, _law_import(), _plant_source(plant), _stream_constants(), loop])


def _law_import() -> str:
    """Lines binding ``law_dispatch`` and ``adaptive_rate`` of the shared law module.

    The law module's file name carries the hash of its source, so a plant module names the
    laws it was compiled with; both files live in the cache directory.
    """
    name = Path(law_module().__file__).name
    return ("from pathlib import Path as _Path\n\n"
            "from fvsafc.codegen.loader import load_module_file as _load_module_file\n\n"
            f"_laws = _load_module_file(_Path(__file__).with_name({name!r}))\n"
            "law_dispatch = _laws.law_dispatch\n"
            "adaptive_rate = _laws.adaptive_rate\n")


def _generator_digest() -> str:
    """Digest of every package source the compiled loop depends on, and the numba version.

    numba's disk cache keys on the generated file alone, so this digest is written into that
    file: an edit of the generator, of the template or of a kernel it compiles in (found by
    following the imports of the driver and of the template, no hand-kept list) gives a new
    module.
    """
    import numba

    return source_digest(DIGEST_ROOT, extra=numba.__version__, also=(TEMPLATE_PATH,))


@lru_cache(maxsize=1)
def generator_digest() -> str:
    """The generator digest, computed once per process.

    Returns
    -------
    str
        Hex digest of the simulator's sources (and the template's imports) and numba's version.
    """
    return _generator_digest()


def _plant_key(plant: Plant) -> str:
    """Key of the generated module: the expressions of f and g and the coefficient names.

    Coefficient values, x0, delays and disturbances are runtime data, so plants that differ
    only in those share one compiled module. Memoised on the (immutable) plant.
    """
    cached = plant.__dict__.get("_module_key")
    if cached is not None:
        return cached

    text = "|".join([str(plant.n_loops), ",".join(plant.coefficients),
                     *(sp.srepr(x) for x in plant.f), *(sp.srepr(x) for x in plant.g)])
    key = hashlib.sha256((text + generator_digest()).encode()).hexdigest()[:20]
    object.__setattr__(plant, "_module_key", key)
    return key


_MODULES: dict[str, object] = {}


def loop_cached(module) -> bool:
    """Whether numba's disk cache holds machine code of ``module``'s ``run`` (a fast load).

    Parameters
    ----------
    module : module
        From :func:`plant_module`.

    Returns
    -------
    bool
        False when the first call will compile the loop (a new plant, or a cleared cache).
    """
    return _run_cached(Path(module.__file__))


def _run_cached(path: Path) -> bool:
    # numba caches a module's function as __pycache__/<stem>.<function>-<line>....nbc.
    return any((path.parent / "__pycache__").glob(f"{path.stem}.run-*.nbc"))


def plant_compiled(plant: Plant) -> bool:
    """Whether a run of ``plant`` would load its compiled loop rather than compile it.

    Reads the cache's index and numba's files only: nothing is generated or imported.

    Parameters
    ----------
    plant : Plant

    Returns
    -------
    bool
    """
    index = loader.cache_dir() / f"index_{_plant_key(plant)}.txt"
    return index.exists() and _run_cached(Path(index.read_text().strip()))


def plant_module(plant: Plant):
    """The compiled simulator module of ``plant`` (generated once, cached on disk).

    A small index file per plant key names the generated module, so a fresh process loads the
    compiled code without re-running the symbolic derivation.

    Parameters
    ----------
    plant : Plant
        The plant.

    Returns
    -------
    module
        With ``run`` (:mod:`fvsafc.simulation.loop_template`).
    """
    key = _plant_key(plant)
    if key in _MODULES:
        return _MODULES[key]
    index = loader.cache_dir() / f"index_{key}.txt"
    module = None
    law_module()  # the plant module imports it: present (regenerated if cleared) and loaded
    if index.exists():
        module = loader.load_module_file(index.read_text().strip())
    if module is None:
        with activity(f"generating the closed loop of {plant.name} from its derivation"):
            module = loader.load_module("sim", module_source(plant))
        write_text_atomic(index, module.__file__)
    _MODULES[key] = module
    return module

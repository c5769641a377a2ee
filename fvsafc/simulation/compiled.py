"""The compiled closed loop of a plant: generated sources, their digest, the cached modules.

Two generated modules make a plant's loop (:func:`plant_module`):

- the **loop module**, one for every plant (:func:`loop_module`): the header of
  :mod:`fvsafc.codegen.printer` with the generator digest; ``law_dispatch`` (surfaces and
  control laws, e.g. (2) and (15)) and ``adaptive_rate`` (14), taken from the shared law module
  :func:`fvsafc.control.laws.law_module`, printed from :mod:`fvsafc.derive.symbolic` (numba links
  their compiled code into the loop, which inlines them); the column numbers of the metric
  streams (:data:`fvsafc.simulation.metrics.STREAMS`); and the text of
  :mod:`fvsafc.simulation.loop_template`, the loop itself;
- the **plant module** (:func:`plant_source`): the plant's ``f`` and ``g`` printed from its
  sympy expressions as numba functions of arrays, and a C callback of each
  (:mod:`fvsafc.simulation.plant_calls`), which the loop receives as arguments.

So a new plant compiles two small functions, not the loop. :func:`module_source` gives both in
one text (the frozen earlier loop of the bit-identity test is compiled with it, per plant).
Each module is written to the cache directory once per content
(:func:`fvsafc.codegen.loader.load_module`) so numba's disk cache serves later processes.
"""

from __future__ import annotations

import hashlib
import threading
from functools import lru_cache, partial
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

__all__ = ["TEMPLATE_PATH", "loop_template_source", "module_source", "plant_source",
           "loop_source", "generator_digest", "CALLBACKS", "PlantLoop", "loop_module",
           "plant_module", "loop_cached", "plant_compiled", "first_run_compiles"]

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
        f"N_LOOPS = {n}\nN_X = {2 * n}\nN_P = {len(coef)}\n",
        printer.function_source(
            "accel_current", [("t", t_sym), ("x", xs), ("p", coef)], current, out="out",
            doc="f_i(x, t) per loop"),
        printer.function_source(
            "accel_delayed", [("t", t_sym), ("xt", per_loop), ("p", coef)],
            lagged, out="out", doc="g_i(x(t - tau_i(t)), t) per loop (xt row i)"),
        _CALLBACKS,
    ]
    return "\n\n".join(parts)


#: The C callbacks of the plant's two functions (fvsafc.simulation.plant_calls): the same
#: functions, inlined into a wrapper of pointers.
_CALLBACKS = '''\
from numba import carray as _carray
from numba import cfunc as _cfunc

from fvsafc.simulation.plant_calls import ACCEL_SIGNATURE as _ACCEL_SIGNATURE


@_cfunc(_ACCEL_SIGNATURE, cache=True, error_model="numpy")
def accel_current_c(t, x, p, out):
    """accel_current through pointers (x: N_X, p: N_P, out: N_LOOPS values)"""
    accel_current(t, _carray(x, (N_X,)), _carray(p, (N_P,)), _carray(out, (N_LOOPS,)))


@_cfunc(_ACCEL_SIGNATURE, cache=True, error_model="numpy")
def accel_delayed_c(t, xt, p, out):
    """accel_delayed through pointers (xt: N_LOOPS x N_X row-major, p: N_P, out: N_LOOPS)"""
    accel_delayed(t, _carray(xt, (N_LOOPS, N_X)), _carray(p, (N_P,)), _carray(out, (N_LOOPS,)))
'''


def _stream_constants() -> str:
    lines = [f"MET_{name.upper()} = {j}  # {what}" for j, (name, _, what) in enumerate(STREAMS)]
    return "\n".join([*lines, f"N_STREAMS = {len(STREAMS)}"]) + "\n"


def _header() -> str:
    return printer.MODULE_HEADER + (
        f"# generator digest {generator_digest()}: the loop below compiles this suite's "
        "kernels in\n")


def module_source(plant: Plant, *, template: str | None = None) -> str:
    """The plant and loop modules of a plant in one text: one module compiled for it alone.

    Parameters
    ----------
    plant : Plant
        The plant whose ``f`` and ``g`` are printed.
    template : str, optional
        Text of another loop with the same names (a frozen earlier version, to compare
        results bit for bit); :func:`loop_template_source` by default.

    Returns
    -------
    str
    """
    loop = loop_template_source() if template is None else template
    return "\n\n".join([_header(), _law_import(), _plant_source(plant), _stream_constants(),
                         loop])


def plant_source(plant: Plant) -> str:
    """Source of the plant module: f and g of ``plant`` and their C callbacks.

    Parameters
    ----------
    plant : Plant
        The plant whose ``f`` and ``g`` are printed.

    Returns
    -------
    str
    """
    return "\n\n".join([_header(), _plant_source(plant)])


def loop_source() -> str:
    """Source of the loop module, the same for every plant.

    Returns
    -------
    str
    """
    return "\n\n".join([_header(), _law_import(), _stream_constants(), loop_template_source()])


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
    key = _module_key(plant.n_loops, tuple(plant.coefficients), plant.f, plant.g)
    object.__setattr__(plant, "_module_key", key)
    return key


@lru_cache(maxsize=256)
def _module_key(n_loops: int, coefficients: tuple[str, ...], f: tuple, g: tuple) -> str:
    """The key of :func:`_plant_key`, shared by the plants of a sweep that differ only in
    runtime data (each a new object)."""
    text = "|".join([str(n_loops), ",".join(coefficients), *(sp.srepr(x) for x in f),
                     *(sp.srepr(x) for x in g)])
    return hashlib.sha256((text + generator_digest()).encode()).hexdigest()[:20]


_MODULES: dict[str, object] = {}
#: A sweep builds its groups of cases on several threads: one generates a module, the others
#: wait for it instead of generating it again.
_MODULE_LOCK = threading.RLock()


#: The plant module's callbacks, in the order the loop takes their addresses.
CALLBACKS = ("accel_current_c", "accel_delayed_c")


class PlantLoop:
    """A plant's compiled closed loop: the shared loop module called with the plant's callbacks.

    Parameters
    ----------
    plant_mod : module
        The plant module (:func:`plant_source`).
    loop_mod : module
        The loop module (:func:`loop_module`).

    Attributes
    ----------
    callbacks : tuple of int
        The addresses of :data:`CALLBACKS`, not the cfunc objects: numba types two integers
        on the fast path of every call (:mod:`fvsafc.simulation.plant_calls`), and the plant
        module keeps the callbacks loaded.
    run : callable
        :func:`fvsafc.simulation.loop_template.run` on this plant: its arguments after
        ``fcur, fdel``.
    """

    def __init__(self, plant_mod, loop_mod) -> None:
        self.plant_module = plant_mod
        self.loop_module = loop_mod
        self.callbacks = tuple(getattr(plant_mod, name).address for name in CALLBACKS)
        self.run = self.bind(loop_mod.run)

    def bind(self, function):
        """``function`` of a module built on the loop template, with this plant's callbacks.

        Parameters
        ----------
        function : callable
            A compiled function whose first two arguments are ``fcur, fdel``.

        Returns
        -------
        functools.partial
        """
        return partial(function, *self.callbacks)


def loop_cached(module) -> bool:
    """Whether numba's disk cache holds the machine code of a plant's loop (a fast load).

    Parameters
    ----------
    module : PlantLoop or module
        From :func:`plant_module`, or a module compiled from :func:`module_source`.

    Returns
    -------
    bool
        False when the first call will compile the loop or the plant's callbacks (a new
        plant, or a cleared cache).
    """
    if isinstance(module, PlantLoop):
        return (_cached(Path(module.loop_module.__file__), "run")
                and _callbacks_cached(Path(module.plant_module.__file__)))
    return _cached(Path(module.__file__), "run")


def _cached(path: Path, function: str) -> bool:
    # numba caches a module's function as __pycache__/<stem>.<function>-<line>....nbc.
    return any((path.parent / "__pycache__").glob(f"{path.stem}.{function}-*.nbc"))


def _callbacks_cached(path: Path) -> bool:
    return all(_cached(path, name) for name in CALLBACKS)


def _loop_key() -> str:
    # The loop module's key: one per generator digest, whatever the plant.
    return "loop_" + generator_digest()[:20]


def first_run_compiles(plant: Plant) -> tuple[bool, bool]:
    """What a first run of ``plant`` would compile: (the shared loop, the plant's f and g).

    Reads the cache's indexes and numba's files only: nothing is generated or imported.

    Parameters
    ----------
    plant : Plant

    Returns
    -------
    (bool, bool)
        Whether the loop (once for every plant, tens of seconds) and whether the plant's two
        functions (about a second) are missing from the cache.
    """
    plant_index = loader.cache_dir() / f"index_{_plant_key(plant)}.txt"
    loop_index = loader.cache_dir() / f"index_{_loop_key()}.txt"
    loop = loop_index.exists() and _cached(Path(loop_index.read_text().strip()), "run")
    own = plant_index.exists() and _callbacks_cached(Path(plant_index.read_text().strip()))
    return not loop, not own


def plant_compiled(plant: Plant) -> bool:
    """Whether a run of ``plant`` would load its compiled loop rather than compile it.

    Parameters
    ----------
    plant : Plant

    Returns
    -------
    bool
        Neither the shared loop nor the plant's f and g would be compiled
        (:func:`first_run_compiles`).
    """
    return not any(first_run_compiles(plant))


def _indexed_module(index: Path, kind: str, source, what: str):
    """The generated module an index file names, or ``source()`` generated and indexed."""
    module = None
    if index.exists():
        module = loader.load_module_file(index.read_text().strip())
    if module is None:
        with activity(what):
            module = loader.load_module(kind, source())
        write_text_atomic(index, module.__file__)
    return module


def loop_module():
    """The loop module, generated once and shared by every plant.

    Returns
    -------
    module
        With ``run`` (:mod:`fvsafc.simulation.loop_template`), whose first two arguments are a
        plant's callbacks.
    """
    key = _loop_key()
    with _MODULE_LOCK:
        if key not in _MODULES:
            law_module()  # the loop module imports it: present (regenerated if cleared), loaded
            _MODULES[key] = _indexed_module(loader.cache_dir() / f"index_{key}.txt", "loop",
                                            loop_source, "generating the closed loop")
        return _MODULES[key]


def plant_module(plant: Plant) -> PlantLoop:
    """The compiled closed loop of ``plant`` (generated once, cached on disk).

    A small index file per plant key names the generated plant module, so a fresh process
    loads the compiled code without re-running the symbolic derivation.

    Parameters
    ----------
    plant : Plant
        The plant.

    Returns
    -------
    PlantLoop
        Its ``run`` is :mod:`fvsafc.simulation.loop_template`'s on this plant.
    """
    key = _plant_key(plant)
    with _MODULE_LOCK:
        if key not in _MODULES:
            plant_mod = _indexed_module(
                loader.cache_dir() / f"index_{key}.txt", "plant", lambda: plant_source(plant),
                f"generating the plant functions of {plant.name} from its derivation")
            _MODULES[key] = PlantLoop(plant_mod, loop_module())
        return _MODULES[key]

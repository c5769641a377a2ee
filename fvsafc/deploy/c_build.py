"""Compile the generated C library with the system C compiler and call it through ctypes.

The library is compiled with ``cc -std=c99 -pedantic -Wall -Wextra -Wdouble-promotion -Werror
-O2`` (plus ``-shared -fPIC`` and ``-lm`` to make a loadable object, and ``-DFVSAFC_FLOAT`` for
the single-precision build); any warning fails the build. :class:`CController` owns one
``fvsafc_state`` (a numpy buffer laid out as :func:`fvsafc.codegen.c_export.state_fields`) and
calls ``fvsafc_init`` and ``fvsafc_step``. The timing harness :data:`BENCH_C` (compiled into
the checked object only, never written to the library's directory) replays recorded inputs
through the step in C, so the time per step has no Python in it.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from fvsafc.codegen.c_export import HEADER, state_fields
from fvsafc.common.errors import ParameterError

__all__ = ["CFLAGS", "compiler", "compile_shared", "CController", "BENCH_C"]

#: Flags of every compilation: C99, every warning an error.
CFLAGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Wdouble-promotion", "-Werror",
          "-O2")

#: Replays n recorded steps (inputs of one run, row-major per step) through fvsafc_step.
BENCH_C = f"""\
#include "{HEADER}"

int fvsafc_bench_run(fvsafc_state *st, long n, const fvsafc_real *xs, const fvsafc_real *xts,
                     const fvsafc_real *refs, const fvsafc_real *lumpeds, fvsafc_real *us);
long fvsafc_bench_state_size(void);

/* sizeof(fvsafc_state), against which the caller checks its own layout of the struct. */
long fvsafc_bench_state_size(void)
{{
    return (long)sizeof(fvsafc_state);
}}

int fvsafc_bench_run(fvsafc_state *st, long n, const fvsafc_real *xs, const fvsafc_real *xts,
                     const fvsafc_real *refs, const fvsafc_real *lumpeds, fvsafc_real *us)
{{
    long k;
    for (k = 0; k < n; ++k) {{
        const int r = fvsafc_step(st, xs + k * FVSAFC_N_STATES,
                                  xts + k * FVSAFC_N_LOOPS * FVSAFC_N_STATES,
                                  refs + k * FVSAFC_N_LOOPS * 3, lumpeds + k * FVSAFC_N_LOOPS,
                                  us + k * FVSAFC_N_LOOPS);
        if (r != 0) {{
            return r;
        }}
    }}
    return 0;
}}
"""


def compiler_command() -> list[str] | None:
    """The C compiler's command: ``$CC`` if set (words, as a shell splits them: ``ccache gcc``
    or ``gcc -m64``), else ``cc``, its program found on the PATH.

    Returns
    -------
    list of str or None
        The program's path and its own arguments, or None if there is no such program.
    """
    try:
        words = shlex.split(os.environ.get("CC", "cc"))
    except ValueError:   # an unbalanced quote
        return None
    program = shutil.which(words[0]) if words else None
    return None if program is None else [program, *words[1:]]


def compiler() -> str | None:
    """The C compiler's program (:func:`compiler_command`'s first word), found on the PATH.

    Returns
    -------
    str or None
        Its path, or None if there is none.
    """
    cmd = compiler_command()
    return None if cmd is None else cmd[0]


def no_compiler_message() -> str:
    """Why :func:`compiler` found none: ``$CC`` names no program, or no ``cc`` on the PATH.

    Returns
    -------
    str
    """
    cc = os.environ.get("CC")
    if cc:
        return (f"CC={cc!r} does not start with a program found on the PATH; install one or "
                "fix CC")
    return "no C compiler (cc) on the PATH; install one or set CC"


def compile_shared(sources: Mapping[str, str], build_dir: Path, *, single: bool = False,
                   name: str = "fvsafc_controller") -> Path:
    """Write ``sources`` into ``build_dir`` and compile their ``.c`` files into a shared object.

    Parameters
    ----------
    sources : mapping of file name to text
        The library (and optionally the timing harness).
    build_dir : Path
        Created if needed.
    single : bool
        Build with ``-DFVSAFC_FLOAT``.
    name : str
        Stem of the shared object.

    Returns
    -------
    Path
        The shared object.

    Raises
    ------
    ParameterError
        If there is no C compiler, or the compiler reports an error or a warning (the
        message holds its first lines).
    """
    cc = compiler_command()
    if cc is None:
        raise ParameterError(no_compiler_message())
    build_dir.mkdir(parents=True, exist_ok=True)
    for fname, text in sources.items():
        (build_dir / fname).write_text(text, encoding="utf-8")
    out = build_dir / f"{name}{'_float' if single else ''}.so"
    cmd = [*cc, *CFLAGS, *(["-DFVSAFC_FLOAT"] if single else []), "-shared", "-fPIC",
           "-o", str(out), *(str(build_dir / f) for f in sources if f.endswith(".c")), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0 or proc.stderr.strip():
        head = " | ".join(proc.stderr.strip().splitlines()[:4])
        raise ParameterError(f"C compilation failed ({' '.join(cmd[:7])} ...): {head}")
    return out


class CController:
    """One instance of the compiled controller: its state buffer and the two calls.

    Parameters
    ----------
    path : Path
        Shared object from :func:`compile_shared`.
    n_loops, n_states, n_rules : int
        Sizes of the library (its header's FVSAFC_N_LOOPS, FVSAFC_N_STATES, FVSAFC_N_RULES).
    single : bool
        The object was built with ``-DFVSAFC_FLOAT``.
    """

    def __init__(self, path: Path, n_loops: int, n_states: int, n_rules: int, *,
                 single: bool = False):
        self.dtype = np.float32 if single else np.float64
        self.lib = ctypes.CDLL(str(path))
        self.n_loops, self.n_states, self.n_rules = n_loops, n_states, n_rules
        fields = state_fields(n_loops, n_rules)
        size = sum(int(np.prod(shape)) for _, shape in fields)
        self.state = np.zeros(size, self.dtype)
        self.views, at = {}, 0
        for fname, shape in fields:
            n = int(np.prod(shape))
            self.views[fname] = self.state[at:at + n].reshape(shape)
            at += n
        ptr = ctypes.c_void_p
        self.lib.fvsafc_init.argtypes = [ptr, ptr, ptr]
        self.lib.fvsafc_init.restype = None
        self.lib.fvsafc_step.argtypes = [ptr] * 6
        self.lib.fvsafc_step.restype = ctypes.c_int
        self._st = self.state.ctypes.data
        if hasattr(self.lib, "fvsafc_bench_state_size"):
            self.lib.fvsafc_bench_state_size.restype = ctypes.c_long
            size_c = self.lib.fvsafc_bench_state_size()
            if size_c != self.state.nbytes:
                raise RuntimeError(f"fvsafc_state is {size_c} bytes in C, {self.state.nbytes} "
                                   f"in the layout of state_fields")

    def init(self, v0: np.ndarray, x0: np.ndarray) -> None:
        """``fvsafc_init`` with the initial weights and the state at t = 0.

        Parameters
        ----------
        v0 : ndarray (n_loops, 2, n_rules)
            Initial weights ``[v1; v2]`` of every loop.
        x0 : ndarray (n_states,)
            State at t = 0.

        Returns
        -------
        None
        """
        v0 = np.ascontiguousarray(v0, self.dtype)
        x0 = np.ascontiguousarray(x0, self.dtype)
        self._keep = (v0, x0)
        self.lib.fvsafc_init(self._st, v0.ctypes.data, x0.ctypes.data)

    def step(self, x: int, x_tau: int, ref: int, lumped: int, u: int) -> int:
        """``fvsafc_step`` on raw addresses (the hot path: no conversion, no check).

        Parameters
        ----------
        x, x_tau, ref, lumped, u : int
            Addresses (``ndarray.ctypes.data`` of C-contiguous arrays of the build's dtype)
            of the state, delayed states, references, lumped f + g + d and the output
            controls, as the header lays them out.

        Returns
        -------
        int
            0; 1 for a non-finite control or eps; 2 for a non-finite input (nothing
            changed).
        """
        return self.lib.fvsafc_step(self._st, x, x_tau, ref, lumped, u)

    def bench(self, n: int, xs: np.ndarray, xts: np.ndarray, refs: np.ndarray,
              lumpeds: np.ndarray, us: np.ndarray) -> int:
        """Run the timing harness over ``n`` recorded steps (needs :data:`BENCH_C` linked in).

        Parameters
        ----------
        n : int
            Steps.
        xs, xts, refs, lumpeds : ndarray
            Recorded inputs, (n, n_states), (n, n_loops, n_states), (n, n_loops, 3),
            (n, n_loops), of the build's dtype, C-contiguous.
        us : ndarray (n, n_loops)
            Receives the controls.

        Returns
        -------
        int
            0, or the step's failure code.
        """
        f = self.lib.fvsafc_bench_run
        f.argtypes = [ctypes.c_void_p, ctypes.c_long] + [ctypes.c_void_p] * 5
        f.restype = ctypes.c_int
        return f(self._st, n, xs.ctypes.data, xts.ctypes.data, refs.ctypes.data,
                 lumpeds.ctypes.data, us.ctypes.data)

"""Speed of the fuzzy basis (6): the compiled kernel in a loop, from Python, and numpy.

:func:`bench_basis` times :func:`fvsafc.control.fuzzy_kernels.basis_into` and
:func:`~fvsafc.control.fuzzy_kernels.basis_into_layout` inside a compiled loop (the simulator's
situation) and called from the interpreter, and the same basis through
:meth:`fvsafc.control.fuzzy_basis.FuzzyBasis.evaluate` (numpy, one point and batched).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.fuzzy_kernels import basis_into, basis_into_layout

__all__ = ["bench_basis"]


# ---------------------------------------------------------------------------- benchmark
@numba.njit(cache=True)
def _bench_loop(x, centres, widths, out, work, n_calls):
    x0 = x[0]
    acc = 0.0
    for k in range(n_calls):
        # Vary the input so no call can be hoisted out of the loop.
        x[0] = x0 + 1e-6 * (k & 1023)
        basis_into(x, centres, widths, out, work)
        acc += out[k % out.shape[0]]
    x[0] = x0
    return acc


@numba.njit(cache=True)
def _bench_loop_layout(x, centres, widths, layout, out, work, n_calls):
    # _bench_loop for basis_into_layout.
    x0 = x[0]
    acc = 0.0
    for k in range(n_calls):
        x[0] = x0 + 1e-6 * (k & 1023)
        basis_into_layout(x, centres, widths, layout, out, work)
        acc += out[k % out.shape[0]]
    x[0] = x0
    return acc


def bench_basis(n_calls: int = 1_000_000, *, n_inputs: int = 4, n_sets: int = 3,
                n_python_calls: int = 100_000, n_numpy_calls: int = 2_000,
                batch: int = 10_000) -> dict[str, float]:
    """Time the basis for Example 1's estimator size (4 inputs x 3 sets = 81 rules).

    Parameters
    ----------
    n_calls : int
        Kernel calls inside one compiled loop (the simulator's situation), for each of
        :func:`basis_into` and :func:`basis_into_layout`.
    n_inputs : int, optional
        Inputs n of the basis; 4 by default, as in Example 1.
    n_sets : int, optional
        Sets m per input, centres equally spaced on [-1.5, 1.5] with width 1 (Example 1's
        grid for the default 3).
    n_python_calls : int
        Kernel calls from the interpreter (adds numba's dispatch cost).
    n_numpy_calls : int
        Single-point :meth:`FuzzyBasis.evaluate` calls.
    batch : int
        Points in one batched :meth:`FuzzyBasis.evaluate` call.

    Returns
    -------
    dict
        ``n_rules``; ``kernel_ns`` (per :func:`basis_into` call in a compiled loop);
        ``kernel_layout_ns`` (the same for :func:`basis_into_layout`); ``kernel_python_ns``
        (per :func:`basis_into` call from Python); ``numpy_point_ns`` (per single-point
        ``evaluate``); ``numpy_batched_ns`` (per point of a batched ``evaluate``).
    """
    basis = FuzzyBasis.uniform(n_inputs, centres=np.linspace(-1.5, 1.5, n_sets), width=1.0)
    c = np.array(basis.centres)
    w = np.array(basis.widths)
    out, work = basis.scratch()
    rng = np.random.default_rng(0)
    x = rng.uniform(-2.0, 2.0, n_inputs)
    layout = basis.layout()
    # Compile (or load from cache) outside the timing.
    _bench_loop(x, c, w, out, work, 10)
    _bench_loop_layout(x, c, w, layout, out, work, 10)
    basis_into(x, c, w, out, work)

    t0 = time.perf_counter()
    _bench_loop(x, c, w, out, work, n_calls)
    kernel = (time.perf_counter() - t0) / n_calls

    t0 = time.perf_counter()
    _bench_loop_layout(x, c, w, layout, out, work, n_calls)
    kernel_layout = (time.perf_counter() - t0) / n_calls

    t0 = time.perf_counter()
    for _ in range(n_python_calls):
        basis_into(x, c, w, out, work)
    python = (time.perf_counter() - t0) / n_python_calls

    t0 = time.perf_counter()
    for _ in range(n_numpy_calls):
        basis.evaluate(x)
    numpy_point = (time.perf_counter() - t0) / n_numpy_calls

    xs = rng.uniform(-2.0, 2.0, (batch, n_inputs))
    t0 = time.perf_counter()
    basis.evaluate(xs)
    numpy_batched = (time.perf_counter() - t0) / batch

    return {"n_rules": basis.n_rules, "kernel_ns": kernel * 1e9,
            "kernel_layout_ns": kernel_layout * 1e9,
            "kernel_python_ns": python * 1e9, "numpy_point_ns": numpy_point * 1e9,
            "numpy_batched_ns": numpy_batched * 1e9}

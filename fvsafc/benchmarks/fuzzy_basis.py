"""Fuzzy basis functions (5)-(7), (10): Gaussian memberships on a full grid of rules.

The fuzzy logic system of (5) uses a singleton fuzzifier, product inference and a centre-average
defuzzifier. Input ``j`` has ``m`` Gaussian sets ``mu_jl(z) = exp(-1/2 ((z - c_jl)/w_jl)^2)``;
the rule base is the full grid, one rule per choice of a set on every input, ``N = m**n`` rules.
Rule ``i`` is the multi-index ``(i_1, ..., i_n)`` in ``itertools.product(range(m), repeat=n)``
order (first input slowest: the C order of an ``(m,) * n`` array). The output (5) and the basis
(6) are

    y = v^T phi(x),                                                                    (5)
    phi_i(x) = prod_j mu_{j,i_j}(x_j) / sum_k prod_j mu_{j,k_j}(x_j),                  (6)

with ``f_hat = v1^T phi(x)`` and ``g_hat = v2^T phi(x_tau)`` (7), stacked as
``Phi = [phi(x); phi(x_tau)]`` in (10).

Normalisation
-------------
On a full grid the denominator of (6) factorises, because summing a product over every
multi-index is the product of the per-input sums:

    sum_k prod_j mu_{j,k_j}(x_j) = prod_j sum_l mu_jl(x_j),

hence ``phi_i(x) = prod_j p_{j,i_j}(x_j)`` with the per-input normalised memberships
``p_jl = mu_jl / sum_l' mu_jl'``. Each ``p_j`` is a softmax of the log-memberships, computed
with a max-shift so the winning set has weight exactly 1 before normalisation: ``phi`` is never
0/0 and never all zeros, however far ``x`` lies outside the centres. The log-memberships are not
subtracted as two huge squares (at ``x = 1e150`` both round to the same number and the ordering
of the sets is lost) but in factored form,

    log mu_jl - log mu_jm = -1/2 (d_l - d_m)(d_l + d_m),    d_l = (x_j - c_jl)/w_jl,
    d_l - d_m = x_j (1/w_jl - 1/w_jm) - (c_jl/w_jl - c_jm/w_jm),

where the first factor carries a single rounding for equal widths. The winner ``m`` of each
input is found by comparing these ratios pairwise, not by ``|d|`` (which ties or overflows far
away). Far outside the grid the basis tends to the extreme rule: on every input the widest set,
or among equal widths the outermost centre on the side of ``x``.

Two implementations share this algorithm: :meth:`FuzzyBasis.evaluate` (batched numpy) and
:func:`basis_into` (a numba kernel for the simulator's hot loop, allocation-free). The kernel
has a faster route for an input whose centres are equally spaced with one common width (the
paper's grids): there every membership follows from a single ``exp`` (see :func:`basis_into`).
:func:`basis_into_layout` is the same kernel with that per-input choice precomputed by
:func:`basis_layout`. :func:`reference_basis` evaluates (6) literally, rule by rule, in
extended precision, for tests.
"""

from __future__ import annotations

import time

import numba
import numpy as np

from fvsafc.control.fuzzy_basis import FuzzyBasis, basis_into, basis_into_layout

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

"""Allocation-free numba kernels of the fuzzy basis (6) for the simulator's hot loop.

:func:`basis_into` writes phi(x) of (6) into a caller-owned array with the algorithm of
:mod:`fvsafc.control.fuzzy_basis` (per-input softmax of factored log-membership ratios); an
input whose centres are equally spaced with one common width takes a faster route where every
membership follows from a single ``exp``. :func:`basis_into_layout` is the same kernel with that
per-input choice precomputed by :func:`basis_layout`.

The kernels and their helpers are compiled with ``_nrt=False``, as numba does for its own
hot helpers: they allocate nothing (which the compiler then enforces), and passing arrays
to the inlined helpers costs no reference counting. Each kernel is compiled twice, for
m = 3 as a literal (the paper's grids: the loops over the sets unroll) and for any m; the
general route, not the hot path, is called rather than inlined into both.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["basis_into", "basis_into_layout", "basis_layout", "layout_into"]

#: Largest b = D^2/(2 w^2) of an input taken by the equally spaced route. Up to it
#: g >= exp(-b) and q = exp(-2b) are normal floats, so h = q/g is never 0/0; a larger b
#: (sets more than 26 widths apart) takes the general route.
_UNIFORM_B_MAX = 350.0
#: Smallest normal float: a smaller kappa = D/w^2 would have lost digits.
_TINY = 2.2250738585072014e-308


@numba.njit(cache=True, inline="always")
def _log_ratio_scalar(x, d_l, c_l, iw_l, d_m, cw_m, iw_m):
    # Scalar twin of _log_ratio (iw = 1/w, cw = c * iw).
    a = x * (iw_l - iw_m) - (c_l * iw_l - cw_m)
    if a == 0.0:
        return 0.0
    return -a * (0.5 * d_l + 0.5 * d_m)


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _equally_spaced(centres, widths, j, m):
    # Input j has centres c_l = c_0 + l D (consecutive differences equal exactly) and one
    # common width: 2(m - 1) exact comparisons.
    if m < 2:
        return False
    spacing = centres[j, 1] - centres[j, 0]
    width = widths[j, 0]
    for l in range(1, m):
        if widths[j, l] != width or centres[j, l] - centres[j, l - 1] != spacing:
            return False
    return True


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _uniform_constants(spacing, width):
    # (kappa, q) = (D/w^2, exp(-D^2/w^2)) of an equally spaced input, or (0.0, 0.0) outside
    # the equally spaced route's range: D <= 0, b = D^2/(2 w^2) > _UNIFORM_B_MAX, or kappa
    # subnormal or overflowed.
    inv_w = 1.0 / width
    t = spacing * inv_w
    kappa = t * inv_w
    # Written so that NaN also fails.
    if not (spacing > 0.0 and _TINY <= kappa < math.inf and 0.5 * t * t <= _UNIFORM_B_MAX):
        return 0.0, 0.0
    return kappa, math.exp(-(t * t))


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _uniform_prepare(xj, centres, j, m, kappa, q, work):
    # First step of the equally spaced route (see basis_into): find the set r nearest xj and
    # the side of xj, and leave in work[j] the exponent of the route's one exp (work[j, 0]),
    # the case -1 - (2 r + up) < 0 (work[j, 1]) and q (work[j, 2], if m > 2) for
    # _uniform_finish. The exps of all inputs are then taken back to back, with nothing else
    # live across the calls.
    half = 0.5 * (centres[j, 1] - centres[j, 0])
    r = 0
    while r < m - 1 and xj > centres[j, r] + half:
        r += 1
    diff = xj - centres[j, r]
    delta = abs(diff)
    up = diff >= 0.0
    if (r < m - 1) if up else (r > 0):
        # A neighbour on xj's side: the exponent of g.
        work[j, 0] = kappa * (delta - half)
    else:
        # On or beyond an outer set: the exponent of h.
        work[j, 0] = -kappa * (delta + half)
    work[j, 1] = -1.0 - (2 * r + (1 if up else 0))
    if m > 2:
        work[j, 2] = q


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _uniform_finish(work, n, m):
    # Rest of the equally spaced route for every input _uniform_prepare left pending
    # (work[j, 1] < 0): the exp, then the weights walking outwards from the nearest set r,
    # normalised into work[j].
    if m < 2:
        # A single set is never on this route (and work has no column 1).
        return
    for j in range(n):
        if work[j, 1] < 0.0:
            work[j, 0] = math.exp(work[j, 0])
    for j in range(n):
        if not work[j, 1] < 0.0:
            continue
        e = work[j, 0]
        case = int(-1.0 - work[j, 1])
        q = work[j, 2] if m > 2 else 0.0
        if m == 3:
            # The paper's grids, written out. With r at an end, e is g or h alike and the
            # middle set weighs e, the far end e e q. With r in the middle the weights are
            # scaled by e = g, so that the set on the far side weighs q rather than h = q/g.
            if case <= 1:
                w0, w2 = 1.0, e * e * q
            elif case == 2:
                w0, w2 = e * e, q
            elif case == 3:
                w0, w2 = q, e * e
            else:
                w0, w2 = e * e * q, 1.0
            w1 = e
            scale = 1.0 / (w0 + w1 + w2)
            work[j, 0] = w0 * scale
            work[j, 1] = w1 * scale
            work[j, 2] = w2 * scale
            continue
        r = case >> 1
        up = (case & 1) == 1
        n_same = m - 1 - r if up else r
        if n_same > 0:
            g = e
            h = q / g
        else:
            g = 0.0
            h = e
        side = 1 if up else -1
        work[j, r] = 1.0
        total = 1.0
        for start, step, count in ((g, side, n_same), (h, -side, m - 1 - n_same)):
            w = 1.0
            f = start
            l = r
            for _ in range(count):
                w *= f
                f *= q
                l += step
                work[j, l] = w
                total += w
        scale = 1.0 / total
        for l in range(m):
            work[j, l] *= scale


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _memberships_general(xj, centres, widths, j, m, work, iw_tmp):
    # work[j] <- normalised memberships of input j for any layout, by the algorithm of
    # FuzzyBasis.memberships; iw_tmp (length >= m) keeps 1/w between the two passes.
    # One pass: scaled distances, and the winner by pairwise exact log-ratio comparison
    # (|d| alone may tie or overflow far away).
    best = 0
    dm = 0.0
    iwm = 0.0
    cwm = 0.0
    for l in range(m):
        iw = 1.0 / widths[j, l]
        iw_tmp[l] = iw
        d = (xj - centres[j, l]) * iw
        work[j, l] = d
        if l == 0 or _log_ratio_scalar(xj, d, centres[j, l], iw, dm, cwm, iwm) > 0.0:
            best = l
            dm = d
            iwm = iw
            cwm = centres[j, l] * iw
    top = 0.0
    for l in range(m):
        lr = 0.0
        if l != best:
            lr = _log_ratio_scalar(xj, work[j, l], centres[j, l], iw_tmp[l], dm, cwm, iwm)
        work[j, l] = lr
        if lr > top:
            top = lr
    total = 0.0
    if top == math.inf:
        for l in range(m):
            p = 1.0 if work[j, l] == math.inf else 0.0
            work[j, l] = p
            total += p
    else:
        for l in range(m):
            lr = work[j, l] - top
            p = 1.0 if lr == 0.0 else math.exp(lr)
            work[j, l] = p
            total += p
    scale = 1.0 / total
    for l in range(m):
        work[j, l] *= scale


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _grid_product(work, out, n, m):
    # out[:m**n] <- full-grid product of the rows of work, rule order first input slowest.
    if m == 3 and n >= 2:
        # The paper's grids: the 9 products of the last two inputs stay in registers, the
        # product of the other inputs is built in out[:3**(n-2)], and each of its entries
        # then expands into 9 consecutive outputs.
        a0 = work[n - 2, 0]
        a1 = work[n - 2, 1]
        a2 = work[n - 2, 2]
        b0 = work[n - 1, 0]
        b1 = work[n - 1, 1]
        b2 = work[n - 1, 2]
        q0 = a0 * b0
        q1 = a0 * b1
        q2 = a0 * b2
        q3 = a1 * b0
        q4 = a1 * b1
        q5 = a1 * b2
        q6 = a2 * b0
        q7 = a2 * b1
        q8 = a2 * b2
        out[0] = 1.0
        size = 1
        for j in range(n - 2):
            # Backwards, so out[i] is read before the block out[3i : 3i + 3] overwrites it.
            for i in range(size - 1, -1, -1):
                a = out[i]
                base = 3 * i
                out[base] = a * work[j, 0]
                out[base + 1] = a * work[j, 1]
                out[base + 2] = a * work[j, 2]
            size *= 3
        for s in range(size - 1, -1, -1):
            a = out[s]
            base = 9 * s
            out[base] = a * q0
            out[base + 1] = a * q1
            out[base + 2] = a * q2
            out[base + 3] = a * q3
            out[base + 4] = a * q4
            out[base + 5] = a * q5
            out[base + 6] = a * q6
            out[base + 7] = a * q7
            out[base + 8] = a * q8
        return
    # Successive outer products of lengths m, m**2, ..., in place.
    for l in range(m):
        out[l] = work[0, l]
    size = m
    for j in range(1, n):
        for i in range(size - 1, -1, -1):
            a = out[i]
            base = i * m
            for l in range(m):
                out[base + l] = a * work[j, l]
        size *= m


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _basis_into(x, centres, widths, out, work, n, m):
    # Body of basis_into for n inputs of m sets.
    # (kappa, q) of the last equally spaced (D, w), reused while they repeat.
    last_spacing = math.nan
    last_width = math.nan
    kappa = 0.0
    q = 0.0
    for j in range(n):
        if _equally_spaced(centres, widths, j, m):
            spacing = centres[j, 1] - centres[j, 0]
            width = widths[j, 0]
            if not (spacing == last_spacing and width == last_width):
                kappa, q = _uniform_constants(spacing, width)
                last_spacing = spacing
                last_width = width
            if kappa > 0.0:
                _uniform_prepare(x[j], centres, j, m, kappa, q, work)
                continue
        # out is free until the product below; it lends m slots for 1/w.
        _memberships_general(x[j], centres, widths, j, m, work, out)
    _uniform_finish(work, n, m)
    _grid_product(work, out, n, m)


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _basis_into_layout(x, centres, widths, layout, out, work, n, m):
    # Body of basis_into_layout for n inputs of m sets.
    for j in range(n):
        kappa = layout[j, 0]
        if kappa > 0.0 and m > 1:
            _uniform_prepare(x[j], centres, j, m, kappa, layout[j, 1], work)
        else:
            _memberships_general(x[j], centres, widths, j, m, work, out)
    _uniform_finish(work, n, m)
    _grid_product(work, out, n, m)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def basis_into(x, centres, widths, out, work):
    """Write phi(x) of (6) into ``out``; allocation-free kernel for the simulator.

    Same result as :meth:`FuzzyBasis.evaluate`: the per-input normalised memberships
    ``p_jl = mu_jl / sum_l mu_jl``, then their full-grid product (6), built in place in
    ``out``. Each input takes one of two routes, chosen on every call from its own row of
    sets by ``2(m - 1)`` exact comparisons (:func:`basis_into_layout` takes the choice
    precomputed):

    - *equally spaced*: centres ``c_l = c_0 + l D`` (consecutive differences equal exactly,
      ``D > 0``) with one common width ``w``, and ``b = D^2/(2 w^2) <= 350``. With ``r`` the
      set nearest ``x``, ``delta = |x - c_r| <= D/2`` and ``kappa = D/w^2``, the log-ratio
      ``log(mu_{r+sk}/mu_r)`` of the set ``k >= 0`` places from ``r`` on the side ``s`` of
      ``x`` is ``k kappa delta - k^2 b``, and on the other side ``-k kappa delta - k^2 b``.
      Walking outwards, consecutive weights therefore differ by the factors ``g q^k`` on
      ``x``'s side and ``h q^k`` on the other, with ``g = exp(kappa (delta - D/2))``,
      ``h = exp(-kappa (delta + D/2)) = q/g`` and ``q = exp(-2b)``: one ``exp`` per input
      and multiplications. Every factor is ``<= 1``, so nothing overflows however far ``x``
      lies outside, and ``delta - D/2`` is formed before scaling, so the exponent near a
      midpoint keeps its digits. ``kappa`` and ``q`` cost a division and an ``exp``, shared
      by consecutive inputs with the same ``D`` and ``w`` (all inputs of Examples 1 and 2).
    - *general*: the max-shifted softmax of factored log-ratios of
      :meth:`FuzzyBasis.memberships`.

    Either way ``phi`` is finite and sums to 1 however far ``x`` lies outside the centres,
    and tends to the extreme rule there. The routes agree to rounding (a few ``1e-16`` on the
    paper's grids).

    Parameters
    ----------
    x : float64 array, shape (n,)
        Inputs. Not validated: NaN in gives NaN out.
    centres, widths : float64 arrays, shape (n, m)
        As in :class:`FuzzyBasis`. Widths > 0 are not re-checked, and the kernel is compiled
        without division checks (``error_model="numpy"``): a zero width gives inf/NaN, not an
        exception.
    out : float64 array, shape (m**n,)
        Receives phi(x); rule order first input slowest.
    work : float64 array, shape (n, m)
        Scratch; holds the per-input normalised memberships on return.
    """
    n, m = centres.shape
    # With m a literal the compiler unrolls the loops over the sets of the paper's grids.
    if m == 3:
        _basis_into(x, centres, widths, out, work, n, 3)
    else:
        _basis_into(x, centres, widths, out, work, n, m)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def basis_into_layout(x, centres, widths, layout, out, work):
    """:func:`basis_into` with the choice of route precomputed by :func:`basis_layout`.

    Skips the per-call test for equal spacing and the division and ``exp`` of the route's
    constants; the result is bit for bit that of :func:`basis_into`. Compute the layout once
    per basis, outside the loop::

        layout = basis.layout()            # or basis_layout(centres, widths)
        out, work = basis.scratch()
        for ...:                           # compiled loop
            basis_into_layout(x, basis.centres, basis.widths, layout, out, work)

    Parameters
    ----------
    x, centres, widths, out, work
        As in :func:`basis_into`.
    layout : float64 array, shape (n, 2)
        ``basis_layout(centres, widths)`` for these very ``centres`` and ``widths`` (not
        checked).
    """
    n, m = centres.shape
    if m == 3:
        _basis_into_layout(x, centres, widths, layout, out, work, n, 3)
    else:
        _basis_into_layout(x, centres, widths, layout, out, work, n, m)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def layout_into(centres, widths, layout):
    """:func:`basis_layout` into a caller-owned array, callable from compiled code.

    Parameters
    ----------
    centres, widths : float64 arrays, shape (n, m)
        As in :func:`basis_into`.
    layout : float64 array, shape (n, 2)
        Receives the route of every input (see :func:`basis_layout`).

    Returns
    -------
    None
    """
    for j in range(centres.shape[0]):
        layout[j, 0] = 0.0
        layout[j, 1] = 0.0
        if _equally_spaced(centres, widths, j, centres.shape[1]):
            kappa, q = _uniform_constants(centres[j, 1] - centres[j, 0], widths[j, 0])
            layout[j, 0] = kappa
            layout[j, 1] = q


def basis_layout(centres, widths) -> np.ndarray:
    """Route of every input for :func:`basis_into_layout`, computed once per basis.

    Parameters
    ----------
    centres, widths : array_like, shape (n, m)
        As in :class:`FuzzyBasis` (widths already broadcast to the centres' shape).

    Returns
    -------
    ndarray, shape (n, 2)
        Row ``j`` is ``(kappa, q) = (D/w^2, exp(-D^2/w^2))`` if input ``j`` takes the equally
        spaced route of :func:`basis_into`, else ``(0, 0)``.
    """
    centres = np.ascontiguousarray(centres, dtype=np.float64)
    widths = np.ascontiguousarray(widths, dtype=np.float64)
    if centres.ndim != 2 or widths.shape != centres.shape:
        raise ValueError(
            f"centres and widths must have one shape (n, m), got {centres.shape} and "
            f"{widths.shape}")
    layout = np.empty((centres.shape[0], 2))
    layout_into(centres, widths, layout)
    return layout

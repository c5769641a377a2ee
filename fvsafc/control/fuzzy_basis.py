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

import itertools
import math
from dataclasses import dataclass

import numba
import numpy as np

from fvsafc.common.errors import ParameterError

__all__ = ["FuzzyBasis", "basis_into", "basis_into_layout", "basis_layout", "dot", "reference_basis"]


def _as_grid(name: str, value, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of real numbers, got {value!r}") from None
    if shape is not None:
        try:
            arr = np.array(np.broadcast_to(arr, shape), dtype=np.float64)
        except ValueError:
            raise ParameterError(
                f"{name} of shape {arr.shape} does not broadcast to the centres' shape {shape}"
            ) from None
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ParameterError(
            f"{name} must have shape (n_inputs, n_sets) with both >= 1, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)][0]
        raise ParameterError(f"{name} must be finite, got {bad}")
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def _log_ratio(x, d_l, iw_l, cw_l, d_m, iw_m, cw_m):
    """log mu_l - log mu_m = -(d_l - d_m)(d_l + d_m)/2 in a form that keeps the ordering far away.

    ``d = (x - c)/w``, ``iw = 1/w``, ``cw = c/w``. Halving before adding keeps ``d_l + d_m``
    finite whenever both are; ``a == 0`` means identical sets, whose ratio is exactly 1.
    """
    a = x * (iw_l - iw_m) - (cw_l - cw_m)
    half_sum = 0.5 * d_l + 0.5 * d_m
    out = np.zeros(np.broadcast_shapes(np.shape(a), np.shape(half_sum)))
    np.multiply(a, half_sum, out=out, where=a != 0.0)
    return np.negative(out, out=out)


@dataclass(frozen=True, eq=False)
class FuzzyBasis:
    """Full-grid Gaussian fuzzy basis phi(x) of (6).

    Parameters
    ----------
    centres : array_like, shape (n_inputs, n_sets)
        Centre ``c_jl`` of set ``l`` on input ``j``. Finite.
    widths : array_like, shape (n_inputs, n_sets), or broadcastable to it
        Width ``w_jl`` of the Gaussian ``exp(-1/2 ((z - c_jl)/w_jl)^2)``. Finite and > 0.

    Both are stored as read-only C-contiguous float64 arrays, ready for :func:`basis_into`.

    Raises
    ------
    ParameterError
        On a wrong shape, a non-finite centre or width, or a width <= 0.
    """

    centres: np.ndarray
    widths: np.ndarray

    def __post_init__(self) -> None:
        centres = _as_grid("centres", self.centres)
        widths = _as_grid("widths", self.widths, centres.shape)
        if not np.all(widths > 0):
            raise ParameterError(f"widths must be > 0, got {widths[~(widths > 0)][0]:g}")
        with np.errstate(over="ignore"):
            tiny = ~np.isfinite(1.0 / widths)
        if tiny.any():
            raise ParameterError(
                f"widths must have a finite reciprocal 1/width, got {widths[tiny][0]:g}")
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)

    @classmethod
    def uniform(cls, n_inputs: int, centres=(-1.0, 0.0, 1.0), width: float = 1.0) -> "FuzzyBasis":
        """The same sets on every input, as in Examples 1 and 2.

        Parameters
        ----------
        n_inputs : int
            Number of inputs n >= 1.
        centres : sequence of float, shape (n_sets,)
            Centres shared by all inputs (Example 1: -1.5, 0, 1.5; Example 2: -1, 0, 1).
        width : float
            Common width of all sets.
        """
        if isinstance(n_inputs, bool) or int(n_inputs) != n_inputs or n_inputs < 1:
            raise ParameterError(f"n_inputs must be an integer >= 1, got {n_inputs!r}")
        row = np.asarray(centres, dtype=np.float64)
        if row.ndim != 1:
            raise ParameterError(f"centres must be one-dimensional, got shape {row.shape}")
        grid = np.tile(row, (int(n_inputs), 1))
        return cls(grid, np.full(grid.shape, width, dtype=np.float64))

    # ------------------------------------------------------------------ sizes
    @property
    def n_inputs(self) -> int:
        """Number of inputs n."""
        return self.centres.shape[0]

    @property
    def n_sets(self) -> int:
        """Number of sets m per input."""
        return self.centres.shape[1]

    @property
    def n_rules(self) -> int:
        """Number of rules N = m**n of the full grid."""
        return self.n_sets ** self.n_inputs

    # ------------------------------------------------------------------ grid
    def rule_index(self, sets) -> int:
        """Index of the rule that picks set ``sets[j]`` on input ``j`` (first input slowest)."""
        sets = tuple(int(s) for s in sets)
        if len(sets) != self.n_inputs or not all(0 <= s < self.n_sets for s in sets):
            raise ValueError(
                f"sets must be {self.n_inputs} indices in [0, {self.n_sets}), got {sets}")
        return int(np.ravel_multi_index(sets, (self.n_sets,) * self.n_inputs))

    def rule_sets(self) -> np.ndarray:
        """Set index of every rule on every input, shape (n_rules, n_inputs)."""
        return np.array(list(itertools.product(range(self.n_sets), repeat=self.n_inputs)),
                        dtype=np.intp).reshape(self.n_rules, self.n_inputs)

    def rule_centres(self) -> np.ndarray:
        """Centre of every rule's premise, shape (n_rules, n_inputs)."""
        sets = self.rule_sets()
        return self.centres[np.arange(self.n_inputs), sets]

    # ------------------------------------------------------------------ evaluation
    def _check_x(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim < 1 or x.shape[-1] != self.n_inputs:
            raise ValueError(
                f"x must have shape (..., {self.n_inputs}), got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("x must be finite, got NaN or inf")
        return x

    def memberships(self, x) -> np.ndarray:
        """Per-input normalised memberships p_jl = mu_jl / sum_l mu_jl.

        Parameters
        ----------
        x : array_like, shape (..., n_inputs)

        Returns
        -------
        ndarray, shape (..., n_inputs, n_sets)
            Each row over ``l`` sums to 1; ``phi`` of (6) is their outer product.
        """
        x = self._check_x(x)
        c, w = self.centres, self.widths
        # Overflow of a far-away distance to inf and underflow of a losing set to 0 are the
        # correct limits; an invalid operation (NaN) is a bug and raises.
        with np.errstate(over="ignore", under="ignore", divide="raise", invalid="raise"):
            inv_w = 1.0 / w
            c_over_w = c * inv_w  # as the kernel computes it, so both paths round alike
            xe = x[..., None]
            d = (xe - c) * inv_w
            # Winner per input by pairwise comparison of exact log-ratios (the squares
            # themselves may round to equal values or overflow far away).
            shape = x.shape + (1,)
            d_m = d[..., :1]
            iw_m = np.broadcast_to(inv_w[:, :1], shape)
            cw_m = np.broadcast_to(c_over_w[:, :1], shape)
            for l in range(1, self.n_sets):
                sl = slice(l, l + 1)
                won = _log_ratio(xe, d[..., sl], inv_w[:, sl], c_over_w[:, sl],
                                 d_m, iw_m, cw_m) > 0.0
                d_m = np.where(won, d[..., sl], d_m)
                iw_m = np.where(won, inv_w[:, sl], iw_m)
                cw_m = np.where(won, c_over_w[:, sl], cw_m)
            logr = _log_ratio(xe, d, inv_w, c_over_w, d_m, iw_m, cw_m)
            # logr <= 0 up to rounding; the shift keeps the winner at exactly exp(0) = 1.
            top = logr.max(axis=-1, keepdims=True)
            inf_top = np.isposinf(top)
            shifted = np.where(inf_top, np.where(np.isposinf(logr), 0.0, -np.inf),
                               logr - np.where(inf_top, 0.0, top))
            p = np.exp(shifted)
            return p / p.sum(axis=-1, keepdims=True)

    def evaluate(self, x) -> np.ndarray:
        """Fuzzy basis vector phi(x) of (6).

        Parameters
        ----------
        x : array_like, shape (..., n_inputs)
            Finite inputs; any leading batch shape.

        Returns
        -------
        ndarray, shape (..., n_rules)
            Nonnegative, each row sums to 1 (partition of unity); rule order as in the module
            docstring.
        """
        p = self.memberships(x)
        phi = p[..., 0, :]
        with np.errstate(under="ignore"):
            for j in range(1, self.n_inputs):
                phi = (phi[..., :, None] * p[..., j, None, :]).reshape(*p.shape[:-2], -1)
        return phi

    def output(self, v, x) -> np.ndarray | float:
        """Fuzzy estimator y = v^T phi(x) of (5) and (7).

        Parameters
        ----------
        v : array_like, shape (n_rules,) or (n_rules, n_outputs)
            Rule consequents (the adaptive parameters).
        x : array_like, shape (..., n_inputs)

        Returns
        -------
        ndarray, shape (...) or (..., n_outputs); a float for a single point and 1-D ``v``.
        """
        v = np.asarray(v, dtype=np.float64)
        if v.ndim not in (1, 2) or v.shape[0] != self.n_rules:
            raise ValueError(
                f"v must have shape ({self.n_rules},) or ({self.n_rules}, k), got {v.shape}")
        y = self.evaluate(x) @ v
        return float(y) if np.ndim(y) == 0 else y

    def scratch(self) -> tuple[np.ndarray, np.ndarray]:
        """Preallocated ``(out, work)`` arrays for :func:`basis_into`."""
        return np.empty(self.n_rules), np.empty((self.n_inputs, self.n_sets))

    def layout(self) -> np.ndarray:
        """Precomputed route of every input for :func:`basis_into_layout`, shape (n_inputs, 2)."""
        return basis_layout(self.centres, self.widths)

    def __eq__(self, other) -> bool:
        if not isinstance(other, FuzzyBasis):
            return NotImplemented
        return (np.array_equal(self.centres, other.centres)
                and np.array_equal(self.widths, other.widths))

    def __hash__(self) -> int:
        return hash((self.centres.shape, self.centres.tobytes(), self.widths.tobytes()))


# ---------------------------------------------------------------------------- numba kernels
# The kernels and their helpers are compiled with ``_nrt=False``, as numba does for its own
# hot helpers: they allocate nothing (which the compiler then enforces), and passing arrays
# to the inlined helpers costs no reference counting. Each kernel is compiled twice, for
# m = 3 as a literal (the paper's grids: the loops over the sets unroll) and for any m; the
# general route, not the hot path, is called rather than inlined into both.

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
def _layout_into(centres, widths, layout):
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
    _layout_into(centres, widths, layout)
    return layout


@numba.njit(cache=True)
def dot(v, phi):
    """Estimator y = v^T phi of (5) for 1-D ``v`` and ``phi`` of equal length."""
    acc = 0.0
    for i in range(phi.shape[0]):
        acc += v[i] * phi[i]
    return acc


# ---------------------------------------------------------------------------- reference
def reference_basis(x, centres, widths, *, dps: int = 40) -> np.ndarray:
    """Slow, literal evaluation of (6) rule by rule, for tests.

    Every rule's firing strength ``prod_j mu_{j,i_j}(x_j)`` and their sum are formed explicitly
    in ``dps``-digit arithmetic (mpmath, unbounded exponent range), so neither the factorisation
    of the denominator nor a shift is used, and nothing underflows.

    Parameters
    ----------
    x : array_like, shape (n,)
    centres, widths : array_like, shape (n, m)

    Returns
    -------
    ndarray, shape (m**n,)
    """
    import mpmath

    x = np.asarray(x, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.float64)
    widths = np.asarray(widths, dtype=np.float64)
    n, m = centres.shape
    with mpmath.workdps(dps):
        strengths = []
        for rule in itertools.product(range(m), repeat=n):
            s = mpmath.mpf(1)
            for j, l in enumerate(rule):
                z = (mpmath.mpf(x[j]) - mpmath.mpf(centres[j, l])) / mpmath.mpf(widths[j, l])
                s *= mpmath.exp(-z * z / 2)
            strengths.append(s)
        total = mpmath.fsum(strengths)
        return np.array([float(s / total) for s in strengths])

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
:func:`fvsafc.control.fuzzy_kernels.basis_into` (a numba kernel for the simulator's hot loop,
allocation-free). The kernel
has a faster route for an input whose centres are equally spaced with one common width (the
paper's grids): there every membership follows from a single ``exp`` (see :func:`basis_into`).
:func:`basis_into_layout` is the same kernel with that per-input choice precomputed by
:func:`basis_layout`. :func:`reference_basis` evaluates (6) literally, rule by rule, in
extended precision, for tests.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.control.fuzzy_kernels import basis_layout

__all__ = ["FuzzyBasis", "reference_basis"]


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
        On a wrong shape, a non-finite centre or width, a width <= 0, or the same set (centre
        and width) twice on one input.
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
        for j in range(centres.shape[0]):
            # The same (centre, width) twice on an input is one set counted twice: its rules
            # repeat, and the weights of (14) split between copies that never differ.
            pairs = list(zip(centres[j].tolist(), widths[j].tolist()))
            if len(set(pairs)) < len(pairs):
                c, w = next(p for p in pairs if pairs.count(p) > 1)
                raise ParameterError(f"the sets of input {j} must differ: centre {c:g} with "
                                     f"width {w:g} is given twice")
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)

    @classmethod
    def uniform(cls, n_inputs: int, centres=(-1.0, 0.0, 1.0), width: float = 1.0) -> FuzzyBasis:
        """The same sets on every input, as in Examples 1 and 2.

        Parameters
        ----------
        n_inputs : int
            Number of inputs n >= 1.
        centres : sequence of float, shape (n_sets,), optional
            Centres shared by all inputs (Example 1: -1.5, 0, 1.5; Example 2: -1, 0, 1).
            By default -1, 0, 1.
        width : float, optional
            Common width of all sets; 1 by default, as in both examples.

        Returns
        -------
        FuzzyBasis
            Basis of ``n_sets**n_inputs`` rules with ``centres`` repeated on every input.

        Raises
        ------
        ParameterError
            If ``n_inputs`` is not an integer >= 1 or ``centres`` is not one-dimensional, or
            as :class:`FuzzyBasis` does for the grid.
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
        """Index of the rule that picks set ``sets[j]`` on input ``j`` (first input slowest).

        Parameters
        ----------
        sets : sequence of int, length n_inputs
            Set index ``i_j`` in ``[0, n_sets)`` on each input ``j``.

        Returns
        -------
        int
            Index ``i`` in ``[0, n_rules)`` of the rule ``(i_1, ..., i_n)`` in ``phi`` of (6).

        Raises
        ------
        ValueError
            If ``sets`` has the wrong length or an index out of range.
        """
        sets = tuple(int(s) for s in sets)
        if len(sets) != self.n_inputs or not all(0 <= s < self.n_sets for s in sets):
            raise ValueError(
                f"sets must be {self.n_inputs} indices in [0, {self.n_sets}), got {sets}")
        return int(np.ravel_multi_index(sets, (self.n_sets,) * self.n_inputs))

    def rule_sets(self) -> np.ndarray:
        """Set index of every rule on every input, shape (n_rules, n_inputs).

        Returns
        -------
        ndarray of intp, shape (n_rules, n_inputs)
            Row ``i`` is the multi-index ``(i_1, ..., i_n)`` of rule ``i``, in
            ``itertools.product`` order; the inverse of :meth:`rule_index`.
        """
        return np.array(list(itertools.product(range(self.n_sets), repeat=self.n_inputs)),
                        dtype=np.intp).reshape(self.n_rules, self.n_inputs)

    def rule_centres(self) -> np.ndarray:
        """Centre of every rule's premise, shape (n_rules, n_inputs).

        Returns
        -------
        ndarray, shape (n_rules, n_inputs)
            Entry ``(i, j)`` is ``c_{j,i_j}``, the centre of the set rule ``i`` picks on input
            ``j``: the point where that rule's firing strength in (6) peaks.
        """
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
        """Preallocated ``(out, work)`` arrays for :func:`basis_into`.

        Returns
        -------
        out : ndarray, shape (n_rules,)
            Uninitialised; receives phi(x) of (6).
        work : ndarray, shape (n_inputs, n_sets)
            Uninitialised scratch for the per-input normalised memberships.
        """
        return np.empty(self.n_rules), np.empty((self.n_inputs, self.n_sets))

    def layout(self) -> np.ndarray:
        """Precomputed route of every input for :func:`basis_into_layout`, shape (n_inputs, 2).

        Returns
        -------
        ndarray, shape (n_inputs, 2)
            :func:`basis_layout` of this basis' centres and widths: ``(kappa, q)`` for an
            equally spaced input, ``(0, 0)`` for one taking the general route.
        """
        return basis_layout(self.centres, self.widths)

    def __eq__(self, other) -> bool:
        if not isinstance(other, FuzzyBasis):
            return NotImplemented
        return (np.array_equal(self.centres, other.centres)
                and np.array_equal(self.widths, other.widths))

    def __hash__(self) -> int:
        return hash((self.centres.shape, self.centres.tobytes(), self.widths.tobytes()))


# ---------------------------------------------------------------------------- reference
def reference_basis(x, centres, widths, *, dps: int = 40) -> np.ndarray:
    """Slow, literal evaluation of (6) rule by rule, for tests.

    Every rule's firing strength ``prod_j mu_{j,i_j}(x_j)`` and their sum are formed explicitly
    in ``dps``-digit arithmetic (mpmath, unbounded exponent range), so neither the factorisation
    of the denominator nor a shift is used, and nothing underflows.

    Parameters
    ----------
    x : array_like, shape (n,)
        Inputs.
    centres, widths : array_like, shape (n, m)
        As in :class:`FuzzyBasis` (widths already of the centres' shape).
    dps : int, optional
        Decimal digits of the mpmath working precision; 40 by default.

    Returns
    -------
    ndarray, shape (m**n,)
        phi(x) of (6) rounded to float64, in the rule order of :class:`FuzzyBasis`.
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

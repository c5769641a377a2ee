"""Compiled elementwise kernel of the settling time T(V0) of Lemma 1 for large arrays.

The same integral as :func:`fvsafc.theory.settling_integral._lemma1_core` (``want_T``),
``T = int_0^V0 dV / (beta1 V^a + beta2 V^b)``, with ``q = (1-b)/(a-b)``,
``X = (beta1/beta2) V0^(a-b)`` and ``L = log X``, one point at a time and in parallel, without
the incomplete Beta function (which costs most of the vectorised version's time):

- ``L < log 1e-2``: the alternating series of ``2F1(1, q; 1+q; -X)``, as there;
- ``log 1e-2 <= L <= 0``: Pfaff's transformation ``2F1(1, q; 1+q; -X) = 2F1(1, 1; 1+q; tau)
  / (1+X)``, ``tau = X/(1+X) <= 1/2``, a series of positive terms with ratio below ``tau``
  summed to 1e-17 (at most 64 terms);
- ``L > 0``: ``T = K J(X; q)`` by the cancellation-free three-term sum of
  :func:`fvsafc.theory.settling_integral._int_above_one` (``K = (beta2/beta1)^q /
  (beta2 (a-b))``), whose series in ``1/X`` is again Pfaff's.

Every sum has positive terms (or, in the first case, terms below 1e-2 in ratio), so the
relative error stays at a few rounding units; the bench checks it against 30-digit quadrature.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fvsafc.theory.settling_integral import (
    _G_COEFFS,
    _LOG_SERIES,
    _PFAFF_TERMS,
    _SERIES_TERMS,
)

__all__ = ["settling_time_kernel"]


@njit(cache=True, inline="always", error_model="numpy")
def _pfaff(tau, c):
    # 2F1(1, 1; 1 + c; tau) = sum_n n! / (1 + c)_n tau^n for 0 <= tau <= 1/2.
    term = 1.0
    total = 1.0
    for n in range(_PFAFF_TERMS):
        term *= (n + 1) * tau / (n + 1 + c)
        total += term
        if term <= 1e-17 * total:
            break
    return total


@njit(cache=True, inline="always", error_model="numpy")
def _g(x, xc, coeffs):
    # pi/sin(pi x) - 1/x for x in (0, 1), xc = 1 - x exact (series below 0.1).
    if x < 0.1:
        x2 = x * x
        s = 0.0
        for j in range(coeffs.shape[0] - 1, -1, -1):
            s = s * x2 + coeffs[j]
        return s * x
    return math.pi / math.sin(math.pi * min(x, xc)) - 1.0 / x


@njit(cache=True, inline="always", error_model="numpy")
def _one(V0, beta1, beta2, a, b, coeffs):
    amb = a - b
    q = (1.0 - b) / amb
    qc = (a - 1.0) / amb
    if V0 == 0.0:
        return 0.0
    ratio = beta1 / beta2
    # One log where the ratio is a normal float (it always is for gains within 1e+-150).
    if 1e-300 < ratio < 1e300:
        lb = math.log(ratio)
    else:
        lb = math.log(beta1) - math.log(beta2)
    L = lb + amb * math.log(V0)
    if L <= 0.0:
        X = math.exp(L)
        lead = V0 ** (1.0 - b) / (beta2 * (1.0 - b))
        if L < _LOG_SERIES:
            s = 0.0
            for n in range(_SERIES_TERMS - 1, -1, -1):
                s = s * (-X) + q / (q + n)
            return lead * s
        return lead * _pfaff(X / (1.0 + X), q) / (1.0 + X)
    K = math.exp(-q * lb) / (amb * beta2)
    Y = math.exp(-L)
    # J(X; 1 - r) = (pi/sin(pi r) - 1/r) + (1 - X^-r)/r + J(1/X; 1 + r), r = qc; X^-r comes
    # from the same expm1 (near 1, so 1 + expm1 keeps its relative accuracy).
    r = qc
    em1 = math.expm1(-r * L)
    small = Y * (1.0 + em1) / ((1.0 + r) * (1.0 + Y)) * _pfaff(Y / (1.0 + Y), 1.0 + r)
    return K * (_g(r, q, coeffs) - em1 / r + small)


@njit(cache=True, parallel=True, error_model="numpy")
def _kernel(V0, beta1, beta2, a, b, coeffs, out):
    for i in prange(V0.shape[0]):
        out[i] = _one(V0[i], beta1[i], beta2[i], a[i], b[i], coeffs)


def settling_time_kernel(V0, beta1, beta2, a, b) -> np.ndarray:
    """T(V0) of Lemma 1 for validated, broadcast 1-d float arrays with a > 1 > b > 0.

    Parameters
    ----------
    V0, beta1, beta2, a, b : ndarray, shape (n,)
        As in :func:`fvsafc.theory.bounds.settling_time`, already validated and broadcast.

    Returns
    -------
    ndarray, shape (n,)
        The settling time (16)-(20), corrected, at every point.
    """
    args = [np.ascontiguousarray(x, dtype=np.float64) for x in (V0, beta1, beta2, a, b)]
    out = np.empty_like(args[0])
    _kernel(*args, np.ascontiguousarray(_G_COEFFS, dtype=np.float64), out)
    return out

"""Adaptive laws for the fuzzy weights: the paper's terminal law (14) and the gradient law.

With ``Phi = [phi(x); phi(x_tau)]`` (10) and the approximation error
``eps = v^T Phi - (f + g)`` (9):

- terminal law (14): ``v' = -lambda1 eps Phi - lambda2 sig(eps)^(alpha1/alpha2) Phi``
  ``= -r(eps) Phi``; r is generated from :func:`fvsafc.derive.symbolic.adaptive_law_rate`;
- gradient law of the baselines (ref. [19]): ``v' = gamma s Phi``, which needs no eps.

The simulator integrates them by explicit Euler at the control period, ``v <- v + dt v'``,
through the kernels below; :func:`euler_step` is the plain numpy statement of the same update
for tests and for users' own loops. The kernels allow floating-point reassociation (so the
81-term sums vectorise) but keep IEEE NaN/inf semantics, so divergence is still detected.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fvsafc.control.params import AdaptiveLawParams

__all__ = ["estimate", "update_weights", "add_scaled", "terminal_rate", "euler_step"]

# Reassociation and contraction only: no 'nnan'/'ninf', so a NaN still propagates.
_FAST = {"reassoc", "contract", "nsz", "arcp"}


@njit(cache=True, fastmath=_FAST)
def estimate(v, phi):
    """Fuzzy estimate ``v^T phi`` of (5)/(7). v, phi : (N,).

    Parameters
    ----------
    v : float64 array, shape (N,)
        Rule consequents of one estimator, e.g. ``v1`` of ``f_hat`` or ``v2`` of ``g_hat``.
    phi : float64 array, shape (N,) or longer
        Fuzzy basis (6) at the estimator's inputs; only the first ``N`` entries are read.

    Returns
    -------
    float
        ``sum_r v[r] phi[r]``, e.g. ``f_hat = v1^T phi(x)`` or ``g_hat = v2^T phi(x_tau)``.
    """
    acc = 0.0
    for r in range(v.shape[0]):
        acc += v[r] * phi[r]
    return acc


@njit(cache=True, fastmath=_FAST)
def update_weights(v, phi, step):
    """``v <- v + step * phi`` in place; returns the new ``||v||^2`` (for the trace).

    With ``step = -dt r(eps)`` this is one explicit-Euler step of (14), with
    ``step = dt gamma s`` one of the gradient law.

    Parameters
    ----------
    v : float64 array, shape (N,)
        Weights, overwritten with the updated ones.
    phi : float64 array, shape (N,) or longer
        Basis (the matching part of ``Phi`` of (10)); only the first ``N`` entries are read.
    step : float
        Scalar factor of ``phi`` in the update.

    Returns
    -------
    float
        ``||v||^2`` of the updated weights.
    """
    acc = 0.0
    for r in range(v.shape[0]):
        w = v[r] + step * phi[r]
        v[r] = w
        acc += w * w
    return acc


@njit(cache=True, fastmath=_FAST)
def add_scaled(v, phi, step):
    """``v <- v + step * phi`` in place: :func:`update_weights` without the norm.

    The same update, bit for bit (the same expression under the same flags); a run that keeps
    no traces has no use for ``||v||^2``, which cost as much as the update.

    Parameters
    ----------
    v : float64 array, shape (N,)
        Weights, overwritten with the updated ones.
    phi : float64 array, shape (N,) or longer
        Basis; only the first ``N`` entries are read.
    step : float
        Scalar factor of ``phi``.

    Returns
    -------
    None
    """
    for r in range(v.shape[0]):
        v[r] = v[r] + step * phi[r]


def terminal_rate(eps: np.ndarray | float, params: AdaptiveLawParams) -> np.ndarray:
    """``r(eps) = lambda1 eps + lambda2 sig(eps)^(alpha1/alpha2)`` of (14), vectorised.

    Parameters
    ----------
    eps : float or array_like
        Approximation error eps of (9), any shape.
    params : AdaptiveLawParams
        Supplies lambda1, lambda2 and the exponent alpha1/alpha2.

    Returns
    -------
    ndarray
        ``r(eps)``, of the shape of ``eps`` (0-d for a scalar); ``v' = -r(eps) Phi``.
    """
    eps = np.asarray(eps, dtype=float)
    return params.lambda1 * eps + params.lambda2 * np.abs(eps) ** params.ratio * np.sign(eps)


def euler_step(v: np.ndarray, Phi: np.ndarray, dt: float, *, eps: float | None = None,
               params: AdaptiveLawParams | None = None, gamma: float | None = None,
               s: float | None = None) -> np.ndarray:
    """One explicit-Euler step of (14) (``eps``, ``params``) or of the gradient law
    (``gamma``, ``s``).

    Parameters
    ----------
    v, Phi : ndarray (2N,)
        Weights ``[v1; v2]`` and basis ``[phi(x); phi(x_tau)]``.
    dt : float
        Step (s), the control period.
    eps : float, optional
        Approximation error eps of (9); with ``params``, selects the terminal law (14).
    params : AdaptiveLawParams, optional
        lambda1, lambda2, alpha1, alpha2 of (14).
    gamma : float, optional
        Adaptation gain of the gradient law ``v' = gamma s Phi``; used with ``s`` when
        ``eps`` or ``params`` is not given.
    s : float, optional
        Sliding variable, e.g. the surface (2), for the gradient law.

    Returns
    -------
    ndarray (2N,)
        The new weights: ``v - dt r(eps) Phi`` or ``v + dt gamma s Phi``.

    Raises
    ------
    ValueError
        If neither ``(eps, params)`` nor ``(gamma, s)`` is given.
    """
    if params is not None and eps is not None:
        return v - dt * terminal_rate(eps, params) * Phi
    if gamma is not None and s is not None:
        return v + dt * gamma * s * Phi
    raise ValueError("give (eps, params) for the terminal law (14) or (gamma, s) for the "
                     "gradient law")

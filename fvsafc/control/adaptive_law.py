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

__all__ = ["estimate", "update_weights", "terminal_rate", "euler_step"]

# Reassociation and contraction only: no 'nnan'/'ninf', so a NaN still propagates.
_FAST = {"reassoc", "contract", "nsz", "arcp"}


@njit(cache=True, fastmath=_FAST)
def estimate(v, phi):
    """Fuzzy estimate ``v^T phi`` of (5)/(7). v, phi : (N,)."""
    acc = 0.0
    for r in range(v.shape[0]):
        acc += v[r] * phi[r]
    return acc


@njit(cache=True, fastmath=_FAST)
def update_weights(v, phi, step):
    """``v <- v + step * phi`` in place; returns the new ``||v||^2`` (for the trace)."""
    acc = 0.0
    for r in range(v.shape[0]):
        w = v[r] + step * phi[r]
        v[r] = w
        acc += w * w
    return acc


def terminal_rate(eps: np.ndarray | float, params: AdaptiveLawParams) -> np.ndarray:
    """``r(eps) = lambda1 eps + lambda2 sig(eps)^(alpha1/alpha2)`` of (14), vectorised."""
    eps = np.asarray(eps, dtype=float)
    return params.lambda1 * eps + params.lambda2 * np.abs(eps) ** params.ratio * np.sign(eps)


def euler_step(v: np.ndarray, Phi: np.ndarray, dt: float, *, eps: float | None = None,
               params: AdaptiveLawParams | None = None, gamma: float | None = None,
               s: float | None = None) -> np.ndarray:
    """One explicit-Euler step of (14) (``eps``, ``params``) or of the gradient law (``gamma``, ``s``).

    Parameters
    ----------
    v, Phi : ndarray (2N,)
        Weights ``[v1; v2]`` and basis ``[phi(x); phi(x_tau)]``.
    dt : float

    Returns
    -------
    ndarray (2N,)
        The new weights.
    """
    if params is not None and eps is not None:
        return v - dt * terminal_rate(eps, params) * Phi
    if gamma is not None and s is not None:
        return v + dt * gamma * s * Phi
    raise ValueError("give (eps, params) for the terminal law (14) or (gamma, s) for the gradient law")

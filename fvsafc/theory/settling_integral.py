"""Numerics of the settling-time integral of Lemma 1 and of the reaching law (31)-(32).

The integral ``int_0^V0 dV / (beta1 V^a + beta2 V^b)`` and its complement to infinity, through
the regularized incomplete Beta function, the hypergeometric series and, for q >= 1 (omega1 <= 1,
no fixed-time bound), Gauss-Legendre quadrature with an exponentially convergent tail series.
The method and its error budget are described in :mod:`fvsafc.theory.bounds`; the public,
validated functions live there.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

_LOG_SERIES = math.log(1e-2)  # log|z| below which the 2F1 series is summed directly;
_SERIES_TERMS = 9              # (1e-2)^9 = 1e-18, below double rounding.
_LOG_RANGE = 690.0     # |log X| beyond which X/(1+X) or 1/(1+X) leaves the normal range.
_PFAFF_TERMS = 64      # positive series with ratio <= 1/2: 2^-60 ~ 1e-18.
# 1 - I is formed by subtraction while I <= 1 - 1e-3: the cancellation costs at most a factor
# 1e3 (relative error <= ~2e-13); beyond that the cancellation-free three-term sum is used.
_COMPLEMENT_MAX = 1 - 1e-3
# pi/sin(pi x) - 1/x = sum_k 2 (1 - 2^(1-2k)) zeta(2k) x^(2k-1); ten terms for x < 0.1.
_G_COEFFS = np.array([2 * (1 - 2.0 ** (1 - 2 * k)) * special.zeta(2 * k) for k in range(1, 11)])
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(10)
_GL_PANELS = 30        # panels of width <= min(1/6, 2/kappa): GL-10 error far below 1e-16.
_TAIL_START = 5.0      # u beyond which 1/(1+e^-u) is expanded in e^-u (ratio e^-5 per term).
_TAIL_TERMS = 9        # e^(-5*9) = 3e-20.
_NEWTON_ITERS = 60     # cap for the monotone log-Newton root finder (quadratic convergence).


# ----------------------------------------------------------------------------- core
def _log_sinc(x: np.ndarray, xc: np.ndarray) -> np.ndarray:
    """``log(sin(pi x) / (pi x))`` for x in (0, 1), with ``xc = 1 - x`` supplied exactly."""
    small = x < 1e-3
    y = (np.pi * x) ** 2
    series = -y / 6 - y * y / 180 - y ** 3 / 2835  # log(sin z / z), next term z^8/37800.
    with np.errstate(divide="ignore", invalid="ignore"):
        direct = np.log(np.sin(np.pi * np.minimum(x, xc)) / (np.pi * x))
    return np.where(small, series, direct)


def _series_2f1(x: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``2F1(1, q; 1+q; -x) = sum_n (-x)^n q/(q+n)`` for 0 <= x <= 1e-2 (alternating, 1e-18)."""
    out = np.zeros_like(x)
    for n in range(_SERIES_TERMS - 1, -1, -1):
        out = out * (-x) + q / (q + n)
    return out


def _fixed_time(beta1, beta2, a, b, q, qc):
    # sin(pi q) from the smaller of q and 1 - q: no rounding of pi*q near pi.
    return np.pi / ((a - b) * beta2 * np.sin(np.pi * np.minimum(q, qc))) * np.exp(
        q * (np.log(beta2) - np.log(beta1)))


def _g(x: np.ndarray, xc: np.ndarray) -> np.ndarray:
    """``pi/sin(pi x) - 1/x > 0`` for x in (0, 1), with ``xc = 1 - x`` supplied exactly."""
    small = x < 0.1
    x2 = x * x
    series = np.zeros_like(x)
    for c in _G_COEFFS[::-1]:
        series = series * x2 + c
    with np.errstate(divide="ignore", invalid="ignore"):
        direct = np.pi / np.sin(np.pi * np.minimum(x, xc)) - 1 / x
    return np.where(small, series * x, direct)


def _int_small(Y: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``J(Y; 1+r) = int_0^Y y^r/(1+y) dy`` for 0 <= Y <= 1, r in (0, 1).

    Pfaff: ``2F1(1, 1+r; 2+r; -Y) = 2F1(1, 1; 2+r; tau)/(1+Y)``, tau = Y/(1+Y) <= 1/2, a
    series of positive terms with ratio < tau.
    """
    tau = Y / (1 + Y)
    term = np.ones_like(Y)
    total = np.ones_like(Y)
    for n in range(_PFAFF_TERMS):
        term = term * ((n + 1) * tau / (n + 2 + r))
        total += term
        if np.all(term <= 1e-17 * total):
            break
    return Y ** (1 + r) / ((1 + r) * (1 + Y)) * total


def _int_above_one(L: np.ndarray, r: np.ndarray, rc: np.ndarray) -> np.ndarray:
    """``J(X; 1-r) = int_0^X x^(-r)/(1+x) dx`` for ``X = e^L >= 1``, r in (0, 1), rc = 1 - r.

    From ``x^(r-1)/(1+x) = x^(r-1) - x^r/(1+x)`` and the complete integral pi/sin(pi r):
    ``J = (pi/sin(pi r) - 1/r) + (1 - X^-r)/r + J(1/X; 1+r)``, three positive terms, so no
    cancellation however close J is to 0 or to pi/sin(pi r).
    """
    # (1 - X^-r)/r = -expm1(-r L)/r: accurate for small r L, and 1/r at L = inf (V0 = 0).
    return _g(r, rc) - np.expm1(-r * L) / r + _int_small(np.exp(-L), r)


def _lemma1_core(V0, beta1, beta2, a, b, want_T=True, want_P=True):
    """T and P of Lemma 1 for validated, broadcast 1-d arrays with a > 1 > b > 0.

    With K = (beta2/beta1)^q / (beta2 (a-b)), X = (beta1/beta2) V0^(a-b) and
    ``J(X; q) = int_0^X x^(q-1)/(1+x) dx``: T = K J(X; q), P = K J(1/X; 1-q) and
    T_inf = K pi/sin(pi q). The incomplete Beta function is only called at arguments <= 1/2;
    its complement is formed by subtraction while that loses at most three digits, and by
    :func:`_int_above_one` (no cancellation) otherwise.
    """
    amb = a - b
    q = (1 - b) / amb
    qc = (a - 1) / amb          # = 1 - q without cancellation
    T = P = None
    with np.errstate(divide="ignore", over="ignore", under="ignore", invalid="ignore"):
        tinf = _fixed_time(beta1, beta2, a, b, q, qc)
        K = tinf * np.sin(np.pi * np.minimum(q, qc)) / np.pi
        L = np.log(beta1) - np.log(beta2) + amb * np.log(V0)   # log X; -inf at V0 = 0
        X = np.exp(np.clip(L, -_LOG_RANGE, _LOG_RANGE))
        if want_T:
            T = np.empty_like(V0)
            m = L < _LOG_SERIES
            if m.any():
                T[m] = (V0[m] ** (1 - b[m]) / (beta2[m] * (1 - b[m]))
                        * _series_2f1(X[m], q[m]))
            m = (L >= _LOG_SERIES) & (L <= 0)
            if m.any():
                T[m] = tinf[m] * special.betainc(q[m], qc[m], X[m] / (1 + X[m]))
            idx = np.flatnonzero((L > 0) & (L <= _LOG_RANGE))
            if idx.size:
                Ic = special.betainc(qc[idx], q[idx], 1 / (1 + X[idx]))
                ok = Ic <= _COMPLEMENT_MAX
                T[idx[ok]] = tinf[idx[ok]] * (1 - Ic[ok])
                idx = idx[~ok]
            idx = np.concatenate([idx, np.flatnonzero(L > _LOG_RANGE)])
            if idx.size:
                T[idx] = K[idx] * _int_above_one(L[idx], qc[idx], q[idx])
        if want_P:
            P = np.empty_like(V0)
            m = L > -_LOG_SERIES
            if m.any():
                P[m] = (V0[m] ** (1 - a[m]) / (beta1[m] * (a[m] - 1))
                        * _series_2f1(np.exp(-L[m]), qc[m]))
            m = (L > 0) & (L <= -_LOG_SERIES)
            if m.any():
                P[m] = tinf[m] * special.betainc(qc[m], q[m], 1 / (1 + X[m]))
            idx = np.flatnonzero((L <= 0) & (L >= -_LOG_RANGE))
            if idx.size:
                I = special.betainc(q[idx], qc[idx], X[idx] / (1 + X[idx]))
                ok = I <= _COMPLEMENT_MAX
                P[idx[ok]] = tinf[idx[ok]] * (1 - I[ok])
                idx = idx[~ok]
            idx = np.concatenate([idx, np.flatnonzero(L < -_LOG_RANGE)])
            if idx.size:
                P[idx] = K[idx] * _int_above_one(-L[idx], q[idx], qc[idx])
    return T, P, tinf


def _reaching_q_ge_1(S, k1, k2, w1, w2):
    """Integral_0^S ds/(k1 s^w1 + k2 s^w2) for w2 < w1 <= 1 (q >= 1), 1-d arrays, S >= 0."""
    amb = w1 - w2
    q = (1 - w2) / amb
    kappa = (1 - w1) / amb      # q - 1 >= 0
    lc = np.log(k1) - np.log(k2)
    T = np.empty_like(S)
    with np.errstate(divide="ignore", over="ignore", under="ignore", invalid="ignore"):
        L = lc + amb * np.log(S)
        # X <= 1: Pfaff, 2F1(1, q; 1+q; -X) = 2F1(1, 1; 1+q; t)/(1+X), t = X/(1+X) <= 1/2,
        # a series of positive terms with ratio <= t.
        X = np.exp(np.minimum(L, 0.0))
        t = X / (1 + X)
        term = np.ones_like(S)
        total = np.ones_like(S)
        for n in range(60):  # 2^-60 ~ 1e-18
            term = term * (n + 1) * t / (n + 1 + q)
            total = total + term
        low = L <= 0
        T[low] = (S[low] ** (1 - w2[low]) / (k2[low] * (1 - w2[low]))
                  * total[low] / (1 + X[low]))
        hi = ~low
        if hi.any():
            S, k1, k2, w1, w2, q, kappa, lc, L, total, amb = (
                v[hi] for v in (S, k1, k2, w1, w2, q, kappa, lc, L, total, amb))
            # Part up to the balance point X = 1, where s^(1-w2) = (k1/k2)^(-q).
            t1 = np.exp(-q * lc) / (k2 * (1 - w2)) * total / 2
            # The rest, in w = log(X/x) measured down from the top so that kappa w stays exact
            # for large kappa:  int_0^L exp(G - kappa w) / (1 + e^-(L-w)) dw,
            # G = log(S^(1-w1) / (k1 (w1-w2))) (well conditioned, unlike q log(k1/k2)).
            G = (1 - w1) * np.log(S) - np.log(k1 * amb)
            split = np.maximum(L - _TAIL_START, 0.0)
            # Gauss-Legendre on [split, L] (x in [1, e^5]), cut where e^(-kappa w) < e^-60.
            with np.errstate(divide="ignore"):
                reach = np.where(kappa > 0, 60.0 / kappa, np.inf)
            top = np.minimum(L, split + reach)
            h = (top - split) / _GL_PANELS
            left = split[:, None] + h[:, None] * np.arange(_GL_PANELS)[None, :]
            w = (left[:, :, None] + h[:, None, None] * (_GL_NODES + 1) / 2).reshape(len(S), -1)
            f = np.exp(G[:, None] - kappa[:, None] * w - np.log1p(np.exp(w - L[:, None])))
            gl = (f.reshape(len(S), _GL_PANELS, -1) @ _GL_WEIGHTS).sum(axis=1) * h / 2
            # w in [0, split] (L - w > 5): 1/(1+e^-(L-w)) = sum_k (-1)^k e^(-k(L-w)), each
            # term integrated in closed form; terms fall by e^-5, their sum has condition ~1.
            tail = np.zeros_like(S)
            for k in range(_TAIL_TERMS):
                rho = k - kappa
                term_k = np.where(
                    rho <= 0,
                    np.exp(G - k * L) * split * special.exprel(rho * split),
                    np.exp(G - k * L + rho * split) * split * special.exprel(-rho * split))
                tail = tail + (-1) ** k * term_k
            T[hi] = t1 + gl + tail
    return T


# ----------------------------------------------------------------------------- layers
def _log_newton_root(c1, p1, c2, p2, rhs, hi):
    """Root r > 0 of ``c1 r^p1 + c2 r^p2 = rhs`` (all > 0) starting from ``hi >= r``.

    In y = log r, ``g(y) = logaddexp(log c1 + p1 y, log c2 + p2 y) - log rhs`` is convex and
    increasing with slope between p2 and p1, so Newton from the right converges monotonically
    (never overshoots) and quadratically.
    """
    l1, l2, lr = np.log(c1), np.log(c2), np.log(rhs)
    y = np.log(hi)
    for _ in range(_NEWTON_ITERS):
        A, B = l1 + p1 * y, l2 + p2 * y
        g = np.logaddexp(A, B) - lr
        w = special.expit(A - B)
        step = g / (w * p1 + (1 - w) * p2)
        y = y - np.maximum(step, 0.0)  # g >= 0 on the right of the root, up to rounding
        if np.all(np.abs(step) <= 4e-16 * np.maximum(1.0, np.abs(y))):
            break
    return np.minimum(np.exp(y), hi)

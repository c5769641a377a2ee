"""Settling-time analysis of Lemma 1 (16)-(20), the reaching law (31)-(32) and the boundary
layers (33)-(37), vectorized over numpy arrays with broadcasting.

For ``V' = -beta1 V^a - beta2 V^b`` with beta1, beta2 > 0 and a > 1 > b > 0 the time to reach
V = 0 from V0 is

    T(V0) = integral_0^V0 dV / (beta1 V^a + beta2 V^b)
          = V0^(1-b) / (beta2 (1-b)) 2F1(1, q; 1+q; -(beta1/beta2) V0^(a-b)),  q = (1-b)/(a-b),

whereas the paper's (20) is the integral from V0 to infinity (``docs/errata.md``, Lemma 1):

    P(V0) = V0^(1-a) / (beta1 (a-1)) 2F1(1, p; 1+p; -(beta2/beta1) V0^(b-a)),  p = (a-1)/(a-b).

Both add up to the fixed-time bound ``T_inf = pi / ((a-b) beta2 sin(pi q)) (beta2/beta1)^q``.

Numerics
--------
With ``X = (beta1/beta2) V0^(a-b)``, ``K = (beta2/beta1)^q / (beta2 (a-b))`` and
``J(X; q) = int_0^X x^(q-1)/(1+x) dx`` one has T = K J(X; q), P = K J(1/X; 1-q) and
T_inf = K pi/sin(pi q); with ``x -> x/(1+x)``, ``T/T_inf = I(X/(1+X); q, 1-q)``, the regularized
incomplete Beta function, and ``P/T_inf = 1 - I = I(1/(1+X); 1-q, q)``. ``scipy.special.betainc``
is only called at an argument <= 1/2 (``X/(1+X)`` for X <= 1, giving I; ``1/(1+X)`` for X > 1,
giving 1 - I), where it is accurate to a few ulp for all parameters in (0, 1), including those
within 1e-9 of 0 or 1; ``1 - q = (a-1)/(a-b)`` is formed from a and b, never as 1 - q. The other
of I, 1 - I follows by subtraction while that loses at most three digits (relative error
<= ~2e-13); beyond that (q within ~1e-3 of an integer) the cancellation-free sum of three
positive terms ``J = (pi/sin(pi r) - 1/r) + (1 - X^-r)/r + J(1/X; 1 + r)``, r = 1 - q, is used.
For X < 1e-2 (or 1/X < 1e-2) the hypergeometric series is summed directly. Not used:
``scipy.special.hyp2f1`` (loses up to ~1e-6 at z ~ -1e12) and ``scipy.special.betaincc`` (ten
times slower, and off by up to 6e-11 at q = 1/2).

The reaching time for ``s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2`` with ``omega1 <= 1`` has
q >= 1 (no finite fixed-time bound); it is computed by a positive hypergeometric series for
X <= 1 and by Gauss-Legendre quadrature plus an exponentially convergent series for X > 1.

Every function validates its arguments and raises :class:`fvsafc.common.errors.ParameterError`
naming the constraint and the offending value; results are never NaN.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import special

from fvsafc.common.errors import ParameterError
from fvsafc.theory.arguments import (
    _as_array,
    _broadcast,
    _nonnegative,
    _positive,
    _require,
    _result,
)
from fvsafc.theory.settling_integral import (
    _fixed_time,
    _lemma1_core,
    _log_newton_root,
    _log_sinc,
    _reaching_q_ge_1,
)

__all__ = ["settling_time", "settling_time_paper", "fixed_time_bound", "crossover_V0",
           "reaching_time", "reaching_betas", "BoundaryLayer", "boundary_layer",
           "boundary_layer_delta", "ErrorBounds",
           "error_bounds", "settling_time_reference"]


def _lemma1_args(V0, beta1, beta2, a, b):
    """Validate Lemma 1's admissible set: beta1, beta2 > 0, a > 1 > b > 0, V0 >= 0."""
    V0 = _nonnegative("V0", V0)
    beta1 = _positive("beta1", beta1)
    beta2 = _positive("beta2", beta2)
    a = _as_array("a", a)
    _require("a", a, a > 1, "be > 1")
    b = _as_array("b", b)
    _require("b", b, (b > 0) & (b < 1), "lie in (0, 1)")
    return V0, beta1, beta2, a, b


#: Points from which :func:`settling_time` uses the compiled kernel of
#: :mod:`fvsafc.theory.settling_kernel`; smaller calls stay in numpy (no compilation to load).
_KERNEL_MIN_SIZE = 4096


# ----------------------------------------------------------------------------- Lemma 1
def settling_time(V0, beta1, beta2, a, b):
    """Exact settling time of ``V' = -beta1 V^a - beta2 V^b``: the corrected Lemma 1 bound.

    ``T(V0) = integral_0^V0 dV/(beta1 V^a + beta2 V^b)
    = V0^(1-b)/(beta2 (1-b)) 2F1(1, q; 1+q; -(beta1/beta2) V0^(a-b))``, ``q = (1-b)/(a-b)``.
    This is what the proof of Lemma 1 (integrating (18) from 0 to t_s) yields; the paper's
    (17)/(20) print the integral from V0 to infinity instead (:func:`settling_time_paper`).

    Parameters
    ----------
    V0 : array_like
        Initial value V(x0) >= 0.
    beta1, beta2 : array_like
        Gains of (16), > 0.
    a, b : array_like
        Exponents of (16) (the paper's omega1, omega2), a > 1 and 0 < b < 1.

    Returns
    -------
    float or ndarray
        T(V0) >= 0 in the broadcast shape of the arguments; T(0) = 0. Relative error
        <= 1e-10 (typically a few 1e-15) over the admissible set.

    Raises
    ------
    ParameterError
        If an argument lies outside the admissible set or is not finite.
    """
    args = _lemma1_args(V0, beta1, beta2, a, b)
    shape, flat = _broadcast(*args)
    if flat[0].size >= _KERNEL_MIN_SIZE:
        # Large arrays: the compiled, parallel kernel (no incomplete Beta function).
        from fvsafc.theory.settling_kernel import settling_time_kernel

        T = settling_time_kernel(*flat)
    else:
        T, _, _ = _lemma1_core(*flat, want_P=False)
    return _result(T.reshape(shape), "settling time")


def settling_time_paper(V0, beta1, beta2, a, b):
    """The paper's settling-time bound (20), verbatim.

    ``P(V0) = V0^(1-a)/(beta1 (a-1)) 2F1(1, p; 1+p; -(beta2/beta1) V0^(b-a))``,
    ``p = (a-1)/(a-b)``. This equals ``integral_V0^inf dV/(beta1 V^a + beta2 V^b)``, the time
    to come down from infinity to V0; it decreases in V0 and is an upper bound of the true
    settling time only for ``V0 <= crossover_V0(...)``.

    Parameters
    ----------
    V0, beta1, beta2, a, b : array_like
        As in :func:`settling_time`.

    Returns
    -------
    float or ndarray
        P(V0) > 0; P(0) = T_inf.
    """
    args = _lemma1_args(V0, beta1, beta2, a, b)
    shape, flat = _broadcast(*args)
    _, P, _ = _lemma1_core(*flat, want_T=False)
    return _result(P.reshape(shape), "paper's bound (20)")


def fixed_time_bound(beta1, beta2, a, b):
    """Fixed-time bound ``T_inf = sup_V0 T(V0) = T(V0) + P(V0)`` of Lemma 1.

    ``T_inf = integral_0^inf dV/(beta1 V^a + beta2 V^b)
    = pi / ((a-b) beta2 sin(pi q)) (beta2/beta1)^q``, ``q = (1-b)/(a-b)``.

    Parameters
    ----------
    beta1, beta2, a, b : array_like
        As in :func:`settling_time`.

    Returns
    -------
    float or ndarray
    """
    _, beta1, beta2, a, b = _lemma1_args(0.0, beta1, beta2, a, b)
    shape, (beta1, beta2, a, b) = _broadcast(beta1, beta2, a, b)
    amb = a - b
    with np.errstate(over="ignore", under="ignore"):
        out = _fixed_time(beta1, beta2, a, b, (1 - b) / amb, (a - 1) / amb)
    return _result(out.reshape(shape), "fixed-time bound")


def crossover_V0(beta1, beta2, a, b):
    """The V0* at which the paper's (20) equals the true settling time: P = T = T_inf / 2.

    For V0 > V0* the paper's bound is smaller than the settling time of the scalar system
    ``V' = -beta1 V^a - beta2 V^b`` (which attains T exactly), so (20) is not an upper bound.
    ``V0* = (X*/(beta1/beta2))^(1/(a-b))`` with ``I(X*/(1+X*); q, 1-q) = 1/2``; the inverse
    incomplete Beta function is polished by Newton steps on T - P.

    Parameters
    ----------
    beta1, beta2, a, b : array_like
        As in :func:`settling_time`.

    Returns
    -------
    float or ndarray
        V0* > 0 (``inf`` or 0 only when it lies beyond the float64 range).
    """
    _, beta1, beta2, a, b = _lemma1_args(0.0, beta1, beta2, a, b)
    shape, (beta1, beta2, a, b) = _broadcast(beta1, beta2, a, b)
    amb = a - b
    q, qc = (1 - b) / amb, (a - 1) / amb
    with np.errstate(divide="ignore", over="ignore", under="ignore", invalid="ignore"):
        t = special.betaincinv(q, qc, 0.5)     # X/(1+X)
        tc = special.betaincinv(qc, q, 0.5)    # 1/(1+X), the same point from the other side
        logX = np.where(t <= 0.5, np.log(t) - np.log1p(-t), np.log1p(-tc) - np.log(tc))
        # Where the median lies below the normal range, use I ~ X^q sinc(q) (resp. its mirror).
        tiny = t < 1e-290
        logX = np.where(tiny, -(math.log(2) + _log_sinc(q, qc)) / q, logX)
        tiny_c = tc < 1e-290
        logX = np.where(tiny_c, (math.log(2) + _log_sinc(qc, q)) / qc, logX)
        logV = (logX - (np.log(beta1) - np.log(beta2))) / amb
        V = np.exp(logV)
        normal = (V > 1e-300) & (V < 1e300)
        for _ in range(3):  # Newton on g = T - P, g' = 2 / (beta1 V^a + beta2 V^b)
            if not normal.any():
                break
            idx = np.flatnonzero(normal)
            Vn = V[idx]
            T, P, _ = _lemma1_core(Vn, beta1[idx], beta2[idx], a[idx], b[idx])
            rate = beta1[idx] * Vn ** a[idx] + beta2[idx] * Vn ** b[idx]
            step = (T - P) * rate / 2
            V[idx] = np.clip(Vn - step, Vn / 2, Vn * 2)
    return _result(V.reshape(shape), "crossover V0*", allow_inf=True)


# ----------------------------------------------------------------------------- reaching law
def _reaching_args(s0, k1, k2, omega1, omega2):
    s0 = _as_array("s0", s0)
    k1 = _positive("k1", k1)
    k2 = _positive("k2", k2)
    omega2 = _as_array("omega2", omega2)
    _require("omega2", omega2, (omega2 > 0) & (omega2 < 1), "lie in (0, 1)")
    omega1 = _as_array("omega1", omega1)
    ok = omega1 > omega2
    if not np.all(ok):
        w1, w2 = np.broadcast_arrays(omega1, omega2)
        bad = np.flatnonzero(~np.broadcast_to(ok, w1.shape))[0]
        raise ParameterError(f"omega1 must be > omega2 = {w2.flat[bad]:g}, "
                             f"got {w1.flat[bad]:g}")
    return s0, k1, k2, omega1, omega2


def reaching_betas(k1, k2, omega1, omega2):
    """Lyapunov gains and exponents (31)-(32) of the reaching law, with V = s^2/2.

    ``s s' = -k1 |s|^(1+omega1) - k2 |s|^(1+omega2) = -beta1 V^a - beta2 V^b`` with
    ``beta1 = 2^((1+omega1)/2) k1``, ``a = (1+omega1)/2``, ``beta2 = 2^((1+omega2)/2) k2``,
    ``b = (1+omega2)/2``.

    Parameters
    ----------
    k1, k2 : array_like
        Reaching gains of (15), > 0.
    omega1, omega2 : array_like
        Exponents of (15), omega1 > omega2, 0 < omega2 < 1.

    Returns
    -------
    tuple
        ``(beta1, beta2, a, b)``, in the argument order of :func:`settling_time`.
    """
    _, k1, k2, omega1, omega2 = _reaching_args(0.0, k1, k2, omega1, omega2)
    a = (1 + omega1) / 2
    b = (1 + omega2) / 2
    with np.errstate(over="ignore"):
        beta1, beta2 = 2.0 ** a * k1, 2.0 ** b * k2
    for name, k, omega, e, beta in (("k1", k1, omega1, a, beta1), ("k2", k2, omega2, b, beta2)):
        if not np.all(np.isfinite(beta)):
            k, omega, e, beta = np.broadcast_arrays(k, omega, e, beta)
            bad = np.flatnonzero(~np.isfinite(beta))[0]
            with np.errstate(over="ignore"):
                power = 2.0 ** e.flat[bad]
            if not np.isfinite(power):
                # 2^a alone overflows: no gain is small enough, the exponent is what is wrong
                # (it was named "k1 must be <= 0", with numpy's overflow warning).
                which = "omega1" if name == "k1" else "omega2"
                raise ParameterError(
                    f"{which} must be < {2 * np.log2(np.finfo(float).max) - 1:.6g} (its "
                    f"2^((1+{which})/2) of (31) finite), got {omega.flat[bad]:g}")
            top = np.finfo(float).max / power
            raise ParameterError(f"{name} must be <= {top:.6g} (its beta = 2^((1+omega)/2) "
                                 f"{name} of (31) finite), got {k.flat[bad]:g}")
    out = (beta1, beta2, a, b)
    return tuple(float(x) if np.ndim(x) == 0 else x for x in out)


def reaching_time(s0, k1, k2, omega1, omega2):
    """Exact reaching time of ``s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2`` from s0 to 0.

    ``t_r = integral_0^|s0| ds/(k1 s^omega1 + k2 s^omega2)
    = |s0|^(1-w2)/(k2 (1-w2)) 2F1(1, q; 1+q; -(k1/k2) |s0|^(w1-w2))``, ``q = (1-w2)/(w1-w2)``,
    the exact value behind the paper's bound (32). It equals
    ``settling_time(s0**2/2, *reaching_betas(k1, k2, omega1, omega2))`` when omega1 > 1.
    For omega1 <= 1 (q >= 1) there is no fixed-time bound, but t_r is still finite.

    Parameters
    ----------
    s0 : array_like
        Initial sliding variable (sign irrelevant).
    k1, k2 : array_like
        Gains, > 0.
    omega1, omega2 : array_like
        Exponents, omega1 > omega2 and 0 < omega2 < 1.

    Returns
    -------
    float or ndarray
    """
    args = _reaching_args(s0, k1, k2, omega1, omega2)
    shape, (s0, k1, k2, w1, w2) = _broadcast(*args)
    S = np.abs(s0)
    out = np.empty_like(S)
    fast = w1 > 1
    if fast.any():
        out[fast], _, _ = _lemma1_core(S[fast], k1[fast], k2[fast], w1[fast], w2[fast],
                                       want_P=False)
    if (~fast).any():
        m = ~fast
        out[m] = _reaching_q_ge_1(S[m], k1[m], k2[m], w1[m], w2[m])
    return _result(out.reshape(shape), "reaching time")


class BoundaryLayer(NamedTuple):
    """Boundary layers (33)-(34) of the reaching phase.

    Attributes
    ----------
    delta1 : float or ndarray
        ``(D/k1)^(1/omega1)``, (33).
    delta2 : float or ndarray
        ``(D/k2)^(1/omega2)``, (34).
    delta : float or ndarray
        ``min(delta1, delta2)``: s s' < 0 outside |s| <= delta (where e' != 0).
    delta_sharp : float or ndarray
        Root r* of ``k1 r^omega1 + k2 r^omega2 = D``; s s' < 0 already for |s| > r*, and
        r* <= delta.
    """

    delta1: float | np.ndarray
    delta2: float | np.ndarray
    delta: float | np.ndarray
    delta_sharp: float | np.ndarray


def _layer_widths(D, k1, k2, w1, w2) -> tuple[np.ndarray, np.ndarray]:
    """(33) and (34), ``(D/k1)^(1/omega1)`` and ``(D/k2)^(1/omega2)``, on checked arrays of
    one shape: the one definition :func:`boundary_layer` and :func:`boundary_layer_delta`
    evaluate."""
    return (D / k1) ** (1 / w1), (D / k2) ** (1 / w2)


def boundary_layer(D, k1, k2, omega1, omega2, *, sharp: bool = True):
    """Boundary layers (33)-(34) for a bound |Delta| <= D of the estimation error.

    With closed loop (22), ``s s' = -N |s| (k1 |s|^omega1 + k2 |s|^omega2 - sgn(s) Delta)``,
    N = mu2 sigma2 |e'|^(mu2-1) >= 0, so s s' < 0 wherever N > 0 and
    ``k1 |s|^omega1 + k2 |s|^omega2 > D``.

    Parameters
    ----------
    D : array_like
        Bound of |Delta| = |f + g + d - fhat - ghat|, >= 0.
    k1, k2 : array_like
        Reaching gains, > 0.
    omega1, omega2 : array_like
        Reaching exponents, > 0.
    sharp : bool
        Also solve for ``delta_sharp`` (a Newton iteration per element); without it
        ``delta_sharp`` is None, for callers that need (33)-(34) alone on many D.

    Returns
    -------
    BoundaryLayer
    """
    D = _nonnegative("D", D)
    k1 = _positive("k1", k1)
    k2 = _positive("k2", k2)
    omega1 = _positive("omega1", omega1)
    omega2 = _positive("omega2", omega2)
    shape, (D, k1, k2, w1, w2) = _broadcast(D, k1, k2, omega1, omega2)
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        d1, d2 = _layer_widths(D, k1, k2, w1, w2)
        delta = np.minimum(d1, d2)
        root = np.zeros_like(D)
        m = (D > 0) & (delta > 0) & np.isfinite(delta)
        if sharp and m.any():
            root[m] = _log_newton_root(k1[m], w1[m], k2[m], w2[m], D[m], delta[m])
        root = np.where(np.isfinite(delta) & ~m, delta, root)
    out = [_result(x.reshape(shape), name) for x, name in
           ((d1, "delta1"), (d2, "delta2"), (delta, "delta"))]
    return BoundaryLayer(*out, _result(root.reshape(shape), "delta_sharp") if sharp else None)


def boundary_layer_delta(D, k1, k2, omega1, omega2) -> np.ndarray:
    """``boundary_layer(D, k1, k2, omega1, omega2, sharp=False).delta`` of a 1-D array ``D``.

    The layer of the reaching time of every simulated run
    (:func:`fvsafc.simulation.metrics.reaching_layer`). For a float64 array ``D`` of finite
    values >= 0 and Python floats ``k1, k2, omega1, omega2``, finite and > 0, it performs the
    elementwise operations of :func:`boundary_layer` without its argument checks, which took
    nine tenths of a call. Any other input, and a layer :func:`boundary_layer` would refuse
    (one that overflows), goes to :func:`boundary_layer` itself: the same input gives the same
    bits or the same error.

    Parameters
    ----------
    D : ndarray, shape (n,)
        Bounds of |Delta|, >= 0.
    k1, k2 : float
        Reaching gains, > 0.
    omega1, omega2 : float
        Reaching exponents, > 0.

    Returns
    -------
    ndarray, shape (n,)
        ``min((D/k1)^(1/omega1), (D/k2)^(1/omega2))``, (33)-(34).
    """
    if (isinstance(D, np.ndarray) and D.dtype == np.float64 and D.ndim == 1 and D.size
            and all(type(g) is float and 0.0 < g < math.inf for g in (k1, k2, omega1, omega2))
            and np.minimum.reduce(D) >= 0.0):   # also False for a NaN
        with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
            # boundary_layer's own operations, on gains of the shape of D as there (numpy
            # takes some powers by other routes for a scalar exponent).
            d1, d2 = _layer_widths(D, *(np.full(D.shape, g) for g in (k1, k2, omega1, omega2)))
            # Both finite (they are >= 0; an infinite D gives inf): else boundary_layer's error.
            if np.maximum.reduce(d1 + d2) < math.inf:
                return np.minimum(d1, d2)
    return np.asarray(boundary_layer(D, k1, k2, omega1, omega2, sharp=False).delta, float)


class ErrorBounds(NamedTuple):
    """Ultimate bounds (36)-(37) on the tracking error inside the layer |s| <= delta.

    Attributes
    ----------
    e : float or ndarray
        ``(delta/sigma1)^(1/mu1)``, (36).
    edot : float or ndarray
        ``((2 delta + e)/sigma2)^(1/mu2)``, (37).
    e_sharp : float or ndarray
        Root of ``r + sigma1 r^mu1 = delta``: <= min(delta, e).
    edot_sharp : float or ndarray
        (37) with ``e_sharp`` in place of ``(delta/sigma1)^(1/mu1)``.
    edot_tight : float or ndarray
        ``(2 delta/sigma2)^(1/mu2)``: on |e| <= e_sharp, ``|e| + sigma1 |e|^mu1 <= delta``, so
        ``sigma2 |e'|^mu2 <= |s| + |e| + sigma1 |e|^mu1 <= 2 delta``.
    """

    e: float | np.ndarray
    edot: float | np.ndarray
    e_sharp: float | np.ndarray
    edot_sharp: float | np.ndarray
    edot_tight: float | np.ndarray


def error_bounds(delta, sigma1, sigma2, mu1, mu2):
    """Tracking-error bounds (36)-(37) inside the boundary layer |s| <= delta.

    On |s| <= delta, surface (2) gives ``sigma2 sig(e')^mu2 = s - e - sigma1 sig(e)^mu1``, so
    e e' < 0 while ``|e| + sigma1 |e|^mu1 > delta``: e enters ``|e| <= e_sharp`` (36 sharpened),
    and then ``|e'|`` obeys (37).

    Parameters
    ----------
    delta : array_like
        Layer half-width, >= 0 (from :func:`boundary_layer`).
    sigma1, sigma2 : array_like
        Surface gains of (2), > 0.
    mu1, mu2 : array_like
        Surface exponents of (2), > 0.

    Returns
    -------
    ErrorBounds
    """
    delta = _nonnegative("delta", delta)
    sigma1 = _positive("sigma1", sigma1)
    sigma2 = _positive("sigma2", sigma2)
    mu1 = _positive("mu1", mu1)
    mu2 = _positive("mu2", mu2)
    shape, (delta, s1, s2, m1, m2) = _broadcast(delta, sigma1, sigma2, mu1, mu2)
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        e36 = (delta / s1) ** (1 / m1)
        e37 = ((2 * delta + e36) / s2) ** (1 / m2)
        hi = np.minimum(delta, e36)
        sharp = np.zeros_like(delta)
        m = (delta > 0) & (hi > 0) & np.isfinite(hi)
        if m.any():
            sharp[m] = _log_newton_root(np.ones(m.sum()), np.ones(m.sum()), s1[m], m1[m],
                                        delta[m], hi[m])
        sharp = np.where(np.isfinite(hi) & ~m, hi, sharp)
        edot_sharp = ((2 * delta + sharp) / s2) ** (1 / m2)
        tight = (2 * delta / s2) ** (1 / m2)
    out = [_result(x.reshape(shape), name) for x, name in
           ((e36, "e bound (36)"), (e37, "e' bound (37)"), (sharp, "e_sharp"),
            (edot_sharp, "edot_sharp"), (tight, "edot_tight"))]
    return ErrorBounds(*out)


# ----------------------------------------------------------------------------- reference
def settling_time_reference(V0, beta1, beta2, a, b, *, which="T", dps=30):
    """Slow reference for T, P or T_inf by mpmath quadrature at ``dps`` digits (scalars only).

    The integrals are taken in variables that remove the endpoint singularity:
    ``T = 1/((1-b) beta2) int_0^(V0^(1-b)) dy/(1 + c y^(1/q))`` (V = y^(1/(1-b)), c =
    beta1/beta2) and ``P = 1/((a-1) beta1) int_0^(V0^(1-a)) dw/(1 + w^(1/p)/c)``
    (V = w^(-1/(a-1))), with breakpoints at the balance point and every second decade of
    ``c y^(1/q)``. T_inf is taken as T + P at the balance point (not from the closed form).

    Parameters
    ----------
    V0, beta1, beta2, a, b : float
        As in :func:`settling_time` (V0 is ignored for ``which="Tinf"``).
    which : {"T", "P", "Tinf"}
    dps : int
        Working precision in decimal digits.

    Returns
    -------
    mpmath.mpf
    """
    import mpmath as mp

    with mp.workdps(dps):
        V0, beta1, beta2, a, b = (mp.mpf(float(x)) for x in (V0, beta1, beta2, a, b))
        c = beta1 / beta2
        q = (1 - b) / (a - b)
        p = (a - 1) / (a - b)

        def half(Y, coef, expo):
            # int_0^Y dy / (1 + coef y^expo), breakpoints where coef y^expo = 10^-2, 1, 10^2..
            if Y == 0:
                return mp.mpf(0)
            yc = coef ** (-1 / expo)
            pts = [mp.mpf(0)]
            for k in range(-2, 400, 2):
                y = yc * mp.mpf(10) ** (mp.mpf(k) / expo)
                if y >= Y:
                    break
                if y > pts[-1]:
                    pts.append(y)
            pts.append(Y)
            return mp.quad(lambda y: 1 / (1 + coef * y ** expo), pts)

        def T_of(V):
            return half(V ** (1 - b), c, 1 / q) / ((1 - b) * beta2)

        def P_of(V):
            return half(V ** (1 - a) if V > 0 else mp.inf, 1 / c, 1 / p) / ((a - 1) * beta1)

        if which == "T":
            return T_of(V0)
        if which == "P":
            return P_of(V0)
        if which == "Tinf":
            # T + P at the balance point beta1 V^a = beta2 V^b (independent of the closed form).
            Vc = c ** (-1 / (a - b))
            return T_of(Vc) + P_of(Vc)
        raise ValueError(f"which must be 'T', 'P' or 'Tinf', got {which!r}")

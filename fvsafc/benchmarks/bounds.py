"""Benchmark of :func:`fvsafc.theory.bounds.settling_time`: throughput on large arrays and accuracy.

``bench_bounds()`` returns evaluations per second (best of ``repeat`` runs over ``n`` random
admissible points: a in (1, 3], b in (0, 1), gains 1e-3..1e3, |z| = 1e-12..1e12, some exponents
within 1e-9 of the hypergeometric integers) and the largest relative error against 30-digit
mpmath quadrature on a small random sample. ``python -m fvsafc.benchmarks.bounds`` prints them.
"""

from __future__ import annotations

import math
import time

import numpy as np

from fvsafc.theory import bounds

__all__ = ["bench_bounds", "sample_arguments"]


def sample_arguments(n: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """``(V0, beta1, beta2, a, b)`` arrays of n admissible points with |z| in 1e-12..1e12.

    ``z = -(beta1/beta2) V0^(a-b)`` is the argument of the hypergeometric function of
    Lemma 1, log-uniform in magnitude (``V0`` is clipped to ``exp(+-600)`` where ``a - b`` is
    tiny). About one point in twenty has ``a`` within 1e-10..1e-8 of 1 (q near 1), another
    one in twenty ``b`` as near 1 (q near 0); otherwise ``a - 1`` is log-uniform on (1e-3, 2) and
    ``b`` uniform on (0.01, 0.99). The gains are log-uniform on (1e-3, 1e3).

    Parameters
    ----------
    n : int
        Number of points.
    seed : int, optional
        Seed of ``numpy.random.default_rng``; 0 by default.

    Returns
    -------
    V0, beta1, beta2, a, b : ndarray, shape (n,)
        Arguments of :func:`fvsafc.theory.bounds.settling_time` (16)-(20): a > 1 > b > 0,
        gains > 0.
    """
    rng = np.random.default_rng(seed)
    a = 1 + 10.0 ** rng.uniform(-3, np.log10(2), n)
    b = rng.uniform(0.01, 0.99, n)
    near = rng.uniform(size=n)
    a = np.where(near < 0.05, 1 + 10.0 ** rng.uniform(-10, -8, n), a)       # q near 1
    b = np.where((near >= 0.05) & (near < 0.1), 1 - 10.0 ** rng.uniform(-10, -8, n), b)  # q near 0
    beta1 = 10.0 ** rng.uniform(-3, 3, n)
    beta2 = 10.0 ** rng.uniform(-3, 3, n)
    logz = rng.uniform(-12, 12, n) * math.log(10)
    logV = (logz - np.log(beta1 / beta2)) / (a - b)
    logV = np.clip(logV, -600, 600)  # keep V0 representable where a - b is tiny
    return np.exp(logV), beta1, beta2, a, b


def bench_bounds(n: int = 100_000, repeat: int = 5, *, accuracy_sample: int = 40,
                 seed: int = 0) -> dict:
    """Throughput and accuracy of :func:`fvsafc.theory.bounds.settling_time`.

    Parameters
    ----------
    n : int
        Points per call.
    repeat : int
        Timed calls; the best is reported.
    accuracy_sample : int
        Points compared with :func:`fvsafc.theory.bounds.settling_time_reference` (30 digits).
    seed : int, optional
        Seed of :func:`sample_arguments`; ``seed + 1`` picks the accuracy sample. 0 by default.

    Returns
    -------
    dict
        ``evals_per_s``, ``n``, ``repeat``, ``seconds_best``, ``max_rel_err_vs_mpmath``,
        ``accuracy_sample``.
    """
    V0, beta1, beta2, a, b = sample_arguments(n, seed)
    bounds.settling_time(V0[:100], beta1[:100], beta2[:100], a[:100], b[:100])  # warm-up
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        T = bounds.settling_time(V0, beta1, beta2, a, b)
        best = min(best, time.perf_counter() - start)
    idx = np.random.default_rng(seed + 1).choice(n, size=min(accuracy_sample, n), replace=False)
    worst = 0.0
    for i in idx:
        ref = bounds.settling_time_reference(V0[i], beta1[i], beta2[i], a[i], b[i])
        if ref > 0:
            worst = max(worst, float(abs((T[i] - ref) / ref)))
    return {"evals_per_s": n / best, "n": int(n), "repeat": int(repeat), "seconds_best": best,
            "max_rel_err_vs_mpmath": worst, "accuracy_sample": int(len(idx))}


def main() -> int:
    res = bench_bounds()
    print(f"settling_time: {res['evals_per_s']:.3g} evaluations/s "
          f"(best of {res['repeat']} calls on {res['n']} points, "
          f"{res['seconds_best'] * 1e3:.1f} ms)")
    print(f"max relative error vs 30-digit mpmath quadrature: {res['max_rel_err_vs_mpmath']:.2e} "
          f"({res['accuracy_sample']} random points)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The compiled settling-time kernel against 30-digit quadrature and the vectorised version.

Points are placed on each side of every branch boundary of the kernel (L = log 1e-2, L = 0,
X far above and below 1) and at the edges of the admissible set (a or b within 1e-9 of 1), where
a wrong Pfaff parameter, a swapped q/(1 - q) or a lost factor 1/X would show at once.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fvsafc.benchmarks.bounds import sample_arguments
from fvsafc.theory import bounds
from fvsafc.theory.settling_integral import _lemma1_core
from fvsafc.theory.settling_kernel import settling_time_kernel


def _point(L: float, beta1: float, beta2: float, a: float, b: float) -> tuple[float, ...]:
    # V0 with log((beta1/beta2) V0^(a-b)) = L.
    V0 = math.exp((L - math.log(beta1 / beta2)) / (a - b))
    return V0, beta1, beta2, a, b


EDGES = [
    (0.7, 2.0, 1.5, 0.5), (3.0, 0.2, 1.0 + 1e-9, 0.4), (0.5, 5.0, 2.5, 1.0 - 1e-9),
    (40.0, 0.01, 1.3, 0.05), (1e-3, 1e3, 2.9, 0.95),
]
LOGS = [-30.0, math.log(1e-2) - 1e-9, math.log(1e-2) + 1e-9, -0.5, -1e-12, 1e-12, 0.5, 2.0,
        30.0]


@pytest.mark.parametrize("gains", EDGES)
def test_kernel_matches_quadrature_across_its_branches(gains):
    pts = np.array([_point(L, *gains) for L in LOGS]).T
    got = settling_time_kernel(*pts)
    for j in range(pts.shape[1]):
        ref = bounds.settling_time_reference(*pts[:, j])
        assert abs(got[j] - ref) <= 1e-13 * ref, (LOGS[j], got[j], ref)


def test_kernel_agrees_with_the_vectorised_core_and_settling_time_uses_it():
    args = sample_arguments(20_000, seed=3)
    fast = settling_time_kernel(*args)
    slow, _, _ = _lemma1_core(*args, want_P=False)
    # The vectorised core loses up to ~1e-12 to the Beta complement's cancellation.
    np.testing.assert_allclose(fast, slow, rtol=2e-12, atol=0)
    assert np.array_equal(bounds.settling_time(*args), fast)
    # Below the size threshold the vectorised path answers; the two agree.
    np.testing.assert_allclose(bounds.settling_time(*(x[:100] for x in args)), fast[:100],
                               rtol=2e-12, atol=0)


def test_kernel_zero_and_extremes():
    V0 = np.array([0.0, 1e-300, 1e300])
    one = np.ones(3)
    got = settling_time_kernel(V0, one, one, 2.0 * one, 0.5 * one)
    assert got[0] == 0.0 and 0.0 < got[1] < 1e-100
    # From V0 -> inf the time tends to the fixed-time bound T_inf = pi/((a-b) beta2 sin(pi q)).
    q = 0.5 / 1.5
    assert math.isclose(got[2], math.pi / (1.5 * math.sin(math.pi * q)), rel_tol=1e-13)

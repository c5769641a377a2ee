"""A feasible point ranks before every point over budget, whatever the size of J.

``[tuning] weights = [1e8, 1e8]`` (or a loop in a small unit, or a weight 1/RMS_i of a loop
FVSAFC tracks almost exactly) made the J of a feasible run larger than the 1e6 (1 + excess) of
a run over budget: the search kept gains over the max |u| budget, and scaling every weight by
one factor changed the tuned gains.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fvsafc.studies.tuning_search import (
    FAILED,
    OVER_BUDGET,
    SearchAxis,
    SearchSettings,
    below,
    penalised_objective,
    search,
)


def _evaluate(coords):
    # RMS falls with the gain K, max|u| = K; the budget (30) is the active constraint.
    k = coords["K"]
    return np.array([1.0 / k, 2.0 / k]), np.array([k, k])


@pytest.mark.parametrize("scale", [1e7, 1e8, 1e300])
def test_scaled_weights_keep_the_feasible_optimum(scale):
    space = (SearchAxis("K", 1.0, 100.0, True),)
    settings = SearchSettings(sobol_log2=3, polish_evaluations=20)
    plain = search(_evaluate, space, (30.0, 30.0), settings, weights=(1.0, 1.0))
    scaled = search(_evaluate, space, (30.0, 30.0), settings, weights=(scale, scale))
    assert plain.feasible and scaled.feasible
    assert scaled.coords == plain.coords and scaled.coords["K"] <= 30.0


def test_a_large_feasible_j_stays_below_every_excess():
    budget = (1.0, 1.0)
    big, ok = penalised_objective((np.array([1.0, 1.0]), np.array([1.0, 1.0])), budget,
                                  (1e9, 1e300))
    over, ok_over = penalised_objective((np.array([0.0, 0.0]), np.array([1.01, 1.0])), budget)
    huge_over, _ = penalised_objective((np.array([0.0, 0.0]), np.array([1e300, 1.0])), budget)
    assert ok and not ok_over and big < OVER_BUDGET <= over < huge_over < FAILED


def test_the_compression_is_the_identity_below_its_knee_and_monotone_beyond():
    assert below(0.25, OVER_BUDGET) == 0.25 and below(1e5, OVER_BUDGET) == 1e5
    values = [1e5 + 1, 1e6, 1e8, 1e12, 1e300, math.inf]
    squashed = [below(v, OVER_BUDGET) for v in values]
    assert squashed == sorted(squashed) and len(set(squashed[:-1])) == len(squashed) - 1
    assert max(squashed) < OVER_BUDGET

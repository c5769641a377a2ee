"""Parameter objects reject values outside the paper's admissible set, naming the constraint."""

from __future__ import annotations

import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.control.params import AdaptiveLawParams, FVSAFCParams, ReachingLawParams, SurfaceParams


@pytest.mark.parametrize("kwargs, message", [
    ({"mu2": 2.3}, r"mu2 must lie in \(1, 2\), got 2.3"),
    ({"mu2": 1.0}, r"mu2 must lie in \(1, 2\), got 1"),
    ({"mu1": 1.05}, r"mu1 must be > mu2 = 1.1, got 1.05"),
    ({"sigma1": 0.0}, r"sigma1 must be > 0, got 0"),
    ({"sigma2": float("nan")}, r"sigma2 must be finite, got nan"),
])
def test_surface_constraints(kwargs, message):
    base = {"sigma1": 0.5, "sigma2": 0.01, "mu1": 1.2, "mu2": 1.1}
    with pytest.raises(ParameterError, match=message):
        SurfaceParams(**{**base, **kwargs})


@pytest.mark.parametrize("kwargs, message", [
    ({"omega1": 3.0}, r"omega1 must lie in \(1, 3\), got 3"),
    ({"omega2": 1.2}, r"omega2 must lie in \(0, 1\), got 1.2"),
    ({"k1": -1}, r"k1 must be > 0, got -1"),
    ({"k2": "a"}, r"k2 must be a real number, got str 'a'"),
])
def test_reaching_constraints(kwargs, message):
    base = {"k1": 170, "k2": 60, "omega1": 1.1, "omega2": 0.3}
    with pytest.raises(ParameterError, match=message):
        ReachingLawParams(**{**base, **kwargs})


@pytest.mark.parametrize("kwargs, message", [
    ({"alpha1": 2}, "alpha1 must be an odd positive integer, got 2"),
    ({"alpha1": 5, "alpha2": 3}, "alpha2 must be > alpha1 = 5, got 3"),
    ({"alpha2": 4.5}, "alpha2 must be an odd positive integer, got 4.5"),
    ({"lambda1": 0}, "lambda1 must be > 0, got 0"),
])
def test_adaptive_constraints(kwargs, message):
    base = {"lambda1": 0.05, "lambda2": 0.05}
    with pytest.raises(ParameterError, match=message):
        AdaptiveLawParams(**{**base, **kwargs})


def test_valid_values_round_trip():
    p = FVSAFCParams.from_flat(sigma1=0.5, sigma2=0.01, mu1=1.2, mu2=1.1, k1=170, k2=60,
                               omega1=1.1, omega2=0.3, lambda1=0.05, lambda2=0.05)
    assert p.adaptive.ratio == pytest.approx(0.6)
    assert SurfaceParams.from_dict(p.surface.as_dict()) == p.surface
    with pytest.raises(ParameterError, match="unknown SurfaceParams key"):
        SurfaceParams.from_dict({**p.surface.as_dict(), "mu3": 1.0})

"""Validated parameter objects for the surface, the reaching law and the adaptive law.

Each object checks the paper's admissible set on construction and raises
:class:`ParameterError` naming the violated constraint and the offending value, e.g.
``mu2 must lie in (1, 2), got 2.3``. The constraints are those of surface (2)-(4),
control law (15) and adaptive law (14); ``docs/equations.md`` lists them with the paper's
numbers and ``docs/errata.md`` why mu1, mu2 are real numbers here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from fvsafc.common.checks import real_number
from fvsafc.common.errors import ParameterError

__all__ = ["SurfaceParams", "ReachingLawParams", "AdaptiveLawParams", "FVSAFCParams"]


def _finite(name: str, value: float) -> float:
    v = real_number(name, value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v}")
    return v


def _positive(name: str, value: float) -> float:
    v = _finite(name, value)
    if not v > 0:
        raise ParameterError(f"{name} must be > 0, got {v:g}")
    return v


def _open_interval(name: str, value: float, lo: float, hi: float) -> float:
    v = _finite(name, value)
    if not lo < v < hi:
        raise ParameterError(f"{name} must lie in ({lo:g}, {hi:g}), got {v:g}")
    return v


class _Params:
    """Shared conveniences: dict round trip and a compact repr."""

    def as_dict(self) -> dict[str, float]:
        """The fields by name.

        Returns
        -------
        dict of str to float
            Field name to value, in declaration order; :meth:`from_dict` inverts it.
        """
        return asdict(self)  # type: ignore[call-overload]

    @classmethod
    def from_dict(cls, data: dict[str, float]):
        """Build from a mapping of field names to values, validated as on construction.

        Parameters
        ----------
        data : dict of str to float
            Field name to value; fields with defaults may be left out.

        Returns
        -------
        SurfaceParams, ReachingLawParams or AdaptiveLawParams
            An instance of the class it is called on.

        Raises
        ------
        ParameterError
            On an unknown key, or a value outside the admissible set.
        """
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = set(data) - names
        if unknown:
            raise ParameterError(
                f"unknown {cls.__name__} key(s) {sorted(unknown)}; expected {sorted(names)}"
            )
        return cls(**data)


@dataclass(frozen=True)
class SurfaceParams(_Params):
    """Nonsingular fast terminal sliding surface (2).

    ``s = e + sigma1 sig(e)^mu1 + sigma2 sig(e')^mu2`` with sigma1, sigma2 > 0,
    1 < mu2 < 2 and mu1 > mu2. The paper calls mu1, mu2 "positive integers"; no
    integer lies strictly between 1 and 2, so they are real numbers here (erratum).
    """

    sigma1: float
    sigma2: float
    mu1: float
    mu2: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma1", _positive("sigma1", self.sigma1))
        object.__setattr__(self, "sigma2", _positive("sigma2", self.sigma2))
        object.__setattr__(self, "mu2", _open_interval("mu2", self.mu2, 1.0, 2.0))
        mu1 = _finite("mu1", self.mu1)
        if not mu1 > self.mu2:
            raise ParameterError(f"mu1 must be > mu2 = {self.mu2:g}, got {mu1:g}")
        object.__setattr__(self, "mu1", mu1)


@dataclass(frozen=True)
class ReachingLawParams(_Params):
    """Two-power reaching law of control law (15): ``k1 sig(s)^omega1 + k2 sig(s)^omega2``.

    k1, k2 > 0, 1 < omega1 < 3 and 0 < omega2 < 1.
    """

    k1: float
    k2: float
    omega1: float
    omega2: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "k1", _positive("k1", self.k1))
        object.__setattr__(self, "k2", _positive("k2", self.k2))
        object.__setattr__(self, "omega1", _open_interval("omega1", self.omega1, 1.0, 3.0))
        object.__setattr__(self, "omega2", _open_interval("omega2", self.omega2, 0.0, 1.0))


@dataclass(frozen=True)
class AdaptiveLawParams(_Params):
    """Terminal adaptive law (14).

    ``v' = -lambda1 eps Phi - lambda2 sig(eps)^(alpha1/alpha2) Phi`` with lambda1,
    lambda2 > 0 and alpha2 > alpha1 > 0 odd integers. The paper gives no alpha for its
    examples; the default 3/5 is ours.
    """

    lambda1: float
    lambda2: float
    alpha1: int = 3
    alpha2: int = 5

    def __post_init__(self) -> None:
        object.__setattr__(self, "lambda1", _positive("lambda1", self.lambda1))
        object.__setattr__(self, "lambda2", _positive("lambda2", self.lambda2))
        for name in ("alpha1", "alpha2"):
            value = getattr(self, name)
            if (isinstance(value, (bool, np.bool_, str, bytes))
                    or not _finite(name, value).is_integer()):
                raise ParameterError(f"{name} must be an odd positive integer, got {value!r}")
            iv = int(value)
            if iv <= 0 or iv % 2 == 0:
                raise ParameterError(f"{name} must be an odd positive integer, got {iv}")
            object.__setattr__(self, name, iv)
        if not self.alpha2 > self.alpha1:
            raise ParameterError(
                f"alpha2 must be > alpha1 = {self.alpha1}, got {self.alpha2}"
            )

    @property
    def ratio(self) -> float:
        """The exponent alpha1/alpha2 in (0, 1)."""
        return self.alpha1 / self.alpha2


#: The gains of :meth:`FVSAFCParams.from_flat`, in the paper's order.
FLAT_GAINS = ("sigma1", "sigma2", "mu1", "mu2", "k1", "k2", "omega1", "omega2", "lambda1",
              "lambda2", "alpha1", "alpha2")
_DEFAULTS = {"alpha1": 3, "alpha2": 5}


@dataclass(frozen=True)
class FVSAFCParams:
    """All gains of one FVSAFC loop: surface (2), reaching law (15), adaptive law (14)."""

    surface: SurfaceParams
    reaching: ReachingLawParams
    adaptive: AdaptiveLawParams

    def __post_init__(self) -> None:
        for name, kind in (("surface", SurfaceParams), ("reaching", ReachingLawParams),
                           ("adaptive", AdaptiveLawParams)):
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise ParameterError(f"{name} must be a {kind.__name__} (or build all three "
                                     f"with FVSAFCParams.from_flat), got "
                                     f"{type(value).__name__} {value!r}")

    @classmethod
    def from_flat(cls, **gains: float) -> FVSAFCParams:
        """Build from the flat list of gains in which the paper states them.

        Parameters
        ----------
        **gains : float
            The gains of :data:`FLAT_GAINS` by name, each required except the alphas:

            - ``sigma1, sigma2``: surface gains of (2), > 0;
            - ``mu1, mu2``: surface exponents of (2), 1 < mu2 < 2 and mu1 > mu2;
            - ``k1, k2``: reaching gains of control law (15), > 0;
            - ``omega1, omega2``: reaching exponents of (15), 1 < omega1 < 3, 0 < omega2 < 1;
            - ``lambda1, lambda2``: adaptation gains of (14), > 0;
            - ``alpha1, alpha2``: odd positive integers with alpha2 > alpha1, the exponent
              alpha1/alpha2 of (14); 3 and 5 by default (the paper gives none).

        Returns
        -------
        FVSAFCParams
            The three validated parameter objects.

        Raises
        ------
        ParameterError
            If a gain is unknown, missing, or outside its admissible set.
        """
        unknown = [name for name in gains if name not in FLAT_GAINS]
        if unknown:
            raise ParameterError(f"unknown gain {unknown[0]!r}; the gains are "
                                 f"{', '.join(FLAT_GAINS)}")
        missing = [name for name in FLAT_GAINS if name not in gains and name not in _DEFAULTS]
        if missing:
            raise ParameterError(f"missing gain(s) {', '.join(missing)}")
        g = {**_DEFAULTS, **gains}
        return cls(
            SurfaceParams(g["sigma1"], g["sigma2"], g["mu1"], g["mu2"]),
            ReachingLawParams(g["k1"], g["k2"], g["omega1"], g["omega2"]),
            AdaptiveLawParams(g["lambda1"], g["lambda2"], g["alpha1"], g["alpha2"]),
        )

    def as_dict(self) -> dict[str, float]:
        """The flat gains by name, as :meth:`from_flat` takes them.

        Returns
        -------
        dict of str to float
            ``sigma1, sigma2, mu1, mu2``, then ``k1, k2, omega1, omega2``, then ``lambda1,
            lambda2, alpha1, alpha2`` (the alphas as ints).
        """
        return {**self.surface.as_dict(), **self.reaching.as_dict(), **self.adaptive.as_dict()}

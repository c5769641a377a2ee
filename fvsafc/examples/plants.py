"""The plants of the paper's simulation examples (Section 3).

Example 1, (39)-(40): two coupled second-order loops with time-varying delay
``tau(t) = 0.7 cos t + 2``; variants ``nominal`` (Fig. 2), ``varying`` (every plant coefficient
varied +-50 % by 1 Hz Butterworth-filtered uniform noise; Fig. 3) and ``step`` (``varying`` plus
a sudden step disturbance; Fig. 4). The paper gives neither the size nor the time of the step:
we use ``+2`` on both loops at ``t = 5 s`` (:data:`STEP_DISTURBANCE`).

Example 2, (43)-(44): two inverted pendulums on carts joined by a moving spring (ref. [19]),
delays 0.3 s and 0.2 s, uniform U[0, 0.5] disturbance noise after t = 3 s. The spring constant
``k`` is not given in the paper; the default ``k = 1 N/m`` (:data:`DEFAULT_SPRING_K`) is a mild
coupling, and reports show how the results move with it.

References, fuzzy bases and gains of the examples are in :mod:`fvsafc.examples.registry`.
"""

from __future__ import annotations

import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import CoefficientVariation, DisturbanceNoise, Plant, delayed, state, t

__all__ = ["example1", "example2", "VARIANTS", "STEP_DISTURBANCE", "DEFAULT_SPRING_K"]

#: Scenarios of Example 1 (Figs. 2-4).
VARIANTS = ("nominal", "varying", "step")
#: Step disturbance of the ``step`` variant: (time in s, size per loop). Not in the paper.
STEP_DISTURBANCE = (5.0, (2.0, 2.0))
#: Spring constant of Example 2 (N/m). Not in the paper.
DEFAULT_SPRING_K = 1.0

_x1, _x1d, _x2, _x2d = state(2)
_x1t, _x1dt, _x2t, _x2dt = delayed(2)


def example1(variant: str = "nominal") -> Plant:
    """Example 1 plant (39)-(40), ``x(0) = [0.2, 0.5, 0.6, 0.4]``, disturbance (40).

    Parameters
    ----------
    variant : {"nominal", "varying", "step"}
        Fig. 2 (nominal), Fig. 3 (coefficients varied +-50 %), Fig. 4 (varied plus the step
        :data:`STEP_DISTURBANCE`).

    Returns
    -------
    Plant
        Named ``example1-<variant>``.
    """
    if variant not in VARIANTS:
        raise ParameterError(f"variant must be one of {VARIANTS}, got {variant!r}")
    a1, a2, b1, b2, b3, b4, b5, b6 = sp.symbols("a1 a2 b1 b2 b3 b4 b5 b6", real=True)
    f = (a1 * sp.sin(_x1) * _x2d, -a2 * sp.sin(_x2) * _x1d)
    g11 = b1 * _x1dt * sp.sin(_x1t) + b2
    g12 = b3 * sp.sin(_x1t) * (_x1dt + _x2dt)
    g21 = -b4 * sp.sin(_x2t) * _x1t
    g22 = b5 * sp.cos(_x2t) - b6
    g = (g11 * _x1dt + g12 * _x2dt, g21 * _x1dt + g22 * _x2dt)
    d = [sp.Rational(1, 2) * sp.sin(2 * t) * sp.exp(-t / 2),
         sp.Rational(1, 2) * sp.cos(2 * t) * sp.exp(-sp.Rational(3, 10) * t)]
    if variant == "step":
        t_step, sizes = STEP_DISTURBANCE
        d = [di + sp.Piecewise((size, t >= t_step), (0, True)) for di, size in zip(d, sizes)]
    tau = sp.Rational(7, 10) * sp.cos(t) + 2
    coefficients = {"a1": 0.5, "a2": 0.3, "b1": 0.4, "b2": 3.0, "b3": 0.1, "b4": 0.4,
                    "b5": 5.0, "b6": 2.0}
    return Plant(
        name=f"example1-{variant}", f=f, g=g, tau=(tau, tau), d=tuple(d),
        x0=(0.2, 0.5, 0.6, 0.4), coefficients=coefficients,
        variation=CoefficientVariation(0.5, 1.0) if variant != "nominal" else None,
        description=f"Example 1 (39)-(42), {variant}: two coupled loops, tau = 0.7 cos t + 2",
        units=("rad", "rad"))


def example2(spring_k: float = DEFAULT_SPRING_K) -> Plant:
    """Example 2 plant (43)-(44): two inverted pendulums on carts with a moving spring.

    Parameters
    ----------
    spring_k : float
        Spring constant ``k`` (N/m), >= 0; not given in the paper.

    Returns
    -------
    Plant
        Named ``example2-k<spring_k>``, with the disturbance noise U[0, 0.5] after 3 s.
    """
    if not spring_k >= 0:
        raise ParameterError(f"spring_k must be >= 0, got {spring_k}")
    G, m, M, L, k = sp.symbols("G m M L k", real=True)
    c = m / (m + M)
    a = sp.sin(5 * t)
    z1, z2 = sp.sin(2 * t), sp.sin(3 * t) + 2
    spring = k * (a - c * L) / (c * m * L ** 2)
    f = (G / (c * L) * _x1 - m / M * _x1d ** 2 * sp.sin(_x1) + spring * (a * (_x2 - _x1) + z2 - z1),
         G / (c * L) * _x2 - m / M * _x2d ** 2 * sp.sin(_x2) + spring * (a * (_x1 - _x2) + z1 - z2))
    g = (sp.sin(t) * _x1t, sp.cos(t) * _x2t)
    return Plant(
        name=f"example2-k{spring_k:g}", f=f, g=g,
        tau=(sp.Rational(3, 10), sp.Rational(1, 5)), x0=(0.5, 0.5, -1.0, 2.0),
        coefficients={"G": 9.8, "m": 10.0, "M": 10.0, "L": 1.0, "k": float(spring_k)},
        noise=DisturbanceNoise(0.0, 0.5, 3.0),
        description=f"Example 2 (43)-(45): two pendulums on carts, spring k = {spring_k:g} N/m",
        units=("rad", "rad"))

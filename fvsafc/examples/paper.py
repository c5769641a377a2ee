"""The paper's simulation examples (Section 3), with the gains and the numbers to reproduce.

Example 1, (39)-(42): two coupled second-order loops with time-varying delay
``tau(t) = 0.7 cos t + 2``; variants ``nominal`` (Fig. 2), ``varying`` (every plant coefficient
varied +-50 % by 1 Hz Butterworth-filtered uniform noise; Fig. 3) and ``step`` (``varying`` plus
a sudden step disturbance; Fig. 4). The paper gives neither the size nor the time of the step:
we use ``+2`` on both loops at ``t = 5 s`` (:data:`STEP_DISTURBANCE`).

Example 2, (43)-(45): two inverted pendulums on carts joined by a moving spring (ref. [19]),
delays 0.3 s and 0.2 s, uniform U[0, 0.5] disturbance noise after t = 3 s. The spring constant
``k`` is not given in the paper; the default ``k = 1 N/m`` (:data:`DEFAULT_SPRING_K`) is a mild
coupling, and reports show how the results move with it.
"""

from __future__ import annotations

import sympy as sp

from fvsafc.control.controller import LoopController, fvsafc
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.params import FVSAFCParams
from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import CoefficientVariation, DisturbanceNoise, Plant, delayed, state, t

__all__ = ["example1", "example1_controllers", "example2", "example2_controllers", "EXAMPLE1_GAINS", "EXAMPLE2_GAINS", "PAPER_RMS", "PAPER_TABLE1", "PAPER_TABLE1_REF19", "STEP_DISTURBANCE", "DEFAULT_SPRING_K", "VARIANTS", "get_example"]

VARIANTS = ("nominal", "varying", "step")
#: Step disturbance of the ``step`` variant: (time in s, size per loop). Not in the paper.
STEP_DISTURBANCE = (5.0, (2.0, 2.0))
#: Spring constant of Example 2 (N/m). Not in the paper.
DEFAULT_SPRING_K = 1.0

#: RMS tracking errors (rad) reported by the paper, (38): Figs. 2-4.
PAPER_RMS = {"nominal": (0.1152, 0.1591), "varying": (0.1168, 0.1621),
             "step": (0.1170, 0.1627)}
#: Table 1: time (s) to stay within |.| <= 5e-3, proposed method: e1, e1', e2, e2'.
PAPER_TABLE1 = {"e1": 0.23, "e1dot": 0.27, "e2": 0.30, "e2dot": 0.38}
#: Table 1, the variable-structure adaptive fuzzy controller of ref. [19].
PAPER_TABLE1_REF19 = {"e1": 0.30, "e1dot": 0.40, "e2": 0.70, "e2dot": 0.65}

#: Controller gains of Example 1 (lambda1 = lambda2 = lambda; alpha1/alpha2 = 3/5 is ours).
EXAMPLE1_GAINS = (
    FVSAFCParams.from_flat(mu1=1.2, mu2=1.1, k1=170, k2=60, sigma1=0.5, sigma2=0.01,
                           lambda1=0.05, lambda2=0.05, omega1=1.1, omega2=0.3),
    FVSAFCParams.from_flat(mu1=1.2, mu2=1.1, k1=250, k2=40, sigma1=1.0, sigma2=0.15,
                           lambda1=0.05, lambda2=0.05, omega1=1.1, omega2=0.4),
)
#: Controller gains of Example 2 (carts 1 and 2).
EXAMPLE2_GAINS = (
    FVSAFCParams.from_flat(mu1=1.4, mu2=1.3, k1=230, k2=185, sigma1=0.06, sigma2=0.01,
                           lambda1=0.01, lambda2=0.01, omega1=1.1, omega2=0.4),
    FVSAFCParams.from_flat(mu1=1.4, mu2=1.3, k1=25, k2=86.5, sigma1=0.09, sigma2=0.04,
                           lambda1=0.05, lambda2=0.05, omega1=1.1, omega2=0.63),
)

_x1, _x1d, _x2, _x2d = state(2)
_x1t, _x1dt, _x2t, _x2dt = delayed(2)


def example1(variant: str = "nominal") -> Plant:
    """Example 1 plant (39)-(40), x(0) = [0.2, 0.5, 0.6, 0.4]."""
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
        description=f"Example 1 (39)-(42), {variant}: two coupled loops, tau = 0.7 cos t + 2")


def example1_references() -> tuple[sp.Expr, sp.Expr]:
    """Desired trajectories (41)."""
    bump = sp.exp(-t ** 2 / 2)
    xd1 = (sp.Rational(3, 10) * sp.sin(5 * t) + sp.Rational(3, 5)) * (2 + bump / 2)
    xd2 = -(sp.Rational(2, 5) * sp.sin(3 * t) + sp.Rational(4, 5)) * (2 - bump / 2)
    return xd1, xd2


def example1_controllers(eps_source: str = "oracle") -> list[LoopController]:
    """The paper's two FVSAFC loops for Example 1: three sets at -1.5, 0, 1.5, width 1 (42)."""
    basis = FuzzyBasis.uniform(4, centres=(-1.5, 0.0, 1.5), width=1.0)
    return [fvsafc(gains, ref, basis=basis, eps_source=eps_source, name="fvsafc")
            for gains, ref in zip(EXAMPLE1_GAINS, example1_references())]


def example2(spring_k: float = DEFAULT_SPRING_K) -> Plant:
    """Example 2 plant (43)-(44): two inverted pendulums on carts with a moving spring."""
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
        description=f"Example 2 (43)-(45): two pendulums on carts, spring k = {spring_k:g} N/m")


def example2_controllers(eps_source: str = "oracle") -> list[LoopController]:
    """The paper's two FVSAFC loops for Example 2: sets at -1, 0, 1, width 1 (45)."""
    basis = FuzzyBasis.uniform(4, centres=(-1.0, 0.0, 1.0), width=1.0)
    ref = sp.sin(t) / 10
    return [fvsafc(gains, ref, basis=basis, eps_source=eps_source, name="fvsafc")
            for gains in EXAMPLE2_GAINS]


def get_example(name: str, *, variant: str = "nominal", eps_source: str = "oracle",
                spring_k: float = DEFAULT_SPRING_K) -> tuple[Plant, list[LoopController]]:
    """Plant and the paper's controllers of ``example1`` or ``example2``."""
    if name == "example1":
        return example1(variant), example1_controllers(eps_source)
    if name == "example2":
        if variant != "nominal":
            raise ParameterError(f"example2 has no variants, got variant {variant!r}")
        return example2(spring_k), example2_controllers(eps_source)
    raise ParameterError(f"example must be 'example1' or 'example2', got {name!r}")

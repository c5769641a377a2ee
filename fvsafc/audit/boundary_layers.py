"""The boundary layers (33)-(35), the error bounds (36)-(37) inside them, and the attractor of
surface (2): sampled checks and the reduced dynamics they simulate.

Outside the layer, :func:`check_layer_outside` asserts s s' < 0 of closed loop (22) and
:func:`check_layer_monotone` Remark 3 (delta falls as k1, k2 grow). Inside ``|s| <= delta``,
surface (2) read as an equation for e' (:func:`reduced_edot`) drives |e| into (36) and |e'| into
(37) (:func:`reduced_arrival`, :func:`check_reduced_dynamics`); with delta = 0 the same
integration is the finite-time attractor below (4) (:func:`check_surface_attractor`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

from fvsafc.audit.properties import closed_loop_sdot
from fvsafc.audit.strategies import Violation, fmt_num
from fvsafc.theory import bounds

__all__ = ["check_layer_monotone", "check_layer_outside", "reduced_edot", "reduced_arrival",
           "check_reduced_dynamics", "check_surface_attractor"]


def check_layer_monotone(case) -> dict:
    """Remark 3 and (33)-(35): delta falls as k1, k2 grow; delta_sharp <= delta.

    Parameters
    ----------
    case : tuple
        ``(gains, D, Delta/D, edot, rho, sign)`` of
        :func:`~fvsafc.audit.strategies.layer_cases`; the gains grow by the factor 1 + rho.

    Returns
    -------
    dict
        ``{"delta_sharp/delta": ...}``.

    Raises
    ------
    Violation
        If delta grows with a gain, does not fall when both grow, or delta_sharp > delta.
    """
    g, D, _, _, rho, _ = case
    _, _, _, _, k1, k2, w1, w2 = g
    c = 1.0 + rho
    base = bounds.boundary_layer(D, k1, k2, w1, w2)
    up1 = bounds.boundary_layer(D, c * k1, k2, w1, w2)
    up2 = bounds.boundary_layer(D, k1, c * k2, w1, w2)
    both = bounds.boundary_layer(D, c * k1, c * k2, w1, w2)
    if not base.delta_sharp <= base.delta * (1 + 1e-12):
        raise Violation(f"delta_sharp = {fmt_num(base.delta_sharp, 6)} > delta = "
                        f"{fmt_num(base.delta, 6)}")
    if not (up1.delta <= base.delta and up2.delta <= base.delta):
        raise Violation(f"delta grows with a gain: {fmt_num(base.delta, 6)} -> "
                        f"{fmt_num(up1.delta, 6)}, {fmt_num(up2.delta, 6)} "
                        f"(factor {fmt_num(c, 6)})")
    if base.delta > 0 and not both.delta < base.delta:
        raise Violation(f"delta not decreasing when both gains grow by {fmt_num(c, 6)}: "
                        f"{fmt_num(base.delta, 6)} -> {fmt_num(both.delta, 6)}")
    return {"delta_sharp/delta": base.delta_sharp / base.delta if base.delta > 0 else 0.0}


def check_layer_outside(case) -> dict:
    """(33)-(35) with (22): s s' < 0 for |s| > delta_sharp, e' != 0 and every |Delta| <= D.

    Parameters
    ----------
    case : tuple
        ``(gains, D, Delta/D, edot, rho, sign)`` of
        :func:`~fvsafc.audit.strategies.layer_cases`; s = sign delta_sharp (1 + rho).

    Returns
    -------
    dict
        Empty (no worst-case number).

    Raises
    ------
    Violation
        If s s' >= 0.
    """
    g, D, frac, edot, rho, sign = case
    _, _, _, _, k1, k2, w1, w2 = g
    layer = bounds.boundary_layer(D, k1, k2, w1, w2)
    s = sign * layer.delta_sharp * (1.0 + rho)
    Delta = frac * D
    # e does not enter (22): any e matches this (s, e') on surface (2).
    sdot = closed_loop_sdot(g, 0.0, edot, s, Delta)
    if not s * sdot < 0:
        raise Violation(f"s s' = {fmt_num(s * sdot, 6)} >= 0 at |s| = {fmt_num(abs(s), 6)} > "
                        f"delta_sharp = {fmt_num(layer.delta_sharp, 6)}, Delta = "
                        f"{fmt_num(Delta, 6)}, e' = {fmt_num(edot, 6)}", s=s, sdot=sdot)
    return {}


def reduced_edot(sg: Sequence[float], e: float, s: float) -> float:
    """e' from surface (2) for given e and s: ``sigma2 sig(e')^mu2 = s - e - sigma1 sig(e)^mu1``.

    Parameters
    ----------
    sg : sequence of 4 floats
        ``(sigma1, sigma2, mu1, mu2)`` of (2).
    e, s : float
        Tracking error and surface value.

    Returns
    -------
    float
        e'.
    """
    sigma1, sigma2, mu1, mu2 = sg
    rhs = (s - e - sigma1 * math.copysign(abs(e) ** mu1, e)) / sigma2
    return math.copysign(abs(rhs) ** (1.0 / mu2), rhs)


def reduced_arrival(sg: Sequence[float], delta: float, theta: float, nu: float, phase: float,
                    e0: float, *, steps: int = 400) -> dict:
    """Time for |e| to fall into the sharp bound of (36) inside the layer, against its bound T_b.

    The reduced dynamics are ``e' = reduced_edot(e, s(t))`` with
    ``s(t) = theta delta cos(nu t + phase)``, |theta| <= 1. Outside e_sharp, e e' < 0, so
    |e| = r is monotone and time is a function of r: ``dt/dr = -1/|e'(sgn(e0) r, t)|``,
    integrated by RK4 on a geometric mesh in r - e_sharp from r0 - e_sharp down to 1e-9 of it
    (``r_end``; the integrand grows like (r - e_sharp)^(-1/mu2) at worst). T_b is the same
    integral for the slowest case |s| = delta, by quad in ln(r - e_sharp), to ``r_end``
    (``t_bound``), plus the analytic rest down to e_sharp itself (``t_bound_full``). A start
    within 1e-280 of e_sharp counts as arrived.

    Parameters
    ----------
    sg : sequence of 4 floats
        ``(sigma1, sigma2, mu1, mu2)`` of (2).
    delta : float
        Layer half-width (0: on the surface s = 0).
    theta, nu, phase : float
        Amplitude ratio, frequency and phase of s(t).
    e0 : float
        Initial tracking error.
    steps : int
        RK4 steps of the mesh in r.

    Returns
    -------
    dict
        ``t_arrive`` (inf if e' changed sign on the way), ``t_bound``, ``t_bound_full``,
        ``r_end``, ``e36``, ``e37`` and ``e_sharp``.
    """
    from scipy.integrate import IntegrationWarning, quad

    sigma1, sigma2, mu1, mu2 = sg
    eb = bounds.error_bounds(delta, sigma1, sigma2, mu1, mu2)
    es = float(eb.e_sharp)
    out = {"e36": float(eb.e), "e37": float(eb.edot), "e_sharp": es, "t_arrive": 0.0,
           "t_bound": 0.0, "t_bound_full": 0.0, "r_end": min(abs(e0), es)}
    r0 = abs(e0)
    if r0 - es <= 1e-280 * max(1.0, es):   # inside, or closer to e_sharp than floats resolve
        out["r_end"] = r0
        return out
    sgn = math.copysign(1.0, e0)
    slope = 1.0 + sigma1 * mu1 * es ** (mu1 - 1.0)   # d(r + sigma1 r^mu1)/dr at e_sharp

    def smooth(r):  # (r - e_sharp)^(1/mu2) / |e'|_min(r): bounded, -> (sigma2/slope)^(1/mu2)
        gap = r - es
        rise = r + sigma1 * r ** mu1 - delta
        ratio = gap / rise if gap > 1e-12 * max(es, 1e-300) and rise > 0 else 1.0 / slope
        return (sigma2 * ratio) ** (1.0 / mu2)

    u = (r0 - es) * np.geomspace(1.0, 1e-9, steps + 1)
    # In x = ln(r - e_sharp) the worst-case integrand (r - e_sharp)/|e'|_min is smooth.
    q = 1.0 - 1.0 / mu2

    def integrand(x):
        return smooth(es + math.exp(x)) * math.exp(q * x)

    lo, hi = math.log(float(u[-1])), math.log(float(u[0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", IntegrationWarning)
        try:
            out["t_bound"] = quad(integrand, lo, hi, limit=200)[0]
        except IntegrationWarning:   # QUADPACK unsure: tanh-sinh quadrature instead
            import mpmath

            out["t_bound"] = float(mpmath.quad(lambda x: integrand(float(x)), [lo, hi]))
    # Below u[-1] the weighted integrand is its limit at e_sharp (relative error ~ u[-1]).
    out["t_bound_full"] = out["t_bound"] + (sigma2 / slope) ** (1.0 / mu2) * float(u[-1]) ** q / q
    out["r_end"] = es + float(u[-1])

    def dt_dr(r, tt):
        ed = reduced_edot(sg, sgn * r, theta * delta * math.cos(nu * tt + phase))
        return math.inf if sgn * ed >= 0 else -1.0 / abs(ed)

    tt = 0.0
    for k in range(steps):
        r, h = es + float(u[k]), float(u[k + 1] - u[k])   # h < 0: r decreases
        a1 = dt_dr(r, tt)
        a2 = dt_dr(r + h / 2, tt + h / 2 * a1)
        a3 = dt_dr(r + h / 2, tt + h / 2 * a2)
        a4 = dt_dr(r + h, tt + h * a3)
        tt += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        if not math.isfinite(tt):
            break
    out["t_arrive"] = tt
    return out


def check_reduced_dynamics(case) -> dict:
    """(35)-(37) inside |s| <= delta: e e' < 0 while |e| > e_sharp (so |e| falls); |e| reaches
    e_sharp <= (36) no later than the bound T_b; and |e| <= (36) gives |e'| <= (37).

    Parameters
    ----------
    case : tuple
        ``(surface gains, delta, theta, nu, phase, e0)`` of
        :func:`~fvsafc.audit.strategies.reduced_cases`.

    Returns
    -------
    dict
        ``{"t_arrive/T_b": ..., "|e'|/(37)": ...}``.

    Raises
    ------
    Violation
        If any of the three statements fails.
    """
    sg, delta, theta, nu, phase, e0 = case
    run = reduced_arrival(sg, delta, theta, nu, phase, e0)
    s0 = theta * delta * math.cos(phase)
    ed0 = reduced_edot(sg, e0, s0)
    if abs(e0) > run["e_sharp"] and not e0 * ed0 < 0:
        raise Violation(f"e e' = {fmt_num(e0 * ed0, 6)} >= 0 at |e| = {fmt_num(abs(e0), 6)} > "
                        f"e_sharp = {fmt_num(run['e_sharp'], 6)}, s = {fmt_num(s0, 6)}")
    if not run["e_sharp"] <= run["e36"] * (1 + 1e-12):
        raise Violation(f"e_sharp = {fmt_num(run['e_sharp'], 6)} > (36) = "
                        f"{fmt_num(run['e36'], 6)}")
    # 1e-4: the RK4 error on 400 steps when s = +-delta makes the bound exact.
    if not run["t_arrive"] <= run["t_bound"] * (1 + 1e-4):
        raise Violation(f"|e| reaches {fmt_num(run['r_end'], 6)} at t = "
                        f"{fmt_num(run['t_arrive'], 6)} > T_b = {fmt_num(run['t_bound'], 6)}")
    if run["r_end"] > run["e36"]:
        raise Violation(f"end point {fmt_num(run['r_end'], 6)} outside (36) = "
                        f"{fmt_num(run['e36'], 6)}")
    e_in = e0 if abs(e0) <= run["e36"] else math.copysign(run["e36"], e0)
    ed_in = abs(reduced_edot(sg, e_in, s0))
    if not ed_in <= run["e37"] * (1 + 1e-12):
        raise Violation(f"|e'| = {fmt_num(ed_in, 6)} > (37) = {fmt_num(run['e37'], 6)} at "
                        f"|e| = {fmt_num(abs(e_in), 6)}")
    return {"t_arrive/T_b": run["t_arrive"] / run["t_bound"] if run["t_bound"] > 0 else 0.0,
            "|e'|/(37)": ed_in / run["e37"]}


def check_surface_attractor(case) -> dict:
    """Below (4): on s = 0, e' = -sig((e + sigma1 sig(e)^mu1)/sigma2)^(1/mu2) takes e to 0 in
    finite time, no later than T_b = int_0^|e0| dr / ((r + sigma1 r^mu1)/sigma2)^(1/mu2).

    Parameters
    ----------
    case : tuple
        ``(surface gains, _, _, _, _, e0)`` (a :func:`~fvsafc.audit.strategies.reduced_cases`
        example; only the gains and e0 are used).

    Returns
    -------
    dict
        ``{"T_b": ...}``.

    Raises
    ------
    Violation
        If T_b is infinite or the simulated arrival is later.
    """
    sg, _, _, _, _, e0 = case
    run = reduced_arrival(sg, 0.0, 0.0, 0.0, 0.0, e0)
    if not math.isfinite(run["t_bound_full"]):
        raise Violation(f"T_b = {run['t_bound_full']} is not finite")
    if not run["t_arrive"] <= run["t_bound"] * (1 + 1e-4):
        raise Violation(f"e reaches {fmt_num(run['r_end'], 3)} at {fmt_num(run['t_arrive'], 6)} "
                        f"> T_b = {fmt_num(run['t_bound'], 6)}")
    return {"T_b": run["t_bound_full"]}

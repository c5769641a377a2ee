"""Reaching in N-time: the run's entry into the boundary layer against the corrected Lemma 1
time of the reaching law (15), and the self-consistent boundary layer (33)-(35).

Closed loop (22) is ``s' = -N (k1 sig(s)^omega1 + k2 sig(s)^omega2 - Delta)`` with the input
gain ``N = mu2 sigma2 |e'|^(mu2-1)`` of surface (2). In the N-time
``theta(t) = integral_0^t N(e'(r)) dr`` it reads ``ds/dtheta = -R(s) + Delta``: the pure law's
exact (corrected Lemma 1) time ``T`` from ``|s0|`` to the layer is what ``theta(t_r)`` is held
against, and ``t_r <= T / N_min`` follows in physical time only where ``N_min > 0`` along the
reaching phase.

The layer is sized self-consistently: ``delta`` of (33)-(34) with ``D = sup |Delta|`` over
``[t_r, T_end]``, ``t_r`` its own first entry time, found as the least fixed point of ``t_r ->
entry(delta(D(t_r)))`` by iteration from ``t_r = 0``. Each step can only move t_r later (D
shrinks with the window, delta with D, and a narrower layer is entered no earlier), so the
iteration is monotone and ends on the sample grid. The map may have later fixed points too (a
window that starts later can exclude a transient whose D made the first layer wide); the number
of them and the latest are reported beside the least, which is the one judged. After t_r, with
``|Delta| <= D``, (33)-(35) give ``s s' < 0`` outside the layer, so it must be invariant, and
once |e| is inside (36) it must stay there, with |e'| inside (37). :func:`reaching_report`
checks all three on the samples and says where they fail. The layer sized from the tail of the
run (``t >= T_end/2``, the run's ``delta`` before its floor at the settle band) is reported
beside it as ``tail_layer``, the paper's reading of D.

Only loops with the two-power reaching law (15) have these bounds; any other loop gets
``{"applicable": False, "reason": ...}``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from fvsafc.common.formatting import fmt

__all__ = ["LoopLaw", "loop_law", "surface_per_s", "input_gain", "theta_time",
           "self_consistent_layer", "fixed_point_note", "pure_law_theta", "loop_reaching",
           "reaching_report"]

#: Iterations of the fixed point in t_r; each one moves t_r by at least one sample.
MAX_LAYER_ITERATIONS = 200


class LoopLaw(NamedTuple):
    """What the reaching analysis needs of one loop's controller.

    Attributes
    ----------
    surface, reaching : str
        The pair of :data:`fvsafc.control.laws.PAIRS`.
    surface_params, reaching_params : tuple of float
        ``(sigma1, sigma2, mu1, mu2)`` and ``(k1, k2, omega1, omega2)`` for (2) and (15).
    """

    surface: str
    reaching: str
    surface_params: tuple[float, ...]
    reaching_params: tuple[float, ...]


def loop_law(controller) -> LoopLaw:
    """The :class:`LoopLaw` of a loop controller.

    Parameters
    ----------
    controller : LoopController

    Returns
    -------
    LoopLaw
    """
    return LoopLaw(controller.surface, controller.reaching,
                   tuple(float(v) for v in controller.surface_params),
                   tuple(float(v) for v in controller.reaching_params))


def surface_per_s(law: LoopLaw | None) -> int:
    """Power of the second in the unit of a loop's surface, over the output's unit.

    Surface (2) is ``s = e + ...`` (the unit of e: 0); the linear and terminal surfaces are
    ``s = e' + ...`` (the unit of e': 1). Without a law, (2).

    Parameters
    ----------
    law : LoopLaw or None

    Returns
    -------
    int
        The ``per_s`` of :func:`fvsafc.common.formatting.unit_of`.
    """
    return 0 if law is None or law.surface == "fast_terminal" else 1


@functools.cache
def _input_gain_fn(surface: str, reaching: str):
    import sympy as sp

    from fvsafc.derive import symbolic

    der = symbolic.derive_control_law(surface, reaching)
    return sp.lambdify((symbolic.e, symbolic.edot) + tuple(der.params), der.input_gain, "numpy")


def input_gain(law: LoopLaw, e, edot) -> np.ndarray:
    """The input gain ``N = ds'/de''`` that multiplies the reaching law in (22).

    Evaluated from the derivation (:func:`fvsafc.derive.symbolic.derive_control_law`), for
    surface (2) ``mu2 sigma2 |e'|^(mu2-1)``.

    Parameters
    ----------
    law : LoopLaw
    e, edot : array_like
        Tracking error and its rate (same shape).

    Returns
    -------
    ndarray
        N >= 0 (``inf`` where it has no finite value, e.g. e' = 0 with mu2 < 1).
    """
    e = np.asarray(e, dtype=float)
    edot = np.asarray(edot, dtype=float)
    fn = _input_gain_fn(law.surface, law.reaching)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = fn(e, edot, *law.surface_params, *law.reaching_params)
    out = np.broadcast_to(np.asarray(out, dtype=float), edot.shape).copy()
    return np.where(np.isnan(out), math.inf, out)


def theta_time(t, N) -> np.ndarray:
    """N-time ``theta(t_k) = integral_0^t_k N(r) dr`` by the trapezoid rule on the samples.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times.
    N : array_like, shape (n,)
        Input gain at the samples.

    Returns
    -------
    ndarray, shape (n,)
        ``theta[0] = 0``, non-decreasing.
    """
    t = np.asarray(t, dtype=float)
    N = np.asarray(N, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        steps = 0.5 * (N[1:] + N[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _entry_index(s: np.ndarray, delta: float) -> int:
    """First sample with ``|s| <= delta``; -1 if none."""
    inside = np.abs(s) <= delta
    return int(np.argmax(inside)) if inside.any() else -1


def _layer_map(s: np.ndarray, sup_after: np.ndarray, k1: float, k2: float, omega1: float,
               omega2: float, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """The map of :func:`self_consistent_layer` at every sample at once.

    For a window starting at sample k, the floored layer ``delta_k`` of (33)-(34) with
    ``D = sup_after[k]``, and the first sample with ``|s| <= delta_k`` (-1 if none): the first
    k where the running minimum of |s| is <= delta_k.
    """
    from fvsafc.theory.bounds import boundary_layer

    values, where = np.unique(sup_after, return_inverse=True)
    delta = np.maximum(np.asarray(boundary_layer(values, k1, k2, omega1, omega2,
                                                 sharp=False).delta, dtype=float), floor)[where]
    running_min = np.minimum.accumulate(np.abs(s))
    entry = np.searchsorted(-running_min, -delta, side="left")
    return np.where(entry < len(s), entry, -1), delta


def self_consistent_layer(s, Delta, k1: float, k2: float, omega1: float,
                          omega2: float, *, floor: float = 0.0) -> dict:
    """Layer (33)-(34) with D = sup |Delta| over [t_r, T_end], t_r its own entry (a fixed point).

    Parameters
    ----------
    s, Delta : array_like, shape (n,)
        Surface (2) and the estimation error of (22) (``-eps`` of (9)) at the samples.
    k1, k2, omega1, omega2 : float
        Gains of reaching law (15).
    floor : float
        Least layer width: the sampled loop cannot hold |s| closer to 0 than its one-step
        motion, so (as the run's own ``delta``) the layer is ``max(delta(D), floor)``.

    Returns
    -------
    dict
        ``k`` (entry sample, -1 if never), ``D``, ``delta`` (floored), ``delta_D`` (the
        width (33)-(34) gives for D), ``delta_sharp`` and ``iterations``; with no entry, those
        of the last iterate. ``fixed_points`` (how many samples are fixed points of the map,
        the least ``k`` among them) and ``k_latest``, ``delta_latest`` (the latest one and its
        floored layer; -1 and None if there is none).
    """
    from fvsafc.theory.bounds import boundary_layer

    s = np.asarray(s, dtype=float)
    A = np.abs(np.asarray(Delta, dtype=float))
    # sup |Delta| over [t_k, T_end] for every k, and the map k -> entry(delta(D_k)), once.
    sup_after = np.maximum.accumulate(A[::-1])[::-1]
    entry, delta = _layer_map(s, sup_after, k1, k2, omega1, omega2, float(floor))
    fixed = np.flatnonzero(entry == np.arange(len(s)))
    k = 0
    for it in range(1, MAX_LAYER_ITERATIONS + 1):
        if entry[k] < 0 or entry[k] == k:
            # A layer entered at k is the fixed point; none entered: no layer of this run.
            D = float(sup_after[k])
            lay = boundary_layer(D, k1, k2, omega1, omega2)
            return {"k": int(entry[k]), "D": D, "delta": float(delta[k]),
                    "delta_D": float(lay.delta), "delta_sharp": float(lay.delta_sharp),
                    "iterations": it, "fixed_points": int(fixed.size),
                    "k_latest": int(fixed[-1]) if fixed.size else -1,
                    "delta_latest": float(delta[fixed[-1]]) if fixed.size else None}
        if entry[k] < k:   # cannot happen (monotone); guards the loop's termination
            raise RuntimeError("self-consistent layer: entry time moved back")
        k = int(entry[k])
    raise RuntimeError(f"self-consistent layer: no fixed point after {MAX_LAYER_ITERATIONS} "
                       f"iterations (t_r still moving at sample {k})")


def fixed_point_note(layer: dict) -> str:
    """How the self-consistent entry was chosen, where there was a choice; else ``""``.

    Parameters
    ----------
    layer : dict
        ``layer`` of :func:`loop_reaching`.

    Returns
    -------
    str
        ``the earliest of N self-consistent entries (judged); the latest t = ... s, delta =
        ...`` when the map of :func:`self_consistent_layer` has more than one fixed point.
    """
    n = layer.get("fixed_points", 0)
    if n <= 1:
        return ""
    return (f"the earliest of {n} self-consistent entries (judged); the latest t = "
            f"{fmt(layer['t_r_latest'], 4)} s, delta = {fmt(layer['delta_latest'], 3)}")


def pure_law_theta(s0: float, k1: float, k2: float, omega1: float, omega2: float,
                   n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Solution ``|s|(theta)`` of the pure law ``ds/dtheta = -k1 sig(s)^w1 - k2 sig(s)^w2``.

    By the exact reaching time: ``theta(|s|) = T(|s0|) - T(|s|)``
    (:func:`fvsafc.theory.bounds.reaching_time`).

    Parameters
    ----------
    s0 : float
        Initial surface value.
    k1, k2, omega1, omega2 : float
        Gains of (15).
    n : int
        Points of the curve.

    Returns
    -------
    theta, abs_s : ndarray, shape (n + 1,)
        From ``(0, |s0|)`` to ``(T(|s0|), 0)``.
    """
    from fvsafc.theory.bounds import reaching_time

    S0 = abs(float(s0))
    levels = S0 * np.concatenate([np.geomspace(1.0, 1e-6, n), [0.0]])
    T0 = float(reaching_time(S0, k1, k2, omega1, omega2))
    theta = T0 - np.asarray(reaching_time(levels, k1, k2, omega1, omega2), dtype=float)
    return np.maximum(theta, 0.0), levels


def _zero_crossing_time(t: np.ndarray, x: np.ndarray) -> float | None:
    """First time x reaches 0 (linear interpolation between samples); None if it does not."""
    zero = np.flatnonzero(x == 0)
    flip = np.flatnonzero(np.sign(x[1:]) * np.sign(x[:-1]) < 0)
    k0 = int(zero[0]) if zero.size else None
    k1 = int(flip[0]) if flip.size else None
    if k1 is not None and (k0 is None or k1 < k0):
        return float(t[k1] + (t[k1 + 1] - t[k1]) * x[k1] / (x[k1] - x[k1 + 1]))
    return None if k0 is None else float(t[k0])


def _after_entry(t, s, e, edot, k: int, delta: float, law: LoopLaw) -> dict:
    """Invariance of ``|s| <= delta`` from sample k on, and (36)-(37) once |e| is inside (36).

    (36)-(37) bound e and e' through surface (2): for another surface (a sliding controller's
    terminal or linear one) they are None, the layer's invariance is still checked.
    """
    from fvsafc.theory.bounds import error_bounds

    r = np.abs(s[k:]) / delta if delta > 0 else np.where(s[k:] == 0, 0.0, math.inf)
    out_s = np.flatnonzero(r > 1.0)
    out = {"delta": delta, "max_s_over_delta": float(r.max()),
           "invariant": not out_s.size,
           "first_exit": float(t[k + out_s[0]]) if out_s.size else None,
           "last_outside": float(t[k + out_s[-1]]) if out_s.size else None,
           "e36": None, "e37": None}
    e36 = e37 = 0.0
    if law.surface == "fast_terminal":
        sigma1, sigma2, mu1, mu2 = law.surface_params
        eb = error_bounds(delta, sigma1, sigma2, mu1, mu2)
        e36, e37 = float(eb.e), float(eb.edot)
        out.update(e36=e36, e37=e37)
    # (35): inside the layer e e' < 0 while |e| > e_sharp, so |e| <= (36) is invariant once
    # entered, and (37) follows from it and |s| <= delta.
    ke = _entry_index(e[k:], e36) if e36 > 0 else -1
    if ke < 0:
        out.update(e36_entry=None, e36_holds=None, e37_holds=None, max_e_over_e36=None,
                   max_edot_over_e37=None, e36_last_outside=None, e37_last_outside=None)
        return out
    j = k + ke
    re = np.abs(e[j:]) / e36
    rd = np.abs(edot[j:]) / e37 if e37 > 0 else np.where(edot[j:] == 0, 0.0, math.inf)
    bad_e, bad_d = np.flatnonzero(re > 1.0), np.flatnonzero(rd > 1.0)
    out.update(e36_entry=float(t[j]), max_e_over_e36=float(re.max()),
               max_edot_over_e37=float(rd.max()), e36_holds=not bad_e.size,
               e37_holds=not bad_d.size,
               e36_last_outside=float(t[j + bad_e[-1]]) if bad_e.size else None,
               e37_last_outside=float(t[j + bad_d[-1]]) if bad_d.size else None)
    return out


def loop_reaching(law: LoopLaw, t, s, e, edot, Delta, *, tail_start: float | None = None,
                  floor: float = 0.0, curve: bool = False) -> dict:
    """Reaching figures of one loop: entry time, N-time, corrected bounds and the layers.

    Parameters
    ----------
    law : LoopLaw
    t : array_like, shape (n,)
        Sample times.
    s, e, edot, Delta : array_like, shape (n,)
        Surface (2), tracking error and rate, estimation error of (22) (``-eps``).
    tail_start : float, optional
        Start of the tail of ``tail_layer`` (default the run's midpoint ``T_end / 2``, as the
        simulator's layer).
    floor : float
        Least width of the self-consistent layer (:func:`self_consistent_layer`; the run's
        settle band in :meth:`~fvsafc.simulation.result.SimResult.as_dict`). The tail layer
        is not floored.
    curve : bool
        Also return ``theta`` and ``abs_s`` traces and the pure law's curve (for plots).

    Returns
    -------
    dict
        ``applicable``; for a two-power loop ``t_r`` (``t_r_low``: the sample before, the
        entry lies in ``(t_r_low, t_r]``), ``theta_r``, ``T_to_delta`` and
        ``T_to_zero`` (pure law's exact time from |s0|), ``ratio`` (theta_r / T_to_delta),
        ``ratio_low`` (the same at the last sample outside), ``ratio_to_zero``, for a loop
        that never enters ``theta_end_ratio`` (theta(T_end) / T_to_delta, a lower bound of
        the ratio), ``N_min`` (inf of N over [0, t_r]: 0 if e' = 0 there; ``N_min_sampled``
        the least sample), ``t_bound`` (T_to_delta / N_min) or ``no_bound`` (why not),
        ``bound_holds``, ``layer`` (self-consistent, with the checks after t_r) and
        ``tail_layer``; ``inside_at_start`` when |s(0)| already lies in the layer (t_r = 0,
        T_to_delta = 0: the run does not exercise (32), and ``ratio`` is None).
    """
    from fvsafc.simulation.signals import as_times, max_abs_tail
    from fvsafc.theory.bounds import boundary_layer, reaching_time

    if law.reaching != "two_power":
        return {"applicable": False,
                "reason": f"not applicable: reaching law {law.reaching!r} is not the two-power "
                          "law (15)"}
    t = as_times(t)
    s, e, edot, Delta = (np.asarray(v, dtype=float) for v in (s, e, edot, Delta))
    for name, v in (("s", s), ("e", e), ("edot", edot), ("Delta", Delta)):
        if v.shape != t.shape:
            raise ValueError(f"{name} must have the shape of t, {t.shape}, got {v.shape}")
    k1, k2, w1, w2 = law.reaching_params
    N = input_gain(law, e, edot)
    theta = theta_time(t, N)
    lay = self_consistent_layer(s, Delta, k1, k2, w1, w2, floor=floor)
    s0 = float(s[0])
    out: dict = {"applicable": True, "s0": s0,
                 "T_to_zero": float(reaching_time(s0, k1, k2, w1, w2))}
    k, delta = lay["k"], lay["delta"]
    layer = {"D": lay["D"], "delta": delta, "delta_D": lay["delta_D"], "floor": float(floor),
             "delta_sharp": lay["delta_sharp"], "iterations": lay["iterations"],
             "fixed_points": lay["fixed_points"],
             "t_r_latest": float(t[lay["k_latest"]]) if lay["k_latest"] >= 0 else None,
             "delta_latest": lay["delta_latest"]}
    if k < 0:
        T_d = out["T_to_zero"] - float(reaching_time(min(abs(s0), delta), k1, k2, w1, w2))
        out.update(reached=False, inside_at_start=False, t_r=None, theta_r=None,
                   T_to_delta=T_d, ratio=None,
                   theta_end_ratio=float(theta[-1]) / T_d if T_d > 0 else None,
                   ratio_to_zero=None, N_min=float(np.min(N)), t_bound=None,
                   bound_holds=None, no_bound=f"|s| never enters its layer delta = "
                                             f"{delta:.4g} by t = {t[-1]:.4g} s")
    else:
        t_r, theta_r = float(t[k]), float(theta[k])
        T_d = max(out["T_to_zero"] - float(reaching_time(min(abs(s0), delta), k1, k2, w1, w2)),
                  0.0)
        seg = slice(0, k + 1)
        N_min = N_sampled = float(np.min(N[seg]))
        # e' continuous: a sign change between samples is an instant with e' = 0.
        t0 = _zero_crossing_time(t[seg], edot[seg])
        N_at_zero = float(input_gain(law, 0.0, 0.0))
        if t0 is not None and N_at_zero == 0.0:
            N_min = 0.0
        out.update(reached=True, inside_at_start=k == 0, t_r=t_r,
                   t_r_low=float(t[max(k - 1, 0)]), theta_r=theta_r, T_to_delta=T_d,
                   ratio=theta_r / T_d if T_d > 0 else None,
                   # The entry lies in (t[k-1], t[k]]: theta there bounds the ratio below.
                   ratio_low=float(theta[max(k - 1, 0)]) / T_d if T_d > 0 else None,
                   ratio_to_zero=theta_r / out["T_to_zero"] if out["T_to_zero"] > 0 else None,
                   N_min=N_min, N_min_sampled=N_sampled)
        if k == 0:
            out.update(t_bound=None, bound_holds=None,
                       no_bound=f"|s(0)| = {abs(s0):.4g} already lies in its layer delta = "
                                f"{delta:.4g}: (32) is not exercised")
        elif N_min > 0:
            # The entry lies in (t[k-1], t[k]]: the bound holds unless t[k-1] is already past it.
            out.update(t_bound=T_d / N_min, bound_holds=bool(t[max(k - 1, 0)] <= T_d / N_min),
                       no_bound=None)
        else:
            at = t0 if t0 is not None else float(t[int(np.argmin(N[seg]))])
            out.update(t_bound=None, bound_holds=None,
                       no_bound=f"no finite bound: e' = 0 at t = {at:.4g} s (N = 0)")
        layer.update(_after_entry(t, s, e, edot, k, delta, law))
    out["layer"] = layer
    # The paper's reading: D from the run's tail, applied from t = 0.
    end = float(t[-1] + (t[-1] - t[-2])) if t.size > 1 else float(t[-1])
    start = 0.5 * end if tail_start is None else float(tail_start)
    D_tail = float(max_abs_tail(t, Delta, start))
    tl = boundary_layer(D_tail, k1, k2, w1, w2)
    kt = _entry_index(s, float(tl.delta))
    tail = {"tail_start": start, "D": D_tail, "delta": float(tl.delta),
            "t_entry": float(t[kt]) if kt >= 0 else None}
    if kt >= 0:
        chk = _after_entry(t, s, e, edot, kt, float(tl.delta), law)
        tail.update(max_s_over_delta=chk["max_s_over_delta"], invariant=chk["invariant"],
                    first_exit=chk["first_exit"], last_outside=chk["last_outside"])
    out["tail_layer"] = tail
    if curve:
        out["curve"] = {"theta": theta, "abs_s": np.abs(s),
                        "pure": pure_law_theta(s0, k1, k2, w1, w2)}
    return out


def reaching_report(laws: Sequence[LoopLaw], t, s, e, edot, eps, **kw) -> list[dict]:
    """:func:`loop_reaching` for every loop of a run (``Delta = -eps`` of (9)).

    Parameters
    ----------
    laws : sequence of LoopLaw
        One per loop.
    t : array_like, shape (n,)
    s, e, edot, eps : array_like, shape (n, n_loops)
        Traces of the run.
    **kw
        Passed to :func:`loop_reaching`; a ``floor`` may be one per loop (a run's settle
        bands).

    Returns
    -------
    list of dict
        One per loop, with ``loop`` (1-based).
    """
    s, e, edot, eps = (np.asarray(v, dtype=float) for v in (s, e, edot, eps))
    floors = np.broadcast_to(np.asarray(kw.pop("floor", 0.0), dtype=float), (len(laws),))
    return [{"loop": i + 1, **loop_reaching(law, t, s[:, i], e[:, i], edot[:, i], -eps[:, i],
                                            floor=float(floors[i]), **kw)}
            for i, law in enumerate(laws)]

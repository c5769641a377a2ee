"""Lemma 1 per loop of a study subject: the reaching-time figures at each loop's s(0).

For each loop of a subject (a built-in example or a user plant) with the two-power reaching law
of (15), :func:`loop_bounds` gives the figures of the corrected Lemma 1 at the loop's initial
surface value s(0) (from the plant's x0 and the reference at t = 0): the betas and exponents
of (31), the exact reaching time T(V0) of the pure law, the paper's (20), the fixed-time bound
T_inf and the crossover V0* above which (20) is no upper bound. :func:`plot_loop_bounds` draws
them against V0, one panel per loop. ``fvsafc bound EXAMPLE|FILE`` and the report use both.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.common.files import save_figure_atomic
from fvsafc.common.formatting import unit_of
from fvsafc.control.laws import surface_function
from fvsafc.model.plant import t as t_sym
from fvsafc.theory import bounds

__all__ = ["initial_surface", "loop_bounds", "plot_loop_bounds"]


def initial_surface(plant, ctrl, i: int) -> tuple[float, float, float]:
    """s(0) of loop ``i`` from the initial state and the reference, by the compiled surface.

    Parameters
    ----------
    plant : Plant
        Gives x0.
    ctrl : LoopController
        Loop ``i``'s controller (its surface and reference).
    i : int
        Loop index, from 0.

    Returns
    -------
    s0, e0, edot0 : float
        The surface (2) (or the loop's own surface) at e(0) = x_i(0) - xd(0) and
        e'(0) = x_i'(0) - xd'(0).
    """
    xd, xd1, _ = ctrl.reference_derivatives()
    e0 = plant.x0[2 * i] - float(sp.sympify(xd).subs(t_sym, 0))
    ed0 = plant.x0[2 * i + 1] - float(sp.sympify(xd1).subs(t_sym, 0))
    return float(surface_function(ctrl.surface)(e0, ed0, *ctrl.surface_params)), e0, ed0


def loop_bounds(subject, variant: str | None = None) -> list[dict]:
    """The Lemma 1 figures of every loop of ``subject`` at its s(0) (Lemma 1, (16)-(20), (31)).

    Parameters
    ----------
    subject : Example
        A built-in example or a user plant, with its FVSAFC gains.
    variant : str, optional
        The plant's variant (default: the first, nominal).

    Returns
    -------
    list of dict
        Per loop: ``loop``, ``k1, k2, omega1, omega2``, ``beta1, beta2, a, b``, ``s0``,
        ``V0``, ``exact`` (T(V0)), ``exact_to_zero`` (the same, named), ``paper`` ((20), None
        when omega1 <= 1 makes it undefined), ``fixed_time`` (T_inf), ``crossover_V0`` (V0*),
        ``paper_is_bound`` (P >= T, None when undefined).
    """
    plant = subject.plant(variant or subject.variants[0])
    rows = []
    for i, c in enumerate(subject.controllers(subject.eps_source)):
        k1, k2, w1, w2 = (float(v) for v in c.reaching_params)
        try:
            beta1, beta2, a, b = (float(v) for v in bounds.reaching_betas(k1, k2, w1, w2))
        except ParameterError as exc:
            raise ParameterError(f"loop {i + 1}: {exc}") from None
        s0, e0, ed0 = initial_surface(plant, c, i)
        V0 = 0.5 * s0 ** 2
        T = float(bounds.settling_time(V0, beta1, beta2, a, b))
        row = {"loop": i + 1, "k1": k1, "k2": k2, "omega1": w1, "omega2": w2, "beta1": beta1,
               "beta2": beta2, "a": a, "b": b, "e0": e0, "edot0": ed0, "s0": s0, "V0": V0,
               "exact": T, "paper": None, "fixed_time": None, "crossover_V0": None,
               "paper_is_bound": None}
        if a > 1:
            P = float(bounds.settling_time_paper(V0, beta1, beta2, a, b))
            row.update(paper=P, fixed_time=float(bounds.fixed_time_bound(beta1, beta2, a, b)),
                       crossover_V0=float(bounds.crossover_V0(beta1, beta2, a, b)),
                       paper_is_bound=bool(P >= T))
        rows.append(row)
    return rows


def plot_loop_bounds(rows: list[dict], path: str | os.PathLike, *, title: str = "",
                     units: Sequence[str] = ()):
    """T(V0), the paper's P(V0) and T_inf against V0, one panel per loop, V0* and s(0) marked.

    Parameters
    ----------
    rows : list of dict
        From :func:`loop_bounds`.
    path : path-like
        The figure file (its suffix gives the format); written atomically.
    title : str
        Figure title.
    units : sequence of str, optional
        The unit of each loop's output, the unit of its surface s (2): s(0) is written in it
        and V0 = s(0)^2/2 in its square (loops may differ). Empty: none.

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.figure import Figure

    n = len(rows)
    fig = Figure(figsize=(5.2 * n, 4.2), dpi=110, layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    for k, (ax, r) in enumerate(zip(axes, rows)):
        unit = units[k] if k < len(units) else ""
        su = f" {unit}" if unit else ""
        beta = (r["beta1"], r["beta2"], r["a"], r["b"])
        anchors = [v for v in (r["V0"], r["crossover_V0"]) if v and math.isfinite(v)] or [1.0]
        V = np.logspace(math.log10(max(min(anchors) * 1e-4, 1e-300)),
                        math.log10(min(max(anchors) * 1e4, 1e300)), 400)
        ax.loglog(V, bounds.settling_time(V, *beta), label="exact T(V0) (corrected Lemma 1)")
        if r["paper"] is not None:
            ax.loglog(V, bounds.settling_time_paper(V, *beta), "--", label="paper's (20) P(V0)")
            ax.axhline(r["fixed_time"], color="k", lw=0.8, ls=":",
                       label=r"fixed-time bound $T_\infty$")
            ax.axvline(r["crossover_V0"], color="tab:red", lw=0.8,
                       label=f"crossover V0* = {r['crossover_V0']:.3g}"
                       + (f" {unit_of(unit, power=2)}" if unit else ""))
        if r["V0"] > 0:
            ax.plot([r["V0"]], [r["exact"]], "o", color="tab:green",
                    label=f"this loop: s(0) = {r['s0']:.3g}{su}")
        else:
            # s(0) = 0: V0 = 0 has no place on the log axis; say so rather than leave the
            # panel without the loop's own point and no word why.
            ax.plot([], [], " ", label="this loop: s(0) = 0, T = 0 (V0 = 0, off the log axis)")
        ax.set_xlabel(r"$V_0 = s_0^2/2$" + (f" [{unit_of(unit, power=2)}]" if unit else ""))
        ax.set_ylabel("reaching time [s]")
        ax.set_title(f"loop {r['loop']}: k1 = {r['k1']:g}, k2 = {r['k2']:g}, "
                     rf"$\omega$ = ({r['omega1']:g}, {r['omega2']:g})", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return save_figure_atomic(fig, path)

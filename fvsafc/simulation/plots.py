"""Figures of closed-loop runs: the paper's panels (tracking, error, surface, control).

:func:`run_figure` returns one panel as a matplotlib Figure (what ``SimResult.plot()`` and a
notebook want); :func:`plot_run` writes all four. No backend is chosen here: a notebook keeps
its inline backend, and the command line picks Agg itself (:func:`fvsafc.cli.main`). Every
file is written atomically (:func:`fvsafc.common.files.write_atomic`), so an interrupted run
never leaves a half-written figure; the format follows ``fmt`` (``png``, ``svg``, ``pdf``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from itertools import zip_longest
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fvsafc.common.checks import sequence
from fvsafc.common.errors import ParameterError
from fvsafc.common.files import write_atomic
from fvsafc.common.formatting import in_unit
from fvsafc.simulation.export import output_units
from fvsafc.simulation.figure_layout import SpacedLocator, legend_clear_of_insets
from fvsafc.simulation.reaching import surface_per_s
from fvsafc.simulation.signals import DEFAULT_BAND, checked_band, loop_bands

__all__ = ["save_figure", "plot_run", "run_figure", "run_band", "symlog_axis", "zoom_window",
           "control_axis", "control_law_label", "quiet_corner", "quiet_corners", "PANELS",
           "FIGURE_FORMATS", "CONTROL_DYNAMIC_RANGE"]

PANELS = ("tracking", "error", "surface", "control")
#: Formats of the written figures: raster for the report, vector for papers.
FIGURE_FORMATS = ("png", "svg", "pdf")
#: Shortest settled tail (a fraction of the run) the error panel zooms on in an inset.
INSET_MIN_SPAN = 0.1


def check_format(fmt: str) -> str:
    """``fmt`` lower-cased if it is one of :data:`FIGURE_FORMATS`.

    Parameters
    ----------
    fmt : str
        ``png``, ``svg`` or ``pdf`` (a leading dot is allowed).

    Returns
    -------
    str

    Raises
    ------
    ParameterError
        For another format.
    """
    out = str(fmt).lower().lstrip(".")
    if out not in FIGURE_FORMATS:
        raise ParameterError(f"figure format must be one of {', '.join(FIGURE_FORMATS)}, "
                             f"got {fmt!r}")
    return out


def save_figure(fig, path: str | os.PathLike, *, fmt: str = "png") -> Path:
    """Save ``fig`` to ``path`` atomically in format ``fmt`` and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (closed afterwards, also on error).
    path : str or path-like
        Destination.
    fmt : str
        ``png`` (110 dpi), ``svg`` or ``pdf`` (:data:`FIGURE_FORMATS`).

    Returns
    -------
    Path
        The destination.
    """
    fmt = check_format(fmt)
    # Vector files embed no date and SVG ids come from a fixed salt, so a rerun with the same
    # numbers writes the same bytes.
    meta = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[fmt]
    try:
        with plt.rc_context({"svg.hashsalt": "fvsafc"}):
            return write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, dpi=110,
                                                             bbox_inches="tight", metadata=meta),
                                binary=True, parents=True)
    finally:
        plt.close(fig)


def symlog_axis(ax, linthresh: float, *, linscale: float = 1.0) -> None:
    """Symmetric log y-axis with ticks at 0 and at whole decades beyond ``linthresh`` only,
    so no labels crowd inside the linear band, and a label's height free between neighbours.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (changed in place).
    linthresh : float
        Half-width of the linear band around 0.
    linscale : float
        Width of the linear band in decades.

    Returns
    -------
    None
        The axis stays linear, with its own ticks, when the data reaches no whole decade
        beyond ``linthresh``. Where two decades would leave less than a label's height
        between their labels on the drawn axis (a short panel whose data ends just past a
        decade: ``-10^{-2}`` and ``-10^{-1}`` nearly stacked), the one nearer 0 is left out
        (:class:`~fvsafc.simulation.figure_layout.SpacedLocator`): 0 and the outermost
        decades say how far the data reaches.
    """
    from matplotlib.ticker import FixedLocator

    lo, hi = ax.get_ylim()
    top = max(abs(lo), abs(hi), linthresh)
    first = int(np.ceil(np.log10(linthresh * 1.0000001)))
    decades = [10.0 ** k for k in range(first, int(np.floor(np.log10(top))) + 1)]
    if not decades:
        # Everything lies within a decade of the band: a symlog axis would carry the single
        # tick 0, and the data is (nearly) linear there anyway.
        return
    ax.set_yscale("symlog", linthresh=linthresh, linscale=linscale)
    # Candidates by importance: 0, then the decades from the outermost in.
    ticks = [0.0, *(s * d for d in reversed(decades) for s in (1.0, -1.0))]
    ax.yaxis.set_major_locator(SpacedLocator(ticks))
    ax.yaxis.set_minor_locator(FixedLocator([]))


#: A control trace whose peak |u| is below this many times its bulk (the 95th percentile of
#: |u|) is drawn on a linear axis: a log axis only pays where the data spans decades.
CONTROL_DYNAMIC_RANGE = 20.0
#: Free space between neighbouring labels of a control axis, in label heights: none beyond
#: the label's own (:data:`~fvsafc.simulation.figure_layout.LABEL_HEIGHT_EM`), as its
#: magnitudes are read off many ticks.
CONTROL_LABEL_GAP = 0.0
#: A symlog control axis reaches this factor beyond the trace's extremes outside its band.
SYMLOG_MARGIN = 10.0 ** 0.15
#: The controllers of the FVSAFC family whose law is (15) on surface (2).
_PAPER_PAIR = ("fast_terminal", "two_power")
_FAMILY_OF_15 = frozenset({"fvsafc", "fvsafc-tuned", "fvsafc-gd"})


def control_law_label(result) -> str:
    """How the control panel's title names the law of a run.

    Parameters
    ----------
    result : SimResult
        The run; its ``laws`` (one surface and reaching law per loop) name the law, else its
        ``controllers``.

    Returns
    -------
    str
        ``"(15)"`` where every loop runs the paper's law (surface (2), two-power reaching law
        (15)); else the surface and reaching law of each loop (e.g. ``"linear surface,
        saturation reaching"``), or, without laws, the empty string.
    """
    laws = tuple(getattr(result, "laws", ()) or ())
    if not laws:
        names = set(getattr(result, "controllers", ()))
        return "(15)" if names and names <= _FAMILY_OF_15 else ""
    pairs = list(dict.fromkeys((law.surface, law.reaching) for law in laws))
    if pairs == [_PAPER_PAIR]:
        return "(15)"
    return "; ".join(f"{surface.replace('_', '-')} surface, {reaching.replace('_', '-')} "
                     f"reaching" for surface, reaching in pairs)


def _nice_up(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is >= ``x`` > 0."""
    power = 10.0 ** np.floor(np.log10(x))
    return float(next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= x * 0.9999999))


def control_axis(ax, u: np.ndarray) -> list[float]:
    """Scale and ticks of a control panel's y axis, chosen from the trace ``u`` it shows.

    A trace within :data:`CONTROL_DYNAMIC_RANGE` of its bulk gets a linear axis; one with
    peaks decades above its bulk a symmetric-log axis whose linear band holds the bulk
    (``linthresh`` from the data), with linear ticks in the band and decades beyond, so the
    bulk's size stays readable. Either way a sign the trace takes carries a tick: the limits
    are widened to the first tick on that side of 0. The ticks are thinned each time the axis
    is drawn, after the figure's layout has sized it, so that no labels run into each other
    (:class:`~fvsafc.simulation.figure_layout.SpacedLocator`): 0 and the first tick of each
    sign first, a linear axis' others from 0 outwards so that those left stay evenly spaced.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes holding the trace (changed in place).
    u : ndarray (n,)
        The trace; non-finite samples are ignored.

    Returns
    -------
    list of float
        The major ticks within the axis limits at the axes' present size (matplotlib's own
        when ``u`` holds no finite sample or is constant).
    """
    from matplotlib.ticker import FuncFormatter, MaxNLocator, SymmetricalLogLocator

    vals = np.asarray(u, dtype=float).ravel()
    vals = vals[np.isfinite(vals)]
    if vals.size == 0 or np.ptp(vals) == 0.0:
        return [float(v) for v in ax.get_yticks()]
    lo, hi = float(vals.min()), float(vals.max())
    mags = np.abs(vals)
    top, bulk = float(mags.max()), float(np.percentile(mags, 95))
    nice = MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10])
    if bulk > 0.0 and top >= CONTROL_DYNAMIC_RANGE * bulk:
        linthresh = _nice_up(bulk)
        span = float(np.log10(top / linthresh))
        ax.set_yscale("symlog", linthresh=linthresh, linscale=max(1.0, span))
        band = [float(v) for v in MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10])
                .tick_values(-linthresh, linthresh) if abs(v) <= linthresh * 1.0000001]
        # Limits a seventh of a decade beyond the data (matplotlib's margins, taken in the
        # symlog coordinates, reached a decade past a peak of 3e4); within the linear band,
        # 15 % of it.
        bottom, upper = (v * SYMLOG_MARGIN if abs(v) > linthresh
                         else v + side * 0.15 * linthresh for v, side in ((lo, -1.0), (hi, 1.0)))
        reach = max(abs(bottom), abs(upper))
        decades = [10.0 ** k for k in range(int(np.floor(np.log10(linthresh))) + 1,
                                            int(np.floor(np.log10(reach))) + 1)]
        # 0 and the band's first ticks first; then its edges, the decades in the limits from
        # the outermost of each sign in (how far u reaches) and the band's other ticks, each
        # kept at draw time where its label keeps clear of those before it.
        near = min(v for v in band if v > 0)
        pos = [d for d in reversed(decades) if d <= upper]
        neg = [-d for d in reversed(decades) if -d >= bottom]
        outer = [v for pair in zip_longest(pos, neg) for v in pair if v is not None]
        ticks = list(dict.fromkeys([0.0, near, -near, linthresh, -linthresh, *outer,
                                    *sorted(band, key=abs)]))
        step = near
        ax.yaxis.set_minor_locator(SymmetricalLogLocator(linthresh=linthresh, base=10.0,
                                                         subs=np.arange(2.0, 10.0)))
        ax.yaxis.set_major_formatter(FuncFormatter(
            lambda v, _: f"{v:g}".replace("-", "\N{MINUS SIGN}")))
        pad = 0.15 * step
    else:
        ticks = [float(v) for v in nice.tick_values(lo, hi)]
        step = ticks[1] - ticks[0]
        bottom, upper = ax.get_ylim()
        pad = 0.05 * (max(hi, step) - min(lo, -step))
        grid = step * np.arange(np.floor(min(lo, -step) / step) - 1,
                                np.ceil(max(hi, step) / step) + 2)
        # From 0 outwards: thinned at draw time, the ticks left stay evenly spaced.
        ticks = sorted((float(v) for v in grid), key=abs)
    # A sign the trace takes gets its first tick inside the limits.
    if lo < 0.0 and not any(bottom <= v < 0.0 for v in ticks):
        bottom = -step - pad
    if hi > 0.0 and not any(0.0 < v <= upper for v in ticks):
        upper = step + pad
    ax.set_ylim(bottom, upper)
    ax.yaxis.set_major_locator(SpacedLocator(ticks, gap=CONTROL_LABEL_GAP))
    return [float(v) for v in ax.yaxis.get_major_locator()()]


def zoom_window(t: np.ndarray, sig: np.ndarray, band: float, *, factor: float = 20.0
                ) -> tuple[float, float, float] | None:
    """Where a trace stays within ``factor * band`` up to the end: the window of its inset.

    Parameters
    ----------
    t : ndarray (n,)
        Times.
    sig : ndarray (n,)
        The trace.
    band : float
        The Table-1 band.
    factor : float
        The inset shows the tail inside ``factor * band``.

    Returns
    -------
    (t0, t1, ylim) or None
        From the first instant after which ``|sig| <= factor * band`` holds to the end, with
        ``ylim`` the largest ``|sig|`` there (at least ``band``); None if the trace never
        settles there or holds fewer than two samples in the window, so no inset zooms on an
        empty window.
    """
    outside = np.flatnonzero(~(np.abs(sig) <= factor * band))
    first = 0 if outside.size == 0 else int(outside[-1]) + 1
    if t.size - first < 2:
        return None
    tail = np.abs(sig[first:])
    return float(t[first]), float(t[-1]), max(float(tail.max()), band)


def quiet_corner(ax, *series: tuple[np.ndarray, np.ndarray]) -> str:
    """The corner of ``ax`` that fewest of the samples fall in: the legend's place, off the
    trace (an error that settles at the top of its axis ran under a legend fixed in the upper
    right; a trace that fills both right-hand corners, such as an oscillation to the end of
    the run, leaves the legend a left-hand one).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes with the traces drawn (their limits final: any scale applies).
    *series : (ndarray, ndarray)
        The traces' (t, y) samples.

    Returns
    -------
    str
        The first of :func:`quiet_corners`.
    """
    return quiet_corners(ax, *series)[0]


def quiet_corners(ax, *series: tuple[np.ndarray, np.ndarray]) -> list[str]:
    """The four corners of ``ax``, from the one fewest of the samples fall in to the busiest.

    Each corner is the outer 40 % of the axes' width by 30 % of its height. The right-hand
    corners come first, the upper before the lower: a left-hand corner comes before a
    right-hand one only where fewer samples fall in it.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes with the traces drawn (their limits final: any scale applies).
    *series : (ndarray, ndarray)
        The traces' (t, y) samples.

    Returns
    -------
    list of str
        ``loc`` values of :meth:`matplotlib.axes.Axes.legend` among ``"upper right"``,
        ``"lower right"``, ``"upper left"`` and ``"lower left"``, in that order on a tie.
    """
    ax.get_xlim(), ax.get_ylim()   # settle a pending autoscale before mapping the samples
    to_axes = ax.transData + ax.transAxes.inverted()
    corners = {"upper right": 0, "lower right": 0, "upper left": 0, "lower left": 0}
    for t, y in series:
        keep = np.isfinite(t) & np.isfinite(y)
        if not keep.any():
            continue
        fx, fy = to_axes.transform(np.column_stack([t[keep], y[keep]])).T
        for name, side in (("right", fx > 0.6), ("left", fx < 0.4)):
            corners[f"upper {name}"] += int(np.sum(side & (fy > 0.7)))
            corners[f"lower {name}"] += int(np.sum(side & (fy < 0.3)))
    return sorted(corners, key=corners.get)   # stable: ties keep the order above


def run_band(result, band=None) -> np.ndarray:
    """The band of each loop to draw on a run's panels: ``band`` if given, else the run's own.

    Parameters
    ----------
    result : SimResult
        The run; its ``metrics.band`` is the settle band its metrics were computed with
        (``simulation.band`` of an experiment file), shared or one per loop.
    band : float or sequence of float, optional
        An explicit band, shared or one per loop.

    Returns
    -------
    ndarray, shape (n_loops,)
        ``band``, else the run's band, else Table 1's 5e-3 (a result without metrics).

    Raises
    ------
    ParameterError
        For a ``band`` that is not a finite number > 0, or not one per loop.
    """
    n = result.e.shape[1]
    if band is None:
        band = getattr(getattr(result, "metrics", None), "band", None)
    return loop_bands(DEFAULT_BAND if band is None else checked_band(band, n), n)


def run_figure(result, panel: str = "tracking", *, band: float | Sequence[float] | None = None,
               loop_names: Sequence[str] | None = None, unit: str | None = None):
    """One panel of a :class:`~fvsafc.simulation.result.SimResult` as a matplotlib Figure.

    Parameters
    ----------
    result : SimResult
        The run (a failed run plots the samples it holds).
    panel : str
        One of :data:`PANELS`: tracking (``x_i`` against ``xd_i``), error (``e_i``, ``e_i'``
        with an inset on the settled tail), surface (2) and control (the law run, e.g.
        (15): :func:`control_law_label`; axis by :func:`control_axis`).
    band : float or sequence of float, optional
        Band drawn on the error and surface panels (shared, or one per loop); by default the
        run's own settle band (:func:`run_band`), the one its settle times were measured
        against.
    loop_names : sequence of str, optional
        Panel labels (default ``loop 1``, ...).
    unit : str, optional
        Unit of every loop's output; by default each loop's of the run (its plant's ``units``,
        ``rad`` in both examples), and no unit where the plant states none.

    Returns
    -------
    matplotlib.figure.Figure
        Left open: show it, save it (:func:`save_figure`) or close it.

    Raises
    ------
    ParameterError
        For an unknown panel, a band that is not a finite number > 0, ``loop_names`` not one
        text per loop, or a unit a plant's ``units`` would refuse.
    """
    if panel not in PANELS:
        raise ParameterError(f"panel must be one of {', '.join(PANELS)}, got {panel!r}")
    bands = run_band(result, band)
    n = result.e.shape[1]
    if loop_names is None:
        names = [f"loop {i + 1}" for i in range(n)]
    else:
        names = list(sequence("loop_names", loop_names))
        if len(names) != n or not all(isinstance(x, str) for x in names):
            raise ParameterError(f"loop_names must hold one text per loop ({n}), got "
                                 f"{loop_names!r}")
    units = output_units(result, unit, n)
    t = result.t
    title = f"{result.plant} / {', '.join(dict.fromkeys(result.controllers))}"
    if panel == "tracking":
        fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n), sharex=True, squeeze=False)
        for i, ax in enumerate(axes[:, 0]):
            ax.plot(t, result.xd[:, i], "k--", lw=1.2, label="desired $x_d$")
            ax.plot(t, result.x[:, 2 * i], lw=1.2, label="actual $x$")
            ax.set_ylabel(in_unit(names[i], units[i]))
            ax.legend(loc=quiet_corner(ax, (t, result.xd[:, i]), (t, result.x[:, 2 * i])),
                      fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("time [s]")
        axes[0, 0].set_title(f"Tracking - {title}")
        return fig
    if panel == "error":
        # Constrained: the right column's y label and ticks (e' can need wide labels such as
        # -0.0025) get their own room instead of running into the left column.
        fig, axes = plt.subplots(n, 2, figsize=(10, 2.6 * n), sharex=True, squeeze=False,
                                 layout="constrained")
        for i in range(n):
            band = float(bands[i])
            panels = ((result.e, "e", 0), (result.edot, "e'", 1))
            for j, (sig, lab, per_s) in enumerate(panels):
                ax = axes[i, j]
                ax.plot(t, sig[:, i], lw=1.0, label=f"${lab}_{i + 1}$")
                ax.axhspan(-band, band, color="tab:green", alpha=0.25, label=f"|.| <= {band:g}")
                ax.set_ylabel(in_unit(f"{lab} {names[i]}", units[i], per_s))
                ax.grid(alpha=0.3)
                # The inset is no sample but covers the trace: the legend keeps off it too.
                legend_clear_of_insets(ax.legend(fontsize=8), quiet_corners(ax, (t, sig[:, i])))
                # The tightest tail that holds data: near the band if the trace settles
                # there, else within 20 bands.
                window = zoom_window(t, sig[:, i], band, factor=3.0)
                if window is None or window[1] - window[0] < 0.2 * (t[-1] - t[0]):
                    window = zoom_window(t, sig[:, i], band) or window
                if window is None or window[1] - window[0] < INSET_MIN_SPAN * (t[-1] - t[0]):
                    continue   # no settled tail, or one too short to read: no inset over it
                t0, t1, top = window
                if t0 <= t[0]:
                    continue   # the whole run is the window: the panel itself is the zoom
                inset = ax.inset_axes([0.42, 0.3, 0.38, 0.38])
                keep = t >= t0
                inset.plot(t[keep], sig[keep, i], lw=0.8)
                inset.axhspan(-band, band, color="tab:green", alpha=0.25)
                inset.set_xlim(t0, t1)
                inset.set_ylim(-1.1 * top, 1.1 * top)
                inset.tick_params(labelsize=6)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        axes[0, 0].set_title(f"Tracking errors - {title}")
        return fig
    if panel == "surface":
        fig, axes = plt.subplots(n, 1, figsize=(8, 2.4 * n), sharex=True, squeeze=False)
        for i, ax in enumerate(axes[:, 0]):
            band = float(bands[i])
            ax.plot(t, result.s[:, i], lw=1.0, label=f"$s_{i + 1}$")
            ax.axhspan(-band, band, color="tab:green", alpha=0.25, label=f"|s| <= {band:g}")
            delta = None if result.delta is None else result.delta[i]
            if delta is not None and np.isfinite(delta) and delta != band:
                # A saturation law's layer is its width Phi, not delta of (33)-(34).
                sat = bool(result.laws) and result.laws[i].reaching == "saturation"
                ax.axhline(delta, color="tab:red", ls=":", lw=1,
                           label=r"$\Phi$" if sat else r"$\delta$")
                ax.axhline(-delta, color="tab:red", ls=":", lw=1)
            law = result.laws[i] if result.laws else None
            ax.set_ylabel(in_unit(f"s {names[i]}", units[i], surface_per_s(law)))
            symlog_axis(ax, band)
            ax.grid(alpha=0.3)
            ax.legend(loc=quiet_corner(ax, (t, result.s[:, i])), fontsize=8)
        axes[-1, 0].set_xlabel("time [s]")
        surfaces = sorted({law.surface for law in result.laws}) or ["fast_terminal"]
        which = "(2)" if surfaces == ["fast_terminal"] else ", ".join(surfaces)
        axes[0, 0].set_title(f"Sliding surface {which} - {title}")
        return fig
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.4 * n), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, result.u[:, i], lw=0.8, label=f"$u_{i + 1}$")
        # Plain text (a unit is never markup): /s^2 as /s² on the axis.
        ax.set_ylabel(in_unit(f"u {names[i]}", units[i], 2).replace("/s^2", "/s²"))
        control_axis(ax, result.u[:, i])
        ax.grid(alpha=0.3)
        ax.legend(loc=quiet_corner(ax, (t, result.u[:, i])), fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    law = control_law_label(result)
    named = law if law in ("", "(15)") else f"({law})"   # the law run, in brackets as (15)
    axes[0, 0].set_title(f"Control input {named} - {title}" if named
                         else f"Control input - {title}")
    return fig


def plot_run(result, out_dir: str | os.PathLike, *, prefix: str = "",
             band: float | Sequence[float] | None = None,
             loop_names: Sequence[str] | None = None, unit: str | None = None,
             fmt: str = "png") -> list[Path]:
    """Write the four panels of a :class:`~fvsafc.simulation.result.SimResult` as files.

    Parameters
    ----------
    result : SimResult
        The run (a failed run plots the samples it holds).
    out_dir : str or path-like
        Folder of the figures (created).
    prefix : str
        Prefix of the file names.
    band : float or sequence of float, optional
        Band drawn on the error and surface panels, shared or one per loop; by default the
        run's own (:func:`run_band`).
    loop_names : sequence of str, optional
        Panel labels (default ``loop 1``, ...).
    unit : str, optional
        As in :func:`run_figure`.
    fmt : str
        File format, one of :data:`FIGURE_FORMATS`; also the suffix.

    Returns
    -------
    list of Path
        ``<prefix>tracking.<fmt>``, ``error``, ``surface``, ``control``.
    """
    fmt = check_format(fmt)
    out_dir = Path(out_dir)
    return [save_figure(run_figure(result, panel, band=band, loop_names=loop_names, unit=unit),
                        out_dir / f"{prefix}{panel}.{fmt}", fmt=fmt) for panel in PANELS]

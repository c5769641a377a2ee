"""Ticks and legends that stay readable: tick labels that do not run into each other and
legends that do not cover the bars of a histogram.

:func:`readable_linear_ticks` gives a linear axis few ticks with short labels. The others are
decided where the figure's geometry is known: :class:`SpacedLocator` thins its ticks each
time the axis is drawn (after a tight or constrained layout has sized the axes, at the
resolution the file is written with), :func:`legend_clear_of_insets` moves a legend off the
insets of its axes each time they are drawn, and :func:`legend_clear_of_bars` measures the
legend it drew before it sets the y-limit that keeps the bars below it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.artist import Artist
from matplotlib.ticker import Locator, MaxNLocator, ScalarFormatter
from matplotlib.transforms import Bbox

__all__ = ["SpacedLocator", "readable_linear_ticks", "legend_clear_of_bars",
           "legend_clear_of_insets", "LABEL_HEIGHT_EM", "LEGEND_CLEARANCE"]

#: Height of a tick label in font sizes: a label ``10^{-2}`` stands about 1.3 font sizes tall
#: (its exponent is raised).
LABEL_HEIGHT_EM = 1.3
#: Room between a legend and the highest bar under it, as a fraction of the axes' height.
LEGEND_CLEARANCE = 0.03


class SpacedLocator(Locator):
    """Fixed candidate ticks of a y axis, thinned at each draw so that neighbouring labels
    keep clear of each other.

    A symmetric-log axis puts a whole decade beyond its linear band as far from the next one as
    the band is wide (``linscale``): on a short panel ``-10^{-2}`` and ``-10^{-1}`` were drawn
    almost on top of each other. The candidates are taken in the order given, and one is kept
    only where its place on the axis leaves ``gap`` label heights (:data:`LABEL_HEIGHT_EM` font
    sizes of the tick labels) of free space to every tick kept before it, so the order says
    which ticks matter most. On a panel too short for two ticks that far apart, the labels
    are only kept from overlapping.

    Parameters
    ----------
    ticks : sequence of float
        The candidates, the most important first.
    gap : float
        Free space between two neighbouring labels, in label heights.
    """

    def __init__(self, ticks: Sequence[float], *, gap: float = 1.0) -> None:
        self.ticks = [float(v) for v in ticks]
        self.gap = float(gap)

    def __call__(self) -> list[float]:
        return self.tick_values(*self.axis.get_view_interval())

    def tick_values(self, vmin: float, vmax: float) -> list[float]:
        """The candidates within ``[vmin, vmax]`` that keep their distance, in increasing order.

        Parameters
        ----------
        vmin, vmax : float
            The view limits (either order).

        Returns
        -------
        list of float
            Without an axis attached (nothing to measure), every candidate in the limits.
        """
        lo, hi = sorted((float(vmin), float(vmax)))
        inside = [v for v in self.ticks if lo <= v <= hi]
        axis = getattr(self, "axis", None)
        if axis is None or axis.axes is None or len(inside) < 2:
            return sorted(inside)
        ax = axis.axes
        # The label's font size: majorTicks builds a tick without asking this locator again.
        size = axis.majorTicks[0].label1.get_fontsize()
        height = LABEL_HEIGHT_EM * size * ax.figure.dpi / 72.0
        x_mid = float(np.mean(ax.get_xlim()))
        pos = ax.transData.transform(np.column_stack([np.full(len(inside), x_mid), inside]))[:, 1]
        # Centres one label height plus the free space apart; on a panel too short for two
        # ticks so, labels that merely do not overlap rather than a lone 0.
        for gap in (1.0 + self.gap, 1.0):
            kept: list[tuple[float, float]] = []
            for v, p in zip(inside, pos):
                if all(abs(p - q) >= gap * height for _, q in kept):
                    kept.append((v, p))
            if len(kept) >= 2:
                break
        return sorted(v for v, _ in kept)


def readable_linear_ticks(axis, *, nbins: int = 6) -> None:
    """At most ``nbins + 1`` ticks on a linear axis, with labels short whatever its range.

    matplotlib's own locator fits its number of ticks to the axis length, not to the labels'
    width: an N-time axis of 0 .. 0.02 read ``0.00000.00250.0050...0.0200``, nine labels of six
    characters running into each other.

    Parameters
    ----------
    axis : matplotlib.axis.Axis
        The axis (``ax.xaxis`` or ``ax.yaxis``; changed in place).
    nbins : int
        Most intervals between ticks, at steps of 1, 2, 2.5 or 5 times a power of ten.

    Returns
    -------
    None
        Values of a magnitude below 1e-3 or from 1e4 on are written as mantissas with one
        common power of ten beside the axis (``×10⁻⁴``), so no label grows beyond a few digits.
    """
    axis.set_major_locator(MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10]))
    formatter = ScalarFormatter(useMathText=True)
    formatter.set_powerlimits((-3, 4))
    axis.set_major_formatter(formatter)


def legend_clear_of_bars(ax, edges: np.ndarray, counts: Sequence[np.ndarray], *,
                         vlines: Sequence[float] = (), **legend_kw):
    """The legend of a histogram in an upper corner, above every bar beneath it and off the
    vertical lines drawn across the axes.

    The upper corner over the lower bars comes first (the right one on a tie): the legend is
    drawn there and measured, and where no line crosses it, the top of the y-axis is raised
    until the highest bar under it ends :data:`LEGEND_CLEARANCE` of the axes below it. Where
    a line crosses it there, or it is too tall to stand above the bars (it would leave them
    under a tenth of the axes), the other upper corner is tried, and failing both it goes
    beside the axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes holding the histogram (its x-limits final, its x- and y-axes linear).
    edges : ndarray (n + 1,)
        The bins' edges, shared by all histograms drawn.
    counts : sequence of ndarray (n,)
        Each histogram's bar heights.
    vlines : sequence of float
        Where vertical lines cross the whole axes (a bound at ratio 1): the legend stays off.
    **legend_kw
        Passed on to :meth:`matplotlib.axes.Axes.legend` (not ``loc``).

    Returns
    -------
    matplotlib.legend.Legend
    """
    edges = np.asarray(edges, float)
    heights = (np.max(np.vstack([np.asarray(c, float) for c in counts]), axis=0)
               if len(counts) else np.zeros(len(edges) - 1))
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    top = max(y1, float(heights.max(initial=y0)))

    def under(a: float, b: float) -> float:
        """The highest bar reaching into the data x-range [a, b]."""
        over = (edges[1:] > a) & (edges[:-1] < b)
        return float(heights[over].max(initial=y0))

    width = x1 - x0
    left, right = under(x0, x0 + 0.5 * width), under(x1 - 0.5 * width, x1)
    for loc in ("upper left", "upper right")[::1 if left < right else -1]:
        legend = ax.legend(loc=loc, **legend_kw)
        box = legend.get_window_extent().transformed(ax.transAxes.inverted())
        a, b = x0 + width * box.x0, x0 + width * box.x1
        room = box.y0 - LEGEND_CLEARANCE
        if room >= 0.1 and not any(a <= v <= b for v in vlines):
            ax.set_ylim(y0, max(top, y0 + (under(a, b) - y0) / room))
            return legend
        legend.remove()
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                     **legend_kw)


class _InsetDodger(Artist):
    """Drawn first in its axes (lowest zorder): puts the legend in the first of its corners
    where it touches no inset, with the axes and insets where the drawn figure has them."""

    zorder = -np.inf

    def __init__(self, legend, corners: Sequence[str]) -> None:
        super().__init__()
        self.legend, self.corners, self.loc = legend, list(corners), corners[0]
        self.set_in_layout(False)

    def draw(self, renderer) -> None:
        legend, ax = self.legend, self.legend.axes
        if legend is not ax.get_legend() or not legend.get_visible():
            return
        fig = ax.get_figure(root=False)
        # An inset's position is set by its locator when it is drawn, after this: ask the
        # locator for the place it is about to take.
        insets = [(c.get_axes_locator()(c, renderer) if c.get_axes_locator()
                   else c.get_position()).transformed(fig.transSubfigure)
                  for c in ax.child_axes if c.get_visible()]
        box = legend.get_window_extent(renderer)
        frame = legend.get_bbox_to_anchor()
        pad = legend.borderaxespad * renderer.points_to_pixels(legend.prop.get_size_in_points())

        def at(loc: str) -> Bbox:
            vertical, horizontal = loc.split()
            x0 = frame.x1 - pad - box.width if horizontal == "right" else frame.x0 + pad
            y0 = frame.y1 - pad - box.height if vertical == "upper" else frame.y0 + pad
            return Bbox.from_bounds(x0, y0, box.width, box.height)

        free = [loc for loc in self.corners if not any(at(loc).overlaps(b) for b in insets)]
        loc = (free or self.corners)[0]
        if loc != self.loc:   # unchanged: nothing made stale while drawing
            self.loc = loc
            legend.set_loc(loc)


def legend_clear_of_insets(legend, corners: Sequence[str]):
    """Keep ``legend`` off the insets of its axes: at each draw it takes the first of
    ``corners`` where its box touches no inset's.

    A legend placed by the samples alone (:func:`fvsafc.simulation.plots.quiet_corner`) could
    run into an inset, which covers no sample of the axes' own traces. The choice is made
    when the figure is drawn, after its layout has sized the axes (a legend of fixed font
    size takes more of a shorter axes), so a resized figure moves the legend again.

    Parameters
    ----------
    legend : matplotlib.legend.Legend
        The legend of an axes.
    corners : sequence of str
        Its candidate places, the preferred first: ``"upper right"``, ``"lower right"``,
        ``"upper left"`` or ``"lower left"``. Where it touches an inset in each, it takes
        the first.

    Returns
    -------
    matplotlib.legend.Legend
        ``legend``, put in ``corners[0]`` until the figure is drawn.
    """
    legend.set_loc(corners[0])
    legend.axes.add_artist(_InsetDodger(legend, corners))
    return legend

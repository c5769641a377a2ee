"""Ticks that stay readable: tick labels that do not run into each other.

:func:`readable_linear_ticks` gives a linear axis few ticks with short labels.
:class:`SpacedLocator` thins its ticks where the figure's geometry is known, each time the
axis is drawn (after a tight or constrained layout has sized the axes, at the resolution the
file is written with).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.ticker import Locator, MaxNLocator, ScalarFormatter

__all__ = ["SpacedLocator", "readable_linear_ticks", "LABEL_HEIGHT_EM"]

#: Height of a tick label in font sizes: a label ``10^{-2}`` stands about 1.3 font sizes tall
#: (its exponent is raised).
LABEL_HEIGHT_EM = 1.3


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

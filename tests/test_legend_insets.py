"""The error panel's legends keep off its zoom insets, whatever size the figure is drawn at."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from fvsafc.simulation.plots import run_figure


def _one_loop() -> SimpleNamespace:
    """A one-loop run whose e and e' settle early: each panel gets an inset on its tail."""
    t = np.linspace(0.0, 10.0, 2001)
    e = np.exp(-3.0 * t)[:, None]
    edot = -3.0 * e + 0.004 * np.sin(40.0 * t)[:, None]
    return SimpleNamespace(t=t, e=e, edot=edot, plant="p", controllers=("fvsafc",),
                           units=("rad",), metrics=SimpleNamespace(band=5e-3))


def _touching(fig) -> list[str]:
    """The y labels of the axes whose legend's box meets one of their insets' on the canvas."""
    fig.canvas.draw()
    with_inset = [ax for ax in fig.axes if ax.child_axes]
    assert len(with_inset) == 2
    return [ax.get_ylabel() for ax in with_inset for inset in ax.child_axes
            if ax.get_legend().get_window_extent().overlaps(inset.get_window_extent())]


@pytest.mark.parametrize("height", [2.6, 2.0, 1.8])
def test_no_legend_touches_an_inset(height):
    # A one-loop figure drawn 2 in tall (a notebook row): the legends of e and e', placed by
    # the samples alone in the right-hand corners, ran into the insets below them.
    fig = run_figure(_one_loop(), "error")
    fig.set_size_inches(10.0, height)
    fig.set_dpi(110)                   # as written
    try:
        assert not _touching(fig), height
    finally:
        plt.close(fig)


def test_a_resized_figure_moves_its_legend_again():
    # The place is chosen at each draw: off the insets when shrunk, and back at its own size
    # in the emptiest corner again, the right-hand one clear of the inset.
    fig = run_figure(_one_loop(), "error")
    size = fig.get_size_inches().copy()
    try:
        fig.set_size_inches(10.0, 1.8)
        assert not _touching(fig)
        fig.set_size_inches(*size)
        assert not _touching(fig)
        assert [ax.get_legend()._loc for ax in fig.axes] == [1, 4]   # upper / lower right
    finally:
        plt.close(fig)

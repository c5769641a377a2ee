"""The error panel's two columns keep apart: the right column's y label and tick labels (e' in
wide ticks such as -0.0075) had run into the left column's axes, over its data and legend,
because the figure had no layout (``fvsafc simulate FILE --plot DIR``, ``*_error.png``)."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np

from fvsafc.simulation.plots import run_figure


def _run(n: int) -> SimpleNamespace:
    t = np.linspace(0.0, 4.0, 401)
    e = np.column_stack([-0.005 * np.sin(2 * t + k) for k in range(n)])
    edot = np.column_stack([-0.01 * np.exp(-t) * np.cos(3 * t + k) for k in range(n)])
    return SimpleNamespace(t=t, e=e, edot=edot, plant="p", controllers=("c",),
                           units=("rad",) * n)


def test_the_right_column_does_not_overlap_the_left_one():
    for n in (1, 3):
        fig = run_figure(_run(n), "error")
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        axes = np.asarray([a for a in fig.axes if a.get_label() != "inset_axes"]).reshape(n, 2)
        for left, right in axes:
            edge = left.get_window_extent(renderer).x1
            label = right.yaxis.get_tightbbox(renderer)   # y label and tick labels
            assert label.x0 >= edge, (n, label.x0, edge)
        plt.close(fig)

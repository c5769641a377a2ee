"""A sweep heatmap names the cells it cannot colour: "never" where the mean is infinite (a
settle time of a case that never settles), "no case" where no case lies; before, both were
left blank, an empty panel with nothing to say why."""

from __future__ import annotations

import math

import numpy as np

from fvsafc.experiments import sweep_figures


def test_uncoloured_cells_are_named(tmp_path, monkeypatch):
    texts = {}

    def keep(fig, path, **kw):
        texts[path.name] = sorted(t.get_text() for ax in fig.axes for t in ax.texts)

    monkeypatch.setattr(sweep_figures, "save_figure_atomic", keep)
    summary = {"heatmaps": {"x": "controller.k1", "y": "plant.a", "x_values": [300.0, 3000.0],
                            "y_values": [200.0, 2000.0],
                            "mean_of_worst_loop": {"settle_e": [[math.inf, math.inf],
                                                                [math.nan, 0.444]]}}}
    written = sweep_figures.summary_figures(summary, [np.array([1.5])], tmp_path)
    assert [p.rsplit("/", 1)[-1] for p in written] == ["heatmap_settle_e.png",
                                                       "reaching_ratio.png"]
    assert texts["heatmap_settle_e.png"] == ["0.444", "never", "never", "no case"]


def test_a_large_grid_names_only_the_uncoloured_cells(tmp_path, monkeypatch):
    texts = {}
    monkeypatch.setattr(sweep_figures, "save_figure_atomic",
                        lambda fig, path, **kw: texts.setdefault(
                            path.name, [t.get_text() for ax in fig.axes for t in ax.texts]))
    grid = np.ones((13, 13))
    grid[0, 0] = math.inf
    n = list(range(13))
    summary = {"heatmaps": {"x": "a", "y": "b", "x_values": n, "y_values": n,
                            "mean_of_worst_loop": {"rms": grid.tolist()}}}
    sweep_figures.summary_figures(summary, [np.array([])], tmp_path)
    assert texts["heatmap_rms.png"] == ["never"]

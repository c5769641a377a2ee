"""A sweep heatmap names the cells it cannot colour: "never" where the mean is infinite (a
settle time of a case that never settles), "no case" where no case lies; before, both were
left blank, an empty panel with nothing to say why."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import to_rgb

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


def test_a_heatmap_names_its_metrics_unit_in_title_and_colour_bar(tmp_path, monkeypatch):
    labels = {}
    monkeypatch.setattr(sweep_figures, "save_figure_atomic", lambda fig, path, **kw: labels.update(
        {path.name: [ax.get_title() or ax.get_ylabel() for ax in fig.axes]}))
    summary = {"heatmaps": {"x": "a", "y": "b", "x_values": [1, 2], "y_values": [1, 2],
                            "mean_of_worst_loop": {"max_abs_u": [[1.0, 2.0], [3.0, 4.0]],
                                                   "rms": [[1.0, 2.0], [3.0, 4.0]]},
                            "units": {"max_abs_u": "rad/s^2", "rms": ""}}}
    sweep_figures.summary_figures(summary, [np.array([])], tmp_path)
    # The panel's title, then the colour bar's label; no unit stated, none printed.
    assert labels["heatmap_max_abs_u.png"] == ["max_abs_u [rad/s^2] (mean over seeds, worst loop)",
                                               "max_abs_u [rad/s^2]"]
    assert labels["heatmap_rms.png"] == ["rms (mean over seeds, worst loop)", "rms"]


def test_a_map_without_a_finite_cell_has_no_colour_scale(tmp_path, monkeypatch):
    # Every cell "never": the colour bar spanned matplotlib's -0.1..0.1 for an empty range.
    figures = {}
    monkeypatch.setattr(sweep_figures, "save_figure_atomic",
                        lambda fig, path, **kw: figures.setdefault(path.name, fig))
    never = [[math.inf, math.inf], [math.inf, math.inf]]
    summary = {"heatmaps": {"x": "a", "y": "b", "x_values": [1, 2], "y_values": [1, 2],
                            "mean_of_worst_loop": {"settle_e": never,
                                                   "rms": [[0.1, 0.2], [0.3, math.inf]]}}}
    sweep_figures.summary_figures(summary, [], tmp_path)
    empty, some = figures["heatmap_settle_e.png"], figures["heatmap_rms.png"]
    assert len(empty.axes) == 1 and len(some.axes) == 2   # a colour bar is an axes
    assert "no cell has a finite mean: no colour scale" in [t.get_text()
                                                            for t in empty.axes[0].texts]


def test_a_loop_without_a_finite_ratio_is_named_in_the_legend(tmp_path, monkeypatch):
    figures = {}
    monkeypatch.setattr(sweep_figures, "save_figure_atomic",
                        lambda fig, path, **kw: figures.setdefault(path.name, fig))
    ratios = [np.array([0.5, 0.7]), np.array([math.inf, math.inf, math.nan]),
              np.array([math.nan]), np.array([0.9])]
    sweep_figures.summary_figures({}, ratios, tmp_path)
    ax = figures["reaching_ratio.png"].axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[:4] == ["loop 1", "loop 2: no finite ratio (2 never stayed in the band)",
                          "loop 3: no finite ratio (no reaching bound)", "loop 4"]
    # Loop 4 keeps its own colour (the fourth), not the second one.
    colours = {p.get_label(): p.get_facecolor()[:3] for p in ax.patches if p.get_label()}
    assert np.allclose(colours["loop 4"], to_rgb("C3"))


def test_a_third_grid_path_averaged_over_is_named(tmp_path, capsys):
    # Three grid paths: each cell of the (x, y) map pools the third one, and its title said
    # "mean over seeds" alone.
    import json

    from fvsafc.cli import main

    file = tmp_path / "three.toml"
    file.write_text('[plant]\nexample = "example1"\n[simulation]\nt_final = 0.02\n'
                    '[sweep]\nseeds = 1\n[sweep.grid]\n"controller.loop1.k1" = [150.0, 170.0]\n'
                    '"controller.loop2.k1" = [240.0, 250.0]\n"plant.x1" = [0.2, 0.1]\n')
    assert main(["sweep", str(file), "--summary", str(tmp_path / "s")]) == 0
    hm = json.loads((tmp_path / "s" / "summary.json").read_text())["heatmaps"]
    assert (hm["x"], hm["y"], hm["pooled"]) == ("controller.loop1.k1", "controller.loop2.k1",
                                                ["plant.x1"])
    assert hm["cases"] == [[2, 2], [2, 2]]


def test_the_title_names_what_a_cell_pools(tmp_path, monkeypatch):
    figures = {}
    monkeypatch.setattr(sweep_figures, "save_figure_atomic",
                        lambda fig, path, **kw: figures.setdefault(path.name, fig))
    summary = {"heatmaps": {"x": "a", "y": "b", "x_values": [1, 2], "y_values": [1, 2],
                            "pooled": ["plant.td"],
                            "mean_of_worst_loop": {"rms": [[0.1, 0.2], [0.3, 0.4]]}}}
    sweep_figures.summary_figures(summary, [], tmp_path)
    assert figures["heatmap_rms.png"].axes[0].get_title() == (
        "rms (mean over seeds and plant.td, worst loop)")

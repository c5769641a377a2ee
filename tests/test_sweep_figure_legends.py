"""The sweep summary's histograms: legends off the bars and off the bound's line, one set of
bins for all loops."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Rectangle, StepPatch
from matplotlib.transforms import Bbox

from fvsafc.experiments import sweep_figures, sweep_reaching


def _keep(monkeypatch, module) -> dict:
    """The figures ``module`` writes, by file name, left open."""
    figures = {}
    monkeypatch.setattr(module, "save_figure_atomic",
                        lambda fig, path, **kw: figures.setdefault(path.name, fig))
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    return figures


def _bars(ax) -> list[Bbox]:
    """The drawn bars (of ``hist`` or of ``stairs``) as boxes on the canvas, empty bins left out."""
    boxes = []
    for patch in ax.patches:
        if isinstance(patch, StepPatch):
            data = patch.get_data()
            for a, b, h in zip(data.edges[:-1], data.edges[1:], data.values):
                if h > 0:
                    boxes.append(Bbox(ax.transData.transform([(a, 0.0), (b, h)])))
        elif isinstance(patch, Rectangle) and patch.get_height() > 0:
            boxes.append(patch.get_window_extent())
    return boxes


def _assert_clear(fig, bound: float = 1.0) -> None:
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    bars = _bars(ax)
    assert bars
    covered = [b for b in bars if legend.overlaps(b)]
    assert not covered, (legend, covered)
    x = ax.transData.transform([(bound, 0.0)])[0, 0]
    assert not legend.x0 <= x <= legend.x1, "the legend lies over the bound's line"


def _summary(counts: list[list[int]], lo: float = 0.9, hi: float = 1.02) -> dict:
    edges = np.linspace(lo, hi, len(counts[0]) + 1).tolist()
    return {"reaching_n_time": {"histogram": {"edges": edges, "counts": counts},
                                "per_loop": [{"loop": i + 1} for i in range(len(counts))]}}


@pytest.mark.parametrize("where", ["left", "right", "both"])
def test_the_theta_ratio_legend_covers_no_bar(tmp_path, monkeypatch, where):
    # The fixed upper-left legend over 30 % of headroom ran across the tallest bars where
    # they stood on the left of the axis (a sweep whose ratios lie at 0.95-0.96).
    figures = _keep(monkeypatch, sweep_reaching)
    n = 40
    one, two = np.zeros(n, int), np.zeros(n, int)
    if where in ("left", "both"):
        one[[0, 2, 5, 7]] = [2, 3, 4, 2]
        two[[1, 3, 6]] = [3, 1, 2]
    if where in ("right", "both"):
        one[[30, 33]] = [4, 1]
        two[[31, 32]] = [2, 3]
    sweep_reaching.reaching_figures(_summary([one.tolist(), two.tolist()], 0.9, 1.1), tmp_path)
    _assert_clear(figures["theta_ratio.png"])
    plt.close(figures["theta_ratio.png"])


def _ratios() -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    return [rng.uniform(13.0, 13.2, 7), np.append(rng.uniform(12.5, 13.1, 9), np.inf)]


def test_the_reaching_ratio_histograms_share_their_bins(tmp_path, monkeypatch):
    # Each loop had its own 50 bins over its own range: bars of different widths.
    figures = _keep(monkeypatch, sweep_figures)
    sweep_figures.summary_figures({}, _ratios(), tmp_path)
    ax = figures["reaching_ratio.png"].axes[0]
    edges = []
    for container in ax.containers:
        bars = list(container)
        last = bars[-1].get_x() + bars[-1].get_width()
        edges.append(np.array([b.get_x() for b in bars] + [last]))
    assert len(edges) == 2
    np.testing.assert_array_equal(edges[0], edges[1])
    plt.close(figures["reaching_ratio.png"])


def _spread() -> list[np.ndarray]:
    """Ratios filling the whole axis: no free place left for matplotlib's "best" legend."""
    flat = np.repeat(np.linspace(0.2, 3.0, 50), 6)   # 6 cases in each bin
    return [flat, flat[::2]]


@pytest.mark.parametrize("ratios", [_ratios(), _spread(),
                                    [np.array([0.2, 0.3, 0.3, 0.35, 0.4]),
                                     np.array([0.25, 0.3, 0.3, 0.3, 0.5])]])
def test_the_reaching_ratio_legend_covers_no_bar(tmp_path, monkeypatch, ratios):
    figures = _keep(monkeypatch, sweep_figures)
    sweep_figures.summary_figures({}, ratios, tmp_path)
    _assert_clear(figures["reaching_ratio.png"])
    plt.close(figures["reaching_ratio.png"])


@pytest.mark.parametrize("ratios, line", [
    (_ratios(), False),                                              # 12.5 .. 13.2
    ([np.array([0.2, 0.3, 0.3, 0.35, 0.4]), np.array([0.25, 0.5])], False),
    ([np.linspace(0.6, 0.95, 30), np.linspace(0.7, 1.05, 30)], True),  # around the bound
])
def test_the_bound_does_not_stretch_the_ratio_axis(tmp_path, monkeypatch, ratios, line):
    # The bound's line at 1 widened the axis to 1 .. 13.2 for ratios of 12.5-13.2: the bars
    # were squeezed into its last twentieth. Far from the data it is a note at the edge.
    figures = _keep(monkeypatch, sweep_figures)
    sweep_figures.summary_figures({}, ratios, tmp_path)
    fig = figures["reaching_ratio.png"]
    fig.canvas.draw()
    ax = fig.axes[0]
    data = np.concatenate([r[np.isfinite(r)] for r in ratios])
    lo, hi = ax.get_xlim()
    span = data.max() - data.min()
    assert lo <= data.min() and data.max() <= hi
    assert hi - lo <= 1.2 * span or line, (lo, hi)       # the bins and matplotlib's margins
    drawn = [ln for ln in ax.get_lines() if ln.get_label() == "bound"]
    notes = [t.get_text() for t in ax.texts if "bound = 1" in t.get_text()]
    assert (len(drawn), len(notes)) == ((1, 0) if line else (0, 1))
    if line:
        assert lo < 1.0 < hi
    plt.close(fig)

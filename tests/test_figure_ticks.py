"""Tick labels that do not run into each other: the report's N-time axis and the symmetric-log
axes of the run and comparison figures."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from fvsafc.simulation.plots import symlog_axis


def _overlaps(texts) -> list[tuple[str, str]]:
    """Pairs of drawn texts whose boxes on the canvas intersect."""
    shown = [t for t in texts if t.get_visible() and t.get_text()]
    boxes = [t.get_window_extent() for t in shown]
    return [(shown[i].get_text(), shown[j].get_text())
            for i in range(len(shown)) for j in range(i + 1, len(shown))
            if boxes[i].overlaps(boxes[j])]


def _loop(top: float) -> dict:
    """A loop of loop_reaching whose N-time runs from 0 to ``top``."""
    theta = np.linspace(0.0, top, 201)
    return {"loop": 1, "s0": 0.25, "reached": True, "theta_r": top / 3.0,
            "T_to_delta": top / 3.2, "T_to_zero": top / 3.0, "layer": {"delta": 5e-3},
            "tail_layer": {"delta": 1e-4},
            "curve": {"theta": theta, "abs_s": 0.25 * np.exp(-12 * theta / top),
                      "pure": (theta, 0.25 * np.exp(-11 * theta / top))}}


@pytest.mark.parametrize("top", [0.0218, 0.0275, 3.3e-5, 0.7, 2.6, 1234.5, 3.1e6])
def test_the_n_time_tick_labels_never_run_into_each_other(tmp_path, monkeypatch, top):
    # An N-time axis of 0 .. 0.0218 read "0.00000.00250.0050...0.0200": nine labels of six
    # characters that matplotlib's own locator packed into the axis' width.
    import fvsafc.common.files as files
    from fvsafc.report.reaching_section import theta_figure

    figures = []
    monkeypatch.setattr(files, "save_figure_atomic",
                        lambda fig, path, **kw: figures.append(fig) or path)
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    theta_figure(SimpleNamespace(fig_dir=tmp_path), "ticks", _loop(top))
    monkeypatch.undo()
    fig = figures[0]
    fig.set_dpi(110)                   # as written
    fig.canvas.draw()
    ax = fig.axes[0]
    labels = [t for t in ax.get_xticklabels() if t.get_text()]
    assert len(labels) >= 3, [t.get_text() for t in labels]
    assert not _overlaps([*labels, ax.xaxis.get_offset_text(), ax.xaxis.label])
    plt.close(fig)


def test_the_n_time_label_names_the_variable_integrated_over(tmp_path, monkeypatch):
    import fvsafc.common.files as files
    from fvsafc.report.reaching_section import theta_figure

    labels = []
    monkeypatch.setattr(files, "save_figure_atomic",
                        lambda fig, path, **kw: labels.append(fig.axes[0].get_xlabel()) or path)
    theta_figure(SimpleNamespace(fig_dir=tmp_path), "label", _loop(0.02))
    assert r"\int_0^t N(r)\,dr" in labels[0], labels


def _crowded(fig, ax) -> list[tuple[str, str, float]]:
    """Neighbouring y tick labels with less than a label's height of free space between."""
    fig.canvas.draw()
    shown = sorted((t for t in ax.get_yticklabels() if t.get_visible() and t.get_text()),
                   key=lambda t: t.get_window_extent().y0)
    assert len(shown) >= 2, [t.get_text() for t in shown]
    boxes = [t.get_window_extent() for t in shown]
    height = min(b.height for b in boxes)
    return [(shown[k].get_text(), shown[k + 1].get_text(), boxes[k + 1].y0 - boxes[k].y1)
            for k in range(len(shown) - 1) if boxes[k + 1].y0 - boxes[k].y1 < height]


def test_symlog_decades_on_a_short_panel_keep_a_label_height_between():
    # The comparison figure's e2 column: data from -0.3 to 0.012 on panels about 85 px tall
    # (seven rows of controllers), band 5e-3 of width 2 decades: -10^-2 and -10^-1 stacked.
    # One column of the figure (16.8 x 11.35 in for seven rows), its y-axis shared.
    fig, axes = plt.subplots(7, 1, figsize=(4.2, 11.35), sharex=True, sharey="col",
                             squeeze=False)
    t = np.linspace(0.0, 4.0, 400)
    for ax in axes[:, 0]:
        ax.plot(t, np.where(t < 0.3, -0.3 + t * 1.04, 0.012 * np.sin(t)), lw=0.8)
        ax.tick_params(labelsize=7)
    symlog_axis(axes[0, 0], 5e-3, linscale=2.0)
    fig.tight_layout()
    for ax in axes[:, 0]:
        assert not _crowded(fig, ax)
        # 0 and the outermost decade of each sign stay: they say how far the data reaches.
        assert {0.0, -0.1, 0.01} <= set(ax.get_yticks())
    plt.close(fig)


@pytest.mark.parametrize("height, dpi", [(0.9, 100), (1.4, 110), (3.0, 72)])
def test_symlog_labels_do_not_overlap_at_any_panel_height(height, dpi):
    fig, ax = plt.subplots(figsize=(4.0, height), dpi=dpi)
    ax.plot([0.0, 1.0], [-3e3, 2.0])
    symlog_axis(ax, 5e-3)
    fig.canvas.draw()
    labels = [t for t in ax.get_yticklabels() if t.get_text()]
    # A panel too short for a label's height between two ticks still gets two, apart.
    assert len(labels) >= 2 and not _overlaps(labels), [t.get_text() for t in labels]
    if height >= 1.4:
        assert not _crowded(fig, ax)
    plt.close(fig)

"""The report's N-time figure of a loop whose s(0) already lies in its layer."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np


def _loop(theta_r: float, t_delta: float, t_zero: float) -> dict:
    theta = np.linspace(0.0, 0.05, 51)
    return {"loop": 1, "s0": 0.25, "reached": True, "theta_r": theta_r, "T_to_delta": t_delta,
            "T_to_zero": t_zero, "layer": {"delta": 0.42}, "tail_layer": {"delta": 8.7e-5},
            "curve": {"theta": theta, "abs_s": 0.25 * np.exp(-200 * theta),
                      "pure": (theta, 0.25 * np.exp(-300 * theta))}}


def test_a_loop_inside_its_layer_at_t0_gets_a_positive_n_time_axis(tmp_path, monkeypatch):
    # t_r = theta(t_r) = T(|s0| -> delta) = 0 (s0 = 0.25 inside delta = 0.42) set the x-range
    # to (0, 0): matplotlib warned "identical low and high xlims" on stderr and widened it to
    # [-0.05, 0.05], negative N-time.
    import fvsafc.common.files as files
    from fvsafc.report.reaching_section import theta_figure

    seen = []

    def keep(fig, path, **kw):
        seen.append(fig.axes[0].get_xlim())
        return path

    monkeypatch.setattr(files, "save_figure_atomic", keep)
    ctx = SimpleNamespace(fig_dir=tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        theta_figure(ctx, "inside", _loop(0.0, 0.0, 0.0092))
    assert seen[0][0] == 0.0 and seen[0][1] == 3 * 0.0092


def test_the_n_time_range_falls_back_to_the_pure_law_s_time_to_zero():
    from fvsafc.report.reaching_section import theta_xlim

    assert theta_xlim(_loop(0.0, 0.0, 0.0092)) == (0.0, 3 * 0.0092)
    assert theta_xlim(_loop(4e-4, 3e-4, 1e-3)) == (0.0, 3 * 4e-4)    # the usual range
    assert theta_xlim(_loop(0.0, 0.0, 0.0)) is None                   # matplotlib's own


def test_a_loop_starting_on_its_surface_lists_no_pure_law_it_cannot_draw(tmp_path, monkeypatch):
    # From s(0) = 0 the pure law is 0 for all theta, below any log axis: its legend entry
    # named a curve the figure did not show. With s(0) != 0 it is drawn and listed.
    import fvsafc.common.files as files
    from fvsafc.report.reaching_section import theta_figure

    labels = []

    def keep(fig, path, **kw):
        labels.append([t.get_text() for t in fig.axes[0].get_legend().get_texts()])
        return path

    monkeypatch.setattr(files, "save_figure_atomic", keep)
    ctx = SimpleNamespace(fig_dir=tmp_path)
    on_surface = _loop(0.0, 0.0, 0.0)
    on_surface.update(s0=0.0, curve={**on_surface["curve"], "pure": (np.zeros(3), np.zeros(3))})
    theta_figure(ctx, "on-surface", on_surface)
    theta_figure(ctx, "off-surface", _loop(4e-4, 3e-4, 1e-3))
    assert not any("pure law" in t for t in labels[0]), labels[0]
    assert any("pure law" in t for t in labels[1]), labels[1]

"""Figures of runs: vector formats, insets that zoom on data, symlog axes with real ticks."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.simulation.plots import PANELS, plot_run, save_figure, symlog_axis, zoom_window


def test_the_inset_window_holds_the_settled_tail_and_nothing_else():
    t = np.linspace(0.0, 2.0, 201)
    sig = np.exp(-5 * t)                      # |sig| <= 0.1 from t = ln(10)/5 = 0.46 s on
    t0, t1, top = zoom_window(t, sig, 5e-3)
    assert t0 == pytest.approx(np.log(10) / 5, abs=0.011) and t1 == 2.0
    assert np.all(np.abs(sig[t >= t0]) <= top) and top <= 0.1
    # A trace that leaves the window again at the end gets no inset (no empty zoom).
    assert zoom_window(t, np.where(t > 1.95, 1.0, sig), 5e-3) is None
    assert zoom_window(t, np.ones_like(t), 5e-3) is None


def test_a_symlog_axis_without_a_whole_decade_stays_linear_with_ticks():
    fig, (a, b) = plt.subplots(1, 2)
    a.plot([0, 1], [-60.0, 50.0])
    symlog_axis(a, 10.0)                      # |u| < 100: no decade beyond 10
    assert a.get_yscale() == "linear" and len(a.get_yticks()) > 2
    b.plot([0, 1], [-600.0, 500.0])
    symlog_axis(b, 10.0)
    assert b.get_yscale() == "symlog" and set(b.get_yticks()) == {-100.0, 0.0, 100.0}
    plt.close(fig)


@pytest.fixture(scope="module")
def run():
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    plant, ctrls = get_example("example2")
    return simulate(plant, ctrls, 0.3, seed=0, throw=True)


@pytest.mark.parametrize("fmt, magic", [("svg", b"<?xml"), ("pdf", b"%PDF"), ("png", b"\x89PNG")])
def test_figures_in_every_format(run, tmp_path, fmt, magic):
    paths = plot_run(run, tmp_path, prefix="r_", fmt=fmt, loop_names=("pendulum 1", "pendulum 2"))
    assert [p.name for p in paths] == [f"r_{p}.{fmt}" for p in PANELS]
    assert all(p.read_bytes().startswith(magic) for p in paths)


def test_vector_files_are_the_same_bytes_on_a_rerun(run, tmp_path):
    a = save_figure(run.plot("control"), tmp_path / "a.svg", fmt="svg").read_bytes()
    b = save_figure(run.plot("control"), tmp_path / "b.svg", fmt="svg").read_bytes()
    assert a == b


def test_an_unknown_format_or_panel_is_refused(run, tmp_path):
    with pytest.raises(ParameterError, match="figure format must be one of png, svg, pdf"):
        plot_run(run, tmp_path, fmt="jpg")
    with pytest.raises(ParameterError, match="panel must be one of"):
        run.plot("phase")


@pytest.mark.parametrize("surface, title, unit", [
    ("fast_terminal", "Sliding surface (2) - ", "[rad]"),
    ("linear", "Sliding surface linear - ", "[rad/s]"),
    ("terminal", "Sliding surface terminal - ", "[rad/s]"),
])
def test_the_surface_panel_names_the_surface_and_its_unit(surface, title, unit):
    # s = e + ... of (2) has the unit of e; s = e' + c e and s = e' + beta sig(e)^gamma the
    # unit of e' (the panel said "(2)" and "[rad]" for every surface).
    from types import SimpleNamespace

    from fvsafc.simulation.plots import run_figure
    from fvsafc.simulation.reaching import LoopLaw

    t = np.linspace(0.0, 1.0, 11)
    law = LoopLaw(surface, "two_power", (1.0, 0.5), (1.0, 1.0, 0.5, 0.5))
    res = SimpleNamespace(t=t, s=np.exp(-t)[:, None], e=np.exp(-t)[:, None], delta=None,
                          laws=(law,), plant="p", controllers=("c",), units=("rad",))
    fig = run_figure(res, "surface")
    ax = fig.axes[0]
    assert ax.get_title().startswith(title) and ax.get_ylabel().endswith(unit)
    # A plant that states no unit is labelled with none.
    res.units = ()
    assert run_figure(res, "surface").axes[0].get_ylabel() == "s loop 1"
    plt.close(fig)


@pytest.mark.parametrize("reaching, params, name", [
    ("saturation", (10.0, 0.3), r"$\Phi$"), ("two_power", (1.0, 1.0, 0.5, 0.5), r"$\delta$")])
def test_the_surface_panel_names_the_layer_of_the_law(reaching, params, name):
    # A linear SMC's layer is its width Phi; it was drawn and labelled as delta of (33)-(34).
    from types import SimpleNamespace

    from fvsafc.simulation.plots import run_figure
    from fvsafc.simulation.reaching import LoopLaw

    t = np.linspace(0.0, 1.0, 11)
    law = LoopLaw("linear", reaching, (5.0,), params)
    res = SimpleNamespace(t=t, s=np.exp(-t)[:, None], e=np.exp(-t)[:, None],
                          delta=np.array([0.3]), laws=(law,), plant="p", controllers=("c",),
                          units=())
    fig = run_figure(res, "surface")
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert name in labels and ({r"$\Phi$", r"$\delta$"} - {name}).isdisjoint(labels)
    plt.close(fig)


def test_the_panels_draw_the_run_s_own_band(run, tmp_path):
    # simulate FILE --plot and the plant report drew Table 1's 5e-3 whatever simulation.band
    # the file gave, while the settle times beside them were measured against that band.
    from dataclasses import replace

    from fvsafc.simulation.plots import run_figure

    wide = replace(run, metrics=replace(run.metrics, band=0.05))
    for panel in ("error", "surface"):
        fig = run_figure(wide, panel)
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert any(lab.endswith("<= 0.05") for lab in labels), labels
        plt.close(fig)
    fig = run_figure(wide, "error", band=2e-3)
    assert any(t.get_text().endswith("<= 0.002")
               for t in fig.axes[0].get_legend().get_texts())
    plt.close(fig)
    # SimResult.plot, the notebook's figure, takes the same default.
    fig = wide.plot("surface")
    assert any(t.get_text().endswith("<= 0.05") for t in fig.axes[0].get_legend().get_texts())
    plt.close(fig)


def test_no_inset_zooms_on_the_last_instants_of_a_trace_that_never_settles(run):
    # With a band of 0.05 mm an error that never settled got an inset over its last 20 ms
    # (3 s run), hiding the curve under a zoom on nothing.
    from dataclasses import replace

    from fvsafc.simulation.plots import run_figure

    n = run.t.size
    e = run.e.copy()
    e[:, 0] = np.where(np.arange(n) >= n - 5, 0.5, 2.0)   # within 20 bands only at the end
    e[:, 1] = np.exp(-20 * run.t)                         # settles early: keeps its inset
    fig = run_figure(replace(run, e=e, metrics=replace(run.metrics, band=0.05)), "error")
    insets = [len(ax.child_axes) for ax in fig.axes if ax.get_ylabel().startswith("e ")]
    assert insets == [0, 1]
    plt.close(fig)


def test_no_inset_repeats_a_trace_that_never_leaves_the_zoom(run):
    # An error within 3 bands over the whole run got an inset of the whole run at the panel's
    # own scale: no zoom, and it hid the curve behind it (a one-loop motor plant, e in rad).
    from dataclasses import replace

    from fvsafc.simulation.plots import run_figure

    e = run.e.copy()
    e[:, 0] = 0.004 * np.sin(run.t)                      # |e| <= band = 5e-3 throughout
    e[:, 1] = np.exp(-20 * run.t)                         # settles after 0.3 s: keeps its inset
    fig = run_figure(replace(run, e=e), "error")
    insets = [len(ax.child_axes) for ax in fig.axes if ax.get_ylabel().startswith("e ")]
    assert insets == [0, 1]
    plt.close(fig)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_error_legend_sits_in_the_corner_the_trace_leaves_free(run, sign):
    # An error that starts below 0 and settles at the top of its axis ran under a legend
    # fixed in the upper right; the legend now takes the emptier right-hand corner.
    from dataclasses import replace

    from fvsafc.simulation.plots import run_figure

    decay = sign * np.exp(-20 * run.t)[:, None] * np.ones(run.e.shape)
    fig = run_figure(replace(run, e=decay, edot=-decay), "error")
    fig.canvas.draw()
    for ax, trace in zip(fig.axes[:2], (decay[:, 0], -decay[:, 0])):
        legend = ax.get_legend()
        box = legend.get_window_extent()
        xy = ax.transData.transform(np.column_stack([run.t, trace]))
        inside = (box.x0 <= xy[:, 0]) & (xy[:, 0] <= box.x1) & (box.y0 <= xy[:, 1]) \
            & (xy[:, 1] <= box.y1)
        assert not inside.any(), (legend._loc, int(inside.sum()))
        # Settling at the top (a trace starting below 0) puts the legend low, and back.
        settles_high = trace[0] < 0
        assert legend._loc == (4 if settles_high else 1)   # lower right / upper right
    plt.close(fig)


def test_a_tracking_legend_leaves_both_busy_right_corners_for_a_free_left_one(run):
    # A trace that swings over its whole range to the end of the run fills both right-hand
    # corners: the legend took one of them and covered the swing, with the left-hand corners
    # (the trace sat mid-axis there) empty.
    from dataclasses import replace

    from fvsafc.simulation.plots import quiet_corner, run_figure

    t = run.t
    late = t > 0.5 * t[-1]
    swing = np.where(late, np.sin(2 * np.pi * 40 * t), 0.0)[:, None] * np.ones(run.xd.shape)
    x = run.x.copy()
    x[:, 0::2] = 0.9 * swing
    fig = run_figure(replace(run, xd=swing, x=x), "tracking")
    fig.canvas.draw()
    for i, ax in enumerate(fig.axes):
        legend = ax.get_legend()
        box = legend.get_window_extent()
        inside = 0
        for trace in (swing[:, i], x[:, 2 * i]):
            xy = ax.transData.transform(np.column_stack([t, trace]))
            inside += int(np.sum((box.x0 <= xy[:, 0]) & (xy[:, 0] <= box.x1)
                                 & (box.y0 <= xy[:, 1]) & (xy[:, 1] <= box.y1)))
        assert inside == 0, (legend._loc, inside)
        assert legend._loc in (2, 3)     # upper left / lower left
    # Where a right-hand corner is as free as a left-hand one, the right keeps the legend.
    assert quiet_corner(fig.axes[0], (t, np.zeros_like(t))) == "upper right"
    plt.close(fig)

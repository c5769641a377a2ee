"""The control panel: its title names the law run, its y axis has ticks on each sign of u."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest
import sympy as sp

from fvsafc.control.controller import linear_smc, sliding_controller
from fvsafc.simulation.plots import control_axis, run_figure
from fvsafc.simulation.reaching import loop_law

T = sp.Symbol("t")


def _run(laws: tuple, controllers: tuple[str, ...], u: np.ndarray) -> SimpleNamespace:
    t = np.linspace(0.0, 1.0, u.shape[0])
    return SimpleNamespace(t=t, u=u, e=np.zeros_like(u), laws=laws, plant="p",
                           controllers=controllers, units=("rad",) * u.shape[1])


def _fvsafc_law():
    from fvsafc.examples.paper import get_example

    _, ctrls = get_example("example1")
    return [loop_law(c) for c in ctrls], [c.name for c in ctrls]


def _ticks_within(ax) -> np.ndarray:
    lo, hi = ax.get_ylim()
    ticks = np.asarray(ax.get_yticks(), dtype=float)
    return ticks[(ticks >= lo) & (ticks <= hi)]


def _title(run) -> str:
    fig = run_figure(run, "control")
    try:
        return fig.axes[0].get_title()
    finally:
        plt.close(fig)


def test_the_fvsafc_family_is_titled_15():
    laws, names = _fvsafc_law()
    u = np.column_stack([np.linspace(-5, 5, 50)] * len(laws))
    assert "Control input (15)" in _title(_run(tuple(laws), tuple(names), u))


@pytest.mark.parametrize("ctrl, name", [
    (linear_smc(2.0, 10.0, sp.sin(T), Phi=0.05), "linear-smc"),
    (linear_smc(2.0, 10.0, sp.sin(T), sign=True, name="linear-smc-sgn"), "linear-smc-sgn"),
    (sliding_controller("terminal", "saturation", [1.0, 0.5], [5.0, 0.05],
                        [0.01, 0.01, 3, 5], sp.sin(T)), "sliding"),
])
def test_another_law_is_not_titled_15_but_named(ctrl, name):
    law = loop_law(ctrl)
    title = _title(_run((law,), (name,), np.linspace(-3, 3, 50)[:, None]))
    assert "(15)" not in title
    assert law.surface.replace("_", "-") in title and law.reaching in title and name in title


@pytest.mark.parametrize("u", [
    np.linspace(-7.0, 33.0, 400),                            # mostly positive
    6.0 * np.sin(np.linspace(0.0, 20.0, 400)),               # |u| < 10, both signs
    np.r_[-9.0 * np.ones(200), 9.0 * np.ones(200)],
    np.r_[-800.0, 6.0 * np.sin(np.linspace(0.0, 20.0, 399))],  # a spike decades above
    np.r_[1000.0, np.linspace(-0.4, 3.0, 399)],
])
def test_each_sign_of_u_has_a_tick_in_the_limits(u):
    laws, names = _fvsafc_law()
    # Loop 1 as given, loop 2 its mirror image: each panel is checked, on its own data.
    fig = run_figure(_run(tuple(laws), tuple(names), np.column_stack([u, -u])), "control")
    try:
        for ax, sig in zip(fig.axes, (u, -u)):
            ticks = _ticks_within(ax)
            assert (ticks < 0).any() and (ticks > 0).any() and 0.0 in ticks
            lo, hi = ax.get_ylim()
            assert lo <= sig.min() and sig.max() <= hi        # nothing clipped
            assert len(ticks) >= 4                            # enough to read a magnitude
    finally:
        plt.close(fig)


def test_labels_of_the_ticks_do_not_overlap():
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.2))
    for ax, u in zip(axes, (np.linspace(-7.0, 33.0, 100), np.r_[-800.0, np.linspace(-6, 6, 99)],
                            np.r_[3e5, np.linspace(-2, 2, 99)])):
        ax.plot(u)
        control_axis(ax, u)
    fig.canvas.draw()
    try:
        for ax in axes:
            boxes = sorted((lab.get_window_extent() for lab in ax.get_yticklabels()
                            if lab.get_text() and lab.get_visible()), key=lambda b: b.y0)
            ylo, yhi = ax.get_window_extent().y0, ax.get_window_extent().y1
            boxes = [b for b in boxes if ylo - 1 <= (b.y0 + b.y1) / 2 <= yhi + 1]
            assert len(boxes) >= 4
            assert all(a.y1 <= b.y0 for a, b in zip(boxes, boxes[1:]))
    finally:
        plt.close(fig)


def test_a_trace_of_one_sign_gets_no_tick_of_the_other():
    fig, ax = plt.subplots()
    u = np.linspace(2.0, 30.0, 50)
    ax.plot(u)
    ticks = np.asarray(control_axis(ax, u))
    assert (ticks > 0).any() and not (ticks < 0).any()
    plt.close(fig)


@pytest.mark.parametrize("height", [1.2, 1.6, 2.4])
def test_labels_keep_clear_after_the_layout(height):
    # The ticks were fixed before the layout: in a constrained figure 1.6 in tall the labels
    # of a linear -7 .. 33 (every 5) and of a symlog -2e3 .. 3e4 ran into each other.
    fig, axes = plt.subplots(1, 2, figsize=(8, height), layout="constrained", dpi=110)
    for ax, u in zip(axes, (np.r_[3e4, -2e3, 6.0 * np.sin(np.linspace(0.0, 20.0, 398))],
                            np.linspace(-7.0, 33.0, 400))):
        ax.plot(u)
        control_axis(ax, u)
        ax.set_xlabel("time [s]")
    fig.canvas.draw()
    try:
        assert [ax.get_yscale() for ax in axes] == ["symlog", "linear"]
        for ax in axes:
            boxes = sorted((lab.get_window_extent() for lab in ax.get_yticklabels()
                            if lab.get_text() and lab.get_visible()), key=lambda b: b.y0)
            assert len(boxes) >= 2
            assert all(a.y1 <= b.y0 for a, b in zip(boxes, boxes[1:])), height
    finally:
        plt.close(fig)


def test_a_symlog_axis_ends_near_the_trace_s_extremes():
    # matplotlib's margins, taken in symlog coordinates, ran the axis of a 3e4 peak to 1.01e5
    # and carried a tick at 1e5 above every sample.
    from fvsafc.simulation.plots import SYMLOG_MARGIN

    t = np.linspace(0.0, 10.0, 10001)
    u = 50.0 * np.sin(5.0 * t)
    u[10:20], u[30:35] = 3e4, -2e3
    fig, ax = plt.subplots(figsize=(8, 2.4))
    ax.plot(t, u)
    ticks = control_axis(ax, u)
    bottom, upper = ax.get_ylim()
    plt.close(fig)
    assert ax.get_yscale() == "symlog"
    assert 3e4 < upper <= 3e4 * SYMLOG_MARGIN * (1 + 1e-12)
    assert -2e3 * SYMLOG_MARGIN * (1 + 1e-12) <= bottom < -2e3
    assert max(ticks) <= 3e4 and min(ticks) >= -2e3

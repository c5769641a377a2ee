"""The per-loop Lemma 1 figure (``fvsafc bound FILE --plot``, the plant report) writes s(0)
and V0 in each loop's units, as its tables do; its axes had none."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from fvsafc.studies import loop_bounds as lb  # noqa: E402

ROW = {"loop": 1, "k1": 3.0, "k2": 2.0, "omega1": 1.5, "omega2": 0.5, "beta1": 3.0 * 2 ** 1.25,
       "beta2": 2.0 * 2 ** 0.75, "a": 1.25, "b": 0.75, "V0": 0.045, "s0": 0.3, "exact": 0.2,
       "paper": 0.3, "fixed_time": 2.0, "crossover_V0": 1.7}


def _axes(monkeypatch, units):
    saved = {}
    monkeypatch.setattr(lb, "save_figure_atomic", lambda fig, path: saved.update(fig=fig))
    lb.plot_loop_bounds([ROW, {**ROW, "loop": 2}], "x.png", units=units)
    return saved["fig"].axes


def test_each_panel_is_in_its_loop_s_unit(monkeypatch):
    first, second = _axes(monkeypatch, ["m", "rad"])
    assert first.get_xlabel().endswith("[m^2]") and second.get_xlabel().endswith("[rad^2]")
    labels = [t.get_text() for t in first.get_legend().get_texts()]
    assert "this loop: s(0) = 0.3 m" in labels and "crossover V0* = 1.7 m^2" in labels
    assert "this loop: s(0) = 0.3 rad" in [t.get_text() for t in second.get_legend().get_texts()]


def test_without_units_nothing_is_added(monkeypatch):
    (first, _) = _axes(monkeypatch, [])
    assert first.get_xlabel() == r"$V_0 = s_0^2/2$"
    assert "this loop: s(0) = 0.3" in [t.get_text() for t in first.get_legend().get_texts()]

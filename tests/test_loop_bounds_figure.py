"""The Lemma 1 figure of ``fvsafc bound FILE --plot`` and of a plant's report marks each loop's
own s(0); a loop that starts on its surface (s(0) = 0, V0 = 0, off the log axis) had no mark
and no word, so its panel showed the curves of some other loop as far as the reader could
tell. Its legend now says s(0) = 0."""

from __future__ import annotations

import fvsafc.studies.loop_bounds as lb
from fvsafc.theory import bounds


def _row(s0: float) -> dict:
    k1, k2, w1, w2 = 150.0, 80.0, 1.1, 0.4
    beta1, beta2, a, b = (float(v) for v in bounds.reaching_betas(k1, k2, w1, w2))
    V0 = 0.5 * s0 ** 2
    return {"loop": 1, "k1": k1, "k2": k2, "omega1": w1, "omega2": w2, "beta1": beta1,
            "beta2": beta2, "a": a, "b": b, "s0": s0, "V0": V0,
            "exact": float(bounds.settling_time(V0, beta1, beta2, a, b)),
            "paper": float(bounds.settling_time_paper(V0, beta1, beta2, a, b)),
            "fixed_time": float(bounds.fixed_time_bound(beta1, beta2, a, b)),
            "crossover_V0": float(bounds.crossover_V0(beta1, beta2, a, b))}


def _legend(monkeypatch, tmp_path, rows) -> list[list[str]]:
    figs = []
    monkeypatch.setattr(lb, "save_figure_atomic", lambda fig, path: figs.append(fig) or path)
    lb.plot_loop_bounds(rows, tmp_path / "l.png")
    return [[t.get_text() for t in ax.get_legend().get_texts()] for ax in figs[0].axes]


def test_a_loop_on_its_surface_says_so(monkeypatch, tmp_path):
    on, off = _legend(monkeypatch, tmp_path, [_row(0.0), _row(0.24)])
    assert any(t.startswith("this loop: s(0) = 0") for t in on), on
    assert "this loop: s(0) = 0.24" in off, off

"""A sweep summary shows the cases that diverged: before, the console counted them but the
heatmaps dropped their cells (a grid column where every seed diverged vanished), worst_cases.md
listed only the invalid cases and summary.json had no list of the diverged ones.

Example 1 over 0.05 s: loop 1's k1 = 1e7 diverges on every seed; loop 2's k1 drawn at random
diverges on seed 0 (14704) and not on seed 1 (4742), so the k1 = 150 cells have 1 of 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fvsafc.cli import main
from fvsafc.experiments.sweep import summarize
from fvsafc.experiments.sweep_figures import cell_texts

EXPERIMENT = """\
[experiment]
name = "tiny_diverged"

[plant]
example = "example1"

[simulation]
t_final = 0.05

[sweep]
seeds = 2

[sweep.grid]
"controller.loop1.k1" = [150.0, 1e7]
"controller.loop2.k2" = [150.0, 200.0]

[sweep.random]
"controller.loop2.k1" = {uniform = [200.0, 4e4]}
"""
K1, K2 = "controller.loop1.k1", "controller.loop2.k2"


def test_the_summary_lists_marks_and_counts_the_diverged_cases(tmp_path, capsys):
    file = tmp_path / "tiny.toml"
    file.write_text(EXPERIMENT)
    store, out = tmp_path / "s.sqlite", tmp_path / "summary"
    assert main(["sweep", str(file), "--store", str(store), "--summary", str(out)]) == 0
    assert "of which 6 diverged" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["diverged"] == 6
    diverged = summary["diverged_cases"]
    # Every case of k1 = 1e7, and seed 0 (the large drawn loop-2 k1) of k1 = 150.
    assert sorted((d["params"][K1], d["params"][K2], d["seed"]) for d in diverged) == [
        (150.0, 150.0, 0), (150.0, 200.0, 0), (1e7, 150.0, 0), (1e7, 150.0, 1),
        (1e7, 200.0, 0), (1e7, 200.0, 1)]
    assert [d["case_index"] for d in diverged] == [0, 2, 4, 5, 6, 7]
    for d in diverged:
        assert d["message"].startswith(f"simulation diverged at t = {d['t_diverged']:.4f} s")
        assert 0 < d["t_diverged"] < 0.05 and set(d["drawn"]) == {"controller.loop2.k1"}
        # The shape of invalid_cases, with the draws and the time.
        assert set(d) == {"case_index", "seed", "params", "message", "drawn", "t_diverged"}

    table = (out / "worst_cases.md").read_text()
    section = table.split("## diverged", 1)[1].split("\n## ", 1)[0]
    for d in diverged:
        assert (f"| {d['case_index']} | {d['seed']} | {K1} = {d['params'][K1]:.4g}, "
                f"{K2} = {d['params'][K2]:.4g} |") in section
        assert d["message"] in section
    assert "the first 6 of 6" in section

    hm = summarize(store)["heatmaps"]
    # The column where every case diverged stays on the grid (it was dropped).
    assert (hm["x"], hm["y"], hm["x_values"], hm["y_values"]) == (K1, K2, [150.0, 1e7],
                                                                   [150.0, 200.0])
    assert hm["cases"] == [[2, 2], [2, 2]] and hm["diverged"] == [[1, 2], [1, 2]]
    rms = np.array(hm["mean_of_worst_loop"]["rms"], float)
    assert np.isfinite(rms[:, 0]).all() and np.isnan(rms[:, 1]).all()
    texts = cell_texts(rms, hm["diverged"], hm["cases"])
    for iy in range(2):
        value, note = texts[iy][0].split("\n")
        assert float(value) == pytest.approx(rms[iy, 0], rel=5e-3) and note == "1 of 2 diverged"
        assert texts[iy][1] == "diverged (2 of 2)"
    assert (texts[0][0] != texts[1][0]) == (rms[0, 0] != rms[1, 0])
    figures = {p.rsplit("/", 1)[-1] for p in summary["figures"]}
    assert {"heatmap_rms.png", "heatmap_settle_e.png", "heatmap_delta.png"} <= figures


def test_cell_texts_without_divergence_read_as_before():
    data = np.array([[np.inf, 0.5], [np.nan, 1.25]])
    assert cell_texts(data) == [["never", "0.5"], ["no case", "1.25"]]
    assert cell_texts(data, [[0, 0], [0, 0]], [[2, 2], [0, 2]]) == cell_texts(data)
    # A large grid names only what has no colour or diverged.
    big = np.ones((13, 13))
    div, ran = np.zeros((13, 13), int), np.full((13, 13), 3)
    div[0, 0], div[0, 1] = 3, 1
    texts = cell_texts(big, div.tolist(), ran.tolist())
    assert (texts[0][0], texts[0][1], texts[0][2]) == ("diverged (3 of 3)", "1 of 3 diverged", "")


def test_cells_that_differ_never_read_alike():
    # The colour scale spans the data: two cells both reading 0.0351 took its two ends.
    assert cell_texts(np.array([[0.035121, 0.035139]])) == [["0.03512", "0.03514"]]
    assert cell_texts(np.array([[0.1, 0.25], [0.1, 1.0]])) == [["0.1", "0.25"], ["0.1", "1"]]
    # Beyond 6 digits the values are shown at 6, alike or not.
    assert cell_texts(np.array([[1.0, 1.0 + 1e-12]])) == [["1", "1"]]

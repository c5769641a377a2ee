"""A sweep summary keeps the cells of refused cases: a grid column whose every case was invalid
vanished from the heatmaps, and a cell whose cases were all refused read "no case", as if the
sweep had not reached it.

Example 1 over 0.02 s: loop 2's k2 = -1 is refused on every seed (the grid's check at load is
bypassed, as for a grid too large to check); loop 2's k1 drawn from a normal law is refused on
the seeds that draw it <= 0."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fvsafc.experiments.experiment import parse_experiment
from fvsafc.experiments.sweep import run_sweep, summarize
from fvsafc.experiments.sweep_figures import cell_texts

EXPERIMENT = """\
[experiment]
name = "tiny_invalid"

[plant]
example = "example1"

[simulation]
t_final = 0.02

[sweep]
seeds = 4

[sweep.grid]
"controller.loop1.k1" = [150.0, 170.0]
"controller.loop2.k2" = [60.0, 80.0]

[sweep.random]
"controller.loop2.k1" = {normal = [20.0, 30.0]}
"""
K1, K2, DRAWN = "controller.loop1.k1", "controller.loop2.k2", "controller.loop2.k1"


def test_refused_cases_keep_their_cells_and_are_counted(tmp_path):
    exp = parse_experiment(EXPERIMENT, str(tmp_path / "tiny.toml"))
    refused_seeds = {s for s in exp.seeds if exp.draw(s)[DRAWN] <= 0}
    assert 0 < len(refused_seeds) < 4
    # k2 = -1 in place of 80: every case of that row is refused when its controllers are built.
    exp = dataclasses.replace(exp, grid={K1: [150.0, 170.0], K2: [60.0, -1.0]})
    store = tmp_path / "s.sqlite"
    run_sweep(exp, store=store)
    out = tmp_path / "summary"
    summary = summarize(store, out_dir=out)
    hm = summary["heatmaps"]
    # The row where every case was refused stays on the grid.
    assert (hm["x"], hm["y"], hm["x_values"], hm["y_values"]) == (K1, K2, [150.0, 170.0],
                                                                   [-1.0, 60.0])
    n_bad = len(refused_seeds)
    assert hm["invalid"] == [[4, 4], [n_bad, n_bad]]
    assert hm["cases"] == [[0, 0], [4 - n_bad, 4 - n_bad]] and hm["diverged"] == [[0, 0], [0, 0]]
    assert summary["invalid"] == 8 + 2 * n_bad
    rms = np.array(hm["mean_of_worst_loop"]["rms"], float)
    assert np.isnan(rms[0]).all() and np.isfinite(rms[1]).all()
    texts = cell_texts(rms, hm["diverged"], hm["cases"], hm["invalid"])
    assert texts[0] == ["invalid (4 of 4)", "invalid (4 of 4)"]
    for ix in range(2):
        value, note = texts[1][ix].split("\n")
        assert float(value) == pytest.approx(rms[1, ix], rel=5e-3)
        assert note == f"{n_bad} of 4 invalid"
    assert json.loads((out / "summary.json").read_text())["heatmaps"]["invalid"] == hm["invalid"]


def test_cell_texts_name_diverged_and_invalid_cases_together():
    data = np.array([[np.nan, 0.5, np.nan]])
    texts = cell_texts(data, [[1, 1, 0]], [[1, 3, 0]], [[2, 1, 0]])
    # No case ran to the end: both reasons; one that ran: its mean and both counts; none: none.
    assert texts == [["diverged (1 of 3)\ninvalid (2 of 3)",
                      "0.5\n1 of 4 diverged\n1 of 4 invalid", "no case"]]
    assert cell_texts(data, [[0, 0, 0]], [[2, 2, 0]], [[0, 0, 0]]) == cell_texts(data)

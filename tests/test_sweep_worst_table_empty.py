"""worst_cases.md says why a criterion has no row (a linear-smc sweep has no reaching time of
(15) to rank by) instead of a table header over nothing."""

from __future__ import annotations

from fvsafc.experiments.sweep import _worst_table

ROW = {"rms_worst_loop": 0.11, "case_index": 0, "seed": 0, "params": {"plant.kc": 1.0},
       "drawn": {}, "key": "k"}


def _summary(**kw) -> dict:
    return {"experiment": "one_mass", "cases": 3, "failed": 0, "diverged": 0, "invalid": 0,
            "invalid_cases": [], "units": {"rms_worst_loop": "m"}, "worst_rms": [ROW],
            "worst_reaching_ratio": [], "reaching_n_time": None} | kw


def test_a_criterion_without_any_case_is_explained():
    text = _worst_table(_summary())
    assert "| rms_worst_loop [m] | case |" in text and "| 0.11 | 0 | 0 | plant.kc = 1 | - |" in text
    part = text.split("## by reaching_ratio", 1)[1]
    assert "| reaching_ratio |" not in part
    assert part.strip().startswith("No case has a finite reaching_ratio (the time to stay in")


def test_with_rows_the_table_stays():
    row = {**ROW, "reaching_ratio": 1.5}
    del row["rms_worst_loop"]
    text = _worst_table(_summary(worst_reaching_ratio=[row]))
    assert "| reaching_ratio | case |" in text and "| 1.5 | 0 | 0 |" in text
    assert "No case has" not in text

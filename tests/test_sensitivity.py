"""The sensitivity study of the paper's open choices (fvsafc.studies.sensitivity)."""

from __future__ import annotations

import pytest

from fvsafc.studies.sensitivity import rms_distance, sensitivity_study, table1_distance


def test_distances_are_in_the_claims_units():
    paper = {"e1": 0.23, "e1dot": 0.27, "e2": 0.30, "e2dot": 0.38}
    assert table1_distance(paper, paper) == 0.0
    # 0.05 s is the tolerance below 0.25 s, 20 % above it.
    assert table1_distance({**paper, "e1": 0.28}, paper) == pytest.approx(1.0)
    assert table1_distance({**paper, "e2dot": 0.38 * 1.4}, paper) == pytest.approx(2.0)
    assert rms_distance([0.11, 0.2], [0.1, 0.25]) == pytest.approx(0.2)


@pytest.mark.slow
def test_study_rows_are_the_simulator_results():
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    rows = {(r["choice"], r["label"]): r for r in sensitivity_study((0,))}
    base = rows[("reading", "the suite's reading")]
    plant, ctrls = get_example("example1")
    res = simulate(plant, ctrls, 10.0, seed=0)
    assert base["example1"]["rms"][0.0] == pytest.approx(list(res.metrics.rms), rel=1e-12)
    # Each choice reaches the run: a change that is not applied would repeat the reading.
    for key in (("alpha1/alpha2", "1/3"), ("history t <= 0", "zero before t = 0"),
                ("sampling period", "2 ms"), ("eps source", "measured")):
        assert rows[key]["example1"]["rms"][0.0] != base["example1"]["rms"][0.0], key
    plant2, ctrls2 = get_example("example2", spring_k=0.0)
    st = simulate(plant2, ctrls2, 10.0, seed=0).metrics.settle_time
    k0 = rows[("spring constant", "k = 0")]
    assert "example1" not in k0
    assert k0["example2"]["table1"]["e2dot"] == pytest.approx(st["edot"][1])
    assert k0["example2"]["table1_before_noise"]["e1"] <= 3.0

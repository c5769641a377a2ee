"""The main job: the quick report regenerates, is deterministic, and its tables are the
library's."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from fvsafc.report.builder import ReportConfig, build_report


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    msgs = []
    index = build_report(ReportConfig(out=out, quick=True, progress=msgs.append))
    return out, index, msgs


def test_report_has_every_section_and_its_figures(quick_report):
    out, index, msgs = quick_report
    text = index.read_text()
    for heading in ("## Summary", "## Proofs of the paper's analytic claims",
                    "## Analytic settling-time analysis", "## Example 1", "## Example 2",
                    "## Baselines and ablations", "## Verification: the claims ledger",
                    "## Reproducibility"):
        assert heading in text, heading
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(figures) >= 17
    for rel in figures:
        path = out / rel
        assert path.exists() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", rel
    assert any("done in" in m for m in msgs)  # progress is shown per stage
    # Every figure written is shown, and a quick report draws one comparison per variant.
    assert sorted(str(p.relative_to(out)) for p in out.glob("figures/**/*.png")) == sorted(figures)
    assert sorted(f for f in figures if "/compare_" in f) == [
        f"figures/compare_{name}.png" for name in ("example1/example1-nominal",
                                                   "example1/example1-step",
                                                   "example1/example1-varying",
                                                   "example2/example2-nominal")]


def test_report_tables_are_the_library_results(quick_report):
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    out, index, _ = quick_report
    data = json.loads((out / "data.json").read_text())
    plant, ctrls = get_example("example1", variant="varying")
    res = simulate(plant, ctrls, 10.0, seed=0, throw=True)
    np.testing.assert_allclose(data["example1"]["varying"]["rms_seed0"], res.metrics.rms,
                               rtol=1e-12)
    text = index.read_text()
    row = next(ln for ln in text.splitlines() if ln.startswith("| varying |"))
    assert f"{res.metrics.rms[0]:.4f}, {res.metrics.rms[1]:.4f}" in row

    plant2, ctrls2 = get_example("example2")
    res2 = simulate(plant2, ctrls2, 10.0, seed=0, throw=True)
    assert data["example2"]["ours_seed0"]["e1"] == pytest.approx(res2.metrics.settle_time["e"][0])

    from fvsafc.theory import bounds

    b = data["bounds"][0]
    assert b["exact"] == pytest.approx(
        float(bounds.settling_time(b["V0"], b["beta1"], b["beta2"], b["a"], b["b"])), rel=1e-12)


def test_two_runs_give_identical_numbers(quick_report, tmp_path):
    out, _, _ = quick_report
    again = build_report(ReportConfig(out=tmp_path, quick=True, progress=lambda m: None))
    assert (tmp_path / "data.json").read_text() == (out / "data.json").read_text()
    assert again.exists()
    # A rerun with the same numbers leaves the tracked files as they were, byte for byte
    # (wall times go to the untracked timings.json).
    for name in ("index.md", "index.html", *(str(p.relative_to(out)) for p in
                                              sorted(out.glob("figures/**/*.png"))),
                 *(str(p.relative_to(out)) for p in sorted(out.glob("certificates/*")))):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name


def test_reaching_block_prints_the_library_figures(quick_report):
    from fvsafc.audit.traces import example_run
    from fvsafc.simulation.reaching import reaching_report

    out, index, _ = quick_report
    data = json.loads((out / "data.json").read_text())
    run, _ = example_run("example2", "nominal", 0)
    want = reaching_report(run.laws, run.t, run.s, run.e, run.edot, run.eps,
                           floor=run.metrics.band)
    got = data["reaching"]["example2"]["seed0"]
    assert len(got) == len(want) == 2
    for w, g in zip(want, got):
        assert g["ratio"] == w["ratio"] and g["layer"]["delta"] == w["layer"]["delta"]
    row = next(ln for ln in index.read_text().splitlines() if ln.startswith("| example2 | 2 | "))
    assert f"**{want[1]['ratio']:.4g}**" in row
    figures = sorted((out / "figures").glob("reaching_theta_example?_loop?.png"))
    assert len(figures) == 4 and all(p.read_bytes()[:4] == b"\x89PNG" for p in figures)
    # The kept worst cases replay to the ratio their file's header records.
    name = "analysis/experiments/pendulum_falsify_worst.toml"
    worst = data["reaching_worst_cases"][name]
    first = (Path(__file__).resolve().parents[1] / name).read_text().splitlines()[0]
    recorded = float(first.split("theta_ratio ")[1].split(",")[0])
    assert worst[0]["ratio"] == pytest.approx(recorded, rel=1e-3)


def test_ledger_is_written_with_a_verdict_per_claim(quick_report):
    out, _, _ = quick_report
    ledger = json.loads((out / "ledger.json").read_text())
    data = json.loads((out / "data.json").read_text())
    assert {c["id"] for c in ledger["claims"]} == set(data["ledger"])
    assert all(c["verdict"] for c in ledger["claims"])
    assert data["ledger"]["lemma1"]["verdict"] == "refuted"


def test_no_temporary_files_are_left_behind(quick_report):
    out, _, _ = quick_report
    assert not list(out.rglob("*.tmp"))


def test_a_baseline_over_the_budget_is_not_ranked():
    # A baseline whose tuning broke FVSAFC's max |u| budget had been ranked first ("FVSAFC
    # ranks 5 of 7 (best: gd-fuzzy)") while the gains table showed it at 34.6 > 17.0.
    from fvsafc.report.plant_report import rms_rank

    def run(name, rms):
        return {"controller": name, "rms": rms}

    data = {"results": [run("fvsafc", [0.02, 0.03]), run("gd-fuzzy", [0.001, 0.001]),
                        run("linear-smc", [0.03, 0.04]), run("linear-smc-sgn", [0.01, None])],
            "tuning": {"gd-fuzzy": {"feasible": [True, False]},
                       "linear-smc": {"feasible": [True, True]},
                       "linear-smc-sgn": {"feasible": [True, True]}}}
    rank = rms_rank(data)
    assert rank["order"] == ["fvsafc", "linear-smc"] and rank["fvsafc"] == 1
    assert rank["of"] == 2 and rank["over_budget"] == ["gd-fuzzy"]
    data["tuning"]["gd-fuzzy"]["feasible"] = [True, True]
    assert rms_rank(data)["order"][0] == "gd-fuzzy" and rms_rank(data)["fvsafc"] == 2

"""Reaching in N-time over sweeps: batch_reaching, the stored columns and their summary."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pytest

from fvsafc.common.jsonsafe import json_safe
from fvsafc.experiments.build import build, initial_weights, n_rules, simulate_config
from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.store import ResultStore, StoreSchemaMismatch
from fvsafc.experiments.store_columns import (
    REACHING_COLUMNS,
    REACHING_NAMES,
    SCHEMA_VERSION,
    SWEEP_COLUMNS,
)
from fvsafc.experiments.sweep import run_sweep, summarize
from fvsafc.experiments.sweep_reaching import QUANTILES, format_reaching_summary

SWEEP = '''
[experiment]
name = "{name}"
[plant]
example = "example1"
d = ["dist*sin(2*t)", "dist*cos(2*t)"]
[plant.parameters]
dist = {dist}
[simulation]
t_final = 2.0
[sweep]
seeds = {seeds}
reaching = {reaching}
[sweep.random]
"plant.x0" = {{ spread = 0.5 }}
'''
#: Loop gains k1, k2 at a tenth of the paper's (Example 1: 170, 60 and 250, 40).
WEAK = "".join(f"[[controller.loop]]\nk1 = {k1}\nk2 = {k2}\n" for k1, k2 in ((17.0, 6.0),
                                                                           (25.0, 4.0)))


def _experiment(tmp_path, name="reach", *, dist=0.5, seeds=3, reaching="true", extra=""):
    path = tmp_path / f"{name}.toml"
    path.write_text(SWEEP.format(name=name, dist=dist, seeds=seeds, reaching=reaching) + extra)
    return path


def _rows(store) -> list[dict]:
    """The stored cases, read with sqlite3 itself (not through the store's reader)."""
    db = sqlite3.connect(store)
    try:
        db.row_factory = sqlite3.Row
        return [dict(r) for r in db.execute("SELECT * FROM cases ORDER BY case_index")]
    finally:
        db.close()


def _single_run(exp, case) -> list[dict]:
    """The case run alone, as ``fvsafc simulate --json`` gives its reaching object."""
    return simulate_config(exp.resolve(case.params, case.seed), throw=True).as_dict()["reaching"]


def _get(loop: dict, path: tuple[str, ...], *, strict: bool = False):
    """The figure at ``path``; None where the object has no such key (unless ``strict``)."""
    for k in path:
        if not strict and k not in loop:
            return None
        loop = loop[k]
    return loop


# ---------------------------------------------------------------------------- batch_reaching
def test_batch_reaching_is_simulate_bit_for_bit(tmp_path):
    from fvsafc.simulation.batch_reaching import batch_reaching
    from fvsafc.simulation.simulator import simulate

    exp = parse_experiment(_experiment(tmp_path).read_text(), "reach.toml")
    cases = list(exp.cases(3))
    cfgs = [exp.resolve(c.params, c.seed) for c in cases]
    b = build(cfgs[0])
    s = b.simulation
    x0 = np.array([c["plant"]["x0"] for c in cfgs])
    assert len({tuple(x) for x in x0}) == 3       # the cases differ in x(0) and weights
    w = np.stack([initial_weights(c.seed, 2, n_rules(b)) for c in cases])
    kw = dict(dt=s["dt"], substeps=s["substeps"], seed=s["seed"], band=s["band"],
              divergence_bound=s["divergence_bound"])
    got = batch_reaching(b.plant, list(b.controllers), x0, w, s["t_final"], **kw)
    for j, case in enumerate(got):
        res = simulate(b.plant.with_changes(x0=tuple(x0[j])), list(b.controllers),
                       s["t_final"], weights=w[j], **kw)
        want = res.as_dict()["reaching"]
        assert case.status == "ok"
        # Same inputs to the same compiled function: equal to the last bit, every figure.
        assert json.dumps(json_safe(case.reaching), sort_keys=True) == json.dumps(
            want, sort_keys=True)
    assert got[0].reaching[0]["t_r"] != got[1].reaching[0]["t_r"]


def test_batch_reaching_refuses_bad_shapes_before_running(tmp_path):
    from fvsafc.common.errors import ParameterError
    from fvsafc.simulation.batch_reaching import batch_reaching

    exp = parse_experiment(_experiment(tmp_path).read_text(), "reach.toml")
    b = build(exp.config)
    with pytest.raises(ParameterError, match=r"weights must have shape \(2, 2, 2, "):
        batch_reaching(b.plant, list(b.controllers), np.zeros((2, 4)), np.zeros((2, 2, 2, 1)),
                       1.0)


# ---------------------------------------------------------------------------- stored columns
@pytest.fixture(scope="module")
def paper_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("reach")
    path = _experiment(tmp, seeds=4)
    report = run_sweep(path, store=tmp / "reach.sqlite")
    assert report.cases_done == 4 and report.failed == 0
    return parse_experiment(path.read_text(), str(path)), tmp / "reach.sqlite", tmp


#: Columns and the figures of the reaching object they must hold, written out here apart from
#: REACHING_COLUMNS so that a column mapped to the wrong figure fails.
EXPECTED = {"t_r": lambda r: r["t_r"], "theta_ratio": lambda r: r["ratio"],
            "theta_ratio_low": lambda r: r["ratio_low"], "T_to_delta": lambda r: r["T_to_delta"],
            "N_min": lambda r: r["N_min"], "layer_delta": lambda r: r["layer"]["delta"],
            "layer_D": lambda r: r["layer"]["D"],
            "layer_invariant": lambda r: float(r["layer"]["invariant"]),
            "max_s_over_delta": lambda r: r["layer"]["max_s_over_delta"]}


def test_columns_equal_the_single_run_reaching_object(paper_sweep):
    exp, store, _ = paper_sweep
    rows = _rows(store)
    for case, row in zip(exp.cases(), rows):
        assert row["key"] == case.key
        for loop in _single_run(exp, case):
            i = loop["loop"]
            assert loop["reached"]
            for name, figure in EXPECTED.items():
                assert row[f"{name}_{i}"] == figure(loop), (name, i)
            for name, path, _ in REACHING_COLUMNS:
                want = _get(loop, path)
                got = row[f"{name}_{i}"]
                if want is None:
                    assert got is None, (name, i)
                else:
                    # SQLite REAL is the double itself; booleans are stored as 1/0.
                    assert got == float(want), (name, i, got, want)
            assert row[f"t_r_{i}"] is not None and row[f"layer_invariant_{i}"] in (0.0, 1.0)


def test_summary_quantiles_come_from_the_stored_column(paper_sweep):
    _, store, tmp = paper_sweep
    out = tmp / "summary"
    first = summarize(store, out)["reaching_n_time"]
    col = np.array([r["theta_ratio_1"] for r in _rows(store)])
    d = first["per_loop"][0]["distributions"]["theta_ratio"]
    q = np.quantile(col, [p for _, p in QUANTILES])
    assert [d[name] for name, _ in QUANTILES] == [float(v) for v in q]
    assert d["n"] == 4 and first["per_loop"][0]["shares"]["theta_ratio_above_1"]["of"] == 4
    assert sum(first["histogram"]["counts"][0]) == 4
    assert (out / "theta_ratio.png").read_bytes()[:4] == b"\x89PNG"
    assert "theta_ratio" in json.loads((out / "summary.json").read_text())["reaching_n_time"][
        "histogram"]["of"]
    # Changing the stored value changes the summary: it is read, not carried over.
    db = sqlite3.connect(store)
    with db:
        db.execute("UPDATE cases SET theta_ratio_1 = 7.5, layer_invariant_2 = 0 "
                   "WHERE case_index = 0")
    db.close()
    again = summarize(store)["reaching_n_time"]
    assert again["per_loop"][0]["distributions"]["theta_ratio"]["max"] == 7.5
    assert again["per_loop"][0]["shares"]["theta_ratio_above_1"]["count"] == 1 + sum(
        v > 1 for v in col[1:])
    assert again["per_loop"][1]["shares"]["layer_invariance_violated"]["count"] >= 1
    assert any("ratio > 1 in" in line for line in format_reaching_summary(again))
    # Worst cases by the ratio, as the stored columns rank them, and in worst_cases.md.
    worst = again["worst"]
    assert worst[0]["case_index"] == 0 and worst[0]["theta_ratio"] == 7.5 and worst[0]["loop"] == 1
    rows = _rows(store)
    by_ratio = sorted(rows, key=lambda r: -max(r["theta_ratio_1"], r["theta_ratio_2"]))
    assert [w["case_index"] for w in worst] == [r["case_index"] for r in by_ratio]
    table = (out / "worst_cases.md").read_text()
    section = table.split("## by theta_ratio")[1].strip().splitlines()[2:]
    top = first["worst"][0]      # the file was written before the update
    assert len(section) == 2 + len(rows)
    assert section[2].startswith(f"| {top['theta_ratio']:.4g} | {top['loop']} | ")
    # The paper's gains: no entry later than the bound beyond the sampling (no false alarm).
    for e in first["per_loop"]:
        assert e["reached"] == 4 and e["shares"]["theta_ratio_low_above_1"]["count"] == 0
        assert e["shares"]["layer_invariance_violated"]["count"] == 0


def test_weakened_controller_shows_in_the_columns(tmp_path):
    # k1, k2 at a tenth with a large disturbance: the entry in N-time comes later than the
    # pure law's corrected time (the falsification objective finds the same, test_reaching).
    path = _experiment(tmp_path, "weak", dist=30.0, seeds=2, extra=WEAK)
    run_sweep(path, store=tmp_path / "weak.sqlite")
    summary = summarize(tmp_path / "weak.sqlite")["reaching_n_time"]
    loop2 = summary["per_loop"][1]
    assert loop2["reached"] == 2
    # Beyond the sampling: theta at the sample before t_r is already past the bound.
    assert loop2["shares"]["theta_ratio_low_above_1"] == {"count": 2, "of": 2, "share": 1.0}
    assert loop2["distributions"]["theta_ratio_low"]["min"] > 1.2
    rows = _rows(tmp_path / "weak.sqlite")
    assert all(r["theta_ratio_low_2"] > 1.2 and r["theta_ratio_2"] >= r["theta_ratio_low_2"]
               for r in rows)


def test_a_sweep_without_reaching_stores_nulls(tmp_path):
    path = _experiment(tmp_path, "plain", seeds=2, reaching="false")
    run_sweep(path, store=tmp_path / "plain.sqlite")
    rows = _rows(tmp_path / "plain.sqlite")
    assert all(r[f"{m}_{i}"] is None for r in rows for m in REACHING_NAMES for i in (1, 2))
    assert all(r["reach_bound_1"] is not None and r["rms_1"] is not None for r in rows)
    summary = summarize(tmp_path / "plain.sqlite", tmp_path / "out")
    assert summary["reaching_n_time"] is None
    assert not (tmp_path / "out" / "theta_ratio.png").exists()
    assert format_reaching_summary(summary["reaching_n_time"]) == []
    assert "theta_ratio" not in (tmp_path / "out" / "worst_cases.md").read_text()


# ---------------------------------------------------------------------------- file and store
def test_reaching_key_is_checked_and_changes_the_fingerprint(tmp_path):
    from fvsafc.experiments.config import ExperimentError

    on = parse_experiment(_experiment(tmp_path, "a").read_text(), "a.toml")
    off = parse_experiment(_experiment(tmp_path, "b", reaching="false").read_text(), "b.toml")
    default = parse_experiment(_experiment(tmp_path, "c").read_text().replace(
        "reaching = true\n", ""), "c.toml")
    assert on.reaching and not off.reaching and not default.reaching
    assert off.fingerprint == default.fingerprint != on.fingerprint
    with pytest.raises(ExperimentError, match=r"sweep\.reaching: must be true or false, got "
                                              r"int 1"):
        parse_experiment(_experiment(tmp_path, "d", reaching="1").read_text(), "d.toml")


def test_a_store_of_the_previous_layout_is_refused_by_name(tmp_path):
    from fvsafc.simulation.metrics import METRIC_NAMES

    path = tmp_path / "old.sqlite"
    old_columns = [f"{m}_1" for m in (*METRIC_NAMES, "s0", "reach_bound")]
    db = sqlite3.connect(path)
    with db:
        db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
        db.executemany("INSERT INTO meta VALUES (?, ?)", [
            ("fingerprint", "f"), ("n_loops", "1"), ("name", "old"),
            ("schema_version", "2"), ("columns", json.dumps(old_columns))])
        db.execute("CREATE TABLE cases (key TEXT PRIMARY KEY)")
    db.close()
    assert SCHEMA_VERSION == 3 and set(REACHING_NAMES) <= set(SWEEP_COLUMNS)
    with pytest.raises(StoreSchemaMismatch, match=rf"store {path} was written with result-store "
                                                  r"schema 2, this fvsafc writes schema 3 \("
                                                  r".*REACHING_COLUMNS"):
        ResultStore(path, "f", 1, "old")
    with pytest.raises(StoreSchemaMismatch, match="schema 2"):
        summarize(path)


def test_column_paths_name_keys_of_the_reaching_object():
    # Every path must exist in a reached loop's object, so no column is silently always NULL.
    from fvsafc.simulation.reaching import LoopLaw, loop_reaching

    law = LoopLaw("fast_terminal", "two_power", (1.0, 0.15, 1.2, 1.1), (250.0, 40.0, 1.1, 0.4))
    t = np.arange(400) * 1e-3
    s = 0.3 * np.exp(-30 * t)
    e = 0.2 * np.exp(-5 * t)
    out = loop_reaching(law, t, s, e, -5 * e, 0.01 * np.sin(t), floor=5e-3)
    assert out["reached"]
    never = loop_reaching(law, t, s + 1.0, e, -5 * e, 0 * t)   # |s| > 1 throughout
    assert not never["reached"]
    for name, path, _ in REACHING_COLUMNS:
        v = _get(never if name == "theta_end_ratio" else out, path, strict=True)
        assert v is None or math.isfinite(float(v)), name


def test_the_sweeps_page_documents_every_reaching_column():
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    rows = [line for line in page.splitlines() if line.startswith("| `")]
    for name in REACHING_NAMES:
        assert any(f"`{name}`" in line.split("|")[1] for line in rows), name


def test_the_command_prints_and_returns_the_distributions(paper_sweep, capsys):
    from fvsafc.cli import main

    exp, store, tmp = paper_sweep
    assert main(["sweep", exp.file, "--store", str(store), "--summary", str(tmp / "cli")]) == 0
    printed = capsys.readouterr().out
    lines = [ln for ln in printed.splitlines() if ln.startswith("reaching loop ")]
    assert len(lines) == 2 and "theta(t_r)/T min " in lines[0] and " of " not in lines[0]
    assert f"wrote {tmp / 'cli'}/theta_ratio.png" in printed
    # Every file written is listed (worst_cases.md was written but not named).
    for name in ("summary.json", "worst_cases.md"):
        assert f"wrote {tmp / 'cli'}/{name}" in printed and (tmp / "cli" / name).is_file()
    assert main(["sweep", exp.file, "--store", str(store), "--summary", str(tmp / "cli"),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cases_run_now"] == 0       # all stored: only the summary is computed
    per_loop = out["summary"]["reaching_n_time"]["per_loop"]
    assert [e["reached"] for e in per_loop] == [4, 4]
    assert main(["validate", exp.file]) == 0
    assert "reaching columns (one traced run per case)" in capsys.readouterr().out


def test_the_reaching_sweep_files_load_and_match_their_plant_file():
    from pathlib import Path

    from fvsafc.experiments.schema import load_experiment

    root = Path(__file__).resolve().parents[1]
    ex1 = load_experiment(root / "analysis/sweeps/example1_reaching.toml")
    pend = load_experiment(root / "analysis/sweeps/pendulum_reaching.toml")
    plant = load_experiment(root / "analysis/plants/pendulum.toml")
    assert ex1.reaching and pend.reaching and not plant.reaching
    assert ex1.n_cases == 200 and pend.n_cases == 100
    # The same plant, controller and run as the user-plant file.
    for table in ("plant", "controller", "simulation"):
        assert pend.config[table] == plant.config[table], table

"""Sweeps: every case exactly once in the store, through a SIGKILL and a resume, locally and on a
dask LocalCluster from the same file; batch metrics equal single traced runs; summaries;
falsification writes a replayable worst case."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fvsafc.cli import main
from fvsafc.experiments.experiment import load_experiment, parse_experiment, simulate_config
from fvsafc.experiments.store import (
    LOOP_METRICS,
    SCHEMA_VERSION,
    ResultStore,
    StoreMismatch,
    StoreSchemaMismatch,
)
from fvsafc.experiments.sweep import run_sweep, summarize
from fvsafc.simulation.metrics import METRIC_NAMES

ROOT = Path(__file__).resolve().parents[1]

SMALL = '''
[experiment]
name = "small"
[plant]
example = "example1"
[simulation]
t_final = 0.5
[sweep]
seeds = 3
batch_size = 4
[sweep.grid]
"controller.k1" = [150.0, 190.0]
"controller.loop2.k2" = [30.0, 50.0]
[sweep.random]
"plant.x0" = {spread = 0.2}
'''


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return load_experiment(path)


def _rows(store_path):
    db = sqlite3.connect(store_path)
    cols = [c[1] for c in db.execute("PRAGMA table_info(cases)")]
    rows = {r[0]: dict(zip(cols, r)) for r in db.execute("SELECT * FROM cases")}
    db.close()
    return rows


def test_every_case_once_and_batch_equals_single_run(small, tmp_path):
    store = tmp_path / "s.sqlite"
    rep = run_sweep(small, store=store)
    assert (rep.cases_total, rep.cases_done, rep.cases_run_now) == (12, 12, 12)
    rows = _rows(store)
    assert set(rows) == {c.key for c in small.cases()}
    # One case against its traced single run (same compiled loop, other driver).
    case = list(small.cases())[7]
    row = rows[case.key]
    assert json.loads(row["params"]) == case.params
    res = simulate_config(small.resolve(case.params, case.seed))
    assert (row["status"], row["message"], row["fail_step"]) == ("ok", "", -1)
    for i in range(2):
        # Every metric of the table is a column, with the value the traced run reports.
        for m in METRIC_NAMES:
            assert row[f"{m}_{i + 1}"] == pytest.approx(res.metrics.values[m][i], rel=1e-12), m
        assert row[f"s0_{i + 1}"] == pytest.approx(res.s[0, i], rel=1e-12)
    again = run_sweep(small, store=store)
    assert (again.cases_done, again.cases_run_now) == (12, 0)


def test_limit_then_resume_runs_only_the_rest(small, tmp_path):
    store = tmp_path / "s.sqlite"
    first = run_sweep(small, store=store, limit=5)
    assert (first.cases_total, first.cases_run_now) == (5, 5)
    rest = run_sweep(small, store=store)
    assert (rest.cases_run_now, rest.cases_done) == (7, 12)


def test_store_refuses_another_experiment(small, tmp_path):
    store = tmp_path / "s.sqlite"
    run_sweep(small, store=store, limit=1)
    other = parse_experiment(SMALL.replace("t_final = 0.5", "t_final = 0.25"), "o.toml")
    with pytest.raises(StoreMismatch, match="holds experiment 'small'"):
        run_sweep(other, store=store)


def test_store_commit_is_exactly_once(tmp_path):
    with ResultStore(tmp_path / "x.sqlite", "fp", 1) as db:
        row = {"key": "k", "case_index": 0, "seed": 0, "params": {}, "drawn": {},
               "status": "ok", "message": "", "fail_step": -1, **{m: [1.0] for m in LOOP_METRICS}}
        assert db.commit([row]) == 1
        assert db.commit([row, {**row, "key": "k2"}]) == 1
        assert db.count() == 2 and db.duplicates() == 0
        row_nan = {**row, "key": "k3", "rms": [float("nan")], "settle_e": [float("inf")]}
        db.commit([row_nan])
        got = [r for r in db.rows() if r["key"] == "k3"][0]
        assert got["rms_1"] is None and got["settle_e_1"] == float("inf")


def test_store_refuses_a_store_of_the_former_schema(tmp_path):
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
    db.executemany("INSERT INTO meta VALUES (?, ?)",
                   [("fingerprint", "fp"), ("n_loops", "1"), ("name", "old")])
    db.execute("CREATE TABLE cases (key TEXT PRIMARY KEY, case_index INTEGER, seed INTEGER, "
               "params TEXT, drawn TEXT, diverged INTEGER, fail_step INTEGER, rms_1 REAL, "
               "finished REAL)")
    db.commit()
    db.close()
    message = rf"written with result-store schema 1, this fvsafc writes schema {SCHEMA_VERSION}"
    with pytest.raises(StoreSchemaMismatch, match=message):
        ResultStore(path, "fp", 1)
    with pytest.raises(StoreSchemaMismatch, match=message):
        summarize(path)
    # Refused without a change: the old table is as it was.
    db = sqlite3.connect(path)
    assert "diverged" in [c[1] for c in db.execute("PRAGMA table_info(cases)")]
    db.close()
    # A new store records its schema, and opens again.
    with ResultStore(tmp_path / "new.sqlite", "fp", 1) as new:
        assert new.meta["schema_version"] == str(SCHEMA_VERSION)
    ResultStore(tmp_path / "new.sqlite", "fp", 1).close()


FAILING = """
[experiment]
name = "failing"
[plant]
example = "example1"
[simulation]
t_final = 0.2
divergence_bound = 40.0
[sweep]
seeds = 2
[sweep.grid]
"plant.x1" = [0.2, 50.0]
"""


def test_a_sweep_stores_the_status_of_each_case(tmp_path):
    path = tmp_path / "failing.toml"
    path.write_text(FAILING)
    exp = load_experiment(path)
    store = tmp_path / "f.sqlite"
    rep = run_sweep(exp, store=store)
    assert (rep.cases_run_now, rep.diverged, rep.failed) == (4, 2, 2)
    assert rep.statuses == {"ok": 2, "diverged": 2}
    rows = sorted(_rows(store).values(), key=lambda r: r["case_index"])
    for r in rows:
        bad = json.loads(r["params"])["plant.x1"] == 50.0
        assert r["status"] == ("diverged" if bad else "ok")
        if bad:
            # x1 = 50 is beyond the bound at t = 0: diverged there, not after the first step.
            assert r["message"] == ("simulation diverged at t = 0.0000 s: loop 1, state x1 "
                                    "(x[0]) = 50 (bound 40)")
            assert r["fail_step"] == 0 and r["rms_1"] is None and r["energy_2"] is None
        else:
            assert r["message"] == "" and r["rms_1"] > 0
    out = summarize(store)
    assert (out["cases"], out["failed"], out["diverged"]) == (4, 2, 2)
    assert out["statuses"] == {"ok": 2, "diverged": 2}


DELAY = """
[experiment]
name = "delay"
[plant]
example = "example1"
tau = ["0.7*cos(t) + tau_b", "0.7*cos(t) + tau_b"]
[plant.parameters]
tau_b = 2.0
[simulation]
t_final = 0.3
[sweep]
seeds = 2
batch_size = 3
[sweep.grid]
"plant.tau_b" = [2.0, -1.0, 1.5]
"""


def _by_case(store_path):
    return {(json.dumps(json.loads(r["params"]), sort_keys=True), r["seed"]): r
            for r in _rows(store_path).values()}


def test_a_case_the_simulator_refuses_is_stored_invalid_and_the_sweep_goes_on(tmp_path):
    path = tmp_path / "delay.toml"
    path.write_text(DELAY)
    exp = load_experiment(path)
    store = tmp_path / "d.sqlite"
    rep = run_sweep(exp, store=store)
    assert (rep.cases_total, rep.cases_done, rep.cases_run_now) == (6, 6, 6)
    assert (rep.invalid, rep.failed, rep.statuses) == (2, 2, {"ok": 4, "invalid": 2})
    assert rep.as_dict()["invalid"] == 2
    rows = _by_case(store)
    for (params, _), r in rows.items():
        if json.loads(params)["plant.tau_b"] == -1.0:
            assert r["status"] == "invalid" and r["fail_step"] == -1
            assert r["message"] == ("delay tau_1(t) must be >= 0, got tau_1 = -0.3 at t = 0 s "
                                    "(min -0.331264 at t = 0.3 s)")
            assert all(r[f"{m}_{i}"] is None for m in LOOP_METRICS for i in (1, 2))
        else:
            assert r["status"] == "ok" and r["rms_1"] > 0
    # The valid cases are those of the sweep without the bad point, to the bit.
    good = tmp_path / "good.toml"
    good.write_text(DELAY.replace("[2.0, -1.0, 1.5]", "[2.0, 1.5]"))
    run_sweep(load_experiment(good), store=tmp_path / "g.sqlite")
    metric_cols = [f"{m}_{i}" for m in LOOP_METRICS for i in (1, 2)]
    for case, r in _by_case(tmp_path / "g.sqlite").items():
        assert [rows[case][c] for c in metric_cols] == [r[c] for c in metric_cols]
    # Stored once: a rerun has nothing left to do.
    again = run_sweep(exp, store=store)
    assert (again.cases_done, again.cases_run_now, again.invalid) == (6, 0, 0)
    out = summarize(store, tmp_path / "summary")
    assert (out["cases"], out["failed"], out["invalid"]) == (6, 2, 2)
    assert [c["case_index"] for c in out["invalid_cases"]] == [2, 3]
    assert out["invalid_cases"][0]["message"].startswith("delay tau_1(t) must be >=")
    table = (tmp_path / "summary" / "worst_cases.md").read_text()
    assert "(6 cases, 2 failed, 0 of them diverged, 2 invalid)" in table
    assert "| 2 | 0 | plant.tau_b = -1 | delay tau_1(t) must be >=" in table


def test_a_sweep_of_invalid_cases_only_is_summarized_by_its_counts(tmp_path):
    exp = parse_experiment(DELAY.replace("[2.0, -1.0, 1.5]", "[-1.0, -2.0]"), "bad.toml")
    rep = run_sweep(exp, store=tmp_path / "b.sqlite")
    assert (rep.cases_done, rep.invalid, rep.statuses) == (4, 4, {"invalid": 4})
    out = summarize(tmp_path / "b.sqlite", tmp_path / "summary")
    assert (out["cases"], out["failed"], out["invalid"], out["figures"]) == (4, 4, 4, [])
    written = json.loads((tmp_path / "summary" / "summary.json").read_text())
    assert (written["invalid"], len(written["invalid_cases"])) == (4, 4)
    table = (tmp_path / "summary" / "worst_cases.md").read_text()
    assert "No case ran to t_final: no statistics." in table


def test_a_refused_gain_is_stored_invalid(tmp_path):
    from fvsafc.experiments.sweep import run_cases

    # A random draw of a gain is not checked at load (only the ends of uniform draws are):
    # the seeds that draw k2 <= 0 are refused when their controllers are built.
    text = SMALL.split("[sweep]")[0] + """
[sweep]
seeds = 6
[sweep.random]
"controller.loop2.k2" = {normal = [10.0, 20.0]}
"""
    exp = parse_experiment(text, "random-k2.toml")
    negative = [s for s in exp.seeds if exp.draw(s)["controller.loop2.k2"] <= 0]
    assert 0 < len(negative) < 6
    rep = run_sweep(exp, store=tmp_path / "k.sqlite")
    assert (rep.cases_done, rep.invalid, rep.statuses.get("ok")) == (6, len(negative),
                                                                     6 - len(negative))
    rows = _rows(tmp_path / "k.sqlite").values()
    bad = sorted(r["seed"] for r in rows if r["status"] == "invalid")
    assert bad == negative
    assert all(r["message"].startswith("controller.loop2.k2 must be > 0, got -")
               for r in rows if r["status"] == "invalid")
    # A grid point the loader did not see (above its limit of points, say): refused alone,
    # the other points of the sweep run.
    small = parse_experiment(SMALL.split("[sweep.random]")[0], "small.toml")
    unchecked = dataclasses.replace(small, grid={"controller.loop2.k2": [30.0, -1.0, 50.0]})
    rep = run_sweep(unchecked, store=tmp_path / "u.sqlite")
    assert (rep.cases_done, rep.statuses) == (9, {"ok": 6, "invalid": 3})
    assert {r["case_index"] for r in _rows(tmp_path / "u.sqlite").values()
            if r["status"] == "invalid"} == {3, 4, 5}
    cases = [(0, 0, {"controller.loop2.k2": -1.0}, "bad"),
             (1, 0, {"controller.loop2.k2": 30.0}, "good"),
             (2, 1, {"plant.x1": float("nan")}, "nan")]
    out = {r["key"]: r for r in run_cases(small.source, small.file, cases, 1)}
    assert out["bad"]["status"] == "invalid"
    assert out["bad"]["message"] == "controller.loop2.k2 must be > 0, got -1"
    assert out["nan"]["status"] == "invalid"
    assert out["nan"]["message"] == "plant.x0 must be finite, got [nan, 0.5, 0.6, 0.4]"
    assert out["good"]["status"] == "ok" and out["good"]["rms"][0] > 0


KILL = '''
[experiment]
name = "kill"
[plant]
example = "example1"
[simulation]
t_final = 1.0
[sweep]
seeds = 400
batch_size = 8
[sweep.random]
"plant.x0" = {spread = 0.3}
'''


def test_sigkill_mid_sweep_then_resume_ends_with_every_case_once(tmp_path):
    path = tmp_path / "kill.toml"
    path.write_text(KILL)
    store = tmp_path / "kill.sqlite"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "fvsafc.cli", "sweep", str(path), "--store",
                             str(store), "--json"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    count, deadline = 0, time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if store.exists():
                try:
                    db = sqlite3.connect(store, timeout=5)
                    count = db.execute("SELECT COUNT(*) FROM cases").fetchone()[0]
                    db.close()
                except sqlite3.OperationalError:
                    count = 0      # tables not created yet
                if count >= 16:
                    break
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    db = sqlite3.connect(store)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    killed_at = db.execute("SELECT COUNT(*) FROM cases").fetchone()[0]
    db.close()
    assert 16 <= killed_at < 400, "the sweep was not interrupted mid-way"
    exp = load_experiment(path)
    rep = run_sweep(exp, store=store)
    assert rep.cases_run_now == 400 - killed_at
    assert rep.cases_done == 400
    rows = _rows(store)
    assert len(rows) == 400 and set(rows) == {c.key for c in exp.cases()}
    assert sorted(r["case_index"] for r in rows.values()) == list(range(400))


@pytest.mark.slow
def test_localcluster_runs_the_same_file_to_the_same_results(small, tmp_path):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local.sqlite"
    run_sweep(small, store=local)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rep = run_sweep(small, store=tmp_path / "dask.sqlite", scheduler=cluster.scheduler_address)
    assert rep.executor.startswith("dask tcp://")
    assert (rep.cases_done, rep.cases_run_now) == (12, 12)
    a, b = _rows(local), _rows(tmp_path / "dask.sqlite")
    assert set(a) == set(b)
    metric_cols = [c for c in next(iter(a.values())) if c[:-2] in LOOP_METRICS]
    for key in a:
        assert [a[key][c] for c in metric_cols] == [b[key][c] for c in metric_cols]


def test_summaries_heatmaps_reaching_and_worst_cases(small, tmp_path):
    store = tmp_path / "s.sqlite"
    run_sweep(small, store=store)
    out = summarize(store, tmp_path / "summary", top=3)
    hm = out["heatmaps"]
    assert (hm["x"], hm["y"]) == ("controller.k1", "controller.loop2.k2")
    for grid in hm["mean_of_worst_loop"].values():
        assert np.array(grid).shape == (2, 2)
    assert len(out["worst_rms"]) == 3
    assert out["worst_rms"][0]["rms_worst_loop"] >= out["worst_rms"][-1]["rms_worst_loop"]
    reach = out["per_loop"][0]["reaching"]
    assert reach["cases_with_bound"] == 12
    assert (reach["bound_certified"] + reach["candidates_above_bound"]
            + reach["never_stayed_in_band"]) == 12
    figs = {Path(f).name for f in out["figures"]}
    assert {"heatmap_rms.png", "heatmap_settle_e.png", "heatmap_max_abs_u.png"} <= figs
    assert json.loads((tmp_path / "summary" / "summary.json").read_text())["cases"] == 12
    # Example 1's loops are in rad and its surface (2) in the unit of e: every metric names it.
    assert out["units"] == {"rms": "rad", "rms_worst_loop": "rad", "settle_e": "s",
                            "max_abs_u": "rad/s^2", "delta": "rad", "reaching_ratio": ""}
    assert hm["units"] == out["units"]
    table = (tmp_path / "summary" / "worst_cases.md").read_text()
    assert "| rms_worst_loop [rad] |" in table and "| reaching_ratio |" in table
    # Written atomically: no temporary file is left beside them, only the manifest of what
    # the summary wrote (the next one removes what it does not write again).
    assert [p.name for p in (tmp_path / "summary").iterdir()
            if p.name.startswith(".")] == [".fvsafc-summary-files"]


def test_sweep_command_json(small, tmp_path, capsys):
    from fvsafc.cli import main

    assert main(["sweep", small.file, "--store", str(tmp_path / "c.sqlite"), "--limit", "4",
                 "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["cases_total"], out["cases_done"], out["cases_run_now"]) == (4, 4, 4)
    assert out["cases_per_s"] > 0


FALSIFY = '''
[experiment]
name = "fals"
[plant]
example = "example1"
tau = ["0.7*cos(t) + tau_b", "0.7*cos(t) + tau_b"]
[plant.parameters]
tau_b = 2.0
[falsify]
maxiter = 1
popsize = 2
t_final = 0.5
out = "worst.toml"
[falsify.bounds]
"plant.x1" = [-1.0, 1.0]
"plant.tau_b" = [1.0, 3.0]
'''


def test_falsify_saves_a_replayable_worst_case(tmp_path):
    from fvsafc.experiments.falsify import evaluate, falsify

    path = tmp_path / "fals.toml"
    path.write_text(FALSIFY)
    res = falsify(path)
    assert res.evaluations >= 4
    assert res.evaluation.reaching_ratio > 0
    replay = Path(res.replay_file)
    assert replay == tmp_path / "worst.toml"
    again = load_experiment(replay)
    cfg = again.resolve({}, None)
    assert cfg["plant"]["x0"][0] == pytest.approx(res.best["plant.x1"])
    assert cfg["plant"]["parameters"]["tau_b"] == pytest.approx(res.best["plant.tau_b"])
    ev = evaluate(cfg, "reaching_ratio")
    assert ev.reaching_ratio == pytest.approx(res.evaluation.reaching_ratio, rel=1e-12)


GRID = """
[experiment]
name = "grid"
[plant]
example = "example1"
[simulation]
t_final = 0.05
[sweep]
seeds = {seeds}
[sweep.grid]
"controller.loop1.k1" = {k1}
"""


@pytest.mark.parametrize("seeds, k1, shown", [
    (2, "[100.0]", "seeds 0..1, grid {'controller.loop1.k1': [100.0]}"),
    (3, "[100.0, 170.0]", "seeds 0..2, grid {'controller.loop1.k1': [100.0, 170.0]}"),
    (2, "[170.0, 100.0]", "seeds 0..1, grid {'controller.loop1.k1': [170.0, 100.0]}"),
])
def test_a_store_holds_one_set_of_cases(tmp_path, seeds, k1, shown):
    # A smaller grid had been accepted, its summary and export then holding the cases the
    # file no longer lists; more seeds or another order were called a damaged store.
    store = tmp_path / "g.sqlite"
    first = parse_experiment(GRID.format(seeds=2, k1="[100.0, 170.0]"), "g.toml")
    assert run_sweep(first, store=store).cases_done == 4
    other = parse_experiment(GRID.format(seeds=seeds, k1=k1), "g.toml")
    message = (f"store {store} holds this experiment with other cases (seeds 0..1, grid "
               f"{{'controller.loop1.k1': [100.0, 170.0]}}), not this file's ({shown}): give "
               f"another --store")
    with pytest.raises(StoreMismatch, match=re.escape(message)):
        run_sweep(other, store=store)
    again = run_sweep(first, store=store)
    assert (again.cases_done, again.cases_run_now) == (4, 0)


def test_a_resumed_sweep_shows_its_stored_cases_as_done_from_the_start(tmp_path, monkeypatch,
                                                                       capsys):
    # The stored cases had counted as progress made at the sweep's rate: a resume showed
    # "300/450 ... 298.93case/s" and an ETA of 00:00 with 150 cases (2 s) still to run.
    store = tmp_path / "g.sqlite"
    exp = parse_experiment(GRID.format(seeds=3, k1="[100.0, 170.0]"), "g.toml")
    assert run_sweep(exp, store=store, limit=4).cases_done == 4
    monkeypatch.setenv("FVSAFC_PROGRESS", "1")
    capsys.readouterr()
    assert run_sweep(exp, store=store).cases_run_now == 2
    err = capsys.readouterr().err
    counts = re.findall(r"(\d)/6", err)
    assert counts and counts[0] == "4", err     # it started at 0/6


def test_a_limited_sweep_says_its_count_is_of_the_first_cases(tmp_path, capsys):
    # "0/0 cases in part.sqlite" was printed for a store holding 200 of 450 cases.
    from fvsafc.cli import main

    path = tmp_path / "g.toml"
    path.write_text(GRID.format(seeds=3, k1="[100.0, 170.0]"))
    store = tmp_path / "g.sqlite"
    assert main(["sweep", str(path), "--store", str(store), "--limit", "2"]) == 0
    assert "2/2 cases (the first 2 of the file's 6, --limit) in " in capsys.readouterr().out
    assert main(["sweep", str(path), "--store", str(store)]) == 0
    assert f"6/6 cases in {store}; ran 4 now" in capsys.readouterr().out


def test_a_store_being_written_is_refused_to_a_second_writer_and_open_to_readers(tmp_path):
    # Two sweeps on one store had each run every case (880 runs for 450 cases).
    from fvsafc.experiments.store import StoreBusy

    store = tmp_path / "g.sqlite"
    exp = parse_experiment(GRID.format(seeds=2, k1="[100.0, 170.0]"), "g.toml")
    assert run_sweep(exp, store=store, limit=2).cases_done == 2
    writer = ResultStore(store, exp.fingerprint, 2, exp.name, {"cases": exp.case_set})
    try:
        with pytest.raises(StoreBusy, match=re.escape(
                f"store {store} is being written by another sweep: wait for it to finish")):
            run_sweep(exp, store=store)
        assert summarize(store)["cases"] == 2          # readers are not blocked
        assert run_sweep(exp, store=store, limit=2).cases_done == 2   # nothing to write
        with ResultStore(store, exp.fingerprint, 2, read_only=True) as reader:
            assert reader.count() == 2
    finally:
        writer.close()
    assert run_sweep(exp, store=store).cases_run_now == 2   # released on close


def test_a_store_of_other_code_is_refused_for_resuming_and_read_when_finished(small, tmp_path):
    # The store's fingerprint covered the file alone: a store begun before a change of the
    # simulator was resumed after it, mixing two simulators' cases in one summary.
    import sqlite3

    store = tmp_path / "s.sqlite"
    run_sweep(small, store=store, limit=3)
    with sqlite3.connect(store) as db:
        (code,) = db.execute("SELECT value FROM meta WHERE key = 'code'").fetchone()
        db.execute("UPDATE meta SET value = ? WHERE key = 'code'", (json.dumps("0" * 64),))
    assert len(json.loads(code)) == 64
    with pytest.raises(StoreMismatch, match="computed by other code .* 000000000000"):
        run_sweep(small, store=store)
    assert run_sweep(small, store=store, limit=3).cases_done == 3    # nothing left to run
    with sqlite3.connect(store) as db:                                # none recorded: refused
        db.execute("DELETE FROM meta WHERE key = 'code'")
    with pytest.raises(StoreMismatch, match="not recorded"):
        run_sweep(small, store=store)
    with sqlite3.connect(store) as db:                                # its own: resumed
        db.execute("INSERT INTO meta VALUES ('code', ?)", (code,))
    assert run_sweep(small, store=store).cases_done == 12


def test_a_metric_has_a_unit_only_where_every_loop_shares_it():
    from fvsafc.experiments.sweep_units import metric_units

    # Linear surfaces s = e' + c e: the layer delta is in the unit of e'.
    assert metric_units({"output": ["m", "m"], "surface_per_s": [1, 1]}, 2)["delta"] == "m/s"
    # Loops in rad and m: a worst-loop value has no one unit; surfaces (2) and linear differ.
    mixed = metric_units({"output": ["rad", "m"], "surface_per_s": [0, 1]}, 2)
    assert (mixed["rms"], mixed["max_abs_u"], mixed["delta"]) == ("", "", "")
    # One loop without a unit, and a store written before units were recorded.
    assert metric_units({"output": ["m", ""], "surface_per_s": [0, 0]}, 2)["rms"] == ""
    assert metric_units(None, 2) == {"rms": "", "rms_worst_loop": "", "settle_e": "s",
                                     "max_abs_u": "", "delta": "", "reaching_ratio": ""}


def test_the_local_pool_reports_the_threads_it_runs(monkeypatch):
    import numba

    from fvsafc.experiments import sweep

    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)
    assert sweep._local_executor(None) == "local (2 threads)"
    assert sweep._local_executor(1) == "local (1 thread)"
    # It had said "local (100000 threads)" while numba ran its 2.
    assert sweep._local_executor(100000) == "local (2 threads, 100000 asked: numba has 2)"


def test_a_resumed_sweep_counts_its_own_cases_and_the_whole_store(tmp_path, capsys):
    # Resumed, a sweep's diverged and statuses were of this invocation's cases only, and the
    # line printed said "0 diverged" over a store holding two.
    path = tmp_path / "failing.toml"
    path.write_text(FAILING)
    exp = load_experiment(path)
    store = tmp_path / "f.sqlite"
    first = run_sweep(exp, store=store, limit=3)   # cases 0, 1 (x1 = 0.2), 2 (x1 = 50)
    assert first.statuses == {"ok": 2, "diverged": 1} == first.statuses_stored
    rest = run_sweep(exp, store=store)
    assert (rest.cases_run_now, rest.diverged) == (1, 1)
    assert rest.statuses_stored == {"diverged": 2, "ok": 2}
    assert main(["sweep", str(path), "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert "ran 0 now" in out and "of which 0 diverged and 0 invalid; the store holds " \
        "2 diverged, 2 ok" in out

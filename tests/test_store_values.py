"""The store refuses numbers of the right type that no sweep writes (an RMS of inf or -5, a
metric NULL in a case that ran, a metric in one that failed, draws that are not the seed's),
with one line naming the file, the case, the column and the value; stores that real sweeps
wrote (diverged and refused cases, reaching columns, a run of one control period) still read."""

from __future__ import annotations

import json
import re
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.store import StoreDamaged, open_read_only
from fvsafc.experiments.store_draws import store_experiment, uniform_draws
from fvsafc.experiments.store_values import RULES
from fvsafc.experiments.sweep import run_sweep, summarize
from fvsafc.simulation.metrics import METRIC_NAMES

# Example 1 with the reaching columns; x2 = 45 leaves the divergence bound 50 (diverged), a drawn
# mu2 below 1 is refused (invalid); x1 and mu2 are drawn uniformly (the vectorised draws).
MIXED = '''
[experiment]
name = "mixed"
[plant]
example = "example1"
[controller]
kind = "fvsafc"
eps_source = "oracle"
[simulation]
t_final = 0.2
divergence_bound = 50.0
[sweep]
seeds = 4
reaching = true
[sweep.grid]
"controller.k1" = [100.0, 300.0]
"plant.x2" = [0.2, 45.0]
[sweep.random]
"plant.x1" = { uniform = [0.1, 0.3] }
"controller.mu2" = { spread = 0.35 }
'''


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """A store of a real sweep with ok, diverged and invalid cases, and its experiment."""
    root = tmp_path_factory.mktemp("mixed")
    path = root / "mixed.toml"
    path.write_text(MIXED)
    exp = load_experiment(path)
    store = root / "mixed.sqlite"
    run_sweep(exp, store=store)
    return exp, store


def _first(store: Path, where: str) -> int:
    db = sqlite3.connect(store)
    try:
        return db.execute(f"SELECT MIN(case_index) FROM cases WHERE {where}").fetchone()[0]
    finally:
        db.close()


def _edited(store: Path, tmp_path: Path, sql: str) -> Path:
    """A copy of the store beside its experiment file, edited by ``sql``."""
    copy = store.parent / f"edited_{tmp_path.name}.sqlite"
    shutil.copy(store, copy)
    db = sqlite3.connect(copy)
    db.execute(sql)
    db.commit()
    db.close()
    return copy


def test_the_real_store_holds_every_kind_of_case_and_reads_with_its_draws_checked(mixed):
    exp, store = mixed
    db, meta = open_read_only(store)
    try:
        statuses = dict(db.execute("SELECT status, COUNT(*) FROM cases GROUP BY status"))
        reaching = db.execute("SELECT COUNT(*) FROM cases WHERE t_r_2 IS NOT NULL").fetchone()[0]
        seeds = [s for (s,) in db.execute("SELECT DISTINCT seed FROM cases")]
    finally:
        db.close()
    assert set(statuses) == {"ok", "diverged", "invalid"} and reaching > 0
    assert summarize(store)["cases"] == 16
    # The file the store records stands for the experiment, and the draws of every seed at once
    # are those of Experiment.draw.
    assert store_experiment(store, meta).fingerprint == exp.fingerprint
    fast = uniform_draws(exp, np.array(seeds, np.uint64))
    for j, seed in enumerate(seeds):
        assert {p: float(v[j]) for p, v in fast.items()} == exp.draw(seed)


def test_the_draws_of_all_seeds_at_once_equal_numpy_s_for_any_seed(mixed):
    exp, _ = mixed
    seeds = [*range(300), 2**32 - 1, 2**32, 2**40 + 17, 2**63 - 1]
    fast = uniform_draws(exp, np.array(seeds, np.uint64))
    for j, seed in enumerate(seeds):
        assert {p: float(v[j]) for p, v in fast.items()} == exp.draw(seed)


OK, DIVERGED, INVALID = "status = 'ok'", "status = 'diverged'", "status = 'invalid'"
#: (where: the edited case, column, new value in SQL, the value as the refusal shows it)
BAD = [
    (OK, "rms_1", "9e999", "inf"),
    (OK, "rms_1", "-5.0", "-5.0"),
    (OK, "rms_1", "NULL", "NULL"),
    (OK, "max_abs_u_2", "9e999", "inf"),
    (OK, "energy_1", "-1.0", "-1.0"),
    (OK, "settle_e_1", "-9e999", "-inf"),
    (OK, "first_entry_s_2", "7.5", "7.5"),        # after t_final = 0.2
    (OK, "delta_1", "0.0", "0.0"),
    (OK, "s0_1", "9e999", "inf"),
    (OK, "reach_bound_2", "-0.1", "-0.1"),
    (OK, "bound_holds_2", "0.5", "0.5"),
    (OK, "theta_ratio_2", "-2.0", "-2.0"),
    (OK, "t_r_2", "9e999", "inf"),
    (DIVERGED, "rms_1", "0.1", "0.1"),
    (INVALID, "delta_2", "0.005", "0.005"),
]


@pytest.mark.parametrize("where, column, value, shown", BAD,
                         ids=[f"{c}={v}" for _, c, v, _ in BAD])
def test_a_number_no_sweep_writes_is_refused_naming_case_column_and_value(
        mixed, tmp_path, where, column, value, shown):
    exp, store = mixed
    case = _first(store, where)
    edited = _edited(store, tmp_path, f"UPDATE cases SET {column} = {value} "
                                      f"WHERE case_index = {case}")
    pattern = (rf"^store {re.escape(str(edited))} is damaged: case {case} has {shown} in column "
               rf"{column}, "
               rf"not a value a sweep writes there \(.*\); restore it")
    for read in (lambda: run_sweep(exp, store=edited), lambda: summarize(edited)):
        with pytest.raises(StoreDamaged, match=pattern) as refused:
            read()
        assert "\n" not in str(refused.value)


def test_a_fail_step_of_a_case_that_ran_is_refused(mixed, tmp_path):
    exp, store = mixed
    case = _first(store, OK)
    edited = _edited(store, tmp_path, f"UPDATE cases SET fail_step = 3 WHERE case_index = {case}")
    with pytest.raises(StoreDamaged, match=rf"case {case} has fail_step 3 with status 'ok'"):
        summarize(edited)


def test_draws_that_are_not_the_seed_s_are_refused_while_the_file_stands_for_the_store(
        mixed, tmp_path):
    exp, store = mixed
    case = _first(store, INVALID)     # the draws of a refused case are stored too
    edited = _edited(store, tmp_path, "UPDATE cases SET drawn = json_set(drawn, '$.\"plant.x1\"',"
                                      f" 0.3) WHERE case_index = {case}")
    db = sqlite3.connect(edited)
    seed, text = db.execute(f"SELECT seed, drawn FROM cases WHERE case_index = {case}").fetchone()
    db.close()
    assert json.loads(text)["plant.x1"] == 0.3
    want = json.dumps(exp.draw(seed), sort_keys=True)
    pattern = (rf"^store {re.escape(str(edited))} is damaged: case {case} has {re.escape(text)} "
               rf"in column drawn, not the draws its seed {seed} gives \({re.escape(want)}\)")
    with pytest.raises(StoreDamaged, match=pattern):
        summarize(edited)
    # A label edited in the file (its units) leaves its fingerprint, and the check, as they were.
    toml = store.parent / "mixed.toml"
    original = toml.read_text()
    try:
        toml.write_text(original.replace('example = "example1"\n',
                                         'example = "example1"\nunits = "deg"\n'))
        with pytest.raises(StoreDamaged, match="in column drawn"):
            summarize(edited)
        # Without a file of the store's fingerprint the draws cannot be known: not checked.
        toml.write_text(original.replace("t_final = 0.2", "t_final = 0.3"))
        assert summarize(edited)["cases"] == 16
    finally:
        toml.write_text(original)


def test_numbers_a_sweep_writes_are_read(mixed, tmp_path):
    # inf is "never" for a time, and an overflow of an unbounded control's energy; a reaching
    # figure is NULL where it does not exist. The same store with one value out of range is not.
    exp, store = mixed
    case = _first(store, OK)
    edited = _edited(store, tmp_path, f"UPDATE cases SET settle_e_1 = 9e999, energy_2 = 9e999, "
                                      f"t_r_2 = NULL WHERE case_index = {case}")
    assert summarize(edited)["cases"] == 16
    db = sqlite3.connect(edited)
    db.execute(f"UPDATE cases SET energy_2 = -9e999 WHERE case_index = {case}")
    db.commit()
    db.close()
    with pytest.raises(StoreDamaged, match=f"case {case} has -inf in column energy_2"):
        summarize(edited)


def test_a_run_of_one_control_period_reads_with_its_chattering_null(tmp_path):
    path = tmp_path / "one.toml"
    path.write_text(MIXED.replace("t_final = 0.2", "t_final = 0.001\ndt = 0.001")
                    .replace("seeds = 4", "seeds = 1"))
    store = tmp_path / "one.sqlite"
    run_sweep(load_experiment(path), store=store)
    db = sqlite3.connect(store)
    nulls = db.execute("SELECT COUNT(*) FROM cases WHERE status = 'ok' AND chattering_1 IS NULL"
                       ).fetchone()[0]
    db.close()
    assert nulls > 0
    assert summarize(store)["cases"] == 4
    assert RULES["chattering"].null_ok and not RULES["rms"].null_ok


def test_every_metric_has_a_rule_of_its_own():
    assert all(RULES[name].what != RULES["theta_ratio"].what for name in METRIC_NAMES)

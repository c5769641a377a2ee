"""A store whose schema holds an object no sweep creates (a trigger, a view, an index, a table),
or declares its columns otherwise than a sweep does, is refused by name before anything runs: a
trigger runs inside the sweep's own transactions, and one that deleted rows on insert had lost
finished cases of a resumed sweep; a key that is not the primary key no longer keeps a case
from being stored twice."""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import pytest
from conftest import tiny_sweep  # noqa: E402

from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.store import StoreDamaged
from fvsafc.experiments.sweep import run_sweep, summarize

TINY = tiny_sweep("[150.0, 190.0]")

OBJECTS = [
    ("CREATE TRIGGER lose AFTER INSERT ON cases BEGIN DELETE FROM cases WHERE case_index = 0; "
     "END", "trigger 'lose'"),
    ("CREATE VIEW ok_cases AS SELECT * FROM cases", "view 'ok_cases'"),
    ("CREATE INDEX by_seed ON cases (seed)", "index 'by_seed'"),
    ("CREATE TABLE notes (text TEXT)", "table 'notes'"),
]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A finished store of the tiny experiment (4 cases) and the experiment."""
    root = tmp_path_factory.mktemp("objects")
    (root / "tiny.toml").write_text(TINY)
    exp = load_experiment(root / "tiny.toml")
    store = root / "tiny.sqlite"
    assert run_sweep(exp, store=store).cases_done == 4
    return exp, store


def _with(store: Path, tmp_path: Path, sql: str) -> Path:
    copy = tmp_path / "edited.sqlite"
    shutil.copy(store, copy)
    db = sqlite3.connect(copy)
    db.execute("DELETE FROM cases WHERE case_index = 3")   # a case left to resume
    db.execute(sql)
    db.commit()
    db.close()
    return copy


@pytest.mark.parametrize("sql, named", OBJECTS, ids=[n.split()[0] for _, n in OBJECTS])
def test_a_store_with_an_object_no_sweep_creates_is_refused(swept, tmp_path, sql, named):
    exp, store = swept
    edited = _with(store, tmp_path, sql)
    for use in (lambda: run_sweep(exp, store=edited), lambda: summarize(edited)):
        with pytest.raises(StoreDamaged, match=rf"edited.sqlite is damaged: its schema holds "
                                               rf"{named}, which no sweep creates"):
            use()
    db = sqlite3.connect(edited)
    # Nothing ran: the resumed case was not stored, and the trigger deleted nothing.
    assert [i for (i,) in db.execute("SELECT case_index FROM cases ORDER BY case_index")] == [
        0, 1, 2]
    db.close()


def test_a_key_that_is_not_the_primary_key_is_refused(swept, tmp_path):
    # Without it INSERT OR IGNORE no longer keeps a repeated batch from being stored twice.
    exp, store = swept
    copy = tmp_path / "nokey.sqlite"
    shutil.copy(store, copy)
    db = sqlite3.connect(copy)
    sql = db.execute("SELECT sql FROM sqlite_master WHERE name = 'cases'").fetchone()[0]
    plain = sql.replace("CREATE TABLE cases", "CREATE TABLE c2").replace(
        "key TEXT PRIMARY KEY", "key TEXT")
    db.executescript(f"{plain}; INSERT INTO c2 SELECT * FROM cases; DROP TABLE cases; "
                     "ALTER TABLE c2 RENAME TO cases;")
    db.commit()
    db.close()
    for use in (lambda: run_sweep(exp, store=copy), lambda: summarize(copy)):
        with pytest.raises(StoreDamaged, match=r"nokey.sqlite is damaged: its cases table "
                                               r"declares column key TEXT, not TEXT PRIMARY KEY"):
            use()

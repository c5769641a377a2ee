"""The result store refuses, by name and before writing anything, every file it cannot trust: a
damaged or truncated store, a file that is not SQLite, another application's database, a
directory, an edited table or a row that is not its experiment's case; a read-only store can
be read and summarized but not written; an empty store has nothing to summarize; ``done``
answers for every key across its query chunks."""

from __future__ import annotations

import hashlib
import os
import pickle
import re
import shutil
import sqlite3
import stat
import tempfile
import warnings
from pathlib import Path

import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.experiments import store as store_module
from fvsafc.experiments.config import case_key
from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.store import (
    LOOP_METRICS,
    ResultStore,
    StoreDamaged,
    StoreEmpty,
    StoreError,
    StoreMismatch,
    StoreNotAStore,
    StoreReadOnly,
    StoreSchemaMismatch,
    open_read_only,
)
from fvsafc.experiments.sweep import run_sweep, summarize

TINY = '''
[experiment]
name = "tiny"
[plant]
example = "example1"
[simulation]
t_final = 0.2
[sweep]
seeds = 3
[sweep.grid]
"controller.k1" = [150.0, 190.0]
'''


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return load_experiment(path)


#: The per-loop columns a sweep writes as flags (1/0): any other number there is refused.
FLAGS = ("bound_holds", "layer_invariant", "e36_holds", "e37_holds")


def _row(key: str, index: int, n_loops: int = 1) -> dict:
    return {"key": key, "case_index": index, "seed": index, "params": {"a": float(index)},
            "drawn": {}, "status": "ok", "message": "", "fail_step": -1,
            **{m: [1.0 if m in FLAGS else float(index) + 0.5] * n_loops for m in LOOP_METRICS}}


def _key(index: int, fingerprint: str = "fp") -> str:
    """The key a sweep gives the case of :func:`_row` (its grid values and seed)."""
    return case_key(fingerprint, {"a": float(index)}, index)


def _filled(path: Path, fingerprint: str = "fp", n_loops: int = 1, n: int = 2000,
            offset: int = 0) -> Path:
    with ResultStore(path, fingerprint, n_loops, "filled") as db:
        for i in range(0, n, 250):
            db.commit([_row(_key(offset + j, fingerprint), offset + j, n_loops)
                       for j in range(i, min(i + 250, n))])
    return path


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _damage_middle(path: Path) -> None:
    """Overwrite the header of a b-tree page in the middle of the file (not its first page)."""
    data = path.read_bytes()
    page_size = int.from_bytes(data[16:18], "big")
    pages = len(data) // page_size
    assert pages > 8, "the store is too small to damage its middle"
    with open(path, "r+b") as f:
        f.seek(page_size * (pages // 2))
        f.write(b"\xff" * 64)


# ----------------------------------------------------------------------------- done()
def test_done_queries_every_key_exactly_once_across_chunks(tmp_path):
    chunk = store_module._IN_CHUNK
    n = 3 * chunk + 7                       # more than two chunks, the last one partial
    with ResultStore(tmp_path / "d.sqlite", "fp", 1) as db:
        present = {f"key-{j}" for j in range(0, n, 3)}
        db.commit([_row(k, int(k[4:])) for k in sorted(present)])
        keys = [f"key-{j}" for j in range(n)] + [f"absent-{j}" for j in range(5)]
        statements: list[str] = []
        db.db.set_trace_callback(statements.append)
        got = db.done(iter(keys))           # any iterable, consumed once
        db.db.set_trace_callback(None)
    assert got == present
    queried = [k for q in statements if q.startswith("SELECT key FROM cases")
               for k in re.findall(r"'([^']*)'", q)]
    # Each key asked for exactly once: a chunking that drops or repeats keys fails here.
    assert sorted(queried) == sorted(keys)
    assert len([q for q in statements if q.startswith("SELECT key FROM cases")]) == 4


# ----------------------------------------------------------------------------- damage
def test_a_damaged_store_is_refused_not_resumed(tiny, tmp_path):
    store = _filled(tmp_path / "tiny.sqlite", tiny.fingerprint, 2, offset=100)
    db = sqlite3.connect(store)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    db.close()
    _damage_middle(store)
    before = _digest(store)
    with pytest.raises(StoreDamaged, match=rf"store {re.escape(str(store))} is damaged: "):
        run_sweep(tiny, store=store)
    with pytest.raises(StoreDamaged, match=r"is damaged: .*restore it from a copy"):
        summarize(store)
    assert _digest(store) == before


def test_a_truncated_store_is_refused(tmp_path):
    store = _filled(tmp_path / "t.sqlite")
    os.truncate(store, store.stat().st_size // 2 + 123)
    with pytest.raises(StoreDamaged, match=r"t.sqlite is truncated: \d+ bytes, its header"):
        ResultStore(store, "fp", 1)
    os.truncate(store, 60)
    with pytest.raises(StoreDamaged, match="shorter than the 100-byte SQLite header"):
        ResultStore(store, "fp", 1)
    with pytest.raises(StoreDamaged, match="truncated"):
        summarize(store)


def test_integrity_check_cost_on_a_10000_case_store(tmp_path):
    """The check that every open runs stays cheap on a store of 10,000 two-loop cases."""
    import time

    store = _filled(tmp_path / "big.sqlite", n_loops=2, n=10_000)
    start = time.perf_counter()
    db, meta = open_read_only(store)
    db.close()
    assert meta["n_loops"] == "2"
    assert time.perf_counter() - start < 2.0


# ----------------------------------------------------------------------------- not a store
def test_a_database_of_another_application_is_left_untouched(tiny, tmp_path):
    foreign = tmp_path / "app.db"
    db = sqlite3.connect(foreign)
    db.execute("CREATE TABLE users (id INTEGER PRIMARY KEY, name TEXT)")
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")  # not ours either
    db.execute("INSERT INTO users VALUES (1, 'ada')")
    db.commit()
    db.close()
    before, listing = _digest(foreign), sorted(os.listdir(tmp_path))
    message = (rf"store {re.escape(str(foreign))} is a SQLite database of another application "
               r"\(tables: meta, users\), not an fvsafc result store: left untouched")
    with pytest.raises(StoreNotAStore, match=message):
        ResultStore(foreign, "fp", 1)
    with pytest.raises(StoreNotAStore, match=message):
        run_sweep(tiny, store=foreign)
    with pytest.raises(StoreNotAStore, match=message):
        summarize(foreign)
    assert _digest(foreign) == before
    assert sorted(os.listdir(tmp_path)) == listing           # no -wal, no -journal
    db = sqlite3.connect(foreign)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    db.execute("PRAGMA journal_mode=WAL")   # and in WAL mode: no -wal or -shm left beside it
    db.close()
    before, listing = _digest(foreign), sorted(os.listdir(tmp_path))
    with pytest.raises(StoreNotAStore, match=message):
        run_sweep(tiny, store=foreign)
    assert (_digest(foreign), sorted(os.listdir(tmp_path))) == (before, listing)


def test_a_file_that_is_not_sqlite_and_a_directory_are_refused(tiny, tmp_path):
    text = tmp_path / "notes.sqlite"
    text.write_bytes(b"not a database at all\n" * 300)
    before = _digest(text)
    with pytest.raises(StoreNotAStore, match=r"notes.sqlite is not a SQLite database"):
        run_sweep(tiny, store=text)
    with pytest.raises(StoreNotAStore, match=r"notes.sqlite is not a SQLite database"):
        summarize(text)
    assert _digest(text) == before
    folder = tmp_path / "folder"
    folder.mkdir()
    with pytest.raises(StoreNotAStore, match=r"folder is a directory, not a result store"):
        run_sweep(tiny, store=folder)
    with pytest.raises(StoreNotAStore, match=r"folder is a directory"):
        summarize(folder)
    assert list(folder.iterdir()) == []
    with pytest.raises(StoreError, match=rf"store {re.escape(str(text))}/s.sqlite cannot be "
                                         rf"created: {re.escape(str(text))} is not a folder"):
        run_sweep(tiny, store=text / "s.sqlite")


def test_the_command_prints_one_line_naming_the_store(tiny, tmp_path, capsys):
    from fvsafc.cli import main

    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"\x00" * 5000)
    assert main(["sweep", tiny.file, "--store", str(bad), "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"fvsafc sweep: store {bad} is not a SQLite database")
    assert "\n" not in err and "Traceback" not in err


def test_an_empty_file_or_an_empty_database_is_a_new_store(tmp_path):
    # What a sweep killed while creating its store leaves behind.
    for path in (tmp_path / "zero.sqlite", tmp_path / "bare.sqlite"):
        path.touch()
        if path.name == "bare.sqlite":
            db = sqlite3.connect(path, isolation_level=None)
            db.execute("PRAGMA journal_mode=WAL")
            db.close()
        with pytest.raises(StoreEmpty, match=rf"store {re.escape(str(path))} (is empty|has no)"):
            summarize(path)
        with ResultStore(path, "fp", 1) as db:
            assert db.commit([_row(_key(0), 0)]) == 1
        assert summarize(path)["cases"] == 1


def test_a_store_without_cases_has_nothing_to_summarize(tiny, tmp_path):
    store = tmp_path / "none.sqlite"
    rep = run_sweep(tiny, store=store, limit=0)
    assert (rep.cases_total, rep.cases_done) == (0, 0)
    # --limit 0 runs nothing and makes no store: nothing to summarise, said as such.
    assert not store.exists()
    with pytest.raises(StoreError, match=rf"no result store at {re.escape(str(store))}"):
        summarize(store, tmp_path / "summary")
    # A store the experiment made that holds none of its cases yet.
    ResultStore(store, tiny.fingerprint, 2, tiny.name).close()
    with pytest.raises(StoreEmpty, match=rf"store {re.escape(str(store))} holds no cases of "
                                         r"experiment 'tiny' yet: nothing to summarize"):
        summarize(store, tmp_path / "summary")
    assert not (tmp_path / "summary").exists()


def test_store_errors_are_parameter_errors():
    for cls in (StoreError, StoreMismatch, StoreNotAStore, StoreDamaged, StoreReadOnly,
                StoreEmpty):
        assert issubclass(cls, ParameterError)


# ----------------------------------------------------------------------------- read-only
@pytest.fixture
def shared_dir():
    """A folder any user may enter (pytest's own are private to the user running it)."""
    path = Path(tempfile.mkdtemp(prefix="fvsafc-store-"))
    path.chmod(0o755)
    yield path
    for p in (path, *path.rglob("*")):
        if p.is_dir():
            p.chmod(0o755)
    shutil.rmtree(path)


def _as_unprivileged(fn):
    """``fn()`` where permission bits bind: as user nobody in a child process if run as root.

    Returns ``("ok", value)`` or ``("raised", exception class name, message)``.
    """
    def call():
        try:
            return ("ok", fn())
        except Exception as exc:  # noqa: BLE001 - reported to the test
            return ("raised", type(exc).__name__, str(exc))

    if os.geteuid() != 0:
        return call()
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        os.close(read)
        try:
            os.setgid(65534)
            os.setuid(65534)
            out = call()
        except BaseException as exc:  # noqa: BLE001
            out = ("raised", type(exc).__name__, str(exc))
        os.write(write, pickle.dumps(out))
        os._exit(0)
    os.close(write)
    data = b""
    while chunk := os.read(read, 1 << 16):
        data += chunk
    os.close(read)
    os.waitpid(pid, 0)
    return pickle.loads(data)


def test_a_read_only_store_is_read_but_not_written(tiny, shared_dir):
    store = shared_dir / "tiny.sqlite"
    run_sweep(tiny, store=store, limit=4)
    partial = shared_dir / "partial.sqlite"
    shutil.copy(store, partial)
    run_sweep(tiny, store=store)            # finished: all 6 cases
    for path in (store, partial):
        path.chmod(stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)
    shared_dir.chmod(0o555)
    before = _digest(store)

    got = _as_unprivileged(lambda: summarize(store)["cases"])
    assert got == ("ok", 6)
    got = _as_unprivileged(lambda: ResultStore(store, tiny.fingerprint, 2, read_only=True).count())
    assert got == ("ok", 6)
    # Nothing to write: the finished sweep reports itself (and may then be summarized).
    got = _as_unprivileged(lambda: (run_sweep(tiny, store=store).cases_done,))
    assert got == ("ok", (6,))
    # Something to write: a named error, not a traceback from SQLite.
    kind, name, message = _as_unprivileged(lambda: run_sweep(tiny, store=partial))
    assert (kind, name) == ("raised", "StoreReadOnly")
    assert message == (f"store {partial} is read-only: a sweep must write it (summaries can "
                       f"read it as it is: fvsafc sweep FILE --store {partial} --limit 0 "
                       f"--summary DIR)")
    # ... as it says: nothing to run within the limit, and the summary reads every case.
    got = _as_unprivileged(lambda: (run_sweep(tiny, store=partial, limit=0).cases_done,
                                    summarize(partial)["cases"]))
    assert got == ("ok", (0, 4))
    kind, name, message = _as_unprivileged(lambda: ResultStore(store, tiny.fingerprint, 2))
    assert (kind, name) == ("raised", "StoreReadOnly") and str(store) in message
    kind, name, message = _as_unprivileged(
        lambda: ResultStore(shared_dir / "new.sqlite", "fp", 1))
    assert (kind, name) == ("raised", "StoreReadOnly")
    assert message == (f"store {shared_dir / 'new.sqlite'} cannot be created: folder "
                       f"{shared_dir} is read-only: give a --store in a folder you can write")
    # The default store beside a file in that folder: the same refusal. It had read "no
    # result store at ...: run the sweep first", the command just run.
    in_ro = shared_dir / "in_ro.toml"
    shared_dir.chmod(0o755)
    in_ro.write_text(TINY)
    shared_dir.chmod(0o555)
    kind, name, message = _as_unprivileged(lambda: run_sweep(load_experiment(in_ro)))
    assert (kind, name) == ("raised", "StoreReadOnly")
    assert message == (f"store {shared_dir / 'in_ro.sqlite'} cannot be created: folder "
                       f"{shared_dir} is read-only: give a --store in a folder you can write")
    assert _digest(store) == before


def test_a_store_in_a_read_only_folder_is_refused_for_writing(shared_dir):
    folder = shared_dir / "runs"
    folder.mkdir()
    store = _filled(folder / "s.sqlite", n=10)
    store.chmod(0o666)                      # the file could be written; its folder cannot
    folder.chmod(0o555)
    kind, name, message = _as_unprivileged(lambda: ResultStore(store, "fp", 1))
    assert (kind, name) == ("raised", "StoreReadOnly")
    assert message == (f"store {store} cannot be written: its folder is read-only (SQLite "
                       f"keeps its log s.sqlite-wal beside it)")
    assert _as_unprivileged(lambda: summarize(store)["cases"]) == ("ok", 10)


# ----------------------------------------------------------------------------- edited rows
@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A store written by a real sweep of the tiny experiment (6 cases), and the experiment."""
    root = tmp_path_factory.mktemp("swept")
    path = root / "tiny.toml"
    path.write_text(TINY)
    exp = load_experiment(path)
    store = root / "tiny.sqlite"
    assert run_sweep(exp, store=store).cases_done == 6
    return exp, store


EDITS = [
    # The integrity check passes on each of these; the rows are not what a sweep writes.
    (f"UPDATE cases SET {LOOP_METRICS[0]}_1 = 'abc' WHERE case_index = 1",
     f"case 1 has 'abc' in column {LOOP_METRICS[0]}_1"),
    (f"ALTER TABLE cases DROP COLUMN {LOOP_METRICS[-1]}_2",
     f"its cases table has other columns than schema .* "
     f"\\(missing \\['{LOOP_METRICS[-1]}_2'\\]"),
    ("UPDATE cases SET status = 'weird' WHERE case_index = 4", "case 4 has status 'weird'"),
    ("UPDATE cases SET case_index = -3 WHERE case_index = 2",
     "case -3 has a negative case_index -3"),
    ("UPDATE cases SET seed = 'x' WHERE case_index = 0", "case 0 has 'x' in column seed"),
    ("INSERT INTO cases SELECT 'k2', case_index, seed, params, drawn, status, message, "
     "fail_step, " + ", ".join(f"{m}_{i}" for i in (1, 2) for m in LOOP_METRICS)
     + ", finished FROM cases WHERE case_index = 1", "case 1 is stored more than once"),
    # A row's key is the hash of its grid values and seed: an edit of one of the three shows.
    ("UPDATE cases SET key = 'deadbeef' WHERE case_index = 1",
     r"case 1 has grid values \{'controller.k1': 150.0\} that do not give its key 'deadbeef' "
     r"with its seed 1"),
    ("UPDATE cases SET seed = 77 WHERE case_index = 5",
     "case 5 has grid values .* with its seed 77"),
    # Grid values are what a summary groups the cases by: an edited one was another case's.
    ("UPDATE cases SET params = '{}' WHERE case_index = 2", "case 2 has grid values {} that do "),
    ("UPDATE cases SET params = '[1, 2]' WHERE case_index = 2",
     "case 2 has a params column that is not a JSON object"),
    ("UPDATE cases SET drawn = '3' WHERE case_index = 2",
     "case 2 has a drawn column that is not a JSON object"),
]
#: Edits only the experiment can see: the row is well formed, its case is not the one stored.
EDITS_VS_EXPERIMENT = [
    ("UPDATE cases SET case_index = 99 WHERE case_index = 3", "case 3's key is stored as case 99"),
]


def _edited(store: Path, tmp_path: Path, sql: str) -> Path:
    copy = tmp_path / "edited.sqlite"
    shutil.copy(store, copy)
    db = sqlite3.connect(copy)
    db.execute(sql)
    db.commit()
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    db.close()
    return copy


@pytest.mark.parametrize("sql, reason", EDITS, ids=[f"edit{i}" for i in range(len(EDITS))])
def test_an_edited_store_is_refused_naming_the_case(swept, tmp_path, sql, reason):
    exp, store = swept
    edited = _edited(store, tmp_path, sql)
    before = _digest(edited)
    for use in (lambda: run_sweep(exp, store=edited), lambda: summarize(edited)):
        with pytest.raises(StoreDamaged, match=rf"edited.sqlite is damaged: {reason}"):
            use()
    assert _digest(edited) == before


@pytest.mark.parametrize("sql, reason", EDITS_VS_EXPERIMENT,
                         ids=[f"case{i}" for i in range(len(EDITS_VS_EXPERIMENT))])
def test_a_row_that_is_not_the_experiment_s_case_is_refused_before_any_run(swept, tmp_path,
                                                                          sql, reason):
    # Without the check the sweep ran the renamed case again (a 7th row) and the export
    # carried the false seed or index.
    exp, store = swept
    edited = _edited(store, tmp_path, sql)
    with pytest.raises(StoreDamaged, match=rf"edited.sqlite is damaged: {reason}"):
        run_sweep(exp, store=edited)
    db = sqlite3.connect(edited)
    assert db.execute("SELECT COUNT(*) FROM cases").fetchone()[0] == 6
    db.close()


#: Edits of the meta table: they had raised a ValueError, a JSONDecodeError, a TypeError or an
#: AttributeError with its traceback, in the sweep (resuming) or in its summary, or were read.
META_EDITS = [
    ("n_loops", "'x'"), ("columns", "'garbage'"), ("cases", "'garbage'"), ("code", "'3'"),
    ("band", "'NaN'"), ("band", "'\"a\"'"), ("t_final", "'garbage'"), ("units", "'[1]'"),
    ("units", "'{\"output\": 5}'"), ("units", "'{\"output\": [\"\"], \"surface_per_s\": \"x\"}'"),
    ("file", "'{}'"), ("band", "'-0.005'"), ("band", "'0'"), ("t_final", "'-1.0'"),
    ("band", "'[0.005, -1]'"), ("band", "'[]'"),
]


@pytest.mark.parametrize("key, value", META_EDITS, ids=[f"{k}={v}" for k, v in META_EDITS])
def test_an_edited_meta_entry_is_refused_naming_it(swept, tmp_path, key, value):
    exp, store = swept
    edited = _edited(store, tmp_path, f"UPDATE meta SET value = {value} WHERE key = '{key}'")
    shown = re.escape(repr(value[1:-1].replace("\\", "")))
    for use in (lambda: run_sweep(exp, store=edited), lambda: summarize(edited)):
        with pytest.raises(StoreDamaged, match=rf"edited.sqlite is damaged: its meta entry {key} "
                                               rf"is {shown}, not a value a sweep writes there"):
            use()


def test_a_loop_count_that_disagrees_with_the_columns_is_named(swept, tmp_path):
    # The message said "written with result-store schema 3, this fvsafc writes schema 3".
    exp, store = swept
    edited = _edited(store, tmp_path, "UPDATE meta SET value = '3' WHERE key = 'n_loops'")
    message = (r"edited.sqlite was written with result-store schema 3 with other columns than "
               r"this fvsafc's schema 3 has for its 3 loop\(s\) \(an edited meta table, or "
               r"another fvsafc version\): its rows are not comparable")
    for use in (lambda: run_sweep(exp, store=edited), lambda: summarize(edited)):
        with pytest.raises(StoreSchemaMismatch, match=message):
            use()


def test_the_unedited_store_is_resumed_with_nothing_to_run(swept):
    exp, store = swept
    report = run_sweep(exp, store=store)
    assert (report.cases_done, report.cases_run_now) == (6, 0)


def test_a_summary_of_cases_without_a_figure_in_any_loop_warns_nothing(swept, tmp_path):
    # NULL in every loop's reaching bound of a case (loops of another reaching law): its worst
    # value is NaN, without numpy's all-NaN RuntimeWarning printed with its source line (found
    # on a user's terminal with NULL RMS values, which the store now refuses in a case that ran).
    _, store = swept
    edited = _edited(store, tmp_path, "UPDATE cases SET reach_bound_1 = NULL, "
                                      "reach_bound_2 = NULL WHERE case_index = 0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        summary = summarize(edited, tmp_path / "summary")
    assert summary["cases"] == 6

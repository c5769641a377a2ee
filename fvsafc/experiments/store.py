"""Result store of sweeps: one SQLite file, one row per finished case.

Why SQLite and not Parquet: a sweep commits cases while it runs and must survive SIGKILL at any
instant. SQLite (standard library, no extra dependency) gives that directly: each batch of
finished cases is one transaction, so a case is either wholly in the file or not at all; the
case key is the PRIMARY KEY and rows go in with ``INSERT OR IGNORE``, so a rerun that repeats a
batch can never store a case twice; WAL mode lets ``fvsafc sweep --summary`` or a notebook read
the store while a sweep writes it. Parquet files are immutable: appending means one file per
batch, a killed writer leaves a torn file, and "exactly once" needs a deduplicating scan.

``synchronous = NORMAL`` with WAL is durable against a killed process (the case the resume
test covers); only an operating-system crash may drop the last few transactions, never tear
one.

Table ``cases``: ``key`` (hash of the experiment fingerprint, the case's grid assignment and
seed), ``case_index``, ``seed``, ``params`` and ``drawn`` (JSON), ``status`` (``"ok"``, the
failure of :data:`fvsafc.simulation.result.STATUSES`, or :data:`STATUS_INVALID` for a case whose
configuration was refused before it ran), ``message`` (the reason of a failure, one line),
``fail_step`` (-1: ran to ``t_final`` or never started), then per loop
``i`` (1-based) the columns ``<metric>_<i>`` of :data:`LOOP_METRICS`: every metric of
:data:`fvsafc.simulation.metrics.METRICS` followed by the sweep's analytic columns
:data:`SWEEP_COLUMNS` (NULL where a value does not apply: every metric of a failed run, the
reaching bound of a linear surface, the reaching figures of a sweep without
``[sweep] reaching = true``); the columns are defined in :mod:`fvsafc.experiments.store_columns`.
Table ``meta``: the experiment fingerprint, name and loop
count, the store schema version and the column list.

A store written by an older schema (other columns) is refused with a message naming both
versions: the metric definitions changed, so its rows are not comparable with new ones.

Before anything writes to a file (:func:`open_read_only`), a one-line :class:`StoreError`
naming it refuses a directory, a file not SQLite or cut short, another application's database
(left byte for byte as it was), another schema or experiment, a store failing
``PRAGMA integrity_check`` (10-15 ms on 10,000 two-loop cases, 5.6 MB; it finds damaged pages
and indexes, not a changed number in a row), an edited ``cases`` table (other columns, a case
stored twice, a value of a type or a status no sweep writes), and writing a read-only store
(reading works). A sweep also refuses a row whose index, seed and key are not those its
experiment gives the case (:meth:`ResultStore.check_cases`), before it runs anything. An
empty file or a database without tables (a sweep killed while creating it) is a new store.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.store_columns import (
    CASE_COLUMNS,
    LOOP_METRICS,
    SCHEMA_CONTENTS,
    SCHEMA_VERSION,
    STATUS_INVALID,
    SWEEP_COLUMNS,
)
from fvsafc.simulation.result import STATUSES

__all__ = ["ResultStore", "LOOP_METRICS", "SWEEP_COLUMNS", "CASE_COLUMNS", "SCHEMA_VERSION",
           "STATUS_INVALID", "StoreError", "StoreMismatch", "StoreSchemaMismatch",
           "StoreNotAStore", "StoreDamaged", "StoreReadOnly", "StoreEmpty", "check_schema",
           "open_read_only", "read_rows"]

#: SQLite's limit on bound variables is 32766 in current builds; stay far below.
_IN_CHUNK = 500
#: The first 16 bytes of every SQLite 3 database file.
_SQLITE_MAGIC = b"SQLite format 3\x00"
#: The ``meta`` keys every store of this project has had (schema 1 on).
_META_KEYS = ("fingerprint", "n_loops")
_RESTORE = "restore it from a copy or move it away and rerun the sweep"
_UNTOUCHED = "so not a result store: left untouched; give another --store"


class StoreError(ParameterError):
    """A file that cannot serve as the result store asked for; the message names it."""


class StoreMismatch(StoreError):
    """The store holds another experiment (other fingerprint or loop count)."""


class StoreSchemaMismatch(StoreMismatch):
    """The store was written with another table layout (:data:`SCHEMA_VERSION`)."""


class StoreNotAStore(StoreError):
    """Not a result store: a directory, a file that is not SQLite, another application's."""


class StoreDamaged(StoreError):
    """A store cut short or failing SQLite's integrity check."""


class StoreReadOnly(StoreError):
    """A store to be written whose file or folder cannot be written."""


class StoreEmpty(StoreError):
    """A store without cases, where cases are needed (summaries)."""


def _columns(n_loops: int) -> list[str]:
    return [f"{m}_{i + 1}" for i in range(n_loops) for m in LOOP_METRICS]


def check_schema(meta: dict, path: str | Path) -> None:
    """Refuse a store whose recorded schema is not this version's.

    Parameters
    ----------
    meta : dict
        The store's ``meta`` table (key -> text).
    path : str or Path
        The store, for the message.

    Returns
    -------
    None

    Raises
    ------
    StoreSchemaMismatch
        If the version or the column list differs.
    """
    version = meta.get("schema_version", "1")
    n_loops = int(meta.get("n_loops", 0))
    columns = meta.get("columns")
    if version == str(SCHEMA_VERSION) and (columns is None
                                           or json.loads(columns) == _columns(n_loops)):
        return
    raise StoreSchemaMismatch(
        f"store {path} was written with result-store schema {version}, this fvsafc writes "
        f"schema {SCHEMA_VERSION} ({SCHEMA_CONTENTS}): its rows are not comparable with new "
        f"ones; "
        f"move it away or give another --store, and rerun the sweep")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _check_file(path: Path) -> bool:
    """Refuse what cannot be a store file, from its bytes alone; False if there is none."""
    if path.is_dir():
        raise StoreNotAStore(f"store {path} is a directory, not a result store file: give the "
                             f"path of a file (--store DIR/NAME.sqlite)")
    if not path.exists():
        return False
    try:
        with open(path, "rb") as f:
            header = f.read(100)
        size = path.stat().st_size
    except OSError as exc:
        raise StoreError(f"store {path} cannot be read: {exc.strerror or exc}") from None
    if size == 0:
        return True
    if header[:16] != _SQLITE_MAGIC and not (len(header) < 16
                                             and _SQLITE_MAGIC.startswith(header)):
        raise StoreNotAStore(f"store {path} is not a SQLite database (it does not start with "
                             f"the SQLite header), {_UNTOUCHED}")
    if len(header) < 100:
        raise StoreDamaged(f"store {path} is truncated: {size} bytes, shorter than the "
                           f"100-byte SQLite header; {_RESTORE}")
    page_size = int.from_bytes(header[16:18], "big")
    page_size = 65536 if page_size == 1 else page_size
    pages = int.from_bytes(header[28:32], "big")
    # The page count is valid if "version-valid-for" equals the change counter; with frames in
    # the log the file may lag behind it (a checkpoint cut short, which SQLite recovers).
    valid = header[24:28] == header[92:96] and pages > 0
    wal = path.with_name(path.name + "-wal")
    if valid and not (wal.exists() and wal.stat().st_size) and size < pages * page_size:
        raise StoreDamaged(f"store {path} is truncated: {size} bytes, its header records "
                           f"{pages} pages of {page_size} bytes; {_RESTORE}")
    return True


def _database_error(path: Path, exc: sqlite3.DatabaseError) -> StoreError:
    if getattr(exc, "sqlite_errorname", "").startswith(("SQLITE_READONLY", "SQLITE_CANTOPEN")):
        return StoreError(f"store {path} cannot be read here: {_one_line(exc)}")
    if getattr(exc, "sqlite_errorname", "") == "SQLITE_NOTADB":
        return StoreNotAStore(f"store {path} is not a SQLite database ({_one_line(exc)}), "
                              f"{_UNTOUCHED}")
    return StoreDamaged(f"store {path} is damaged: SQLite reports {_one_line(exc)!r}; {_RESTORE}")


def _write_error(path: Path, exc: sqlite3.DatabaseError, what: str) -> StoreError:
    if getattr(exc, "sqlite_errorname", "").startswith("SQLITE_READONLY"):
        return StoreReadOnly(f"store {path} cannot be written: {_one_line(exc)}")
    if what:
        return StoreError(f"store {path}: {what}{_one_line(exc)}")
    return _database_error(path, exc)


def _connect_read_only(path: Path) -> sqlite3.Connection:
    """A connection that cannot write, checkpoint or leave a file beside the store."""
    with open(path, "rb") as f:
        wal_mode = f.read(20)[18:20] == b"\x02\x02"
    # A database in WAL mode without its log is open nowhere: read the file as it lies (a
    # read-only connection would leave empty -wal and -shm files beside it, and fail in a
    # read-only folder).
    lone = wal_mode and not path.with_name(path.name + "-wal").exists()
    mode = "ro&immutable=1" if lone else "ro"
    return sqlite3.connect(f"{path.resolve().as_uri()}?mode={mode}", uri=True, timeout=60.0,
                           isolation_level=None)


def _inspect(db: sqlite3.Connection, path: Path) -> dict | None:
    """The store's ``meta`` after the identity, schema and integrity checks (None: no tables)."""
    try:
        tables = dict(db.execute("SELECT name, type FROM sqlite_master"))
        if not tables:
            return None
        meta = None
        if tables.get("meta") == "table":
            cols = [c[1] for c in db.execute("PRAGMA table_info(meta)")]
            if cols == ["key", "value"]:
                meta = dict(db.execute("SELECT key, value FROM meta"))
        if meta is None or not all(k in meta for k in _META_KEYS):
            names = ", ".join(sorted(n for n in tables if not n.startswith("sqlite_"))) or "-"
            raise StoreNotAStore(f"store {path} is a SQLite database of another application "
                                 f"(tables: {names}), not an fvsafc result store: left "
                                 f"untouched; give another --store")
        check_schema(meta, path)
        problems = [r[0] for r in db.execute("PRAGMA integrity_check")]
        if problems == ["ok"] and tables.get("cases") == "table":
            _check_rows(db, path, int(meta["n_loops"]))
    except sqlite3.DatabaseError as exc:
        raise _database_error(path, exc) from None
    if problems != ["ok"]:
        lines = [line.strip() for text in problems for line in str(text).splitlines()
                 if line.strip() and not line.startswith("***")]
        more = f" and {len(lines) - 1} more problems" if len(lines) > 1 else ""
        raise StoreDamaged(f"store {path} is damaged: SQLite's integrity check reports "
                           f"{lines[0]!r}{more}; {_RESTORE}")
    return meta


def _check_rows(db: sqlite3.Connection, path: Path, n_loops: int) -> None:
    """Refuse a ``cases`` table whose layout or rows no sweep of this schema writes.

    SQLite's integrity check sees damaged pages, not an edited table: a dropped column, a case
    stored twice, a number replaced by text or an unknown status. Two queries over the table
    (a few ms for 10,000 cases) find the first such row.
    """
    have = [c[1] for c in db.execute("PRAGMA table_info(cases)")]
    want = [*CASE_COLUMNS, *_columns(n_loops), "finished"]
    if have != want:
        missing = [c for c in want if c not in have]
        extra = [c for c in have if c not in want]
        raise StoreDamaged(f"store {path} is damaged: its cases table has other columns than "
                           f"schema {SCHEMA_VERSION} writes (missing {missing or '-'}, extra "
                           f"{extra or '-'}); {_RESTORE}")
    twice = db.execute("SELECT case_index FROM cases GROUP BY case_index HAVING COUNT(*) > 1 "
                       "LIMIT 1").fetchone()
    if twice:
        raise StoreDamaged(f"store {path} is damaged: case {twice[0]} is stored more than once "
                           f"(under different keys); {_RESTORE}")
    kinds = {"key": "('text')", "case_index": "('integer')", "seed": "('integer')",
             "params": "('text')", "drawn": "('text')", "status": "('text')",
             "message": "('text', 'null')", "fail_step": "('integer')",
             **{c: "('real', 'integer', 'null')" for c in (*_columns(n_loops), "finished")}}
    statuses = sorted({*STATUSES.values(), STATUS_INVALID})
    wrong = " OR ".join([f"typeof({c}) NOT IN {k}" for c, k in kinds.items()]
                        + ["case_index < 0", "seed < 0",
                           f"status NOT IN ({', '.join('?' * len(statuses))})"])
    row = db.execute(f"SELECT * FROM cases WHERE {wrong} LIMIT 1", statuses).fetchone()
    if row is None:
        return
    values = dict(zip(have, row))
    bad = next((c for c, k in kinds.items()
                if db.execute(f"SELECT typeof(?) IN {k}", (values[c],)).fetchone()[0] == 0),
               None)
    if bad is not None:
        reason = f"{values[bad]!r} in column {bad}, not a value a sweep writes there"
    elif values["case_index"] < 0 or values["seed"] < 0:
        bad = "case_index" if values["case_index"] < 0 else "seed"
        reason = f"a negative {bad} {values[bad]}"
    else:
        reason = f"status {values['status']!r}, not one of {statuses}"
    raise StoreDamaged(f"store {path} is damaged: case {values['case_index']!r} has {reason}; "
                       f"{_RESTORE}")


def open_read_only(path: str | Path) -> tuple[sqlite3.Connection, dict]:
    """Open a result store for reading only, after checking that it is one and is sound.

    The checks write nothing. A running sweep may be writing the store meanwhile (WAL readers
    see the last committed batch); a store in a read-only folder is read as it lies.

    Parameters
    ----------
    path : str or Path
        The store.

    Returns
    -------
    sqlite3.Connection
        A read-only connection (the caller closes it).
    dict
        The store's ``meta`` table (key -> text).

    Raises
    ------
    StoreError
        Naming the file: :class:`StoreNotAStore` (a directory, not SQLite, another application's),
        :class:`StoreDamaged`, :class:`StoreSchemaMismatch`, :class:`StoreEmpty` (no tables).
    """
    path = Path(path)
    if not _check_file(path):
        raise StoreError(f"no result store at {path}: run the sweep first")
    if path.stat().st_size == 0:
        raise StoreEmpty(f"store {path} is empty (0 bytes): no sweep has stored a case in it")
    try:
        db = _connect_read_only(path)
    except sqlite3.DatabaseError as exc:
        raise _database_error(path, exc) from None
    try:
        meta = _inspect(db, path)
    except BaseException:
        db.close()
        raise
    if meta is None:
        db.close()
        raise StoreEmpty(f"store {path} has no tables: no sweep has stored a case in it")
    return db, meta


class ResultStore:
    """The SQLite result store of one experiment.

    Parameters
    ----------
    path : str or Path
        The database file (created with its directory if missing).
    fingerprint : str
        The experiment's fingerprint; a store of another experiment is refused.
    n_loops : int
    name : str
        Experiment name, recorded for readers.
    info : dict, optional
        Further facts for readers (the band of the settle times...), recorded in ``meta`` when
        the store is created.
    read_only : bool
        Open an existing store for reading only (:meth:`commit` refuses); nothing is written.

    Raises
    ------
    StoreError
        Naming the file, before anything is written: those of :func:`open_read_only`,
        :class:`StoreMismatch` (another experiment), :class:`StoreReadOnly` (not writable).
    """

    def __init__(self, path: str | Path, fingerprint: str, n_loops: int, name: str = "",
                 info: dict | None = None, *, read_only: bool = False):
        self.path = Path(path)
        self.n_loops = int(n_loops)
        self.columns = _columns(self.n_loops)
        self.fingerprint = fingerprint
        self.read_only = bool(read_only)
        if read_only:
            self.db, self.meta = open_read_only(self.path)
            try:
                self._check_experiment(self.meta)
            except BaseException:
                self.db.close()
                raise
            return
        self._check_existing()
        self._check_writable()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # isolation_level=None: transactions are opened explicitly, one per committed batch.
            self.db = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
        except (OSError, sqlite3.Error) as exc:
            raise StoreError(f"store {self.path} cannot be created: {_one_line(exc)}") from None
        try:
            self.meta = self._create(fingerprint, name, info)
        except sqlite3.DatabaseError as exc:
            self.db.close()
            raise _write_error(self.path, exc, "") from None
        except BaseException:
            self.db.close()
            raise

    def _check_existing(self) -> None:
        """Check an existing file before anything writes to it (an empty one is new)."""
        if not _check_file(self.path):
            return
        try:
            db, meta = open_read_only(self.path)
        except StoreEmpty:
            return
        db.close()
        self._check_experiment(meta)

    def _check_experiment(self, meta: dict) -> None:
        if meta.get("fingerprint") != self.fingerprint or int(meta["n_loops"]) != self.n_loops:
            raise StoreMismatch(
                f"store {self.path} holds experiment {meta.get('name')!r} (fingerprint "
                f"{meta.get('fingerprint')}, {meta.get('n_loops')} loop(s)), not this one "
                f"(fingerprint {self.fingerprint}): give another --store")

    def _check_writable(self) -> None:
        """Refuse, by name, a store that this process could read but not write."""
        if self.path.exists():
            if not os.access(self.path, os.W_OK):
                raise StoreReadOnly(f"store {self.path} is read-only: a sweep must write it "
                                    f"(summaries can read it as it is)")
            if not os.access(self.path.parent, os.W_OK | os.X_OK):
                raise StoreReadOnly(f"store {self.path} cannot be written: its folder is read-"
                                    f"only (SQLite keeps its log {self.path.name}-wal beside it)")
            return
        folder = self.path.parent
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        if not folder.is_dir():
            raise StoreError(f"store {self.path} cannot be created: {folder} is not a folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise StoreReadOnly(f"store {self.path} cannot be created: folder {folder} is "
                                f"read-only")

    def _create(self, fingerprint: str, name: str, info: dict | None) -> dict:
        """WAL mode, the tables and ``meta`` of a new store; the checks again, under the lock."""
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            meta = dict(self.db.execute("SELECT key, value FROM meta"))
            if meta:
                # Another sweep may have created the store since it was checked.
                check_schema(meta, self.path)
            cols = ", ".join(f"{c} REAL" for c in self.columns)
            self.db.execute(
                "CREATE TABLE IF NOT EXISTS cases (key TEXT PRIMARY KEY, case_index INTEGER, "
                "seed INTEGER, params TEXT, drawn TEXT, status TEXT, message TEXT, "
                f"fail_step INTEGER, {cols}, finished REAL)")
            if not meta:
                self.db.executemany("INSERT INTO meta VALUES (?, ?)", [
                    ("fingerprint", fingerprint), ("n_loops", str(self.n_loops)),
                    ("name", name), ("schema_version", str(SCHEMA_VERSION)),
                    ("columns", json.dumps(self.columns)),
                    *((k, json.dumps(v)) for k, v in (info or {}).items())])
                meta = dict(self.db.execute("SELECT key, value FROM meta"))
            else:
                self._check_experiment(meta)
            self.db.execute("COMMIT")
        except BaseException:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise
        return meta

    def close(self) -> None:
        """Close the database connection.

        Returns
        -------
        None
        """
        self.db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ writing
    def commit(self, rows: Sequence[dict]) -> int:
        """Store finished cases in one transaction.

        Parameters
        ----------
        rows : sequence of dict
            Each with the keys of :data:`CASE_COLUMNS` and one per-loop sequence per name of
            :data:`LOOP_METRICS` (``None``/NaN: not applicable).

        Returns
        -------
        int
            How many of the rows were new.
        """
        if not rows:
            return 0
        if self.read_only:
            raise StoreReadOnly(f"store {self.path} was opened read-only: cannot store cases")
        names = [*CASE_COLUMNS, *self.columns, "finished"]
        sql = (f"INSERT OR IGNORE INTO cases ({', '.join(names)}) VALUES "
               f"({', '.join('?' * len(names))})")
        now = time.time()
        values = [self._values(r, now) for r in rows]
        try:
            self.db.execute("BEGIN IMMEDIATE")
            try:
                before = self.db.total_changes
                self.db.executemany(sql, values)
                added = self.db.total_changes - before
                self.db.execute("COMMIT")
            except BaseException:
                if self.db.in_transaction:
                    self.db.execute("ROLLBACK")
                raise
        except sqlite3.DatabaseError as exc:
            raise _write_error(self.path, exc, f"storing {len(rows)} cases failed: ") from None
        return added

    def _values(self, row: dict, now: float) -> tuple:
        out = [row["key"], int(row["case_index"]), int(row["seed"]),
               json.dumps(row["params"], sort_keys=True), json.dumps(row["drawn"], sort_keys=True),
               str(row["status"]), str(row.get("message", "")), int(row["fail_step"])]
        for i in range(self.n_loops):
            for m in LOOP_METRICS:
                v = row[m][i]
                out.append(None if v is None or (isinstance(v, float) and math.isnan(v))
                           else float(v))
        out.append(now)
        return tuple(out)

    # ------------------------------------------------------------------ reading
    def info(self, key: str, default=None):
        """A fact recorded with ``info`` at creation.

        Parameters
        ----------
        key : str
            The fact's name.
        default : object
            Returned if the store has no such fact.

        Returns
        -------
        object
            The JSON-decoded value.
        """
        return json.loads(self.meta[key]) if key in self.meta else default

    def done(self, keys: Iterable[str]) -> set[str]:
        """The subset of ``keys`` already stored.

        Parameters
        ----------
        keys : iterable of str
            Case keys.

        Returns
        -------
        set of str
        """
        keys = list(keys)
        out: set[str] = set()
        for i in range(0, len(keys), _IN_CHUNK):
            part = keys[i:i + _IN_CHUNK]
            q = f"SELECT key FROM cases WHERE key IN ({', '.join('?' * len(part))})"
            out.update(k for (k,) in self.db.execute(q, part))
        return out

    def check_cases(self, cases: Sequence[tuple[int, int, str]]) -> None:
        """Refuse stored rows that disagree with the experiment's own cases.

        A case's key follows from its index, seed and parameters; a row stored under a case's
        index with another key, or under a case's key with another index or seed, was not
        written by a sweep of this experiment (an edited store) and would be run again or
        exported with false values.

        Parameters
        ----------
        cases : sequence of (case_index, seed, key)
            Cases of the experiment.

        Raises
        ------
        StoreDamaged
            Naming the first disagreeing case.
        """
        want = {index: (seed, key) for index, seed, key in cases}
        by_key = {key: index for index, (_, key) in want.items()}
        for i in range(0, len(cases), _IN_CHUNK):
            part = cases[i:i + _IN_CHUNK]
            marks = ", ".join("?" * len(part))
            q = (f"SELECT case_index, seed, key FROM cases WHERE case_index IN ({marks}) "
                 f"OR key IN ({marks})")
            for index, seed, key in self.db.execute(q, [c[0] for c in part]
                                                    + [c[2] for c in part]):
                expected = want.get(index)
                if expected != (seed, key):
                    if expected is None:
                        reason = (f"case {by_key[key]}'s key is stored as case {index}, seed "
                                  f"{seed}")
                    elif expected[1] != key:
                        reason = (f"case {index} is stored under key {key!r}, not the key "
                                  f"{expected[1]!r} this experiment gives it")
                    else:
                        reason = f"case {index} is stored with seed {seed}, not {expected[0]}"
                    raise StoreDamaged(f"store {self.path} is damaged: {reason}; {_RESTORE}")

    def count(self) -> int:
        """Number of stored cases.

        Returns
        -------
        int
        """
        return self.db.execute("SELECT COUNT(*) FROM cases").fetchone()[0]

    def duplicates(self) -> int:
        """Keys stored more than once (always 0: the key is the primary key); for tests.

        Returns
        -------
        int
        """
        return self.db.execute(
            "SELECT COUNT(*) FROM (SELECT key FROM cases GROUP BY key HAVING COUNT(*) > 1)"
        ).fetchone()[0]

    def rows(self, columns: Sequence[str] | None = None) -> Iterator[dict]:
        """Stored cases as dicts (``params``/``drawn`` decoded), in case order.

        Parameters
        ----------
        columns : sequence of str, optional
            Columns to read (default: all but ``finished``).

        Yields
        ------
        dict
        """
        cols = list(columns) if columns else [*CASE_COLUMNS, *self.columns]
        yield from read_rows(self.db, self.path, cols)


def read_rows(db: sqlite3.Connection, path: str | Path,
              columns: Sequence[str] | None = None) -> Iterator[dict]:
    """The cases of a store as dicts (``params``/``drawn`` decoded), in case order.

    Parameters
    ----------
    db : sqlite3.Connection
        A connection to the store (from :func:`open_read_only` or a :class:`ResultStore`).
    path : str or Path
        The store, for messages.
    columns : sequence of str, optional
        Columns to read (default: all of them).

    Yields
    ------
    dict

    Raises
    ------
    StoreDamaged
        If a row cannot be read or decoded (damage the integrity check cannot see).
    """
    what = ", ".join(columns) if columns else "*"
    try:
        cur = db.execute(f"SELECT {what} FROM cases ORDER BY case_index")
        cols = [c[0] for c in cur.description]
        for values in cur:
            row = dict(zip(cols, values))
            for k in ("params", "drawn"):
                if k in row:
                    try:
                        row[k] = json.loads(row[k])
                    except (TypeError, ValueError):
                        raise StoreDamaged(f"store {path} is damaged: case {row.get('case_index')}"
                                           f" has an unreadable {k} column; {_RESTORE}") from None
            yield row
    except sqlite3.DatabaseError as exc:
        raise _database_error(Path(path), exc) from None

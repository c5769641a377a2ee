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
stored twice, a value of a type or a status no sweep writes, a number no sweep writes in its
column (:mod:`~fvsafc.experiments.store_values`), draws that are not the seed's
(:mod:`~fvsafc.experiments.store_draws`)), and writing a read-only store (reading works);
:mod:`fvsafc.experiments.store_checks` makes these checks and defines the errors. A sweep
also refuses a row whose index, seed and key are not those its experiment gives the case
(:meth:`ResultStore.check_cases`), before it runs anything. An empty file or a database
without tables (a sweep killed while creating it) is a new store.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from fvsafc.experiments.store_checks import (
    RESTORE,
    StoreBusy,
    StoreDamaged,
    StoreEmpty,
    StoreError,
    StoreMismatch,
    StoreNotAStore,
    StoreReadOnly,
    StoreSchemaMismatch,
    check_file,
    check_schema,
    database_error,
    inspect_store,
    loop_columns,
    one_line,
    write_error,
)
from fvsafc.experiments.store_columns import (
    CASE_COLUMNS,
    LOOP_METRICS,
    SCHEMA_VERSION,
    STATUS_INVALID,
    SWEEP_COLUMNS,
)
from fvsafc.experiments.store_values import check_contents

__all__ = ["ResultStore", "LOOP_METRICS", "SWEEP_COLUMNS", "CASE_COLUMNS", "SCHEMA_VERSION",
           "STATUS_INVALID", "StoreError", "StoreBusy", "StoreMismatch", "StoreSchemaMismatch",
           "StoreNotAStore", "StoreDamaged", "StoreReadOnly", "StoreEmpty", "check_schema",
           "open_read_only", "read_rows", "code_digest"]


def code_digest() -> str:
    """Digest of the code a sweep's results come from, recorded in its store.

    The sweep driver's sources and every package module it imports, the loop template, and
    numba's version (:func:`fvsafc.codegen.loader.source_digest`).

    Returns
    -------
    str
        Hex digest.
    """
    import numba

    from fvsafc.codegen.loader import source_digest
    from fvsafc.simulation.compiled import TEMPLATE_PATH

    return source_digest("fvsafc.experiments.sweep", extra=numba.__version__,
                         also=(TEMPLATE_PATH,))


#: SQLite's limit on bound variables is 32766 in current builds; stay far below.
_IN_CHUNK = 500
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
    if not check_file(path):
        raise StoreError(f"no result store at {path}: run the sweep first")
    if path.stat().st_size == 0:
        raise StoreEmpty(f"store {path} is empty (0 bytes): no sweep has stored a case in it")
    try:
        db = _connect_read_only(path)
    except sqlite3.DatabaseError as exc:
        raise database_error(path, exc) from None
    try:
        meta = inspect_store(db, path)
        if meta is not None:
            check_contents(db, path, meta)
    except BaseException:
        db.close()
        raise
    if meta is None:
        db.close()
        raise StoreEmpty(f"store {path} has no tables: no sweep has stored a case in it")
    return db, meta


def _lock_for_writing(path: Path) -> int | None:
    """An exclusive lock on the store file for this writer, held until :meth:`close`.

    Two sweeps writing one store stay correct (keys are unique) but each runs every case;
    the second is refused instead. ``flock`` is independent of SQLite's own byte-range
    locks, so readers (summaries, exports) are not blocked.
    """
    try:
        import fcntl
    except ImportError:      # not POSIX: no lock, as before
        return None
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise StoreBusy(f"store {path} is being written by another sweep: wait for it to "
                        f"finish (a rerun then runs only the cases still missing), or give another "
                        f"--store") from None
    return fd


def _case_set(cases: dict) -> str:
    """``seeds a..b, grid {...}`` of a store's recorded set of cases, for messages."""
    start, stop = cases["seeds"]
    return f"seeds {start}..{stop - 1}, grid {cases['grid'] or 'none'}"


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
        self.columns = loop_columns(self.n_loops)
        self.fingerprint = fingerprint
        self.info = dict(info or {})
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
            # A folder the checks above take for writable (/proc for root) fails here.
            raise StoreError(f"store {self.path} cannot be created: {one_line(exc)}: give "
                             f"another --store") from None
        try:
            self.meta = self._create(fingerprint, name, info)
            self._lock = _lock_for_writing(self.path)
        except sqlite3.DatabaseError as exc:
            self.db.close()
            raise write_error(self.path, exc, "") from None
        except BaseException:
            self.db.close()
            raise

    def _check_existing(self) -> None:
        """Check an existing file before anything writes to it (an empty one is new)."""
        if not check_file(self.path):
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
        # The fingerprint leaves out the grid and the seeds; a store holds one set of cases,
        # so that its summary and export are the file's. (Stores written before the set was
        # recorded have no "cases" entry.)
        want, have = self.info.get("cases"), meta.get("cases")
        if want is not None and have is not None and json.loads(have) != want:
            raise StoreMismatch(
                f"store {self.path} holds this experiment with other cases "
                f"({_case_set(json.loads(have))}), not this file's ({_case_set(want)}): give "
                f"another --store")

    def _check_writable(self) -> None:
        """Refuse, by name, a store that this process could read but not write."""
        if self.path.exists():
            if not os.access(self.path, os.W_OK):
                raise StoreReadOnly(f"store {self.path} is read-only: a sweep must write it "
                                    f"(summaries can read it as it is: fvsafc sweep FILE --store "
                                    f"{self.path} --limit 0 --summary DIR)")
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
                                f"read-only: give a --store in a folder you can write")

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

    def refuse_other_code(self, code: str, *, pending: bool) -> None:
        """Refuse to add cases to a store whose cases other code computed (closing it).

        A change of the simulator moves results (in their last bits at least): cases from two
        versions would mix in one summary or export. A finished store is read as it is.

        Parameters
        ----------
        code : str
            :func:`code_digest` of this process.
        pending : bool
            Whether cases are left to run into the store.

        Raises
        ------
        StoreMismatch
            If cases are pending and the store records another digest, or none (a store
            written before it was recorded).
        """
        have = json.loads(self.meta["code"]) if "code" in self.meta else None
        if pending and have != code:
            self.close()
            raise StoreMismatch(
                f"store {self.path} holds cases computed by other code (code digest "
                f"{str(have)[:12] if have else 'not recorded'}, this one's {code[:12]}): "
                f"resuming would mix two simulators' results; give another --store (its "
                f"finished cases stay readable: --limit 0 --summary DIR)")

    def close(self) -> None:
        """Close the database connection.

        Returns
        -------
        None
        """
        self.db.close()
        lock = getattr(self, "_lock", None)
        if lock is not None:
            os.close(lock)    # releases the writer's lock
            self._lock = None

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
            raise write_error(self.path, exc, f"storing {len(rows)} cases failed: ") from None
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
                    raise StoreDamaged(f"store {self.path} is damaged: {reason}; {RESTORE}")

    def count(self) -> int:
        """Number of stored cases.

        Returns
        -------
        int
        """
        return self.db.execute("SELECT COUNT(*) FROM cases").fetchone()[0]

    def status_counts(self) -> dict[str, int]:
        """Stored cases per status (``ok``, ``diverged``, ``invalid``, ...).

        Returns
        -------
        dict of str to int
            In status order.
        """
        return dict(self.db.execute(
            "SELECT status, COUNT(*) FROM cases GROUP BY status ORDER BY status").fetchall())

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
                                           f" has an unreadable {k} column; {RESTORE}") from None
            yield row
    except sqlite3.DatabaseError as exc:
        raise database_error(Path(path), exc) from None

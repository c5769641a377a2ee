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
seed), ``case_index``, ``seed``, ``params`` and ``drawn`` (JSON), ``status`` (``"ok"`` or the
failure of :data:`fvsafc.simulation.result.STATUSES`), ``message``, ``fail_step``, then per loop
``i`` (1-based) the columns ``<metric>_<i>`` of :data:`LOOP_METRICS`: every metric of
:data:`fvsafc.simulation.metrics.METRICS` followed by the sweep's analytic columns
:data:`SWEEP_COLUMNS` (NULL where a value does not apply: every metric of a failed run, the
reaching bound of a linear surface). Table ``meta``: the experiment fingerprint, name and loop
count, the store schema version and the column list.

A store written by an older schema (other columns) is refused with a message naming both
versions: the metric definitions changed, so its rows are not comparable with new ones.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from fvsafc.common.errors import ParameterError
from fvsafc.simulation.metrics import METRIC_NAMES

__all__ = ["ResultStore", "LOOP_METRICS", "SWEEP_COLUMNS", "CASE_COLUMNS", "SCHEMA_VERSION",
           "StoreMismatch", "StoreSchemaMismatch", "check_schema"]

#: Version of the table layout; bumped whenever the columns change meaning or number.
#: 1: ``diverged`` flag, metrics of the former batch schema; 2: ``status`` and ``message``, the
#: metrics of :data:`fvsafc.simulation.metrics.METRICS` (energy of the held control).
SCHEMA_VERSION = 2

#: Per-loop analytic columns a sweep adds to the metrics of a run.
SWEEP_COLUMNS = (
    "s0",                 # surface (2) at t = 0
    "reach_bound",        # exact reaching time of the two-power law from s0 (bounds, (32))
)
#: Per-loop columns of a stored case: the run's metrics, then the sweep's columns.
LOOP_METRICS = (*METRIC_NAMES, *SWEEP_COLUMNS)
#: Columns of a case before the per-loop ones.
CASE_COLUMNS = ("key", "case_index", "seed", "params", "drawn", "status", "message",
                "fail_step")
#: SQLite's limit on bound variables is 32766 in current builds; stay far below.
_IN_CHUNK = 500


class StoreMismatch(ParameterError):
    """The store holds another experiment (other fingerprint or loop count)."""


class StoreSchemaMismatch(StoreMismatch):
    """The store was written with another table layout (:data:`SCHEMA_VERSION`)."""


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
        f"schema {SCHEMA_VERSION} (per-case status and the metrics of "
        f"fvsafc.simulation.metrics.METRICS): its rows are not comparable with new ones; "
        f"move it away or give another --store, and rerun the sweep")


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
    """

    def __init__(self, path: str | Path, fingerprint: str, n_loops: int, name: str = "",
                 info: dict | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.n_loops = int(n_loops)
        self.columns = _columns(self.n_loops)
        # isolation_level=None: transactions are opened explicitly, one per committed batch.
        self.db = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            meta = dict(self.db.execute("SELECT key, value FROM meta"))
            if meta:
                # Before anything else: an old store keeps its table untouched.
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
            elif meta.get("fingerprint") != fingerprint or int(meta["n_loops"]) != self.n_loops:
                raise StoreMismatch(
                    f"store {self.path} holds experiment {meta.get('name')!r} (fingerprint "
                    f"{meta.get('fingerprint')}, {meta.get('n_loops')} loops), not this one "
                    f"(fingerprint {fingerprint}): give another --store")
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            self.db.close()
            raise
        self.fingerprint = fingerprint
        self.meta = meta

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
        names = [*CASE_COLUMNS, *self.columns, "finished"]
        sql = (f"INSERT OR IGNORE INTO cases ({', '.join(names)}) VALUES "
               f"({', '.join('?' * len(names))})")
        now = time.time()
        values = [self._values(r, now) for r in rows]
        self.db.execute("BEGIN IMMEDIATE")
        try:
            before = self.db.total_changes
            self.db.executemany(sql, values)
            added = self.db.total_changes - before
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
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
        cur = self.db.execute(f"SELECT {', '.join(cols)} FROM cases ORDER BY case_index")
        for values in cur:
            row = dict(zip(cols, values))
            for k in ("params", "drawn"):
                if k in row:
                    row[k] = json.loads(row[k])
            yield row

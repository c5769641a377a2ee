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
seed), ``case_index``, ``seed``, ``params`` and ``drawn`` (JSON), ``diverged``, ``fail_step``,
then per loop ``i`` (1-based) the columns ``<metric>_<i>`` of :data:`LOOP_METRICS` (NULL where
the metric does not apply, e.g. metrics of a diverged run or the reaching bound of a linear
surface). Table ``meta``: the experiment fingerprint, name and loop count.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from fvsafc.common.errors import ParameterError

__all__ = ["ResultStore", "LOOP_METRICS", "StoreMismatch"]

#: Per-loop metrics of a stored case.
LOOP_METRICS = (
    "rms",                # RMS tracking error (38)
    "rms_edot",
    "settle_e",           # time to stay within |e| <= band (inf: never)
    "settle_edot",
    "settle_s",           # time to stay within |s| <= band: the empirical reaching time
    "max_abs_u",
    "chattering",         # total variation of u per second
    "energy",
    "max_abs_eps_tail",   # sup |eps| over the second half: D of the boundary layer (33)-(35)
    "s0",                 # surface at t = 0
    "reach_bound",        # exact reaching time of the two-power law from s0 (bounds, (32))
    "delta",              # boundary layer (33)-(34) with D = max_abs_eps_tail
)
#: SQLite's limit on bound variables is 32766 in current builds; stay far below.
_IN_CHUNK = 500


class StoreMismatch(ParameterError):
    """The store holds another experiment (other fingerprint or loop count)."""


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
        self.columns = [f"{m}_{i + 1}" for i in range(self.n_loops) for m in LOOP_METRICS]
        # isolation_level=None: transactions are opened explicitly, one per committed batch.
        self.db = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        cols = ", ".join(f"{c} REAL" for c in self.columns)
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS cases (key TEXT PRIMARY KEY, case_index INTEGER, "
            f"seed INTEGER, params TEXT, drawn TEXT, diverged INTEGER, fail_step INTEGER, {cols}, "
            "finished REAL)")
        self.db.execute("BEGIN IMMEDIATE")
        try:
            meta = dict(self.db.execute("SELECT key, value FROM meta"))
            if not meta:
                self.db.executemany("INSERT INTO meta VALUES (?, ?)", [
                    ("fingerprint", fingerprint), ("n_loops", str(self.n_loops)),
                    ("name", name), *((k, json.dumps(v)) for k, v in (info or {}).items())])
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
        self.db.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ writing
    def commit(self, rows: Sequence[dict]) -> int:
        """Store finished cases in one transaction; returns how many were new.

        Each row has ``key, case_index, seed, params, drawn, diverged, fail_step`` and one
        per-loop sequence per name of :data:`LOOP_METRICS` (``None``/NaN: not applicable).
        """
        if not rows:
            return 0
        names = ["key", "case_index", "seed", "params", "drawn", "diverged", "fail_step",
                 *self.columns, "finished"]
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
               int(bool(row["diverged"])), int(row["fail_step"])]
        for i in range(self.n_loops):
            for m in LOOP_METRICS:
                v = row[m][i]
                out.append(None if v is None or (isinstance(v, float) and math.isnan(v))
                           else float(v))
        out.append(now)
        return tuple(out)

    # ------------------------------------------------------------------ reading
    def info(self, key: str, default=None):
        """A fact recorded with ``info`` at creation (JSON-decoded)."""
        return json.loads(self.meta[key]) if key in self.meta else default

    def done(self, keys: Iterable[str]) -> set[str]:
        """The subset of ``keys`` already stored."""
        keys = list(keys)
        out: set[str] = set()
        for i in range(0, len(keys), _IN_CHUNK):
            part = keys[i:i + _IN_CHUNK]
            q = f"SELECT key FROM cases WHERE key IN ({', '.join('?' * len(part))})"
            out.update(k for (k,) in self.db.execute(q, part))
        return out

    def count(self) -> int:
        return self.db.execute("SELECT COUNT(*) FROM cases").fetchone()[0]

    def duplicates(self) -> int:
        """Keys stored more than once (always 0: the key is the primary key); for tests."""
        return self.db.execute(
            "SELECT COUNT(*) FROM (SELECT key FROM cases GROUP BY key HAVING COUNT(*) > 1)"
        ).fetchone()[0]

    def rows(self, columns: Sequence[str] | None = None) -> Iterator[dict]:
        """Stored cases as dicts (``params``/``drawn`` decoded), in case order."""
        cols = list(columns) if columns else ["key", "case_index", "seed", "params", "drawn",
                                              "diverged", "fail_step", *self.columns]
        cur = self.db.execute(f"SELECT {', '.join(cols)} FROM cases ORDER BY case_index")
        for values in cur:
            row = dict(zip(cols, values))
            for k in ("params", "drawn"):
                if k in row:
                    row[k] = json.loads(row[k])
            yield row

"""What makes a file a result store this suite can trust, and the errors that refuse one.

:func:`check_file` looks at the bytes (a directory, a file that is not SQLite or is cut short),
:func:`inspect_store` at the database: another application's tables, another schema
(:func:`check_schema`), SQLite's integrity check, and :func:`check_rows`, the edits that check
cannot see (other columns, a case stored twice, a value of a type or a status no sweep
writes). :mod:`fvsafc.experiments.store` opens a store only after these.
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.store_columns import (
    CASE_COLUMNS,
    LOOP_METRICS,
    SCHEMA_CONTENTS,
    SCHEMA_VERSION,
    STATUS_INVALID,
)
from fvsafc.simulation.result import STATUSES

__all__ = ["StoreError", "StoreBusy", "StoreMismatch", "StoreSchemaMismatch", "StoreNotAStore",
           "StoreDamaged", "StoreReadOnly", "StoreEmpty", "SQLITE_MAGIC", "META_KEYS",
           "RESTORE", "UNTOUCHED", "META_JSON", "loop_columns", "check_schema", "check_meta",
           "one_line", "check_file", "database_error", "write_error", "inspect_store",
           "check_rows", "STORE_OBJECTS", "DECLARED"]

#: The first 16 bytes of every SQLite 3 database file.
SQLITE_MAGIC = b"SQLite format 3\x00"
#: The ``meta`` keys every store of this project has had (schema 1 on).
META_KEYS = ("fingerprint", "n_loops")
RESTORE = "restore it from a copy or move it away and rerun the sweep"
UNTOUCHED = "so not a result store: left untouched; give another --store"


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


class StoreBusy(StoreError):
    """A store another process is writing."""


class StoreEmpty(StoreError):
    """A store without cases, where cases are needed (summaries)."""


def loop_columns(n_loops: int) -> list[str]:
    """The per-loop columns ``<metric>_<i>`` of a store of ``n_loops`` loops, in table order.

    Parameters
    ----------
    n_loops : int

    Returns
    -------
    list of str
    """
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
    n_loops = meta.get("n_loops", "0")
    n_loops = int(n_loops) if str(n_loops).isdigit() else 0
    columns = meta.get("columns")
    if version == str(SCHEMA_VERSION) and (columns is None
                                           or json.loads(columns) == loop_columns(n_loops)):
        return
    # The same version with other columns: its metrics or its loop count are not this one's.
    which = (f"schema {version} with other columns than this fvsafc's schema {SCHEMA_VERSION} "
             f"has for its {n_loops} loop(s) (an edited meta table, or another fvsafc version)"
             if version == str(SCHEMA_VERSION) else
             f"schema {version}, this fvsafc writes schema {SCHEMA_VERSION} ({SCHEMA_CONTENTS})")
    raise StoreSchemaMismatch(
        f"store {path} was written with result-store {which}: its rows are not comparable with "
        f"new ones; move it away or give another --store, and rerun the sweep")


#: The ``meta`` entries a sweep of this schema writes as JSON, and what each decodes to.
META_JSON = {"columns": list, "band": (int, float, list), "t_final": (int, float), "file": str,
             "cases": dict, "code": str, "units": dict}


def check_meta(meta: dict, path: str | Path) -> None:
    """Refuse a ``meta`` table of this schema whose entries no sweep writes.

    The entries are read as they were written (``n_loops`` a count, the others of
    :data:`META_JSON` JSON of one type, the band and horizon > 0): an edited one had raised a
    ValueError or a TypeError with its traceback in the sweep or its summary.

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
    StoreDamaged
        Naming the first such entry.
    """
    def refuse(key: str) -> StoreDamaged:
        return StoreDamaged(f"store {path} is damaged: its meta entry {key} is {meta[key]!r}, "
                            f"not a value a sweep writes there; {RESTORE}")

    n_loops = meta.get("n_loops")
    if not (isinstance(n_loops, str) and n_loops.isdigit() and int(n_loops) >= 1):
        raise refuse("n_loops")
    for key, kind in META_JSON.items():
        if key not in meta:
            continue
        try:
            value = json.loads(meta[key])
        except (TypeError, ValueError):
            raise refuse(key) from None
        if not isinstance(value, kind) or isinstance(value, bool):
            raise refuse(key)
        if key == "band" and not _bands_written(value):
            raise refuse(key)
        # A sweep records the run's horizon, > 0, as it does the band (> 0, shared or one per
        # loop): a summary compares the layer delta with the band.
        if key == "t_final" and not (math.isfinite(value) and value > 0):
            raise refuse(key)
        if key == "units" and not _units_written(value):
            raise refuse(key)


def _bands_written(band) -> bool:
    """``band`` as a sweep writes ``simulation.band``: a number > 0, or one per loop."""
    values = band if isinstance(band, list) else [band]
    return bool(values) and all(isinstance(b, (int, float)) and not isinstance(b, bool)
                                and math.isfinite(b) and b > 0 for b in values)


def _units_written(units: dict) -> bool:
    """``units`` as :func:`~fvsafc.experiments.sweep_units.units_info` writes it."""
    output, per_s = units.get("output"), units.get("surface_per_s")
    return (isinstance(output, list) and all(isinstance(u, str) for u in output)
            and (per_s is None or isinstance(per_s, list)
                 and all(isinstance(k, int) and not isinstance(k, bool) for k in per_s)))


def one_line(text: str) -> str:
    """``text`` on one line (SQLite's messages may hold newlines).

    Parameters
    ----------
    text : object
        A message or an exception.

    Returns
    -------
    str
    """
    return " ".join(str(text).split())


def check_file(path: Path) -> bool:
    """Refuse what cannot be a store file, from its bytes alone.

    Parameters
    ----------
    path : Path
        The store.

    Returns
    -------
    bool
        False if there is no file, True for a file that may be a store (an empty one too).

    Raises
    ------
    StoreError
        A directory, a pipe or a device, an unreadable file, a file that is not SQLite or that
        is cut short.
    """
    if path.is_dir():
        raise StoreNotAStore(f"store {path} is a directory, not a result store file: give the "
                             f"path of a file (--store DIR/NAME.sqlite)")
    if not path.exists():
        return False
    if not path.is_file():
        # A pipe or a device is no store, and reading its header would wait for a writer.
        raise StoreNotAStore(f"store {path} is not a regular file (a device, a pipe or a "
                             f"socket), {UNTOUCHED}")
    try:
        with open(path, "rb") as f:
            header = f.read(100)
        size = path.stat().st_size
    except OSError as exc:
        raise StoreError(f"store {path} cannot be read: {exc.strerror or exc}") from None
    if size == 0:
        return True
    if header[:16] != SQLITE_MAGIC and not (len(header) < 16
                                             and SQLITE_MAGIC.startswith(header)):
        raise StoreNotAStore(f"store {path} is not a SQLite database (it does not start with "
                             f"the SQLite header), {UNTOUCHED}")
    if len(header) < 100:
        raise StoreDamaged(f"store {path} is truncated: {size} bytes, shorter than the "
                           f"100-byte SQLite header; {RESTORE}")
    page_size = int.from_bytes(header[16:18], "big")
    page_size = 65536 if page_size == 1 else page_size
    pages = int.from_bytes(header[28:32], "big")
    # The page count is valid if "version-valid-for" equals the change counter; with frames in
    # the log the file may lag behind it (a checkpoint cut short, which SQLite recovers).
    valid = header[24:28] == header[92:96] and pages > 0
    wal = path.with_name(path.name + "-wal")
    if valid and not (wal.exists() and wal.stat().st_size) and size < pages * page_size:
        raise StoreDamaged(f"store {path} is truncated: {size} bytes, its header records "
                           f"{pages} pages of {page_size} bytes; {RESTORE}")
    return True


def database_error(path: Path, exc: sqlite3.DatabaseError) -> StoreError:
    """The store error of a SQLite error met while reading ``path``.

    Parameters
    ----------
    path : Path
        The store.
    exc : sqlite3.DatabaseError
        What SQLite raised.

    Returns
    -------
    StoreError
    """
    if getattr(exc, "sqlite_errorname", "").startswith(("SQLITE_READONLY", "SQLITE_CANTOPEN")):
        return StoreError(f"store {path} cannot be read here: {one_line(exc)}")
    if getattr(exc, "sqlite_errorname", "") == "SQLITE_NOTADB":
        return StoreNotAStore(f"store {path} is not a SQLite database ({one_line(exc)}), "
                              f"{UNTOUCHED}")
    return StoreDamaged(f"store {path} is damaged: SQLite reports {one_line(exc)!r}; {RESTORE}")


def write_error(path: Path, exc: sqlite3.DatabaseError, what: str) -> StoreError:
    """The store error of a SQLite error met while writing ``path``.

    Parameters
    ----------
    path : Path
        The store.
    exc : sqlite3.DatabaseError
        What SQLite raised.
    what : str
        What was being written (prefixes the message); empty: as :func:`database_error`.

    Returns
    -------
    StoreError
    """
    if getattr(exc, "sqlite_errorname", "").startswith("SQLITE_READONLY"):
        return StoreReadOnly(f"store {path} cannot be written: {one_line(exc)}")
    if what:
        return StoreError(f"store {path}: {what}{one_line(exc)}")
    return database_error(path, exc)


def inspect_store(db: sqlite3.Connection, path: Path) -> dict | None:
    """The store's ``meta`` after the identity, schema, integrity and row checks.

    Parameters
    ----------
    db : sqlite3.Connection
        A read-only connection to the store.
    path : Path
        The store, for messages.

    Returns
    -------
    dict or None
        The ``meta`` table; None for a database without tables.

    Raises
    ------
    StoreError
        As the module says.
    """
    try:
        tables = dict(db.execute("SELECT name, type FROM sqlite_master"))
        if not tables:
            return None
        meta = None
        if tables.get("meta") == "table":
            cols = [c[1] for c in db.execute("PRAGMA table_info(meta)")]
            if cols == ["key", "value"]:
                meta = dict(db.execute("SELECT key, value FROM meta"))
        if meta is None or not all(k in meta for k in META_KEYS):
            names = ", ".join(sorted(n for n in tables if not n.startswith("sqlite_"))) or "-"
            raise StoreNotAStore(f"store {path} is a SQLite database of another application "
                                 f"(tables: {names}), not an fvsafc result store: left "
                                 f"untouched; give another --store")
        if meta.get("schema_version") == str(SCHEMA_VERSION):
            check_meta(meta, path)
        check_schema(meta, path)
        _check_objects(db, path)
        problems = [r[0] for r in db.execute("PRAGMA integrity_check")]
        if problems == ["ok"] and tables.get("cases") == "table":
            check_rows(db, path, int(meta["n_loops"]), meta["fingerprint"])
    except sqlite3.DatabaseError as exc:
        raise database_error(path, exc) from None
    if problems != ["ok"]:
        lines = [line.strip() for text in problems for line in str(text).splitlines()
                 if line.strip() and not line.startswith("***")]
        more = f" and {len(lines) - 1} more problems" if len(lines) > 1 else ""
        raise StoreDamaged(f"store {path} is damaged: SQLite's integrity check reports "
                           f"{lines[0]!r}{more}; {RESTORE}")
    return meta


#: The objects a sweep creates in a store (SQLite's own, named ``sqlite_...``, aside).
STORE_OBJECTS = {("table", "meta"), ("table", "cases")}


def _check_objects(db: sqlite3.Connection, path: Path) -> None:
    """Refuse a trigger, a view, an index or a table that no sweep creates.

    A trigger runs inside the sweep's own transactions: one deleting or rewriting rows on
    insert lost or changed finished cases without any check seeing it.
    """
    for kind, name in db.execute("SELECT type, name FROM sqlite_master ORDER BY rowid"):
        if (kind, name) not in STORE_OBJECTS and not name.startswith("sqlite_"):
            raise StoreDamaged(f"store {path} is damaged: its schema holds {kind} {name!r}, "
                               f"which no sweep creates; {RESTORE}")


#: The declared types of the ``cases`` columns a sweep creates (the others: REAL).
DECLARED = {"key": "TEXT", "case_index": "INTEGER", "seed": "INTEGER", "params": "TEXT",
            "drawn": "TEXT", "status": "TEXT", "message": "TEXT", "fail_step": "INTEGER"}


def _check_declared(info: list[tuple], path: Path) -> None:
    """Refuse a ``cases`` column declared with another type, or a key that is not the primary
    key (``PRAGMA table_info`` rows): the store's exactly-once rests on ``INSERT OR IGNORE``
    into that key, and a table rebuilt without it passed every other check."""
    def shown(kind: str, pk: int) -> str:
        return f"{kind or 'no type'}{' PRIMARY KEY' if pk else ''}"

    for _, name, kind, _, _, pk in info:
        want = (DECLARED.get(name, "REAL"), int(name == "key"))
        if (kind.upper(), pk) != want:
            raise StoreDamaged(f"store {path} is damaged: its cases table declares column "
                               f"{name} {shown(kind, pk)}, not {shown(*want)} as schema "
                               f"{SCHEMA_VERSION} does; {RESTORE}")


def check_rows(db: sqlite3.Connection, path: Path, n_loops: int,
               fingerprint: str | None = None) -> None:
    """Refuse a ``cases`` table whose layout or rows no sweep of this schema writes.

    SQLite's integrity check sees damaged pages, not an edited table: a dropped column, a case
    stored twice, a number replaced by text or an unknown status. Two queries over the table
    (a few ms for 10,000 cases) find the first such row. With the store's ``fingerprint``,
    every row's grid values must also be a JSON object that, with its seed, gives the row's key
    (:func:`~fvsafc.experiments.config.case_key`), and its draws a JSON object: a summary
    groups the cases by those values, and an edited one had been read as another case's.

    Parameters
    ----------
    db : sqlite3.Connection
        A connection to the store.
    path : Path
        The store, for messages.
    n_loops : int
        Its loop count.
    fingerprint : str, optional
        The store's experiment fingerprint (its ``meta``): check the rows' keys too.

    Raises
    ------
    StoreDamaged
        Naming the first such case.
    """
    info = list(db.execute("PRAGMA table_info(cases)"))
    have = [c[1] for c in info]
    want = [*CASE_COLUMNS, *loop_columns(n_loops), "finished"]
    if have != want:
        missing = [c for c in want if c not in have]
        extra = [c for c in have if c not in want]
        raise StoreDamaged(f"store {path} is damaged: its cases table has other columns than "
                           f"schema {SCHEMA_VERSION} writes (missing {missing or '-'}, extra "
                           f"{extra or '-'}); {RESTORE}")
    _check_declared(info, path)
    twice = db.execute("SELECT case_index FROM cases GROUP BY case_index HAVING COUNT(*) > 1 "
                       "LIMIT 1").fetchone()
    if twice:
        raise StoreDamaged(f"store {path} is damaged: case {twice[0]} is stored more than once "
                           f"(under different keys); {RESTORE}")
    kinds = {"key": "('text')", "case_index": "('integer')", "seed": "('integer')",
             "params": "('text')", "drawn": "('text')", "status": "('text')",
             "message": "('text', 'null')", "fail_step": "('integer')",
             **{c: "('real', 'integer', 'null')" for c in (*loop_columns(n_loops), "finished")}}
    statuses = sorted({*STATUSES.values(), STATUS_INVALID})
    wrong = " OR ".join([f"typeof({c}) NOT IN {k}" for c, k in kinds.items()]
                        + ["case_index < 0", "seed < 0",
                           f"status NOT IN ({', '.join('?' * len(statuses))})"])
    row = db.execute(f"SELECT * FROM cases WHERE {wrong} LIMIT 1", statuses).fetchone()
    if row is None:
        if fingerprint is not None:
            _check_keys(db, path, fingerprint)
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
                       f"{RESTORE}")


def _check_keys(db: sqlite3.Connection, path: Path, fingerprint: str) -> None:
    """Refuse the first row whose grid values and seed do not give its key, or whose grid
    values or draws are not a JSON object."""
    from fvsafc.experiments.config import case_key

    rows = db.execute("SELECT case_index, seed, key, params, drawn FROM cases "
                      "ORDER BY case_index")
    for index, seed, key, *texts in rows:
        values = []
        for text in texts:
            try:
                values.append(json.loads(text))
            except ValueError:
                values.append(None)
        bad = [c for c, v in zip(("params", "drawn"), values) if not isinstance(v, dict)]
        if bad:
            reason = f"a {bad[0]} column that is not a JSON object"
        elif case_key(fingerprint, values[0], seed) != key:
            reason = (f"grid values {values[0]!r} that do not give its key {key!r} with its "
                      f"seed {seed}")
        else:
            continue
        raise StoreDamaged(f"store {path} is damaged: case {index!r} has {reason}; {RESTORE}")

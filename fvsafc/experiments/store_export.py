"""A sweep's result store as a table to take away: a pandas DataFrame, Parquet or CSV.

One row per stored case, in case order, with the store's columns (:mod:`fvsafc.experiments.store`)
and the case's grid assignment and random draws spread into columns ``param.<name>`` and
``drawn.<name>`` (JSON-encoded in the store). The store's ``meta`` table (experiment name,
fingerprint, schema version) goes with it: ``df.attrs["store"]``, the Parquet schema key
``fvsafc``, a ``# fvsafc:`` comment line of the CSV. The store stays the one file a sweep writes
to (SQLite, for the reasons its module gives); these are read-only copies.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from fvsafc.common.errors import ParameterError
from fvsafc.common.files import write_atomic
from fvsafc.experiments.store import open_read_only, read_rows

__all__ = ["EXPORT_FORMATS", "store_frame", "export_store", "writing_to"]

#: Suffixes :func:`export_store` writes.
EXPORT_FORMATS = (".parquet", ".csv")


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ParameterError("exporting a result store needs pandas, which is not installed "
                             "(pip install pandas, or pip install 'fvsafc[pandas]')") from None
    return pandas


def store_frame(store: str | os.PathLike):
    """The cases of a result store as a DataFrame.

    Parameters
    ----------
    store : str or path-like
        A result store (read-only; a running sweep may be writing it).

    Returns
    -------
    pandas.DataFrame
        One row per case in case order: the store's case columns without the JSON ``params``
        and ``drawn``, which become ``param.<name>`` and ``drawn.<name>`` columns (sorted by
        name), then the per-loop metric columns; ``df.attrs["store"]`` holds the store's meta.

    Raises
    ------
    StoreError
        For a file that is not a sound result store.
    ParameterError
        If pandas is not installed.
    """
    pd = _pandas()
    db, meta = open_read_only(store)
    try:
        rows = list(read_rows(db, store))
        table = [r[1] for r in db.execute("PRAGMA table_info(cases)")]
    finally:
        db.close()
    spread = []
    for row in rows:
        params, drawn = row.pop("params", {}) or {}, row.pop("drawn", {}) or {}
        out = {k: row[k] for k in ("key", "case_index", "seed") if k in row}
        out.update({f"param.{k}": _scalar(v) for k, v in sorted(params.items())})
        out.update({f"drawn.{k}": _scalar(v) for k, v in sorted(drawn.items())})
        out.update({k: v for k, v in row.items() if k not in out})
        spread.append(out)
    # No case yet: the columns all the same, so that a reader of the export finds its header.
    first = [c for c in ("key", "case_index", "seed") if c in table]
    empty = first + [c for c in table if c not in (*first, "params", "drawn")]
    df = pd.DataFrame(spread) if spread else pd.DataFrame(columns=empty)
    df.attrs["store"] = {k: meta[k] for k in sorted(meta)}
    return df


@contextmanager
def writing_to(path: str | os.PathLike) -> Iterator[None]:
    """Name ``path`` in an OSError raised without a file name while writing it.

    A write that fails midway (a full disk: ``No space left on device``, raised by the file
    object or by the figure's image writer) names no file, so the command line could not
    report it in one line and showed its traceback.

    Parameters
    ----------
    path : str or path-like
        The destination (a file, or the folder of a summary).

    Yields
    ------
    None

    Raises
    ------
    OSError
        The one raised, with ``path`` as its file name where it had none.
    """
    try:
        yield
    except OSError as exc:
        if exc.filename is not None or exc.errno is None:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), os.fspath(path)) from None


def _scalar(value):
    # A drawn vector (an initial state) stays one cell: its JSON text.
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def export_store(store: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Write the cases of a result store to ``path``, the format by its suffix.

    Parameters
    ----------
    store : str or path-like
        The result store.
    path : str or path-like
        ``.parquet`` (needs pyarrow) or ``.csv``; written atomically, its folder must exist.

    Returns
    -------
    Path
        The destination.

    Raises
    ------
    ParameterError
        For another suffix, a missing pandas or (for Parquet) pyarrow, or a store that is not
        sound (:class:`~fvsafc.experiments.store.StoreError`).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in EXPORT_FORMATS:
        raise ParameterError(f"cannot export a store as {path.name!r}: the suffix must be one "
                             f"of {', '.join(EXPORT_FORMATS)}, got {suffix or 'none'!r}")
    df = store_frame(store)
    meta_json = json.dumps(df.attrs["store"], sort_keys=True)
    if suffix == ".csv":
        def write(fh):
            fh.write(f"# fvsafc: {meta_json}\n")
            df.to_csv(fh, index=False, lineterminator="\n")
        with writing_to(path):
            return write_atomic(path, write)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ParameterError(f"cannot export {path.name!r}: .parquet needs pyarrow, which is "
                             "not installed (pip install pyarrow), or use .csv") from None
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           b"fvsafc": meta_json.encode()})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    with writing_to(path):
        return write_atomic(path, lambda fh: fh.write(buf.getvalue()), binary=True)

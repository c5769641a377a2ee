"""Atomic file writing: a reader never sees a half-written file, a crash leaves the old one.

Every output file of the suite (reports, ledgers, caches, figures, stores' side files) is written
through a temporary file in the destination folder and :func:`os.replace`, which is atomic on
POSIX and Windows when source and destination share a file system.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from fvsafc.common.jsonsafe import json_safe

__all__ = ["write_atomic", "write_text_atomic", "write_json_atomic", "save_figure_atomic"]


def write_atomic(path: str | os.PathLike, write: Callable[[IO], Any], *, binary: bool = False,
                 parents: bool = False) -> Path:
    """Call ``write(fh)`` on a temporary file beside ``path``, then rename it onto ``path``.

    Parameters
    ----------
    path : str or path-like
        Destination.
    write : callable
        Receives the open temporary file and writes the content.
    binary : bool
        Open the temporary file in binary mode.
    parents : bool
        Create the destination's folder if missing; by default a missing folder is an
        error (``FileNotFoundError``), so that a mistyped path is not silently created.

    Returns
    -------
    Path
        The destination path.
    """
    path = Path(path)
    if parents:
        path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        # Name the destination, not the temporary file beside it that could not be made, as
        # the error's filename: the command line reports it in one line without a traceback.
        raise type(exc)(exc.errno, exc.strerror, str(path)) from None
    try:
        with os.fdopen(fd, "wb" if binary else "w", encoding=None if binary else "utf-8") as fh:
            write(fh)
        # mkstemp creates the file 0600; a written file gets the mode open() would give it,
        # so that a report served or shared from its folder stays readable.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    """The process's umask, read without changing it where the system tells it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)   # elsewhere: the only portable query sets it, so set it back
    os.umask(mask)
    return mask


def write_text_atomic(path: str | os.PathLike, text: str, *, parents: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        Destination.
    text : str
        Content (UTF-8).
    parents : bool
        Create the destination's folder if missing.

    Returns
    -------
    Path
        The destination path.
    """
    return write_atomic(path, lambda fh: fh.write(text), parents=parents)


def write_json_atomic(path: str | os.PathLike, data: Any, *, indent: int | None = 2,
                      sort_keys: bool = True, parents: bool = False) -> Path:
    """Write ``data`` as JSON to ``path`` atomically, non-finite floats as ``null``.

    Parameters
    ----------
    path : str or path-like
        Destination.
    data : object
        Anything :func:`fvsafc.common.jsonsafe.json_safe` maps to JSON types.
    indent : int or None
        Passed to :func:`json.dumps`.
    sort_keys : bool
        Passed to :func:`json.dumps`.
    parents : bool
        Create the destination's folder if missing.

    Returns
    -------
    Path
        The destination path.
    """
    text = json.dumps(json_safe(data), indent=indent, sort_keys=sort_keys)
    return write_text_atomic(path, text + "\n", parents=parents)


def save_figure_atomic(fig, path: str | os.PathLike, *, parents: bool = False, **savefig_kw
                       ) -> Path:
    """Save a matplotlib figure to ``path`` atomically; the format follows the suffix.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (left open: the caller decides when to close it).
    path : str or path-like
        Destination; ``.png``, ``.svg``, ``.pdf`` ...
    parents : bool
        Create the destination's folder if missing.
    **savefig_kw
        Passed to :meth:`matplotlib.figure.Figure.savefig` (``dpi``, ``bbox_inches`` ...).

    Returns
    -------
    Path
        The destination path.
    """
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    return write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, **savefig_kw),
                        binary=True, parents=parents)

"""Atomic file writing: a reader never sees a half-written file, a crash leaves the old one.

Every output file of the suite (reports, ledgers, caches, figures, stores' side files) is written
through a temporary file in the destination folder and :func:`os.replace`, which is atomic on
POSIX and Windows when source and destination share a file system.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from glob import escape as glob_escape
from pathlib import Path
from typing import IO, Any

from fvsafc.common.jsonsafe import json_safe

__all__ = ["write_atomic", "write_text_atomic", "write_json_atomic", "save_figure_atomic",
           "staged_folder", "MANIFEST"]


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

    Raises
    ------
    FileExistsError
        If ``path`` is a device, a pipe or a socket: the rename would replace it.
    """
    path = Path(path)
    if path.exists() and not path.is_file() and not path.is_dir():
        # os.replace would put a regular file in place of the device or the pipe (/dev/null).
        raise FileExistsError(errno.EEXIST, "not a regular file (a device, a pipe or a "
                              "socket), which an atomic write would replace", str(path))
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


#: File in a folder written by :func:`staged_folder`: the files its last publication wrote.
MANIFEST = ".fvsafc-files"


@contextmanager
def staged_folder(out: str | os.PathLike, manifest: str = MANIFEST) -> Iterator[Path]:
    """Build a folder's files in a hidden stage inside it, then publish them all at once.

    An interrupted or failed build leaves ``out`` as it was: the stage is removed and nothing
    of the new build is published; a folder the call created (``out`` and any missing parent)
    is removed again. On success every file of the stage is renamed onto its
    place in ``out`` (Ctrl-C and SIGTERM are held back meanwhile), and the files the previous
    publication listed in :data:`MANIFEST` that this one did not write are removed, so that a
    report of another plant or with other figures leaves none of the old ones behind. Files
    ``out`` holds that no publication wrote are never touched.

    Parameters
    ----------
    out : str or path-like
        The folder (created with its parents if missing).
    manifest : str
        The name of the manifest in ``out`` (default :data:`MANIFEST`): publications of
        different kinds into one folder (a report, a sweep summary) keep their own lists and
        never remove each other's files.

    Yields
    ------
    Path
        The stage, an empty folder inside ``out`` on the same file system: write there.
    """
    out = Path(out)
    # The folders this call creates: a failed first build removes them again (when still
    # empty) instead of leaving an empty output folder that looks like a result.
    created = [d for d in (out, *out.parents) if not d.exists()]
    out.mkdir(parents=True, exist_ok=True)
    _remove_dead_stages(out)
    stage = Path(tempfile.mkdtemp(dir=out, prefix=f"{_stage_prefix()}{os.getpid()}-"))
    published = False
    try:
        yield stage
        written = sorted(p.relative_to(stage).as_posix() for p in stage.rglob("*")
                         if p.is_file())
        with _interrupts_held():
            old = out / manifest
            before = set(old.read_text(encoding="utf-8").split("\n")) if old.is_file() else set()
            for name in written:
                (out / name).parent.mkdir(parents=True, exist_ok=True)
                os.replace(stage / name, out / name)
            for name in sorted(before - set(written) - {""}):
                stale = out / name
                # Only plain relative names a publication wrote, never outside the folder.
                if ".." not in Path(name).parts and stale.is_file():
                    stale.unlink()
            write_text_atomic(old, "".join(f"{name}\n" for name in written))
        published = True
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if not published:
            for folder in created:   # deepest first
                try:
                    folder.rmdir()
                except OSError:   # not empty (another writer), or already gone
                    break


def _stage_prefix() -> str:
    # The host in the name: a folder shared between machines holds stages of processes this
    # one cannot see.
    return f".stage-{os.uname().nodename}-"


def _remove_dead_stages(out: Path) -> None:
    """Remove the stages in ``out`` of processes of this host that no longer run.

    A build killed outright (SIGKILL, a lost machine) cannot remove its stage: without this,
    every such build left a ``.stage-...`` folder in the output folder for good.
    """
    prefix = _stage_prefix()
    for stage in out.glob(f"{glob_escape(prefix)}*"):
        pid = stage.name[len(prefix):].split("-", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(stage, ignore_errors=True)
        except OSError:   # alive, another user's
            continue


@contextmanager
def _interrupts_held() -> Iterator[None]:
    """SIGINT and SIGTERM held back in the block (main thread, POSIX), delivered when it ends."""
    block = getattr(signal, "pthread_sigmask", None)
    if block is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    block(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        block(signal.SIG_UNBLOCK, held)

"""Progress of long work on stderr, one library for every layer (tqdm).

Two shapes: :func:`bar` for counted work (sweep cases, tuning grid points, falsification
generations: rate and ETA) and :func:`activity` for one long step of unknown length (the first
compile of a plant, a report stage), which shows the elapsed time while it runs. Both are
silent when stderr is not a terminal (a pipe, a CI log, a test) and while :func:`quiet` is in
force (``--json`` commands: one JSON object and nothing else). Outside :func:`quiet`,
``FVSAFC_PROGRESS=1`` forces them on and ``FVSAFC_PROGRESS=0`` off.

Why tqdm and not rich: tqdm is one pure-Python package without dependencies of its own, and
its counted bar already gives rate and ETA; rich would bring pygments and markdown-it-py into
every install for the same two lines.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["enabled", "quiet", "bar", "activity"]

#: Refresh period (s) of :func:`activity`'s elapsed time.
_TICK_S = 0.5
_quiet_depth = 0


def enabled() -> bool:
    """Whether progress is shown now.

    Returns
    -------
    bool
        False under :func:`quiet`; else ``FVSAFC_PROGRESS`` if set to 0 or 1; else whether
        stderr is a terminal.
    """
    if _quiet_depth:
        return False
    forced = os.environ.get("FVSAFC_PROGRESS", "").strip()
    if forced in ("0", "1"):
        return forced == "1"
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())


@contextmanager
def quiet(on: bool = True) -> Iterator[None]:
    """No progress inside the block (when ``on``).

    Parameters
    ----------
    on : bool
        False makes the block a no-op (``with quiet(args.json):``).

    Yields
    ------
    None
    """
    global _quiet_depth
    _quiet_depth += int(bool(on))
    try:
        yield
    finally:
        _quiet_depth -= int(bool(on))


class _Silent:
    """What :func:`bar` yields when progress is off: the same methods, doing nothing."""

    n = 0

    def update(self, n: int = 1) -> None:
        self.n += n

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        pass

    def set_description_str(self, text: str, refresh: bool = True) -> None:
        pass


@contextmanager
def bar(total: int | None, desc: str, *, unit: str = "it", initial: int = 0) -> Iterator[object]:
    """A counted progress bar: done/total, rate (``unit``/s) and ETA.

    Parameters
    ----------
    total : int or None
        Number of steps (None: count without a total).
    desc : str
        What is counted, shown on the left.
    unit : str
        Unit of the steps (``case``, ``point``, ``generation``).
    initial : int
        Steps done before (a resumed sweep's stored cases): shown in the count, left out of
        the rate and the ETA.

    Yields
    ------
    tqdm.tqdm or a silent stand-in
        Call ``update(n)`` as steps finish; ``set_postfix_str`` for a short note.
    """
    if not enabled():
        yield _Silent()
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True,
              leave=False, mininterval=0.2, initial=initial) as b:
        yield b


@contextmanager
def activity(desc: str) -> Iterator[None]:
    """One long step of unknown length: ``desc`` and the elapsed time, refreshed while it runs.

    Parameters
    ----------
    desc : str
        What is being done (``compiling the closed loop of example1``).

    Yields
    ------
    None
    """
    if not enabled():
        yield
        return
    from tqdm import tqdm

    done = threading.Event()
    with tqdm(total=None, desc=desc, file=sys.stderr, leave=False,
              bar_format="{desc} ... {elapsed}") as b:
        def tick() -> None:
            while not done.wait(_TICK_S):
                b.refresh()
        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join()

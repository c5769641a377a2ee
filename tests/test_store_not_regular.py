"""A result store path that is a pipe is refused at once: the check of the file's header opened
it for reading and waited for a writer that never came (``ResultStore``, ``summarize`` and
``fvsafc sweep --limit 0 --summary`` hung)."""

from __future__ import annotations

import os
import threading

import pytest

from fvsafc.experiments.store import ResultStore
from fvsafc.experiments.store_checks import StoreNotAStore
from fvsafc.experiments.sweep import summarize

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX pipes")


def _within(seconds: float, call) -> BaseException | None:
    """What ``call()`` raised, failing if it has not returned within ``seconds``."""
    outcome: list[BaseException | None] = []

    def target():
        try:
            call()
            outcome.append(None)
        except BaseException as exc:   # handed to the test
            outcome.append(exc)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert outcome, f"still waiting after {seconds} s"
    return outcome[0]


@pytest.mark.parametrize("use", [lambda p: ResultStore(p, "fp", 1),
                                 lambda p: ResultStore(p, "fp", 1, read_only=True),
                                 lambda p: summarize(p)], ids=["write", "read", "summarize"])
def test_a_pipe_is_no_store(tmp_path, use):
    pipe = tmp_path / "s.sqlite"
    os.mkfifo(pipe)
    exc = _within(10.0, lambda: use(pipe))
    assert isinstance(exc, StoreNotAStore), exc
    assert str(exc) == (f"store {pipe} is not a regular file (a device, a pipe or a socket), "
                        "so not a result store: left untouched; give another --store")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.sqlite"]

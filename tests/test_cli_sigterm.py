"""SIGTERM ends a command as Ctrl-C does: the cleanups run (a report's stage folder, the
temporary file of a write, the store's open transaction) and one line says so, exit status 143.
By default it ended the process at once: ``fvsafc report FILE --out DIR`` killed with SIGTERM
left ``DIR/.stage-*`` behind, with no message."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fvsafc.cli import main
from fvsafc.common.files import staged_folder

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGTERM") or os.name != "posix",
                                reason="POSIX signals")


def _terminate_inside(monkeypatch, body):
    from fvsafc.cli import cache

    def run(args):
        body()
        raise AssertionError("SIGTERM was not raised")

    monkeypatch.setattr(cache, "run", run)


def _sigterm_self() -> None:
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5)        # the handler raises before this returns


def test_sigterm_cleans_up_and_says_so(monkeypatch, capsys, tmp_path):
    out = tmp_path / "out"

    def body():
        with staged_folder(out) as stage:
            (stage / "half.md").write_text("half a report")
            _sigterm_self()

    def fallback(signum, frame):
        # Where main leaves SIGTERM alone, this runs instead of ending the test process.
        raise RuntimeError("SIGTERM not handled by the command line")

    _terminate_inside(monkeypatch, body)
    before = signal.signal(signal.SIGTERM, fallback)
    try:
        assert main(["cache", "info"]) == 143
        assert signal.getsignal(signal.SIGTERM) is fallback      # the handler is restored
    finally:
        signal.signal(signal.SIGTERM, before)
    assert capsys.readouterr().err == "fvsafc cache: terminated\n"
    assert not out.exists()     # no .stage-* left, nor the folder this build created


def test_a_terminated_command_process_exits_143(tmp_path):
    # The whole process: the handler is in place from the start of the command.
    code = ("import os, signal, time\n"
            "from fvsafc.cli import cache, main\n"
            "def run(args):\n"
            "    os.kill(os.getpid(), signal.SIGTERM)\n"
            "    time.sleep(5)\n"
            "cache.run = run\n"
            "raise SystemExit(main(['cache', 'info']))\n")
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(root), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, env=env, cwd=tmp_path)
    assert proc.returncode == 143 and proc.stderr == "fvsafc cache: terminated\n", proc

"""A command whose stdout takes no more (``> /dev/full``, a full disk) says so in one line.

The write error names no file, so it escaped :func:`fvsafc.cli.main` as a traceback.
"""

from __future__ import annotations

import errno
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fvsafc.cli import main

ROOT = Path(__file__).resolve().parents[1]


class _Full(io.StringIO):
    def write(self, text: str) -> int:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("argv", [["show", "example1"],
                                  ["bound", "--k1", "170", "--k2", "60", "--omega1", "1.1",
                                   "--omega2", "0.3", "--s0", "2"]])
def test_a_full_stdout_is_one_line(monkeypatch, capsys, argv):
    monkeypatch.setattr(sys, "stdout", _Full())
    monkeypatch.setattr("fvsafc.cli._silence_stdout", lambda: None, raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == (f"fvsafc {argv[0]}: error: cannot write the standard output: "
                   f"{os.strerror(errno.ENOSPC)}\n")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_dev_full_gives_no_traceback():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "fvsafc", "show", "example1"],
                              stdout=full, stderr=subprocess.PIPE, env=env, timeout=300)
    err = proc.stderr.decode()
    assert proc.returncode == 2, err
    assert err.strip().splitlines() == [
        "fvsafc show: error: cannot write the standard output: No space left on device"], err


@pytest.mark.parametrize("argv, prog", [(["--version"], "fvsafc"), (["--help"], "fvsafc"),
                                        (["falsify", "--help"], "fvsafc falsify")])
def test_help_and_version_into_a_full_stdout_exit_2(monkeypatch, capsys, argv, prog):
    # argparse dropped the write error: they exited 0 with nothing written.
    monkeypatch.setattr(sys, "stdout", _Full())
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert capsys.readouterr().err == (f"{prog}: error: cannot write the standard output: "
                                       f"{os.strerror(errno.ENOSPC)}\n")

"""An output path that exists but is no regular file (a pipe, a device such as /dev/null) is
refused, before the work, by name: the atomic write renames a new file onto the path, which put
a regular file in place of the pipe or the device (``fvsafc show example1 --save /dev/full
--force`` as root replaced /dev/full and said "wrote /dev/full")."""

from __future__ import annotations

import os
import stat

import pytest

from fvsafc.cli import main
from fvsafc.common.files import write_text_atomic

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX pipes")

EXPERIMENT = """\
[experiment]
name = "tiny"

[plant]
example = "example1"

[simulation]
t_final = 0.01

[sweep]
seeds = 2
"""


def _call(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1


def _is_pipe(path) -> bool:
    return stat.S_ISFIFO(os.lstat(path).st_mode)


@pytest.mark.parametrize("argv, option", [
    (["show", "example1", "--force", "--save", "{pipe}"], "--save"),
    (["simulate", "example1", "--t-final", "0.01", "--save", "{pipe}"], "--save"),
    (["sweep", "{exp}", "--limit", "0", "--export", "{pipe}"], "--export"),
    (["sweep", "{exp}", "--limit", "0", "--store", "{pipe}"], "--store"),
])
def test_a_pipe_as_output_is_refused_and_kept(tmp_path, capsys, argv, option):
    pipe = tmp_path / "out.csv"
    os.mkfifo(pipe)
    exp = tmp_path / "tiny.toml"
    exp.write_text(EXPERIMENT)
    argv = [a.format(pipe=pipe, exp=exp) for a in argv]
    assert _call(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{option} '{pipe}': is not a regular file" in err, err
    assert _is_pipe(pipe)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "tiny.toml"]


def test_the_atomic_write_refuses_a_pipe(tmp_path):
    pipe = tmp_path / "p.txt"
    os.mkfifo(pipe)
    with pytest.raises(FileExistsError, match="not a regular file") as info:
        write_text_atomic(pipe, "text")
    assert info.value.filename == str(pipe)
    assert _is_pipe(pipe)
    assert [p.name for p in tmp_path.iterdir()] == ["p.txt"]
    # A regular file and a new one are written as before.
    assert write_text_atomic(tmp_path / "new.txt", "a").read_text() == "a"
    assert write_text_atomic(tmp_path / "new.txt", "b").read_text() == "b"

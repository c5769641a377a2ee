"""``fvsafc export c FILE`` reads the experiment file once: given as a pipe (``<(...)``, which
``input_file`` takes as a readable stream), the file was read a second time to build the
deployment, found empty, and refused with "plant: missing"."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fvsafc.cli import main

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not Path("/dev/fd").is_dir(), reason="needs /dev/fd")


def test_an_experiment_file_given_as_a_pipe_is_exported(tmp_path, capsys):
    text = (ROOT / "analysis" / "plants" / "pendulum.toml").read_bytes()
    read, write = os.pipe()
    try:
        os.write(write, text)
        os.close(write)
        code = main(["export", "c", f"/dev/fd/{read}", "--out", str(tmp_path / "c")])
    finally:
        os.close(read)
    out, err = capsys.readouterr()
    assert code == 0, err
    assert out.startswith("pendulum: fvsafc (eps oracle), first case: wrote "), out
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["fvsafc_controller.c",
                                                                  "fvsafc_controller.h"]

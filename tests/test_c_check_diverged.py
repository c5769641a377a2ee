"""``export c --check`` on a run that diverges says when and where: the check compared the C
with the simulator over the steps before the divergence and printed "passed" over "0.5 s (17
steps ...)" without a word of it (the status was in the JSON only); now a note names the time,
the loop and the state, in the table and, under ``--json``, on stderr and as
``check.message``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fvsafc.cli import main
from fvsafc.deploy.c_build import compiler

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on the PATH")

ROOT = Path(__file__).resolve().parents[1]
NOTE = ("the simulator's run stopped before 0.05 s (diverged: simulation diverged at t = 0.0170 "
        "s: loop 1, state x1dot (x[1]) = ")


@pytest.fixture(scope="module")
def unstable(tmp_path_factory) -> Path:
    """The pendulum with a damping of -1000: x1dot leaves 1e6 within 17 ms."""
    text = (ROOT / "analysis" / "plants" / "pendulum.toml").read_text()
    path = tmp_path_factory.mktemp("diverged") / "unstable.toml"
    path.write_text(text.replace("damp = 0.2", "damp = -1000.0"))
    return path


def test_the_table_says_where_the_run_diverged(unstable, tmp_path, capsys):
    argv = ["export", "c", str(unstable), "--out", str(tmp_path), "--check", "--t-final", "0.05"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    note = next(line for line in out.splitlines() if line.startswith("note: the simulator"))
    assert note.startswith(f"note: {NOTE}"), note
    assert note.endswith("; the check compares the 17 steps it ran"), note


def test_the_json_says_where_the_run_diverged(unstable, tmp_path, capsys):
    argv = ["export", "c", str(unstable), "--out", str(tmp_path), "--check", "--t-final", "0.05",
            "--json"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    check = json.loads(out)["check"]
    assert check["status"] == "diverged" and check["steps"] == 17
    assert check["message"].startswith("simulation diverged at t = 0.0170 s: loop 1, state x1dot")
    assert err.startswith(f"fvsafc export: check: {NOTE}") and err.count("\n") == 1, err

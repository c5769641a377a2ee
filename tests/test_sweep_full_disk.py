"""A summary or an export that a full disk cuts short is one line naming the option and the
path, not a traceback: the write error of a file object or of the figures' image writer names
no file, which the command line needs to report it."""

from __future__ import annotations

import errno

import pytest
from conftest import tiny_sweep  # noqa: E402

from fvsafc.cli import main
from fvsafc.experiments import store_export, sweep
from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.sweep import run_sweep

TINY = tiny_sweep()


def _full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.fixture
def swept(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    store = tmp_path / "tiny.sqlite"
    assert run_sweep(load_experiment(tmp_path / "tiny.toml"), store=store).cases_done == 2
    return tmp_path


@pytest.mark.parametrize("option, target, module, name", [
    ("--export", "cases.csv", store_export, "write_atomic"),
    ("--export", "cases.parquet", store_export, "write_atomic"),
    ("--summary", "summary", sweep, "write_text_atomic"),
], ids=["csv", "parquet", "summary"])
def test_a_full_disk_is_one_line_naming_the_option(swept, monkeypatch, capsys, option, target,
                                                   module, name):
    if target.endswith(".parquet"):
        pytest.importorskip("pyarrow")
    monkeypatch.setattr(module, name, _full)
    out = str(swept / target)
    code = main(["sweep", str(swept / "tiny.toml"), "--limit", "0", option, out])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (f"fvsafc sweep: error: cannot access {option} {out!r}: No space left on "
                   f"device\n")
    assert not (swept / target).exists()

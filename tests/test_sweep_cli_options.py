"""``fvsafc sweep`` refuses, in one line and before any case runs, options it could not honour:
an ``--export`` name without the suffix the export reads (``.csv`` alone is a dot file)."""

from __future__ import annotations

import pytest

from fvsafc.cli import main

TINY = '''
[experiment]
name = "tiny"
[plant]
example = "example1"
[simulation]
t_final = 0.1
[sweep]
seeds = 2
'''


@pytest.fixture
def exp(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.mark.parametrize("name, got", [(".csv", "none"), ("cases.csv.txt", ".txt"),
                                       (".parquet", "none")])
def test_an_export_without_its_suffix_is_refused_before_the_sweep(exp, tmp_path, capsys,
                                                                   name, got):
    target = str(tmp_path / name)
    store = tmp_path / "tiny.sqlite"
    assert main(["sweep", str(exp), "--export", target]) == 2
    assert capsys.readouterr().err == (f"fvsafc sweep: error: --export {target!r}: the suffix "
                                       f"must be .parquet or .csv, got {got!r}\n")
    assert not store.exists()   # refused before the sweep ran a case

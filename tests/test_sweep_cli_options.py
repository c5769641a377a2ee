"""``fvsafc sweep`` refuses, in one line and before any case runs, options it could not honour:
an ``--export`` name without the suffix the export reads (``.csv`` alone is a dot file),
``--workers`` with ``--scheduler`` (whose cluster threads run the chunks), a scheduler port out
of range, an inproc scheduler (reachable only in its own process) and a transport dask cannot
load (one line, not its traceback)."""

from __future__ import annotations

import pytest
from conftest import tiny_sweep  # noqa: E402

from fvsafc.cli import main

TINY = tiny_sweep()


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


def test_workers_with_a_scheduler_is_refused_not_ignored(exp, tmp_path, capsys):
    # The count was ignored without a word: the cluster's threads run the chunks.
    assert main(["sweep", str(exp), "--workers", "3", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert capsys.readouterr().err == (
        "fvsafc sweep: error: --workers 3 sets the threads of the embedded local pool, which "
        "--scheduler replaces (a cluster runs on its workers' threads): give one of the two\n")
    assert not (tmp_path / "tiny.sqlite").exists()


@pytest.mark.parametrize("port", ["0", "99999"])
def test_a_scheduler_port_out_of_range_is_named(exp, capsys, port):
    # Port 99999 was reported as "cannot connect: Connection refused".
    address = f"tcp://127.0.0.1:{port}"
    assert main(["sweep", str(exp), "--limit", "0", "--scheduler", address]) == 2
    assert capsys.readouterr().err == (f"fvsafc sweep: error: --scheduler {address!r}: port "
                                       f"{int(port)} is not in 1..65535\n")


def test_an_inproc_scheduler_is_named_unreachable(exp, capsys):
    # dask's parser had answered "not enough values to unpack (expected 3, got 1)".
    assert main(["sweep", str(exp), "--limit", "0", "--scheduler", "inproc://x"]) == 2
    assert capsys.readouterr().err == (
        "fvsafc sweep: error: --scheduler 'inproc://x': an inproc address is reachable only "
        "inside the process that made it: give tcp://HOST:PORT\n")


def test_a_transport_dask_cannot_load_is_one_line(exp, capsys, monkeypatch):
    # ucx:// without its package: distributed raised a TypeError, shown with its traceback.
    distributed = pytest.importorskip("distributed")

    def client(*args, **kwargs):
        raise TypeError("Can't instantiate abstract class UCXConnector with abstract method "
                        "connect")

    monkeypatch.setattr(distributed, "Client", client)
    assert main(["sweep", str(exp), "--limit", "0", "--scheduler", "ucx://127.0.0.1:1"]) == 2
    assert capsys.readouterr().err == (
        "fvsafc sweep: error: --scheduler 'ucx://127.0.0.1:1': cannot connect: dask.distributed "
        "failed to use this address (TypeError: Can't instantiate abstract class UCXConnector "
        "with abstract method connect)\n")

"""A store SQLite cannot create in a folder the checks took for writable (/proc for root) is
refused in one line that names the store and what to change (--store)."""

from __future__ import annotations

import sqlite3

import pytest

from fvsafc.experiments import store as store_module
from fvsafc.experiments.store import ResultStore, StoreError


def test_a_store_sqlite_cannot_open_names_the_option(tmp_path, monkeypatch):
    def connect(*args, **kwargs):
        raise sqlite3.OperationalError("unable to open database file")

    monkeypatch.setattr(store_module.sqlite3, "connect", connect)
    path = tmp_path / "x.sqlite"
    with pytest.raises(StoreError) as info:
        ResultStore(path, "fp", 1, "tiny")
    assert str(info.value) == (f"store {path} cannot be created: unable to open database file: "
                               "give another --store")

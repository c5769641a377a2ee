"""A store that records no set of cases (written before stores did, or its ``meta`` entry
removed) is refused for a file that lists fewer cases than it holds: the set check passed it,
and the summary and export of a file with a smaller grid held the cases it no longer lists."""

from __future__ import annotations

import sqlite3

import pytest
from conftest import tiny_sweep  # noqa: E402

from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.store import StoreMismatch
from fvsafc.experiments.sweep import run_sweep


@pytest.fixture
def unrecorded(tmp_path):
    """A finished store of a grid of two values whose ``cases`` meta entry is removed."""
    (tmp_path / "tiny.toml").write_text(tiny_sweep("[150.0, 190.0]"))
    store = tmp_path / "tiny.sqlite"
    assert run_sweep(load_experiment(tmp_path / "tiny.toml"), store=store).cases_done == 4
    db = sqlite3.connect(store)
    db.execute("DELETE FROM meta WHERE key = 'cases'")
    db.commit()
    db.close()
    return tmp_path, store


def test_a_smaller_grid_is_refused_naming_the_cases_it_does_not_list(unrecorded):
    root, store = unrecorded
    (root / "small.toml").write_text(tiny_sweep("[150.0]"))
    small = load_experiment(root / "small.toml")
    for limit in (None, 0):
        with pytest.raises(StoreMismatch, match=r"tiny.sqlite holds 4 cases, 2 of them not "
                                                r"among this file's 2 \(it records no set"):
            run_sweep(small, store=store, limit=limit)


def test_the_file_it_was_written_by_still_reads_it(unrecorded):
    root, store = unrecorded
    report = run_sweep(load_experiment(root / "tiny.toml"), store=store)
    assert (report.cases_done, report.cases_run_now) == (4, 0)

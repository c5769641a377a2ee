"""Runs at their edges: a run that failed at its first sample (no rows) reads back in every
format and its reaching report says why there is none; a file that no run wrote is named as
such, not by a JSON or index error."""

from __future__ import annotations

import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.simulation.export import SAVE_FORMATS, load_saved


@pytest.fixture
def make_run(synthetic_run):
    return lambda n: synthetic_run(n, status="diverged", message="diverged at t = 0")


@pytest.mark.parametrize("n", [0, 1, 3])
@pytest.mark.parametrize("suffix", [s for s in SAVE_FORMATS if s != ".parquet"])
def test_a_run_of_any_length_reads_back_exactly(tmp_path, suffix, n, make_run):
    run = make_run(n)
    cols, units, meta = load_saved(run.save(tmp_path / f"run{suffix}"))
    assert len(cols["time"]) == n and meta["status"] == "diverged" and units["x1"] == "m"
    assert np.array_equal(cols["u2"], run.u[:, 1]) and np.array_equal(cols["x2dot"], run.x[:, 3])


def test_a_run_without_samples_reads_back_from_parquet(tmp_path, make_run):
    pytest.importorskip("pyarrow")
    cols, _, _ = load_saved(make_run(0).save(tmp_path / "run.parquet"))
    assert len(cols["time"]) == 0 and len(cols["u1"]) == 0


@pytest.mark.parametrize("name, write", [
    ("plain.csv", lambda p: p.write_text("a,b\n1,2\n")),
    ("badmeta.csv", lambda p: p.write_text("# fvsafc: {not json\n")),
    ("other.npz", lambda p: np.savez(p, a=np.zeros(2))),
    ("other.mat", lambda p: __import__("scipy.io").io.savemat(p, {"a": np.zeros(2)})),
])
def test_a_file_no_run_wrote_is_named(tmp_path, name, write):
    write(tmp_path / name)
    with pytest.raises(ParameterError, match=rf"'{name}' is not a run saved by fvsafc"):
        load_saved(tmp_path / name)


def test_the_reaching_report_of_a_run_without_samples_says_so(make_run):
    with pytest.raises(ParameterError, match="the run holds no samples, so it has no reaching "
                                             "phase .diverged: diverged at t = 0."):
        make_run(0).reaching()

"""Runs and sweep stores as files and ecosystem objects (fvsafc.simulation.export,
fvsafc.experiments.store_export): layout, labels, units, metadata, exact round trips."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.examples.paper import EXAMPLE2_GAINS, get_example
from fvsafc.simulation.export import SAVE_FORMATS, load_saved, signal_table
from fvsafc.simulation.simulator import simulate


@pytest.fixture(scope="module")
def run():
    plant, ctrls = get_example("example2")
    return simulate(plant, ctrls, 0.3, seed=3, throw=True)


def test_timeresponse_has_python_controls_layout_and_labels(run):
    tr = run.to_timeresponse()
    n = run.t.size
    assert tr.states.shape == (4, n) and tr.inputs.shape == (2, n)
    assert tr.state_labels == ["x1", "x1dot", "x2", "x2dot"]
    assert tr.input_labels == ["u1", "u2"]
    # Row j is signal j over time: the transpose of SimResult's (n, n_loops) arrays.
    np.testing.assert_array_equal(tr.states[1], run.x[:, 1])
    np.testing.assert_array_equal(tr.states[2], run.x[:, 2])
    np.testing.assert_array_equal(tr.inputs[1], run.u[:, 1])
    out = dict(zip(tr.output_labels, tr.outputs))
    np.testing.assert_array_equal(out["x2"], run.x[:, 2])
    np.testing.assert_array_equal(out["e1dot"], run.edot[:, 0])
    np.testing.assert_array_equal(out["s2"], run.s[:, 1])
    np.testing.assert_array_equal(out["vnorm1"], run.v_norm[:, 0])
    assert tr.units["u1"] == "rad/s^2" and tr.units["x1dot"] == "rad/s"
    assert tr.metadata["seed"] == 3


def test_to_pandas_is_indexed_by_time_with_units_and_metadata(run):
    df = run.to_pandas()
    assert df.index.name == "time" and len(df) == run.t.size
    np.testing.assert_array_equal(df.index.to_numpy(), run.t)
    np.testing.assert_array_equal(df["fhat2"].to_numpy(), run.fhat[:, 1])
    np.testing.assert_array_equal(df["xd1"].to_numpy(), run.xd[:, 0])
    assert df.attrs["units"]["e2"] == "rad" and df.attrs["units"]["time"] == "s"
    assert df.attrs["metadata"]["plant"] == run.plant


def test_metadata_carries_the_gains_that_ran(run):
    from fvsafc.simulation.export import run_metadata

    cols, units = signal_table(run)

    meta = run_metadata(run)
    assert meta["controllers"] == ["fvsafc", "fvsafc"] and meta["dt"] == run.dt
    for loop, g in enumerate(EXAMPLE2_GAINS):
        flat = g.as_dict()
        gains = meta["gains"][loop]
        assert gains["reaching_params"] == [flat["k1"], flat["k2"], flat["omega1"],
                                            flat["omega2"]]
        assert gains["info"]["params"]["sigma1"] == flat["sigma1"]
    assert {"python", "fvsafc", "numpy", "control"} <= set(meta["versions"])
    assert list(cols) == list(units)


def test_metadata_names_the_seed_the_weights_were_drawn_from(run, tmp_path):
    from fvsafc.simulation.export import run_metadata

    # Without weights_seed the weights come from seed 3; with it from 8; given, from none.
    assert run.weights_seed == 3 and run_metadata(run)["weights_seed"] == 3
    plant, ctrls = get_example("example2")
    other = simulate(plant, ctrls, 0.05, seed=3, weights_seed=8)
    assert other.weights_seed == 8 and other.as_dict()["weights_seed"] == 8
    again = simulate(plant, ctrls, 0.05, seed=5, weights=other.weights)
    np.testing.assert_array_equal(again.weights, other.weights)
    assert again.weights_seed is None and run_metadata(again)["weights_seed"] is None
    path = tmp_path / "run.npz"
    other.save(path)
    assert load_saved(path)[2]["weights_seed"] == 8


@pytest.mark.parametrize("suffix", SAVE_FORMATS)
def test_every_format_round_trips_every_trace_exactly(run, tmp_path, suffix):
    pytest.importorskip("pyarrow") if suffix == ".parquet" else None
    path = run.save(tmp_path / f"run{suffix}")
    cols, units, meta = load_saved(path)
    want, want_units = signal_table(run)
    assert list(cols) == list(want) and units == want_units
    for k, v in want.items():
        np.testing.assert_array_equal(cols[k], v, err_msg=k)
    assert meta["gains"][1]["reaching_params"][0] == EXAMPLE2_GAINS[1].as_dict()["k1"]
    assert not list(tmp_path.glob(".*.tmp"))        # written atomically, nothing left over


def test_csv_reads_with_pandas_and_a_comment_char(run, tmp_path):
    pd = pytest.importorskip("pandas")
    path = run.save(tmp_path / "run.csv")
    df = pd.read_csv(path, comment="#")
    np.testing.assert_array_equal(df["u2"].to_numpy(), run.u[:, 1])
    first = path.read_text().splitlines()[0]
    assert json.loads(first.removeprefix("# fvsafc: "))["seed"] == 3


def test_a_wrong_suffix_or_a_missing_pyarrow_is_one_clear_error(run, tmp_path, monkeypatch):
    with pytest.raises(ParameterError, match=r"suffix must be one of .csv, .npz, .mat"):
        run.save(tmp_path / "run.xlsx")
    import sys

    # As if pyarrow were not installed: None in sys.modules makes its import fail.
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(ParameterError, match="needs pyarrow, which is not installed"):
        run.save(tmp_path / "run.parquet")
    assert not (tmp_path / "run.parquet").exists()


def _store(tmp_path):
    from fvsafc.experiments.config import case_key
    from fvsafc.experiments.store import CASE_COLUMNS, LOOP_METRICS, ResultStore

    path = tmp_path / "s.sqlite"
    rows = []
    for k in range(3):
        params = {"controller.k1": 100.0 + k}
        row = {"key": case_key("fp0", params, 10 + k), "case_index": k, "seed": 10 + k,
               "params": params, "drawn": {"x0": [0.1 * k, 0.0]},
               "status": "ok" if k != 1 else "diverged", "message": "",
               "fail_step": -1 if k != 1 else 7}
        # Numbers a sweep writes (the store refuses others): a layer delta > 0, flags 1/0.
        row.update({m: [float(k) + 0.5 * i + (0.25 if m == "delta" else 0.0)
                        for i in range(2)] for m in LOOP_METRICS})
        row.update({m: [1.0, 0.0] for m in ("bound_holds", "layer_invariant", "e36_holds",
                                            "e37_holds")})
        if k == 1:
            row.update({m: [None, None] for m in LOOP_METRICS})
        assert set(CASE_COLUMNS) <= set(row)
        rows.append(row)
    with ResultStore(path, "fp0", 2, "tiny") as db:
        db.commit(rows)
    return path


def test_a_sweep_store_exports_to_a_frame_parquet_and_csv(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    from fvsafc.experiments.store_export import export_store, store_frame

    store = _store(tmp_path)
    df = store_frame(store)
    assert list(df["case_index"]) == [0, 1, 2]
    assert list(df["param.controller.k1"]) == [100.0, 101.0, 102.0]
    assert json.loads(df["drawn.x0"][2]) == [0.2, 0.0]
    assert df["rms_2"][2] == 2.5 and math.isnan(df["rms_1"][1])
    assert df.attrs["store"]["name"] == "tiny"
    back = pd.read_parquet(export_store(store, tmp_path / "s.parquet"))
    pd.testing.assert_frame_equal(back, df, check_like=False)
    csv = pd.read_csv(export_store(store, tmp_path / "s.csv"), comment="#")
    assert list(csv["status"]) == ["ok", "diverged", "ok"]
    with pytest.raises(ParameterError, match="suffix must be one of .parquet, .csv"):
        export_store(store, tmp_path / "s.json")


def test_an_empty_store_exports_its_header(tmp_path):
    # It wrote the metadata line and nothing else: read_csv raised EmptyDataError.
    pd = pytest.importorskip("pandas")
    from fvsafc.experiments.store import ResultStore
    from fvsafc.experiments.store_export import export_store

    path = tmp_path / "e.sqlite"
    ResultStore(path, "fp0", 2, "empty").close()
    csv = pd.read_csv(export_store(path, tmp_path / "e.csv"), comment="#")
    assert len(csv) == 0
    assert list(csv.columns[:3]) == ["key", "case_index", "seed"]
    assert {"status", "message", "rms_1", "rms_2"} <= set(csv.columns)
    assert "params" not in csv.columns


def test_simulate_save_writes_the_file_and_refuses_a_bad_one_first(tmp_path, capsys):
    from fvsafc.cli import main

    assert main(["simulate", "example2", "--t-final", "0.1", "--save",
                 str(tmp_path / "r.npz"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    cols, units, meta = load_saved(out["saved"])
    assert cols["time"].size == 100 and meta["plant"] == out["plant"]
    assert main(["simulate", "example2", "--save", str(tmp_path / "r.txt")]) == 2
    err = capsys.readouterr().err
    assert "--save" in err and "suffix must be one of" in err and err.count("\n") == 1

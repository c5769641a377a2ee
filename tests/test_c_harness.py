"""``fvsafc simulate --save`` writes what a C harness of one's own needs: the initial weights
``v0`` and, per step, ``x``, ``x_tau``, ``ref`` and ``lumped``, named as the header names them.
Fed from the saved file alone, the exported C library steps as the simulator's controller did."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvsafc.cli import main
from fvsafc.codegen.c_export import HEADER
from fvsafc.common.errors import ParameterError
from fvsafc.deploy.c_build import CController, compile_shared, compiler
from fvsafc.deploy.check import TOLERANCE, deployment
from fvsafc.deploy.closed_loop import harness_inputs, run_closed_loop
from fvsafc.deploy.tables import controller_library
from fvsafc.simulation.export import HARNESS, load_harness, load_saved
from fvsafc.simulation.simulator import simulate

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on the PATH")

PLANTS = Path(__file__).parents[1] / "analysis" / "plants"


def _read_raw(path: Path) -> tuple[dict, dict]:
    """The harness arrays and the traces of a saved run, read with the format's own reader."""
    if path.suffix == ".npz":
        with np.load(path) as z:
            return {k: z[k] for k in HARNESS}, {k: z[k] for k in z.files}
    if path.suffix == ".mat":
        from scipy.io import loadmat

        m = loadmat(path)
        return {k: m[k] for k in HARNESS}, {k: m[k].ravel() for k in m if not k.startswith("_")}
    import pandas as pd

    if path.suffix == ".csv":
        df = pd.read_csv(path, comment="#")
        meta = json.loads(path.read_text().splitlines()[0].removeprefix("# fvsafc: "))
    else:
        import pyarrow.parquet as pq

        df = pd.read_parquet(path)
        meta = json.loads(pq.read_schema(path).metadata[b"fvsafc"])
    arrays = {"v0": np.array(meta["v0"])}
    for name in HARNESS[1:]:
        arrays[name] = df[[c for c in df.columns if c.startswith(f"{name}[")]].to_numpy()
    return arrays, {c: df[c].to_numpy() for c in df.columns}


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = float(np.max(np.abs(b)))
    return float(np.max(np.abs(a - b))) / scale if scale > 0 else float(np.max(np.abs(a - b)))


@pytest.mark.parametrize("target,suffix", [
    ("pendulum.toml", ".npz"),      # eps oracle (lumped read), time-varying delay
    ("delay_free.toml", ".csv"),    # tau = 0: x_tau row is x itself
    ("coupled.toml", ".mat"),       # two loops: the row-major layouts
    ("example2", ".parquet"),       # a built-in example: v0 drawn from the seed
])
def test_a_harness_fed_from_the_saved_file_reproduces_the_simulators_u(tmp_path, capsys,
                                                                       target, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    if suffix in (".csv", ".parquet"):
        pytest.importorskip("pandas")
    subject = target if target.startswith("example") else str(PLANTS / target)
    saved = tmp_path / f"run{suffix}"
    assert main(["simulate", subject, "--t-final", "1", "--save", str(saved), "--harness",
                 "--json"]) == 0
    assert main(["export", "c", subject, "--out", str(tmp_path / "lib")]) == 0
    capsys.readouterr()
    files = {p.name: p.read_text() for p in (tmp_path / "lib").iterdir()}
    so = compile_shared(files, tmp_path / "build")
    h, traces = _read_raw(saved)
    n, n_loops = len(traces["time"]), h["v0"].shape[0]
    n_states = h["x"].shape[1]
    assert f"#define FVSAFC_N_LOOPS {n_loops}" in files[HEADER]
    assert f"#define FVSAFC_N_STATES {n_states}" in files[HEADER]
    assert f"#define FVSAFC_N_RULES {h['v0'].shape[2]}" in files[HEADER]
    # Each step's arrays, flattened in C order, are fvsafc_step's arguments.
    step = {k: np.ascontiguousarray(h[k], float).reshape(n, -1) for k in HARNESS[1:]}
    assert step["x_tau"].shape[1] == n_loops * n_states and step["ref"].shape[1] == 3 * n_loops
    ctrl = CController(so, n_loops, n_states, h["v0"].shape[2])
    ctrl.init(np.ascontiguousarray(h["v0"], float), step["x"][0])
    u = np.zeros((n, n_loops))
    out = {name: np.zeros((n, n_loops)) for name in ("s", "ghat", "eps")}
    for k in range(n):
        assert ctrl.step(*(step[name][k].ctypes.data for name in HARNESS[1:]),
                         u[k].ctypes.data) == 0
        for name in out:
            out[name][k] = ctrl.views[name]
    for i in range(n_loops):
        # ghat reads x_tau, an oracle eps reads lumped: both as the simulator's controller did.
        for name, column in (("u", "u"), ("s", "s"), ("ghat", "ghat"), ("eps", "eps")):
            c_trace = u[:, i] if name == "u" else out[name][:, i]
            assert _relative(c_trace, traces[f"{column}{i + 1}"]) <= TOLERANCE, (name, i)
    # The state columns are x, in the header's order.
    for j, name in enumerate(f"x{i + 1}{d}" for i in range(n_loops) for d in ("", "dot")):
        np.testing.assert_array_equal(step["x"][:, j], traces[name])


def test_the_saved_inputs_are_the_checks_shadow_inputs_in_every_format(tmp_path):
    # The replay the check's shadow run makes, written and read back bit for bit.
    dep = deployment(str(PLANTS / "pendulum.toml"))
    s = dep.simulation
    res = simulate(dep.plant, list(dep.controllers), 0.5, dt=s["dt"], substeps=s["substeps"],
                   seed=s["seed"], weights=dep.weights, band=s["band"],
                   divergence_bound=s["divergence_bound"])
    h = harness_inputs(dep.plant, dep.controllers, res, divergence_bound=s["divergence_bound"])
    so = compile_shared(controller_library(dep.plant, dep.controllers, dt=s["dt"]),
                        tmp_path / "lib")
    ctrl = CController(so, 1, 2, dep.weights.shape[2])
    shadow = run_closed_loop(dep.plant, dep.controllers, ctrl, dep.weights, t_final=0.5,
                             dt=s["dt"], substeps=s["substeps"], seed=s["seed"],
                             divergence_bound=s["divergence_bound"], drive=res.u)
    for k in HARNESS[1:]:
        np.testing.assert_array_equal(h[k], shadow["inputs"][k], err_msg=k)
    np.testing.assert_array_equal(h["v0"], dep.weights)
    np.testing.assert_array_equal(h["x"], res.x)
    np.testing.assert_array_equal(h["ref"][:, :, 0], res.xd)
    assert h["x_tau"].shape == (res.t.size, 1, 2) and h["lumped"].shape == (res.t.size, 1)
    # The delayed state is not the current one (tau >= 0.1 s), but starts at the constant
    # history.
    assert not np.array_equal(h["x_tau"][:, 0], res.x)
    np.testing.assert_array_equal(h["x_tau"][0, 0], res.x[0])
    for suffix in (".npz", ".mat", ".csv", ".parquet"):
        if suffix == ".parquet":
            pytest.importorskip("pyarrow")
        back = load_harness(res.save(tmp_path / f"run{suffix}", harness=h))
        assert list(back) == list(HARNESS)
        for k in HARNESS:
            np.testing.assert_array_equal(back[k], h[k], err_msg=f"{suffix} {k}")
        _, _, meta = load_saved(tmp_path / f"run{suffix}")
        np.testing.assert_array_equal(np.array(meta["v0"]), dep.weights)


def test_a_file_saved_without_the_inputs_says_so_and_a_foreign_run_is_refused(tmp_path):
    dep = deployment(str(PLANTS / "delay_free.toml"))
    res = simulate(dep.plant, list(dep.controllers), 0.05, seed=3)
    with pytest.raises(ParameterError, match="holds no C harness inputs"):
        load_harness(res.save(tmp_path / "bare.npz"))
    with pytest.raises(ParameterError, match="holds no C harness inputs"):
        load_harness(res.save(tmp_path / "bare.csv"))
    # v0 is in the metadata of every saved run, drawn from the seed or given.
    _, _, meta = load_saved(tmp_path / "bare.csv")
    np.testing.assert_array_equal(np.array(meta["v0"]), res.weights)
    # Another plant does not retrace the run: refused, not written wrong.
    other = deployment(str(PLANTS / "pendulum.toml"))
    with pytest.raises(ParameterError, match="left the run's states"):
        harness_inputs(other.plant, other.controllers, res, t_final=0.05)


def test_save_writes_the_inputs_only_when_asked(tmp_path, capsys):
    # The replay behind x_tau and lumped compiles once per plant: a plain --save skips it.
    saved = tmp_path / "plain.npz"
    assert main(["simulate", "example2", "--t-final", "0.05", "--save", str(saved)]) == 0
    capsys.readouterr()
    with pytest.raises(ParameterError, match="holds no C harness inputs"):
        load_harness(saved)
    assert load_saved(saved)[2]["v0"] is not None


def test_load_saved_gives_the_traces_alone_in_every_format(tmp_path):
    # .csv and .parquet hold the harness as flat columns: load_saved had returned them there,
    # not for .npz and .mat.
    dep = deployment(str(PLANTS / "delay_free.toml"))
    res = simulate(dep.plant, list(dep.controllers), 0.05, seed=3)
    h = harness_inputs(dep.plant, list(dep.controllers), res, t_final=0.05)
    want = list(load_saved(res.save(tmp_path / "bare.csv"))[0])
    for suffix in (".csv", ".npz", ".mat"):
        cols, units, _ = load_saved(res.save(tmp_path / f"h{suffix}", harness=h))
        assert list(cols) == want and list(units) == want, suffix
        assert set(load_harness(tmp_path / f"h{suffix}")) >= {"x_tau", "lumped"}

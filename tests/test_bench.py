"""The benchmark runs end to end at tiny sizes and reports well-formed figures (no timing
assertions: the machine is shared)."""

from __future__ import annotations

import functools
import json
import logging
import math
import subprocess
import sys
from pathlib import Path

import pytest

from fvsafc import cli
from fvsafc.benchmarks import fuzzy_basis
from fvsafc.benchmarks import suite as bench

TINY_BASIS = dict(n_calls=2_000, n_python_calls=50, n_numpy_calls=5, batch=50)
KEYS = ("ms_per_run", "ms_per_call", "compile_s_fresh", "batch_1000_s", "batch_s",
        "python_control_ms_per_run", "ratio", "basis_kernel_ns", "reference_ms_per_run",
        "reference_ratio", "gflops")


def _positive_float(value) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value > 0


@pytest.fixture(scope="module")
def tiny_result():
    return bench.run_bench(batch=4, repeat=1, t_final=0.05, python_control_horizon=0.01,
                           fresh=True, bounds=False, basis_kwargs=TINY_BASIS)


def test_run_bench_figures(tiny_result):
    for key in KEYS:
        assert _positive_float(tiny_result[key]), (key, tiny_result[key])
    assert tiny_result["batch_n"] == 4 and tiny_result["batch_diverged"] == 0
    assert tiny_result["python_control_steps"] == 10
    assert tiny_result["n_weights"] == 324
    assert math.isclose(tiny_result["ratio"], tiny_result["python_control_ms_per_run"]
                        / tiny_result["ms_per_run"])
    assert any("scaled linearly" in n for n in tiny_result["notes"])
    json.loads(json.dumps(tiny_result))


def test_the_figures_say_what_they_were_measured_on(tiny_result):
    # Absolute times on a VM whose speed varies with its load: the machine and the load are
    # part of the result, in the JSON and in the table's first line.
    import os

    m = tiny_result["machine"]
    assert m["cores"] == os.cpu_count() and m["numba_threads"] >= 1
    assert isinstance(m["processor"], str) and m["processor"]
    assert m["numba"] and m["llvmlite"] and m["python"]
    first = bench.format_table(tiny_result).splitlines()[0]
    assert f" on {m['processor']}, {m['cores']} cores" in first
    if m["load_1min"] is not None:
        assert f"load {m['load_1min']:.2f}" in first


def test_peers_run_the_same_loop(tiny_result):
    # The careful python-control system and the reference simulator close the same loop: a
    # wrong packing of the weights or a history kept in the wrong place shows in e at once.
    for peer in ("python_control", "reference"):
        assert 0.0 <= tiny_result[f"{peer}_max_abs_de"] < 1e-9, peer
        assert math.isclose(tiny_result[f"{peer}_ratio"], tiny_result[f"{peer}_ms_per_run"]
                            / tiny_result["ms_per_run"])
    # x (4), weights (2 loops x 2 estimators x 81 rules), filter states and held controls.
    assert tiny_result["python_control_states"] == 4 + 2 * 2 * 81 + 2 + 2


def test_flop_count_and_figures(tiny_result):
    assert tiny_result["flops_per_step"] == sum(tiny_result["flops_by_part"].values())
    # The fuzzy part dominates: 2 loops x (2 bases of 81 rules + 2 estimates + 2 updates).
    assert tiny_result["flops_by_part"]["fuzzy"] > 2 * 6 * 81
    assert tiny_result["libm_per_step"] > 0
    assert math.isclose(tiny_result["gflops"], tiny_result["flops_per_step"]
                        * tiny_result["n_steps"] / (tiny_result["ms_per_run"] * 1e-3) / 1e9)
    figures = tiny_result["figures"]
    assert figures["ms_per_run"]["target"] == "<= 5"
    assert figures["gflops"]["target"] is None and figures["gflops"]["unit"] == "GFLOP/s"
    assert all(name in figures for name in KEYS)


def test_checks_and_table(tiny_result):
    rows = {row["figure"]: row for row in tiny_result["checks"]}
    assert set(rows) == set(bench.TARGETS)
    # bounds=False and no sweep: those figures are not measured, every other one is.
    not_run = {"settling_time_evals_per_s", "sweep_10000_s"}
    assert all(rows[name]["passed"] is None for name in not_run)
    # A 0.05-s run is not the 10-s workload of the run-size targets: not judged (a 0.03-ms
    # "run" had passed ms_per_run <= 5, and --strict accepted it).
    for name in bench.WORKLOAD_TARGETS:
        assert rows[name]["passed"] is None and rows[name]["note"].startswith("n/a"), name
    table = bench.format_table(tiny_result)
    for name in bench.TARGETS:
        assert name in table
    assert "n/a: the target is for 10 s at 1 ms" in table


@pytest.mark.parametrize("ms, passed", [(4.0, True), (6.0, False)])
def test_run_size_targets_are_judged_at_their_workload(ms, passed):
    rows = {r["figure"]: r for r in bench.check_targets(
        {"t_final_s": 10.0, "dt_s": 1e-3, "ms_per_run": ms, "batch_1000_s": 1.0})}
    assert rows["ms_per_run"]["passed"] is passed and "note" not in rows["ms_per_run"]
    assert rows["batch_1000_s"]["passed"] is True
    off = {r["figure"]: r for r in bench.check_targets(
        {"t_final_s": 10.0, "dt_s": 2e-3, "ms_per_run": ms})}
    assert off["ms_per_run"]["passed"] is None


def test_cli_json(monkeypatch, capsys):
    monkeypatch.setattr(fuzzy_basis, "bench_basis",
                        functools.partial(fuzzy_basis.bench_basis, **TINY_BASIS))
    code = cli.main(["bench", "--json", "--batch", "2", "--repeat", "1", "--t-final", "0.02",
                     "--pc-horizon", "0.01", "--jitcdde-horizon", "0", "--no-fresh",
                     "--no-bounds"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("ms_per_run", "batch_1000_s", "python_control_ms_per_run", "ratio"):
        assert _positive_float(out[key]), key
    assert out["checks"][[r["figure"] for r in out["checks"]].index("compile_s_fresh")][
        "passed"] is None


def test_jitcdde_peer_closes_the_same_loop():
    # The plant handed to jitcdde (delayed symbols, tau(t), held u) must be the simulator's:
    # a wrong delay or a control switched at the wrong time moves e by far more than 1e-9.
    pytest.importorskip("jitcdde")
    from fvsafc.benchmarks.peers import bench_peers
    from fvsafc.examples import paper as examples

    plant, controllers = examples.get_example("example1")
    out = bench_peers(plant, controllers, horizon=0.01, t_final=0.02, ms_per_run=1.0,
                      jitcdde_horizon=0.02)
    assert 0.0 < out["jitcdde_max_abs_de"] < 1e-9
    assert _positive_float(out["jitcdde_ms_per_run"]) and out["jitcdde_build_s"] > 0
    assert any("jitcdde" in note for note in out["peer_notes"])


def test_jitcdde_peer_leaves_the_root_logger_as_it_found_it():
    # The C build (setuptools) configures the root logger of a process that has none: DEBUG,
    # and a handler printing to stdout. Left so, the sweep benchmark's dask cluster printed its
    # INFO messages into the figures. In a fresh process (pytest's own handlers would hide it).
    pytest.importorskip("jitcdde")
    script = (
        "import logging\n"
        "from fvsafc.benchmarks.jitcdde_peer import run_jitcdde\n"
        "from fvsafc.examples import paper as examples\n"
        "plant, controllers = examples.get_example('example1')\n"
        "run_jitcdde(plant, controllers, 0.002)\n"
        "logging.getLogger('distributed.scheduler').info('scheduler chatter')\n"
        "print('root', logging.getLogger().level, len(logging.getLogger().handlers))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=True)
    assert "scheduler chatter" not in proc.stdout + proc.stderr
    assert f"root {logging.WARNING} 0" in proc.stdout


def test_libm_calls_counted_by_kind_and_in_total():
    # Two counts of the same calls must agree: flops_per_step's total (count_ops names the
    # functions in capitals, which once hid every sin of the plant) and libm_calls_per_step
    # by kind. Example 1 by hand from (41): f_i holds one sin, evaluated at 4 stages per step
    # (8); g_1 holds sin(x1_tau), g_2 sin(x2_tau) and cos(x2_tau), at 2 lookups (4 sin, 2 cos);
    # per loop surface (2) and law (15) call pow 4 times (|e|^mu1, |e'|^mu2, |s|^omega1,
    # |s|^omega2; |e|^(mu1-1) and |e'|^(2-mu2) are taken from the first two) and the rate of
    # (14) once; both loops share one f and one g basis of 4 inputs (8 exp).
    from fvsafc.benchmarks.flops import flops_per_step
    from fvsafc.benchmarks.libm_floor import libm_calls_per_step
    from fvsafc.examples import paper as examples

    plant, controllers = examples.get_example("example1")
    kinds = libm_calls_per_step(plant, controllers)
    assert kinds == {"sin": 12, "cos": 2, "exp": 8, "pow": 10}
    assert flops_per_step(plant, controllers)["libm_per_step"] == sum(kinds.values())
    plant2, controllers2 = examples.get_example("example2")
    assert (flops_per_step(plant2, controllers2)["libm_per_step"]
            == sum(libm_calls_per_step(plant2, controllers2).values()))


def test_libm_floor_figures(tiny_result):
    # The floor is compared with the run of the same session (no bound on the share: at this
    # size one timing each, on a shared machine); the rest is what the loop adds.
    assert _positive_float(tiny_result["libm_ms_per_run"])
    assert _positive_float(tiny_result["libm_share"])
    assert math.isclose(tiny_result["rest_ms_per_run"],
                        tiny_result["ms_per_run"] - tiny_result["libm_ms_per_run"])
    assert any("libm floor" in note for note in tiny_result["notes"])


TINY_SWEEP = '''
[experiment]
name = "tiny"
[plant]
example = "example1"
[simulation]
t_final = 0.2
[sweep]
seeds = 20
batch_size = 4
[sweep.random]
"plant.x0" = { spread = 0.5 }
'''


def test_sweep_bench_reports_the_target_and_the_serial_share(tmp_path, capsys):
    from fvsafc.benchmarks.sweep import TARGET_CASES, TARGET_SECONDS, bench_sweep

    file = tmp_path / "tiny.toml"
    file.write_text(TINY_SWEEP)
    out = bench_sweep(10, file=file, store_dir=tmp_path / "stores", cluster=False)
    local = out["local"]
    assert local["cases"] == 10 and 0 < local["batch_seconds"] <= local["seconds"]
    assert math.isclose(local["serial_share"], 1 - local["batch_seconds"] / local["seconds"])
    assert math.isclose(local[f"seconds_per_{TARGET_CASES}"],
                        local["seconds"] * TARGET_CASES / 10)
    assert sorted(local["peak_rss_mb_after"]) == [1, 10]
    assert sorted(p.name for p in (tmp_path / "stores").iterdir()) == ["local.sqlite",
                                                                      "warm.sqlite"]
    printed = capsys.readouterr().out
    assert f"against the target of {TARGET_SECONDS:g} s" in printed
    assert "(scaled from 10 cases)" in printed and "serial Python" in printed
    assert bench.TARGETS["sweep_10000_s"] == ("<=", TARGET_SECONDS)
    # Another file than example1_seeds: the figure, not a verdict against its target.
    bench_sweep(10, file=file, store_dir=tmp_path / "other", cluster=False, judged=False)
    printed = capsys.readouterr().out
    assert "not judged on this file" in printed and "against the target" not in printed


def test_the_sweep_bench_removes_its_temporary_stores(tmp_path, monkeypatch):
    # Without a store folder the stores went to a fresh temporary folder that was never
    # removed: every bench --sweep left one (three stores of up to 10,000 cases) behind.
    import tempfile

    from fvsafc.benchmarks.sweep import bench_sweep

    file = tmp_path / "tiny.toml"
    file.write_text(TINY_SWEEP)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    out = bench_sweep(2, file=file, cluster=False)
    assert out["local"]["cases"] == 2
    assert list((tmp_path / "tmp").iterdir()) == []


def test_cli_sweep_figure_checked_and_json_kept_clean(monkeypatch, capfd):
    from fvsafc.benchmarks import sweep as sweep_bench

    def fake_sweep(n, file=None):
        print("local pool: progress line")
        # A worker process inheriting descriptor 1 and logging to it, as dask's may.
        subprocess.run([sys.executable, "-c", "print('worker log line')"], check=True)
        return {"local": {f"seconds_per_{sweep_bench.TARGET_CASES}": 25.0}}

    monkeypatch.setattr(fuzzy_basis, "bench_basis",
                        functools.partial(fuzzy_basis.bench_basis, **TINY_BASIS))
    monkeypatch.setattr(sweep_bench, "bench_sweep", fake_sweep)
    code = cli.main(["bench", "--json", "--batch", "2", "--repeat", "1", "--t-final", "0.02",
                     "--pc-horizon", "0.01", "--jitcdde-horizon", "0", "--no-fresh",
                     "--no-bounds", "--sweep", "40", "--strict"])
    captured = capfd.readouterr()
    out = json.loads(captured.out)   # the progress and worker lines went to stderr
    assert "progress line" in captured.err and "worker log line" in captured.err
    row = {r["figure"]: r for r in out["checks"]}["sweep_10000_s"]
    assert (row["measured"], row["target"], row["passed"]) == (25.0, "<= 20", False)
    assert "sweep_10000_s scaled linearly from 40 cases" in out["notes"]
    assert code == 1   # --strict: a missed target


def test_cli_sweep_file_is_timed_without_the_seeds_target(monkeypatch, capfd):
    from fvsafc.benchmarks import sweep as sweep_bench

    root = Path(__file__).resolve().parents[1]
    drawn = str(root / "analysis" / "sweeps" / "example1_drawn_gains.toml")
    given = []

    def fake_sweep(n, file=None, judged=True):
        given.append((n, file, judged))
        return {"local": {f"seconds_per_{sweep_bench.TARGET_CASES}": 25.0}}

    monkeypatch.setattr(fuzzy_basis, "bench_basis",
                        functools.partial(fuzzy_basis.bench_basis, **TINY_BASIS))
    monkeypatch.setattr(sweep_bench, "bench_sweep", fake_sweep)
    code = cli.main(["bench", "--json", "--batch", "2", "--repeat", "1", "--t-final", "0.02",
                     "--pc-horizon", "0.01", "--jitcdde-horizon", "0", "--no-fresh",
                     "--no-bounds", "--sweep", "40", "--sweep-file", drawn, "--strict"])
    out = json.loads(capfd.readouterr().out)
    assert given == [(40, drawn, False)] and out["sweep"]["local"]
    # Another file's time is not the example1_seeds figure: not judged, and said so.
    row = {r["figure"]: r for r in out["checks"]}["sweep_10000_s"]
    assert row["measured"] is None and row["passed"] is None
    assert any("not judged" in note for note in out["notes"])
    assert code == 0   # --strict, but at --t-final 0.02 no target is judged


@pytest.mark.parametrize("argv, message", [
    (["--sweep-file", "README.md", "--sweep", "4"], "README.md: not valid TOML"),
    (["--sweep-file", "analysis/sweeps/example1_drawn_gains.toml"], "--sweep N, which is 0"),
])
def test_cli_sweep_file_refused_before_any_benchmark(argv, message, monkeypatch, capsys):
    import fvsafc.benchmarks.suite as suite

    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    def no_bench(*, dt=1e-3, **kw):
        pytest.fail("the benchmarks ran")

    monkeypatch.setattr(suite, "run_bench", no_bench)
    assert cli.main(["bench", *argv]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    # Not UTF-8: a UnicodeDecodeError traceback.
    (["--sweep-file", "{binary}", "--sweep", "4"], "not a text file"),
    # Fewer cases than asked: timed on its one case and scaled, after every benchmark.
    (["--sweep-file", "analysis/plants/pendulum.toml", "--sweep", "4"],
     "--sweep 4: more cases than the 1 of the sweep file"),
    (["--sweep", "20000"], "--sweep 20000: more cases than the 10000 of the sweep file"),
])
def test_cli_sweep_of_more_cases_or_no_text_refused(argv, message, monkeypatch, capsys,
                                                    tmp_path):
    import fvsafc.benchmarks.suite as suite

    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x00\xff\xfe")
    monkeypatch.chdir(Path(__file__).resolve().parents[1])

    def no_bench(*, dt=1e-3, **kw):
        pytest.fail("the benchmarks ran")

    monkeypatch.setattr(suite, "run_bench", no_bench)
    assert cli.main(["bench", *[a.format(binary=binary) for a in argv]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize("argv", [["--batch", "1000000000000"], ["--repeat", "1000000000"],
                                  ["--t-final", "1e9"], ["--pc-horizon", "1e6"],
                                  ["--jitcdde-horizon", "1e6"]])
def test_cli_sizes_beyond_the_time_ceiling_refused_before_any_benchmark(argv, monkeypatch,
                                                                        capsys):
    # They started the benchmarks, to run for days or years.
    import fvsafc.benchmarks.suite as suite

    def no_bench(*, dt=1e-3, **kw):
        pytest.fail("the benchmarks ran")

    monkeypatch.setattr(suite, "run_bench", no_bench)
    assert cli.main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "over the limit of 1 h (FVSAFC_MAX_RUN_SECONDS)" in err, err
    assert f"{argv[0]} {float(argv[1]):g}" in err or " ".join(argv) in err, err


def test_the_default_benchmark_is_within_the_time_ceiling():
    import argparse

    from fvsafc.cli.bench import expected_seconds
    from fvsafc.simulation.budget import run_time_limit_s

    args = argparse.Namespace(batch=1000, repeat=20, t_final=10.0, pc_horizon=0.5,
                              jitcdde_horizon=0.1, sweep=10000)
    assert 0 < expected_seconds(args, 1e-3) < run_time_limit_s()


@pytest.mark.parametrize("n_in, m", [(2, 3), (3, 3), (4, 3), (2, 2), (3, 4), (1, 3)])
def test_the_grid_product_count_is_the_kernels(n_in, m):
    # The flop model counted m^n products for the grid (6); the kernel forms 102 for 4 inputs
    # of 3 sets. Count the multiplications the kernel's Python body really makes.
    import numpy as np

    from fvsafc.benchmarks.flops import grid_products
    from fvsafc.control.fuzzy_kernels import _grid_product

    count = [0]

    class Counted(float):
        def __mul__(self, other):
            count[0] += 1
            return Counted(float(self) * float(other))

        __rmul__ = __mul__

    work = np.empty((n_in, m), dtype=object)
    for j in range(n_in):
        for k in range(m):
            work[j, k] = Counted(0.5 + 0.1 * k)
    out = np.empty(m ** n_in, dtype=object)
    _grid_product.py_func(work, out, n_in, m)
    assert count[0] == grid_products(n_in, m)


def test_the_peers_numpy_basis_is_the_basis_and_is_shared():
    # The python-control peer's basis is the plain numpy one a user writing for speed writes:
    # it must be (6), and loops reading the same inputs with the same sets compute it once.
    import numpy as np

    from fvsafc.benchmarks.peers import numpy_bases
    from fvsafc.examples import paper as examples
    from fvsafc.simulation.reference_sim import ReferenceLoop

    plant, controllers = examples.get_example("example1")
    loop = ReferenceLoop(plant, controllers, 0.01)
    exact = [rc.bases for rc in loop.loops]
    numpy_bases(loop)
    rng = np.random.default_rng(4)
    for _ in range(50):
        x, x_tau = rng.normal(scale=1.5, size=(2, 4))
        for rc, bases in zip(loop.loops, exact):
            for fast, slow in zip(rc.bases(x, x_tau), bases(x, x_tau)):
                np.testing.assert_allclose(fast, slow, rtol=1e-13, atol=1e-16)
    a = loop.loops[0].bases(x, x_tau)
    b = loop.loops[1].bases(x, x_tau)
    assert a[0] is b[0] and a[1] is b[1]   # both loops share Example 1's f and g bases

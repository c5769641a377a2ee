"""Comparison harness and ``fvsafc compare``: keys, aggregation, table rows, JSON, plots."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import QUICK_GAINS  # noqa: E402

from fvsafc.cli import main
from fvsafc.common.errors import ParameterError
from fvsafc.control.registry import CONTROLLER_NAMES
from fvsafc.examples.paper import get_example as examples_get
from fvsafc.examples.setup import example_setup
from fvsafc.studies.compare import METRIC_KEYS, compare, format_table, plot_comparison

#: The hand-picked gains of the controllers the comparison runs.
COMPARED_GAINS = {name: QUICK_GAINS[name] for name in CONTROLLER_NAMES}

SIMULATE_KEYS = {"rms", "settle_time", "reach_time", "max_abs_u", "chattering", "diverged",
                 "wall_time_s"}


@pytest.fixture(scope="module")
def short_comparison():
    return compare("example2", seeds=2, t_final=0.4, gains=COMPARED_GAINS)


def test_harness_returns_documented_keys(short_comparison):
    result = short_comparison
    assert result.seeds == (0, 1) and result.variants == ("nominal",)
    assert [s.controller for s in result.summaries] == list(CONTROLLER_NAMES)
    for s in result.summaries:
        obj = s.as_dict()
        assert SIMULATE_KEYS <= set(obj)
        assert set(obj["settle_time"]) == {"e", "edot", "s"}
        for key in METRIC_KEYS:
            assert key in obj and key in obj["std"]
        assert len(obj["rms"]) == 2 and all(v is None or v >= 0 for v in obj["rms"])
        assert len(obj["per_seed"]) == 2 and obj["n_seeds"] == 2
        assert obj["diverged"] is False
    # Non-fuzzy controllers on a noise-free interval see the same run for every seed.
    lin = result.summary("linear-smc")
    assert lin.std["rms"] == [0.0, 0.0]
    json.dumps(result.as_dict())  # serialisable, inf written as null


def test_markdown_table_has_a_row_per_controller(short_comparison):
    table = format_table(short_comparison)
    lines = [ln for ln in table.splitlines() if ln.startswith("| ")]
    assert len(lines) == 1 + len(CONTROLLER_NAMES)
    assert "RMS e1" in lines[0] and "settle e'2" in lines[0] and "chatter u1" in lines[0]
    for name in CONTROLLER_NAMES:
        assert any(ln.startswith(f"| {name} |") for ln in lines)


def test_diverged_baseline_is_reported_not_raised():
    result = compare("example2", seeds=2, t_final=0.2, controllers=["linear-smc"],
                     gains={"linear-smc": QUICK_GAINS["linear-smc"]}, divergence_bound=1.0)
    s = result.summary("linear-smc")
    assert s.n_diverged == 2 and s.diverged
    obj = s.as_dict()
    assert obj["diverged"] is True and obj["rms"] == [None, None]
    assert all(r["diverged"] and "diverged" in r["message"] for r in obj["per_seed"])
    assert "diverged" in format_table(result)


def test_plots_are_written(short_comparison, tmp_path):
    paths = plot_comparison(short_comparison, tmp_path)
    assert {p.name for p in paths} == {"example2-nominal.png", "example2-nominal-linear.png",
                                       "example2-nominal-zoom.png"}
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert not list(tmp_path.glob("*.tmp"))
    svg = plot_comparison(short_comparison, tmp_path / "svg", fmt="svg", yscales=("linear",))
    assert [p.name for p in svg] == ["example2-nominal-linear.svg", "example2-nominal-zoom.svg"]
    assert all(p.read_text().lstrip().startswith("<?xml") for p in svg)


def test_a_quick_report_writes_the_whole_run_figure_alone(short_comparison, tmp_path,
                                                         monkeypatch):
    from fvsafc.studies.compare import QUICK_FIGURES

    saved = []
    monkeypatch.setattr("fvsafc.studies.compare.save_figure_atomic",
                        lambda fig, path, **kw: saved.append(path.name))
    plot_comparison(short_comparison, tmp_path, **QUICK_FIGURES)
    assert saved == ["example2-nominal.png"]
    with pytest.raises(ParameterError, match="zoom"):
        plot_comparison(short_comparison, tmp_path, zoom=0.0)


def test_comparison_is_one_row_of_panels_per_controller(short_comparison, tmp_path,
                                                        monkeypatch):
    import matplotlib.pyplot as plt

    figures = []
    monkeypatch.setattr("fvsafc.studies.compare.save_figure_atomic",
                        lambda fig, path, **kw: figures.append(fig))
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    plot_comparison(short_comparison, tmp_path, yscales=("symlog",))
    fig = figures[0]
    rows = len(short_comparison.controllers)
    assert len(fig.axes) == rows * 4            # e1, u1, e2, u2 for each controller
    # Each panel holds one controller's traces only (small multiples, not an overlay).
    assert all(len(ax.get_lines()) == 1 for ax in fig.axes)
    monkeypatch.undo()
    plt.close("all")


def test_cli_json_has_one_object_per_controller(capsys):
    # A controller named twice runs once (it had run, and printed, twice).
    code = main(["compare", "example2", "--seeds", "2", "--t-final", "0.3",
                 "--tuning-t-final", "0.3", "--controller", "fvsafc",
                 "--controller", "linear-smc", "--controller", "fvsafc", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["controller"] for r in out["results"]] == ["fvsafc", "linear-smc"]
    for r in out["results"]:
        assert SIMULATE_KEYS <= set(r)
        assert all(len(r["settle_time"][k]) == 2 for k in ("e", "edot", "s"))
    assert set(out["tuning"]) == {"fvsafc", "linear-smc"}
    lin = out["tuning"]["linear-smc"]
    assert all(u <= b for u, b in zip(lin["max_abs_u"], lin["budget"]))
    assert not math.isnan(out["results"][0]["wall_time_s"])
    # Each result names every gain its loops ran with: fvsafc's are the paper's of each loop
    # (its tuning result holds none), a tuned baseline's are its tuning's.
    fv, lin_run = out["results"]
    assert len(fv["gains"]) == 2
    for loop, paper in zip(fv["gains"], example_setup("example2").paper_gains):
        assert loop["mu1"] == paper.surface.mu1 and loop["k2"] == paper.reaching.k2
        assert loop["alpha2"] == paper.adaptive.alpha2 and len(loop) == 12
    assert fv["gains"][0] != fv["gains"][1]
    assert lin_run["gains"] == lin["gains"]


def test_paper_numbers_and_variants_come_from_the_example_registry(monkeypatch):
    import dataclasses

    from fvsafc.common.errors import ParameterError
    from fvsafc.examples.registry import EXAMPLES, PAPER_TABLE1
    from fvsafc.studies.compare import paper_reference

    assert paper_reference("example1", "step") == (
        "Paper, Example 1 step: RMS e1 0.117, e2 0.1627 rad (Figs. 2-4).")
    assert f"proposed e1 {PAPER_TABLE1['e1']}, e1' {PAPER_TABLE1['e1dot']}" in \
        paper_reference("example2")
    changed = dataclasses.replace(EXAMPLES["example1"], paper_rms={"nominal": (0.5, 0.25)})
    monkeypatch.setitem(EXAMPLES, "example1", changed)
    assert "RMS e1 0.5, e2 0.25 rad" in paper_reference("example1")
    with pytest.raises(ParameterError, match="not one of example2's variants"):
        compare("example2", seeds=1, t_final=0.1, variants=["step"], gains=COMPARED_GAINS)
    # bool("no") is True: the string would have retuned every controller.
    with pytest.raises(ParameterError, match="retune must be True or False, got str 'no'"):
        compare("example2", seeds=1, t_final=0.1, gains=COMPARED_GAINS, retune="no")


def test_equal_values_over_seeds_have_no_spread_and_their_own_mean():
    # np.std of ten equal energies gave 2.5e-10 (the mean's rounding), printed as a spread.
    from fvsafc.studies.compare_result import _stats

    x = 1928003.1234567891
    assert _stats([x] * 10) == (x, 0.0, 10)
    mean, std, n = _stats([1.0, 2.0, 3.0])
    assert (mean, n) == (2.0, 3) and std == pytest.approx(1.0, rel=1e-15)
    assert _stats([1.0, math.inf]) == (math.inf, math.inf, 1)


def test_the_gains_heading_names_the_procedure_and_whose_gains_set_the_budget(capsys,
                                                                          tmp_path):
    # It always said "grid-per-loop ... the paper's gains", also for a user file, whose
    # baselines the search procedure tunes under the file's gains.
    from pathlib import Path

    plant = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"
    text = plant.read_text().replace("t_final = 5.0", "t_final = 0.3")
    path = tmp_path / "p.toml"
    path.write_text(text)
    assert main(["compare", str(path), "--seeds", "1", "--controller", "linear-smc"]) == 0
    out = capsys.readouterr().out
    assert "search-shared; budget = max|u| of fvsafc with the file's gains" in out
    assert main(["compare", "example2", "--seeds", "1", "--t-final", "0.3",
                 "--tuning-t-final", "0.3", "--controller", "linear-smc"]) == 0
    assert "grid-per-loop; budget = max|u| of fvsafc with the paper's gains" in \
        capsys.readouterr().out


def test_compare_runs_under_the_file_s_divergence_bound(capsys, tmp_path):
    # compare had ignored the file's divergence_bound: simulate said "diverged at 0.006 s",
    # compare showed the same FVSAFC run as finished. Its budget run now diverges under the
    # bound, which is one refusal, not a RuntimeError's traceback.
    from pathlib import Path

    plant = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"
    text = plant.read_text().replace("t_final = 5.0", "t_final = 0.5\ndivergence_bound = 1.0")
    path = tmp_path / "bounded.toml"
    path.write_text(text)
    assert main(["simulate", str(path)]) == 1
    assert "diverged at t = 0.0060 s" in capsys.readouterr().err
    assert main(["compare", str(path), "--seeds", "1", "--controller", "fvsafc"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "the budget run (fvsafc with the file's gains, pendulum, 0.5 s) diverged" in err


def test_simulate_of_a_baseline_reproduces_compare_s_row(capsys, tmp_path):
    # simulate FILE --controller X tuned over a fixed 5 s where compare tunes over the file's
    # horizon: other gains (6th digit), and no row of compare could be reproduced.
    from pathlib import Path

    plant = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"
    path = tmp_path / "short.toml"
    path.write_text(plant.read_text().replace("t_final = 5.0", "t_final = 0.3"))
    assert main(["compare", str(path), "--seeds", "1", "--controller", "linear-smc",
                 "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["results"][0]
    assert main(["simulate", str(path), "--controller", "linear-smc", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["rms"] == row["rms"] and run["max_abs_u"] == row["max_abs_u"]


def test_a_baseline_over_fvsafc_s_max_u_on_the_runs_is_marked():
    # Tuned within FVSAFC's max |u| on the tuning run, a baseline may use more on the runs of
    # the comparison (other seeds, a longer horizon); neither the table nor the JSON said so.
    from fvsafc.studies.compare_result import ComparisonResult, ControllerSummary

    def summary(name, umax):
        n = len(umax)
        per_loop = {"rms": [0.1] * n, "reach_time": [0.2] * n, "max_abs_u": umax,
                    "chattering": [1.0] * n, "energy": [2.0] * n,
                    "settle_time": {k: [0.3] * n for k in ("e", "edot", "s")}}
        count = {k: ({s: [1] * n for s in v} if isinstance(v, dict) else [1] * n)
                 for k, v in per_loop.items()}
        spread = {k: ({s: [0.0] * n for s in v} if isinstance(v, dict) else [0.0] * n)
                  for k, v in per_loop.items()}
        return ControllerSummary(name, "nominal", (0,), n, {**per_loop, "wall_time_s": 0.0},
                                 {**spread, "wall_time_s": 0.0}, count, [{"band": 5e-3}],
                                 0, [{}] * n)

    rows = [summary("fvsafc", [10.0, 20.0]), summary("linear-smc", [9.0, 25.0]),
            summary("gd-fuzzy", [10.0, 20.0])]
    result = ComparisonResult("p", ("nominal",), ("fvsafc", "linear-smc", "gd-fuzzy"), (0,),
                              1.0, "oracle", rows, {})
    flags = {r["controller"]: r["max_abs_u_over_fvsafc"] for r in result.as_dict()["results"]}
    assert flags == {"fvsafc": None, "linear-smc": [False, True], "gd-fuzzy": [False, False]}
    table = format_table(result)
    row = {line.split(" | ")[0].strip("| "): line for line in table.splitlines()
           if line.startswith("| ") and "±" in line}
    assert "25.0 ± 0.0 †" in row["linear-smc"] and "9.0 ± 0.0 †" not in row["linear-smc"]
    assert "†" not in row["fvsafc"] and "†" not in row["gd-fuzzy"]
    assert "per second. † max abs u above FVSAFC's on these runs" in table
    # The oracle eps source, which the linear SMC does without, is said under the table.
    assert "eps oracle: the adaptive laws of FVSAFC and of the fuzzy baselines read the true" \
        in table
    measured = ComparisonResult("p", ("nominal",), result.controllers, (0,), 1.0, "measured",
                                rows, {})
    assert "eps oracle" not in format_table(measured)


def test_rms_cells_keep_their_significant_digits():
    # Printed to four decimals, every controller near 1e-4 read "0.0001": RMS 1.0e-4 and
    # 1.4e-4 were one cell. The cells now carry significant digits, the spread two.
    from fvsafc.studies.compare_result import ComparisonResult, ControllerSummary

    def summary(name, rms, spread):
        per_loop = {"rms": [rms], "reach_time": [0.2], "max_abs_u": [1.0], "chattering": [1.0],
                    "energy": [2.5e-5], "settle_time": {k: [0.3] for k in ("e", "edot", "s")}}
        count = {k: ({s: [1] for s in v} if isinstance(v, dict) else [1])
                 for k, v in per_loop.items()}
        std = {k: ({s: [0.0] for s in v} if isinstance(v, dict) else [0.0])
               for k, v in per_loop.items()}
        std["rms"] = [spread]
        return ControllerSummary(name, "nominal", (0,), 1, {**per_loop, "wall_time_s": 0.0},
                                 {**std, "wall_time_s": 0.0}, count, [{"band": 5e-3}], 0, [{}])

    rows = [summary("fvsafc", 1.0e-4, 1.234e-6), summary("linear-smc", 1.4e-4, 0.0)]
    table = format_table(ComparisonResult("p", ("nominal",), ("fvsafc", "linear-smc"), (0,),
                                          1.0, "measured", rows, {}))
    cells = {line.split(" | ")[0].strip("| "): line.split(" | ")[1] for line in
             table.splitlines() if line.startswith("| ") and "±" in line}
    assert cells == {"fvsafc": "0.0001 ± 1.2e-06", "linear-smc": "0.00014 ± 0"}
    assert "2.5e-05 ± 0" in table   # energy alike


def test_compare_runs_the_file_s_own_seeds(capsys, tmp_path):
    # compare ran seeds 0..N-1 whatever the file said: its first FVSAFC row was not the run
    # `fvsafc simulate FILE` shows. The file's scenario seed (noise) and weights seed differ
    # here, so a swap of the two fails as well.
    from pathlib import Path

    plant = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"
    text = plant.read_text().replace(
        "t_final = 5.0", "t_final = 0.4\nseed = 3\nweights_seed = 8").replace(
        "[plant.parameters]", "[plant.noise]\nlow = -0.5\nhigh = 0.5\nstart = 0.0\n\n"
        "[plant.parameters]")
    path = tmp_path / "seeded.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert main(["compare", str(path), "--seeds", "2", "--controller", "fvsafc", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["seeds"] == [3, 4] and out["weights_seeds"] == [8, 9]
    first = out["results"][0]["per_seed"][0]
    assert (first["seed"], first["weights_seed"]) == (3, 8)
    assert first["rms"] == run["rms"] and first["max_abs_u"] == run["max_abs_u"]
    # The max |u| budget is FVSAFC's on that same run (it had been seed 0's).
    assert out["tuning"]["fvsafc"]["budget"] == run["max_abs_u"]
    # --seed S sets both, as simulate's --seed does.
    assert main(["compare", str(path), "--seeds", "1", "--seed", "8", "--controller",
                 "fvsafc", "--json"]) == 0
    both = json.loads(capsys.readouterr().out)
    assert both["seeds"] == [8] and both["weights_seeds"] == [8]
    assert main(["simulate", str(path), "--seed", "8", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rms"] == both["results"][0]["per_seed"][0]["rms"]
    assert both["results"][0]["per_seed"][0]["rms"] != first["rms"]
    # The table names the runs' seeds, and the budget's.
    assert main(["compare", str(path), "--seeds", "2", "--controller", "fvsafc"]) == 0
    text = capsys.readouterr().out
    assert "(2 seeds 3..4, weights seeds 8..9, 0.4 s" in text
    assert ("budget = max|u| of fvsafc with the file's gains, nominal (noise U[-0.5, 0.5] on d "
            "from t = 0 s), seed 3, weights seed 8)") in text
    # The plant ledger's runs are the same (run k: both seeds + k), and its record says so.
    assert main(["verify", str(path), "--only", "theorem1.bounded", "--json", "-q"]) == 0
    claim = json.loads(capsys.readouterr().out)["claims"][0]
    assert "(seeds [3], weights seeds [8])" in claim["evidence"]
    assert [(r["seed"], r["weights_seed"]) for r in claim["ours"]["runs"]] == [(3, 8)]
    assert claim["ours"]["runs"][0]["max_abs_u"] == max(run["max_abs_u"])


def test_weights_seed_is_the_draw_of_that_seed():
    from fvsafc.common.errors import ParameterError
    from fvsafc.experiments.build import initial_weights
    from fvsafc.simulation.simulator import simulate

    plant, ctrls = examples_get("example2")
    n_rules = ctrls[0].basis_f.n_rules
    a = simulate(plant, ctrls, 0.05, seed=1, weights_seed=6)
    b = simulate(plant, ctrls, 0.05, seed=1, weights=initial_weights(6, 2, n_rules))
    c = simulate(plant, ctrls, 0.05, seed=1)
    assert np.array_equal(a.u, b.u) and not np.array_equal(a.u, c.u)
    with pytest.raises(ParameterError, match="weights or weights_seed, not both"):
        simulate(plant, ctrls, 0.05, weights_seed=6, weights=initial_weights(6, 2, n_rules))
    with pytest.raises(ParameterError, match="weights_seed"):
        simulate(plant, ctrls, 0.05, weights_seed=-1)


@pytest.mark.parametrize("filter_time", ["0.5", "0.05"])
def test_compare_builds_the_file_s_measured_eps_filter(capsys, tmp_path, filter_time):
    # With eps_source = "measured", compare (and report) built every loop with the default
    # dirty-derivative time constant 0.01 s, so their runs were not simulate FILE's.
    from pathlib import Path

    plant = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"
    text = plant.read_text().replace("t_final = 5.0", "t_final = 0.4").replace(
        "[controller]", f'[controller]\neps_source = "measured"\nfilter_time = {filter_time}')
    path = tmp_path / "measured.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert main(["compare", str(path), "--seeds", "1", "--controller", "fvsafc", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)["results"][0]["per_seed"][0]
    assert first["rms"] == run["rms"] and first["max_abs_eps_tail"] == run["max_abs_eps_tail"]
    # ... and the filter acts: the default's run is another.
    path.write_text(text.replace(f"filter_time = {filter_time}", "filter_time = 0.01"))
    assert main(["simulate", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rms"] != run["rms"]


@pytest.mark.parametrize("name", ["linear-smc", "linear-smc-sgn", "gd-fuzzy"])
def test_simulate_json_names_a_baseline_s_gains(capsys, name):
    # A baseline's gains were its raw surface_params / reaching_params arrays, fvsafc's by name;
    # they are named as the registry (and a file's [controller]) names them.
    from fvsafc.control.registry import CONTROLLERS

    assert main(["simulate", "example2", "--controller", name, "--t-final", "0.05",
                 "--json"]) == 0
    for loop in json.loads(capsys.readouterr().out)["loops"]:
        assert sorted(loop["gains"]) == sorted(CONTROLLERS[name].gains.names)
        assert all(isinstance(v, float) and v > 0 for v in loop["gains"].values())


def test_seed_lists_do_not_run_into_the_caption():
    # "(2 seeds 2, 3, 3 s, ...)": the seeds ran into the horizon that follows them.
    from fvsafc.studies.compare_tables import seeds_text

    assert seeds_text([(2, 2), (3, 3)]) == "2 seeds 2..3"
    assert seeds_text([(7, 7)]) == "1 seed 7"
    assert seeds_text([(1, 1), (5, 5), (9, 9)]) == "3 seeds [1, 5, 9]"
    assert seeds_text([(0, 4), (1, 5)]) == "2 seeds 0..1, weights seeds 4..5"

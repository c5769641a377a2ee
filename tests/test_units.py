"""The outputs' units of a plant: stated in the file, shown where values are labelled.

A user plant of masses had been labelled rad and rad/s everywhere. ``plant.units`` states the
unit of each output q_i (e' is in unit/s, u in unit/s^2); without it nothing is labelled with a
unit; the paper's examples are in rad.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from fvsafc.cli import main
from fvsafc.common.errors import ParameterError
from fvsafc.examples.paper import get_example
from fvsafc.experiments.schema import parse_experiment
from fvsafc.simulation.plots import run_figure
from fvsafc.simulation.simulator import simulate

PENDULUM = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"
COUPLED = Path(__file__).parents[1] / "analysis" / "plants" / "coupled.toml"


def _file(tmp_path, source: Path, units: str | None, t_final: str = "0.2") -> str:
    text = source.read_text()
    if units is not None:
        text = text.replace("[plant]\n", f"[plant]\nunits = {units}\n", 1)
    text = text.replace("t_final = 5.0", f"t_final = {t_final}")
    path = tmp_path / f"{source.stem}_units.toml"
    path.write_text(text)
    return str(path)


def _labels(res) -> dict[str, list[str]]:
    out = {}
    for panel in ("tracking", "error", "surface", "control"):
        fig = run_figure(res, panel)
        out[panel] = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()]
        plt.close(fig)
    return out


def test_a_file_s_units_label_the_figures_and_the_table(tmp_path, capsys):
    path = _file(tmp_path, PENDULUM, '["m"]')
    assert main(["validate", path, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"]["units"] == ["m"]
    assert main(["simulate", path, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] == ["m"]
    assert main(["simulate", path]) == 0
    out = capsys.readouterr().out
    assert "RMS e (38) [m]" in out and "max |u| [m/s^2]" in out and "rad" not in out
    # u in m/s^2: its total variation per second in m/s^3, int u^2 dt in m^2/s^3.
    assert "chattering TV(u)/s [m/s^3]" in out and "energy int u^2 dt [m^2/s^3]" in out
    exp = parse_experiment(Path(path).read_text(), path)
    from fvsafc.experiments.build import simulate_config

    res = simulate_config(exp.config)
    assert res.units == ("m",)
    labels = _labels(res)
    assert labels["tracking"] == ["loop 1 [m]"]
    assert labels["error"][:2] == ["e loop 1 [m]", "e' loop 1 [m/s]"]
    assert labels["control"] == ["u loop 1 [m/s²]"]
    assert "rad" not in " ".join(sum(labels.values(), []))


def test_without_units_nothing_is_labelled_with_one(tmp_path, capsys):
    path = _file(tmp_path, PENDULUM, None)
    assert main(["simulate", path]) == 0
    out = capsys.readouterr().out
    assert "RMS e (38) " in out and "[rad]" not in out
    assert main(["compare", path, "--seeds", "1", "--controller", "fvsafc"]) == 0
    table = capsys.readouterr().out
    assert "| RMS e1 | settle e1" in table and "(rad)" not in table
    exp = parse_experiment(Path(path).read_text(), path)
    from fvsafc.experiments.build import simulate_config

    labels = _labels(simulate_config(exp.config))
    assert labels["tracking"] == ["loop 1"] and labels["control"] == ["u loop 1"]


def test_one_text_for_every_loop_or_one_per_loop(tmp_path, capsys):
    both = _file(tmp_path, COUPLED, '"m"', t_final="0.1")
    assert main(["validate", both, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"]["units"] == ["m", "m"]
    mixed = _file(tmp_path, COUPLED, '["m", "rad"]', t_final="0.1")
    assert main(["simulate", mixed]) == 0
    out = capsys.readouterr().out
    assert "loop 1 (m)" in out and "loop 2 (rad)" in out and "RMS e (38) [" not in out
    # u's unit with each value: not read in the column's unit of q.
    assert " m/s^2 " in out and " rad/s^2" in out and " m^2/s^3 " in out, out
    assert main(["compare", mixed, "--seeds", "1", "--controller", "fvsafc"]) == 0
    table = capsys.readouterr().out
    assert "| RMS e1 (m) | RMS e2 (rad) |" in table
    assert "| max abs u1 (m/s^2) | max abs u2 (rad/s^2) |" in table
    assert "| chatter u1 (m/s^3) | chatter u2 (rad/s^3) |" in table
    assert "| energy u1 (m^2/s^3) | energy u2 (rad^2/s^3) |" in table


def test_derived_units_take_the_output_s_powers():
    from fvsafc.common.formatting import unit_of

    assert [unit_of("m", k) for k in range(4)] == ["m", "m/s", "m/s^2", "m/s^3"]
    assert unit_of("rad", 3, 2) == "rad^2/s^3" and unit_of("N m", 3, 2) == "(N m)^2/s^3"
    assert unit_of("", 3, 2) == ""
    # A quotient divided further keeps its own division: it read m/s/s^2.
    assert unit_of("m/s", 2) == "(m/s)/s^2" and unit_of("m/s", 0) == "m/s"
    assert unit_of("m/s", 3, 2) == "(m/s)^2/s^3" and unit_of("N m", 2) == "N m/s^2"
    # Times seconds (an integral of e over time): it read m/s^-1.
    assert [unit_of("m", -1), unit_of("m", -2), unit_of("m/s", -1)] == ["m s", "m s^2",
                                                                        "(m/s) s"]


@pytest.mark.parametrize("units, reason", [
    ('["m", "rad"]', "plant.units"),          # two for one loop
    ('[""]', "plant.units"),
    ('[" m"]', "plant.units"),
    ('["a very long unit text"]', "plant.units"),
    ("3", "plant.units"),
    ('["$"]', "must not hold $"),            # matplotlib's math markup
    ('["a|b"]', "must not hold |"),          # a Markdown table's column
])
def test_bad_units_are_refused_in_one_line(units, reason, tmp_path, capsys):
    path = _file(tmp_path, PENDULUM, units)
    assert main(["validate", path]) == 1     # validate's "invalid file"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err and "Traceback" not in err
    assert main(["simulate", path]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err and "Traceback" not in err


def test_units_are_labels_not_part_of_the_fingerprint(tmp_path):
    plain = parse_experiment(Path(_file(tmp_path, PENDULUM, None)).read_text(), "a.toml")
    labelled = parse_experiment(Path(_file(tmp_path, PENDULUM, '["m"]')).read_text(), "a.toml")
    assert plain.fingerprint == labelled.fingerprint
    assert labelled.config["plant"]["units"] == ["m"]


def test_the_examples_are_in_rad_and_the_api_checks_units():
    plant, ctrls = get_example("example2")
    assert plant.units == ("rad", "rad")
    res = simulate(plant, ctrls, 0.05)
    assert _labels(res)["tracking"] == ["loop 1 [rad]", "loop 2 [rad]"]
    with pytest.raises(ParameterError, match="one unit per loop"):
        plant.with_changes(units=("m",))
    with pytest.raises(ParameterError, match="a sequence of one unit per loop"):
        plant.with_changes(units="m")


def test_saved_traces_carry_each_loop_s_unit(tmp_path):
    from fvsafc.simulation.export import harness_columns, load_saved, signal_table

    plant, ctrls = get_example("example2")
    res = simulate(plant.with_changes(units=("m", "rad")), ctrls, 0.02)
    _, units = signal_table(res)
    assert (units["x1"], units["x1dot"], units["u1"], units["e2"], units["e2dot"]) == (
        "m", "m/s", "m/s^2", "rad", "rad/s")
    assert units["vnorm1"] == "" and units["time"] == "s"
    # s of (2) is in e's unit; the linear SMC's s = e' + c e in e''s (it was saved as e's).
    from fvsafc.control.controller import linear_smc

    assert (units["s1"], units["s2"]) == ("m", "rad")
    smc = simulate(plant.with_changes(units=("m", "rad")),
                   [linear_smc(10.0, 20.0, c.reference) for c in ctrls], 0.02)
    assert (signal_table(smc)[1]["s1"], signal_table(smc)[1]["s2"]) == ("m/s", "rad/s")
    path = tmp_path / "run.csv"
    res.save(path)
    assert load_saved(path)[1] == units
    bare = simulate(plant.with_changes(units=()), ctrls, 0.02)
    assert {u for k, u in signal_table(bare)[1].items() if k != "time"} == {""}
    # The C harness's flat arrays: x_tau row-major (loop, state), ref (loop, derivative).
    n = 3
    harness = {"x": np.zeros((n, 4)), "x_tau": np.zeros((n, 2, 4)), "ref": np.zeros((n, 2, 3)),
               "lumped": np.zeros((n, 2))}
    _, hu = harness_columns(harness, unit=("m", "rad"))
    assert [hu[f"x_tau[{m}]"] for m in range(8)] == ["m", "m/s", "rad", "rad/s"] * 2
    assert [hu[f"ref[{m}]"] for m in range(6)] == ["m", "m/s", "m/s^2", "rad", "rad/s",
                                                   "rad/s^2"]
    assert [hu["lumped[0]"], hu["lumped[1]"]] == ["m/s^2", "rad/s^2"]
    with pytest.raises(ParameterError, match=r"units\[0\] must not hold \$"):
        plant.with_changes(units=("$x$", "m"))


def test_every_metric_has_a_unit_of_the_loop_it_measures():
    from fvsafc.simulation.metrics import METRIC_NAMES, metric_unit

    # One definition: each MetricSpec unit resolves (a new spelling would raise KeyError).
    units = {name: metric_unit(name, "rad") for name in METRIC_NAMES}
    assert units["rms"] == "rad" and units["rms_edot"] == "rad/s"
    assert units["max_abs_u"] == "rad/s^2" and units["chattering"] == "rad/s^3"
    assert units["energy"] == "rad^2/s^3" and units["max_abs_eps_tail"] == "rad/s^2"
    assert units["settle_e"] == units["reach_time"] == "s"
    assert units["delta"] == "rad" and metric_unit("delta", "m", 1) == "m/s"
    assert metric_unit("rms", "") == "" and metric_unit("settle_s", "") == "s"

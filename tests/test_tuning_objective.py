"""The tuning objective J = sum_i w_i RMS_i: one definition; loops in other units not summed raw.

A cart in m beside a pendulum in rad had J = RMS_1 + RMS_2, metres plus radians, in the tuning
and in the report's ranking. These tests pin the rule (fvsafc.studies.objective), its file key
``[tuning] weights``, and that the tuning, the search and the ranking all apply it.
"""

from __future__ import annotations

import dataclasses

import pytest
import sympy as sp
from conftest import FILE_GAINS  # noqa: E402

from fvsafc.common.errors import ParameterError
from fvsafc.examples.registry import EXAMPLE2_GAINS, Example
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.subject import subject_from_experiment
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.report.plant_report import rms_rank
from fvsafc.studies import tuning
from fvsafc.studies.objective import (
    objective_note,
    objective_text,
    objective_weights,
    weighted_objective,
    weighting,
)
from fvsafc.studies.tuning_search import OVER_BUDGET, penalised_objective

T_TUNE = 1.0


def _cart_pendulum(units=("m", "rad")) -> Plant:
    # Two loops, the first a position in m, the second an angle in rad.
    x1, x1dot, x2, x2dot = state(2)
    x1_tau, _, x2_tau, _ = delayed(2)
    return Plant(name="cart-pendulum", f=(-2 * x1 - x1dot / 2, -9.8 * sp.sin(x2) - x2dot / 5),
                 g=(x2_tau / 5, sp.tanh(x1_tau) / 2), tau=(sp.Rational(1, 10),) * 2,
                 d=(sp.sin(3 * t) / 10, 0), x0=(0.2, 0.0, 0.3, 0.0), units=units)


def _example(units=("m", "rad"), tuning_weights=()) -> Example:
    plant = _cart_pendulum(units)
    return Example("cart-pendulum", "test plant", lambda variant, **options: plant, ("nominal",),
                   {}, (sp.sin(t) / 5, sp.cos(t) / 4), (-1.0, 0.0, 1.0), 1.0, EXAMPLE2_GAINS,
                   tuning_weights=tuple(tuning_weights))


# ----------------------------------------------------------------------------- the rule
def test_one_unit_keeps_the_paper_sum_to_the_last_bit():
    rms = (0.1234567890123, 0.0987654321987)
    w = objective_weights(("rad", "rad"), (), ())
    assert w == (1.0, 1.0) and weighting(("rad", "rad")) == "sum"
    assert weighted_objective(rms, w) == rms[0] + rms[1]
    assert objective_text(w, ("rad", "rad"), "sum") == "J = sum RMS"


def test_loops_in_other_units_are_scaled_by_fvsafc_s_rms():
    w = objective_weights(("m", "rad"), (0.02, 0.5))
    assert w == (1 / 0.02, 1 / 0.5) and weighting(("m", "rad")) == "fvsafc_rms"
    # FVSAFC's own run scores one per loop; halving loop 1's error counts as much as loop 2's.
    assert weighted_objective((0.02, 0.5), w) == pytest.approx(2.0, rel=1e-15)
    assert weighted_objective((0.01, 0.5), w) == pytest.approx(
        weighted_objective((0.02, 0.25), w), rel=1e-15)
    assert objective_text(w, ("m", "rad"), "fvsafc_rms") == "J = sum RMS_i / RMS_i(FVSAFC)"


def test_given_weights_win_and_are_checked():
    assert objective_weights(("m", "rad"), (0.02, 0.5), (2.0, 0.5)) == (2.0, 0.5)
    assert weighting(("m", "rad"), (2.0, 0.5)) == "given"
    assert objective_text((2.0, 0.5), ("m", "rad"), "given") == "J = 2/m RMS_1 + 0.5/rad RMS_2"
    with pytest.raises(ParameterError, match="one weight per loop"):
        objective_weights(("m", "rad"), (), (1.0,))
    with pytest.raises(ParameterError, match=r"entry 2 must be finite and > 0, got 0\.0"):
        objective_weights(("m", "rad"), (), (1.0, 0.0))


def test_a_loop_without_scale_asks_for_weights():
    with pytest.raises(ParameterError, match=r"loop 2's RMS there is 0\.0: give \[tuning\]"):
        objective_weights(("m", "rad"), (0.02, 0.0))


def test_the_search_objective_applies_the_weights():
    run = ([0.02, 0.5], [1.0, 2.0])
    assert penalised_objective(run, [5.0, 5.0]) == (0.52, True)
    value, ok = penalised_objective(run, [5.0, 5.0], [50.0, 2.0])
    assert ok and value == pytest.approx(2.0, rel=1e-15)
    # Over budget the penalty ignores the weights: feasibility first, then the excess.
    assert penalised_objective(run, [0.5, 5.0], [50.0, 2.0])[0] == OVER_BUDGET * 2.0


# ----------------------------------------------------------------------------- the ranking
def test_the_ranking_weights_the_loops():
    # Raw sums rank a first (0.3 + 0.03 < 0.1 + 0.3); in FVSAFC-RMS, b loses less.
    results = [{"controller": "fvsafc", "rms": [0.1, 0.1]},
               {"controller": "a", "rms": [0.3, 0.03]},
               {"controller": "b", "rms": [0.1, 0.3]}]
    raw = rms_rank({"results": results, "tuning": {}})
    assert raw["order"] == ["fvsafc", "a", "b"]
    weighted = rms_rank({"results": results, "tuning": {},
                         "objective": {"weights": [10.0, 10.0], "text": "x"}})
    assert weighted["scores"]["b"] == pytest.approx(4.0) and weighted["objective"] == "x"
    loop_1_heavy = rms_rank({"results": results, "tuning": {},
                             "objective": {"weights": [100.0, 1.0], "text": "x"}})
    assert loop_1_heavy["order"] == ["fvsafc", "b", "a"]


# ----------------------------------------------------------------------------- the tuning
@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    root = tmp_path_factory.mktemp("tuning")
    ex = _example()
    return ex, root, tuning.tune(ex, "linear-smc", t_final=T_TUNE, cache_dir=root)


def test_a_mixed_unit_tuning_scores_in_fvsafc_rms(mixed):
    ex, _, result = mixed
    fvsafc = tuning.tune(ex, "fvsafc", t_final=T_TUNE, cache_dir=mixed[1])
    assert result.weighting == "fvsafc_rms"
    assert result.weights == pytest.approx([1 / r for r in fvsafc.rms], rel=1e-15)
    assert result.objective == weighted_objective(result.rms, result.weights)
    assert fvsafc.objective == pytest.approx(2.0, rel=1e-12)
    assert result.objective != pytest.approx(sum(result.rms), rel=1e-3)


def test_weights_given_or_units_changed_re_tune(mixed, tmp_path):
    ex, _, result = mixed
    given = tuning.tune(_example(tuning_weights=(1.0, 1.0)), "linear-smc", t_final=T_TUNE,
                        cache_dir=tmp_path)
    assert (given.weighting, given.weights) == ("given", [1.0, 1.0])
    assert given.fingerprint != result.fingerprint
    assert given.objective == weighted_objective(given.rms, (1.0, 1.0))
    same = tuning.tune(_example(units=("m", "m")), "linear-smc", t_final=T_TUNE,
                       cache_dir=tmp_path)
    assert (same.weighting, same.weights) == ("sum", [1.0, 1.0])
    assert same.objective == same.rms[0] + same.rms[1]


# ----------------------------------------------------------------------------- the file
FILE = """
[experiment]
name = "cart-pendulum"
[plant]
loops = 2
f = ["-2*x1 - 0.5*x1dot", "-9.8*sin(x2) - 0.2*x2dot"]
g = ["0.2*x2_tau", "0.5*tanh(x1_tau)"]
tau = ["0.1", "0.1"]
x0 = [0.2, 0.0, 0.3, 0.0]
units = ["m", "rad"]
[controller]
reference = ["0.2*sin(t)", "0.25*cos(t)"]
""" + FILE_GAINS


def test_the_file_s_weights_reach_the_study():
    exp = parse_experiment(FILE + "[tuning]\nweights = [2.0, 0.5]\n", "cp.toml")
    assert exp.tuning == {"weights": [2.0, 0.5]}
    assert subject_from_experiment(exp).tuning_weights == (2.0, 0.5)
    plain = parse_experiment(FILE, "cp.toml")
    assert plain.tuning is None and subject_from_experiment(plain).tuning_weights == ()
    # They change no run: the sweep store's fingerprint is the same.
    assert exp.fingerprint == plain.fingerprint
    assert dataclasses.replace(exp, tuning=None) == plain


@pytest.mark.parametrize("table, message", [
    ("weights = [1.0]", "tuning.weights: must have 2 entries, got 1"),
    ("weights = [1.0, 0.0]", r"tuning.weights\[1\]: must be > 0, got 0"),
    ("weights = [1.0, -2]", r"tuning.weights\[1\]: must be > 0, got -2"),
    ("weights = [1.0, nan]", r"tuning.weights\[1\]: must be finite"),
    ("weights = [1.0, 'a']", r"tuning.weights\[1\]: must be a number"),
    # Subnormal once multiplied by an RMS: J lost its digits and the tuned gains moved.
    ("weights = [1e-320, 1.0]", r"tuning.weights\[0\]: must lie in \[1e-100, 1e\+100\].*1e-320"),
    ("weights = [1.0, 1e101]", r"tuning.weights\[1\]: must lie in .*got 1e\+101"),
    ("weight = [1.0, 1.0]", r"tuning: unknown key\(s\) \['weight'\]"),
    ("", "tuning.weights: missing"),
])
def test_bad_weights_are_one_line_naming_the_key(table, message):
    with pytest.raises(ExperimentError, match=message) as info:
        parse_experiment(FILE + "[tuning]\n" + table + "\n", "cp.toml")
    assert "\n" not in str(info.value)


def test_the_search_and_the_grid_minimise_the_weighted_j(tmp_path, monkeypatch):
    # The search gets the weights (it had ranked its points by the raw sum) ...
    seen = {}
    real = tuning.search

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(tuning, "search", spy)
    ex = _example()
    result = tuning.tune(ex, "gd-fuzzy", t_final=T_TUNE, cache_dir=tmp_path)
    assert seen["weights"] == pytest.approx(result.weights) and result.weighting == "fvsafc_rms"
    # ... and so does the grid procedure, asked for on a plant of one's own.
    grid = tuning.tune(ex, "linear-smc", t_final=T_TUNE, cache_dir=tmp_path,
                       procedure="grid-per-loop")
    assert grid.weights == result.weights
    assert grid.objective == weighted_objective(grid.rms, grid.weights)


def test_a_loop_fvsafc_tracks_almost_exactly_is_said_to_decide_j():
    # A regulation loop starting at its reference: FVSAFC's RMS 2.2e-6 rad, weight 4.5e5.
    w = objective_weights(("m", "rad"), (0.02, 2.2e-6))
    note = objective_note(w, ("m", "rad"), "fvsafc_rms")
    assert note.startswith("loop 2 weighs 4.55e+05/rad in J: FVSAFC's RMS there is 2.2e-06 rad")
    assert note.endswith("give [tuning] weights")
    assert objective_note(objective_weights(("m", "rad"), (0.02, 2e-5)), ("m", "rad"),
                          "fvsafc_rms") == ""          # within 1e3 of each other
    assert objective_note((1.0, 1e6), ("m", "rad"), "given") == ""   # the user's choice


def test_given_unit_weights_on_other_units_are_not_called_the_plain_sum():
    assert objective_text((1.0, 1.0), ("m", "rad"), "given") == "J = 1/m RMS_1 + 1/rad RMS_2"


def test_validate_states_the_study_objective_only_for_a_file_a_study_takes(tmp_path, capsys):
    # A linear-smc file was told its "study objective", though compare, report and bound
    # refuse that kind.
    import json

    from fvsafc.cli import main

    path = tmp_path / "cp.toml"
    path.write_text(FILE)
    assert main(["validate", str(path)]) == 0
    assert "study objective: J = " in capsys.readouterr().out
    path.write_text(FILE.split("[controller]")[0] + '[controller]\nkind = "linear-smc"\n'
                    'reference = ["0.2*sin(t)", "0.25*cos(t)"]\nc = 5\nK = 40\nPhi = 0.1\n')
    assert main(["validate", str(path)]) == 0
    assert "study objective" not in capsys.readouterr().out
    assert main(["validate", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["tuning"] is None

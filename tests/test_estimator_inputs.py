"""The states the fuzzy estimators read: full or per-loop basis, in files and the API, the rule
count and its cost printed, and the warning for a large full-state basis (issue 16)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvsafc.cli import main
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import fvsafc_controller
from fvsafc.control.estimator_inputs import estimator_inputs, loop_basis, rules_per_estimator
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.params import FVSAFCParams
from fvsafc.control.registry import build_controllers as registry_controllers
from fvsafc.examples.registry import EXAMPLES
from fvsafc.experiments.build import build, initial_weights, n_rules
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.subject import subject_from_experiment
from fvsafc.experiments.toml_writer import config_document, dumps_toml
from fvsafc.simulation.budget import run_seconds, typical_run_seconds
from fvsafc.simulation.simulator import simulate

ROOT = Path(__file__).resolve().parents[1]
COUPLED = ROOT / "analysis" / "plants" / "coupled.toml"
FOUR = ROOT / "tests" / "data" / "four_masses.toml"


def _with_basis(path: Path, value: str) -> str:
    """The file's text with ``basis = value`` in its [controller] table."""
    text = path.read_text()
    assert text.count('kind = "fvsafc"\n') == 1
    return text.replace('kind = "fvsafc"\n', f'kind = "fvsafc"\nbasis = {value}\n')


def _write(tmp_path: Path, path: Path, value: str) -> str:
    out = tmp_path / f"{path.stem}_basis.toml"
    out.write_text(_with_basis(path, value))
    return str(out)


# --------------------------------------------------------------------------- the choice
def test_full_and_loop_inputs_of_two_loops():
    assert estimator_inputs("full", 2) == ((0, 1, 2, 3), (0, 1, 2, 3))
    assert estimator_inputs("loop", 2) == ((0, 1), (2, 3))
    assert estimator_inputs([[3, 0], [1, 2]], 2) == ((3, 0), (1, 2))
    assert rules_per_estimator(3, estimator_inputs("full", 4)) == 6561
    assert rules_per_estimator(3, estimator_inputs("loop", 4)) == 9


def test_loop_basis_takes_the_rows_of_the_listed_states_and_keeps_the_full_one():
    full = FuzzyBasis(np.array([[-1.0, 0, 1], [-2, 0, 2], [-3, 0, 3], [-4, 0, 4]]), 1.0)
    assert loop_basis(full, (0, 1, 2, 3)) is full
    sub = loop_basis(full, (3, 1))
    np.testing.assert_array_equal(sub.centres, [[-4.0, 0, 4], [-2, 0, 2]])
    assert sub.n_rules == 9


@pytest.mark.parametrize("inputs, bad", [((2, 3), 2), ((-1, 0), -1), ((1.5, 0), 1.5)])
def test_loop_basis_refuses_an_index_that_is_not_a_row_of_the_basis(inputs, bad):
    # A two-row basis with a second loop's (2, 3) raised numpy's IndexError, and -1 took the
    # last row silently.
    two = FuzzyBasis.uniform(2)
    with pytest.raises(ParameterError) as err:
        loop_basis(two, inputs)
    assert str(err.value).startswith(f"loop_basis: state index {bad!r} of {list(inputs)} is not "
                                     f"a row of the basis, which has 2"), err.value


@pytest.mark.parametrize("basis,reason", [
    ("per-loop", "must be one of ['full', 'loop']"),
    ([[0, 1]], "one list of state indices per loop (2 lists)"),
    ([[0, 4], [2, 3]], "state index 4 out of range 0..3"),
    ([[0, -1], [2, 3]], "state index -1 out of range 0..3"),
    ([[0, 1], [3, 3]], "state index 3 given twice"),
    ([[0, 1], []], "needs at least one state index"),
    ([[0, 1], [2]], "every loop must read the same number of states"),
    ([[0, 1.0], [2, 3]], "state indices are integers, got 1.0"),
    ([[0, True], [2, 3]], "state indices are integers, got True"),
])
def test_bad_choices_are_refused_in_one_line_naming_the_value(basis, reason):
    with pytest.raises(ParameterError) as info:
        estimator_inputs(basis, 2)
    assert reason in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("value,reason", [
    ('"loops"', "controller.basis: must be one of ['full', 'loop'], got 'loops'"),
    ("[[0, 1], [2, 9]]", "controller.basis: loop 2 reads [2, 9]: state index 9 out of range "
                         "0..3 (x = x1, x1dot, x2, x2dot)"),
    ("[[0, 1], [1, 1]]", "controller.basis: loop 2 reads [1, 1]: state index 1 given twice"),
    ("[0, 1]", "controller.basis: must be one of ['full', 'loop'] or an array of one array"),
])
def test_a_file_with_a_bad_basis_is_refused_naming_key_and_value(tmp_path, capsys, value,
                                                                 reason):
    with pytest.raises(ExperimentError) as info:
        parse_experiment(_with_basis(COUPLED, value), "c.toml")
    assert str(info.value).startswith("c.toml: ") and reason in str(info.value)
    path = _write(tmp_path, COUPLED, value)
    assert main(["validate", path]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "controller.basis" in err


def test_the_full_basis_is_the_default_and_keeps_the_fingerprint():
    plain = parse_experiment(COUPLED.read_text(), "c.toml")
    full = parse_experiment(_with_basis(COUPLED, '"full"'), "c.toml")
    listed = parse_experiment(_with_basis(COUPLED, "[[0, 1, 2, 3], [0, 1, 2, 3]]"), "c.toml")
    loop = parse_experiment(_with_basis(COUPLED, '"loop"'), "c.toml")
    assert "basis" not in plain.config["controller"]
    assert plain.fingerprint == full.fingerprint == listed.fingerprint != loop.fingerprint
    ctrl = build(plain.config).controllers
    assert [c.f_inputs for c in ctrl] == [(0, 1, 2, 3)] * 2 and n_rules(build(plain.config)) == 81


# --------------------------------------------------------------------------- runs
def test_a_two_loop_file_with_the_loop_basis_runs_as_the_api_builds_it(tmp_path, capsys):
    exp = parse_experiment(_with_basis(COUPLED, '"loop"'), "c.toml")
    b = build(exp.config)
    assert n_rules(b) == 9
    assert [(c.f_inputs, c.g_inputs) for c in b.controllers] == [((0, 1), (0, 1)),
                                                                  ((2, 3), (2, 3))]
    # The API path: the same plant, each loop's controller built by hand on its own states.
    c = exp.config["controller"]
    by_hand = []
    for i, gains in enumerate(c["loop"]):
        own = (2 * i, 2 * i + 1)
        by_hand.append(fvsafc_controller(
            FVSAFCParams.from_flat(**gains), b.controllers[i].reference,
            basis=FuzzyBasis.uniform(2, centres=c["centres"], width=c["width"]),
            f_inputs=own, g_inputs=own))
    w = initial_weights(0, 2, 9)
    ours = simulate(b.plant, list(b.controllers), 0.5, seed=0, weights=w, throw=True)
    api = simulate(b.plant, by_hand, 0.5, seed=0, weights=w, throw=True)
    for name in ("x", "u", "s", "fhat", "ghat", "v_norm"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(api, name))
    assert ours.metrics.rms == api.metrics.rms
    # A loop reading the other loop's states is another controller: the comparison can fail.
    swapped = [fvsafc_controller(FVSAFCParams.from_flat(**c["loop"][i]), ctl.reference,
                                 basis=ctl.basis_f, f_inputs=(2 - 2 * i, 3 - 2 * i),
                                 g_inputs=(2 - 2 * i, 3 - 2 * i))
               for i, ctl in enumerate(b.controllers)]
    other = simulate(b.plant, swapped, 0.5, seed=0, weights=w, throw=True)
    assert not np.array_equal(other.u, ours.u)
    # simulate FILE reports the rules, and its run is the one above.
    path = _write(tmp_path, COUPLED, '"loop"')
    assert main(["simulate", path, "--t-final", "0.5", "--json"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["rules"]["basis"] == "loop" and d["rules"]["rules_per_estimator"] == 9
    assert d["rules"]["weights"] == 2 * 2 * 9 and d["rules"]["expected_seconds"] > 0
    assert d["rms"] == list(ours.metrics.rms) and "warning" not in cap.err


def test_a_study_of_the_file_and_the_registry_take_the_same_basis():
    exp = parse_experiment(_with_basis(COUPLED, '"loop"'), "c.toml")
    subject = subject_from_experiment(exp)
    assert subject.inputs == ((0, 1), (2, 3))
    ctrls = registry_controllers(subject, "fvsafc", {})
    assert [c.basis_f.n_rules for c in ctrls] == [9, 9]
    assert [c.g_inputs for c in ctrls] == [(0, 1), (2, 3)]
    built = build(exp.config).controllers
    for a, b in zip(ctrls, built):
        np.testing.assert_array_equal(a.basis_f.centres, b.basis_f.centres)
        assert a.adaptation_params == b.adaptation_params
    # On a built-in example the same keyword, the paper's full basis without it.
    ex = EXAMPLES["example1"]
    assert registry_controllers(ex, "fvsafc", {})[0].basis_f.n_rules == 81
    loop = registry_controllers(ex, "gd-fuzzy", {"c": 2, "K": 5, "Phi": 0.1, "gamma": 1},
                                basis="loop")
    assert [c.f_inputs for c in loop] == [(0, 1), (2, 3)] and loop[1].basis_f.n_rules == 9
    np.testing.assert_array_equal(loop[0].basis_f.centres, [[-1.5, 0.0, 1.5]] * 2)


# --------------------------------------------------------------------------- the warning
def test_a_four_loop_full_basis_warns_once_and_the_loop_basis_does_not(tmp_path, capsys):
    assert main(["validate", str(FOUR)]) == 0
    cap = capsys.readouterr()
    lines = [x for x in cap.err.splitlines() if "warning" in x]
    assert len(lines) == 1 and cap.err.count("\n") == 1
    assert "6,561 rules per estimator (3^8)" in lines[0] and 'basis = "loop"' in lines[0]
    assert "52,488 weights" in lines[0] and "expected ~" in lines[0]
    assert "basis full: 6,561 rules per estimator (3 sets on 8 states)" in cap.out
    # --json keeps stdout one JSON object; the warning still goes to stderr.
    assert main(["validate", str(FOUR), "--json"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["controller"]["rules"]["rules_per_estimator"] == 6561
    assert d["controller"]["rules"]["flops_per_step"] > 8 * 6561   # the rules dominate
    assert cap.err.count("6,561 rules") == 1
    path = _write(tmp_path, FOUR, '"loop"')
    assert main(["validate", path, "--json"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert cap.err == "" and d["controller"]["rules"]["rules_per_estimator"] == 9
    assert d["controller"]["rules"]["weights"] == 4 * 2 * 9
    # The expected time follows the rules: the full basis costs several times the loop one.
    full = json.loads(_run_json(capsys, ["validate", str(FOUR), "--json"]))
    assert full["run"]["expected_seconds"] > 5 * d["run"]["expected_seconds"]
    # The README's rule-growth table shows these counts (it had kept an older flop count).
    readme = (ROOT / "README.md").read_text()
    for row, counted in (("| full (default) | 6,561 | 52,488 |", full),
                         ('| `basis = "loop"` | 9 | 72 |', d)):
        flops = counted["controller"]["rules"]["flops_per_step"]
        assert f"{row} {flops:,} |" in readme, (row, flops)


def _run_json(capsys, argv) -> str:
    assert main(argv) == 0
    return capsys.readouterr().out


def test_the_warning_threshold_is_on_the_rule_count(tmp_path, capsys):
    # 3 loops of 3 sets: 729 rules, under the threshold; 4 sets: 4096, over it.
    text = FOUR.read_text()
    three = (text.replace("loops = 4", "loops = 3")
             .replace(', "-kc*x4 - 0.3*x4^3 - 0.5*x4dot"]', "]")
             .replace('"0.4*(x2_tau - 2*x3_tau + x4_tau)", "0.4*(x3_tau - x4_tau)"]',
                      '"0.4*(x2_tau - x3_tau)"]')
             .replace(',\n       "0.3 + 0.1*cos(2*t)"]', "]")
             .replace(', "0.2*cos(3*t)"]', "]")
             .replace(", -0.1, 0.0]", "]")
             .replace(', "0.2*cos(t)"]', "]"))
    small = tmp_path / "three.toml"
    small.write_text(three)
    assert main(["validate", str(small)]) == 0
    cap = capsys.readouterr()
    assert "729 rules per estimator" in cap.out and cap.err == ""
    big = tmp_path / "three4.toml"
    big.write_text(three.replace('kind = "fvsafc"', 'kind = "fvsafc"\n'
                                                    'centres = [-1.5, -0.5, 0.5, 1.5]'))
    assert main(["validate", str(big)]) == 0
    err = capsys.readouterr().err
    assert "4,096 rules per estimator (4^6)" in err and "(16 rules per estimator" in err


def test_a_loop_basis_over_the_threshold_is_told_to_use_fewer_sets(tmp_path, capsys):
    # One loop of 60 sets: 3,600 rules on its own two states. The warning told the user to
    # set basis = "loop", which gives the same 3,600.
    from conftest import one_loop_file

    centres = ", ".join(f"{-3 + 0.1 * j:.1f}" for j in range(60))
    text = one_loop_file().replace("[controller]", f"[controller]\ncentres = [{centres}]")
    path = tmp_path / "many.toml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 0
    err = capsys.readouterr().err
    assert "3,600 rules per estimator (60^2)" in err and 'basis = "loop"' not in err
    # 44^2 = 1,936 <= 2,000 < 45^2 = 2,025.
    assert "at most 44 on 2 inputs stay within 2,000 rules" in err


@pytest.mark.parametrize("loops,rules", [(1, 9), (2, 81), (4, 9), (4, 6561), (4, 65_536),
                                         (2, 2_560_000)])
def test_the_expected_time_stays_under_the_ceiling_that_refuses_runs(loops, rules):
    size = {"n_loops": loops, "n_steps": 5000, "substeps": 1, "n_rules": rules}
    assert 0 < typical_run_seconds(**size) <= run_seconds(**size)
    # More rules never cost less, across the cache tiers too.
    assert typical_run_seconds(**{**size, "n_rules": 2 * rules}) > typical_run_seconds(**size)


@pytest.mark.parametrize("value", ['"loop"', "[[1, 0], [3, 2]]"])
def test_a_case_written_back_as_a_file_keeps_its_basis(value):
    exp = parse_experiment(_with_basis(COUPLED, value), "c.toml")
    doc = config_document(exp.config, name="replay")
    again = parse_experiment(dumps_toml(doc), "replay.toml")
    assert again.config["controller"]["basis"] == exp.config["controller"]["basis"]
    assert again.fingerprint == exp.fingerprint


@pytest.mark.parametrize("word", ["loop", "full"])
def test_a_one_loop_file_is_described_by_its_own_word(word, tmp_path, capsys):
    # With one loop "full" and "loop" are the same two states; validate and simulate printed
    # "basis full" for a file that said "loop".
    path = _write(tmp_path, ROOT / "analysis" / "plants" / "pendulum.toml", f'"{word}"')
    assert main(["validate", path, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["controller"]["rules"]["basis"] == word
    assert main(["validate", path]) == 0
    assert f"basis {word}: 9 rules per estimator (3 sets on 2 states)" in capsys.readouterr().out
    assert main(["simulate", path, "--t-final", "0.05", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["rules"]["basis"] == word and "_basis" not in d

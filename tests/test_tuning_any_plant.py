"""Tuning for any plant: two plants of one's own (not the paper's) get every baseline tuned by
the search procedure, within FVSAFC's max |u| budget, deterministically, cached by a fingerprint
that follows the plant; the surface design on the linearised loop places the poles it claims."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.registry import CONTROLLERS, build_controllers
from fvsafc.control.surface_design import linearised_error_dynamics, surface_design
from fvsafc.control.tuning_grid import LAYER_POLE
from fvsafc.design.margins import linear_robustness
from fvsafc.examples.registry import EXAMPLE2_GAINS, EXAMPLES, Example
from fvsafc.model.plant import Plant, delayed, state, t
from fvsafc.simulation.simulator import simulate
from fvsafc.studies import tuning, tuning_search
from fvsafc.studies.compare import compare, format_linear_checks, format_tuning_table
from fvsafc.studies.controllers import controllers_for
from fvsafc.studies.tuning_search import SearchAxis, SearchSettings, search

#: Short horizon of the tuning runs in these tests (s).
T_TUNE = 1.0
#: The controllers that are searched (a grid with axes).
SEARCHED = [name for name, spec in CONTROLLERS.items() if spec.grid.axes]


def _pendulum(tau=sp.Rational(1, 5) + sp.sin(t) ** 2 / 10) -> Plant:
    # One loop with a time-varying delay: the damped pendulum of the README.
    x1, x1dot = state(1)
    x1_tau, _ = delayed(1)
    return Plant(name="damped-pendulum", f=(-9.8 * sp.sin(x1) - 0.2 * x1dot,),
                 g=(0.5 * sp.tanh(x1_tau),), tau=(tau,), d=(sp.sin(3 * t) / 10,), x0=(0.5, 0.0))


def _coupled() -> Plant:
    # Two loops coupled by a spring and through the delayed rate of loop 2.
    x1, x1dot, x2, x2dot = state(2)
    x1_tau, _, x2_tau, x2dot_tau = delayed(2)
    half, three_halves = sp.Rational(1, 2), sp.Rational(3, 2)
    return Plant(
        name="coupled-masses",
        f=(-4 * x1 - half * x1dot + three_halves * (x2 - x1),
           -3 * sp.sin(x2) - sp.Rational(3, 10) * x2dot + three_halves * (x1 - x2)),
        g=(sp.Rational(3, 10) * sp.sin(x1_tau) + sp.Rational(1, 5) * x2dot_tau,
           sp.Rational(2, 5) * sp.tanh(x2_tau)),
        tau=(sp.Rational(1, 20) + sp.sin(t) ** 2 / 20, sp.Rational(1, 10) + sp.cos(2 * t) / 50),
        d=(sp.sin(2 * t) / 10, sp.cos(t) / 10), x0=(0.3, 0.0, -0.2, 0.0))


def _example(name: str, plant: Plant, references, gains) -> Example:
    """A plant of one's own as the study sees it (as built from an experiment file)."""
    return Example(name, f"test plant {name}", lambda variant, **options: plant, ("nominal",),
                   {}, tuple(references), (-1.0, 0.0, 1.0), 1.0, tuple(gains))


def pendulum_example(**plant_changes) -> Example:
    return _example("damped-pendulum", _pendulum(**plant_changes), (sp.sin(t) / 4,),
                    (EXAMPLE2_GAINS[0],))


def coupled_example() -> Example:
    return _example("coupled-masses", _coupled(), (sp.sin(t) / 5, sp.cos(t) / 5), EXAMPLE2_GAINS)


PLANTS = {"damped-pendulum": pendulum_example, "coupled-masses": coupled_example}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """Every controller tuned on both plants, once for the module."""
    root = tmp_path_factory.mktemp("tuning")
    out = {}
    for key, make in PLANTS.items():
        ex = make()
        out[key] = (ex, {name: tuning.tune(ex, name, t_final=T_TUNE, cache_dir=root)
                         for name in CONTROLLERS}, root)
    return out


# ----------------------------------------------------------------------------- the procedure
@pytest.mark.parametrize("plant", PLANTS)
def test_every_searched_baseline_is_tuned_within_the_budget(tuned, plant):
    ex, results, _ = tuned[plant]
    budget = tuning.budget(ex, t_final=T_TUNE)
    assert results["fvsafc"].max_abs_u == pytest.approx(list(budget), rel=1e-12)
    assert results["fvsafc"].n_simulations == 1
    for name in SEARCHED:
        r = results[name]
        assert r.procedure == tuning.SEARCH_PROCEDURE and r.example == ex.name
        assert r.budget == list(budget)
        assert len(r.gains) == ex.n_loops and all(r.gains)
        for u, b in zip(r.max_abs_u, r.budget):
            assert u <= b, (name, u, b)
        assert all(r.feasible), name
        assert 1 <= r.n_simulations <= r.search["max_simulations"] \
            <= tuning.SEARCH_SETTINGS.max_evaluations + len(r.search["start_points"])
        assert 1 <= r.search["n_feasible"] <= r.n_simulations
        # The recorded run is the run of the returned gains.
        res = simulate(ex.plant(), build_controllers(ex, name, r.gains), T_TUNE,
                       seed=tuning.TUNING_SEED)
        np.testing.assert_allclose(res.metrics.rms, r.rms, rtol=1e-12)
        np.testing.assert_allclose(res.metrics.max_abs_u, r.max_abs_u, rtol=1e-12)
        assert r.objective == pytest.approx(sum(r.rms), rel=1e-12)
    # fvsafc-tuned starts from the plant's own FVSAFC gains (its grid's identity point).
    tuned_fvsafc = results["fvsafc-tuned"]
    assert tuned_fvsafc.search["start_points"] == [
        {"k_scale": 1.0, "sigma1_scale": 1.0, "sigma2_scale": 1.0}]
    assert tuned_fvsafc.objective <= results["fvsafc"].objective
    assert results["linear-smc"].search["start_points"] == []


@pytest.mark.parametrize("plant", PLANTS)
def test_linear_surfaces_are_placed_on_the_plants_linearised_loops(tuned, plant):
    ex, results, _ = tuned[plant]
    lin = linearised_error_dynamics(ex.plant(), ex.references,
                                    np.linspace(0.0, T_TUNE, tuning.LINEARISATION_SAMPLES))
    for name in ("linear-smc", "gd-fuzzy"):
        r = results[name]
        assert r.search["linearisation"] == [list(ab) for ab in lin]
        for (a, b), g, coords in zip(lin, r.gains, r.coordinates):
            # Inside the layer u feeds back [c K/Phi, c + K/Phi]: the linearised loop has the
            # placed poles -slow_pole, -LAYER_POLE.
            lam = g["K"] / g["Phi"]
            closed = np.array([[0.0, 1.0], [a - g["c"] * lam, b - g["c"] - lam]])
            np.testing.assert_allclose(np.sort(np.linalg.eigvals(closed).real),
                                       [-LAYER_POLE, -coords["slow_pole"]], rtol=1e-8)


def test_the_search_is_deterministic_and_a_cache_hit_does_not_simulate(tuned, tmp_path,
                                                                      monkeypatch):
    ex, results, root = tuned["coupled-masses"]
    for name in ("linear-smc", "gd-fuzzy"):
        again = tuning.tune(coupled_example(), name, t_final=T_TUNE, cache_dir=tmp_path,
                            use_cache=False)
        assert again == results[name]    # a new Example object, the same plant: same result
    monkeypatch.setattr(tuning, "_run", lambda *a, **k: pytest.fail("re-tuned from cache"))
    for name in CONTROLLERS:
        assert tuning.tune(ex, name, t_final=T_TUNE, cache_dir=root) == results[name]
    assert tuning.tuned_gains(ex, "linear-smc", t_final=T_TUNE, cache_dir=root) \
        == results["linear-smc"].gains


def test_a_changed_plant_changes_the_fingerprint(tuned, tmp_path):
    ex, results, root = tuned["damped-pendulum"]
    base = results["linear-smc"]
    # The delay is runtime data of the compiled module, not part of its key: it must still
    # count; so must the references and the FVSAFC gains (they set the budget and the
    # fuzzy baselines' defaults).
    # So must the file's period: a plant run at 2 ms had reused the gains tuned at 1 ms.
    changed = [pendulum_example(tau=sp.Rational(3, 10) + sp.sin(t) ** 2 / 10),
               dataclasses.replace(ex, references=(sp.sin(t) / 3,)),
               dataclasses.replace(ex, paper_gains=(EXAMPLE2_GAINS[1],)),
               dataclasses.replace(ex, run={"dt": 2e-3})]
    prints = {base.fingerprint}
    for other in changed:
        r = tuning.tune(other, "linear-smc", t_final=T_TUNE, cache_dir=root)
        assert r.fingerprint not in prints
        prints.add(r.fingerprint)
    assert len(list(root.glob("damped-pendulum-linear-smc-oracle-*.json"))) == 1 + len(changed)
    # The horizon and the search settings are part of it too.
    assert tuning.tune(ex, "linear-smc", t_final=0.5, cache_dir=tmp_path).fingerprint \
        not in prints
    fewer = SearchSettings(sobol_log2=2, polish_evaluations=3)
    small = tuning.tune(ex, "linear-smc", t_final=T_TUNE, cache_dir=tmp_path, settings=fewer)
    assert small.fingerprint not in prints and small.n_simulations <= 7


# ----------------------------------------------------------------------------- the paper's
def test_the_paper_examples_keep_the_grid_and_a_copy_is_a_plant_of_ones_own():
    assert tuning.tuning_procedure("example1") == tuning.PROCEDURE
    assert tuning.tuning_procedure(EXAMPLES["example2"]) == tuning.PROCEDURE
    assert tuning.tuning_horizon("example2") == tuning.PAPER_TUNING_T_FINAL
    copy = dataclasses.replace(EXAMPLES["example2"])
    assert tuning.tuning_procedure(copy) == tuning.SEARCH_PROCEDURE
    assert tuning.tuning_horizon(copy) == tuning.USER_TUNING_T_FINAL
    assert tuning.tuning_horizon(copy, 2) == 2.0
    with pytest.raises(ParameterError, match="t_final must be > 0"):
        tuning.tuning_horizon(copy, 0.0)


def test_the_registry_object_shares_the_name_s_cache(tmp_path, monkeypatch):
    by_name = tuning.tune("example2", "fvsafc", t_final=0.3, cache_dir=tmp_path)
    monkeypatch.setattr(tuning, "_run", lambda *a, **k: pytest.fail("re-tuned from cache"))
    assert tuning.tune(EXAMPLES["example2"], "fvsafc", t_final=0.3,
                       cache_dir=tmp_path) == by_name


def test_compare_and_controllers_for_take_a_plant_of_ones_own(tuned, tmp_path):
    ex, results, root = tuned["damped-pendulum"]
    loops = controllers_for(ex, "linear-smc", tuning_t_final=T_TUNE, cache_dir=root)
    assert [lp.surface_params for lp in loops] == [(results["linear-smc"].gains[0]["c"],)]
    quick = compare(ex, seeds=1, t_final=0.3, controllers=["linear-smc"],
                    tuning_t_final=T_TUNE, cache_dir=tmp_path,
                    tuning_settings=tuning.QUICK_SEARCH_SETTINGS)
    assert quick.tuning["linear-smc"].search["settings"] \
        == tuning.QUICK_SEARCH_SETTINGS.as_dict()
    assert quick.tuning["linear-smc"].n_simulations \
        <= tuning.QUICK_SEARCH_SETTINGS.max_evaluations
    res = compare(ex, seeds=1, t_final=0.5, controllers=["fvsafc", "linear-smc"],
                  tuning_t_final=T_TUNE, cache_dir=root)
    assert res.example == "damped-pendulum"
    assert res.tuning["linear-smc"] == results["linear-smc"]
    assert res.linear_checks["loops"][0]["c"] == pytest.approx(
        results["linear-smc"].gains[0]["c"], rel=1e-12)


# ----------------------------------------------------------------------------- the parts
def test_linearisation_is_the_delay_free_jacobian_along_the_reference():
    times = np.linspace(0.0, 2.0, 41)
    (a, b), = linearised_error_dynamics(_pendulum(), (sp.sin(t) / 4,), times)
    xd = np.sin(times) / 4
    # d/dq [-9.8 sin q - 0.2 q' + 0.5 tanh q] along q = xd (delayed state := current state).
    assert a == pytest.approx(np.mean(-9.8 * np.cos(xd) + 0.5 / np.cosh(xd) ** 2), rel=1e-12)
    assert b == pytest.approx(-0.2, rel=1e-12)
    (a1, b1), (a2, b2) = linearised_error_dynamics(_coupled(), (sp.sin(t) / 5, sp.cos(t) / 5),
                                                   times)
    assert a1 == pytest.approx(-4 - 1.5 + 0.3 * np.mean(np.cos(np.sin(times) / 5)), rel=1e-12)
    assert b1 == pytest.approx(-0.5, rel=1e-12)   # x2dot_tau is the other loop's rate
    xd2 = np.cos(times) / 5
    assert a2 == pytest.approx(np.mean(-3 * np.cos(xd2) - 1.5 + 0.4 / np.cosh(xd2) ** 2),
                               rel=1e-12)
    assert b2 == pytest.approx(-0.3, rel=1e-12)


@pytest.mark.parametrize("a, b", [(-9.3, -0.2), (25.0, 3.0), (0.0, 0.0)])
@pytest.mark.parametrize("slow", [2.5, 10.0, 40.0])
def test_placement_on_linearised_error_dynamics(a, b, slow):
    d = surface_design("place", poles=(-slow, -LAYER_POLE), error_dynamics=(a, b))
    # k = [c lam, c + lam] makes A - B k = [[0, 1], [a - c lam, b - c - lam]] have the poles.
    assert d.gain == pytest.approx((d.c * d.lam, d.c + d.lam), rel=1e-9)
    char = np.poly([-slow, -LAYER_POLE])          # p^2 + (k2 - b) p + (k1 - a)
    assert d.gain == pytest.approx((char[2] + a, char[1] + b), rel=1e-9)
    assert sorted(d.poles) == pytest.approx([-LAYER_POLE, -slow], rel=1e-9)


def test_a_placement_that_no_linear_surface_realises_is_refused():
    double = surface_design("place", poles=(-4.0, -4.0), error_dynamics=(-5.0, 1.0))
    assert double.gain == pytest.approx((16.0 - 5.0, 8.0 + 1.0), rel=1e-12)
    assert sorted(double.poles) == pytest.approx([-4.0, -4.0], abs=1e-6)
    # k = [c lam, c + lam] needs real c, lam > 0: k2^2 >= 4 k1 and k1 > 0.
    with pytest.raises(ParameterError, match="complex"):
        surface_design("place", poles=(-2.5, -2.5), error_dynamics=(25.0, 3.0))
    with pytest.raises(ParameterError, match="need k1 > 0"):
        surface_design("place", poles=(-2.5, -2.5), error_dynamics=(-9.3, -0.2))


def test_the_search_finds_the_constrained_optimum_within_its_evaluations():
    # Toy tuning: RMS falls with the gain K, max|u| = K; budget 30 on a box [1, 100].
    calls = []

    def evaluate(coords):
        calls.append(coords["K"])
        k = coords["K"]
        return np.array([1.0 / k]), np.array([k])

    space = (SearchAxis("K", 1.0, 100.0, True),)
    settings = SearchSettings(sobol_log2=3, polish_evaluations=20)
    out = search(evaluate, space, (30.0,), settings)
    assert len(calls) == out.n_evaluations <= settings.max_evaluations
    assert len(set(calls)) == len(calls)            # no point simulated twice
    assert out.feasible and out.coords["K"] <= 30.0
    assert out.coords["K"] == pytest.approx(30.0, rel=2e-2)   # the budget is active
    assert out.coords["K"] == max(k for k in calls if k <= 30.0)
    # Nothing feasible: the least excess is kept and flagged.
    none = search(evaluate, space, (0.5,), settings)
    assert not none.feasible and none.coords["K"] == min(calls[len(calls) - none.n_evaluations:])


def test_start_points_are_evaluated_first_at_their_exact_values():
    seen = []

    def evaluate(coords):
        seen.append(dict(coords))
        return np.array([abs(coords["a"] - 1.0) + 1.0]), np.array([0.0])

    space = (SearchAxis("a", 0.5, 2.0, True), SearchAxis("b", 0.25, 16.0, True))
    out = search(evaluate, space, (1.0,), SearchSettings(sobol_log2=2, polish_evaluations=4),
                 start_points=[{"a": 1.0, "b": 1.0}])
    assert seen[0] == {"a": 1.0, "b": 1.0}             # exactly, not through log/exp
    assert out.coords["a"] == 1.0 and out.objective == 1.0
    assert space[1].value(space[1].unit(3.0)) == pytest.approx(3.0, rel=1e-12)
    with pytest.raises(ParameterError, match="outside the box"):
        search(evaluate, space, (1.0,), start_points=[{"a": 3.0, "b": 1.0}])


def test_penalty_ranks_every_feasible_point_first():
    pen = tuning_search.penalised_objective
    feasible, ok = pen((np.array([5.0, 5.0]), np.array([1.0, 2.0])), (1.0, 2.0))
    assert ok and feasible == 10.0
    over, ok = pen((np.array([0.0, 0.0]), np.array([1.1, 2.0])), (1.0, 2.0))
    worse, _ = pen((np.array([0.0, 0.0]), np.array([1.0, 3.0])), (1.0, 2.0))
    assert not ok and feasible < over < worse < pen(None, (1.0, 2.0))[0]


def test_a_loop_driven_only_by_another_loop_s_delayed_state_gets_no_plant_path_check():
    # g_1 holds only loop 2's delayed state: loop 1's own path has no delay (a = b = 0), so its
    # plant-path margin is not computed (it was a ParameterError that aborted compare and the
    # report at their last stage); loop 2 keeps its own delayed coupling and its check.
    x1, x1dot, x2, x2dot = state(2)
    x1_tau, _, x2_tau, _ = delayed(2)
    plant = Plant(name="cross", f=(-x1, -x2),
                  g=(sp.Rational(3, 10) * sp.sin(x2_tau),
                     sp.Rational(3, 10) * sp.sin(x1_tau) + sp.Rational(1, 10) * x2_tau),
                  tau=(sp.Rational(1, 5), sp.Rational(1, 5)), d=(0, 0), x0=(0.5, 0.0, 0.2, 0.0))
    ex = _example("cross", plant, (sp.sin(t) / 4, sp.Integer(0)), EXAMPLE2_GAINS)
    checks = linear_robustness(ex, dict(c=2.0, K=5.0, Phi=0.1), t_final=2.0)
    one, two = checks["loops"]
    assert one["coupling"] == [0.0, 0.0] and one["plant"] is None
    assert two["coupling"][0] == pytest.approx(0.1, rel=1e-12) and two["coupling"][1] == 0.0
    assert two["plant"]["coupling"] == two["coupling"]
    table = format_linear_checks(types.SimpleNamespace(linear_checks=checks, t_final=2.0))
    rows = [line for line in table.splitlines() if line.startswith("| 1 ") or
            line.startswith("| 2 ")]
    assert rows[0].endswith("| no own delayed state |")
    assert "no own delayed state" not in rows[1]


@pytest.mark.parametrize("example, own", [("example1", "paper"), ("damped-pendulum", "the file's")])
def test_the_tuning_table_names_whose_gains_an_untuned_controller_runs(example, own):
    untuned = types.SimpleNamespace(gains=[{}, {}], max_abs_u=[1.0, 2.0], budget=[1.0, 2.0],
                                    at_grid_edge=[(), ()], shared_fallback=False,
                                    objective=0.1, n_simulations=0)
    table = format_tuning_table(types.SimpleNamespace(
        example=example, tuning={"fvsafc": untuned}, objective_weights=(), units=(),
        weighting="sum"))
    assert f"| fvsafc | {own} | {own} | 0.1 |" in table


def test_a_hand_edited_cache_is_tuned_again_not_trusted(tuned, tmp_path, capsys):
    # The cache's fingerprint names what was tuned, not what the file holds: gains and a
    # claimed max |u| edited by hand had been used as they were.
    import json

    ex, results, _ = tuned["damped-pendulum"]
    first = tuning.tune(ex, "linear-smc", t_final=T_TUNE, cache_dir=tmp_path)
    (path,) = tmp_path.glob("damped-pendulum-linear-smc-*.json")
    data = json.loads(path.read_text())
    data["gains"][0]["K"] *= 10
    data["max_abs_u"] = [1.0]
    path.write_text(json.dumps(data))
    again = tuning.tune(ex, "linear-smc", t_final=T_TUNE, cache_dir=tmp_path)
    assert again == first
    assert "does not match its content digest" in capsys.readouterr().err
    assert json.loads(path.read_text())["gains"] == json.loads(json.dumps(first.gains))


def test_a_budget_run_that_diverges_is_one_refusal_naming_the_file_s_gains(monkeypatch):
    # It was a RuntimeError with a traceback, and said "paper's gains" of a user file.
    ex = pendulum_example()
    tuning._budget_cached.cache_clear()
    monkeypatch.setattr(tuning, "_run", lambda *a, **k: None)
    with pytest.raises(tuning.TuningFailed, match="fvsafc with the file's gains.*diverged"):
        tuning.budget(ex, t_final=T_TUNE)
    assert issubclass(tuning.TuningFailed, ParameterError)
    tuning._budget_cached.cache_clear()

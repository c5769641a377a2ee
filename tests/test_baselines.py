"""Baselines: surface design against the analytic double-integrator results, every named
controller on both examples, the registries (controllers and examples) and the constraints
they declare, the delay-margin check, the linearisation, and the tuning procedure
(deterministic, within the max|u| budget)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import QUICK_GAINS  # noqa: E402

from fvsafc.common.errors import ParameterError
from fvsafc.control.registry import (
    CONTROLLER_NAMES,
    CONTROLLERS,
    ControllerSpec,
    GainSchema,
    LoopContext,
    TuningGrid,
    build_controllers,
)
from fvsafc.control.surface_design import design_surface, lqr_weights_for, surface_design
from fvsafc.design.linear_checks import closed_loop_nlsys, linearise_closed_loop
from fvsafc.design.margins import delay_margin_check
from fvsafc.examples import paper
from fvsafc.examples.paper import example2
from fvsafc.examples.registry import EXAMPLES
from fvsafc.examples.setup import example_setup
from fvsafc.simulation.simulator import simulate
from fvsafc.studies import tuning
from fvsafc.studies.controllers import controllers_for


# ----------------------------------------------------------------------------- surface design
@pytest.mark.parametrize("p1, p2", [(2.0, 50.0), (10.0, 500.0), (40.0, 41.0), (7.0, 7.0)])
def test_place_matches_the_analytic_double_integrator_feedback(p1, p2):
    # (p + p1)(p + p2) = p^2 + (p1 + p2) p + p1 p2: k = [p1 p2, p1 + p2], c the slow pole.
    d = surface_design("place", poles=(-p2, -p1))
    np.testing.assert_allclose(d.gain, (p1 * p2, p1 + p2), rtol=1e-9)
    assert d.c == pytest.approx(min(p1, p2), rel=1e-9)
    assert d.lam == pytest.approx(max(p1, p2), rel=1e-9)
    assert design_surface("place", poles=(-p1, -p2)) == pytest.approx(d.c, rel=1e-12)


@pytest.mark.parametrize("q1, q2, r", [(1e4, 1e3, 1.0), (25.0, 100.0, 0.5), (1.0, 9.0, 2.0)])
def test_lqr_matches_the_analytic_riccati_solution(q1, q2, r):
    # Double integrator, Q = diag(q1, q2), R = r: k1 = sqrt(q1/r), k2 = sqrt(q2/r + 2 k1).
    k1 = math.sqrt(q1 / r)
    k2 = math.sqrt(q2 / r + 2.0 * k1)
    d = surface_design("lqr", Q=np.diag([q1, q2]), R=r)
    np.testing.assert_allclose(d.gain, (k1, k2), rtol=1e-8)
    root = math.sqrt(k2 * k2 - 4.0 * k1)
    assert d.c == pytest.approx((k2 - root) / 2.0, rel=1e-8)
    assert d.lam == pytest.approx((k2 + root) / 2.0, rel=1e-8)


def test_surface_row_is_the_left_eigenvector_of_the_fast_pole():
    d = surface_design("lqr", Q=np.diag([1e4, 1e3]))
    A_cl = np.array([[0.0, 1.0], [-d.gain[0], -d.gain[1]]])
    w = np.array([d.c, 1.0])
    np.testing.assert_allclose(w @ A_cl, -d.lam * w, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("c, lam", [(10.0, 500.0), (2.5, 40.0)])
def test_every_real_pole_pair_is_lqr_optimal_for_the_diagonal_weight(c, lam):
    Q, R = lqr_weights_for(c, lam)
    d = surface_design("lqr", Q=Q, R=R)
    assert (d.c, d.lam) == pytest.approx((c, lam), rel=1e-8)


def test_complex_poles_are_refused():
    with pytest.raises(ParameterError, match="complex"):
        surface_design("lqr", Q=np.diag([1.0, 0.0]))
    with pytest.raises(ParameterError, match="needs the state weight"):
        surface_design("lqr")


# ----------------------------------------------------------------------------- controllers
@pytest.mark.parametrize("example", ["example1", "example2"])
def test_every_named_controller_runs_on_both_examples(example):
    plant = example_setup(example).plant()
    for name in CONTROLLER_NAMES:
        loops = controllers_for(example, name, QUICK_GAINS[name])
        assert len(loops) == 2 and all(c.name == name for c in loops)
        res = simulate(plant, loops, 0.3, seed=1)
        assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.u))
        assert np.all(np.abs(res.x) < 1e3), name


def test_registry_and_gain_validation():
    # The comparison runs every controller but the building block of files.
    assert set(CONTROLLERS) - set(CONTROLLER_NAMES) == {"sliding"}
    assert {"fvsafc", "linear-smc", "linear-smc-sgn", "gd-fuzzy", "fvsafc-gd",
            "fvsafc-linear-reach"} <= set(CONTROLLER_NAMES)
    loops = controllers_for("example2", "linear-smc", [{"c": 5, "K": 50, "Phi": 0.1},
                                                       {"c": 8, "K": 20, "Phi": 0.05}])
    assert [c.surface_params for c in loops] == [(5.0,), (8.0,)]
    assert loops[1].reaching_params == (20.0, 0.05)
    gd = controllers_for("example1", "gd-fuzzy", QUICK_GAINS["gd-fuzzy"])[0]
    assert gd.adaptation == "gradient" and gd.basis_f.centres[0, 0] == -1.5
    with pytest.raises(ParameterError, match="unknown gain"):
        controllers_for("example2", "linear-smc", {"c": 5, "K": 50, "Phi": 0.1, "gamma": 1})
    with pytest.raises(ParameterError, match="missing gain"):
        controllers_for("example2", "fvsafc-gd", {})
    with pytest.raises(ParameterError, match="controller must be one of"):
        controllers_for("example2", "pid", {})


@pytest.mark.parametrize("name, gain", [(name, gain) for name, spec in CONTROLLERS.items()
                                        for gain in sorted(spec.gains.positive)])
def test_every_declared_positive_gain_is_enforced(name, gain):
    gains = {**QUICK_GAINS[name], gain: -1.0}
    with pytest.raises(ParameterError, match=f"controller {name!r}: {gain} must be > 0"):
        build_controllers(example_setup("example2"), name, gains)
    with pytest.raises(ParameterError, match=f"{gain} must be > 0"):
        build_controllers(example_setup("example2"), name, {**gains, gain: 0.0})


def test_the_baselines_own_gains_are_positive_and_the_alphas_integers():
    # The gains a baseline adds (c, K, Phi, gamma, k) are slopes, gains and widths: > 0. The
    # fvsafc family's gains of (2), (14), (15) are checked by FVSAFCParams instead.
    for name, spec in CONTROLLERS.items():
        if spec.gains.partial:   # sliding: every gain of every pair is positive
            assert spec.gains.positive == set(spec.gains.names), name
            continue
        assert spec.gains.positive == set(spec.gains.required), name
        family = "alpha1" in spec.gains.names
        assert spec.gains.integer == ({"alpha1", "alpha2"} if family else set()), name
    for name in ("fvsafc", "fvsafc-gd", "fvsafc-linear-reach"):
        with pytest.raises(ParameterError, match="alpha1 must be an integer, got 2.5"):
            build_controllers(example_setup("example2"), name, {**QUICK_GAINS[name],
                                                                "alpha1": 2.5})
        with pytest.raises(ParameterError, match="k1 must be a number"):
            build_controllers(example_setup("example2"), name, {**QUICK_GAINS[name],
                                                                "k1": "170"})


def test_registry_defaults_are_the_examples_paper_gains():
    for example in ("example1", "example2"):
        ex = EXAMPLES[example]
        loops = controllers_for(example, "fvsafc-tuned", {"k1": 123.0})
        for loop, paper_gains in zip(loops, ex.paper_gains):
            flat = paper_gains.as_dict()
            assert loop.info["params"] == {**flat, "k1": 123.0}
        assert [c.reference for c in loops] == list(ex.references)
        assert np.array_equal(loops[0].basis_f.centres[0], ex.centres)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_every_tuning_grid_point_gives_gains_the_controller_accepts(name):
    spec = CONTROLLERS[name]
    points = tuning.grid_points("example1", name, (100.0, 200.0))
    assert len(points) == spec.grid.size <= 60
    assert set(spec.grid.description()) >= set(spec.grid.axes)
    for coords, gains in points:
        assert set(coords) == set(spec.grid.axes)
        loops = build_controllers(example_setup("example1"), name, gains)
        assert [c.name for c in loops] == [name, name]


def test_grid_constants_come_from_the_registry():
    grid = CONTROLLERS["linear-smc"].grid
    assert tuning.SLOW_POLES == grid.axes["slow_pole"]
    assert grid.description()["layer_pole"] == [tuning.LAYER_POLE]
    (coords, loops), *_ = tuning.grid_points("example2", "linear-smc", (100.0, 40.0))
    assert coords == {"slow_pole": tuning.SLOW_POLES[0], "K_fraction": tuning.K_FRACTIONS[0]}
    assert [g["K"] for g in loops] == [tuning.K_FRACTIONS[0] * 100.0,
                                       tuning.K_FRACTIONS[0] * 40.0]
    assert loops[0]["K"] / loops[0]["Phi"] == pytest.approx(tuning.LAYER_POLE, rel=1e-12)
    assert grid.at_edge(coords) == ["slow_pole", "K_fraction"]


def _loop_zeta_smc(ctx: LoopContext, gains: dict):
    from fvsafc.control.controller import linear_smc

    return linear_smc(gains["zeta"], gains["K"], ctx.reference, Phi=0.2, name="zeta-smc")


#: A new baseline, as one registry entry: a linear SMC with its slope named zeta.
ZETA_SMC = ControllerSpec(
    "zeta-smc", "test: linear SMC with the slope named zeta",
    GainSchema(required=("zeta", "K"), positive=frozenset({"zeta", "K"})), _loop_zeta_smc,
    TuningGrid({"zeta": (5.0, 10.0)}, lambda coords, budget, paper: {
        "zeta": coords["zeta"], "K": 0.5 * budget}))


def test_a_new_controller_is_one_registry_entry(monkeypatch, tmp_path):
    from fvsafc.cli import build_parser
    from fvsafc.experiments.experiment import build, parse_experiment
    from fvsafc.studies.compare import compare

    monkeypatch.setitem(CONTROLLERS, "zeta-smc", ZETA_SMC)
    # The command line offers it ...
    parser, _ = build_parser()
    assert parser.parse_args(["simulate", "example2", "--controller", "zeta-smc"]).controller \
        == "zeta-smc"
    assert parser.parse_args(["compare", "example2", "--controller", "zeta-smc"]).controllers \
        == ["zeta-smc"]
    # ... experiment files take it as a kind, with its gain keys and their checks ...
    text = "[plant]\nexample = 'example2'\n[controller]\nkind = 'zeta-smc'\nK = 50.0\n"
    cfg = parse_experiment(text + "zeta = 8.0\n", "z.toml").resolve({})
    assert [c.surface_params for c in build(cfg).controllers] == [(8.0,), (8.0,)]
    with pytest.raises(ParameterError, match="zeta must be > 0, got -1"):
        parse_experiment(text + "zeta = -1.0\n", "z.toml")
    # ... tuning searches its grid and the comparison gives it a row.
    points = tuning.grid_points("example2", "zeta-smc", (100.0, 40.0))
    assert [g for _, g in points][1] == [{"zeta": 10.0, "K": 50.0}, {"zeta": 10.0, "K": 20.0}]
    result = compare("example2", seeds=1, t_final=0.2, controllers=["linear-smc", "zeta-smc"],
                     gains={"linear-smc": QUICK_GAINS["linear-smc"],
                            "zeta-smc": {"zeta": 10.0, "K": 100.0}})
    assert [s.controller for s in result.summaries] == ["linear-smc", "zeta-smc"]
    # Same law, same gains: the same run.
    assert result.summary("zeta-smc").mean["rms"] == pytest.approx(
        result.summary("linear-smc").mean["rms"], rel=1e-12)


# ----------------------------------------------------------------------------- examples
def test_example_registry_feeds_the_example_functions():
    for name, ex in EXAMPLES.items():
        plant, ctrls = paper.get_example(name)
        assert plant.name == ex.plant().name
        assert [c.reference for c in ctrls] == list(ex.references)
        assert [c.info["params"] for c in ctrls] == [g.as_dict() for g in ex.paper_gains]
        assert all(np.array_equal(c.basis_f.centres, ex.basis.centres) for c in ctrls)
        assert np.all(ex.basis.widths == ex.width)
        assert example_setup(name) is ex
    assert paper.EXAMPLE1_GAINS is EXAMPLES["example1"].paper_gains
    assert paper.PAPER_RMS is EXAMPLES["example1"].paper_rms
    assert paper.PAPER_TABLE1 is EXAMPLES["example2"].paper_table1
    assert tuple(EXAMPLES["example1"].centres) == (-1.5, 0.0, 1.5)
    assert tuple(EXAMPLES["example2"].centres) == (-1.0, 0.0, 1.0)


def test_example_plant_options_are_checked_not_ignored():
    assert EXAMPLES["example2"].plant(spring_k=2.5).coefficients["k"] == 2.5
    with pytest.raises(ParameterError, match="example1 takes no plant option"):
        EXAMPLES["example1"].plant(spring_k=2.5)
    with pytest.raises(ParameterError, match="example2 has no variants"):
        EXAMPLES["example2"].plant("step")
    with pytest.raises(ParameterError, match="variant must be one of"):
        EXAMPLES["example1"].plant("windy")
    with pytest.raises(ParameterError, match="example must be one of"):
        paper.get_example("example3")


def test_a_changed_example_entry_reaches_every_reader(monkeypatch):
    from fvsafc.experiments.experiment import parse_experiment

    wide = dataclasses.replace(EXAMPLES["example2"], centres=(-2.0, 0.0, 2.0), width=0.5)
    monkeypatch.setitem(EXAMPLES, "example2", wide)
    exp = parse_experiment("[plant]\nexample = 'example2'\n", "e.toml")
    assert exp.config["controller"]["centres"] == [-2.0, 0.0, 2.0]
    assert exp.config["controller"]["width"] == 0.5
    loops = controllers_for("example2", "gd-fuzzy", QUICK_GAINS["gd-fuzzy"])
    assert loops[0].basis_f.centres[0].tolist() == [-2.0, 0.0, 2.0]
    assert paper.get_example("example2")[1][0].basis_g.centres[3].tolist() == [-2.0, 0.0, 2.0]


# ----------------------------------------------------------------------------- margins
def test_feedback_delay_margins_shrink_with_the_delay():
    c, K, Phi = 10.0, 100.0, 0.2       # lam = 500
    checks = [delay_margin_check(c, K, Phi, tau) for tau in (0.0, 5e-4, 1e-3, 2e-3)]
    k1, k2 = c * K / Phi, c + K / Phi
    # Delay-free loop (k2 p + k1)/p^2: w_gc^4 = k1^2 + k2^2 w_gc^2, PM = atan(k2 w_gc / k1).
    w_gc = math.sqrt((k2 ** 2 + math.sqrt(k2 ** 4 + 4 * k1 ** 2)) / 2)
    pm0 = math.degrees(math.atan(k2 * w_gc / k1))
    free = checks[0].without_delay
    assert free.gain_margin == math.inf
    assert free.phase_margin == pytest.approx(pm0, rel=1e-6)
    assert free.gain_crossover == pytest.approx(w_gc, rel=1e-6)
    assert checks[0].delay_margin == pytest.approx(math.radians(pm0) / w_gc, rel=1e-6)
    pms = [ch.with_delay.phase_margin for ch in checks]
    gms = [ch.with_delay.gain_margin for ch in checks]
    assert all(a > b for a, b in zip(pms, pms[1:]))
    assert gms[0] == math.inf and all(a > b for a, b in zip(gms[1:], gms[2:]))
    for ch in checks[1:]:
        # The delay leaves |L| alone: PM(tau) = PM(0) - w_gc tau, exactly and via Pade.
        expected = pm0 - math.degrees(w_gc * ch.tau)
        assert ch.with_delay.phase_margin == pytest.approx(expected, abs=1e-3)
        assert ch.with_delay_pade.phase_margin == pytest.approx(expected, abs=0.05)
        assert ch.with_delay_pade.gain_margin == pytest.approx(ch.with_delay.gain_margin,
                                                               rel=1e-3)
        assert ch.pade_phase_error < 0.05


def test_delay_margin_predicts_closed_loop_stability():
    base = delay_margin_check(10.0, 100.0, 0.2, 0.0)
    inside = delay_margin_check(10.0, 100.0, 0.2, 0.7 * base.delay_margin)
    outside = delay_margin_check(10.0, 100.0, 0.2, 1.3 * base.delay_margin)
    assert inside.stable_with_delay and inside.stable_with_delay_pade
    assert not outside.stable_with_delay and not outside.stable_with_delay_pade
    assert outside.with_delay.phase_margin < 0 < inside.with_delay.phase_margin


def test_plant_path_static_coupling_margin():
    # L = -a/(p^2 + k2 p + k1) crosses -180 deg at w = 0: the coupling may grow to k1.
    ch = delay_margin_check(10.0, 100.0, 0.2, 0.3, path="plant", coupling=(2.0, 0.0))
    assert ch.without_delay.gain_margin == pytest.approx(5000.0 / 2.0, rel=1e-9)
    assert ch.with_delay.gain_margin == pytest.approx(5000.0 / 2.0, rel=1e-6)
    assert ch.delay_margin == math.inf and ch.stable_with_delay
    with pytest.raises(ParameterError, match="path"):
        delay_margin_check(10.0, 100.0, 0.2, 0.3, path="input")


# ----------------------------------------------------------------------------- linearisation
def test_linearisation_matches_the_frozen_error_dynamics():
    gains = {"c": 10.0, "K": 100.0, "Phi": 0.2}
    plant = example2(spring_k=0.0)
    lin = linearise_closed_loop("example2", gains, times=[0.0], plant=plant)
    A = lin.systems[0].A
    k1, k2 = 10.0 * 500.0, 10.0 + 500.0
    # At t = 0 the reference is q = 0, q' = 0.1: df/dq = g/(cL) - (m/M) q'^2 cos q, df/dq' = 0
    # (m = M = 10, L = 1, c = 1/2); delay-free g1 = sin(t) q1 adds 0, g2 = cos(t) q2 adds 1.
    dfdq = 9.8 / 0.5 - 0.1 ** 2
    expected = np.array([[0, 1, 0, 0], [-k1 + dfdq, -k2, 0, 0],
                         [0, 0, 0, 1], [0, 0, -k1 + dfdq + 1.0, -k2]])
    np.testing.assert_allclose(A, expected, rtol=1e-5, atol=1e-3)
    np.testing.assert_allclose(lin.systems[0].B, [[0, 0], [1, 0], [0, 0], [0, 1]], atol=1e-6)
    assert lin.max_real_part < 0
    sys = closed_loop_nlsys("example2", gains, plant=plant)
    assert sys.ninputs == 2 and sys.noutputs == 2 and sys.nstates == 4


# ----------------------------------------------------------------------------- tuning
def test_tuning_is_deterministic_and_within_budget(tmp_path, monkeypatch):
    kw = dict(t_final=0.5, use_cache=False)
    first = tuning.tune("example2", "linear-smc", cache_dir=tmp_path / "a", **kw)
    second = tuning.tune("example2", "linear-smc", cache_dir=tmp_path / "b", **kw)
    assert first == second
    assert first.n_simulations <= 61
    assert first.budget == list(tuning.budget("example2", t_final=0.5))
    for u, b, ok in zip(first.max_abs_u, first.budget, first.feasible):
        assert ok and u <= b
    # The chosen gains reproduce the recorded run.
    res = simulate(example2(), controllers_for("example2", "linear-smc", first.gains), 0.5,
                   seed=tuning.TUNING_SEED)
    np.testing.assert_allclose(res.metrics.rms, first.rms, rtol=1e-12)
    assert sum(res.metrics.rms) == pytest.approx(first.objective, rel=1e-12)
    # A cached result is read back without simulating.
    monkeypatch.setattr(tuning, "_run", lambda *a, **k: pytest.fail("re-tuned from cache"))
    cached = tuning.tune("example2", "linear-smc", cache_dir=tmp_path / "a", t_final=0.5)
    assert cached == first


def test_tuned_fvsafc_is_no_worse_than_the_paper_point(tmp_path):
    paper = tuning.tune("example2", "fvsafc", t_final=0.5, cache_dir=tmp_path)
    tuned = tuning.tune("example2", "fvsafc-linear-reach", t_final=0.5, cache_dir=tmp_path)
    assert paper.gains == [{}, {}] and paper.n_simulations == 1
    assert paper.max_abs_u == paper.budget
    assert all(u <= b for u, b in zip(tuned.max_abs_u, tuned.budget))
    points = tuning.grid_points("example2", "fvsafc-tuned", paper.budget)
    assert len(points) <= 60
    assert {"k_scale": 1.0, "sigma1_scale": 1.0, "sigma2_scale": 1.0} in [p for p, _ in points]
    for name in CONTROLLER_NAMES:
        assert len(tuning.grid_points("example1", name, (100.0, 100.0))) <= 60

"""Reaching in N-time (fvsafc.simulation.reaching) and the falsification objectives on it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fvsafc.report.reaching_section import theta_ylim
from fvsafc.simulation.reaching import (
    LoopLaw,
    fixed_point_note,
    input_gain,
    loop_reaching,
    pure_law_theta,
    self_consistent_layer,
    theta_time,
)
from fvsafc.theory.bounds import boundary_layer, reaching_time

# Example 1, loop 2 gains of (2) and (15).
LAW = LoopLaw("fast_terminal", "two_power", (1.0, 0.15, 1.2, 1.1), (250.0, 40.0, 1.1, 0.4))


def _pure_run(s0: float, edot: float, dt: float, n: int):
    """Closed loop (22) with Delta = 0 and e' held constant: s' = -N R(s), N constant.

    s(t) is the pure law's exact solution in theta = N t (inverted from reaching_time).
    """
    k1, k2, w1, w2 = LAW.reaching_params
    theta_c, abs_s = pure_law_theta(s0, k1, k2, w1, w2, n=4000)
    N = float(input_gain(LAW, 0.0, edot))
    t = np.arange(n) * dt
    s = np.sign(s0) * np.interp(N * t, theta_c, abs_s)
    return t, s, N


def test_input_gain_is_mu2_sigma2_edot_power():
    sigma2, mu2 = LAW.surface_params[1], LAW.surface_params[3]
    ed = np.array([-2.0, -0.3, 0.0, 0.5, 3.0])
    want = mu2 * sigma2 * np.abs(ed) ** (mu2 - 1)
    np.testing.assert_allclose(input_gain(LAW, np.zeros_like(ed), ed), want, rtol=1e-14)


def test_theta_time_is_exact_for_linear_N():
    t = np.linspace(0.0, 2.0, 201)
    np.testing.assert_allclose(theta_time(t, 3.0 + 2.0 * t), 3.0 * t + t ** 2, rtol=1e-13)


def test_pure_law_curve_matches_the_exact_time():
    k1, k2, w1, w2 = LAW.reaching_params
    theta, abs_s = pure_law_theta(-2.0, k1, k2, w1, w2)
    assert abs_s[0] == 2.0 and abs_s[-1] == 0.0 and theta[0] == 0.0
    assert theta[-1] == pytest.approx(float(reaching_time(2.0, k1, k2, w1, w2)), rel=1e-12)
    # ds/dtheta = -R(s) along the curve (finite differences at mid points).
    ds = np.diff(abs_s) / np.diff(theta)
    mid = 0.5 * (abs_s[1:] + abs_s[:-1])
    R = k1 * mid ** w1 + k2 * mid ** w2
    sel = slice(5, 150)
    np.testing.assert_allclose(-ds[sel], R[sel], rtol=2e-2)


def test_pure_closed_loop_has_ratio_one_and_meets_the_physical_bound():
    # N constant: theta(t_r) must equal the corrected time to delta up to one sample of N-time,
    # and t_r = T / N. A wrong exponent in N or the time to 0 instead of to delta fails this.
    dt, s0, edot = 1e-5, 3.0, 2.0
    t, s, N = _pure_run(s0, edot, dt, 20000)
    D = 5.0
    Delta = np.full_like(t, D)   # |Delta| = D throughout: sizes the layer, not in s (tested
    # here as the bound's input only)
    out = loop_reaching(LAW, t, s, np.zeros_like(t), np.full_like(t, edot), Delta)
    k1, k2, w1, w2 = LAW.reaching_params
    delta = float(boundary_layer(D, k1, k2, w1, w2).delta)
    assert out["layer"]["delta"] == pytest.approx(delta, rel=1e-14)
    T_d = float(reaching_time(s0, k1, k2, w1, w2) - reaching_time(delta, k1, k2, w1, w2))
    assert out["T_to_delta"] == pytest.approx(T_d, rel=1e-12)
    assert out["ratio"] == pytest.approx(1.0, abs=2 * N * dt / T_d)
    assert out["N_min"] == pytest.approx(N, rel=1e-12)
    assert out["bound_holds"] and out["t_r"] <= out["t_bound"] + dt
    assert out["t_r"] == pytest.approx(T_d / N, abs=2 * dt)
    assert out["layer"]["invariant"]


def test_edot_crossing_zero_has_no_finite_bound():
    t = np.linspace(0.0, 1.0, 1001)
    s = 2.0 * (1.0 - t)
    edot = 0.5 - t          # e' = 0 at t = 0.5, before the entry
    out = loop_reaching(LAW, t, s, np.zeros_like(t), edot, np.full_like(t, 1.0))
    assert out["reached"] and out["t_r"] > 0.5
    assert out["N_min"] == 0.0 and out["t_bound"] is None
    assert out["no_bound"].startswith("no finite bound: e' = 0 at t = 0.5")


def test_a_run_of_no_samples_or_of_mismatched_traces_is_named():
    # It was an IndexError at s[0] (no samples) or a broadcast error deep in the layer search.
    with pytest.raises(ValueError, match=r"t must have at least 1 sample\(s\), got 0"):
        loop_reaching(LAW, [], [], [], [], [])
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match=r"edot must have the shape of t, \(11,\), got \(10,\)"):
        loop_reaching(LAW, t, np.ones_like(t), np.zeros_like(t), np.ones(10), np.ones_like(t))


def test_a_loop_that_starts_inside_its_layer_has_no_ratio_and_says_why():
    # |Delta| = 60 over the whole run sizes a layer wider than |s(0)| = 0.2: t_r = 0, no
    # reaching phase; the ratio theta/T would be 0/0, which the report showed as nan.
    t = np.linspace(0.0, 1.0, 1001)
    s = 0.2 * np.exp(-5 * t)
    out = loop_reaching(LAW, t, s, np.zeros_like(t), np.ones_like(t), np.full_like(t, 60.0))
    assert out["reached"] and out["inside_at_start"] and out["t_r"] == 0.0
    assert out["layer"]["delta"] > 0.2 and out["T_to_delta"] == 0.0
    assert out["ratio"] is None and out["t_bound"] is None and out["bound_holds"] is None
    assert "already lies in its layer" in out["no_bound"]
    # One sample later inside: an ordinary entry, with the sample before it as t_r_low.
    later = loop_reaching(LAW, t, np.where(t > 0.0, s, 3.0), np.zeros_like(t),
                          np.ones_like(t), np.full_like(t, 60.0))
    assert not later["inside_at_start"] and later["t_r"] == t[1] and later["t_r_low"] == 0.0
    assert later["ratio"] is not None


def test_self_consistent_layer_is_a_fixed_point_later_than_the_first_guess():
    k1, k2, w1, w2 = LAW.reaching_params
    t = np.linspace(0.0, 1.0, 1001)
    s = 1.5 * np.exp(-15 * t)
    Delta = 60.0 * np.exp(-5 * t) + 0.5   # falls: the layer narrows as t_r moves on
    lay = self_consistent_layer(s, Delta, k1, k2, w1, w2)
    k = lay["k"]
    assert k > 0 and lay["iterations"] > 2
    D = float(np.abs(Delta[k:]).max())
    assert lay["D"] == D
    delta = float(boundary_layer(D, k1, k2, w1, w2).delta)
    assert lay["delta"] == delta
    # k is the first entry into its own layer (fixed point), not into the first guess's.
    assert abs(s[k]) <= delta < abs(s[k - 1])
    first = float(boundary_layer(Delta.max(), k1, k2, w1, w2).delta)
    assert int(np.argmax(np.abs(s) <= first)) < k
    # The floor widens the layer and moves the entry earlier.
    floored = self_consistent_layer(s, Delta, k1, k2, w1, w2, floor=10 * delta)
    assert floored["delta"] >= 10 * delta and floored["k"] < k


def _fixed_points_one_by_one(s, Delta, k1, k2, w1, w2, floor=0.0):
    """Every k whose own layer's first entry is k, sample by sample (the oracle)."""
    out = []
    for k in range(len(s)):
        D = float(np.abs(Delta[k:]).max())
        delta = max(float(boundary_layer(D, k1, k2, w1, w2).delta), floor)
        inside = np.flatnonzero(np.abs(s) <= delta)
        if inside.size and inside[0] == k:
            out.append((k, delta))
    return out


def test_every_fixed_point_is_counted_and_the_least_is_judged():
    # |s| falls through three plateaus of |Delta|: the entries 4 (D = 0.3) and 7 (D = 0.04,
    # |s| = delta exactly) are both self-consistent; the transient's D = 1 gives entry 2, not 0.
    s = np.array([2, 1.5, 0.9, 0.6, 0.3, 0.1, 0.05, 0.04, 0.01, 0.01])
    Delta = np.array([1.0, 1.0, 0.3, 0.3, 0.3, 0.3, 0.04, 0.04, 0.04, 0.04])
    lay = self_consistent_layer(s, -Delta, 1.0, 1.0, 1.0, 1.0)
    assert (lay["k"], lay["delta"], lay["fixed_points"]) == (4, 0.3, 2)
    assert (lay["k_latest"], lay["delta_latest"]) == (7, 0.04)
    assert _fixed_points_one_by_one(s, Delta, 1.0, 1.0, 1.0, 1.0) == [(4, 0.3), (7, 0.04)]
    # A floor above the last plateau's layer moves the latest entry to |s| = 0.05.
    floored = self_consistent_layer(s, Delta, 1.0, 1.0, 1.0, 1.0, floor=0.05)
    assert (floored["k"], floored["fixed_points"], floored["k_latest"]) == (4, 2, 6)
    # Never entered: no fixed point at all.
    never = self_consistent_layer(s + 5.0, Delta, 1.0, 1.0, 1.0, 1.0)
    assert (never["k"], never["fixed_points"], never["k_latest"]) == (-1, 0, -1)
    assert never["delta_latest"] is None
    # On a smooth run whose |s| falls in waves the count agrees with the one-by-one search,
    # the least first.
    k1, k2, w1, w2 = LAW.reaching_params
    t = np.linspace(0.0, 1.0, 1001)
    s = 1.5 * np.exp(-15 * t) * (1 + 0.6 * np.cos(40 * t))
    Delta = 60.0 * np.exp(-5 * t) + 0.5
    lay = self_consistent_layer(s, Delta, k1, k2, w1, w2)
    oracle = _fixed_points_one_by_one(s, Delta, k1, k2, w1, w2)
    assert lay["fixed_points"] == len(oracle) >= 2
    assert lay["k"] == oracle[0][0] and lay["k_latest"] == oracle[-1][0]
    # loop_reaching reports them in time.
    out = loop_reaching(LAW, t, s, np.zeros_like(t), np.ones_like(t), Delta)
    assert out["layer"]["fixed_points"] == len(oracle)
    assert out["layer"]["t_r_latest"] == t[oracle[-1][0]]


def test_invariance_failure_is_reported_where_it_happens():
    t = np.linspace(0.0, 2.0, 2001)
    s = np.where(t < 1.5, np.exp(-10 * t), 0.2)    # back out of the layer at t = 1.5
    out = loop_reaching(LAW, t, s, np.zeros_like(t), np.ones_like(t), np.full_like(t, 2.0))
    lay = out["layer"]
    assert not lay["invariant"] and lay["first_exit"] == pytest.approx(1.5, abs=1e-3)
    assert lay["max_s_over_delta"] == pytest.approx(0.2 / lay["delta"], rel=1e-12)


def test_other_reaching_laws_are_not_applicable():
    law = LoopLaw("linear", "saturation", (5.0,), (10.0, 0.1))
    t = np.linspace(0, 1, 11)
    out = loop_reaching(law, t, t, t, t, t)
    assert out == {"applicable": False, "reason": out["reason"]}
    assert "not applicable" in out["reason"]


# ---------------------------------------------------------------------------- on runs
FALSIFY = '''
[experiment]
name = "fals-reach"
[plant]
example = "example1"
tau = ["0.7*cos(t) + 2.0", "0.7*cos(t) + 2.0"]
d = ["dist*sin(2*t)", "dist*cos(2*t)"]
[plant.parameters]
dist = 0.5
[simulation]
band = {band}
[falsify]
objective = "{objective}"
maxiter = 1
popsize = 2
t_final = 1.0
out = "worst.toml"
[falsify.bounds]
"plant.x2" = [-0.5, 0.5]
'''


def _falsify(tmp_path, objective, band=5e-3, extra=""):
    from fvsafc.experiments.falsify import falsify

    path = tmp_path / "fals.toml"
    path.write_text(FALSIFY.format(objective=objective, band=band) + extra)
    return falsify(path)


@pytest.mark.slow
def test_paper_gains_raise_no_false_alarm(tmp_path):
    res = _falsify(tmp_path, "layer_invariance")
    ev = res.evaluation
    assert 0 < ev.layer_invariance <= 1.0
    assert ev.error_bounds <= 1.0
    assert ev.theta_ratio > 0


@pytest.mark.slow
def test_invariance_objective_finds_a_layer_below_the_sampling_resolution(tmp_path):
    # Without the floor the layer of loop 2 is (D/k2)^(1/omega2) ~ 1e-4, narrower than the
    # one-step motion of the sampled loop near s = 0: |s| leaves it, and the objective says so.
    res = _falsify(tmp_path, "layer_invariance", band=1e-7)
    assert res.evaluation.layer_invariance > 1.0
    bad = [r for r in res.evaluation.reaching if r["applicable"] and r["reached"]
           and not r["layer"]["invariant"]]
    assert bad and bad[0]["layer"]["first_exit"] is not None


@pytest.mark.slow
def test_weakened_controller_falsifies_the_theta_bound(tmp_path):
    # k1, k2 at a tenth with a large disturbance: Delta opposes the law, so the entry in N-time
    # is later than the pure law's corrected time; the self-consistent layer stays invariant.
    extra = ("[controller]\n" + "".join(
        f"[[controller.loop]]\nk1 = {k1}\nk2 = {k2}\n" for k1, k2 in ((17.0, 6.0),
                                                                     (25.0, 4.0))))
    text = FALSIFY.replace("dist = 0.5", "dist = 30.0")
    from fvsafc.experiments.falsify import falsify

    path = tmp_path / "weak.toml"
    path.write_text(text.format(objective="theta_ratio", band=5e-3) + extra)
    res = falsify(path)
    ev = res.evaluation
    assert ev.theta_ratio > 1.2
    assert ev.layer_invariance <= 1.0
    assert math.isfinite(ev.theta_ratio)
    # The worst case carries its bracket: the same loop's ratio one sample before the entry,
    # and says whether the bound is exceeded beyond the sampling.
    (top,) = [r for r in ev.reaching if r["applicable"] and r["ratio"] == ev.theta_ratio]
    assert ev.theta_ratio_low == top["ratio_low"] > 1.0
    assert "beyond the sampling" in ev.theta_reading()
    assert ev.theta_reading() in Path(res.replay_file).read_text().splitlines()[0]


def test_a_ratio_above_one_at_the_entry_sample_alone_is_within_the_sampling():
    # falsify's worst case had read theta_ratio 1.143 with nothing said of its 0.856 one sample
    # before: the entry lies between them, which shows no violation.
    from fvsafc.experiments.falsify import Evaluation

    ev = Evaluation(1.143, 0.0, 0.0, [], [], [], [], theta_ratio=1.143, theta_ratio_low=0.856)
    assert "within the sampling, not shown to exceed the bound" in ev.theta_reading()
    assert Evaluation(0.9, 0, 0, [], [], [], [], theta_ratio=0.9,
                      theta_ratio_low=0.8).theta_reading().endswith("(within the bound)")
    assert Evaluation(0.0, 0, 0, [], [], [], []).theta_reading() == ""


@pytest.mark.slow
def test_simulate_json_carries_the_reaching_object():
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    plant, ctrls = get_example("example1")
    d = simulate(plant, ctrls, 1.5, seed=0).as_dict()
    assert [r["loop"] for r in d["reaching"]] == [1, 2]
    for r in d["reaching"]:
        assert r["applicable"] and r["reached"]
        assert 0.5 < r["ratio"] < 1.5
        assert r["layer"]["delta"] >= d["band"] and r["tail_layer"]["delta"] > 0


@pytest.mark.slow
def test_claim_32_verdict_follows_the_theta_time_check():
    from fvsafc.audit.evidence import ClaimContext
    from fvsafc.audit.simulation_claims import judge_reaching_bound32
    from fvsafc.audit.strategies import PROFILES

    out = judge_reaching_bound32(ClaimContext(PROFILES["ci"]))
    loops = [r for r in out.ours["theta_time"] if r["applicable"]]
    assert {(r["example"], r["loop"]) for r in loops} == {
        ("example1", 1), ("example1", 2), ("example2", 1), ("example2", 2),
        ("pendulum_falsify", 1)}
    assert all(p["bound_holds"] for p in out.ours["pure_law"])
    slow = [r for r in loops if r["ratio_low"] > 1.0]
    phys = [r for r in loops if r["bound_holds"] is False]
    assert (out.verdict == "refuted") == bool(slow or phys)
    if slow:
        worst = max(slow, key=lambda r: r["ratio_low"])
        assert out.counterexample["ratio_low"] == worst["ratio_low"]
        assert (out.counterexample["example"], out.counterexample["loop"]) == (
            worst["example"], worst["loop"])
    else:
        assert out.verdict in ("holds", "holds under")


@pytest.mark.parametrize("delta, tail, low", [(1e-3, 5e-5, 1.5e-5), (2e-5, 1e-2, 6e-6),
                                              (math.inf, 1e-3, 3e-4), (1e-14, 1e-3, 1e-12)])
def test_the_n_time_figure_shows_both_layers_it_names(delta, tail, low):
    # A tail delta of 5e-5 lay below the axis floor of 1e-4, yet its line was in the legend.
    bottom, top = theta_ylim(delta, tail, -0.4)
    assert bottom == pytest.approx(low) and top == 0.8
    assert all(bottom < d < top for d in (delta, tail) if math.isfinite(d) and d > 1e-12)


def test_the_tail_layer_takes_the_samples_the_simulator_sized_delta_from():
    # The report's tail layer took its window from the end rebuilt from the samples,
    # t[-1] + (t[-1] - t[-2]), which at t_final = 0.24 s (dt = 1 ms) lies above 0.24: the
    # sample at t_final / 2 fell out of the window that the simulator, the ledger and
    # max_abs_tail include, and one run had two tail layers. A spike of eps on that sample
    # tells the windows apart.
    import dataclasses

    from fvsafc.audit.traces import reaching_analysis
    from fvsafc.experiments.schema import load_experiment
    from fvsafc.experiments.subject import subject_from_experiment
    from fvsafc.simulation.signals import max_abs_tail
    from fvsafc.simulation.simulator import simulate

    # The docs' pendulum (its module is compiled by the other tests too).
    subject = subject_from_experiment(load_experiment(
        Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"))
    plant, ctrls = subject.plant(), subject.controllers(subject.eps_source)
    t_final = 0.24
    run = simulate(plant, ctrls, t_final)
    mid = int(np.searchsorted(run.t, 0.5 * t_final))
    assert run.t[mid] >= 0.5 * t_final > run.t[mid - 1]
    assert run.t[-1] + (run.t[-1] - run.t[-2]) > t_final      # the case the rebuild got wrong
    eps = run.eps.copy()
    eps[mid, 0] = 10.0 * np.abs(eps).max()
    spiked = dataclasses.replace(run, eps=eps)
    D = max_abs_tail(run.t, eps[:, 0], 0.5 * t_final)
    assert D == abs(eps[mid, 0])
    assert spiked.reaching()[0]["tail_layer"]["D"] == D
    assert spiked.as_dict()["reaching"][0]["tail_layer"]["D"] == D
    ledger = reaching_analysis(spiked, ctrls, 0, tail_start=0.5 * t_final)
    assert ledger["D"] == D


def test_the_note_names_the_choice_only_where_there_was_one():
    assert fixed_point_note({"fixed_points": 1, "t_r_latest": 0.5, "delta_latest": 0.1}) == ""
    assert fixed_point_note({"fixed_points": 0, "t_r_latest": None, "delta_latest": None}) == ""
    assert fixed_point_note({"fixed_points": 3, "t_r_latest": 4.125, "delta_latest": 0.0123}) == (
        "the earliest of 3 self-consistent entries (judged); the latest t = 4.125 s, delta = "
        "0.0123")


def test_the_n_time_figure_keeps_a_layer_above_s0_and_the_curve_inside():
    # A loop inside its layer from the start: s(0) = 0.0025 below delta = 0.005 put delta on
    # the top edge (2 |s0| = 0.005); s(0) = 0 gave the axis a top of 0 while |s| rose to 0.0056.
    bottom, top = theta_ylim(0.005, 1.36e-4, 0.002524)
    assert bottom < 1.36e-4 and top >= 2 * 0.005
    bottom, top = theta_ylim(0.00658, 0.00252, 0.0, peak=0.0056)
    assert top > 0.00658 and top >= 1.5 * 0.0056 and bottom < 0.00252

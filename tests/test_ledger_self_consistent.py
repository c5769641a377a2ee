"""Claims theorem1.reaching and layers.closed-loop carry the self-consistent layer's verdict
beside the tail-based one (the paper's reading), whose numbers stay as they were."""

from __future__ import annotations

import pytest

from fvsafc.audit.self_consistent import layer_checks, reaching_check


def _loop(run="r", loop=1, **kw):
    base = {"run": run, "loop": loop, "reached": True, "t_r": 0.1, "D": 1.0, "delta": 0.01,
            "invariant": True, "max_s_over_delta": 0.9, "first_exit": None, "e36_holds": True,
            "e37_holds": True, "max_e_over_e36": 0.5, "max_edot_over_e37": 0.4}
    return {**base, **kw}


def test_self_consistent_verdict_fails_on_each_check():
    assert layer_checks([_loop(), _loop(loop=2)])[0] == "holds"
    verdict, note = layer_checks([_loop(), _loop(loop=2, invariant=False,
                                                            max_s_over_delta=1.8,
                                                            first_exit=1.25)])
    assert verdict == "refuted" and "invariant after t_r on 1/2" in note
    assert "r loop 2 leaves it at t = 1.25 s" in note and "max |s|/delta = 1.8" in note
    assert layer_checks([_loop(e37_holds=False)])[0] == "refuted"
    assert layer_checks([_loop(reached=False, t_r=None)])[0] == "refuted"
    # |e| never inside (36) during the run: not a violation, and counted apart.
    verdict, note = layer_checks([_loop(e36_holds=None, e37_holds=None,
                                                   max_e_over_e36=None,
                                                   max_edot_over_e37=None)])
    assert verdict == "holds" and "on 0/0" in note
    verdict, note = reaching_check([_loop(), _loop(loop=2, reached=False, t_r=None)])
    assert verdict == "refuted" and "reached on 1/2 loops" in note and "r loop 2: never" in note


@pytest.mark.slow
def test_both_claims_carry_the_self_consistent_layer_beside_the_tail_based_one():
    from fvsafc.audit import traces
    from fvsafc.audit.evidence import ClaimContext
    from fvsafc.audit.simulation_claims import judge_layers_closed_loop, judge_theorem1_reaching
    from fvsafc.audit.strategies import PROFILES
    from fvsafc.simulation.reaching import reaching_report

    ctx = ClaimContext(PROFILES["ci"])
    reach = judge_theorem1_reaching(ctx)
    run, ctrls = traces.example_run("example1", "nominal", ctx.profile.seeds[0])
    # The tail-based rows are those of the analysis as before.
    assert reach.ours["loops"][0] == {"example": "example1",
                                      **traces.reaching_analysis(run, ctrls, 0)}
    want = reaching_report(run.laws, run.t, run.s, run.e, run.edot, run.eps,
                           floor=run.metrics.band)
    sc = reach.ours["self_consistent"]
    assert len(sc) == 4 and sc[1]["t_r"] == want[1]["t_r"]
    assert sc[1]["delta"] == want[1]["layer"]["delta"] != reach.ours["loops"][1]["delta"]
    assert reach.ours["self_consistent_verdict"] == ("holds" if all(r["reached"] for r in sc)
                                                     else "refuted")
    assert "self-consistent layer (D = sup |Delta| over [t_r, T_end]" in reach.evidence
    assert "D = sup |Delta| over t >= 5 s" in reach.evidence
    layers = judge_layers_closed_loop(ctx)
    rows = layers.ours["self_consistent"]
    assert len(rows) == 8 and layers.ours["loops"][0]["run"] == "example1-nominal"
    assert rows[0]["max_s_over_delta"] == want[0]["layer"]["max_s_over_delta"]
    assert layers.ours["self_consistent_verdict"] == layer_checks(rows)[0]
    assert layer_checks(rows)[1] in layers.evidence


@pytest.mark.slow
def test_a_user_plant_gets_the_self_consistent_verdict_too():
    from pathlib import Path

    from fvsafc.audit import traces
    from fvsafc.audit.evidence import ClaimContext
    from fvsafc.audit.plant_claims import judge_layers, judge_reaching
    from fvsafc.audit.strategies import PROFILES
    from fvsafc.experiments.subject import study_subject
    from fvsafc.simulation.reaching import reaching_report

    subject = study_subject(Path(__file__).resolve().parents[1] / "analysis/plants/pendulum.toml")
    ctx = ClaimContext(PROFILES["ci"])
    run, _ = traces.subject_run(subject, ctx.profile.seeds[0])
    want = reaching_report(run.laws, run.t, run.s, run.e, run.edot, run.eps,
                           floor=run.metrics.band)[0]
    reach, layers = judge_reaching(ctx, subject), judge_layers(ctx, subject)
    assert reach.ours["self_consistent"][0]["t_r"] == want["t_r"]
    assert layers.ours["self_consistent"][0]["max_s_over_delta"] == want["layer"][
        "max_s_over_delta"]
    assert reach.ours["self_consistent_verdict"] == "holds" and "loop 1: " in reach.evidence
    assert layers.ours["self_consistent_verdict"] == layer_checks(
        layers.ours["self_consistent"])[0]
    assert "D = sup |Delta| over the second half" in layers.evidence
    assert "self-consistent layer" in layers.evidence

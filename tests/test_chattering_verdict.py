"""Fig. 2's "chattering-free", judged so that switching at the sampling rate is not called absent.

Below 5 % of the sgn law's high-frequency RMS the claim had held outright, also where u kept
switching at the sampling rate: the docs' pendulum alternates u between two values at every
sample from 3.4 s on, and Example 1 has bursts of 14-105 ms where u alternates by ~2.7 at the
sampling rate. A sample switches when, over 20 ms, u's increment reverses at most samples with a
high-frequency RMS far above the plant's own (its equivalent control's): bursts under half the
interval give "holds under" (outside them), more "refuted"; disturbance noise passed through
eps, which the equivalent control carries as well, is not switching.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvsafc.audit import chattering
from fvsafc.cli import main

PLANTS = Path(__file__).parents[1] / "analysis" / "plants"
DT = 1e-3
T = np.arange(4000) * DT
T_FROM = 2.0


def _row(u, ueq, sgn_hf=20.0):
    ours = chattering.chattering(u, T, t_from=T_FROM)
    q = chattering.chattering(ueq, T, t_from=T_FROM)
    fraction, spans = chattering.switching_spans(u, T, t_from=T_FROM, plant_hf=q["hf_rms"])
    return {"loop": 1, "fvsafc": ours, "equivalent_control": q, "sgn_smc": {"hf_rms": sgn_hf},
            "hf_ratio_to_sgn": ours["hf_rms"] / sgn_hf, "switching_fraction": fraction,
            "switching_spans": [list(x) for x in spans]}


SMOOTH = np.sin(T)
ALTERNATE = 0.04 * (-1.0) ** np.arange(T.size)


def test_a_burst_of_switching_is_found_where_it_is():
    burst = (T >= 3.0) & (T < 3.2)
    row = _row(SMOOTH + ALTERNATE * burst, SMOOTH)
    assert len(row["switching_spans"]) == 1
    a, b = row["switching_spans"][0]
    assert abs(a - 3.0) <= 0.011 and abs(b - 3.2) <= 0.011       # within half a window
    assert 0.09 <= row["switching_fraction"] <= 0.11            # 0.2 s of the 2-s interval
    verdict, condition, counterexample = chattering.chattering_verdict([row])
    assert verdict == "holds under" and counterexample is None
    assert condition.startswith("outside bursts where u switches at the sampling rate")
    assert "1 burst" in condition and "[3.0" in condition


def test_a_cycle_over_most_of_the_interval_refutes_it():
    row = _row(SMOOTH + ALTERNATE * (T >= 2.5), SMOOTH)      # 75 % of [2, 4] s
    verdict, condition, counterexample = chattering.chattering_verdict([row])
    assert verdict == "refuted" and "reduced, not removed" in condition
    assert counterexample["loop"] == 1 and counterexample["switching_fraction"] > 0.7


def test_what_the_plant_carries_and_rare_reversals_are_not_switching():
    # Noise passed through eps: u_eq has it too, u no more than a few times over.
    noise = np.random.default_rng(0).uniform(-0.3, 0.3, T.size)
    row = _row(SMOOTH + noise, SMOOTH + 0.5 * noise)
    assert row["fvsafc"]["reversals_per_s"] * DT > 0.5 and not row["switching_spans"]
    assert chattering.chattering_verdict([row]) == ("holds", "", None)
    # A step every 15 samples reverses at 13 % of them: no cycle, however far above u_eq.
    rare = SMOOTH + 0.04 * (np.arange(T.size) % 15 == 0)
    assert chattering.chattering_verdict([_row(rare, SMOOTH)])[0] == "holds"
    # Above 5 % of the sgn law's: refuted, with the loop and its ratio.
    verdict, _, counterexample = chattering.chattering_verdict([_row(SMOOTH + ALTERNATE, SMOOTH,
                                                                 sgn_hf=0.5)])
    assert verdict == "refuted" and counterexample["hf_ratio_to_sgn"] > 0.05


@pytest.mark.parametrize("plant, verdict", [("pendulum.toml", "refuted"),
                                            ("coupled.toml", "holds under")])
def test_the_plant_ledger_names_the_switching(plant, verdict, capsys):
    # The pendulum alternates u at every sample from 3.36 s to its end (65 % of the second
    # half); the coupled masses' loop 1 in one burst at 4.1-4.3 s.
    assert main(["verify", str(PLANTS / plant), "--profile", "ci", "--only", "sim.chattering",
                 "--json"]) == 0
    claim = json.loads(capsys.readouterr().out)["claims"][0]
    assert claim["verdict"] == verdict
    loops = claim["ours"]["loops"]
    assert all(r["hf_ratio_to_sgn"] <= chattering.CHATTER_RATIO for r in loops)
    assert loops[0]["switching_spans"] and "burst" in claim["condition"]
    assert (claim["counterexample"] is not None) == (verdict == "refuted")


class _Run:
    # What sgn_gain reads of a SimResult.
    def __init__(self, fhat, ghat, eps):
        self.fhat, self.ghat, self.eps = (np.asarray(a, float)[:, None] for a in (fhat, ghat, eps))


def test_the_sgn_gain_is_the_margin_over_the_largest_lumped_term():
    # f + g + d = fhat + ghat - eps: 1 + 2 - (-4) = 7 at the second sample, the largest.
    run = _Run([0.5, 1.0, -2.0], [0.0, 2.0, 1.0], [0.0, -4.0, 3.0])
    assert chattering.sgn_gain(run, 0) == chattering.SGN_MARGIN * 7.0
    # The plant's scale carries over: the same run in units 100 times smaller.
    big = _Run(*(100.0 * a[:, 0] for a in (run.fhat, run.ghat, run.eps)))
    assert chattering.sgn_gain(big, 0) == pytest.approx(100.0 * chattering.sgn_gain(run, 0))
    assert chattering.sgn_gain(_Run([0.0], [0.0], [0.0]), 0) == 1.0


def test_the_sgn_yardstick_slides_on_example_1():
    # With K = 20 (below max |f + g + d| = 45.6 of loop 2) the sgn law lost the sliding mode:
    # |s| reached 1.04 after 1 s. With K of sgn_gain it stays in the sampled law's band ~K dt.
    from fvsafc.audit import traces

    run, _ = traces.example_run("example1")
    base, ctrls = traces.example_run("example1", "nominal", 0, 1.0, "sgn")
    for i, c in enumerate(ctrls):
        K = c.reaching_params[0]
        assert c.reaching == "sign" and K == chattering.sgn_gain(run, i)
        assert np.abs(base.s[base.t >= 1.0, i]).max() <= 2.0 * K * base.dt

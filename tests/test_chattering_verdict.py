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

from fvsafc.audit import traces
from fvsafc.cli import main

PLANTS = Path(__file__).parents[1] / "analysis" / "plants"
DT = 1e-3
T = np.arange(4000) * DT
T_FROM = 2.0


def _row(u, ueq, sgn_hf=20.0):
    ours = traces.chattering(u, T, t_from=T_FROM)
    q = traces.chattering(ueq, T, t_from=T_FROM)
    fraction, spans = traces.switching_spans(u, T, t_from=T_FROM, plant_hf=q["hf_rms"])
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
    verdict, condition, counterexample = traces.chattering_verdict([row])
    assert verdict == "holds under" and counterexample is None
    assert condition.startswith("outside bursts where u switches at the sampling rate")
    assert "1 burst" in condition and "[3.0" in condition


def test_a_cycle_over_most_of_the_interval_refutes_it():
    row = _row(SMOOTH + ALTERNATE * (T >= 2.5), SMOOTH)      # 75 % of [2, 4] s
    verdict, condition, counterexample = traces.chattering_verdict([row])
    assert verdict == "refuted" and "reduced, not removed" in condition
    assert counterexample["loop"] == 1 and counterexample["switching_fraction"] > 0.7


def test_what_the_plant_carries_and_rare_reversals_are_not_switching():
    # Noise passed through eps: u_eq has it too, u no more than a few times over.
    noise = np.random.default_rng(0).uniform(-0.3, 0.3, T.size)
    row = _row(SMOOTH + noise, SMOOTH + 0.5 * noise)
    assert row["fvsafc"]["reversals_per_s"] * DT > 0.5 and not row["switching_spans"]
    assert traces.chattering_verdict([row]) == ("holds", "", None)
    # A step every 15 samples reverses at 13 % of them: no cycle, however far above u_eq.
    rare = SMOOTH + 0.04 * (np.arange(T.size) % 15 == 0)
    assert traces.chattering_verdict([_row(rare, SMOOTH)])[0] == "holds"
    # Above 5 % of the sgn law's: refuted, with the loop and its ratio.
    verdict, _, counterexample = traces.chattering_verdict([_row(SMOOTH + ALTERNATE, SMOOTH,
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
    assert all(r["hf_ratio_to_sgn"] <= traces.CHATTER_RATIO for r in loops)
    assert loops[0]["switching_spans"] and "burst" in claim["condition"]
    assert (claim["counterexample"] is not None) == (verdict == "refuted")

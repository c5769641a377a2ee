"""Fig. 2's "chattering-free", judged so that a small switching cycle is not called absent.

Below 5 % of the sgn law's high-frequency RMS the claim had held outright, also on the docs'
pendulum, whose u reverses direction at 65 % of the samples: a switching cycle of the sampled
law, 6,750 times the high-frequency RMS of the plant's own equivalent control. Such a loop now
gets "holds under" (reduced, not removed); disturbance noise passed through eps, which the
equivalent control carries as well, does not count as switching.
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


def _row(u, ueq, sgn_hf=20.0):
    ours = traces.chattering(u, T, t_from=2.0)
    q = traces.chattering(ueq, T, t_from=2.0)
    return {"loop": 1, "fvsafc": ours, "equivalent_control": q,
            "sgn_smc": {"hf_rms": sgn_hf}, "hf_ratio_to_sgn": ours["hf_rms"] / sgn_hf,
            "reversal_share": ours["reversals_per_s"] * DT,
            "switching": traces.residual_switching(ours, q, DT)}


def test_a_period_two_cycle_is_switching_and_noise_the_plant_carries_is_not():
    smooth = np.sin(T)
    cycle = smooth + 0.04 * (-1.0) ** np.arange(T.size)     # the cart's: every sample
    row = _row(cycle, smooth)
    assert row["reversal_share"] > 0.99 and row["switching"]
    verdict, condition = traces.chattering_verdict([row])
    assert verdict == "holds under" and "reduced, not removed" in condition
    assert "at 100% of the samples" in condition
    # Noise passed through eps: u_eq has it too, u no more than a few times over.
    noise = np.random.default_rng(0).uniform(-0.3, 0.3, T.size)
    row = _row(smooth + noise, smooth + 0.5 * noise)
    assert row["reversal_share"] > 0.5 and not row["switching"]
    assert traces.chattering_verdict([row]) == ("holds", "")
    # Rare reversals (Example 1's 6-7 %) are not a cycle, however far above u_eq.
    rare = smooth + 0.04 * (np.arange(T.size) % 15 == 0)
    row = _row(rare, smooth)
    assert row["reversal_share"] < traces.SWITCHING_REVERSALS and not row["switching"]
    assert traces.chattering_verdict([row]) == ("holds", "")
    # Above 5 % of the sgn law's: refuted, switching or not.
    assert traces.chattering_verdict([_row(cycle, smooth, sgn_hf=0.5)])[0] == "refuted"


@pytest.mark.parametrize("plant, verdict", [("pendulum.toml", "holds under"),
                                            ("coupled.toml", "holds")])
def test_the_plant_ledger_tells_a_switching_cycle_from_a_smooth_control(plant, verdict, capsys):
    assert main(["verify", str(PLANTS / plant), "--profile", "ci", "--only", "sim.chattering",
                 "--json"]) == 0
    claim = json.loads(capsys.readouterr().out)["claims"][0]
    assert claim["verdict"] == verdict
    loops = claim["ours"]["loops"]
    assert all(r["hf_ratio_to_sgn"] <= traces.CHATTER_RATIO for r in loops)
    assert [r["switching"] for r in loops].count(True) == (verdict == "holds under")
    if verdict == "holds under":
        assert "times its equivalent control's" in claim["condition"]

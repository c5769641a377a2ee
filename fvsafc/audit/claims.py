"""Every claim of Montazeri et al. (2022), in paper order, with where it stands, the judge that
gives its verdict and the tests that assert it: the table :data:`CLAIMS` of the claims ledger.

The judges of the analytic claims are in :mod:`fvsafc.audit.analytic_claims`, those of the
claims made on closed-loop runs in :mod:`fvsafc.audit.simulation_claims`.
"""

from __future__ import annotations

from fvsafc.audit import analytic_claims as ac
from fvsafc.audit import simulation_claims as sc
from fvsafc.audit.evidence import ClaimSpec

__all__ = ["CLAIMS"]

_T = "pytest tests/test_properties.py -k "
_LEDGER_TEST = "pytest tests/test_ledger.py"

#: Every claim of the paper, in paper order.
CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec("surface.2", "Section 2, below (4)",
              "Surface (2) has a globally finite-time stable attractor at e = 0",
              ac.judge_surface_attractor, _T + "surface"),
    ClaimSpec("law.15-22", "(15), (22)",
              "Control law (15) gives the closed loop (22) of the surface (2)",
              ac.judge_law_closed_loop, "python proofs/control_law.py"),
    ClaimSpec("theorem1.bounded", "Theorem 1",
              "All closed-loop signals stay bounded", sc.judge_theorem1_bounded, _T + "bounded"),
    ClaimSpec("theorem1.reaching", "Theorem 1; (30)-(34)",
              "|s| <= delta is reached in finite time", sc.judge_theorem1_reaching,
              _T + "closed_loop_reaching"),
    ClaimSpec("theorem1.weights", "Theorem 1; (25)",
              "The weights v1, v2 converge to v1*, v2* with a fast rate",
              sc.judge_theorem1_weights, _LEDGER_TEST),
    ClaimSpec("lemma1", "Lemma 1, (16)-(20)",
              "V' <= -b1 V^w1 - b2 V^w2 settles within the bound (17)/(20)", ac.judge_lemma1,
              _T + "lemma1"),
    ClaimSpec("lemma2", "Lemma 2, (21)",
              "(a1^2 + ... + an^2)^p < (a1^p + ... + an^p)^2 for positive a_i, 0 < p < 2",
              ac.judge_lemma2, _T + "lemma2"),
    ClaimSpec("remark1", "Remark 1, (26)-(27)",
              "The Jacobian of (14) is (27), and it grows as eps -> 0 (faster near the minimum)",
              ac.judge_remark1, _T + "jacobian"),
    ClaimSpec("reaching.32", "(31)-(32)",
              "The reaching time is bounded by (32) with k1bar_min, k2bar_min",
              sc.judge_reaching_bound32, _T + "reaching"),
    ClaimSpec("layers.33-35", "(33)-(35)",
              "s s' < 0 outside |s| <= delta = min(delta1, delta2) for |Delta| <= D",
              ac.judge_layers_outside, _T + "layer"),
    ClaimSpec("layers.36-37", "(35)-(37)",
              "Inside |s| <= delta, |e| and |e'| converge into (36) and (37) in finite time",
              ac.judge_layers_inside, _T + "reduced"),
    ClaimSpec("layers.closed-loop", "Theorem 1; (33)-(37)",
              "After reaching, the closed loop stays in |s| <= delta and (36)-(37)",
              sc.judge_layers_closed_loop, _T + "after_reaching"),
    ClaimSpec("remark2", "Remark 2",
              "u of (15) is continuous (no chattering) and has no singularity", ac.judge_remark2,
              _T + "'singular or holder'"),
    ClaimSpec("remark3", "Remark 3",
              "Larger k1, k2 give a smaller layer delta and a larger control input",
              ac.judge_remark3, _T + "remark3"),
    ClaimSpec("sim.chattering", "Section 3, Example 1 (Fig. 2)",
              "The control signals are chattering-free", sc.judge_sim_chattering, _LEDGER_TEST),
    ClaimSpec("sim.overlap", "Section 3, Example 1 (Fig. 2)",
              "Desired and actual trajectories almost overlap after about 0.4 s",
              sc.judge_sim_overlap, _LEDGER_TEST),
    ClaimSpec("sim.rms.nominal", "Section 3, Example 1 (Fig. 2), (38)",
              "RMS tracking errors 0.1152 and 0.1591 rad", sc.judge_sim_rms("nominal"),
              _LEDGER_TEST),
    ClaimSpec("sim.rms.varying", "Section 3, Example 1 (Fig. 3)",
              "RMS 0.1168 and 0.1621 rad with +-50 % time-varying coefficients",
              sc.judge_sim_rms("varying"), _LEDGER_TEST),
    ClaimSpec("sim.rms.step", "Section 3, Example 1 (Fig. 4)",
              "RMS 0.1170 and 0.1627 rad with an added step disturbance",
              sc.judge_sim_rms("step"), _LEDGER_TEST),
    ClaimSpec("sim.table1", "Section 3, Example 2, Table 1",
              "e1, e1', e2, e2' stay within 5e-3 after 0.23, 0.27, 0.30, 0.38 s",
              sc.judge_sim_table1, _LEDGER_TEST),
    ClaimSpec("sim.example2-surface", "Section 3, Example 2 (Fig. 5c)",
              "|s| <= 5e-3 is reached by t = 0.30 s", sc.judge_sim_example2_surface,
              _LEDGER_TEST),
)

"""A sweep case whose f or g is not finite at its own initial state is invalid, with the reason.

``f = x1dot/x2`` with ``plant.x2`` swept over [1, 0]: the x2 = 0 case was stored "diverged"
at its first step, naming whichever state RK4 made NaN first (loop 1, x1); the file check
covers the file's own and the first case's initial state only.
"""

from __future__ import annotations

import json
import sqlite3

from conftest import FILE_GAINS  # noqa: E402

from fvsafc.experiments.schema import load_experiment
from fvsafc.experiments.sweep import run_sweep

FILE = f"""
[experiment]
name = "x2-swept"
[plant]
loops = 2
f = ["-2*x1 - x1dot/(1 + x2^2)", "-x2 + 0.1*x1dot/x2"]
g = ["0", "0"]
tau = ["0.1", "0.1"]
x0 = [0.2, 0.0, 1.0, 0.0]
[controller]
reference = ["0.2*sin(t)", "1"]
{FILE_GAINS}
[simulation]
t_final = 0.2
[sweep]
seeds = 2
[sweep.grid]
"plant.x2" = [1.0, 0.0, 0.5]
"""


def test_the_case_at_a_singular_initial_state_is_invalid_and_the_others_run(tmp_path):
    path = tmp_path / "x2.toml"
    path.write_text(FILE)
    store = tmp_path / "x2.sqlite"
    rep = run_sweep(load_experiment(path), store=store)
    assert rep.statuses == {"ok": 4, "invalid": 2}
    db = sqlite3.connect(store)
    rows = db.execute("SELECT params, status, message, rms_1 FROM cases").fetchall()
    db.close()
    for params, status, message, rms in rows:
        x2 = json.loads(params)["plant.x2"]
        if x2 == 0.0:
            assert status == "invalid" and rms is None
            # The file check's words (initial_state_problem), the same for every case.
            assert message.startswith("plant.f[1] (loop 2): ") and message.endswith(
                "is not finite at the initial state (x1 = 0.2, x1dot = 0, x2 = 0, x2dot = 0, "
                "history the same, t = 0)"), message
        else:
            assert (status, message) == ("ok", "") and rms > 0

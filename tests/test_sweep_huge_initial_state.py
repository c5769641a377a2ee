"""A finite but huge swept initial state, whose s(0) overflows, is stored as ``invalid`` naming
the loop, and the sweep goes on: the bound (32) of an infinite s(0) had raised outside the
group's refusal and stopped the whole sweep with "s0 must be finite, got inf", naming no case,
at every resume."""

from __future__ import annotations

from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.store import ResultStore
from fvsafc.experiments.sweep import run_sweep

HUGE = '''
[experiment]
name = "huge"
[plant]
example = "example1"
[simulation]
t_final = 0.1
[sweep]
seeds = 1
[sweep.grid]
"plant.x1" = [0.1, 1e300]
'''


def test_a_huge_initial_state_is_invalid_and_the_sweep_goes_on(tmp_path):
    (tmp_path / "huge.toml").write_text(HUGE)
    exp = load_experiment(tmp_path / "huge.toml")
    report = run_sweep(exp, store=tmp_path / "huge.sqlite")
    assert (report.cases_done, report.invalid) == (2, 1)
    with ResultStore(tmp_path / "huge.sqlite", exp.fingerprint, 2, read_only=True) as db:
        rows = {r["params"]["plant.x1"]: r for r in db.rows()}
    assert rows[0.1]["status"] == "ok" and rows[0.1]["reach_bound_1"] > 0
    assert rows[1e300]["status"] == "invalid"
    assert rows[1e300]["message"].startswith("s(0) of loop 1 is not finite at the initial state "
                                             "[1e+300, ")
    assert rows[1e300]["s0_1"] is None and rows[1e300]["rms_1"] is None

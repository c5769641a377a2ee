"""Sweep rows: the grouped chunk (configuration resolved once per group, draws reused, s(0) and
bound columns per group) stores the numbers a plain case-by-case computation gives, bit for bit;
the layer of the reaching time computed for every case at once equals one call per case."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.control.laws import surface_function
from fvsafc.experiments.build import swept_key
from fvsafc.experiments.experiment import build, initial_weights, n_rules, parse_experiment
from fvsafc.experiments.store import STATUS_INVALID, SWEEP_COLUMNS, open_read_only, read_rows
from fvsafc.experiments.store_columns import REACHING_NAMES
from fvsafc.experiments.sweep import run_cases, run_sweep
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.metrics import METRIC_NAMES, reaching_layer
from fvsafc.simulation.result import STATUS_OK
from fvsafc.simulation.simulator import simulate_batch
from fvsafc.theory.bounds import boundary_layer, reaching_time

# A grid over a gain and a state component, a random state component and a random gain of
# loop 2 (a normal draw: the seeds that draw k2 <= 0 are refused when their controllers are
# built): groups differ by grid point and drawn gain, cases by their drawn initial state.
MIXED = '''
[experiment]
name = "mixed"
[plant]
example = "example1"
[simulation]
t_final = 0.3
[sweep]
seeds = 3
batch_size = 5
[sweep.grid]
"controller.k1" = [150.0, 190.0]
"plant.x2" = [0.4, 0.7]
[sweep.random]
"plant.x1" = {spread = 0.3}
"controller.loop2.k2" = {normal = [10.0, 20.0]}
'''

# Only initial states drawn: one group per grid point, several cases per batch.
SEEDS = '''
[experiment]
name = "seeds"
[plant]
example = "example1"
[simulation]
t_final = 0.3
[sweep]
seeds = 6
batch_size = 6
[sweep.random]
"plant.x0" = {spread = 0.5}
'''


def _case_by_case(exp, case) -> dict:
    """The row of one case from its own full configuration: no grouping, nothing reused."""
    from fvsafc.common.errors import ParameterError

    base = {"key": case.key, "case_index": case.index, "seed": case.seed,
            "params": case.params, "drawn": exp.draw(case.seed)}
    try:
        cfg = exp.resolve(case.params, case.seed)
        b = build(cfg)
        s = b.simulation
        x0 = np.array([cfg["plant"]["x0"]], float)
        weights = initial_weights(case.seed, b.plant.n_loops, n_rules(b))[None]
        res = simulate_batch(b.plant, list(b.controllers), x0, weights, s["t_final"],
                             dt=s["dt"], substeps=s["substeps"], seed=s["seed"],
                             band=s["band"], divergence_bound=s["divergence_bound"])
    except ParameterError as exc:
        n = exp.config["plant"]["loops"]
        # The refusal named as the sweep spells the path that set the gain.
        message = swept_key(" ".join(str(exc).split()), {**case.params, **base["drawn"]})
        return {**base, "status": STATUS_INVALID, "message": message,
                "fail_step": -1, **{m: [None] * n for m in (*METRIC_NAMES, *SWEEP_COLUMNS)}}
    status = str(res.status[0])
    row = {**base, "status": status, "message": "" if status == STATUS_OK else
           str(res.message[0]), "fail_step": int(res.fail_step[0])}
    for m in METRIC_NAMES:
        row[m] = [float(v) for v in res.values[m][0]]
    s0, bound = [], []
    for i, c in enumerate(b.controllers):
        xd, xd1, _ = (float(exact_lambdify(t_sym, e, "numpy")(0.0))
                      for e in c.reference_derivatives())
        s0.append(float(surface_function(c.surface)(x0[0, 2 * i] - xd, x0[0, 2 * i + 1] - xd1,
                                                    *c.surface_params)))
        k1, k2, w1, w2 = c.reaching_params
        bound.append(float(reaching_time(abs(s0[-1]), k1, k2, w1, w2)))
    row["s0"], row["reach_bound"] = s0, bound
    # No [sweep] reaching in these files: its columns are empty (NaN in a row, NULL stored).
    row.update({m: [float("nan")] * len(s0) for m in REACHING_NAMES})
    return row


def _same(a: dict, b: dict) -> bool:
    # JSON with repr floats: equal text means equal bits (NaN included).
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


@pytest.mark.parametrize("text", [MIXED, SEEDS], ids=["mixed", "seeds"])
def test_chunk_rows_equal_case_by_case_rows_bit_for_bit(text, tmp_path):
    exp = parse_experiment(text, str(tmp_path / "e.toml"))
    cases = list(exp.cases())
    rows = run_cases(exp.source, exp.file, [(c.index, c.seed, c.params, c.key) for c in cases])
    assert sorted(r["case_index"] for r in rows) == list(range(exp.n_cases))
    by_index = {r["case_index"]: r for r in rows}
    for case in cases:
        want = _case_by_case(exp, case)
        assert _same(by_index[case.index], want), case
    statuses = {r["status"] for r in rows}
    assert STATUS_OK in statuses
    assert (STATUS_INVALID in statuses) == (text is MIXED)
    assert rows.batch_seconds > 0


def test_stored_rows_equal_case_by_case_rows(tmp_path):
    exp = parse_experiment(SEEDS, str(tmp_path / "e.toml"))
    store = tmp_path / "s.sqlite"
    run_sweep(exp, store=store, limit=2)
    rep = run_sweep(exp, store=store)   # resumed: the other cases only
    assert (rep.cases_run_now, rep.cases_done) == (exp.n_cases - 2, exp.n_cases)
    db, _ = open_read_only(store)
    stored = {r["case_index"]: r for r in read_rows(db, store)}
    db.close()
    for case in exp.cases():
        want = _case_by_case(exp, case)
        for m in (*METRIC_NAMES, *SWEEP_COLUMNS):
            for i in range(2):
                assert np.float64(stored[case.index][f"{m}_{i + 1}"]).tobytes() == \
                    np.float64(want[m][i]).tobytes(), (case.index, m, i)


def test_reaching_layer_of_all_cases_equals_one_call_per_case():
    from fvsafc.examples import paper as examples

    _, controllers = examples.get_example("example1")
    rng = np.random.default_rng(3)
    d = np.stack([rng.uniform(0.0, 5.0, 300), 10.0 ** rng.uniform(-9, 3, 300)], axis=1)
    d[::7, 0] = 0.0   # no tail estimate: the band
    band = 5e-3
    got = reaching_layer(controllers, d, band)
    for j in range(d.shape[0]):
        for i, c in enumerate(controllers):
            k1, k2, w1, w2 = c.reaching_params
            want = band if d[j, i] <= 0 else max(
                band, float(boundary_layer(d[j, i], k1, k2, w1, w2).delta))
            assert got[j, i].tobytes() == np.float64(want).tobytes(), (j, i)
    assert np.any(got > band) and np.any(got == band)

"""Run options given as numpy scalars (float32 from an array, int64 from a range) run the same
compiled loop as Python numbers: same bits, no second specialisation, no overflow warning
from the size estimate."""

from __future__ import annotations

import numpy as np

from fvsafc.examples.paper import get_example
from fvsafc.simulation.compiled import plant_module
from fvsafc.simulation.simulator import simulate, simulate_batch

DT = 2.0 ** -10   # exact in float32, so both runs have the same period
BAND = 2.0 ** -7


def test_numpy_scalars_run_the_same_compiled_loop_bit_for_bit():
    plant, ctrls = get_example("example2")
    ref = simulate(plant, ctrls, 0.125, dt=DT, band=BAND, seed=1)
    run = plant_module(plant.sampled_data_form(DT)).loop_module.run
    n_sig = len(run.signatures)
    res = simulate(plant, ctrls, np.float32(0.125), dt=np.float32(DT), band=np.float32(BAND),
                   divergence_bound=np.float32(1e6), substeps=np.int64(1), seed=np.int64(1))
    assert len(run.signatures) == n_sig
    assert type(res.dt) is float and res.dt == ref.dt
    assert np.array_equal(res.x, ref.x) and np.array_equal(res.u, ref.u)
    assert res.metrics.as_dict() == ref.metrics.as_dict()
    w = ref.weights[None]
    a = simulate_batch(plant, ctrls, [plant.x0], w, 0.125, dt=DT, band=BAND, seed=1)
    b = simulate_batch(plant, ctrls, [plant.x0], w, np.float32(0.125), dt=np.float32(DT),
                       band=np.float32(BAND), seed=1)
    assert len(run.signatures) == n_sig
    assert all(np.array_equal(a.values[k], b.values[k], equal_nan=True) for k in a.values)
    assert np.array_equal(a.rms[0], np.asarray(ref.metrics.rms))

"""A batch's wall_time_s is the time in the compiled loops, as for simulate: the first batch of
a process loads (or compiles) the loop outside the timing, so it reports what a later batch
of the same cases reports, not the load."""

from __future__ import annotations

import json
import subprocess
import sys

_SCRIPT = r"""
import json
import numpy as np
from fvsafc.examples.paper import get_example
from fvsafc.simulation.simulator import simulate_batch
plant, ctrls = get_example("example2")
w = np.random.default_rng(0).uniform(0.0, 1.0, (4, 2, 2, 81))
x0 = np.tile(plant.x0, (4, 1))
runs = [simulate_batch(plant, ctrls, x0, w, 0.2, seed=1) for _ in range(3)]
print(json.dumps({"walls": [r.wall_time_s for r in runs],
                  "same": all(np.array_equal(r.rms, runs[0].rms) for r in runs)}))
"""


def test_the_first_batch_of_a_process_does_not_time_the_load():
    # Warm the cache in a process of its own (a plant's first run compiles it).
    subprocess.run([sys.executable, "-c", _SCRIPT], check=True, capture_output=True,
                   timeout=600)
    out = subprocess.run([sys.executable, "-c", _SCRIPT], check=True, capture_output=True,
                         text=True, timeout=600)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    first, later = got["walls"][0], min(got["walls"][1:])
    assert got["same"]
    # Loading the cached machine code alone took 0.35 s against 0.01 s per batch.
    assert first <= 5 * later + 0.05, got["walls"]

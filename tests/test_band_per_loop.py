"""A settle band per loop: loops in other units (a cart in m, an arm in rad) need not share
one tolerance. ``simulate(band=[...])``, ``simulate_batch`` and ``[simulation] band = [...]``
measure each loop's settle and entry times against its own band; the dynamics do not change."""

from __future__ import annotations

import json
import sqlite3

import matplotlib
import numpy as np
import pytest

from fvsafc.cli import main
from fvsafc.common.errors import ParameterError
from fvsafc.examples import paper as examples
from fvsafc.experiments.experiment import ExperimentError, parse_experiment
from fvsafc.simulation.metrics import compute_metrics
from fvsafc.simulation.simulator import simulate, simulate_batch

matplotlib.use("Agg")

BANDS = (5e-3, 0.05)


@pytest.fixture(scope="module")
def runs():
    plant, controllers = examples.get_example("example1")
    shared = simulate(plant, controllers, 1.0, band=BANDS[0])
    own = simulate(plant, controllers, 1.0, band=list(BANDS))
    return plant, controllers, shared, own


def test_each_loop_is_measured_against_its_own_band(runs):
    plant, controllers, shared, own = runs
    np.testing.assert_array_equal(own.x, shared.x)   # the band is no input of the loop
    assert own.metrics.band == BANDS and shared.metrics.band == BANDS[0]
    m, s = own.metrics, shared.metrics
    for key in ("e", "edot", "s"):
        assert m.settle_time[key][0] == s.settle_time[key][0]
        assert m.first_entry[key][0] == s.first_entry[key][0]
    # Loop 2 enters its wider band earlier than the narrow one.
    assert m.first_entry["e"][1] < s.first_entry["e"][1]
    # The compiled loop's streams against the traces' definition, loop by loop.
    traced = compute_metrics(own.t, own.e, own.edot, own.s, own.u, eps=own.eps, band=list(BANDS),
                             delta=own.delta, t_end=1.0)
    for key in ("e", "edot", "s"):
        np.testing.assert_allclose(m.settle_time[key], traced.settle_time[key], rtol=1e-12)
        np.testing.assert_allclose(m.first_entry[key], traced.first_entry[key], rtol=1e-12)


def test_a_batch_case_is_the_single_run_bit_for_bit(runs):
    plant, controllers, _, own = runs
    batch = simulate_batch(plant, controllers, np.array([plant.x0]), own.weights[None], 1.0,
                           band=list(BANDS))
    assert batch.band == BANDS
    for name, values in batch.values.items():
        np.testing.assert_array_equal(values[0], getattr(own.metrics, name), err_msg=name)


def test_the_error_figure_shades_each_loop_s_band(runs):
    own = runs[3]
    fig = own.plot("error")
    spans = []
    for ax in fig.axes[::2][:2]:   # the e panels of loops 1 and 2 (insets are children)
        patch = next(p for p in ax.patches if p.get_label().startswith("|.| <="))
        spans.append(patch.get_label())
    assert spans == ["|.| <= 0.005", "|.| <= 0.05"]


@pytest.mark.parametrize("band, message", [
    ([5e-3], r"band must be a number or one per loop \(2\), got \[0.005\]"),
    ([5e-3, -1.0], r"band\[1\] must be a finite number > 0, got -1.0"),
    ([5e-3, float("nan")], r"band\[1\] must be a finite number > 0, got nan"),
    ("wide", "band must be a "),
    ([5e-3, [0.05]], r"band must be a number or one per loop \(2\)"),
])
def test_a_bad_band_is_refused_naming_the_loop(runs, band, message):
    plant, controllers = runs[0], runs[1]
    with pytest.raises(ParameterError, match=message):
        simulate(plant, controllers, 1.0, band=band)


FILE = """
[plant]
example = "example1"
units = ["m", "rad"]
[simulation]
t_final = 0.3
band = {band}
[sweep]
seeds = 2
"""


@pytest.mark.parametrize("band, key", [("[0.005]", "simulation.band"),
                                       ("[0.005, 0.0]", "simulation.band[1]"),
                                       ('[0.005, "x"]', "simulation.band[1]")])
def test_a_file_s_bad_band_is_refused_by_its_key(band, key):
    with pytest.raises(ExperimentError, match=key.replace("[", r"\[").replace("]", r"\]")):
        parse_experiment(FILE.format(band=band), "probe.toml")


def test_a_sweep_stores_and_summarises_the_bands_of_the_file(tmp_path):
    file = tmp_path / "bands.toml"
    file.write_text(FILE.format(band="[0.005, 0.05]"))
    assert parse_experiment(file.read_text(), str(file)).config["simulation"]["band"] == [
        0.005, 0.05]
    assert main(["sweep", str(file), "--summary", str(tmp_path / "s")]) == 0
    db = sqlite3.connect(tmp_path / "bands.sqlite")
    meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
    first_in = db.execute("SELECT first_entry_e_2 FROM cases ORDER BY case_index").fetchall()
    db.close()
    assert json.loads(meta["band"]) == [0.005, 0.05]
    # The stored rows are the runs' own, against loop 2's band.
    plant, controllers = examples.get_example("example1")
    run = simulate(plant, controllers, 0.3, band=[0.005, 0.05], seed=0)
    assert first_in[0][0] == run.metrics.first_entry["e"][1]
    # Reopening the store (a resumed sweep) reads the list back.
    assert main(["sweep", str(file), "--summary", str(tmp_path / "t")]) == 0

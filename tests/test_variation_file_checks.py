"""``[plant.variation]`` is checked when the file is read, as a run would design its filter:
a cut-off at or above the Nyquist rate of the file's dt, an order double precision cannot
design (scipy overflows) or whose output underflows to 0 over the run (the peak normalisation
then gives NaN coefficients), and an amplitude of 1 or more are refused naming the key, never
a traceback or a run that 'diverges' at its first step with x = nan."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import FILE_GAINS  # noqa: E402

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.experiment import ExperimentError, parse_experiment
from fvsafc.model.plant import CoefficientVariation

BASE = """
[plant]
loops = 1
f = ["-k*x1 - 0.2*x1dot"]
g = ["0.1*x1_tau"]
tau = ["0.2"]
x0 = [0.2, 0.0]

[plant.parameters]
k = 2.0

[plant.variation]
{variation}

[controller]
reference = ["0.1*sin(t)"]
{gains}
[simulation]
t_final = 3.0
"""


@pytest.mark.parametrize("variation,key,words", [
    ("cutoff_hz = 1e6", "plant.variation.cutoff_hz", "Nyquist rate 0.5/dt = 500 Hz"),
    ("cutoff_hz = 500.0", "plant.variation.cutoff_hz", "Nyquist rate 0.5/dt = 500 Hz"),
    # Beyond 64 at once: designing the filter first took 44 s to refuse order = 100000.
    ("order = 100000\ncutoff_hz = 2.0", "plant.variation.order", "must be <= 64"),
    ("order = 400\ncutoff_hz = 450.0", "plant.variation.order", "must be <= 64"),
    ("order = 150\ncutoff_hz = 2.0", "plant.variation.order", "must be <= 64"),
    # A cut-off no order can filter at names the cut-off; "lower the order" was the advice
    # even at order 1. One a first-order filter takes names the order, which it then is.
    ("cutoff_hz = 5e-324", "plant.variation.cutoff_hz", "at any order: the Butterworth"),
    ("cutoff_hz = 5e-324\norder = 1", "plant.variation.cutoff_hz", "; raise the cut-off"),
    ("cutoff_hz = 1e-300", "plant.variation.order", "underflows); lower the order"),
    ("amplitude = 1.5", "plant.variation.amplitude", "must be < 1"),
    ("amplitude = 1.0", "plant.variation.amplitude", "must be < 1"),
])
def test_a_variation_no_run_could_use_is_refused_naming_the_key(variation, key, words):
    with pytest.raises(ExperimentError) as err:
        parse_experiment(BASE.format(variation=variation, gains=FILE_GAINS), "v.toml")
    message = str(err.value)
    assert f"v.toml: {key}: " in message and words in message
    assert "\n" not in message


@pytest.mark.parametrize("variation", ["order = 2\ncutoff_hz = 2.0", "order = 40",
                                       "amplitude = 0.0\norder = 64",
                                       "cutoff_hz = 1e-300\norder = 1"])
def test_usable_variations_are_kept(variation):
    exp = parse_experiment(BASE.format(variation=variation, gains=FILE_GAINS), "v.toml")
    assert exp.config["plant"]["variation"]


def test_the_table_raises_a_parameter_error_not_scipys_overflow():
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="cannot be designed"):
        CoefficientVariation(0.3, 450.0, 400).table(np.ones(2), 100, 1e-3, rng)
    with pytest.raises(ParameterError, match="underflows"):
        CoefficientVariation(0.3, 2.0, 150).table(np.ones(2), 3000, 1e-3, rng)
    table = CoefficientVariation(0.3, 2.0, 2).table(np.ones(2), 3000, 1e-3, rng)
    assert np.all(np.isfinite(table)) and np.isclose(np.max(np.abs(table - 1.0)), 0.3)



@pytest.mark.parametrize("t_final", ["1e9", "1e5"])
def test_a_long_run_is_refused_by_its_memory_without_drawing_its_noise(tmp_path, capsys,
                                                                      t_final):
    # The read-time probe drew the noise of the whole run: t_final = 1e9 died allocating
    # 7 TiB with a traceback, 1e5 took 3.3 GB, before the run's memory check refused it.
    import tracemalloc

    from fvsafc.cli import main

    text = BASE.format(variation="amplitude = 0.3\ncutoff_hz = 2.0", gains=FILE_GAINS)
    path = tmp_path / "long.toml"
    path.write_text(text.replace("t_final = 3.0", f"t_final = {t_final}"))
    tracemalloc.start()
    try:
        assert main(["validate", str(path)]) == 1
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "run needs" in err and "FVSAFC_MAX_MEMORY_GB" in err
    assert peak < 100e6, peak


def test_a_long_run_still_has_its_filter_design_checked():
    long = CoefficientVariation(0.3, 600.0, 2)   # above the Nyquist rate of dt = 1 ms
    assert "Nyquist rate 0.5/dt = 500 Hz" in long.problem(10**9, 1e-3)
    assert CoefficientVariation(0.3, 2.0, 2).problem(10**9, 1e-3) is None

"""The unit, band and loop names a notebook passes to SimResult.save, to_pandas, plot and
to_timeresponse are checked like a plant's: a number, markup, or the wrong count is named,
never a TypeError from deep inside, nor silently dropped or drawn."""

from __future__ import annotations

import matplotlib
import pytest

from fvsafc.common.errors import ParameterError

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def run(synthetic_run):
    return synthetic_run(50)


@pytest.mark.parametrize("unit, message", [
    (5, r"unit must be a text or one text per loop \(2\), got int 5"),
    ("$x$", r"unit must not hold \$"),
    (["m"], r"unit must be a text or one text per loop \(2\), got 1: \['m'\]"),
    (["m", 3], "unit must be a printable text of 1 to 16 characters"),
    ("", "unit must be a printable text"),
])
def test_a_bad_unit_is_named_by_every_output(run, tmp_path, unit, message):
    for out in (lambda: run.save(tmp_path / "r.csv", unit=unit),
                lambda: run.to_timeresponse(unit=unit), lambda: run.plot("error", unit=unit)):
        with pytest.raises(ParameterError, match=message):
            out()
    assert not (tmp_path / "r.csv").exists()


def test_good_units_still_label_the_columns(run, tmp_path):
    from fvsafc.simulation.export import load_saved

    _, units, _ = load_saved(run.save(tmp_path / "a.csv", unit=["deg", "mm"]))
    assert units["x1"] == "deg" and units["x2dot"] == "mm/s"
    _, units, _ = load_saved(run.save(tmp_path / "b.csv", unit="cm"))
    assert units["u2"] == "cm/s^2"
    _, units, _ = load_saved(run.save(tmp_path / "c.csv"))
    assert units["x2"] == "rad"


@pytest.mark.parametrize("kw, message", [
    ({"band": "a"}, "band must be a real number, got str 'a'"),
    ({"band": -1.0}, "band must be a finite number > 0, got -1.0"),
    ({"band": float("nan")}, "band must be a finite number > 0, got nan"),
    ({"loop_names": ["a"]}, r"loop_names must hold one text per loop \(2\), got \['a'\]"),
    ({"loop_names": "ab"}, "loop_names must be a sequence"),
    ({"loop_names": [1, 2]}, r"loop_names must hold one text per loop \(2\), got \[1, 2\]"),
])
def test_plot_names_a_bad_band_or_loop_names(run, kw, message):
    with pytest.raises(ParameterError, match=message):
        run.plot("error", **kw)


def test_plot_takes_good_names_and_band(run):
    import matplotlib.pyplot as plt

    fig = run.plot("error", band=0.01, loop_names=["left", "right"], unit="deg")
    assert "left" in fig.axes[0].get_ylabel() and "deg" in fig.axes[0].get_ylabel()
    plt.close(fig)

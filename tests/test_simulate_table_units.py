"""simulate's metrics table: where the loops' outputs have different units, every value of a
quantity with a unit carries its own (u in rad/s^2, not under a column headed '(rad)' alone)."""

from __future__ import annotations

from types import SimpleNamespace

from fvsafc.cli.simulate import metrics_table

METRICS = SimpleNamespace(rms=[0.08146, 0.09732], settle_time={"e": [0.305, 0.333],
                                                                "edot": [0.401, 0.426],
                                                                "s": [0.213, 0.252]},
                          reach_time=[0.214, 0.253], max_abs_u=[131.2, 164.6],
                          chattering=[44.63, 53.67], energy=[308.1, 462.4])


def _row(lines, name):
    return next(line for line in lines if line.startswith(name))


def test_mixed_units_are_given_per_cell():
    lines = metrics_table(METRICS, [0.005, 0.005], ["rad", "m"])
    assert "loop 1 (rad)" in lines[0] and "loop 2 (m)" in lines[0]
    assert "131.2 rad/s^2" in _row(lines, "max |u|") and "164.6 m/s^2" in _row(lines, "max |u|")
    assert "44.63 rad/s^3" in _row(lines, "chattering") and "53.67 m/s^3" in _row(lines,
                                                                                "chattering")
    assert "308.1 rad^2/s^3" in _row(lines, "energy") and "462.4 m^2/s^3" in _row(lines,
                                                                                 "energy")
    assert "0.08146 rad" in _row(lines, "RMS e (38)") and "RMS e (38) [" not in "\n".join(lines)
    assert _row(lines, "settle |e| <= band [s]").split()[-2:] == ["0.305", "0.333"]


def test_a_shared_unit_stays_in_the_row_names():
    lines = metrics_table(METRICS, [0.005, 0.005], "rad")
    assert lines[0].split() == ["metric", "loop", "1", "loop", "2"]
    assert _row(lines, "max |u| [rad/s^2]").split()[-2:] == ["131.2", "164.6"]
    assert _row(lines, "energy int u^2 dt [rad^2/s^3]").split()[-2:] == ["308.1", "462.4"]
    plain = metrics_table(METRICS, [0.005, 0.005], None)
    assert _row(plain, "max |u| ").split()[-2:] == ["131.2", "164.6"]


def test_a_quantity_without_a_value_is_not_called_never():
    # A run of one sample: its total variation per second is 0/0, a time never reached is inf.
    one = SimpleNamespace(**{**vars(METRICS), "chattering": [float("nan"), float("nan")],
                             "reach_time": [float("inf"), float("inf")]})
    for units in ("rad", ["rad", "m"]):
        lines = metrics_table(one, [0.005, 0.005], units)
        assert _row(lines, "chattering").split()[-2:] == ["n/a", "n/a"], lines
        assert _row(lines, "reach |s|").split()[-2:] == ["never", "never"], lines


def test_a_settle_time_in_the_runs_last_tenth_is_marked_and_explained():
    # Inside the band only from 9.2 s of a 10-s run: the run cannot tell that it stays there.
    late = SimpleNamespace(**{**vars(METRICS), "settle_time": {"e": [9.2, 0.305],
                                                               "edot": [8.9, 0.401],
                                                               "s": [float("inf"), 0.213]}})
    lines = metrics_table(late, [0.005, 0.005], "rad", 10.0)
    assert _row(lines, "settle |e| <= band [s]").split()[-2:] == ["9.2*", "0.305"]
    assert _row(lines, "settle |e'| <= band [s]").split()[-2:] == ["8.9", "0.401"]
    assert _row(lines, "settle |s| <= band [s]").split()[-2:] == ["never", "0.213"]
    assert lines[-1].startswith("* inside the band only over the run's last 10% or less")
    # The same times in a 100-s run are early: no mark, no note.
    early = metrics_table(late, [0.005, 0.005], "rad", 100.0)
    assert "*" not in "\n".join(early) and len(early) == len(lines) - 1


def test_the_layer_is_in_the_unit_of_its_surface():
    # delta of (33)-(34) bounds s: in the unit of e for surface (2), of e' for the linear one
    # (Phi of a saturation law on s = e' + c e).
    from fvsafc.simulation.reaching import LoopLaw

    fast = LoopLaw("fast_terminal", "two_power", (), ())
    linear = LoopLaw("linear", "saturation", (), ())
    assert _row(metrics_table(METRICS, [0.005, 0.005], "m"), "layer").split()[-3:] == [
        "[m]", "0.005", "0.005"]
    lines = metrics_table(METRICS, [0.05, 0.05], "m", laws=[linear, linear])
    assert _row(lines, "layer").split()[-3:] == ["[m/s]", "0.05", "0.05"]
    lines = metrics_table(METRICS, [0.005, 0.05], "m", laws=[fast, linear])
    assert _row(lines, "layer").split()[-4:] == ["0.005", "m", "0.05", "m/s"]
    lines = metrics_table(METRICS, [0.005, 0.005], ["m", "rad"], laws=[fast, fast])
    assert _row(lines, "layer").split()[-4:] == ["0.005", "m", "0.005", "rad"]
    assert _row(metrics_table(METRICS, [0.005, 0.005], None), "layer").split()[-2:] == [
        "0.005", "0.005"]


def test_the_rows_are_the_metrics_that_name_one(monkeypatch):
    """The table is read off METRICS: a metric given a row shows up without touching the CLI."""
    import dataclasses

    from fvsafc.simulation import metrics

    tabled = [spec.table for spec in metrics.METRICS if spec.table is not None]
    lines = metrics_table(METRICS, [0.005, 0.005], "rad")
    assert len(lines) == 1 + len(tabled)
    assert [line.startswith(name) for line, name in zip(lines[1:], tabled)] == [True] * len(tabled)
    extra = dataclasses.replace(metrics.METRICS[0], table="twice the RMS row")
    monkeypatch.setattr(metrics, "METRICS", (*metrics.METRICS, extra))
    assert _row(metrics_table(METRICS, [0.005, 0.005], "rad"),
                "twice the RMS row [rad]").split()[-2:] == ["0.08146", "0.09732"]

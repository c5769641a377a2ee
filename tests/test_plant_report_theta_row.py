"""The plant report's table of reaching in N-time keeps a loop's row in its 12 columns when the
text in place of a bound holds a bar: ``|s(0)| = 0 already lies in its layer`` (a loop that
starts on its surface) had split the row, shifting every later cell one column right in
``index.md`` and ``index.html``."""

from __future__ import annotations

from fvsafc.report.html import split_row
from fvsafc.report.plant_report import theta_row

NO_BOUND = "|s(0)| = 0 already lies in its layer delta = 0.006581: (32) is not exercised"


def _record(**over) -> dict:
    layer = {"delta": 0.006581, "invariant": True, "e36_holds": True, "e37_holds": True}
    r = {"applicable": True, "loop": 1, "t_r": 0.0, "theta_r": 0.0, "T_to_delta": 0.0,
         "ratio": None, "inside_at_start": True, "N_min": 0.0, "t_bound": None,
         "no_bound": NO_BOUND, "layer": layer,
         "tail_layer": {"delta": 0.00252, "invariant": False}}
    r.update(over)
    return r


def test_a_bar_in_the_no_bound_text_stays_in_its_cell():
    cells = split_row(theta_row(_record()))
    assert len(cells) == 12, cells
    assert cells[6] == NO_BOUND, cells
    assert cells[7] == "0.006581", cells
    assert cells[11] == "**no**", cells


def test_a_loop_without_the_analysis_keeps_twelve_cells():
    row = theta_row({"applicable": False, "loop": 2, "reason": "|s| law: sign"})
    cells = split_row(row)
    assert len(cells) == 12, cells
    assert cells[1] == "|s| law: sign", cells


def test_the_layers_carry_the_loop_s_unit():
    # Loops in m and rad share the table; its delta columns had no unit at all.
    cells = split_row(theta_row(_record(), "m/s"))
    assert (cells[7], cells[10]) == ("0.006581 m/s", "0.00252 m/s"), cells
    assert split_row(theta_row(_record()))[10] == "0.00252"

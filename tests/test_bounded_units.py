"""Theorem 1's boundedness evidence on a plant of loops in m and rad gave one max |x| and one
max |u| over all loops, a number without a unit; it now gives them per loop, in its unit, and
the positions apart from the rates (max |x| over q and q' was "m (or m/s)")."""

from __future__ import annotations

from fvsafc.audit.plant_claims import _bounded_text

ROWS = [{"max_abs_u": 54.4, "max_v_norm": 9.0, "max_abs_q_loop": [1.43, 0.31, 0.9],
         "max_abs_qdot_loop": [2.5, 0.2, 0.1], "max_abs_u_loop": [54.4, 12.0, 3.0]},
        {"max_abs_u": 60.1, "max_v_norm": 9.5, "max_abs_q_loop": [1.2, 0.35, 0.8],
         "max_abs_qdot_loop": [2.0, 0.4, 0.3], "max_abs_u_loop": [40.0, 60.1, 2.0]}]


def test_loops_in_other_units_are_given_apart_each_in_its_unit():
    text = _bounded_text(ROWS, ("m", "rad", "m"))
    assert text == ("loop 1 max |q| = 1.43 m, max |q'| = 2.5 m/s, max |u| = 54.4 m/s^2; "
                    "loop 2 max |q| = 0.35 rad, max |q'| = 0.4 rad/s, max |u| = 60.1 rad/s^2; "
                    "loop 3 max |q| = 0.9 m, max |q'| = 0.3 m/s, max |u| = 3 m/s^2; "
                    "max |v| = 9.5")


def test_one_unit_keeps_one_figure_each():
    assert _bounded_text(ROWS, ("rad",) * 3) == (
        "max |q| = 1.43 rad, max |q'| = 2.5 rad/s, max |u| = 60.1 rad/s^2, max |v| = 9.5")
    assert _bounded_text(ROWS, ()) == ("max |q| = 1.43, max |q'| = 2.5, max |u| = 60.1, "
                                       "max |v| = 9.5")

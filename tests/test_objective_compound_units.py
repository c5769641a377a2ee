"""The weights of J are written per unit: a unit of more than letters and digits is
parenthesised, as the metric units are ((m/s)/s^2). ``2/m/s RMS_1`` read as 2/(m s) and
``0.5/N m RMS_2`` as 0.5 m/N."""

from __future__ import annotations

from fvsafc.studies.objective import objective_note, objective_text


def test_compound_units_are_parenthesised():
    text = objective_text((2.0, 0.5, 1.0), ("m/s", "N m", "rad"), "given")
    assert text == "J = 2/(m/s) RMS_1 + 0.5/(N m) RMS_2 + 1/rad RMS_3"


def test_the_dominance_note_writes_the_weight_per_unit_alike():
    note = objective_note((1e6, 1.0), ("m/s", "rad"), "fvsafc_rms")
    assert note.startswith("loop 1 weighs 1e+06/(m/s) in J: FVSAFC's RMS there is 1e-06 m/s"), note

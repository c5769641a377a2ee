"""The reaching report of a sliding controller on a surface other than (2).

Kind ``sliding`` with the terminal or the linear surface and the two-power reaching law ran,
then ``simulate`` died with a traceback: the report took the four gains of surface (2) from
every law to evaluate (36)-(37), which bound e and e' through (2) alone. The layer's
invariance is checked for every surface; (36)-(37) are None off (2)."""

from __future__ import annotations

import json

import pytest

from fvsafc.cli import main

FILE = """
[plant]
example = "example1"
[simulation]
t_final = 1.0
[controller]
kind = "sliding"
surface = "{surface}"
reaching = "two_power"
{gains}
k1 = 150.0
k2 = 60.0
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05
"""
SURFACES = {"terminal": "beta = 2.0\ngamma = 0.6", "linear": "c = 10.0",
            "fast_terminal": "sigma1 = 1.0\nsigma2 = 0.2\nmu1 = 1.8\nmu2 = 1.2"}


@pytest.mark.parametrize("surface", sorted(SURFACES))
def test_every_surface_gets_its_reaching_report(tmp_path, capsys, surface):
    path = tmp_path / f"{surface}.toml"
    path.write_text(FILE.format(surface=surface, gains=SURFACES[surface]))
    assert main(["simulate", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for loop in out["reaching"]:
        layer = loop["layer"]
        assert loop["applicable"] and isinstance(layer["invariant"], bool)
        assert layer["max_s_over_delta"] > 0
        if surface == "fast_terminal":
            assert layer["e36"] > 0 and layer["e37"] > 0
        else:
            assert (layer["e36"], layer["e37"], layer["e36_holds"]) == (None, None, None)
    assert main(["simulate", str(path)]) == 0
    assert "RMS e (38)" in capsys.readouterr().out

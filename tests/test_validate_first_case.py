"""``fvsafc validate`` on a sweep file says that the loops, gains and run it prints are those
of the sweep's first case (what ``fvsafc simulate FILE`` runs), not the file's own values."""

from __future__ import annotations

import json
from pathlib import Path

from fvsafc.cli import main

ROOT = Path(__file__).resolve().parents[1]
COUPLED = ROOT / "analysis" / "plants" / "coupled.toml"

SWEEP = """
[sweep]
seeds = 2
[sweep.grid]
"plant.kc" = [0.5, 2.0]
"controller.k1" = [80, 120]
"""


def test_validate_names_the_case_it_shows(tmp_path, capsys):
    path = tmp_path / "coupled_sweep.toml"
    path.write_text(COUPLED.read_text() + SWEEP)
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    # The file says kc = 2 and k1 = 120; the first case of the grid has kc = 0.5, k1 = 80.
    assert any("kc = 0.5" in line for line in out)
    assert out[1] == ("shown: the first of 8 cases (case seed 0: plant.kc = 0.5, "
                      "controller.k1 = 80), the run `fvsafc simulate` makes; "
                      "`fvsafc sweep` runs them all"), out[:3]
    assert main(["validate", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["case"] == {"seed": 0, "params": {"plant.kc": 0.5, "controller.k1": 80.0},
                         "drawn": {}}


def test_validate_of_a_single_run_has_no_case_line(capsys):
    assert main(["validate", str(COUPLED)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert not any(line.startswith("shown:") for line in out)


def test_validate_names_a_drawn_initial_state(tmp_path, capsys):
    path = tmp_path / "coupled_x0.toml"
    path.write_text(COUPLED.read_text()
                    + '\n[sweep]\nseeds = 3\n[sweep.random]\n"plant.x0" = {spread = 0.1}\n')
    assert main(["validate", str(path)]) == 0
    line = capsys.readouterr().out.splitlines()[1]
    assert line.startswith("shown: the first of 3 cases (case seed 0: plant.x0 = [0."), line

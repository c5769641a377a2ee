"""fvsafc sweep --summary labels with the file's units: they are labels outside the store's
fingerprint, so a file whose units were edited after its store was written still reads it, and
its summary must not carry the units recorded then."""

from __future__ import annotations

import json

from fvsafc.cli import main

EXPERIMENT = """\
[experiment]
name = "tiny_units"

[plant]
example = "example1"
units = "{unit}"

[simulation]
t_final = 0.01

[sweep]
seeds = 2
"""


def test_a_summary_takes_the_units_the_file_gives_now(tmp_path, capsys):
    file = tmp_path / "tiny.toml"
    file.write_text(EXPERIMENT.format(unit="mm"))
    assert main(["sweep", str(file), "--summary", str(tmp_path / "a")]) == 0
    first = json.loads((tmp_path / "a" / "summary.json").read_text())["units"]
    assert (first["rms"], first["max_abs_u"], first["delta"]) == ("mm", "mm/s^2", "mm")
    file.write_text(EXPERIMENT.format(unit="cm"))   # the same store: nothing is run again
    assert main(["sweep", str(file), "--summary", str(tmp_path / "b")]) == 0
    assert "ran 0 now" in capsys.readouterr().out
    units = json.loads((tmp_path / "b" / "summary.json").read_text())["units"]
    assert (units["rms"], units["max_abs_u"], units["delta"]) == ("cm", "cm/s^2", "cm")
    assert "| rms_worst_loop [cm] |" in (tmp_path / "b" / "worst_cases.md").read_text()

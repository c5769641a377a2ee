"""fvsafc sweep --summary labels with the file's units: they are labels outside the store's
fingerprint, so a file whose units were edited after its store was written still reads it, and
its summary must not carry the units recorded then."""

from __future__ import annotations

import json
import sqlite3

import numpy as np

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


MIXED = """\
[experiment]
name = "tiny_mixed"

[plant]
example = "example1"
units = {units}

[simulation]
t_final = 0.3

[sweep]
seeds = 3

[sweep.grid]
"controller.loop1.k1" = [150.0, 190.0]
"controller.loop2.k1" = [230.0, 270.0]
"""


def test_loops_in_other_units_are_summarised_loop_by_loop(tmp_path):
    # A worst loop over m and rad compared numbers of different kinds: the worst cases were
    # those of whichever unit gives the larger numbers, and one heatmap mixed both.
    file = tmp_path / "mixed.toml"
    file.write_text(MIXED.format(units='["m", "rad"]'))
    assert main(["sweep", str(file), "--summary", str(tmp_path / "s")]) == 0
    out = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert out["worst_rms_by"] == "rms_over_median_worst_loop"
    hm = out["heatmaps"]
    assert set(hm["mean_per_loop"]) == {"rms", "max_abs_u", "delta"}
    assert set(hm["mean_of_worst_loop"]) == {"settle_e"}   # seconds on both loops
    assert hm["loop_units"]["rms"] == ["m", "rad"]
    names = {f.rsplit("/", 1)[-1] for f in out["figures"]}
    assert {"heatmap_rms_loop1.png", "heatmap_rms_loop2.png", "heatmap_settle_e.png"} <= names
    assert "heatmap_rms.png" not in names
    # The ranking: each loop's RMS over its median across the cases, the worse loop per case.
    db = sqlite3.connect(tmp_path / "mixed.sqlite")
    rms = np.array(db.execute("SELECT rms_1, rms_2 FROM cases ORDER BY case_index").fetchall())
    db.close()
    score = np.max(rms / np.median(rms, axis=0), axis=1)
    top = [r["case_index"] for r in out["worst_rms"]]
    assert len(top) == 10 and top == np.argsort(-score, kind="stable")[:10].tolist()
    assert out["worst_rms"][0]["rms_over_median_worst_loop"] == score.max()
    table = (tmp_path / "s" / "worst_cases.md").read_text()
    assert "## by rms_over_median_worst_loop" in table
    # One unit on both loops: the worst loop, as before.
    same = tmp_path / "same.toml"
    same.write_text(MIXED.format(units='"rad"'))
    assert main(["sweep", str(same), "--summary", str(tmp_path / "t")]) == 0
    out = json.loads((tmp_path / "t" / "summary.json").read_text())
    assert out["worst_rms_by"] == "rms_worst_loop" and not out["heatmaps"]["mean_per_loop"]

"""A study whose runs' seeds pass 2^63 - 1 is refused up front, naming the seeds given.

A file's ``simulation.seed = 2^63 - 1`` is in range, but run k of a study takes seed + k: the
comparison failed inside a run with "seed must be a non-negative integer below 2^63, got
9223372036854775808", a seed nobody wrote, and the report got there after two stages.
"""

from __future__ import annotations

import pytest
from conftest import one_loop_file  # noqa: E402

from fvsafc.cli import main
from fvsafc.common.errors import ParameterError
from fvsafc.report import plant_report
from fvsafc.studies.compare import compare

TOP = 2 ** 63 - 1


def _file(tmp_path):
    path = tmp_path / "top.toml"
    path.write_text(one_loop_file().replace("t_final = 3.0", f"t_final = 0.5\nseed = {TOP}"))
    return path


def _no_stage(ctx):
    raise AssertionError("a stage ran: the study was not refused before its work")


def test_a_comparison_past_the_seed_range_names_the_file_seeds(tmp_path, capsys):
    argv = ["compare", str(_file(tmp_path)), "--seeds", "2", "--controller", "fvsafc"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == (f"fvsafc compare: 2 runs from simulation.seed {TOP} and weights_seed {TOP} "
                   f"(run k takes both plus k) reach seed {TOP + 1}, beyond the seed range "
                   f"[0, 2^63): fewer runs, or smaller seeds in the file\n"), err


def test_explicit_seeds_past_the_range_are_refused_before_any_run():
    with pytest.raises(ParameterError, match=r"seeds must lie in the seed range \[0, 2\^63\), "
                                             rf"got {TOP + 1} among 2 seeds from {TOP}"):
        compare("example1", seeds=[TOP, TOP + 1], controllers=["fvsafc"], t_final=0.01)


def test_a_report_past_the_seed_range_is_refused_before_its_first_stage(tmp_path, capsys,
                                                                       monkeypatch):
    monkeypatch.setattr(plant_report, "_STAGES", [("boom", _no_stage)])
    out = tmp_path / "rep"
    assert main(["report", str(_file(tmp_path)), "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"reach seed {TOP + 1}, beyond the seed range" in err, err
    assert not out.exists()

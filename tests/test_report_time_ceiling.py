"""A report expected to run past the run ceiling is refused before its first stage.

``fvsafc report FILE --seeds 1000000`` started the study's runs (seven million closed loops,
hours of work, then killed) where ``fvsafc compare FILE --seeds 1000000`` refuses at once.
"""

from __future__ import annotations

import pytest
from conftest import one_loop_file  # noqa: E402

from fvsafc.cli import main
from fvsafc.report import builder, plant_report


def _no_stage(ctx):
    raise AssertionError("a stage ran: the study was not refused before its work")


@pytest.mark.parametrize("subject", ["file", None])
def test_a_report_over_the_run_ceiling_is_refused_before_any_stage(tmp_path, capsys,
                                                                   monkeypatch, subject):
    monkeypatch.setattr(plant_report, "_STAGES", [("boom", _no_stage)])
    monkeypatch.setattr(builder, "_STAGES", [("boom", _no_stage)])
    monkeypatch.setattr(builder, "EXTRA_SECTIONS", [])
    path = tmp_path / "one.toml"
    path.write_text(one_loop_file())
    out = tmp_path / "rep"
    argv = ["report", *([str(path)] if subject else []), "--seeds", "1000000", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "closed-loop runs would take" in err and "FVSAFC_MAX_RUN_SECONDS" in err, err
    assert err.startswith("fvsafc report: report on "), err
    assert not out.exists()


@pytest.mark.parametrize("subject", ["file", None])
def test_more_seeds_than_a_quick_report_runs_are_refused(tmp_path, capsys, monkeypatch,
                                                         subject):
    # --quick --seeds 5 ran 2 seeds and quoted "--quick --seeds 5" in every caption.
    monkeypatch.setattr(plant_report, "_STAGES", [("boom", _no_stage)])
    monkeypatch.setattr(builder, "_STAGES", [("boom", _no_stage)])
    monkeypatch.setattr(builder, "EXTRA_SECTIONS", [])
    path = tmp_path / "one.toml"
    path.write_text(one_loop_file())
    out = tmp_path / "rep"
    argv = ["report", *([str(path)] if subject else []), "--quick", "--seeds", "5",
            "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == ("fvsafc report: error: --seeds 5: --quick runs at most 2 seeds per "
                   "configuration; leave out --quick to run 5\n"), err
    assert not out.exists()

"""A study whose own run diverges (the file's gains) ends with one line, never a traceback.

``fvsafc report FILE`` raised SimulationDiverged from its simulation stage, and ``fvsafc
verify FILE`` printed a traceback for every claim whose evidence needs that run.
"""

from __future__ import annotations

from pathlib import Path

from fvsafc.cli import main

PENDULUM = Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml"


def _diverging(tmp_path: Path) -> Path:
    # The pendulum's run leaves |x| <= 1 at t = 0.006 s.
    path = tmp_path / "bounded.toml"
    path.write_text(PENDULUM.read_text().replace("t_final = 5.0",
                                                 "t_final = 0.5\ndivergence_bound = 1.0"))
    return path


def test_report_of_a_diverging_study_says_so_in_one_line(tmp_path, capsys):
    path = _diverging(tmp_path)
    out = tmp_path / "rep"
    out.mkdir()
    (out / "index.md").write_text("the previous report\n")
    assert main(["report", str(path), "--quick", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert "Traceback" not in err
    assert last.startswith("fvsafc report: the study's run of FVSAFC with the file's gains "
                           "diverged, so there is no report (simulation diverged at t = ")
    assert last.endswith(f"`fvsafc simulate {path}` shows the run)")
    # The previous report is kept whole.
    assert [p.name for p in out.iterdir()] == ["index.md"]
    assert (out / "index.md").read_text() == "the previous report\n"


def test_verify_of_a_diverging_study_names_each_claim_without_a_traceback(tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _diverging(tmp_path)
    assert main(["verify", str(path), "-q", "--only", "theorem1.reaching"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and 'File "' not in err
    assert err.strip() == ("fvsafc verify: check of theorem1.reaching errored: check raised "
                           "SimulationDiverged: " + err.split("SimulationDiverged: ")[1].strip())
    assert "simulation diverged at t = 0.0060 s" in err


def test_any_command_whose_run_diverges_ends_with_its_message(monkeypatch, capsys):
    from fvsafc.cli import build_parser
    from fvsafc.simulation.result import SimulationDiverged

    def diverging(args):
        raise SimulationDiverged(1.0, 0, 0, float("nan"), 1e6, "x1")

    parser, runners = build_parser()
    monkeypatch.setattr("fvsafc.cli.build_parser", lambda: (parser, {**runners,
                                                                      "bound": diverging}))
    assert main(["bound", "example1"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fvsafc bound: simulation diverged at t = 1.0000 s: loop 1, ")
    assert err.count("\n") == 1

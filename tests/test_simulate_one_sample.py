"""simulate --plot on a run of one sample (t_final = dt) writes no empty panels: it says why."""

from __future__ import annotations

from pathlib import Path

from fvsafc.cli import main

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = str(ROOT / "analysis" / "plants" / "pendulum.toml")


def test_one_sample_draws_no_empty_figures(tmp_path, capsys):
    figs = tmp_path / "figs"
    assert main(["simulate", PENDULUM, "--t-final", "0.001", "--plot", str(figs)]) == 0
    captured = capsys.readouterr()
    assert "no figures: the run holds 1 sample (t_final = dt); a line needs two" in captured.err
    assert not figs.exists() or not any(figs.iterdir())
    assert "wrote" not in captured.out

"""A file whose first case draws (sweep.random) a configuration no run can take is refused by
the commands that run that case, naming the file, the case and the draws; sweep stores it as
an invalid case and goes on."""

from __future__ import annotations

from pathlib import Path

from fvsafc.cli import _args, main

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = (ROOT / "analysis" / "plants" / "pendulum.toml").read_text()
# mu2 ~ N(1.3, 0.5): case seed 0 draws mu2 outside (1, 2).
DRAWS = '\n[sweep]\nseeds = 4\n[sweep.random]\n"controller.mu2" = {normal = [1.3, 0.5]}\n'


def test_the_first_case_names_its_draws(tmp_path, capsys):
    path = tmp_path / "drawn.toml"
    path.write_text(PENDULUM + DRAWS)
    for command, status in (("validate", 1), ("simulate", 2), ("bound", 2)):
        assert main([command, str(path)]) == status
        err = capsys.readouterr().err
        assert f"{path}: sweep.random: the first case (case seed 0: controller.mu2 = " in err, err
        assert "mu2 must lie in (1, 2)" in err and err.count("\n") == 1, err
    # The sweep's own reading lets the case through: it is stored as invalid.
    exp = _args.experiment_file("FILE", str(path), first_case=False)
    assert exp.n_cases == 4

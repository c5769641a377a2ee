"""falsify: a replay file that cannot be written after the search names where its path came
from, ``falsify.out`` (taken from the experiment file's folder when relative) or ``--save``
(from the working folder)."""

from __future__ import annotations

import pytest

from fvsafc.cli import main

FALSIFY = """\
[experiment]
name = "tiny"

[plant]
example = "example1"

[simulation]
t_final = 0.01

[falsify]
maxiter = 1
popsize = 1
{out}

[falsify.bounds]
"plant.x1" = [-0.1, 0.1]
"""


@pytest.fixture
def refused(monkeypatch):
    """The search's write fails as on /proc (whose folder the checks before it accept)."""
    import fvsafc.experiments.falsify as falsify_module
    from fvsafc.experiments.falsify import _replay_path

    def falsify(exp, *, out=None, **_):
        path = _replay_path(exp, out or exp.falsify["out"])
        raise FileNotFoundError(2, "No such file or directory", str(path))

    monkeypatch.setattr(falsify_module, "falsify", falsify)


@pytest.mark.parametrize(("out", "argv", "name"), [
    ('out = "worst.toml"', [], "falsify.out"),
    ("", ["--save", "../w.toml"], "--save"),
])
def test_a_failed_write_names_its_key_or_option(tmp_path, monkeypatch, capsys, refused, out,
                                                argv, name):
    (tmp_path / "sub").mkdir()
    file = tmp_path / "f.toml"
    file.write_text(FALSIFY.format(out=out))
    monkeypatch.chdir(tmp_path / "sub")   # a relative --save is taken from here
    assert main(["falsify", str(file), *argv]) == 2
    path = tmp_path / ("worst.toml" if argv == [] else "sub/../w.toml")
    assert capsys.readouterr().err == (f"fvsafc falsify: error: cannot access {name} "
                                       f"'{path}': No such file or directory\n")

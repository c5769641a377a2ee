"""``fvsafc falsify FILE`` without ``falsify.out``: the replay file defaults to FILE_worst.toml.

The files of ``analysis/experiments/`` name no ``out``; the command's checks must accept them
(and still refuse an empty ``out`` given in the file, by name) before any run starts.
"""

from __future__ import annotations

import argparse

import pytest

from fvsafc.cli import falsify as falsify_cli
from fvsafc.cli._args import UsageError
from fvsafc.experiments.falsify import _replay_path
from fvsafc.experiments.schema import parse_experiment

FILE = """\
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


def _args(path, save=None) -> argparse.Namespace:
    return argparse.Namespace(file=str(path), objective=None, save=save, maxiter=None,
                              popsize=None, seed=None, json=False)


def test_a_file_without_out_is_accepted(tmp_path):
    path = tmp_path / "search.toml"
    path.write_text(FILE.format(out=""))
    exp = falsify_cli.check(_args(path))
    assert exp.falsify["out"] is None
    assert _replay_path(exp, exp.falsify["out"]) == tmp_path / "search_worst.toml"


def test_an_empty_out_in_the_file_is_refused_by_name(tmp_path):
    path = tmp_path / "search.toml"
    path.write_text(FILE.format(out='out = ""\n'))
    with pytest.raises(UsageError, match="falsify.out ''"):
        falsify_cli.check(_args(path))


def test_the_given_out_is_kept(tmp_path):
    exp = parse_experiment(FILE.format(out='out = "w.toml"\n'), str(tmp_path / "s.toml"))
    assert exp.falsify["out"] == "w.toml"


def test_a_relative_save_is_taken_from_the_working_folder(tmp_path, monkeypatch, capsys):
    # As every other option's path: it was joined to FILE's folder, as falsify.out is.
    from fvsafc.cli import main

    (tmp_path / "exp").mkdir()
    (tmp_path / "work" / "sub").mkdir(parents=True)
    (tmp_path / "exp" / "sub").mkdir()
    path = tmp_path / "exp" / "search.toml"
    path.write_text(FILE.format(out='out = "sub/from_file.toml"\n'))
    monkeypatch.chdir(tmp_path / "work")
    assert main(["falsify", str(path), "--save", "sub/worst.toml"]) == 0
    assert (tmp_path / "work" / "sub" / "worst.toml").is_file()
    assert not (tmp_path / "exp" / "sub" / "worst.toml").exists()
    # Without --save, the file's own relative out is still taken from the file's folder.
    assert main(["falsify", str(path)]) == 0
    assert (tmp_path / "exp" / "sub" / "from_file.toml").is_file()
    assert not (tmp_path / "work" / "sub" / "from_file.toml").exists()
    capsys.readouterr()


def test_a_folder_where_the_default_replay_goes_is_refused_before_the_search(tmp_path):
    # FILE_worst.toml beside FILE was not checked: a folder of that name failed the write
    # only after every run of the search, naming a temporary file.
    path = tmp_path / "search.toml"
    path.write_text(FILE.format(out=""))
    (tmp_path / "search_worst.toml").mkdir()
    with pytest.raises(UsageError, match="replay file .*search_worst.toml.*is a directory"):
        falsify_cli.check(_args(path))

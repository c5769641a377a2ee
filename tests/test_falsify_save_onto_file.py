"""The replay file of ``fvsafc falsify`` may not be the experiment file searched: ``--save
FILE`` (or ``falsify.out`` naming the file itself) wrote the replay, which has no ``[falsify]``
table, over the user's file after the search. It is refused before the search, by name."""

from __future__ import annotations

import pytest

from fvsafc.cli import main

EXPERIMENT = """\
[experiment]
name = "self"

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


@pytest.mark.parametrize("out, argv, option", [
    ("", ["--save", "{file}"], "--save"),
    ("", ["--save", "{folder}/../{folder_name}/self.toml"], "--save"),
    ('out = "self.toml"', [], "falsify.out"),
])
def test_the_replay_may_not_replace_the_experiment_file(tmp_path, capsys, out, argv, option):
    file = tmp_path / "self.toml"
    text = EXPERIMENT.format(out=out)
    file.write_text(text)
    argv = [a.format(file=file, folder=tmp_path, folder_name=tmp_path.name) for a in argv]
    assert main(["falsify", str(file), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fvsafc falsify: error: {option} '") and err.endswith(
        "': is the experiment file FILE, which the replay would replace: give another file\n")
    assert file.read_text() == text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["self.toml"]

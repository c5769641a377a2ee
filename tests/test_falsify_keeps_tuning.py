"""The worst case ``fvsafc falsify`` saves keeps the file's ``[tuning]`` weights: it dropped
the table, so ``fvsafc compare`` of the replay file ranked the controllers by other weights
than the file it came from (the default normalised objective instead of the given one)."""

from __future__ import annotations

import tomllib

from conftest import one_loop_file

from fvsafc.experiments.falsify import falsify
from fvsafc.experiments.schema import load_experiment

SEARCH = """
[tuning]
weights = [2.5]

[falsify]
maxiter = 1
popsize = 1
t_final = 0.05

[falsify.bounds]
"plant.x1" = [-0.1, 0.1]
"""


def test_the_replay_file_keeps_the_weights(tmp_path):
    path = tmp_path / "search.toml"
    path.write_text(one_loop_file(t_final=0.1) + SEARCH)
    result = falsify(path)
    saved = tomllib.loads(open(result.replay_file).read())
    assert saved["tuning"] == {"weights": [2.5]}
    assert load_experiment(result.replay_file).tuning == {"weights": [2.5]}


def test_a_file_without_weights_writes_no_tuning_table(tmp_path):
    path = tmp_path / "search.toml"
    path.write_text(one_loop_file(t_final=0.1) + SEARCH.replace("[tuning]\nweights = [2.5]\n",
                                                                ""))
    saved = tomllib.loads(open(falsify(path).replay_file).read())
    assert "tuning" not in saved

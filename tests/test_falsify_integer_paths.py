"""An integer path in [falsify.bounds] (the scenario seed, an integer gain) is refused with
what it is and where it can go instead (docs/experiment-files.md lists simulation.seed among
the paths of all three tables, and says it is [sweep.grid] only)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = (ROOT / "analysis" / "plants" / "pendulum.toml").read_text()


@pytest.mark.parametrize("path", ["simulation.seed", "controller.alpha1"])
def test_an_integer_search_path_names_the_grid(path):
    text = PENDULUM + f'\n[falsify]\n[falsify.bounds]\n"{path}" = [0, 5]\n'
    with pytest.raises(ExperimentError, match=rf"falsify.bounds.'{path}': an integer \(the "
                                              r"scenario seed or an integer gain\): the "
                                              r"optimiser searches real values only; use "
                                              r"sweep.grid"):
        parse_experiment(text, "p.toml")


def test_the_reference_says_where_integer_paths_go():
    doc = (ROOT / "docs" / "experiment-files.md").read_text()
    assert "take whole values: `[sweep.grid]` only (neither drawn nor searched)" in doc


def test_an_unknown_search_path_lists_only_paths_the_search_takes():
    # The list named simulation.seed, which the next check then refuses.
    text = PENDULUM + '\n[falsify]\n[falsify.bounds]\n"plant.nope" = [0, 5]\n'
    with pytest.raises(ExperimentError, match="is not sweepable") as info:
        parse_experiment(text, "p.toml")
    assert "simulation.seed" not in str(info.value)
    assert str(info.value).endswith("controller.GAIN or controller.loopI.GAIN")
    grid = PENDULUM + '\n[sweep.grid]\n"plant.nope" = [0, 5]\n'
    with pytest.raises(ExperimentError, match="or simulation.seed$"):
        parse_experiment(grid, "p.toml")

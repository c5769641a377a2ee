"""A sweep over an integer path (``simulation.seed``, ``controller.alpha2``) with reaching
columns gets its summary: the reaching table took every grid value that is not a float for a
list of per-loop draws, and the summary died with a traceback after the cases had run."""

from __future__ import annotations

from fvsafc.cli import main
from fvsafc.experiments.sweep_reaching import case_values

FILE = """
[experiment]
name = "integer_paths"
[plant]
example = "example1"
[simulation]
t_final = 0.1
[sweep]
seeds = 1
reaching = true
[sweep.grid]
"simulation.seed" = [0, 1]
"controller.alpha2" = [5, 7]
"""


def test_integer_grid_values_print_in_every_worst_case_table(tmp_path, capsys):
    path = tmp_path / "ints.toml"
    path.write_text(FILE)
    out = tmp_path / "summary"
    assert main(["sweep", str(path), "--store", str(tmp_path / "s.sqlite"),
                 "--summary", str(out)]) == 0
    table = (out / "worst_cases.md").read_text()
    reaching = table.split("## by theta_ratio", 1)[1]
    rows = [line for line in reaching.splitlines() if line.startswith("| ")][2:]
    assert rows and all("simulation.seed = " in r and "controller.alpha2 = " in r for r in rows)


def test_case_values_prints_numbers_and_per_loop_draws():
    assert case_values({"simulation.seed": 3, "plant.x1": 0.25}) == \
        "simulation.seed = 3, plant.x1 = 0.25"
    assert case_values({"controller.k1": [1.5, 2.0]}) == "controller.k1 = [1.5, 2]"
    assert case_values({}) == "-"

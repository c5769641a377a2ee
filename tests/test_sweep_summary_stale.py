"""A summary written into the folder of an earlier one leaves none of its figures behind: the
heatmaps of a sweep over two grid parameters stayed beside the summary of a sweep over one
(which draws none), so the folder showed figures of another store as this one's. The summary is
now published at once with a manifest (:func:`fvsafc.common.files.staged_folder`); files the
folder holds that no summary wrote are kept."""

from __future__ import annotations

from fvsafc.experiments.experiment import parse_experiment
from fvsafc.experiments.sweep import run_sweep, summarize

EXPERIMENT = """\
[experiment]
name = "{name}"

[plant]
example = "example1"

[simulation]
t_final = 0.02

[sweep]
seeds = 1

[sweep.grid]
{grid}
"""

TWO = '"controller.k1" = [150.0, 190.0]\n"controller.k2" = [50.0, 60.0]'
ONE = '"controller.k1" = [150.0, 190.0]'


def _summary(tmp_path, name: str, grid: str, out) -> dict:
    exp = parse_experiment(EXPERIMENT.format(name=name, grid=grid), str(tmp_path / f"{name}.toml"))
    store = tmp_path / f"{name}.sqlite"
    run_sweep(exp, store=store)
    return summarize(store, out)


def test_a_summary_keeps_the_files_of_a_report_in_its_folder(tmp_path):
    # A report and a summary publish into one folder with their own manifests: neither
    # removes the other's files.
    from fvsafc.common.files import staged_folder

    out = tmp_path / "shared"
    with staged_folder(out) as stage:
        (stage / "index.md").write_text("report")
    _summary(tmp_path, "two", TWO, out)
    _summary(tmp_path, "one", ONE, out)
    assert (out / "index.md").read_text() == "report"
    with staged_folder(out) as stage:
        (stage / "index.md").write_text("report again")
    assert (out / "summary.json").is_file() and (out / "index.md").read_text() == "report again"


def test_a_second_summary_removes_the_figures_of_the_first(tmp_path):
    out = tmp_path / "summary"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    first = _summary(tmp_path, "two", TWO, out)
    assert any("heatmap_rms.png" in f for f in first["figures"])
    second = _summary(tmp_path, "one", ONE, out)
    assert not any("heatmap" in f for f in second["figures"])
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == sorted(["notes.txt", "summary.json", "worst_cases.md",
                            *(p.rsplit("/", 1)[-1] for p in second["figures"])])
    assert (out / "notes.txt").read_text() == "mine"
    assert not [p for p in out.iterdir() if p.name.startswith(".stage-")]
    assert all(f.startswith(str(out) + "/") for f in second["figures"])
